"""Display helpers shared by the notebooks: number formatting, scenario notes as
Markdown, claim tables, and the convergence summary the chapter-4 pages print.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Sequence
from typing import Any

from ..errors import ParameterError
from ..scenario import Scenario, load_scenario
from ..signals import convergence_summary
from ..thesis.claims import claims_html

__all__ = [
    "claims_html",
    "glue_value",
    "glue_shown",
    "glue_markdown",
    "convergence_summary",
    "scenario_markdown",
    "format_number",
    "stable_format",
    "rounded",
    "bounded_by",
    "lower_bound",
    "upper_bound",
    "zero_to_rounding",
    "listing",
    "METRIC_COLUMNS",
]

#: How far a value may move (relative) without its displayed digits changing: the
#: notebook tier's tolerance (README, "Comparing notebook outputs").
DISPLAY_RTOL = 1e-9


def _real(what: str, x: Any) -> float:
    """``float(x)`` of a real number (NaN and inf included), else ParameterError naming
    ``what``: a string was Python's "could not convert", an array numpy's TypeError."""
    import numpy as np

    if isinstance(x, (str, bytes, bool, np.bool_)) or np.ndim(x) != 0:
        raise ParameterError(f"{what} must be a number, got {x!r}"[:300])
    try:
        return float(x)
    except (TypeError, ValueError):
        raise ParameterError(f"{what} must be a number, got {x!r}"[:300]) from None


def _whole(what: str, n: Any, low: int, high: int) -> int:
    """``int(n)`` of a whole number (a numpy integer too) in ``[low, high]``, else
    ParameterError."""
    import numpy as np

    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not low <= n <= high:
        raise ParameterError(f"{what} must be a whole number from {low} to {high}, got {n!r}")
    return int(n)


def format_number(x: float | None, digits: int = 4) -> str:
    """How the metrics table prints a number: ``digits`` significant digits, "—" for None.

    Parameters
    ----------
    x : float or None
        The number (in its own unit; only its digits are formatted).
    digits : int
        Significant digits (a count).
    """
    if x is None:
        return "—"
    x = _real("x", x)
    digits = _whole("digits", digits, 1, 17)  # 0 or -1: "Format specifier missing precision"
    if not math.isfinite(x):
        return str(x)
    return f"{x:.{digits}g}"


def rounded(x: Any, decimals: int) -> Any:
    """``numpy.round(x, decimals)`` without signed zeros.

    A value that rounds to zero from below prints as ``-0.0`` (``-0.000`` at three
    decimals): a rounding artefact, not a result, and never shown on a page.

    Parameters
    ----------
    x : float or array_like
        The value(s), in any unit.
    decimals : int
        Decimals kept.

    Returns
    -------
    float or numpy.ndarray
        The rounded value(s), with every zero positive.

    Examples
    --------
    >>> rounded(-1e-12, 6), rounded([-0.0004, 0.5], 3).tolist()
    (0.0, [0.0, 0.5])
    """
    import numpy as np

    if isinstance(decimals, bool) or not isinstance(decimals, numbers.Integral):
        raise ParameterError(f"decimals must be an integer, got {decimals!r}")
    arr = np.asarray(x) if not isinstance(x, (str, bytes)) else None
    if arr is None or arr.dtype.kind not in "iuf":  # "a" was numpy's bare TypeError
        raise ParameterError(f"x must be a number or an array of numbers, got {x!r}")
    out = np.round(x, decimals) + 0.0          # -0.0 + 0.0 is +0.0
    return float(out) if np.ndim(out) == 0 else out


def stable_format(x: float, spec: str, rtol: float = DISPLAY_RTOL) -> str:
    """``format(x, spec)``, refused when the digits shown could differ on another machine.

    A value that sits within ``rtol`` (relative) of a rounding boundary of ``spec`` would
    print differently after a last-bit change (another BLAS, CPU target or libm): the
    page would then depend on the machine. Such a value raises instead of printing.
    Signed zeros print as zeros.

    Parameters
    ----------
    x : float
        The value, in its own units.
    spec : str
        A format specification (``".3f"``, ``"+.6f"``, ``".2e"``).
    rtol : float, optional
        Relative perturbation (dimensionless) the digits must survive; default 1e-9.

    Returns
    -------
    str
        The formatted value.

    Raises
    ------
    ValueError
        When ``x * (1 - rtol)`` and ``x * (1 + rtol)`` format differently.

    Examples
    --------
    >>> stable_format(-1e-12, "+.6f")
    '+0.000000'
    >>> stable_format(0.1234, ".2f")
    '0.12'
    """
    def show(v: float) -> str:
        text = format(v, spec)
        if text.startswith("-") and not any(c in text[1:] for c in "123456789"):
            text = format(0.0, spec)        # a negative value that rounds to zero
        return text

    x = _real("x", x)
    if not isinstance(spec, str):
        raise ParameterError(f"spec must be a format specification such as '.3f', got "
                             f"{spec!r}")
    try:
        low, high = show(x * (1 - rtol)), show(x * (1 + rtol))
    except ValueError as exc:  # "Unknown format code 'z' for object of type 'float'"
        raise ParameterError(f"spec must be a format specification for a float such as "
                             f"'.3f', got {spec!r} ({exc})") from None
    if low != high or show(x) != low:
        raise ValueError(f"{x!r} sits on a rounding boundary of the format {spec!r} "
                         f"({low} against {high} within {rtol:g} relative): show fewer or "
                         "more digits")
    return show(x)


def bounded_by(x: float, bound: float, what: str = "value") -> float:
    """``bound``, after checking ``|x| < bound``: a round-off value glued as a bound.

    A value that is zero up to rounding (1e-15 here, 4e-16 on another machine) is
    not a result; the page states a bound it is below ("below 1e-12 m"). The check
    is the claim: it fails loudly when the value is not below the stated bound.

    Parameters
    ----------
    x : float
        The value, in its own unit.
    bound : float
        The stated bound, in the value's own unit, > 0.
    what : str, optional
        What the value is, for the error message.

    Returns
    -------
    float
        ``bound``.

    Raises
    ------
    ValueError
        When ``|x| >= bound`` (or ``x`` is not finite, or ``bound <= 0``).

    Examples
    --------
    >>> bounded_by(3.1e-15, 1e-12)
    1e-12
    """
    x, bound = _real(what, x), _real("bound", bound)
    if not bound > 0:
        raise ValueError(f"bound must be > 0, got {bound!r}")
    if not (math.isfinite(x) and abs(x) < bound):
        raise ValueError(f"{what} = {x!r} is not below the stated bound {bound:g}")
    return bound


def _directed(x: float, decimals: int, down: bool, rtol: float, what: str) -> float:
    decimals = _whole("decimals", decimals, 0, 12)  # np.int64(2) was refused
    x = _real(what, x)
    if not math.isfinite(x):
        raise ValueError(f"{what} = {x!r} is not finite")
    scale = 10.0 ** decimals
    if not math.isfinite(x * scale * (1 + rtol)):  # 1e308: math.floor(inf) overflowed
        raise ParameterError(f"{what} must be small enough to show with {decimals} decimals, "
                             f"got {x!r}")
    step = math.floor if down else math.ceil
    low, high = step(x * scale * (1 - rtol)), step(x * scale * (1 + rtol))
    if low != high:
        raise ValueError(f"{what} = {x!r} sits within {rtol:g} (relative) of a multiple of "
                         f"{1 / scale:g}: its bound would depend on the last bit; show fewer "
                         "or more decimals")
    return round(low / scale, decimals)


def lower_bound(x: float, decimals: int, what: str = "value",
                rtol: float = DISPLAY_RTOL) -> float:
    """The largest number with ``decimals`` decimals that is ``<= x``: what "at least"
    may print.

    ``f"{1.285:.2f}"`` prints ``1.29``, which "at least 1.29" turns into a false
    statement about 1.285. This rounds towards minus infinity instead.

    Parameters
    ----------
    x : float
        The value, in its own unit.
    decimals : int
        Decimals shown, in [0, 12].
    what : str, optional
        What the value is, for the error message.
    rtol : float, optional
        A value within ``rtol`` (relative) of a multiple of ``10**-decimals`` is refused,
        since its bound would change with the last bit (default 1e-9).

    Returns
    -------
    float
        The bound, in the value's unit.

    Raises
    ------
    ValueError
        When ``x`` is not finite, ``decimals`` is out of range, or the bound is not
        stable to ``rtol``.

    Examples
    --------
    >>> lower_bound(1.2850339, 2), lower_bound(0.2346, 3)
    (1.28, 0.234)
    """
    return _directed(x, decimals, True, rtol, what)


def upper_bound(x: float, decimals: int, what: str = "value",
                rtol: float = DISPLAY_RTOL) -> float:
    """The smallest number with ``decimals`` decimals that is ``>= x``: what "at most" or
    "no ... exceeds" may print (:func:`lower_bound` rounding the other way).

    Examples
    --------
    >>> upper_bound(0.0014138, 3), upper_bound(1.2850339, 2)
    (0.002, 1.29)
    """
    return _directed(x, decimals, False, rtol, what)


def zero_to_rounding(x: float, atol: float = 1e-12, what: str = "value") -> float:
    """``0.0``, after checking ``|x| <= atol``: a value the mathematics says is zero.

    Parameters
    ----------
    x : float
        The value, in its own unit.
    atol : float, optional
        The largest round-off accepted, in the value's own unit; default 1e-12.
    what : str, optional
        What the value is, for the error message.

    Returns
    -------
    float
        ``0.0``.

    Raises
    ------
    ValueError
        When ``|x| > atol`` or ``x`` is not finite.

    Examples
    --------
    >>> zero_to_rounding(-2.2e-16)
    0.0
    """
    x = _real(what, x)
    if not (math.isfinite(x) and abs(x) <= atol):
        raise ValueError(f"{what} = {x!r} is not zero to rounding (|x| > {atol:g})")
    return 0.0


def listing(items: Sequence[str], empty: str = "none", conjunction: str = "and") -> str:
    """Items as an English list ("a", "a and b", "a, b and c"), ``empty`` when there are none.

    A page's list of rows, runs or conditions ("helps 4.2 PID and 4.4 PID") is glued
    from this, so that the words and the count come from the computation.

    Parameters
    ----------
    items : sequence of str
        The items, in order.
    empty : str, optional
        What an empty list reads as (default "none").
    conjunction : str, optional
        The word before the last item (default "and").

    Examples
    --------
    >>> listing(["4.2 PID", "4.4 PID", "4.5 BS"]), listing([])
    ('4.2 PID, 4.4 PID and 4.5 BS', 'none')
    """
    if isinstance(items, str) or not isinstance(items, (Sequence, set, frozenset, dict)):
        # a str was listed letter by letter ("a, b and c"), None a TypeError
        raise ParameterError(f"items must be a sequence of str, got {items!r}"[:300])
    items = [str(i) for i in items]
    if not items:
        return empty
    if len(items) == 1:
        return items[0]
    return ", ".join(items[:-1]) + f" {conjunction} " + items[-1]


#: Columns of the metrics table: (header, path into follower_metrics' entry).
METRIC_COLUMNS: tuple[tuple[str, tuple[str, str]], ...] = (
    ("σ ISE", ("separation", "ISE")), ("σ ITSE", ("separation", "ITSE")),
    ("σ IAE", ("separation", "IAE")), ("σ ITAE", ("separation", "ITAE")),
    ("σ t_c (s)", ("separation", "convergence_time")),
    ("φ ISE", ("bearing", "ISE")), ("φ ITSE", ("bearing", "ITSE")),
    ("φ IAE", ("bearing", "IAE")), ("φ ITAE", ("bearing", "ITAE")),
    ("φ t_c (s)", ("bearing", "convergence_time")),
    ("peak |v| (m/s)", ("effort", "peak_v")), ("peak |ω| (rad/s)", ("effort", "peak_omega")),
)


def _md_value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_md_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return ", ".join(f"{k} = {_md_value(x)}" for k, x in v.items())
    return str(v)


def scenario_markdown(scenario: Scenario | str, notes: Sequence[str] | None = None,
                      conditions: bool = True) -> str:
    """A scenario's conditions and its notes as a Markdown list.

    Parameters
    ----------
    scenario : Scenario or str
    notes : sequence of str, optional
        Which ``[notes]`` entries to include (default: all).
    conditions : bool
        Include the conditions (horizon, step, c, leader, followers).
    """
    sc = load_scenario(scenario)
    if notes is not None and (isinstance(notes, str) or not isinstance(notes, Iterable)):
        # a str was read letter by letter: no note matched, and none was shown
        raise ParameterError(f"notes must be a list of [notes] keys ({', '.join(sc.notes)}), "
                             f"got {notes!r}")
    lines = []
    if conditions:
        lines.append(f"- **scenario** `{sc.name}`: horizon {sc.duration:g} s, step "
                     f"dt = {sc.dt:g} s, c = {sc.c:g} m")
        lines.append(f"- **leader**: pose {_md_value(list(sc.leader.pose))}, motion "
                     f"{_md_value(sc.leader.motion.spec())}")
        for f in sc.followers:
            lines.append(f"- **{f.name}** follows {f.leader}: start pose "
                         f"{_md_value(list(f.pose))}, sigma_d = {f.sigma_d:g} m, phi_d = "
                         f"{math.degrees(f.phi_d):.6g} deg, controller "
                         f"{_md_value(f.controller.spec())}")
    keys = list(sc.notes) if notes is None else [k for k in notes if k in sc.notes]
    for k in keys:
        lines.append(f"- *{k.replace('_', ' ')}* (chosen where the thesis is silent): "
                     f"{sc.notes[k]}")
    return "\n".join(lines) + "\n"


#: myst_nb's prefix for glued outputs (``myst_nb.ext.glue.GLUE_PREFIX``).
GLUE_PREFIX = "application/papermill.record/"


def _glue(key: str, value: Any) -> None:
    """The display message of ``myst_nb.glue(key, value, display=False)``, written here.

    Importing ``myst_nb.ext.glue`` imports nbformat and jsonschema, whose URI grammar
    takes seconds to build: in every kernel, every Voilà dashboard included. The message
    is all the book needs (a unit test compares it with myst_nb's).
    """
    from IPython.core.formatters import format_display_data
    from IPython.core.interactiveshell import InteractiveShell
    from IPython.display import display

    if not InteractiveShell.initialized():  # a plain script: nothing to glue into
        return
    bundle, metadata = format_display_data(value)
    metadata["scrapbook"] = {"name": key, "mime_prefix": GLUE_PREFIX}
    display({GLUE_PREFIX + k: v for k, v in bundle.items()}, raw=True, metadata=metadata)


def glue_value(key: str, value: Any) -> None:
    """Glue a value for the book's text (``{glue:text}`key```), without showing it.

    numpy scalars become Python numbers, so the text formats them like any float.
    Does nothing where ``myst_nb`` is not installed.

    Parameters
    ----------
    key : str
        The glue key the book's text refers to (``{glue:text}`key```).
    value : object
        The value (a number keeps its unit from the text that cites it).
    """
    if hasattr(value, "item") and getattr(value, "ndim", 0) == 0:
        value = value.item()
    _glue(key, value)


def glue_shown(key: str, value: float, spec: str, rtol: float = 1e-5) -> float:
    """Glue ``value`` as the page shows it: rounded to the digits of ``spec``.

    For a value that moves in its sixth or seventh digit with the last bits of a run (a
    run with actuator limits amplifies them): the stored output is then the figure the
    reader sees, equal on every machine, and a value near a rounding boundary of
    ``spec`` fails loudly (:func:`stable_format`) instead of printing other digits
    elsewhere. The text must cite ``key`` with ``spec`` (or fewer digits).

    Parameters
    ----------
    key : str
        The glue key the book's text refers to.
    value : float
        The value, in the unit the text gives it.
    spec : str
        The format the text cites it with: fixed (``".3f"``), exponent (``".0e"``) or
        general (``".3g"``).
    rtol : float, optional
        Relative change (dimensionless) the shown digits must survive; default 1e-5
        (ten times the 1.2e-6 by which a run with actuator limits moved when the
        kernel's trigonometry changed).

    Returns
    -------
    float
        The value glued.

    Examples
    --------
    >>> glue_shown("x", 1.2345678, ".2f")
    1.23
    """
    if not isinstance(spec, str) or not spec or spec[-1] not in "efg":
        raise ParameterError(f"spec must be a fixed, exponent or general format such as '.3f', "
                         f"got {spec!r}")
    shown = float(stable_format(value, spec, rtol))
    glue_value(key, shown)
    return shown


def glue_markdown(key: str, text: str) -> str:
    """Glue Markdown for the book's text and return it (print it, so nbval checks it).

    Parameters
    ----------
    key : str
        The glue key the book's text refers to.
    text : str
        Markdown.
    """
    from IPython.display import Markdown

    _glue(key, Markdown(text))
    return text
