"""Each controller page lists the thesis' errors it shows in its own section (issue 27, item 3).

The section "Where the thesis goes wrong" comes after the derivations and before the
Exercises. Each line names the thesis' equation or section, and links with ``{ref}`` to a
section of the same page that derives it; the label it links to is on the page.
"""

from __future__ import annotations

import re

import pytest
from test_reasoning_pages import _cells

PAGES = ("ch3-1-sliding-mode-basics", "ch3-2-integral-sliding-mode", "ch3-3-pid",
         "ch3-4-backstepping")
HEADING = "## Where the thesis goes wrong"
#: ``{ref}`label``` or ``{ref}`text <label>```
REF = re.compile(r"\{ref\}`(?:[^`<]*<)?([A-Za-z0-9_-]+)>?`")
LABEL = re.compile(r"^\(([A-Za-z0-9_-]+)\)=\s*$", re.M)


def section(page: str) -> tuple[int, int, str]:
    """(index of the section's cell, index of the Exercises cell, the section's text)."""
    md = [(i, src) for i, (kind, src) in enumerate(_cells(page)) if kind == "markdown"]
    where = [(i, src) for i, src in md if HEADING in src]
    exercises = [i for i, src in md if re.search(r"^## Exercises\b", src, re.M)]
    assert len(where) == 1 and len(exercises) == 1, (page, len(where), exercises)
    return where[0][0], exercises[0], where[0][1]


def items(text: str) -> list[str]:
    """The bullet items of the list, each joined into one string."""
    out: list[str] = []
    for line in text.splitlines():
        if line.startswith("- "):
            out.append(line[2:])
        elif out and line.startswith("  "):
            out[-1] += " " + line.strip()
    return out


@pytest.mark.parametrize("page", PAGES)
def test_the_section_comes_before_the_exercises(page):
    at, exercises, _text = section(page)
    assert at < exercises, page


@pytest.mark.parametrize("page", PAGES)
def test_each_error_names_the_thesis_and_links_its_derivation(page):
    _at, _ex, text = section(page)
    found = items(text)
    assert found, f"{page}: the section lists no error"
    labels = set(LABEL.findall("\n".join(src for kind, src in _cells(page)
                                         if kind == "markdown")))
    for item in found:
        assert re.search(r"thesis \(\d\.\d+\)|[Tt]hesis section \d|[Cc]hapter \d", item), item
        refs = REF.findall(item)
        assert refs, f"{page}: no {{ref}} in {item!r}"
        missing = [r for r in refs if r not in labels]
        assert not missing, f"{page}: {{ref}} to labels not on the page: {missing}"


def test_items_reads_a_wrapped_list():
    text = "intro\n\n- **a** one\n  two\n- b\n\nafter"
    assert items(text) == ["**a** one two", "b"]


def test_ref_reads_both_forms():
    assert REF.findall("({ref}`a-b`, {ref}`the text <c-d>`)") == ["a-b", "c-d"]
