"""Every page of the built book scanned with axe-core (WCAG 2.0 and 2.1, levels A and AA).

In the manner of pydata-sphinx-theme's own ``tests/test_a11y.py``: the built pages are
served locally, axe-core (vendored from the npm registry with a pinned hash by
``tools/vendor_assets.py``, never from a CDN) is injected into each page, and the scan must
find no violation. Unlike the theme's test, the whole page is scanned (side bars, header
and footer included: a reader meets them too), at a laptop's 1280 px and a phone's 390 px,
and only after every live panel has drawn its first run (a panel's controls and figures
are built by its script, so a scan before that would miss them).

A failure names, for each violation, the rule, its impact, the page, the width and the
first offending elements (CSS selector and an excerpt of the HTML).

Automated rules find only part of what matters (``book/accessibility.md`` lists what was
checked by hand). A passing scan means the common, testable faults are absent.

The figures' text alternatives get a test of their own: axe accepts any non-empty ``alt``,
and Sphinx writes an image's file name when it has none (``../_images/8274f467....png``),
which a screen reader would read out.
"""

from __future__ import annotations

import re
from collections.abc import Callable

import pytest
from browser_support import BOOK_HTML, ROOT, built_pages, require

AXE = ROOT / "book" / "_static" / "vendor" / "axe-core" / "axe.min.js"
TAGS = ["wcag2a", "wcag2aa", "wcag21a", "wcag21aa"]
WIDTHS = (1280, 390)
#: How many offending elements a failure lists per rule.
SHOWN = 4

#: The pages of the last build, less redirects (the root index.html only forwards the
#: reader to the first page, which is scanned on its own).
PAGES = [p for p in built_pages(BOOK_HTML)
         if 'http-equiv="refresh"' not in (BOOK_HTML / p).read_text(errors="replace")[:2000]
         .lower()]
#: The tests of one page share its loads and scans (``scans``, with test_browser_layout.py):
#: under xdist they form one group (tests/browser/conftest.py), run by one worker.
XDIST_GROUP_PARAM = "page_name"

#: Wait until every live panel of the page has drawn (or reported) its first run. A panel in
#: a tab that is not shown starts only when its tab is selected: each such tab is selected
#: in turn, its pane is scanned on its own (``AXE_RUN_JS`` with the pane as context), and
#: the first tab of the group is selected again before the whole page is scanned.
WAIT_PANELS_JS = """async (panels) => {
  for (const p of panels) {
    p.scrollIntoView({block: 'center'});
    const t0 = performance.now();
    while (Number(p.dataset.renders || 0) < 1 && p.dataset.state !== 'error') {
      if (performance.now() - t0 > 120000) return 'a live panel never drew';
      await new Promise(r => setTimeout(r, 50));
    }
  }
  return '';
}"""
VISIBLE_PANELS_JS = """() => [...document.querySelectorAll('.fl-live')]
  .filter(p => !p.closest('[hidden]'))"""
#: ``[group index, tab index]`` of every tab but the first of each live-panel group.
OTHER_TABS_JS = """() => [...document.querySelectorAll('.fl-live-group')].flatMap((g, i) =>
  [...g.querySelectorAll(':scope > .fl-live-tabs > [role=tab]')].slice(1)
    .map((_t, j) => [i, j + 1]))"""
SELECT_TAB_JS = """([g, t]) => {
  const group = document.querySelectorAll('.fl-live-group')[g];
  group.querySelectorAll(':scope > .fl-live-tabs > [role=tab]')[t].click();
  return group.querySelectorAll(':scope > [role=tabpanel]')[t];
}"""

AXE_RUN_JS = """async ([context, tags]) => {
  // the page marks its scroll boxes on the next animation frame after a change
  await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)));
  const r = await axe.run(context || document, {runOnly: {type: 'tag', values: tags},
                                                resultTypes: ['violations']});
  return r.violations.map(v => ({id: v.id, impact: v.impact, help: v.help,
    nodes: v.nodes.map(n => ({target: n.target.join(' '), html: n.html.slice(0, 160),
                              summary: (n.failureSummary || '').split('\\n').slice(1, 2)
                                        .join(' ').trim()}))}));
}"""

#: Every <img> of the page that shows content, with its alternative text.
IMAGES_JS = """() => [...document.querySelectorAll('main img, article img')]
  .filter(i => i.getAttribute('role') !== 'presentation' && i.getAttribute('alt') !== '')
  .map(i => ({id: i.id, src: (i.getAttribute('src') || '').slice(0, 80),
              alt: i.getAttribute('alt'), label: i.getAttribute('aria-label')}))"""


