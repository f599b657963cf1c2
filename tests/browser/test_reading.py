"""The built book as a student reads it: navigation, tables, search, tap targets.

* The table of contents opens from the visible button, by tap on a 390 px phone and by
  click at 1280 px, and leads to a chapter page.
* No page shows a Markdown table as text: no ``|---|`` rule in the rendered text outside
  code cells' source (a printed table in an output counts: the reader sees it).
* Searching "Routh", "string stability" and "chattering" lists a chapter page first (the
  API reference after the prose: ``book/_ext/search_scorer.js``).
* At 390 px no equation number covers its equation.
* At 390 px no inline code runs past the screen's edge (a long literal wraps inside itself).
* At 390 px every button, toggle and navigation link is at least 44 x 44 px (WCAG 2.5.5):
  inline links inside sentences are exempt, as WCAG exempts them.
* No page downloads more than 3 MB before the reader scrolls, at 1280 px or at 390 px
  (bytes of every response until the network is idle; ``benchmarks/page_weight.py`` prints
  them per file). A byte count, the same on every machine. The GitHub icon does not fetch
  Font Awesome's brands webfont, and the solid icon font served is cut to the book's icons:
  every icon a page draws has its glyph in it.

Each page is loaded twice, once at 1280 x 900 px and once at 390 x 844 px, each in a fresh
browser context (so the byte count starts from an empty cache), until the network is idle:
the loads of ``shared_book_pages``, which test_a11y.py scans and test_browser_layout.py
reads too (one load of a page per width for all of them). The byte counts are those of
that first load, taken before any check ran; the other checks read the page as they find
it (live panels drawn, every image loaded, the first tab of each panel group shown), and
none of them needs it untouched.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import pytest
from browser_support import BOOK_HTML, PAGE_WEIGHT_LIMIT, SHARED_HEIGHTS, built_pages, require

PAGES = [p for p in built_pages(BOOK_HTML)
         if 'http-equiv="refresh"' not in (BOOK_HTML / p).read_text(errors="replace")[:2000]
         .lower()]
CONTENT = [p for p in PAGES if p not in ("genindex.html", "search.html", "py-modindex.html")]
#: Every page, the content pages first and in the same order: pytest groups the tests of one
#: page by the page's index in its parameter list, so it must be the same in every list.
WEIGHED = CONTENT + [p for p in PAGES if p not in CONTENT]
PIPE_RULE = re.compile(r"\|\s*:?-{3,}:?\s*(\|\s*:?-{3,}:?\s*)*\|")
TAP = 44
#: The tests of one page share its two loads (``laptop``, ``phone``): under xdist they form
#: one group (tests/browser/conftest.py), run by one worker.
XDIST_GROUP_PARAM = "page_name"

#: The page's visible text, without the source of code cells, code in prose, scripts.
TEXT_JS = """() => {
  const copy = document.querySelector('main, article, body').cloneNode(true);
  copy.querySelectorAll('.cell_input, code, script, style, .highlight-python, '
                        + '.highlight-ipython3, .highlight-default, .highlight-text')
      .forEach(e => e.remove());
  return copy.textContent;
}"""

#: Buttons, toggles and navigation links that are shown, with their size.
TARGETS_JS = """() => {
  const sel = ['button', 'summary', 'a.btn', '.bd-sidenav a', '.bd-toc-nav a',
               '.prev-next-area a', '.anim-buttons button', 'input[type=range]'].join(', ');
  return [...document.querySelectorAll(sel)].filter(e => {
    if (e.closest('.fl-live, dialog:not([open]), [hidden]')) return false;
    const r = e.getBoundingClientRect(), cs = getComputedStyle(e);
    return r.width > 0 && r.height > 0 && cs.visibility !== 'hidden' && cs.display !== 'none';
  }).map(e => {
    const r = e.getBoundingClientRect();
    return {what: e.tagName.toLowerCase() + '.' + [...e.classList].join('.') + ' "' +
                  (e.getAttribute('aria-label') || e.textContent).trim().slice(0, 40) + '"',
            w: Math.round(r.width), h: Math.round(r.height)};
  });
}"""


#: Display equations whose number overlaps the typeset equation.
EQNO_JS = """() => [...document.querySelectorAll('div.math')].flatMap(d => {
  const n = d.querySelector('span.eqno'), m = d.querySelector('mjx-container');
  if (!n || !m) return [];
  const a = n.getBoundingClientRect(), b = (m.querySelector('mjx-math') || m)
    .getBoundingClientRect();
  const overlap = a.left < b.right && b.left < a.right && a.top < b.bottom && b.top < a.bottom;
  return overlap && a.width > 0 ? [n.textContent.trim() + ' ' + (d.id || '')] : [];
})"""


#: Inline code of the article that reaches past the screen's right edge, unless a box
#: around it scrolls sideways (tables and code blocks scroll by design, fl-layout.css).
#: The page itself may not be wider than the screen (test_browser_layout.py) while such
#: code is cut off at the edge of the article: this catches that.
CUT_CODE_JS = """() => [...document.querySelectorAll('.bd-article code')].filter(c => {
  for (let e = c.parentElement; e && e !== document.body; e = e.parentElement) {
    const ox = getComputedStyle(e).overflowX;
    if (ox === 'auto' || ox === 'scroll') return false;
  }
  const r = c.getBoundingClientRect();
  return r.width > 0 && r.right > document.documentElement.clientWidth + 1;
}).map(c => `${c.textContent.trim().slice(0, 60)} (${Math.round(c.getBoundingClientRect().width)}`
            + ' px wide)')"""


def raw_tables(text: str) -> list[str]:
    """The Markdown table rules (``|---|---:|``) in a text, with a little context."""
    out = []
    for m in PIPE_RULE.finditer(text):
        out.append(text[max(0, m.start() - 60):m.end() + 20].replace("\n", " "))
    return out


def test_raw_table_detector():
    assert raw_tables("| a | b |\n|---|---:|\n| 1 | 2 |")
    assert raw_tables("x | metric | ISM | |---|---:| y")
    assert not raw_tables("a | b, and a rule ---- alone")


def _need_build():
    require(PAGES, "the book is not built: run `make book` before the browser tests")


@pytest.mark.parametrize("width", (1280, 390))
def test_table_of_contents_opens_and_leads_to_a_chapter(browser, book_server, width):
    _need_build()
    phone = width < 992
    ctx = browser.new_context(viewport={"width": width, "height": 900}, has_touch=phone,
                              is_mobile=phone, service_workers="block")
    try:
        page = ctx.new_page()
        page.goto(book_server + "book/intro.html", wait_until="load")
        toggle = page.locator(".bd-header-article .primary-toggle")
        assert toggle.is_visible(), "the table-of-contents button is not shown"
        sidebar = page.locator("#pst-primary-sidebar")
        if phone:
            assert not page.locator(".bd-sidenav").first.is_visible(), \
                "at 390 px the table of contents should start closed"
            toggle.tap()
            page.wait_for_selector("#pst-primary-sidebar-modal[open]", timeout=10_000)
            scope = page.locator("#pst-primary-sidebar-modal")
        else:
            assert sidebar.is_visible(), "at 1280 px the table of contents starts open"
            toggle.click()
            page.wait_for_function("() => !document.querySelector('#pst-primary-sidebar')"
                                   ".checkVisibility({visibilityProperty: true})",
                                   timeout=10_000)
            toggle.click()
            page.wait_for_function("() => document.querySelector('#pst-primary-sidebar')"
                                   ".checkVisibility({visibilityProperty: true})",
                                   timeout=10_000)
            scope = sidebar
        links = scope.locator(".bd-sidenav a", has_text="PID")
        # the chapter-3 sections are collapsed under their chapter: open it first
        if not links.first.is_visible():
            # the summary's clickable part is its chevron (the summary itself is 0 px high)
            summary = scope.locator("summary[aria-label*='controllers'] .toctree-toggle").first
            summary.tap() if phone else summary.click()
        link = links.first
        assert link.is_visible(), "the PID chapter is not listed in the open table of contents"
        link.tap() if phone else link.click()
        page.wait_for_url(re.compile(r"ch3-3-pid\.html"), timeout=30_000)
    finally:
        ctx.close()


@dataclass
class View:
    """One fresh load of a page at one viewport: the page (left open for the checks that
    read it), the bytes of each response until the network was idle, every request."""

    page: object
    sizes: dict[str, int]
    requested: list[str]


LAPTOP = {"width": 1280, "height": SHARED_HEIGHTS[1280]}
PHONE = {"width": 390, "height": SHARED_HEIGHTS[390]}


def _view(shared_book_pages, page_name: str, viewport: dict) -> View:
    shared = shared_book_pages.get(page_name, viewport["width"], viewport["height"])
    return View(shared.page, shared.sizes, shared.requested)


@pytest.fixture
def laptop(shared_book_pages, page_name) -> View:
    """``page_name`` loaded once at 1280 x 900 px (fresh context), network idle."""
    _need_build()
    return _view(shared_book_pages, page_name, LAPTOP)


@pytest.fixture
def phone(shared_book_pages, page_name) -> View:
    """``page_name`` loaded once at 390 x 844 px (fresh context), network idle."""
    _need_build()
    return _view(shared_book_pages, page_name, PHONE)


@pytest.mark.parametrize("page_name", WEIGHED or ["(no build)"], scope="module")
def test_page_weight_before_scrolling(laptop, phone, book_server, page_name):
    limit = PAGE_WEIGHT_LIMIT
    heavy = {}
    for width, view in ((LAPTOP["width"], laptop), (PHONE["width"], phone)):
        sizes = view.sizes
        if sum(sizes.values()) > limit:
            top = sorted(sizes.items(), key=lambda kv: -kv[1])[:4]
            heavy[width] = (sum(sizes.values()), [(u.removeprefix(book_server), b)
                                                  for u, b in top])
    assert not heavy, (f"{page_name} downloads more than {limit / 1e6:.1f} MB "
                       f"before scrolling: {heavy}")


def test_icons_draw_without_the_font_awesome_script(new_page, book_server):
    """The theme's icons are drawn by its stylesheet and the vendored webfonts (the 1.5 MB
    script is left out by book/_templates/static/webpack-macros.html); the GitHub icon, the
    one glyph of the brands webfont, is drawn from its outline as a mask (fl-layout.css), so
    that font is never fetched; and a page other than the search page does not load the
    search index."""
    _need_build()
    page, probe = new_page()
    requested = []
    page.on("request", lambda r: requested.append(r.url))
    page.goto(book_server + "book/intro.html", wait_until="networkidle")
    icons = page.evaluate("""async () => {
      await document.fonts.ready;
      return [...document.querySelectorAll('i.fa-solid, i.fas, i.fab, i.fa-brands')]
        .filter(i => i.getBoundingClientRect().width > 0)
        .map(i => {
          const b = getComputedStyle(i, '::before');
          return {cls: i.className, before: b.content, font: getComputedStyle(i).fontFamily,
                  mask: b.maskImage || b.webkitMaskImage, w: parseFloat(b.width),
                  h: parseFloat(b.height), paint: b.backgroundColor,
                  color: getComputedStyle(i).color};
        });
    }""")
    glyphs = [i for i in icons if "fa-github" not in i["cls"]]
    github = [i for i in icons if "fa-github" in i["cls"]]
    assert glyphs, "no visible theme icon on the page"
    blank = [i for i in glyphs if i["before"] in ("none", "normal", '""')]
    assert not blank, f"icons with no glyph: {blank}"
    assert all("Font Awesome 6" in i["font"] for i in glyphs), glyphs
    assert github, "no visible GitHub icon in the header"
    for i in github:
        assert i["mask"].startswith('url("data:image/svg+xml') and i["w"] > 8 and i["h"] > 8, i
        assert i["paint"] == i["color"], f"the GitHub icon is not in the text colour: {i}"
    # the solid icon font has loaded (the cut one: the theme's full face, declared too, stays
    # unloaded, so document.fonts.check() of the family is false by design)
    assert page.evaluate("() => [...document.fonts].some(f => f.family.includes("
                         "'Font Awesome 6 Free') && f.weight === '900' && "
                         "f.status === 'loaded')")
    assert not [u for u in requested if "fontawesome.js" in u or "searchindex.js" in u
                or "fa-brands" in u]
    assert not probe.problems(), probe.problems()


#: The characters every ``::before`` and ``::after`` of the page draws in the solid icon
#: font (Font Awesome 6 Free, weight 900), shown or not.
ICON_CHARS_JS = """() => {
  const out = new Set();
  for (const e of document.querySelectorAll('body *')) {
    for (const pseudo of ['::before', '::after']) {
      const cs = getComputedStyle(e, pseudo);
      if (!cs.fontFamily.includes('Font Awesome 6 Free') || cs.fontWeight !== '900') continue;
      const m = /^"(.*)"$/.exec(cs.content);
      if (m) for (const ch of m[1]) out.add(ch.codePointAt(0));
    }
  }
  return [...out];
}"""


@pytest.fixture(scope="module")
def icon_font_codepoints() -> set[int]:
    """The code points of the solid icon font the book serves (lean_pages cuts it)."""
    from fontTools.ttLib import TTFont

    font = BOOK_HTML / "_static" / "fl-fa-solid.woff"
    require(font.is_file(), "no cut icon font in the build (make book)")
    return set(TTFont(str(font)).getBestCmap())


@pytest.mark.parametrize("page_name", CONTENT or ["(no build)"], scope="module")
def test_every_icon_has_its_glyph(laptop, page_name, icon_font_codepoints):
    """The icon font is cut to the icons the book uses (book/_ext/lean_pages.py): every icon
    a page draws in it, shown or not, has its glyph there, and the full font is not fetched."""
    drawn = {c for c in laptop.page.evaluate(ICON_CHARS_JS) if 0xE000 <= c <= 0xF8FF}
    assert drawn, f"{page_name}: no icon drawn in the solid icon font"
    missing = sorted(hex(c) for c in drawn - icon_font_codepoints)
    assert not missing, f"{page_name}: icons whose glyph the cut font lacks: {missing}"
    assert not [u for u in laptop.requested if "fa-solid-900" in u], laptop.requested


@pytest.mark.parametrize("page_name", CONTENT or ["(no build)"], scope="module")
def test_no_markdown_table_shown_as_text(laptop, page_name):
    found = raw_tables(laptop.page.evaluate(TEXT_JS))
    assert not found, f"{page_name}: {len(found)} Markdown tables shown as text:\n  " + \
        "\n  ".join(found[:5])


@pytest.mark.parametrize("query", ["Routh", "string stability", "chattering"])
def test_search_lists_a_chapter_first(new_page, book_server, query):
    _need_build()
    page, _probe = new_page()
    page.goto(book_server + "search.html?q=" + query.replace(" ", "+"), wait_until="load")
    page.wait_for_function("() => document.querySelectorAll('#search-results li').length > 0"
                           " || /did not match|no documents/i.test("
                           "document.querySelector('#search-results')?.textContent || '')",
                           timeout=60_000)
    hrefs = page.evaluate("() => [...document.querySelectorAll('#search-results li a')]"
                          ".map(a => a.getAttribute('href'))")
    assert hrefs, f"searching {query!r} found nothing"
    first = hrefs[0]
    assert re.match(r"(\.\./)?(notebooks|book)/ch", first), \
        f"searching {query!r}: the first result is {first!r}, not a chapter page " \
        f"(first five: {hrefs[:5]})"


@pytest.mark.parametrize("page_name", CONTENT or ["(no build)"], scope="module")
def test_tap_targets_on_a_phone(phone, page_name):
    small = [t for t in phone.page.evaluate(TARGETS_JS) if t["w"] < TAP or t["h"] < TAP]
    kinds = {}
    for t in small:
        kinds.setdefault(t["what"], t)
    assert not small, f"{page_name}: {len(small)} tap targets under {TAP} x {TAP} px at " \
        "390 px:\n  " + "\n  ".join(f"{t['what']}: {t['w']} x {t['h']}"
                                     for t in list(kinds.values())[:12])


@pytest.mark.parametrize("page_name", CONTENT or ["(no build)"], scope="module")
def test_equation_numbers_clear_of_equations_on_a_phone(phone, page_name):
    page = phone.page
    page.evaluate("async () => { if (window.MathJax?.startup?.promise) "
                  "await MathJax.startup.promise; }")
    covered = page.evaluate(EQNO_JS)
    assert not covered, f"{page_name}: equation numbers over their equation at 390 px: " \
        + ", ".join(covered[:8])


@pytest.mark.parametrize("page_name", CONTENT or ["(no build)"], scope="module")
def test_inline_code_wraps_on_a_phone(phone, page_name):
    """A long inline literal (a module path) breaks inside itself at 390 px rather than
    running past the screen's edge (fl-a11y.css lets Sphinx's ``span.pre`` wrap)."""
    cut = phone.page.evaluate(CUT_CODE_JS)
    assert not cut, f"{page_name}: inline code past the right edge at 390 px: " \
        + "; ".join(cut[:6])
