"""Numeric tolerance for nbval: stored notebook outputs compared number by number.

nbval compares a cell's stored outputs with a fresh run as text, so a value
that changes in its 16th significant digit (another BLAS kernel, another numba
CPU target, another libm) fails the notebook tier on any machine but the one
the outputs were stored on. This module makes the comparison numeric, once,
for every notebook (``notebooks/conftest.py`` installs it):

* the text around the numbers (words, punctuation, spacing, the count and
  order of numbers) must be identical;
* integers (no decimal point, no exponent) must be equal;
* every other number ``a`` (stored) and ``b`` (fresh) must satisfy
  ``|a - b| <= max(RTOL * max(|a|, |b|), ATOL)``, ``RTOL = 1e-9``,
  ``ATOL = 1e-12``; ``nan`` equals ``nan``, an infinity only itself;
* an output that holds a signed zero (``-0.0``, ``-0.000``, ``-0e+00``)
  fails, stored or fresh: a signed zero is a rounding artefact, never a
  result, and a page must not show one.

The rule is the README's ("Comparing notebook outputs"). ``RTOL`` is far
above the round-off of a different summation order (about 1e-15 relative) and
far below any change a reader could see at the precision a page displays
(three to six significant digits). ``ATOL`` only matters for values that are
zero up to rounding; the book shows those as a bound ("below 1e-12"), not as
digits, so the floor never hides a result.

A value that a page prints at its display precision (``f"{x:.3f}"``) is
compared at that precision: its digits must be stable, which
:func:`formation_lib.interactive.display.stable_format` guards where a value
could sit on a rounding boundary; values that are zero up to rounding are glued
as a stated bound (:func:`~formation_lib.interactive.display.bounded_by`) or as
an exact zero (:func:`~formation_lib.interactive.display.zero_to_rounding`).
"""

from __future__ import annotations

import copy
import math
import re
from collections import defaultdict
from collections.abc import Callable

#: Relative tolerance between a stored and a fresh number.
RTOL = 1e-9
#: Absolute floor: two numbers this close are equal whatever their size.
ATOL = 1e-12

# A number as Python, numpy and the book print them. A sign belongs to the number only
# when it touches the digits and follows no word or bracket ("x-1" keeps its minus in the
# text); a full stop ends a sentence unless a digit follows ("4.5.1" is a label, not a number).
_NUMBER = re.compile(
    r"(?<![\w.)\]])[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?![\w]|\.\d)"
    r"|(?<![\w.)\]])[-+]?(?:nan|inf)(?!\w)"
)
_SIGNED_ZERO = re.compile(
    r"(?<![\w.)\]])-(?:0+(?:\.0*)?|\.0+)(?:[eE][-+]?\d+)?(?![\w]|\.\d)")


def split_numbers(text: str) -> tuple[list[str], list[str]]:
    """Split ``text`` into the text between numbers and the numbers themselves.

    Parameters
    ----------
    text : str
        An output as nbval sees it (after its sanitizers).

    Returns
    -------
    skeleton : list of str
        The text around the numbers; ``len(skeleton) == len(numbers) + 1``.
    numbers : list of str
        The numbers, as printed.
    """
    skeleton, numbers, last = [], [], 0
    for match in _NUMBER.finditer(text):
        skeleton.append(text[last:match.start()])
        numbers.append(match.group())
        last = match.end()
    skeleton.append(text[last:])
    return skeleton, numbers


def signed_zeros(text: str) -> list[str]:
    """The signed zeros printed in ``text`` (``-0.0``, ``-0.000``, ``-0e+00``, ...).

    Parameters
    ----------
    text : str
        An output's text.

    Returns
    -------
    list of str
        Each signed zero as printed, in order; empty when there is none.
    """
    return [m.group() for m in _SIGNED_ZERO.finditer(text)]


def _is_integer(token: str) -> bool:
    return re.fullmatch(r"[-+]?\d+", token) is not None


def numbers_close(stored: str, fresh: str, rtol: float = RTOL, atol: float = ATOL) -> bool:
    """Whether two printed numbers agree under the rule of this module.

    Parameters
    ----------
    stored, fresh : str
        Two number tokens (as :func:`split_numbers` returns them).
    rtol : float, optional
        Relative tolerance (dimensionless), default :data:`RTOL`.
    atol : float, optional
        Absolute floor, in the numbers' own unit, default :data:`ATOL`.

    Returns
    -------
    bool
        ``True`` when both are integers and equal, or both are numbers with
        ``|a - b| <= max(rtol * max(|a|, |b|), atol)`` (``nan`` equal to ``nan``).
    """
    if _is_integer(stored) and _is_integer(fresh):
        return int(stored) == int(fresh)
    a, b = float(stored), float(fresh)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= max(rtol * max(abs(a), abs(b)), atol)