def format_violations(violations: list[dict], page: str, width: int) -> str:
    """One line per rule (id, impact, count, page, width), then its first elements."""
    lines = []
    for v in violations:
        lines.append(f"{v['id']} ({v['impact']}, {len(v['nodes'])} elements) on {page} at "
                     f"{width} px: {v['help']}")
        for n in v["nodes"][:SHOWN]:
            lines.append(f"    {n['target']}: {n['html']}" + (f"  -- {n['summary']}"
                                                              if n["summary"] else ""))
        if len(v["nodes"]) > SHOWN:
            lines.append(f"    ... and {len(v['nodes']) - SHOWN} more")
    return "\n".join(lines)


def scan(page, url: str) -> list[dict]:
    """axe-core's violations on the page (``url``) just loaded, once its live panels have
    drawn (every tab)."""
    page.evaluate("async () => { if (window.MathJax?.startup?.promise) "
                  "await MathJax.startup.promise; }")
    page.add_script_tag(path=str(AXE))
    violations: list[dict] = []

    def wait_panels(where: str) -> None:
        panels = page.evaluate_handle(VISIBLE_PANELS_JS)
        stuck = page.evaluate(WAIT_PANELS_JS, panels)
        assert not stuck, f"{url} ({where}): {stuck} within 120 s (engine and first run)"

    wait_panels("first tabs")
    others = page.evaluate(OTHER_TABS_JS)
    for g, t in others:
        pane = page.evaluate_handle(SELECT_TAB_JS, [g, t])
        wait_panels(f"panel group {g + 1}, tab {t + 1}")
        for v in page.evaluate(AXE_RUN_JS, [pane, TAGS]):
            v["help"] += f" [panel group {g + 1}, tab {t + 1}]"
            violations.append(v)
    for g in sorted({g for g, _t in others}):
        page.evaluate_handle(SELECT_TAB_JS, [g, 0])
    wait_panels("first tabs again")
    page.evaluate("() => window.scrollTo(0, 0)")
    return page.evaluate(AXE_RUN_JS, [None, TAGS]) + violations


def looks_like_latex(text: str | None) -> bool:
    """True for an alternative text that holds LaTeX source (``\\omega``), read letter by
    letter; a caption's mathematics must reach the alt as text (book/_ext/a11y_book.py)."""
    return bool(text and re.search(r"\\[A-Za-z]{2,}", text))


def looks_like_file_name(text: str | None) -> bool:
    """True for an alternative text that is an image's address or file name."""
    if not text:
        return False
    t = text.strip()
    return bool(re.search(r"\.(png|jpe?g|gif|svg|webp)$", t, re.I) or "/_images/" in t
                or re.fullmatch(r"[0-9a-f]{16,}", t))


def test_file_name_detector():
    assert looks_like_file_name("../_images/8274f467aa.png")
    assert looks_like_file_name("8274f467aa0b1c2d3e4f")
    assert not looks_like_file_name("Paths of the leader and three followers")


@pytest.fixture
def scans(shared_book_pages, page_name) -> Callable[[int], tuple]:
    """``scans(width) -> (page, violations)``: ``page_name`` loaded at ``width`` px (1280 x
    900, 390 x 844: ``SHARED_HEIGHTS``) and scanned once (``shared_book_pages``: the page
    stays open, live panels drawn, for
    every test of this page that reads it, here and in test_browser_layout.py)."""
    require(PAGES, "the book is not built: run `make book` before the browser tests")

    def scan_at(width: int) -> tuple:
        shared = shared_book_pages.get(page_name, width)
        if "axe" not in shared.results:
            require(AXE.is_file(), "axe-core is not vendored: run `make vendor`")
            # what the page did until now is its own; axe's fetches are the test's (its
            # preload of the style sheets asks for an @import by the page's address)
            shared.results["probe before axe"] = shared.probe.mark()
            shared.results["axe"] = scan(shared.page, shared.url)
        return shared.page, shared.results["axe"]

    return scan_at


@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize("page_name", PAGES or ["(no build)"])
def test_axe_core(scans, page_name, width):
    """No axe-core violation of the WCAG 2.0/2.1 A and AA rules, live panels drawn."""
    _page, violations = scans(width)
    assert not violations, "axe-core violations:\n" + format_violations(violations, page_name,
                                                                          width)


@pytest.mark.parametrize("page_name", PAGES or ["(no build)"])
def test_images_described(scans, page_name):
    """Every content image (figures, animation frames) has a text alternative that is
    neither empty, nor its file name, nor LaTeX source (read at 1280 px, on the page
    test_axe_core scanned: the scan changes no image, and every live panel has drawn by
    then)."""
    page, _violations = scans(WIDTHS[0])
    bad = [i for i in page.evaluate(IMAGES_JS)
           if not ((i["alt"] or "").strip() or (i["label"] or "").strip())
           or looks_like_file_name(i["alt"]) or looks_like_latex(i["alt"])]
    assert not bad, f"{page_name}: {len(bad)} images without a real text alternative:\n  " + \
        "\n  ".join(f"{i['id'] or i['src']}: alt={i['alt']!r}" for i in bad[:8])
