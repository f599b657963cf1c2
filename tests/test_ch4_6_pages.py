"""The discussion of chapter 4, split into three focused pages (issue 27 item 9, issue 19).

Each page opens with what the student will see and ends with what to remember, has at
least one figure computed by the package with a caption that takes its result from glue,
stays under the book's prose budget, glues every key its prose uses in its own code, and
names no old page. These tests fail on the single ch4-6-discussion page they replace.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
PAGES = ("ch4-6-1-readings", "ch4-6-2-slip", "ch4-6-3-claims")
MAX_WORDS = 4000
GLUE_REF = re.compile(r"\{glue:(?:text|md)\}`([A-Za-z0-9_-]+)"
                      r"|```\{glue:(?:figure|md)\} ([A-Za-z0-9_-]+)")
GLUE_CALL = re.compile(r"glue(?:_value|_markdown|_shown)\(\s*(f?)\"([^\"]+)\"")
#: A key built by concatenation, ``"ch4-6-slip-" + name``: any key with that prefix.
GLUE_PREFIX = re.compile(r"\"(ch4-6-[A-Za-z0-9_-]*)\"\s*\+")


def _cells(page: str) -> list[dict]:
    return json.loads((NOTEBOOKS / f"{page}.ipynb").read_text(encoding="utf-8"))["cells"]


def _markdown(page: str) -> list[str]:
    return ["".join(c["source"]) for c in _cells(page) if c["cell_type"] == "markdown"]


def _words(text: str) -> int:
    text = re.sub(r"\$\$.*?\$\$|```.*?```|`[^`]*`|\$[^$]*\$", " ", text, flags=re.S)
    return len(re.findall(r"[A-Za-z][A-Za-z'-]*", text))


def test_the_toc_lists_the_three_pages_in_order_and_not_the_old_one():
    toc = (ROOT / "_toc.yml").read_text(encoding="utf-8")
    files = re.findall(r"file: notebooks/(ch4-6\S*)", toc)
    assert files == list(PAGES)
    assert not (NOTEBOOKS / "ch4-6-discussion.ipynb").exists()


@pytest.mark.parametrize("page", PAGES)
def test_each_page_opens_with_what_you_will_see_and_ends_with_what_to_remember(page):
    md = _markdown(page)
    assert "What you will see" in md[0], f"{page}: the first cell says what the student will see"
    assert md[-1].lstrip().startswith("## What to remember"), f"{page}: ends with a summary"


@pytest.mark.parametrize("page", PAGES)
def test_each_page_has_a_package_figure_with_a_glued_caption(page):
    figures = [m for m in _markdown(page) if "```{glue:figure}" in m]
    assert figures, f"{page} has no figure"
    for block in figures:
        caption = block.split("```{glue:figure}", 1)[1].split("\n```", 1)[0]
        assert ":alt:" in caption, "a figure needs a text alternative"
        assert "{glue:" in caption, "the caption's main result comes from glue"
    code = "\n".join("".join(c["source"]) for c in _cells(page) if c["cell_type"] == "code")
    assert re.search(r"thesis\.figure_\w+\(", code), "the figure is drawn by the package"


@pytest.mark.parametrize("page", PAGES)
def test_each_page_is_under_the_prose_budget(page):
    words = sum(_words(m) for m in _markdown(page))
    assert words < MAX_WORDS, f"{page}: {words} words of prose"


@pytest.mark.parametrize("page", PAGES)
def test_every_glue_reference_is_glued_on_its_own_page(page):
    code = "\n".join("".join(c["source"]) for c in _cells(page) if c["cell_type"] == "code")
    patterns = []
    for is_f, key in GLUE_CALL.findall(code):
        parts = re.split(r"\{[^}]*\}", key) if is_f else [key]
        patterns.append(re.compile("^" + "[A-Za-z0-9_.-]+".join(map(re.escape, parts)) + "$"))
    patterns += [re.compile("^" + re.escape(p) + "[A-Za-z0-9_.-]+$")
                 for p in GLUE_PREFIX.findall(code)]
    used = {a or b for m in _markdown(page) for a, b in GLUE_REF.findall(m)}
    missing = sorted(k for k in used if not any(p.match(k) for p in patterns))
    assert not missing, f"{page}: prose uses glue keys no code cell of the page glues: {missing}"


def test_the_moved_cells_keep_their_ids():
    # the computing cells of the old page, by id (merges by cell id keep working)
    moved = {"25389e9c", "74bf141c", "b16abfbb", "6807c3f9", "fdc737bd", "b991461d",
             "9f34ea82", "8c9b79c3", "25b50fbd", "3fc52366"}
    ids = [c["id"] for page in PAGES for c in _cells(page)]
    assert moved <= set(ids)
    assert len(ids) == len(set(ids)), "a cell id appears on two pages"


def test_no_page_links_to_the_old_page_by_file():
    for path in [*NOTEBOOKS.glob("*.ipynb"), *(ROOT / "book").glob("*.md")]:
        text = path.read_text(encoding="utf-8")
        assert "ch4-6-discussion.ipynb" not in text and "doc}`ch4-6-discussion" not in text, path


def test_no_typed_number_is_left_on_the_discussion_pages():
    ledger = json.loads((ROOT / "tests" / "data" / "typed_numbers.json").read_text("utf-8"))
    assert not [k for k in ledger if k.startswith("ch4-6")]


@pytest.mark.parametrize(("page", "wrong"), [
    # issue 19 item 5 / second reading: the 4.5.2 BS rows do not all agree with 3 pi/4
    ("ch4-6-2-slip", "there the BS rows agree with the stated"),
    # the slip explains the ISM and BS bearing rows of Table 4.3, not the PID's
    ("ch4-6-2-slip", "the inconsistency\n  disappears with the slip."),
    # the ISM's in-layer mode is fast (-k/eps) but real: the rate argument was wrong
    ("ch4-6-3-claims", "No mode of the three continuous"),
    # thesis 4.5.2 states two bounds, not a ranking
    ("ch4-6-3-claims", "BS converges fastest (thesis 4.5.2)"),
    # the table's entries are the longest burst, not a count of reversals
    ("ch4-6-3-claims", "(bold: six or more, chattering)"),
])
def test_the_second_readings_findings_stay_fixed(page, wrong):
    assert wrong not in "\n".join(_markdown(page))


def test_no_fenced_directive_has_a_backtick_in_its_opening_line():
    # CommonMark ends a backtick fence's info string at a backtick: a caption with inline
    # code silently turns the table into text and loses its label (it happened here).
    bad = []
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        for cell in json.loads(path.read_text(encoding="utf-8"))["cells"]:
            if cell["cell_type"] != "markdown":
                continue
            for line in "".join(cell["source"]).splitlines():
                m = re.match(r"^(`{3,})\{[^}]+\}(.*)$", line)
                if m and "`" in m.group(2):
                    bad.append(f"{path.name}: {line[:80]}")
    assert not bad, bad
