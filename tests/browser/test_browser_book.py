"""The built book in a real browser, offline.

Every page of ``_build/html`` (served on 127.0.0.1) must load with no console error and no
request to another host, show its equations typeset by the vendored MathJax (no raw TeX
left in the text), load every image, render its saved widget state with the vendored
html-manager, and play its kernel-free (matplotlib jshtml) animations. The same checks run
on a one-page fixture book built with the book's own configuration, which carries each
of those elements, so that every check is exercised whatever the chapters hold today.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import pytest
from browser_support import BOOK_HTML, ROOT, built_pages, static_server

#: Raw TeX that must not survive in the visible text once MathJax has run: environments,
#: display and inline delimiters, and any TeX command (a backslash and a word: ``\\dot``,
#: ``\\omega``), which prose outside code never contains (issue 11: a proof line starting with
#: "+" became a bullet list and left ``$\\dot P_y\\cos\\theta`` and ``c,\\omega`` as text).
RAW_TEX = re.compile(r"\\begin\{|\$\$|\\frac|\\\(|\\\[|\\[A-Za-z]{2,}")

#: Visible text of the page body, without code, scripts and typeset math.
VISIBLE_TEXT_JS = """() => {
  const root = (document.querySelector('main') || document.body).cloneNode(true);
  root.querySelectorAll('pre, code, script, style, textarea, mjx-container, '
                        + 'mjx-assistive-mml, .MathJax').forEach(e => e.remove());
  return root.textContent;
}"""

MATH_JS = """() => {
  const math = [...document.querySelectorAll('.math')];
  return {total: math.length,
          raw: math.filter(e => !e.querySelector('mjx-container'))
                   .map(e => e.textContent.slice(0, 80)),
          containers: document.querySelectorAll('mjx-container').length};
}"""

WIDGETS_JS = """() => {
  const stateEl = document.querySelector(
      'script[type="application/vnd.jupyter.widget-state+json"]');
  const views = [...document.querySelectorAll(
      'script[type="application/vnd.jupyter.widget-view+json"]')];
  if (!stateEl) return {state: false, views: views.length, expected: 0, rendered: 0};
  const state = JSON.parse(stateEl.textContent).state || {};
  const expected = views.filter(v => JSON.parse(v.textContent).model_id in state);
  const rendered = expected.filter(v => {
    const sub = v.previousElementSibling;
    return sub && sub.classList.contains('widget-subarea')
           && sub.querySelector('.jupyter-widgets');
  });
  return {state: true, views: views.length, expected: expected.length,
          rendered: rendered.length};
}"""

IMAGES_JS = """() => [...document.images]
  .filter(img => img.getAttribute('src'))
  .map(img => ({src: img.currentSrc.slice(0, 100), complete: img.complete,
                width: img.naturalWidth}))"""


@dataclass
class PageReport:
    math: dict
    widgets: dict
    images: int
    animations: int


def check_page(page, probe, url: str, redirects: bool = False,
               loaded: bool = False) -> PageReport:
    """Load ``url`` and assert everything the module docstring promises; return counts.

    ``redirects``: the page is a meta-refresh redirect (the book's index.html); the page it
    leads to is checked. ``loaded``: the page is loaded already, ``probe`` attached since
    before it was (a page of ``shared_book_pages``).
    """
    if not loaded:
        page.goto(url, wait_until="load")
    if redirects:
        page.wait_for_url(lambda u: u.split("#")[0] != url)
        page.wait_for_load_state("load")
    # MathJax 3 typesets asynchronously after load; wait for its first pass.
    page.evaluate("async () => { if (window.MathJax && MathJax.startup && MathJax.startup.promise)"
                  " await MathJax.startup.promise; }")
    widgets = page.evaluate(WIDGETS_JS)
    if widgets["expected"]:
        page.wait_for_function(f"() => ({WIDGETS_JS})().rendered >= {widgets['expected']}",
                               timeout=30_000)
        widgets = page.evaluate(WIDGETS_JS)
    # Figures load lazily (book/_ext/lean_pages.py): fetch them all now, then check them.
    page.evaluate("() => document.querySelectorAll('img[loading=lazy]')"
                  ".forEach(i => { i.loading = 'eager'; })")
    page.wait_for_function("() => [...document.images].every(i => i.complete)")

    math = page.evaluate(MATH_JS)
    text = page.evaluate(VISIBLE_TEXT_JS)
    images = page.evaluate(IMAGES_JS)
    n_anim = play_animations(page)

    problems = probe.problems()
    if math["raw"]:
        problems.append(f"{len(math['raw'])} of {math['total']} math elements not typeset, "
                        f"e.g. {math['raw'][:3]}")
    leftovers = sorted({m.group(0) for m in RAW_TEX.finditer(text)})
    if leftovers:
        at = RAW_TEX.search(text).start()
        problems.append(f"raw TeX {leftovers} in the visible text: ...{text[at-60:at+60]!r}...")
    broken = [i["src"] for i in images if not i["complete"] or i["width"] == 0]
    if broken:
        problems.append(f"images that did not load: {broken}")
    if widgets["rendered"] < widgets["expected"]:
        problems.append(f"widget views rendered {widgets['rendered']} of {widgets['expected']}")
    if widgets["views"] and not widgets["state"]:
        problems.append(f"{widgets['views']} widget views but no saved widget state "
                        "(the notebook was executed without store_widget_state)")
    assert not problems, f"{url}:\n  " + "\n  ".join(problems)
    return PageReport(math, widgets, len(images), n_anim)


def play_animations(page) -> int:
    """Press Play on every matplotlib jshtml player; its frame must change. Returns the count."""
    players = page.locator("div.animation")
    n = players.count()
    for i in range(n):
        player = players.nth(i)
        player.scroll_into_view_if_needed()
        img = player.locator("img").first
        slider = player.locator("input.anim-slider")
        # Frames load as the player nears the viewport (book/_ext/lean_pages.py): the
        # player is built, and shows its first frame, once they have come.
        page.wait_for_function("(img) => !!img.getAttribute('src')", arg=img.element_handle(),
                               timeout=60_000)
        before = (img.get_attribute("src"), slider.input_value())
        player.locator("button[title='Play']").click()
        handle = img.element_handle()
        page.wait_for_function(
            "([img, slider, src, value]) => img.src !== src || slider.value !== value",
            arg=[handle, slider.element_handle(), before[0], before[1]], timeout=60_000)
        player.locator("button[title='Pause']").click()
    return n


PAGES = built_pages(BOOK_HTML)
#: The tests of one page share its load at 1280 px with test_a11y.py, test_browser_layout.py
#: and test_reading.py (``shared_book_pages``): under xdist they form one group
#: (tests/browser/conftest.py), run by one worker.
XDIST_GROUP_PARAM = "page_path"


@pytest.mark.parametrize("page_path", PAGES or [pytest.param(None, id="book-not-built")])
def test_book_page_offline(book_server, new_page, shared_book_pages, page_path):
    """Every page of the built book: offline, error-free, typeset, images, widgets, players.

    A page is read on its shared load at 1280 px (its probe attached before it loaded, so
    it holds everything the page did since, but axe-core's scan: see ``_OwnDoings``); a
    redirect (the book's index.html) is loaded on its own, to follow it."""
    assert page_path is not None, "no pages in _build/html"
    source = (BOOK_HTML / page_path).read_text(errors="replace")
    redirects = bool(re.search(r'<meta[^>]+http-equiv="refresh"', source, re.IGNORECASE))
    if redirects:
        page, probe = new_page()
        check_page(page, probe, book_server + page_path, redirects=True)
        return
    shared = shared_book_pages.get(page_path, 1280)
    check_page(shared.page, _OwnDoings(shared), shared.url, loaded=True)


class _OwnDoings:
    """The problems of a shared page that are the page's own: from its load until an
    axe-core scan (when test_a11y.py scanned it), and from now on, the checks of this
    module running (axe's own requests, made by the test, are not the page's)."""

    def __init__(self, shared):
        self.probe, self.now = shared.probe, shared.probe.mark()
        self.before_axe = shared.results.get("probe before axe")

    def problems(self) -> list[str]:
        if self.before_axe is None:
            return self.probe.problems()
        return self.probe.problems(end=self.before_axe) + self.probe.problems(start=self.now)


def test_raw_tex_detector():
    """The pattern catches what issue 11 found on ch1 and lets ordinary prose through."""
    for leftover in (r"$\dot P_y\cos\theta - \dot P_x", r"with c,\omega and", r"\begin{aligned}",
                     r"$$x$$", r"\(a\)"):
        assert RAW_TEX.search(leftover), leftover
    for prose in ("the bearing φ and the speed v", "costs 3 $ (a price)", "path C:/x", "a\\b"):
        assert not RAW_TEX.search(prose), prose


def test_book_has_pages():
    """The built book lists more than the index (guards the parametrisation above)."""
    if not PAGES:
        pytest.skip("the book is not built: run `make book`")
    assert "index.html" in PAGES and len(PAGES) > 3


def test_fixture_page_exercises_every_check(new_page, fixture_book):
    """On a page known to carry them, each element is present and passes the checks."""
    with static_server(fixture_book) as base:
        page, probe = new_page()
        report = check_page(page, probe, base + "book/book_page.html")
        # the saved VBox (one view) rendered with its slider and HTML children
        assert page.locator(".widget-subarea .widget-slider").count() == 1
        assert "static widget state" in page.locator(".widget-subarea .widget-html").inner_text()
        # its label "gain $k$" typeset by MathJax 3 through the MathJax 2 Hub shim
        page.wait_for_selector(".widget-subarea .widget-label mjx-container", timeout=60_000)
    assert report.math["total"] >= 3 and report.math["containers"] >= report.math["total"]
    assert report.widgets["state"] and report.widgets["expected"] >= 1
    assert report.images >= 2          # the figure and the animation's frame
    assert report.animations == 1


def test_fixture_page_uses_only_vendored_scripts(fixture_book):
    """The page references MathJax, require.js and the html-manager from the book itself,
    and only their entry points (Jupyter Book injects every .js it finds under a book-root
    _static folder into every page: none of the vendored tree may be injected that way)."""
    html = (fixture_book / "book" / "book_page.html").read_text()
    srcs = re.findall(r'<script[^>]*\bsrc="([^"]+)"', html)
    vendored = sorted(s.split("?")[0] for s in srcs if "/vendor/" in s)
    assert vendored == ["../_static/vendor/html-manager/embed-amd.js",
                        "../_static/vendor/mathjax/tex-mml-chtml.js",
                        "../_static/vendor/requirejs/require.js"]
    assert not [s for s in srcs if "://" in s], srcs


def _repository() -> tuple[str, str]:
    import yaml

    config = yaml.safe_load((ROOT / "_config.yml").read_text())
    url = config["repository"]["url"].rstrip("/")
    return url.split("github.com/", 1)[1], config["repository"].get("branch", "main")


NOTEBOOK_PAGES = [p for p in PAGES
                  if (BOOK_HTML / "_sources" / p.replace(".html", ".ipynb")).is_file()]


@pytest.mark.parametrize("page_path", NOTEBOOK_PAGES or [pytest.param(None, id="no-notebooks")])
def test_notebook_page_launch_buttons(page_path):
    """Every notebook page offers Binder and Colab, opening that notebook of the repository."""
    if page_path is None:
        pytest.skip("the built book has no notebook pages")
    repo, branch = _repository()
    notebook = page_path.replace(".html", ".ipynb")
    html = (BOOK_HTML / page_path).read_text()
    binder = f"https://mybinder.org/v2/gh/{repo}/{branch}?urlpath=lab/tree/{notebook}"
    colab = f"https://colab.research.google.com/github/{repo}/blob/{branch}/{notebook}"
    assert binder in html, f"{page_path}: no Binder button for {notebook}"
    assert colab in html, f"{page_path}: no Colab button for {notebook}"
