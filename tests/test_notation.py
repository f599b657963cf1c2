"""The notation page: every symbol row has a unit and names a page that exists and uses it."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTATION = ROOT / "book" / "notation.md"
# The symbol tables: from the first one to the performance indices (which are not symbols
# of one page).
_START, _END = "## Robots", "## Performance indices"
_DOC = re.compile(r"\{doc\}`[^`<]*<([^>]+)>`")
_CHAPTER_PAGES = sorted((ROOT / "notebooks").glob("ch[123]-*.ipynb"))


def _rows() -> list[tuple[str, list[str]]]:
    text = NOTATION.read_text(encoding="utf-8")
    body = text[text.index(_START):text.index(_END)]
    rows = []
    for line in body.splitlines():
        if not line.startswith("|") or line.startswith("|---") or line.startswith("| symbol"):
            continue
        # split on the table's pipes, not on \lvert (which is what the page uses inside math)
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        rows.append((line, cells))
    return rows


def _page_text(link: str) -> str:
    path = (NOTATION.parent / link).resolve()
    nb, md = path.with_suffix(".ipynb"), path.with_suffix(".md")
    if nb.is_file():
        cells = json.loads(nb.read_text(encoding="utf-8"))["cells"]
        return "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")
    if md.is_file():
        return md.read_text(encoding="utf-8")
    raise AssertionError(f"notation page links to {link!r}, which is neither a notebook "
                         "nor a page of the book")


def _squash(s: str) -> str:
    return re.sub(r"\s+", "", s)


ROWS = _rows()


def test_the_symbol_tables_are_found():
    assert len(ROWS) >= 60


@pytest.mark.parametrize("line,cells", ROWS, ids=[c[0][:30] for _, c in ROWS])
def test_each_symbol_row_has_a_unit_and_an_existing_page_that_uses_it(line, cells):
    assert len(cells) == 4, f"row does not have symbol | meaning | unit | defined in: {line}"
    symbol, meaning, unit, where = cells
    assert unit, f"no unit: {line}"
    links = _DOC.findall(where)
    assert links, f"no page named: {line}"
    page = _squash(_page_text(links[0]))
    first = re.search(r"\$([^$]+)\$", symbol)
    assert first, f"no symbol in math: {line}"
    name = _squash(first.group(1).split("=")[0])
    if name in page:
        return
    # a list of symbols ("\\beta_1, \\beta_2"): each on the page
    for token in re.split(r"[(),]", name):
        if token:
            assert token in page, f"{token!r} does not appear on {links[0]}: {line}"


def test_one_spelling_of_the_desired_values():
    text = NOTATION.read_text(encoding="utf-8")
    body = text[text.index(_START):text.index(_END)]
    for bad in (r"\sigma^d,", r"\sigma^d$", r"\varphi^d", r"z^d"):
        # the thesis' own spelling is quoted as such ("the thesis: ...^d_lf")
        assert bad not in body.replace(r"\sigma_{lf}^d", "").replace(r"\varphi_{lf}^d", "")
    for nb in _CHAPTER_PAGES:
        cells = json.loads(nb.read_text(encoding="utf-8"))["cells"]
        prose = "".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")
        for bad in (r"\sigma^d", r"\varphi^d", r"z^d"):
            assert bad not in prose, f"{nb.name} writes {bad}"


def test_the_layer_ratio_and_the_ism_exponent_have_different_letters():
    cells = json.loads((ROOT / "notebooks" / "ch3-1-sliding-mode-basics.ipynb")
                       .read_text(encoding="utf-8"))["cells"]
    prose = _squash("".join("".join(c["source"]) for c in cells
                            if c["cell_type"] == "markdown"))
    assert r"\kappa=\frac{KT_s}{\epsilon}" in prose
    assert r"q=\frac{KT_s}" not in prose and "q=kT_s" not in prose
