"""The numbers typed into the chapters' prose, and which of them are declared inputs.

Every quantitative sentence of the book takes its value from glue or from a tested claim
(issue "the reasoning checked like the numbers"). This tool finds the numbers that are
still *typed* in the Markdown cells of the notebooks and sorts them:

* **inputs**: a value a page states (a gain, ``c``, a desired separation, a band, a rate)
  equal, at the precision it is printed with, to a number of a scenario the book ships
  (``formation_lib/scenarios/*.toml``), of the thesis' printed tables and gains
  (``formation_lib.thesis.data``), or of a study's parameters; these may be typed;
* **labels**: section, table, figure, equation and exercise numbers, years, and the
  numbers inside display math, code, glue roles, references and directive options
  (formulas are checked by the sympy tests, glue by nbval); inline math is scanned
  ("$k = 7$" is an input, "$0.96 < 4.08$" a typed result);
* **typed**: everything else, a number a reader would take for a result, and every
  count or factor written as a word ("three of the six rows", "ten times").

``tests/test_typed_numbers.py`` fails on a typed number that is not in the ledger
``tests/data/typed_numbers.json`` (a new one) and on a ledger entry no longer on its page
(the ledger only shrinks). ``python tools/typed_numbers.py --write`` rewrites the ledger;
``--report`` prints the typed numbers per page.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import tomllib
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
LEDGER = ROOT / "tests" / "data" / "typed_numbers.json"

_NUMBER = re.compile(r"(?<![\w.])[-−]?\d+(?:[.,]\d+)*(?:\.\d+)?(?![\w])")
#: Counts and factors written as words: "three of the six rows", "ten times", "tenfold",
#: "two to three decades". A word that counts things of the set-up ("two robots") is not one.
_WORDS = re.compile(
    r"\b(?:(?:one|two|three|four|five|six|seven|eight|nine|ten|eleven|twelve)\s+"
    r"(?:of\b|times\b|decades\b|orders?\b|rows?\b|entries\b|indices\b|to\s+\w+\s+decades)"
    r"|twice|tenfold|hundredfold|thrice)\b", re.I)
# Prose spans whose numbers are not statements: math, code, roles, links, labels, options.
_STRIP = [
    re.compile(r"\$\$.*?\$\$", re.S),
    re.compile(r"```.*?```", re.S),
    re.compile(r"``.+?``"),
    re.compile(r"`[^`\n]*`"),
    re.compile(r"\{[a-z:\-]+\}"),                      # the role names themselves
    re.compile(r"\]\([^)]*\)"),                         # link targets
    re.compile(r"https?://\S+"),
    re.compile(r"^\(.*\)=\s*$", re.M),                  # labels
    re.compile(r"^:[a-z\-]+:.*$", re.M),               # directive options
    re.compile(r"<[^>]+>"),                             # HTML tags
]
# A number right after these words is a label (section, table, ...), not a quantity.
_LABEL_BEFORE = re.compile(
    r"(?:tables?|figures?|figs?\.?|sections?|§|chapters?|exercises?|equations?|eqs?\.?|"
    r"thesis|steps?|items?|issues?|pages?|rows?|columns?|ch|appendix|part|version|python|"
    r"numpy|scipy|sympy|and|to|or|,)\s*$", re.I)
# The second label of a range or list: "Figures 4.28-4.30", "Tables 4.2 and 4.3" (same
# chapter number as the first label, so "Figure 4.3 and 0.38 m" still counts 0.38).
_LABEL_RANGE = re.compile(
    r"\b(?:tables?|figures?|figs?\.?|sections?|equations?|eqs?\.?)\s+(\d+)\.\d+(?:\.\d+)*"
    r"(?:\s*(?:-|–|to|and|,)\s*\d+(?:\.\d+)*)*\s*(?:-|–|to|and|,)\s*$", re.I)


def _continues_label_range(before: str, token: str) -> bool:
    m = _LABEL_RANGE.search(before)
    return m is not None and token.startswith(m.group(1) + ".")

_SECTION = re.compile(r"^\d+(?:\.\d+){2,3}$")   # 4.5.1; "4.2" is a label only after "Table"
_YEAR = re.compile(r"^(?:19|20)\d\d$")


def _values(obj, key: str = "") -> Iterator[tuple[str, float]]:
    if isinstance(obj, bool):
        return
    if isinstance(obj, (int, float)):
        yield key, float(obj)
    elif isinstance(obj, dict):
        for k, v in obj.items():
            yield from _values(v, str(k))
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            yield from _values(v, key)


_ANGLE_KEYS = ("phi", "theta", "heading", "bearing")


def declared_inputs() -> set[float]:
    """Every number a page may state as an input: scenarios, thesis data, study parameters.

    Angles (keys naming a bearing or heading) count in degrees too.
    """
    pairs: list[tuple[str, float]] = []
    for path in sorted((ROOT / "formation_lib" / "scenarios").glob("*.toml")):
        pairs += list(_values(tomllib.loads(path.read_text(encoding="utf-8"))))
    sys.path.insert(0, str(ROOT))
    try:
        from formation_lib.studies import montecarlo, precomputed
        from formation_lib.thesis import data
    finally:
        sys.path.pop(0)
    for name in dir(data):
        if name.isupper():
            pairs += list(_values(getattr(data, name)))
    for study in precomputed.STUDIES.values():
        pairs += list(_values(dict(study.params)))
    pairs += list(_values(montecarlo.ROBOT_LIMITS))
    from dataclasses import asdict, is_dataclass

    from formation_lib import thesis
    for v in (*thesis.standard_variants(), *thesis.standard_conditions().values()):
        if is_dataclass(v):
            pairs += [(k, x) for k, x in _values(asdict(v)) if k != "name"]
    from formation_lib import metrics
    from formation_lib.thesis import report
    # The convergence band in percent, and the slack of the plot-reading rules (1.1 T).
    pairs += [("band", 100 * metrics.DEFAULT_TOLERANCE), ("slack", 1 + report.BY_SLACK),
              ("slack", 100 * report.ABOUT_SLACK)]
    # The integration step as a rate (dt = 1 ms is "1000 Hz").
    pairs += [("rate", 1.0 / dt) for k, dt in list(pairs) if k == "dt" and dt > 0]
    values = {abs(v) for _, v in pairs}
    values |= {abs(math.degrees(v)) for k, v in pairs if any(a in k for a in _ANGLE_KEYS)}
    return values


def _matches(text: str, inputs: set[float]) -> bool:
    try:
        x = abs(float(text.replace("−", "-").replace(",", "")))
    except ValueError:
        return False
    decimals = len(text.split(".")[1]) if "." in text else 0
    half = 0.5 * 10.0 ** (-decimals)
    return any(abs(x - v) <= half + 1e-12 for v in inputs)


def prose(markdown: str) -> str:
    """A Markdown cell with math, code, roles, links, labels and options removed."""
    for pattern in _STRIP:
        markdown = pattern.sub(" ", markdown)
    return markdown


def typed_in(text: str, inputs: set[float]) -> list[str]:
    """The typed numbers of one cell's prose (:func:`prose`), each in its context."""
    found: list[str] = []
    for m in _NUMBER.finditer(text):
        token = m.group()
        before = text[max(0, m.start() - 12):m.start()]
        if _SECTION.match(token) or _YEAR.match(token):
            continue
        # An equation number: "(3.34)", "(3.44, 3.45)", "(3.36)-(3.38)".
        if re.fullmatch(r"\d+\.\d+", token) and re.search(r"\([\d.,\s\-–)(]*$", before):
            continue
        if _LABEL_BEFORE.search(before) and "." not in token:
            continue
        if _LABEL_BEFORE.search(before) and re.search(
                r"(?:table|figure|fig|section|chapter|thesis|exercise|eq)\w*\.?\s*$",
                before, re.I):
            continue
        if _continues_label_range(text[max(0, m.start() - 40):m.start()], token):
            continue
        if _matches(token, inputs):
            continue
        found.append(" ".join(text[max(0, m.start() - 30):m.end() + 20].split()))
    for m in _WORDS.finditer(text):
        found.append(" ".join(text[max(0, m.start() - 30):m.end() + 20].split()))
    return found


