"""Performance indices, convergence times, control effort and chattering.

Errors are ``e = z_d - z``: separation ``sigma_d - sigma`` (m) and bearing
``wrap(phi_d - phi)`` (rad). Integrals use the trapezoidal rule over the
recorded samples of the whole run:

* ISE = ``int e^2 dt``, ITSE = ``int t e^2 dt``, IAE = ``int abs(e) dt``,
  ITAE = ``int t abs(e) dt``.

The convergence time is the first instant after which ``abs(e)`` stays inside a
band until the end of the run (``None`` if the last sample is outside). The
band is, by ``mode``:

* ``"desired"`` (default, thesis Table 4.1's "+-0.66 %"): ``tol * |desired value|``;
  for a bearing, the desired value is its representative in ``[0, 2 pi)``
  (:func:`bearing_band_reference`), so equivalent angles get the same band;
* ``"initial"``: ``tol * |e(0)|``;
* ``"absolute"``: ``tol`` in the error's own unit.

An empty band (a desired value or initial error of zero) holds only an error that
is zero at every sample: then the time is the first sample, otherwise ``None``.
"""

from __future__ import annotations

import math
import reprlib
from dataclasses import asdict, dataclass
from numbers import Integral, Real
from typing import Literal

import numpy as np

from . import _metric_core as core
from .errors import ParameterError, check_finite, check_nonnegative, check_positive

__all__ = ["IndexSet", "performance_indices", "convergence_time", "control_effort",
           "chattering", "chatters", "follower_metrics", "metrics_table",
           "bearing_band_reference", "DEFAULT_TOLERANCE", "CHATTER_MIN_REVERSALS",
           "CHATTER_MAX_GAP"]

#: The book's one definition of chattering (:func:`chatters`): at least this many slope
#: reversals (three oscillation periods) ...
CHATTER_MIN_REVERSALS = 6
#: ... each within this many seconds of the previous one (an oscillation at 20 Hz or
#: faster). The thesis' three continuous closed loops have no mode near it (the PID's only
#: oscillatory mode turns at about 1.6 rad/s, a period near 4 s): only a switching or a
#: sampled law oscillates that fast, while a transient passed down a chain reverses its
#: slope a few times at the loops' own, slower rates.
CHATTER_MAX_GAP = 0.025

DEFAULT_TOLERANCE = core.DEFAULT_TOLERANCE
#: ``mode`` of :func:`convergence_time` -> the band code of the shared core.
_MODES = {"desired": core.MODE_DESIRED, "initial": core.MODE_INITIAL,
          "absolute": core.MODE_ABSOLUTE}


def _trapz(y, t):
    return float(core.trapezoid(np.ascontiguousarray(y, dtype=float),
                                np.ascontiguousarray(t, dtype=float)))


@dataclass(frozen=True)
class IndexSet:
    """ISE, ITSE, IAE, ITAE of one error signal (units: e^2 s, e^2 s^2, e s, e s^2)."""

    ISE: float
    ITSE: float
    IAE: float
    ITAE: float

    def as_dict(self) -> dict:
        return asdict(self)


def _samples(name: str, value) -> np.ndarray:
    """``value`` as a float array, or :class:`ParameterError` naming ``name``.

    Only real numbers are samples: strings, bools, ``None`` and ragged lists are refused
    (``np.asarray(["a"], dtype=float)`` was numpy's bare ValueError, ``["1.0"]`` a 1.0).
    """
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):  # a ragged list
        arr = None
    if arr is None or arr.dtype.kind not in "iuf":
        raise ParameterError(f"{name} must be an array of numbers, got "
                             f"{reprlib.repr(value)}")
    return arr.astype(float, copy=False)


