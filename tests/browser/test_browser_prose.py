"""The built book (``_build/html``): no page says a control needs a kernel (issue 22, item 3).

The text of every page, scripts and styles removed, whitespace collapsed, is searched with
the pattern of tests/test_no_kernel_prose.py (which checks the sources). Skips when the
book is not built (``make book``).
"""

from __future__ import annotations

import html
import re
import sys

import pytest
from browser_support import BOOK_HTML, ROOT

sys.path.insert(0, str(ROOT / "tests"))
from test_no_kernel_prose import kernel_sentences  # noqa: E402

sys.path.pop(0)


def page_text(markup: str) -> str:
    markup = re.sub(r"(?is)<(script|style)\b.*?</\1>", " ", markup)
    return html.unescape(re.sub(r"<[^>]+>", " ", markup))


def test_no_built_page_says_a_control_needs_a_kernel():
    if not BOOK_HTML.is_dir():
        pytest.skip("the book is not built (make book)")
    pages = [p for p in sorted(BOOK_HTML.rglob("*.html"))
             if "_static" not in p.parts and "_sources" not in p.parts]
    assert len(pages) > 15
    found = []
    for p in pages:
        found += [f"{p.relative_to(BOOK_HTML)}: ...{s}..."
                  for s in kernel_sentences(page_text(p.read_text(errors="replace")))]
    assert not found, "\n".join(found)
