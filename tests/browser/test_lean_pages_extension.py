"""The book's ``lean_pages`` Sphinx extension (book/_ext), without a browser."""

from __future__ import annotations

import sys
from types import SimpleNamespace

from browser_support import ROOT
from sphinx.builders.html._assets import _JavaScript

sys.path.insert(0, str(ROOT / "book" / "_ext"))
import lean_pages  # noqa: E402

sys.path.pop(0)

MANAGER = {"vendor/requirejs/require.js": {}, "widgets-require-config.js": {},
           "vendor/html-manager/embed-amd.js": {}}
APP = SimpleNamespace(config=SimpleNamespace(nb_ipywidgets_js=MANAGER))


def _scripts():
    # As Sphinx stores them: local files under _static/, the state as an inline script.
    return [_JavaScript("_static/doctools.js"),
            _JavaScript(None, type=lean_pages.WIDGET_STATE, body='{"state": {}}'),
            *[_JavaScript(f"_static/{name}") for name in MANAGER],
            _JavaScript("_static/live/panel.mjs", type="module")]


def _names(scripts):
    return [js.filename or js.attributes.get("type") for js in scripts]


def test_a_page_without_widget_views_loses_the_manager_and_the_state():
    context = {"script_files": _scripts(), "body": "<p>a live panel</p>"}
    lean_pages.drop_unused_widget_manager(APP, "p", "page.html", context, None)
    assert _names(context["script_files"]) == ["_static/doctools.js",
                                               "_static/live/panel.mjs"]


def test_a_page_with_a_widget_view_keeps_them():
    body = f'<script type="{lean_pages.WIDGET_VIEW}">{{"model_id": "x"}}</script>'
    context = {"script_files": _scripts(), "body": body}
    lean_pages.drop_unused_widget_manager(APP, "p", "page.html", context, None)
    assert _names(context["script_files"]) == _names(_scripts())


def test_images_load_lazily_unless_they_say_otherwise():
    context = {"body": '<img src="a.png" alt="a"><IMG src="b.png">'
                       '<img loading="eager" src="c.png"><p>img</p>'}
    lean_pages.lazy_images(APP, "p", "page.html", context, None)
    body = context["body"]
    assert body.count('loading="lazy" decoding="async"') == 2
    assert '<img loading="eager" src="c.png">' in body and "<p>img</p>" in body


def _jshtml(n_frames: int = 3) -> str:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation

    fig, ax = plt.subplots(figsize=(1, 1), dpi=20)
    (line,) = ax.plot([0, 1], [0, 0])
    anim = FuncAnimation(fig, lambda i: line.set_ydata([0, i]), frames=n_frames)
    try:
        return anim.to_jshtml()
    finally:
        plt.close(fig)


def test_a_player_s_frames_move_to_a_file_of_their_own(tmp_path):
    import re

    html = _jshtml(3)
    frames = re.findall(r'frames\[\d+\] = ("data:image/png;base64,[^"]*")', html)
    assert len(frames) == 3
    lazy = lean_pages.lazy_player(html, "notebooks/page", tmp_path)
    assert lazy is not None and "base64," not in lazy
    (data,) = (tmp_path / "_static" / "anim").iterdir()
    m = re.search(r'flLazyAnimation\(img_id, "([^"]+)", function \(frames\) \{\s*'
                  r"anim\w+ = new Animation\(frames,", lazy)
    assert m and m.group(1) == f"../_static/anim/{data.name}"
    body = data.read_text()
    assert re.findall(r'"data:image/png;base64,[^"]*"', body) == frames   # every frame, in order
    # the same player built again writes the same file (named by its content)
    assert lean_pages.lazy_player(html, "notebooks/page", tmp_path) == lazy
    assert len(list((tmp_path / "_static" / "anim").iterdir())) == 1


def test_html_without_an_embedded_player_is_left_alone(tmp_path):
    assert lean_pages.lazy_player("<p>new Animation(frames</p>", "p", tmp_path) is None
    assert not (tmp_path / "_static").exists()


def test_the_live_panels_module_gives_way_to_its_lazy_loader():
    html_app = SimpleNamespace(config=APP.config, builder=SimpleNamespace(name="html"))
    context = {"script_files": _scripts()}
    lean_pages.lazy_live_panels(html_app, "p", "page.html", context, None)
    (loader,) = [js for js in context["script_files"] if "live" in (js.filename or "")]
    assert loader.filename == "_static/" + lean_pages.LAZY_LIVE
    assert loader.attributes.get("type") == "module"
    assert (ROOT / "book" / "_static" / lean_pages.LAZY_LIVE).is_file()
    # the single-page build (printed whole) keeps the module itself
    single = SimpleNamespace(config=APP.config, builder=SimpleNamespace(name="singlehtml"))
    context = {"script_files": _scripts()}
    lean_pages.lazy_live_panels(single, "p", "page.html", context, None)
    assert _names(context["script_files"]) == _names(_scripts())


def _png(tmp_path, name, alpha):
    import numpy as np
    from PIL import Image

    rng = np.random.default_rng(7)
    rgba = np.zeros((40, 60, 4), dtype=np.uint8)
    rgba[..., :3] = rng.integers(0, 256, size=(40, 60, 3), dtype=np.uint8) // 64 * 64
    rgba[..., 3] = alpha
    path = tmp_path / name
    Image.fromarray(rgba, "RGBA").save(path, dpi=(100, 100))
    return path, rgba


def test_an_opaque_figure_keeps_its_pixels_without_an_alpha_channel(tmp_path):
    import numpy as np
    from PIL import Image

    path, rgba = _png(tmp_path, "opaque.png", 255)
    size = path.stat().st_size
    assert lean_pages.opaque_png_as_rgb(path)
    assert path.stat().st_size < size
    with Image.open(path) as im:
        assert im.mode == "RGB"
        assert np.array_equal(np.asarray(im), rgba[..., :3])
        assert round(im.info["dpi"][0]) == 100
    assert not lean_pages.opaque_png_as_rgb(path)       # once is enough


def test_a_figure_with_any_transparency_is_left_alone(tmp_path):
    import numpy as np

    alpha = np.full((40, 60), 255, dtype=np.uint8)
    alpha[3, 5] = 254
    path, _ = _png(tmp_path, "clear.png", alpha)
    before = path.read_bytes()
    assert not lean_pages.opaque_png_as_rgb(path)
    assert path.read_bytes() == before


def test_the_icon_font_keeps_the_glyphs_the_book_uses(tmp_path):
    static = tmp_path / "_static"
    (static / "styles").mkdir(parents=True)
    (static / "vendor").mkdir()
    (static / "styles" / "theme.css").write_text(
        '.fa-sun:before{content:"\\f185"}.fa-moon:before,.fa-x:before{content:"\\f186"}'
        '.fa-unused:before{content:"\\f000"}'
        '.admonition-title:after{content:"\\f0f3"}:root{--icon:"\uf05a"}', encoding="utf-8")
    (static / "vendor" / "other.css").write_text('.a:after{content:"\\f111"}')
    (static / "vendor" / "bundle.js").write_text('"fa-unused"')
    (tmp_path / "page.html").write_text('<i class="fa-solid fa-sun"></i>')
    (static / "theme.js").write_text('el.className = "fa-solid fa-moon";')
    got = lean_pages.icon_codepoints(tmp_path)
    assert got == {0xF185, 0xF186, 0xF0F3, 0xF05A}
