"""Chapter 3's controller pages teach before they audit (issue 27, item 3).

Each of ch3-1 to ch3-4 opens with "What you will learn and see", then shows its idea as a
figure computed by the package (a ``glue:figure`` whose cell calls
``formation_lib.studies._ch3_internal``) before its first derivation section, and ends
with "What to remember". ch3-2 to ch3-4 carry a live widget (a cell tagged ``fl-live``
with a ``fl_live`` widget the book renders) near that figure, its Jupyter twin in the
same cell.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
PAGES = {"ch3-1-sliding-mode-basics": None, "ch3-2-integral-sliding-mode": "ism-layer",
         "ch3-3-pid": "pid-roots", "ch3-4-backstepping": "bs-gains"}


def _cells(name: str) -> list[dict]:
    return json.loads((NOTEBOOKS / f"{name}.ipynb").read_text(encoding="utf-8"))["cells"]


def _src(cell: dict) -> str:
    return "".join(cell["source"])


@pytest.mark.parametrize("name", list(PAGES))
def test_page_opens_with_its_idea_and_ends_with_a_summary(name):
    cells = _cells(name)
    first_section = next(i for i, c in enumerate(cells)
                         if c["cell_type"] == "markdown" and re.match(r"## ", _src(c)))
    head = cells[:first_section]
    learn = [i for i, c in enumerate(head) if c["cell_type"] == "markdown"
             and "What you will learn and see" in _src(c)]
    assert learn, f"{name}: no 'What you will learn and see' before the first section"
    figure = [i for i, c in enumerate(head) if c["cell_type"] == "markdown"
              and "```{glue:figure}" in _src(c)]
    assert figure and figure[0] > learn[0], f"{name}: no idea figure before the first section"
    key = re.search(r"```\{glue:figure\} (\S+)", _src(head[figure[0]])).group(1)
    maker = [c for c in head if c["cell_type"] == "code" and f'glue("{key}"' in _src(c)]
    assert maker and "ch3." in _src(maker[0]), f"{name}: {key} is not drawn by the package"
    assert "{glue:text}" in _src(head[figure[0]]), f"{name}: the caption glues no number"
    last = _src(cells[-1])
    assert cells[-1]["cell_type"] == "markdown" and last.startswith("## What to remember"), \
        f"{name}: does not end with 'What to remember'"


@pytest.mark.parametrize("name", [n for n, w in PAGES.items() if w])
def test_page_carries_a_live_widget_by_its_idea(name):
    cells = _cells(name)
    first_section = next(i for i, c in enumerate(cells)
                         if c["cell_type"] == "markdown" and re.match(r"## ", _src(c)))
    live = [c for c in cells[:first_section] if c["cell_type"] == "code"
            and "fl-live" in c["metadata"].get("tags", [])]
    assert live, f"{name}: no live widget before the first section"
    assert live[0]["metadata"]["fl_live"] == {"widget": PAGES[name]}
    assert "twin_panel" in _src(live[0]), f"{name}: the widget has no Jupyter twin"
