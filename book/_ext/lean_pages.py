"""Sphinx extension: a page downloads what it shows (issue 27, page weight).

Loaded from ``_config.yml`` (``sphinx.local_extensions``). Measured on the built book
(``benchmarks/page_weight.py``), a page weighed 3-9.5 MB before the reader scrolled, mostly
in files that the page did not use or did not need yet:

1. **The ipywidgets html-manager (3.6 MB) and the saved widget state.** myst-nb adds both to
   every notebook page whose metadata holds widget state. On this book's static pages the
   live panels stand in for the widget views (``live_panels.py``), so a page usually has
   state and no view: the manager would load, parse the state and draw nothing. Both are
   dropped from a page that has no widget view; a page with a view keeps them (the fixture
   book of the browser tests has one, so the manager is still tested).
2. **Font Awesome's SVG-in-JavaScript bundle (1.5 MB).** It is removed by the template
   override ``book/_templates/static/webpack-macros.html``; the theme's stylesheet already
   draws every icon from the vendored webfonts.
3. **The search index (0.3 MB) on every page.** The theme loads it everywhere for a
   search-as-you-type box the book does not turn on; ``book/_templates/layout.html`` keeps
   it on the search page alone, which loads it itself.
4. **Animation frames.** A matplotlib jshtml player carries its frames as base64 images in
   the page (0.2-0.3 MB a player). Each player's frames move to a file of their own,
   ``_static/anim/<digest>.js``, which ``_static/fl-lazy-anim.js`` fetches when the player
   nears the viewport or a control of it takes focus, and then builds the player as
   matplotlib does. The single-page build (the PDF) keeps its frames inline.
5. **The live panels' code (0.25 MB: panel.mjs, uPlot, the engine).** Every panel of the
   book sits screens below the top, yet its module loaded with the page. The page loads
   ``_static/fl-lazy-live.mjs`` instead, which imports ``live/panel.mjs`` when a panel nears
   the viewport or takes focus (a tap on a panel group's tab before then is replayed). The
   single-page build (the PDF) keeps the module.
6. **Figures carry an alpha channel they do not use.** matplotlib saves RGBA PNGs; the
   book's figures are opaque (every alpha 255), so each is re-encoded as RGB with the same
   pixels once the build has copied it (about 12 % fewer bytes; a figure with any
   transparency is left as it is).
7. **Font Awesome's solid webfont (0.16 MB) for about twenty icons.** Once the book is
   built, the glyphs it can show (the ``fa-*`` classes of its pages and scripts, and the
   icons the stylesheets draw themselves, admonitions and toggles) are cut from the theme's
   font into ``_static/fl-fa-solid.woff`` (a few kB), which ``_static/fl-icons.css``
   declares in its place; when the cut cannot be made, that stylesheet is empty and the
   theme's font is used.
8. **Figures below the fold.** Every ``<img>`` of a page's body is marked
   ``loading="lazy"`` and ``decoding="async"``: the browser fetches a figure as it nears
   the viewport. Printing (``tools/book_pdf.py``) and the browser tests that check every
   image switch them to eager first.
"""

from __future__ import annotations

import hashlib
import io
import posixpath
import re
from pathlib import Path
from typing import Any

from docutils import nodes
from sphinx.application import Sphinx
from sphinx.util import logging

logger = logging.getLogger(__name__)

WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
#: An ``<img`` start tag without a ``loading`` attribute.
_IMG = re.compile(r"<img\b(?![^>]*\bloading=)", re.IGNORECASE)


def _is_widget_asset(js: Any, manager_files: set[str]) -> bool:
    filename = getattr(js, "filename", js) or ""
    attrs = getattr(js, "attributes", {}) or {}
    return filename in manager_files or attrs.get("type") == WIDGET_STATE


def drop_unused_widget_manager(app: Sphinx, pagename: str, templatename: str,
                               context: dict, doctree: Any) -> None:
    """Remove the widget manager and state from a page that shows no widget view."""
    scripts = context.get("script_files")
    body = context.get("body") or ""
    if not isinstance(scripts, list) or WIDGET_VIEW in body:
        return
    # Sphinx stores a local script under the path it is served from: ``_static/<name>``.
    manager_files = {posixpath.join("_static", name)
                     for name in getattr(app.config, "nb_ipywidgets_js", {}) or {}}
    scripts[:] = [js for js in scripts if not _is_widget_asset(js, manager_files)]


def lazy_images(app: Sphinx, pagename: str, templatename: str,
                context: dict, doctree: Any) -> None:
    """Mark every image of the page body ``loading="lazy" decoding="async"``."""
    body = context.get("body")
    if isinstance(body, str) and "<img" in body:
        context["body"] = _IMG.sub('<img loading="lazy" decoding="async"', body)


#: matplotlib's embedded frames (``_embedded_frames``): ``var frames = new Array(N);`` and
#: one ``frames[i] = "data:image/...;base64,..."`` line per frame.
_FRAMES = re.compile(r'var frames = new Array\((\d+)\);\s*((?:frames\[\d+\] = "data:image/'
                     r'[a-z+]+;base64,[^"]*"\s*)+)')