def scan(inputs: set[float] | None = None) -> dict[str, list[str]]:
    """``{notebook: [typed numbers in context]}``: each entry ``"…words 1.3 s words…"``."""
    inputs = declared_inputs() if inputs is None else inputs
    out: dict[str, list[str]] = {}
    for nb in sorted(NOTEBOOKS.glob("*.ipynb")):
        found: list[str] = []
        for cell in json.loads(nb.read_text(encoding="utf-8"))["cells"]:
            if cell["cell_type"] == "markdown":
                found += typed_in(prose("".join(cell["source"])), inputs)
        if found:
            out[nb.name] = found
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="rewrite the ledger")
    parser.add_argument("--report", action="store_true", help="print the typed numbers")
    args = parser.parse_args(argv)
    found = scan()
    total = sum(len(v) for v in found.values())
    if args.report:
        for nb, items in found.items():
            print(f"{nb}: {len(items)}")
            for item in items:
                print(f"    {item}")
    if args.write:
        LEDGER.parent.mkdir(parents=True, exist_ok=True)
        LEDGER.write_text(json.dumps(found, indent=1, ensure_ascii=False, sort_keys=True) + "\n",
                          encoding="utf-8")
    print(f"{total} typed numbers in {len(found)} notebooks")
    return 0


if __name__ == "__main__":
    sys.exit(main())