def texts_close(stored: str, fresh: str, rtol: float = RTOL, atol: float = ATOL) -> bool:
    """Whether two output texts are equal but for numbers that agree at tolerance.

    Parameters
    ----------
    stored, fresh : str
        The stored output and the fresh one, after nbval's sanitizers.
    rtol : float, optional
        Relative tolerance (dimensionless), default :data:`RTOL`.
    atol : float, optional
        Absolute floor, default :data:`ATOL`.

    Returns
    -------
    bool
        ``True`` when the text between the numbers is identical, the numbers are
        as many, each pair agrees by :func:`numbers_close`, and neither text holds
        a signed zero.
    """
    if signed_zeros(stored) or signed_zeros(fresh):
        return False
    if stored == fresh:
        return True
    skel_a, nums_a = split_numbers(stored)
    skel_b, nums_b = split_numbers(fresh)
    if skel_a != skel_b or len(nums_a) != len(nums_b):
        return False
    return all(numbers_close(a, b, rtol, atol) for a, b in zip(nums_a, nums_b))


def _flatten(outputs: list, skip: tuple[str, ...]) -> dict[str, list[tuple[dict, str]]]:
    """The strings of ``outputs`` by key, in nbval's order, as (container, key) places."""
    places: dict[str, list[tuple[dict, str]]] = defaultdict(list)
    for output in outputs:
        if output.get("output_type") == "stream":   # nbval keys a stream by its name
            places["stream:" + output.get("name", "")].append((output, "text"))
            continue
        for key in output.keys():
            if key in skip:
                continue
            if key == "data":
                for data_key in output["data"].keys():
                    if data_key not in skip:
                        places[data_key].append((output["data"], data_key))
            else:
                places[key].append((output, key))
    return places


def _copy_output(output: dict) -> dict:
    """A deep copy that keeps nbformat's attribute access (nbval reads ``output.name``)."""
    duplicate = copy.deepcopy(dict(output))
    try:
        import nbformat
    except ImportError:
        return duplicate
    return nbformat.from_dict(duplicate)


def align_numbers(test: list, ref: list, skip: tuple[str, ...],
                  sanitize: Callable[[str], str]) -> list:
    """A copy of ``test`` in which every text close to its stored twin is that twin.

    nbval then compares as usual: outputs that agree at tolerance compare equal,
    every other difference (and its diff in the report) is nbval's own.

    Parameters
    ----------
    test, ref : list of dict
        The fresh and the stored outputs of one cell (nbformat output dicts).
    skip : tuple of str
        Output keys and mime types nbval does not compare.
    sanitize : callable
        nbval's sanitizer (the regexes of ``nbval_sanitize.cfg``).

    Returns
    -------
    list of dict
        ``test`` with the agreeing texts replaced by the stored ones.
    """
    test = [_copy_output(output) for output in test]
    stored = _flatten(ref, skip)
    fresh = _flatten(test, skip)
    for key, ref_places in stored.items():
        for (ref_box, ref_key), (test_box, test_key) in zip(ref_places, fresh.get(key, [])):
            a, b = ref_box[ref_key], test_box[test_key]
            if isinstance(a, str) and isinstance(b, str) and a != b:
                if texts_close(sanitize(a), sanitize(b)):
                    test_box[test_key] = a
    return test


def install() -> None:
    """Make nbval compare every notebook's outputs by this module's rule."""
    import nbval.plugin

    cell = nbval.plugin.IPyNbCell
    if getattr(cell.compare_outputs, "_numeric_tolerance", False):
        return
    original = cell.compare_outputs

    def compare_outputs(self, test, ref, skip_compare=None):
        skip = tuple(skip_compare or self.parent.skip_compare)
        for outputs, which in ((ref, "stored"), (test, "fresh")):
            for key, places in _flatten(outputs, skip).items():
                for box, k in places:
                    text = box[k]
                    zeros = signed_zeros(text) if isinstance(text, str) else []
                    if zeros:
                        self.comparison_traceback = [
                            f"signed zero {zeros[0]!r} in the {which} output "
                            f"({key}): a rounding artefact the page must not show"]
                        return False
        return original(self, align_numbers(test, ref, skip, self.sanitize), ref,
                        skip_compare)

    compare_outputs._numeric_tolerance = True
    cell.compare_outputs = compare_outputs
