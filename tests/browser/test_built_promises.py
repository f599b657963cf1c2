"""No promise to nothing on the built pages (issue 27, item 5): tests/test_promises.py's
check on each built chapter page's text, where a player, a panel or a figure is a token in
its place (a panel the static page cannot run counts: its note says so where it would be).
In the browser tier because it needs the built book; it needs no browser."""

from __future__ import annotations

import sys

import pytest
from browser_support import BOOK_HTML, ROOT

sys.path.insert(0, str(ROOT / "tests"))
from test_promises import broken_promises, built_events  # noqa: E402

sys.path.pop(0)

BUILT = BOOK_HTML / "notebooks"
BUILT_PAGES = sorted(BUILT.glob("*.html")) if BUILT.is_dir() else []


@pytest.mark.skipif(not BUILT_PAGES, reason="the book is not built (make book)")
@pytest.mark.parametrize("page", BUILT_PAGES, ids=[p.stem for p in BUILT_PAGES])
def test_built_page_keeps_its_promises(page):
    problems = broken_promises(built_events(page))
    assert not problems, "\n  ".join(["promises to nothing on the built page:"] + problems)
