"""The notebooks narrate (issue 9): what the reader cannot see is plumbing only.

* at most 25 % of a notebook's non-blank code lines sit in cells the book removes
  (``remove-cell`` / ``remove-input``);
* no function is defined in more than one notebook (helpers two notebooks need live in
  the package, once);
* no notebook calls a private name of the package (``formation_lib.x._y``, ``module._y``
  for an imported formation_lib module).
"""

from __future__ import annotations

import json
import re
from collections import defaultdict
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("*.ipynb"))
HIDDEN_TAGS = {"remove-cell", "remove-input"}
MAX_HIDDEN = 0.25


def _code_cells(path: Path):
    for cell in json.loads(path.read_text(encoding="utf-8"))["cells"]:
        if cell["cell_type"] == "code":
            yield "".join(cell["source"]), set(cell.get("metadata", {}).get("tags", []))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_at_most_a_quarter_of_the_code_is_hidden(path):
    total = hidden = 0
    for source, tags in _code_cells(path):
        lines = sum(1 for line in source.splitlines() if line.strip())
        total += lines
        if tags & HIDDEN_TAGS:
            hidden += lines
    assert total == 0 or hidden / total <= MAX_HIDDEN, (
        f"{path.name}: {hidden} of {total} code lines ({100 * hidden / total:.0f} %) are in "
        f"removed cells (limit {100 * MAX_HIDDEN:.0f} %)")


def test_no_function_is_defined_in_two_notebooks():
    where = defaultdict(set)
    for path in NOTEBOOKS:
        for source, _ in _code_cells(path):
            for name in re.findall(r"^def (\w+)", source, flags=re.M):
                where[name].add(path.stem)
    twice = {name: sorted(books) for name, books in where.items() if len(books) > 1}
    assert not twice, f"define these once in formation_lib: {twice}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebooks_call_public_names_only(path):
    private = []
    for source, _ in _code_cells(path):
        aliases = set(re.findall(r"from formation_lib(?:\.\w+)* import (\w+)(?: as (\w+))?",
                                 source))
        names = {alias or name for name, alias in aliases} | {"fl", "formation_lib"}
        for name in names:
            private += re.findall(rf"\b{name}\.(_[a-z]\w*)\(", source)
    assert not private, f"{path.name} calls private names: {sorted(set(private))}"