_FRAME = re.compile(r'frames\[(\d+)\] = ("data:image/[a-z+]+;base64,[^"]*")')
#: The player's construction, which matplotlib defers by a timeout.
_BUILD = re.compile(r"setTimeout\(function\(\) \{\s*(anim\w+ = new Animation\(frames,"
                    r"[^;]*;)\s*\}, 0\);")
_IMG_ID = re.compile(r'var img_id = "(_anim_img\w+)";')
LAZY_LOADER = "fl-lazy-anim.js"


def lazy_player(script: str, docname: str, outdir: Path) -> str | None:
    """``script`` (a jshtml player's HTML) with its frames moved to a file under ``outdir``.

    Returns the new HTML, or None when ``script`` holds no embedded player. The frames file
    is named by the digest of its content, so a rebuild that changes nothing rewrites
    nothing.
    """
    frames, build, img = _FRAMES.search(script), _BUILD.search(script), _IMG_ID.search(script)
    if not (frames and build and img):
        return None
    data = dict((int(i), f) for i, f in _FRAME.findall(frames.group(2)))
    if sorted(data) != list(range(int(frames.group(1)))):
        return None
    body = (f"(window.flAnimFrames = window.flAnimFrames || {{}})[\"{img.group(1)}\"] = [\n"
            + ",\n".join(data[i] for i in range(len(data))) + "\n];\n")
    name = hashlib.sha256(body.encode()).hexdigest()[:20] + ".js"
    target = outdir / "_static" / "anim" / name
    target.parent.mkdir(parents=True, exist_ok=True)
    if not target.is_file():
        target.write_text(body, encoding="utf-8")
    url = posixpath.relpath(f"_static/anim/{name}", posixpath.dirname(docname) or ".")
    out = script[:frames.start()] + script[frames.end():]
    build = _BUILD.search(out)
    return (out[:build.start()]
            + f'flLazyAnimation(img_id, "{url}", function (frames) {{\n        '
            + build.group(1) + "\n    });" + out[build.end():])


def lazy_animations(app: Sphinx, doctree: nodes.document, docname: str) -> None:
    """Move every embedded player's frames out of the page (not in the single-page build)."""
    if app.builder is None or app.builder.name != "html":
        return
    for node in list(doctree.findall(nodes.raw)):
        if "html" not in node.get("format", "").split():
            continue
        text = node.astext()
        if "new Animation(frames" not in text:
            continue
        lazy = lazy_player(text, docname, Path(app.outdir))
        if lazy is None:
            logger.warning("an animation player whose frames could not be moved out of the "
                           "page (matplotlib's jshtml changed?)", location=node,
                           type="lean_pages", subtype="animation")
            continue
        node.children = []
        node += nodes.Text(lazy)


#: The live panels' entry module (as ``live_panels.py`` adds it) and its lazy loader.
PANEL_MODULE = "_static/live/panel.mjs"
LAZY_LIVE = "fl-lazy-live.mjs"


def lazy_live_panels(app: Sphinx, pagename: str, templatename: str,
                     context: dict, doctree: Any) -> None:
    """Put ``fl-lazy-live.mjs`` in place of the live panels' module on a page (not in the
    single-page build, which is printed whole)."""
    scripts = context.get("script_files")
    if not isinstance(scripts, list) or getattr(app.builder, "name", "html") != "html":
        return
    for i, js in enumerate(scripts):
        if getattr(js, "filename", None) == PANEL_MODULE:
            attrs = dict(getattr(js, "attributes", {}) or {})
            scripts[i] = type(js)(posixpath.join("_static", LAZY_LIVE),
                                  priority=getattr(js, "priority", 500), **attrs)


def add_lazy_loader(app: Sphinx, pagename: str, templatename: str,
                    context: dict, doctree: Any) -> None:
    """Load ``fl-lazy-anim.js`` (in the head, before the players call it) where needed."""
    if "flLazyAnimation(" in (context.get("body") or ""):
        app.add_js_file(LAZY_LOADER)


def opaque_png_as_rgb(path: Path) -> bool:
    """Re-encode ``path``, an RGBA PNG whose every pixel is opaque, as an RGB PNG.

    The decoded pixels are the same (the alpha channel was 255 everywhere); the file is
    rewritten only when that makes it smaller. Returns True when it was rewritten.
    """
    from PIL import Image

    with Image.open(path) as im:
        if im.format != "PNG" or im.mode != "RGBA":
            return False
        if im.getchannel("A").getextrema() != (255, 255):
            return False
        buf = io.BytesIO()
        extra = {"dpi": im.info["dpi"]} if "dpi" in im.info else {}
        im.convert("RGB").save(buf, "PNG", optimize=True, **extra)
    data = buf.getvalue()
    if len(data) >= path.stat().st_size:
        return False
    path.write_bytes(data)
    return True


def lean_figures(app: Sphinx, exception: Exception | None) -> None:
    """After a successful build: every opaque figure of ``_images`` as RGB."""
    images = Path(app.outdir) / "_images"
    if exception is not None or not images.is_dir():
        return
    before = after = 0
    for png in sorted(images.glob("*.png")):
        size = png.stat().st_size
        if opaque_png_as_rgb(png):
            before, after = before + size, after + png.stat().st_size
    if before:
        logger.info(f"lean_pages: opaque figures as RGB, {before / 1e6:.2f} MB -> "
                    f"{after / 1e6:.2f} MB")


