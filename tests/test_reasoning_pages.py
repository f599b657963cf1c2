"""The pages of chapters 1 and 3 and the errata appendix take their verdicts from glue.

Issue 19: sentences that were typed by hand and wrong (a direction, a verdict, a
statement about the code) now take their value from a claim function. These tests
fail on the earlier pages: the wrong sentences are gone, the sentences that replace
them reference the glue of their claim, and every glue key a page's prose uses is
glued by one of its own code cells.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
PAGES = ("ch1-unicycle", "ch3-1-sliding-mode-basics", "ch3-2-integral-sliding-mode",
         "ch3-3-pid", "ch3-4-backstepping", "appendix-errata")
GLUE_REF = re.compile(r"\{glue:(?:text|md)\}`([A-Za-z0-9_.-]+?)(?::[^`]*)?`")
#: A glue call's key: a literal, an f-string, or a literal prefix + an expression.
GLUE_CALL = re.compile(r"glue(?:_value|_markdown|_shown)?\(\s*(f?)\"([^\"]+)\"(\s*\+)?")


def _cells(page: str):
    nb = json.loads((NOTEBOOKS / f"{page}.ipynb").read_text(encoding="utf-8"))
    return [(c["cell_type"], "".join(c["source"])) for c in nb["cells"]]


def _prose(page: str) -> str:
    return "\n".join(src for kind, src in _cells(page) if kind == "markdown")


def _flat_prose(page: str) -> str:
    """The page's Markdown with every run of whitespace one space (sentences across lines)."""
    return " ".join(" ".join(src.split()) for kind, src in _cells(page) if kind == "markdown")


def _code(page: str) -> str:
    return "\n".join(src for kind, src in _cells(page) if kind == "code")


def _glued_patterns(page: str) -> list[re.Pattern]:
    code = _code(page)
    out = []
    for is_f, key, plus in GLUE_CALL.findall(code):
        parts = re.split(r"\{[^}]*\}", key) if is_f else [key]
        tail = "[A-Za-z0-9_.-]+" if plus else ""
        out.append(re.compile("^" + "[A-Za-z0-9_.-]+".join(map(re.escape, parts)) + tail + "$"))
    return out


#: Every chapter: a glue key the prose uses is glued by one of the page's own code cells.
ALL_PAGES = sorted(p.stem for p in NOTEBOOKS.glob("*.ipynb"))


@pytest.mark.parametrize("page", ALL_PAGES)
def test_every_glue_reference_is_glued_on_its_page(page):
    patterns = _glued_patterns(page)
    missing = sorted({key for key in GLUE_REF.findall(_prose(page))
                      if not any(p.match(key) for p in patterns)})
    assert not missing, f"{page}: prose uses glue keys no code cell glues: {missing}"


@pytest.mark.parametrize(("page", "wrong", "replacement"), [
    # item 1: the missing 1/c points the other way
    ("ch3-3-pid", "it turns ten times too hard", "{glue:md}`ch3-pid-scale-turns`"),
    ("ch3-3-pid", "multiplied by $1/c = 10$", "{glue:text}`ch3-pid-critical-scale"),
    # item 19: K <= D does not prevent reaching
    ("ch3-1-sliding-mode-basics", "the surface is not reached at all: the disturbance wins",
     "{glue:text}`ch3-reach-k1-time"),
    # item 18: the simulator does not use exact_step
    ("ch1-unicycle", "the one the simulator uses", "{glue:md}`ch1-rk4-integrator`"),
    ("ch1-unicycle", "simulator uses this formula", "claim_simulator_integrator"),
    # item 7: one virtual-control step plus a dynamic extension, not a recursion
    ("ch3-4-backstepping", "This is the recursive step", "dynamic\nextension of the heading"),
    # item 6: the ISM argument with its region
    ("ch3-2-integral-sliding-mode", "$e \\to 0$ from nearby states", "ch3-thm-ism-region"),
    # item 17: the 4.5.1 verdict does not rest on the misprint
    ("appendix-errata", "| 4.5.1 | \"the outstanding control is ISM",
     "{glue:md}`app-outstanding-verdict`"),
])
def test_wrong_sentence_replaced_by_its_claim(page, wrong, replacement):
    prose = _prose(page)
    assert wrong not in prose
    assert replacement in prose


@pytest.mark.parametrize("page", ("ch3-2-integral-sliding-mode", "ch3-3-pid",
                                  "ch3-4-backstepping"))
def test_check_law_is_described_by_what_it_measures(page):
    prose = _prose(page)
    assert "whether both errors converge" not in prose
    assert "prints what it measured" in prose
