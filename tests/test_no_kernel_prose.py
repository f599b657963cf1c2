"""No page says a control needs a kernel (issue 22, item 3).

On the static book every panel has a live twin (or, for an explorer that runs whole
studies in Python, a note that says so and shows no controls), so a sentence telling the
reader that a control "needs a (running) kernel" is out of date and discouraging. This
checks the sources the pages are built from: every notebook's markdown cells and every
Markdown page of the book, and the note the live-panel extension writes. The built HTML
is checked by tests/browser/test_browser_prose.py.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: "needs a kernel", "need a running Python kernel", "requires a running kernel", ...
NEEDS_KERNEL = re.compile(r"\b(needs?|requires?)\s+(a\s+)?(running\s+)?(python\s+)?"
                          r"(jupyter\s+)?kernel\b", re.I)


def kernel_sentences(text: str) -> list[str]:
    """The sentences of ``text`` (whitespace collapsed) that say something needs a kernel."""
    flat = " ".join(text.split())
    return [flat[max(0, m.start() - 60):m.end() + 20] for m in NEEDS_KERNEL.finditer(flat)]


def test_the_pattern_catches_the_old_wording():
    for s in ("The panel needs a running kernel.", "a control panel (needs a kernel)",
              "The widget needs a running\nPython kernel (Jupyter)", "requires a kernel"):
        assert kernel_sentences(s), s
    for s in ("the simulation kernel is compiled", "works without a kernel",
              "the kernel-free views", "in Python in Jupyter"):
        assert not kernel_sentences(s), s


def test_no_notebook_markdown_cell_says_a_control_needs_a_kernel():
    found = []
    for nb in sorted((ROOT / "notebooks").glob("*.ipynb")):
        for i, cell in enumerate(json.loads(nb.read_text())["cells"]):
            if cell["cell_type"] == "markdown":
                found += [f"{nb.name} cell {i}: ...{s}..."
                          for s in kernel_sentences("".join(cell["source"]))]
    assert not found, "\n".join(found)


def test_no_book_page_says_a_control_needs_a_kernel():
    found = []
    for md in sorted((ROOT / "book").glob("*.md")) + [ROOT / "README.md"]:
        found += [f"{md.name}: ...{s}..." for s in kernel_sentences(md.read_text())]
    assert not found, "\n".join(found)


def test_the_unsupported_note_does_not_say_it_either():
    sys.path.insert(0, str(ROOT / "book" / "_ext"))
    try:
        import live_panels
    finally:
        sys.path.pop(0)
    from types import SimpleNamespace

    app = SimpleNamespace(config=SimpleNamespace(html_theme_options={}))
    note = live_panels.unsupported_html(app, "notebooks/x", "it runs a Monte Carlo study.")
    assert "runs in Python" in note and not kernel_sentences(re.sub("<[^>]+>", " ", note))