#: The theme's solid icon font (the TrueType copy: fontTools reads it without brotli).
FA_SOLID = Path("_static") / "vendor" / "fontawesome" / "webfonts" / "fa-solid-900.ttf"
FA_SUBSET = "fl-fa-solid.woff"
ICONS_CSS = "fl-icons.css"
_CSS_RULE = re.compile(r"([^{}]+)\{([^{}]*)\}")
_FA_BEFORE = re.compile(r"\s*\.fa-([a-z0-9-]+)::?before\s*")
_FA_NAME = re.compile(r"\bfa-([a-z0-9]+(?:-[a-z0-9]+)*)")
_CSS_ESCAPE = re.compile(r"\\([0-9a-fA-F]{4,5})")


def _private_use(code: int) -> bool:
    return 0xE000 <= code <= 0xF8FF


def icon_codepoints(outdir: Path) -> set[int]:
    """The Font Awesome code points a page of the built book ``outdir`` can show.

    The ``fa-NAME`` classes named by its pages and scripts (the vendored bundles, Font
    Awesome's own script and the page sources aside), mapped through the stylesheets'
    ``.fa-NAME:before`` rules; and every private-use character the stylesheets draw
    themselves (any other rule's ``content`` or custom property: admonition and toggle
    icons).
    """
    static = outdir / "_static"
    names: dict[str, int] = {}
    drawn: set[int] = set()
    for css in static.rglob("*.css"):
        if "vendor" in css.relative_to(static).parts:
            continue
        text = css.read_text(encoding="utf-8", errors="replace")
        drawn |= {ord(c) for c in text if _private_use(ord(c))}
        for selectors, body in _CSS_RULE.findall(text):
            codes = [int(h, 16) for h in _CSS_ESCAPE.findall(body)]
            codes = [c for c in codes if _private_use(c)]
            if not codes:
                continue
            classes = [_FA_BEFORE.fullmatch(sel) for sel in selectors.split(",")]
            if all(classes):
                for m in classes:
                    names[m.group(1)] = codes[0]
            else:
                drawn.update(codes)
    used: set[str] = set()
    for path in outdir.rglob("*"):
        rel = path.relative_to(outdir).parts
        if (path.suffix not in (".html", ".js", ".mjs") or "vendor" in rel
                or "_sources" in rel or path.name == "fontawesome.js"):
            continue
        used.update(_FA_NAME.findall(path.read_text(encoding="utf-8", errors="replace")))
    return drawn | {names[n] for n in used if n in names}


def subset_icon_font(app: Sphinx, exception: Exception | None) -> None:
    """After a successful build: the solid icon font cut to the book's icons, declared by
    ``_static/fl-icons.css`` (left empty, so the theme's own font serves, when the theme's
    font is not where it was)."""
    if exception is not None or app.builder is None or app.builder.format != "html":
        return
    outdir = Path(app.outdir)
    sheet = outdir / "_static" / ICONS_CSS
    rule = ""
    source = outdir / FA_SOLID
    if source.is_file():
        from fontTools import subset

        options = subset.Options()
        options.flavor = "woff"          # zlib: woff2 would need brotli
        options.layout_features = ["*"]
        font = subset.load_font(str(source), options)
        cutter = subset.Subsetter(options)
        cutter.populate(unicodes=sorted(icon_codepoints(outdir)))
        cutter.subset(font)
        subset.save_font(font, str(outdir / "_static" / FA_SUBSET), options)
        rule = ("/* Font Awesome Free 6 solid (SIL OFL 1.1), cut to the book's icons by "
                "book/_ext/lean_pages.py */\n"
                '@font-face { font-family: "Font Awesome 6 Free"; font-style: normal; '
                f'font-weight: 900; font-display: block; src: url({FA_SUBSET}) '
                'format("woff"); }\n')
    else:
        logger.warning(f"lean_pages: no {FA_SOLID} in the build (the theme moved it?): the "
                       "icons use the theme's full font", type="lean_pages", subtype="icons")
    sheet.write_text(rule, encoding="utf-8")


def add_icons_css(app: Sphinx, pagename: str, templatename: str,
                  context: dict, doctree: Any) -> None:
    """Link ``fl-icons.css`` (written once the build is done) from every page."""
    app.add_css_file(ICONS_CSS)


def setup(app: Sphinx) -> dict:
    app.connect("html-page-context", drop_unused_widget_manager, priority=900)
    app.connect("html-page-context", lazy_images, priority=900)
    # after live_panels.add_assets (priority 500), which adds the panels' module
    app.connect("html-page-context", lazy_live_panels, priority=900)
    app.connect("doctree-resolved", lazy_animations)
    app.connect("html-page-context", add_lazy_loader)
    app.connect("build-finished", lean_figures)
    app.connect("html-page-context", add_icons_css)
    app.connect("build-finished", subset_icon_font)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
