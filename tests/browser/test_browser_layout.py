"""Every page of the built book on a laptop (1280 px) and a phone (390 px).

Each page fails on:

* a caption whose number appears twice ("Table 4.2 Table 4.2 recomputed: ..."): Sphinx
  numbers captions, so the caption text must not repeat the number;
* a page wider than the viewport (the reader would scroll the page sideways): wide tables,
  code, widgets and figures scroll inside their own box (``book/_static/fl-layout.css``);
* a display equation cut off with no way to scroll to the rest: wider than its box, and no
  box around it scrolls.

Display equations that fit only by scrolling inside their box are allowed (the fallback)
and listed in the test's output, so that they can be broken over lines with ``aligned``.
"""

from __future__ import annotations

import re

import pytest
from browser_support import BOOK_HTML, built_pages

WIDTHS = (1280, 390)

CAPTIONS_JS = r"""() => [...document.querySelectorAll('.caption-number')].map(n => {
  const cap = n.closest('caption, figcaption, .caption, p, span.caption-text') || n.parentElement;
  return {number: n.textContent.trim(), text: cap.textContent.replace(/\s+/g, ' ').trim()};
})"""

WIDTH_JS = """() => {
  const vw = document.documentElement.clientWidth;
  const wide = [];
  if (document.documentElement.scrollWidth > vw + 1) {
    for (const e of document.querySelectorAll('main *, article *')) {
      const r = e.getBoundingClientRect();
      if (r.right > vw + 1 && r.width > 0) {
        // only the outermost offender of a subtree
        if (!wide.some(w => w.el.contains(e))) wide.push({el: e, right: Math.round(r.right)});
      }
    }
  }
  return {scrollWidth: document.documentElement.scrollWidth, viewport: vw,
          wide: wide.slice(0, 5).map(w => `${w.el.tagName.toLowerCase()}.${
            [...w.el.classList].join('.')} (right edge ${w.right} px)`)};
}"""

EQUATIONS_JS = """() => {
  const out = {cut: [], scroll: []};
  for (const m of document.querySelectorAll('mjx-container[display="true"]')) {
    const math = m.querySelector('mjx-math') || m;
    const r = math.getBoundingClientRect();
    if (r.width === 0) continue;
    let box = m, clip = null;
    while (box && box !== document.body) {
      const ox = getComputedStyle(box).overflowX;
      if (ox !== 'visible') { clip = box; break; }
      box = box.parentElement;
    }
    const label = (m.closest('.math, div.math')?.id || '') + ' ' +
                  (m.getAttribute('aria-label') || m.textContent).slice(0, 60);
    if (!clip) {
      if (r.right > document.documentElement.clientWidth + 1) out.cut.push(label);
      continue;
    }
    const cr = clip.getBoundingClientRect();
    const wider = r.right > cr.right + 1 || r.left < cr.left - 1;
    if (!wider) continue;
    const ox = getComputedStyle(clip).overflowX;
    if (ox === 'auto' || ox === 'scroll') out.scroll.push(label);
    else out.cut.push(label);
  }
  return out;
}"""


def doubled_captions(captions: list[dict]) -> list[str]:
    """Captions whose text repeats their own number after it."""
    bad = []
    for c in captions:
        number = re.search(r"(\d+(?:\.\d+)*)", c["number"])
        if not number:
            continue
        rest = c["text"].split(c["number"], 1)[-1]
        if re.search(r"(?<![\d.])" + re.escape(number.group(1)) + r"(?![\d])", rest) and \
                re.search(r"\b(Table|Figure|Fig\.?|Listing|Equation)\s+" +
                          re.escape(number.group(1)), rest, re.IGNORECASE):
            bad.append(c["text"][:100])
    return bad


def test_doubled_caption_detector():
    """The detector fails the issue's example and passes an ordinary caption."""
    assert doubled_captions([{"number": "Table 4.2",
                              "text": "Table 4.2 Table 4.2 recomputed: separation"}])
    assert not doubled_captions([{"number": "Table 4.2", "text": "Table 4.2 recomputed: "
                                  "ISE over 0-10 s (see Table 4.3)"}])


PAGES = built_pages(BOOK_HTML)
#: The tests of one page share its loads with test_a11y.py (``shared_book_pages``): under
#: xdist they form one group (tests/browser/conftest.py), run by one worker.
XDIST_GROUP_PARAM = "page_path"
EQUATIONS_THAT_SCROLL: dict[str, list[str]] = {}


@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize("page_path", PAGES or [pytest.param(None, id="book-not-built")])
def test_page_layout(shared_book_pages, page_path, width):
    """No doubled caption number, no sideways page scroll, no equation cut off."""
    if page_path is None:
        pytest.skip("the book is not built: run `make book`")
    source = (BOOK_HTML / page_path).read_text(errors="replace")
    if re.search(r'<meta[^>]+http-equiv="refresh"', source, re.IGNORECASE):
        pytest.skip("a redirect page")
    # The load test_a11y.py scanned, when it ran first (a scan leaves the first tab of each
    # panel group shown and the page at its top, as loaded, its live panels drawn).
    page = shared_book_pages.get(page_path, width).page
    page.evaluate("async () => { if (window.MathJax && MathJax.startup && MathJax.startup.promise)"
                  " await MathJax.startup.promise; }")
    # Figures load lazily (book/_ext/lean_pages.py): fetch them all now, then check them.
    page.evaluate("() => document.querySelectorAll('img[loading=lazy]')"
                  ".forEach(i => { i.loading = 'eager'; })")
    page.wait_for_function("() => [...document.images].every(i => i.complete)")
    problems = []
    doubled = doubled_captions(page.evaluate(CAPTIONS_JS))
    if doubled:
        problems.append(f"caption numbers printed twice: {doubled}")
    size = page.evaluate(WIDTH_JS)
    if size["scrollWidth"] > size["viewport"] + 1:
        problems.append(f"page {size['scrollWidth']} px wide in a {size['viewport']} px "
                        f"viewport; widest elements: {size['wide']}")
    eq = page.evaluate(EQUATIONS_JS)
    if eq["cut"]:
        problems.append(f"display equations cut off with no way to scroll: {eq['cut'][:5]}")
    if eq["scroll"]:
        EQUATIONS_THAT_SCROLL[f"{page_path} @ {width}px"] = eq["scroll"]
        print(f"{page_path} @ {width} px: {len(eq['scroll'])} display equations scroll "
              f"inside their box: {eq['scroll'][:3]}")
    assert not problems, f"{page_path} at {width} px:\n  " + "\n  ".join(problems)
