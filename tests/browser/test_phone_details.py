"""Phone details at 390 px (issue 27, item 10), on the built book.

* A solution's header opens the solution: sphinx-exercise writes "Solution to Exercise
  3.6" with a link to the exercise inside sphinx-togglebutton's toggle; a tap on the
  words must open the solution (and a second tap close it), not jump to the exercise.
  By keyboard too: Enter on the link.
* Captions and tables fit or scroll: every table, table caption and figure caption of a
  content page either lies within the screen or sits in a box that does and scrolls
  sideways (``overflow-x`` auto or scroll), so no part of it is cut off.
* Animation text is at least 10 px: each player states the height of its smallest text
  in its frames' pixels (``data-min-text-px``, from ``animation.min_text_px``); shown
  ``clientWidth / naturalWidth`` times its frames' size, that text is at least 10 px high,
  and a player wider than the screen scrolls in a box that fits it.
"""

from __future__ import annotations

import re

import pytest
from browser_support import BOOK_HTML, built_pages

PHONE = {"width": 390, "height": 844}
#: The checks that only read a page (captions and tables, players) read the 390 x 844 px load
#: test_a11y.py scanned and test_browser_layout.py read (``shared_book_pages``): under xdist
#: the tests of one page form one group (tests/browser/conftest.py), run by one worker. That
#: context is not a touch screen (no ``is_mobile``): with the book's ``width=device-width``
#: viewport the layout is the same (every table, caption and player at the same place, size
#: and overflow on every content page, the day the loads were shared); the solution's tap
#: needs a touch screen and keeps its own load.
XDIST_GROUP_PARAM = "page_path"
CONTENT = [p for p in built_pages(BOOK_HTML)
           if (p.startswith("notebooks/") or p.startswith("book/"))
           and not p.startswith("book/api")] if BOOK_HTML.is_dir() else []
SOLUTION_PAGES = [p for p in CONTENT
                  if 'class="solution' in (BOOK_HTML / p).read_text(errors="replace")]
PLAYER_PAGES = [p for p in CONTENT
                if 'class="animation"' in (BOOK_HTML / p).read_text(errors="replace")]


#: Resolves once MathJax has typeset the page, its fonts have loaded and two animation frames
#: have been drawn (the page marks its scroll boxes on the next frame after a change).
SETTLED_JS = """async () => {
  if (window.MathJax?.startup?.promise) await MathJax.startup.promise;
  await document.fonts.ready;
  await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)));
}"""
#: A hang bound on a toggle's transition (no verdict on speed: the wait ends when it is done).
TOGGLE_BOUND_MS = 30_000


def _phone(browser):
    ctx = browser.new_context(viewport=PHONE, has_touch=True, is_mobile=True,
                              service_workers="block")
    page = ctx.new_page()
    page.set_default_timeout(120_000)
    return ctx, page


@pytest.mark.parametrize("page_path", SOLUTION_PAGES[:3] or ["(none)"])
def test_solution_header_opens_the_solution(browser, book_server, page_path):
    if page_path == "(none)":
        pytest.skip("no page with a solution in this build")
    ctx, page = _phone(browser)
    try:
        page.goto(book_server + page_path, wait_until="load")
        sol = page.locator(".solution.toggle").first
        link = sol.locator(":scope > .admonition-title a[href]").first
        assert link.count() == 1, f"{page_path}: the solution's header has no link"
        body = sol.locator(":scope > section, :scope > :not(.admonition-title)").first
        link.scroll_into_view_if_needed()
        url = page.url
        assert not body.is_visible(), f"{page_path}: the solution starts open"
        link.tap()
        # the toggle's own transition: waited for until it ends (or the bound, on a hang)
        assert _becomes(body, "visible"), \
            f"{page_path}: a tap on the header did not open the solution"
        assert page.url == url, f"{page_path}: the tap went to {page.url}"
        link.tap()
        assert _becomes(body, "hidden"), f"{page_path}: a second tap did not close it"
        link.focus()
        page.keyboard.press("Enter")
        assert _becomes(body, "visible") and page.url == url, \
            f"{page_path}: Enter on the header's link did not open the solution"
    finally:
        ctx.close()


def _becomes(locator, state: str) -> bool:
    """Whether ``locator`` reaches ``state`` ("visible", "hidden") within the hang bound."""
    try:
        locator.wait_for(state=state, timeout=TOGGLE_BOUND_MS)
    except Exception:  # noqa: BLE001 - playwright's TimeoutError: the verdict is the caller's
        return False
    return True