def _signal(t, e, name: str = "e"):
    t = _samples("t", t)
    e = _samples(name, e)
    if t.shape != e.shape or t.ndim != 1:
        raise ParameterError(f"t and {name} must be 1-D arrays of equal length, got {t.shape} "
                             f"and {e.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(e))):
        raise ParameterError(f"t and {name} must be finite (a stopped run has no indices)")
    # a time that goes back would enter the trapezoids with a negative width
    if t.size > 1 and not np.all(np.diff(t) > 0):
        k = int(np.argmin(np.diff(t) > 0))
        raise ParameterError(f"t must be strictly increasing (s), got t[{k}] = {float(t[k])!r} "
                             f"then t[{k + 1}] = {float(t[k + 1])!r}")
    return t, e


def bearing_band_reference(phi_d: float) -> float:
    """The representative of a desired bearing whose fraction is its band (rad).

    "0.66 % of the desired value" depends on which of the equivalent angles is
    stored: 4 pi/3 = 4.19 rad gives a band twice as wide as its equivalent
    -2 pi/3 = -2.09 rad. The band is defined on the representative in
    ``[0, 2 pi)`` (Python's floored ``phi_d % (2 pi)``), the form in which the
    thesis writes every bearing (pi/2, 2 pi/3, 3 pi/4, 4 pi/3). A bearing
    straight ahead (a multiple of 2 pi, to 1e-12 rad) has representative 0: its
    band is empty and its convergence time ``None`` unless the error is exactly
    zero; use ``mode="initial"`` or ``"absolute"`` for such slots.

    Raises
    ------
    ParameterError
        If ``phi_d`` is not a finite number.

    Examples
    --------
    >>> import math
    >>> math.isclose(bearing_band_reference(-2 * math.pi / 3), 4 * math.pi / 3)
    True
    >>> bearing_band_reference(2 * math.pi)
    0.0
    """
    # plain Python: the engine runs this function's translation (tools/pyjs.py)
    if isinstance(phi_d, bool) or not isinstance(phi_d, Real):  # numpy's numbers are Real
        raise ParameterError(f"phi_d must be a finite angle (rad), got {phi_d!r}")
    x = float(phi_d)
    if not math.isfinite(x):
        raise ParameterError(f"phi_d must be a finite angle (rad), got {phi_d!r}")
    return float(core.bearing_reference(x))


def performance_indices(t, e) -> IndexSet:
    """ISE, ITSE, IAE and ITAE of ``e(t)`` by the trapezoidal rule.

    Parameters
    ----------
    t : array_like, shape (N,)
        Times (s), increasing.
    e : array_like, shape (N,)
        Error samples (in the error's unit: m or rad).
    """
    t, e = _signal(t, e)
    # one pass, no integrand arrays: the trapezoids of e e, t e e, |e| and t |e| to the
    # last bit (the engine's metrics call the same core)
    out = np.empty(4)
    core.error_indices(np.ascontiguousarray(t), np.ascontiguousarray(e),
                       np.empty(4 * max(t.size - 1, 0)), out)
    return IndexSet(ISE=float(out[0]), ITSE=float(out[1]), IAE=float(out[2]),
                    ITAE=float(out[3]))


def convergence_time(t, e, tol: float = DEFAULT_TOLERANCE,
                     mode: Literal["desired", "initial", "absolute"] = "desired",
                     desired: float | None = None) -> float | None:
    """First time after which ``|e| <= band`` until the end; ``None`` if never.

    Parameters
    ----------
    t, e : array_like
        Times (s) and error samples.
    tol : float
        Relative tolerance (``mode`` "desired" or "initial") or absolute band.
    mode : {"desired", "initial", "absolute"}
    desired : float
        The desired value (``sigma_d`` in m or ``phi_d`` in rad), needed for
        ``mode="desired"``.
    """
    t, e = _signal(t, e)
    if t.size == 0:  # an empty signal integrates to zero, but enters no band
        raise ParameterError("t and e must hold at least one sample, got none")
    # numbers, finite (a NaN desired value or an infinite tol made every sample "in the
    # band"; a string compared as no number does); the band rule itself is shared code
    tol = check_positive("tol", tol)
    if not isinstance(mode, str):
        raise ParameterError(f"mode must be 'desired', 'initial' or 'absolute', got {mode!r}")
    if desired is not None:
        desired = check_finite("desired", desired)
    width = _band_width(tol, mode, desired, float(e[0]))
    k = core.entry_index(np.ascontiguousarray(e), width)
    return None if k < 0 else float(t[k])


def _band_width(tol: float, mode: str, desired: float | None, e0: float) -> float:
    """The half-width of the band of :func:`convergence_time`, its arguments checked.

    Plain Python: the in-browser engine runs this function's translation (tools/pyjs.py).

    Parameters
    ----------
    tol : float
        Relative tolerance (``mode`` "desired" or "initial") or absolute band, > 0.
    mode : {"desired", "initial", "absolute"}
    desired : float or None
        The desired value (``sigma_d`` in m or ``phi_d`` in rad), needed for
        ``mode="desired"``.
    e0 : float
        The first error sample (the error's unit).
    """
    if not tol > 0:
        raise ParameterError(f"tol must be > 0, got {tol!r}")
    if mode not in _MODES:
        raise ParameterError(f"mode must be 'desired', 'initial' or 'absolute', got {mode!r}")
    if mode == "desired" and desired is None:
        raise ParameterError("desired must be given for mode='desired'")
    # An empty band (a zero desired value or initial error) holds only an error that is zero
    # throughout: a tail of exact zeros after a transient is rounding luck (it differs
    # between two libms), so it does not count as converging.
    return core.band(_MODES[mode], float(tol), 0.0 if desired is None else float(desired),
                     float(e0))


def control_effort(t, u) -> dict:
    """Peak and integrated effort of inputs ``u`` of shape (N, 2) = ``(v, omega)``.

    Returns ``peak_v`` (m/s), ``peak_omega`` (rad/s), ``int_v2`` (m^2/s),
    ``int_omega2`` (rad^2/s).

    Parameters
    ----------
    t : array_like, shape (N,)
        Times (s), increasing.
    u : array_like, shape (N, 2)
        Inputs ``(v, omega)`` in m/s, rad/s.
    """
    t = _samples("t", t)
    u = _samples("u", u)
    if u.ndim != 2 or u.shape[1:] != (2,) or t.shape != u.shape[:1]:
        raise ParameterError(f"t and u must have shapes (N,) and (N, 2) = (v, omega), got "
                             f"{t.shape} and {u.shape}")
    _signal(t, u[:, 0], "u")  # finite, increasing times
    _signal(t, u[:, 1], "u")
    if t.size == 0:  # no peak of nothing (it was -inf)
        raise ParameterError("t and u must hold at least one sample, got none")
    v, w = np.ascontiguousarray(u[:, 0]), np.ascontiguousarray(u[:, 1])
    return {"peak_v": float(core.peak_abs(v)), "peak_omega": float(core.peak_abs(w)),
            "int_v2": _trapz(v * v, t), "int_omega2": _trapz(w * w, t)}


def chattering(t, w, t_start: float = 0.0, rel_threshold: float = core.REL_THRESHOLD,
               abs_threshold: float = core.ABS_THRESHOLD) -> dict:
    """Chattering of a signal (usually omega) after ``t_start``.

    Returns ``total_variation`` (sum of ``abs(w[k+1] - w[k])``) and
    ``reversals``, the number of sign changes of the increments
    ``w[k+1] - w[k]`` whose size exceeds
    ``max(rel_threshold * max(abs(w)), abs_threshold)``: rounding noise on a
    flat (converged) signal therefore does not count, whatever its level.

    Parameters
    ----------
    t : array_like, shape (N,)
        Times (s).
    w : array_like, shape (N,)
        The signal (usually omega, rad/s).
    t_start : float
        Start (s) of the window counted.
    rel_threshold : float
        Smallest increment counted, relative to ``max(abs(w))`` (dimensionless).
    abs_threshold : float
        Smallest increment counted, in the signal's unit (rad/s for omega).
    """
    t, w = _signal(t, w, "w")
    t_start = check_finite("t_start", t_start)
    rel_threshold = check_nonnegative("rel_threshold", rel_threshold)
    abs_threshold = check_nonnegative("abs_threshold", abs_threshold)
    w = np.ascontiguousarray(w[t >= t_start])
    if len(w) < 3:
        return {"total_variation": 0.0, "reversals": 0}
    threshold = max(rel_threshold * float(core.peak_abs(w)), abs_threshold)
    return {"total_variation": float(core.total_variation(w)),
            "reversals": int(core.reversals(w, threshold))}


def chatters(t, w, window: tuple[float, float] | None = None, reference=None,
             min_reversals: int = CHATTER_MIN_REVERSALS, max_gap: float = CHATTER_MAX_GAP,
             rel_threshold: float = 1e-6, abs_threshold: float = 1e-9) -> dict:
    """Whether a control signal chatters in a window: the book's one definition.

    A signal chatters when, within ``window``, its deviation from ``reference`` (the
    smooth value it would have in formation, so that the path's own turns never count)
    reverses its slope at least ``min_reversals`` times in a row with at most ``max_gap``
    seconds between consecutive reversals: a sustained oscillation at ``1 / (2 max_gap)``
    Hz or faster. Increments below the thresholds of :func:`chattering` do not count.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times (s).
    w : array_like, shape (n,)
        The signal, usually the turn rate omega (rad/s).
    window : (float, float), optional
        ``(start, end)`` in s, both included; default the whole signal.
    reference : array_like, shape (n,), optional
        The smooth value ``w`` is compared with, same unit (default 0).
    min_reversals : int, optional
        Reversals that make an oscillation (default :data:`CHATTER_MIN_REVERSALS`).
    max_gap : float, optional
        Largest time between consecutive reversals of one oscillation (s), default
        :data:`CHATTER_MAX_GAP`.
    rel_threshold : float, optional
        Smallest increment counted, relative to ``max |w|`` (as in :func:`chattering`).
    abs_threshold : float, optional
        Smallest increment counted, in the signal's own units (as in :func:`chattering`).

    Returns
    -------
    dict
        ``chatters`` (bool), ``burst`` (the most reversals in one run of reversals at most
        ``max_gap`` apart), ``reversals`` (all slope reversals in the window),
        ``window`` (s).
    """
    t, w = _signal(t, w, "w")
    if reference is not None:
        ref = _samples("reference", reference)
        if ref.shape not in ((), w.shape):
            raise ParameterError(f"reference must be a number or an array of the shape of w "
                                 f"{w.shape}, got shape {ref.shape}")
        if not np.all(np.isfinite(ref)):
            raise ParameterError("reference must be finite")
        w = w - ref
    if window is None:
        lo, hi = (float(t[0]), float(t[-1])) if len(t) else (0.0, 0.0)
    else:
        if isinstance(window, (str, bytes)) or not hasattr(window, "__len__") \
                or len(window) != 2:
            raise ParameterError(f"window must be (start, end) in s, got {window!r}")
        lo, hi = check_finite("window start", window[0]), check_finite("window end", window[1])
        if not hi > lo:
            raise ParameterError(f"window must be (start, end) with end > start, got {window!r}")
    if isinstance(min_reversals, bool) or not (isinstance(min_reversals, Integral)
                                               and min_reversals >= 1):
        raise ParameterError(f"min_reversals must be an integer >= 1, got {min_reversals!r}")
    max_gap = check_positive("max_gap", max_gap, "s")
    rel_threshold = check_nonnegative("rel_threshold", rel_threshold)
    abs_threshold = check_nonnegative("abs_threshold", abs_threshold)
    m = (t >= lo) & (t <= hi)
    t, w = t[m], w[m]
    out = {"chatters": False, "burst": 0, "reversals": 0, "window": (lo, hi)}
    if len(w) < 3:
        return out
    d = np.diff(w)
    threshold = max(rel_threshold * float(np.max(np.abs(w))), abs_threshold)
    keep = np.abs(d) > threshold
    d, td = d[keep], t[1:][keep]
    if len(d) < 2:
        return out
    at = td[1:][np.sign(d[1:]) != np.sign(d[:-1])]      # when each reversal happens
    burst = best = min(len(at), 1)
    for gap in np.diff(at):
        burst = burst + 1 if gap <= max_gap else 1
        best = max(best, burst)
    out.update(burst=int(best), reversals=int(len(at)), chatters=bool(best >= min_reversals))
    return out


#: What :func:`follower_metrics` reads of a run: a ``SimulationResult`` has them all.
_RUN_FIELDS = ("formation", "followers", "t", "e_sigma", "e_phi", "inputs")


def _check_result(result) -> None:
    """:class:`ParameterError` naming ``result`` unless it is a run (a ``SimulationResult``:
    checked by what it holds, since the simulator imports this module)."""
    batch = callable(getattr(result, "result", None))  # a BatchResult: runs, not a run
    if not batch and all(hasattr(result, name) for name in _RUN_FIELDS):
        return
    hint = " (one run of a batch is batch.result(b))" if batch else ""
    raise ParameterError(f"result must be a SimulationResult (a run of formation_lib.simulate, "
                         f"or the partial run of a SimulationDiverged){hint}, got "
                         f"{type(result).__name__}")


def follower_metrics(result, tol: float = DEFAULT_TOLERANCE, mode: str = "desired") -> dict:
    """All metrics of every follower of a :class:`~formation_lib.SimulationResult`.

    Returns ``{name: {"separation": {...}, "bearing": {...}, "effort": {...},
    "chattering": {...}}}``; each error entry holds ISE, ITSE, IAE, ITAE,
    ``convergence_time`` and ``final_error``.

    Parameters
    ----------
    result : SimulationResult
        A run (:func:`formation_lib.simulate`).
    tol : float
        Relative band (dimensionless) of the convergence times (default 0.66 %, as in
        Table 4.1).
    mode : {"desired", "initial", "absolute"}
        What ``tol`` is relative to (see :func:`convergence_time`).

    Raises
    ------
    ParameterError
        If ``result`` is not a :class:`~formation_lib.SimulationResult`, or ``tol`` or
        ``mode`` is out of range.
    """
    _check_result(result)
    out = {}
    form = result.formation
    for j, name in enumerate(result.followers):
        i = j + 1
        entry = {}
        for key, e, desired in (("separation", result.e_sigma[:, j], form.sigma_d[i]),
                                ("bearing", result.e_phi[:, j],
                                 bearing_band_reference(form.phi_d[i]))):
            d = performance_indices(result.t, e).as_dict()
            d["convergence_time"] = convergence_time(result.t, e, tol, mode, desired)
            d["final_error"] = float(e[-1])
            entry[key] = d
        entry["effort"] = control_effort(result.t, result.inputs[:, i])
        entry["chattering"] = chattering(result.t, result.inputs[:, i, 1])
        out[name] = entry
    return out


def metrics_table(result, which: str = "separation", tol: float = DEFAULT_TOLERANCE):
    """Rows ``(name, ISE, ITSE, IAE, ITAE, convergence_time)`` for one error.

    Parameters
    ----------
    result : SimulationResult
        A run (:func:`formation_lib.simulate`).
    which : {"separation", "bearing"}
        The error tabulated.
    tol : float
        Relative band (dimensionless) of the convergence times (default 0.66 %, as in
        Table 4.1).
    """
    if which not in ("separation", "bearing"):
        raise ParameterError(f"which must be 'separation' or 'bearing', got {which!r}")
    m = follower_metrics(result, tol)
    return [(n, v[which]["ISE"], v[which]["ITSE"], v[which]["IAE"], v[which]["ITAE"],
             v[which]["convergence_time"]) for n, v in m.items()]
