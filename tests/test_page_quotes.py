"""The thesis' sentences quoted in the prose of chapters 1-3 and the errata appendix.

Each quote is on its page as listed, and, when the thesis text is available
(``../shared/seed/``), it is the thesis' text verbatim (up to inline-math dollars and
TeX spellings of one symbol) inside the section the page names.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SEED = ROOT.parent / "shared" / "seed"

#: (page, the quote as the page prints it, thesis section or None for unnumbered text).
QUOTES = [
    ("ch1-unicycle", "where $c$ is the distance from the rear axle to the front of the robot",
     "1.4.2"),
    ("ch1-unicycle", "From the kinematic constraint (1.6)", "1.4.2"),
    ("ch3-1-sliding-mode-basics",
     "The equivalent control is therefore bounded by these two extreme values", "3.2.1"),
    ("ch3-2-integral-sliding-mode", r"$p \ge q \ge 0$", "3.2.3"),
    ("ch3-2-integral-sliding-mode", "Substituting (2.12)", "3.2.3"),
    ("ch3-2-integral-sliding-mode", "$S_{lf}(0) = 0$", "3.2.3.1"),
    ("ch3-2-integral-sliding-mode", "will always remain on the terminal sliding surface",
     "3.2.3.1"),
    ("ch3-2-integral-sliding-mode",
     r"converge to zero in finite time $t_{fin}$ as $t \to \infty$", "3.2.3.1"),
    ("ch3-3-pid", "The PID distance error does not converge to zero.", "4.5.1"),
    ("ch3-4-backstepping", "along (2.2) and (2.3)", "3.4.1"),
    ("appendix-errata",
     "the proposed tracker controls (3.31) based on the switching function (3.24)", "4.2.1"),
    ("appendix-errata", "the suggested tracker controls (3.44, 3.45)", "4.2.2"),
    ("appendix-errata", "the suggested tracker controls (3.51)", "4.2.3"),
    ("appendix-errata", "Substituting (2.12) and into (3.14)", "3.2.3"),
    ("appendix-errata", "the time derivative of (3.36) along (2.2) and (2.3)", "3.4.1"),
    ("appendix-errata", "deriving (2.9)", "2.2.1"),
    ("appendix-errata", r"$\lambda = 1.2$", "4.2.1"),
    ("appendix-errata", "$k = 8.5$", "4.2.1"),
    ("appendix-errata", "for all followers it's $[-1.25, 1.5, 0]^T$", "4.5"),
    ("appendix-errata", "ISE: Integral Time Absolute Error", None),
    ("appendix-errata", "a comprehensive evaluation of these *two*\n  control strategies", None),
    ("appendix-errata", "sliding mode PID control and backstepping control", None),
]

_HEADING = re.compile(r"^(\d+(?:\.\d+)+)\s", re.M)


def _normal(text: str) -> str:
    """One spelling: no inline-math dollars or emphasis, one TeX name per symbol."""
    for a, b in ((r"\geq", r"\ge"), (r"\leq", r"\le"), (r"\rightarrow", r"\to"),
                 ("$", ""), ("*", "")):
        text = text.replace(a, b)
    return re.sub(r"\s+", " ", text).strip()


def _prose(page: str) -> str:
    cells = json.loads((ROOT / "notebooks" / f"{page}.ipynb").read_text(encoding="utf-8"))
    return "\n".join("".join(c["source"]) for c in cells["cells"]
                     if c["cell_type"] == "markdown")


@pytest.mark.parametrize("page,quote,section", QUOTES, ids=[q[1][:30] for q in QUOTES])
def test_quote_is_on_its_page(page, quote, section):
    assert _normal(quote) in _normal(_prose(page)), f"{page} no longer quotes {quote!r}"


def _thesis() -> str:
    texts = sorted(SEED.glob("*.txt")) if SEED.is_dir() else []
    if not texts:
        pytest.skip("the thesis text is not available")
    return "\n".join(p.read_text(encoding="utf-8") for p in texts)


def _section(text: str, number: str) -> str:
    """The thesis' text from heading ``number`` to the next heading outside it."""
    heads = [(m.group(1), m.start()) for m in _HEADING.finditer(text)]
    starts = [pos for n, pos in heads if n == number]
    assert starts, f"no section {number} in the thesis"
    start = starts[0]
    after = [pos for n, pos in heads if pos > start and not n.startswith(number + ".")]
    return text[start:after[0] if after else len(text)]


@pytest.mark.parametrize("page,quote,section", QUOTES, ids=[q[1][:30] for q in QUOTES])
def test_quote_is_verbatim_in_its_section(page, quote, section):
    text = _thesis()
    where = text if section is None else _section(text, section)
    assert _normal(quote) in _normal(where), (
        f"{page} quotes {quote!r} as thesis section {section}, not found there")


def test_a_quote_in_the_wrong_section_fails():
    text = _thesis()
    assert _normal("The PID distance error does not converge to zero.") not in _normal(
        _section(text, "4.5.2"))