FIT_JS = """() => {
  const W = document.documentElement.clientWidth;
  const within = (r) => r.left >= -1 && r.right <= W + 1;
  const scroller = (e) => {
    for (let p = e.parentElement; p && p !== document.body; p = p.parentElement) {
      const o = getComputedStyle(p).overflowX;
      if (o !== 'visible') return /(auto|scroll)/.test(o) ? p : 'clipped:' + p.className;
    }
    return null;
  };
  const out = [];
  for (const e of document.querySelectorAll(
      '.bd-article table, .bd-article caption, .bd-article figcaption')) {
    const r = e.getBoundingClientRect();
    if (!r.width || within(r)) continue;
    const own = /(auto|scroll)/.test(getComputedStyle(e).overflowX) && e.tagName === 'TABLE';
    const s = own ? e : scroller(e);
    const fits = s && typeof s !== 'string' && within(s.getBoundingClientRect());
    if (!fits) out.push(`${e.tagName} "${e.textContent.trim().slice(0, 50)}" spans `
                        + `${Math.round(r.left)}..${Math.round(r.right)} px; box: ${s}`);
  }
  return out;
}"""


@pytest.mark.parametrize("page_path", CONTENT or ["(none)"])
def test_captions_and_tables_fit_or_scroll(shared_book_pages, page_path):
    if page_path == "(none)":
        pytest.skip("the book is not built")
    page = shared_book_pages.get(page_path, PHONE["width"], PHONE["height"]).page
    page.evaluate(SETTLED_JS)   # MathJax, the fonts and the scroll-box marking
    bad = page.evaluate(FIT_JS)
    assert not bad, f"{page_path} at 390 px: cut off:\n  " + "\n  ".join(bad[:8])


PLAYER_JS = """(box) => {
  const img = box.querySelector('img');
  const W = document.documentElement.clientWidth;
  const b = box.getBoundingClientRect();
  return {px: box.dataset.minTextPx === undefined ? null : Number(box.dataset.minTextPx),
          natural: img.naturalWidth, shown: img.clientWidth, boxLeft: b.left, boxRight: b.right,
          W, overflow: getComputedStyle(box).overflowX,
          scrolls: box.scrollWidth > box.clientWidth + 1};
}"""


@pytest.mark.parametrize("page_path", PLAYER_PAGES or ["(none)"])
def test_animation_text_at_least_10px(shared_book_pages, page_path):
    if page_path == "(none)":
        pytest.skip("no animation player in this build")
    html = (BOOK_HTML / page_path).read_text(errors="replace")
    if not re.search(r'class="animation" data-min-text-px=', html):
        pytest.skip(f"{page_path}: its players predate data-min-text-px: re-execute the "
                    "notebook (make execute) and rebuild")
    page = shared_book_pages.get(page_path, PHONE["width"], PHONE["height"]).page
    try:
        problems = []
        for i, box in enumerate(page.locator(".animation").all()):
            box.scroll_into_view_if_needed()
            page.wait_for_function("(b) => b.querySelector('img')?.naturalWidth > 0",
                                   arg=box.element_handle())
            page.evaluate(SETTLED_JS)
            p = page.evaluate(PLAYER_JS, box.element_handle())
            where = f"{page_path} player {i}"
            if p["px"] is None:
                problems.append(f"{where}: no data-min-text-px")
                continue
            text = p["px"] * p["shown"] / p["natural"]
            if text < 10.0:
                problems.append(f"{where}: smallest text {text:.1f} px (frames "
                                f"{p['natural']} px shown {p['shown']} px, text "
                                f"{p['px']} px in the frames)")
            if p["boxLeft"] < -1 or p["boxRight"] > p["W"] + 1:
                problems.append(f"{where}: the player's box spans {p['boxLeft']:.0f}.."
                                f"{p['boxRight']:.0f} px on a {p['W']} px screen")
            if p["scrolls"] is False and p["shown"] > p["W"]:
                problems.append(f"{where}: wider than the screen and does not scroll")
            elif p["shown"] > p["boxRight"] - p["boxLeft"] + 1 and \
                    p["overflow"] not in ("auto", "scroll"):
                problems.append(f"{where}: wider than its box, which does not scroll "
                                f"(overflow-x {p['overflow']})")
        assert not problems, "\n  ".join(problems)
    finally:
        # the shared page goes back to its top, as the next check of it expects
        page.evaluate("() => window.scrollTo(0, 0)")
