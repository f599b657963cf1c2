"""The verdicts of the chapter-4 pages (thesis 4.2-4.5), as functions that can fail.

The pages on thesis sections 4.2-4.5 glue their numbers; the words around them
("agrees", "closest", "last", "does not depend on the horizon", "set before the
first switch", "the needed gain grows down the chain") come from these functions, so
that a word flips when its number does. Each returns the verdict with the numbers
it rests on.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import ParameterError, check_finite
from ..simulator import SimulationResult
from .claims import ClaimCheck
from .tables import INDEX_NAMES, AnalysisRun, IndexRow, index_table

__all__ = [
    "VELOCITY_MATCH_4_29",
    "AGREE_FACTOR",
    "factor_off",
    "index_agreement",
    "closest_row",
    "claim_last",
    "claim_first",
    "horizon_dependence",
    "accrued_share",
    "matching_bearings",
    "ism_needed_gain",
    "pid_outcome_markdown",
    "verdict_count_markdown",
    "listing",
]

#: The times (s) at which thesis 4.5.1 reads each follower's velocities off its Figure 4.29:
#: "the follower with: ISM, BS, PID will match the leader's linear velocity respectively at
#: 0.8s, 0.8s, 1.9s and its (the leader's) angular velocity at 0.5s, 0.95s, 1.4s".
#: Typed from the thesis (kept here, not in :mod:`~formation_lib.thesis.data`, whose text
#: enters the studies' digests).
VELOCITY_MATCH_4_29: dict[str, dict[str, float]] = {
    "v": {"ISM": 0.8, "BS": 0.8, "PID": 1.9},
    "omega": {"ISM": 0.5, "BS": 0.95, "PID": 1.4},
}

#: A recomputed index "agrees" with the printed one within this factor (the factor of
#: :func:`formation_lib.thesis.forensics.agreement`).
AGREE_FACTOR = 2.0


def factor_off(ratio: float) -> float:
    """How far a ratio ours / thesis is from 1, as a factor >= 1: ``max(r, 1/r)``.

    Parameters
    ----------
    ratio : float
        Ours / thesis (dimensionless), > 0.

    Examples
    --------
    >>> factor_off(0.5), factor_off(2.0), factor_off(1.0)
    (2.0, 2.0, 1.0)
    """
    if isinstance(ratio, (bool, str, bytes)) or not isinstance(
            ratio, (int, float, np.integer, np.floating)) or not ratio > 0:
        raise ParameterError(f"ratio must be > 0, got {ratio!r}")  # None, "1": not bare
    return max(ratio, 1.0 / ratio)


def index_agreement(row: IndexRow, factor: float = AGREE_FACTOR) -> dict[str, list[str]]:
    """Which indices of one row agree with the thesis within ``factor``, and which do not.

    Parameters
    ----------
    row : IndexRow
        One controller's recomputed and printed indices.
    factor : float
        Largest factor (dimensionless, > 1) between ours and the thesis' that agrees.

    Returns
    -------
    dict
        ``{"agree": [index names], "disagree": [index names]}`` in ISE, ITSE, IAE,
        ITAE order.
    """
    if not factor > 1:
        raise ParameterError(f"factor must be > 1, got {factor!r}")
    if row.ours is None:
        raise ParameterError(f"row {row.controller!r} has no recomputed values (diverged)")
    out: dict[str, list[str]] = {"agree": [], "disagree": []}
    for name, r in zip(INDEX_NAMES, row.ratio):
        ok = r is not None and r > 0 and factor_off(r) <= factor
        out["agree" if ok else "disagree"].append(name)
    return out


def closest_row(rows: Mapping[str, Sequence[float]]) -> dict[str, Any]:
    """The row whose ratios ours / thesis lie closest to 1 (smallest worst factor).

    Parameters
    ----------
    rows : mapping
        ``{label: ratios}``, each ratio > 0 (dimensionless).

    Returns
    -------
    dict
        ``closest`` (label), ``worst`` (``{label: worst factor}``) and ``runner_up``
        (label of the second closest, or None).
    """
    if not rows:
        raise ParameterError("rows must hold at least one row of ratios")
    worst = {k: max(factor_off(r) for r in v) for k, v in rows.items()}
    order = sorted(worst, key=lambda k: worst[k])
    return {"closest": order[0], "worst": worst,
            "runner_up": order[1] if len(order) > 1 else None}


def _time_order(times: Mapping[str, float | None], controller: str, rank: str,
                what: str) -> ClaimCheck:
    """Whether ``controller`` is strictly first or last of ``times`` (None: never)."""
    if controller not in times:
        raise ParameterError(f"controller must be one of {list(times)}, got {controller!r}")

    def late(t):
        return math.inf if t is None else t

    others = [late(t) for k, t in times.items() if k != controller]
    mine = late(times[controller])
    if rank == "first":      # never reaching it is never first, even against other nevers
        holds = bool(others) and math.isfinite(mine) and mine < min(others)
    else:
        holds = bool(others) and mine > max(others)
    order = sorted(times, key=lambda k: late(times[k]))
    return ClaimCheck(f"{controller} is {rank}{' (' + what + ')' if what else ''}", holds,
                      {"times": dict(times), "order": order})


def claim_last(times: Mapping[str, float | None], controller: str,
               what: str = "") -> ClaimCheck:
    """``controller`` is the last of ``times`` (strictly the largest).

    Parameters
    ----------
    times : mapping
        ``{controller: time (s)}``; ``None`` counts as never (infinitely late).
    controller : str
        The controller claimed last.
    what : str
        What the times are (for the claim's text).
    """
    return _time_order(times, controller, "last", what)


def claim_first(times: Mapping[str, float | None], controller: str,
                what: str = "") -> ClaimCheck:
    """``controller`` is the first of ``times`` (strictly the smallest; None: never).

    Parameters
    ----------
    times : mapping
        ``{controller: time (s)}``; ``None`` counts as never (infinitely late).
    controller : str
        The controller claimed first.
    what : str
        What the times are (for the claim's text).
    """
    return _time_order(times, controller, "first", what)


def horizon_dependence(run: AnalysisRun | SimulationResult, number: str,
                       horizons: Sequence[float], rtol: float = 1e-3) -> dict[str, Any]:
    """How an index table changes with the integration horizon.

    An index "depends on the horizon" beyond the first one if it grows by more than
    ``rtol`` (relative) between the shortest horizon and the whole run.

    Parameters
    ----------
    run : AnalysisRun or SimulationResult
        The run of the table.
    number : str
        Thesis table (``"4.2"``-``"4.5"``).
    horizons : sequence of float
        Horizons (s), each > 0; the whole run is added last.
    rtol : float
        Relative change (dimensionless, > 0) below which an index counts as unchanged.

    Returns
    -------
    dict
        ``values``: ``{controller: {index: [value per horizon, whole run last]}}``;
        ``changes``: ``{controller: [indices that change]}``; ``growth``:
        ``{controller: {index: whole-run value / first-horizon value}}``.
    """
    if not rtol > 0:
        raise ParameterError(f"rtol must be > 0, got {rtol!r}")
    if not horizons:
        raise ParameterError("horizons must hold at least one horizon (s)")
    tables = [index_table(number, run, horizon=float(h)) for h in horizons]
    tables.append(index_table(number, run))
    values: dict[str, dict[str, list[float]]] = {}
    changes: dict[str, list[str]] = {}
    growth: dict[str, dict[str, float]] = {}
    for row in tables[-1].rows:
        c = row.controller
        if row.ours is None:
            continue
        values[c] = {n: [t.value(c, n) for t in tables] for n in INDEX_NAMES}
        growth[c] = {n: v[-1] / v[0] for n, v in values[c].items()}
        changes[c] = [n for n in INDEX_NAMES if abs(growth[c][n] - 1.0) > rtol]
    return {"values": values, "changes": changes, "growth": growth,
            "horizons": [*map(float, horizons), tables[-1].horizon]}


def accrued_share(run: AnalysisRun | SimulationResult, number: str, t_split: float
                  ) -> dict[str, dict[str, float]]:
    """The share of each index of a table that accrues before ``t_split``.

    Parameters
    ----------
    run : AnalysisRun or SimulationResult
        The run of the table.
    number : str
        Thesis table (``"4.2"``-``"4.5"``).
    t_split : float
        The instant (s), > 0, before which the share is taken.

    Returns
    -------
    dict
        ``{controller: {index: value on [0, t_split] / value on the whole run}}``.
    """
    if not t_split > 0:
        raise ParameterError(f"t_split must be > 0 s, got {t_split!r}")
    before = index_table(number, run, horizon=float(t_split))
    whole = index_table(number, run)
    out = {}
    for row in whole.rows:
        if row.ours is None:
            continue
        out[row.controller] = {n: before.value(row.controller, n) / whole.value(row.controller, n)
                               for n in INDEX_NAMES}
    return out


def matching_bearings(sigma_d: float, v_l: float, omega_l: float, c: float
                      ) -> tuple[float, float]:
    """The desired bearings at which a follower circles exactly as fast as its leader.

    Behind a leader circling with ``(v_l, omega_l)``, a follower in formation drives at
    ``v_f = |omega_l| sqrt(R^2 - c^2)`` (:func:`~formation_lib.thesis.circle_follower_inputs`),
    with ``R`` the distance of its desired point from the circle's centre
    ``(0, v_l/omega_l)``. ``v_f = v_l`` needs ``R^2 = (v_l/omega_l)^2 + c^2``, that is
    ``sin phi_d = (sigma_d^2 - c^2) omega_l / (2 sigma_d v_l)``: two bearings, ``phi``
    and ``pi - phi``.

    Parameters
    ----------
    sigma_d : float
        Desired separation (m), > c.
    v_l, omega_l : float
        The leader's inputs (m/s, > 0; rad/s, non-zero).
    c : float
        Front-point offset (m), > 0.

    Returns
    -------
    tuple of float
        The two bearings (rad), in [-pi/2, 3 pi/2).

    Raises
    ------
    ParameterError
        If no bearing gives the leader's speed (the circle of desired points at
        ``sigma_d`` does not reach the needed radius).
    """
    for name, value in (("sigma_d", sigma_d), ("v_l", v_l), ("omega_l", omega_l), ("c", c)):
        check_finite(name, value)  # "1" or None: named, not a bare TypeError
    if not c > 0:
        raise ParameterError(f"c must be > 0 m, got {c!r}")
    if not sigma_d > c:
        raise ParameterError(f"sigma_d must be > c = {c!r} m, got {sigma_d!r}")
    if not v_l > 0:
        raise ParameterError(f"v_l must be > 0 m/s, got {v_l!r}")
    if omega_l == 0 or not math.isfinite(omega_l):
        raise ParameterError(f"omega_l must be non-zero and finite (rad/s), got {omega_l!r}")
    s = (sigma_d ** 2 - c ** 2) * omega_l / (2.0 * sigma_d * v_l)
    if abs(s) > 1.0:
        raise ParameterError(f"no bearing makes the follower as fast as the leader: it needs "
                             f"sin(phi_d) = {s:.3g}, outside [-1, 1] (sigma_d = {sigma_d!r} m "
                             f"is too large for the circle of radius {v_l / abs(omega_l):.3g} m)")
    phi = math.asin(s)
    return phi, math.pi - phi


def ism_needed_gain(result: SimulationResult, since: float = 0.0
                    ) -> dict[str, dict[str, float]]:
    """The switching gain each ISM follower's bearing channel needs, along the run.

    With the leader term ``(L u_l)_phi = v_l sin(phi_d)/sigma_d - omega_l`` not fed
    forward, the bearing error can rest at zero only while ``k`` exceeds
    ``k*(t) = |v_l sin(phi_d)/sigma_d - omega_l|``, with ``(v_l, omega_l)`` the inputs
    of the follower's own leader (thesis section 4.3 pages, Exercise on ``k*``).

    Parameters
    ----------
    result : SimulationResult
        A run whose followers are ISM followers (``controller.k``).
    since : float
        Judge from this instant (s) on, >= 0.

    Returns
    -------
    dict
        ``{follower: {"k": k, "k_star_max": ..., "k_star_mean": ..., "share_above_k":
        share of the samples with k* > k, "late_abs_e_phi": largest |e_phi| in the
        judged span (rad)}}``.
    """
    if not since >= 0:
        raise ParameterError(f"since must be >= 0 s, got {since!r}")
    m = result.t >= since
    if not m.any():
        raise ParameterError(f"since must be before the run's end {result.t[-1]:g} s, "
                             f"got {since!r}")
    out = {}
    for j, f in enumerate(result.scenario.followers):
        k = getattr(f.controller, "k", None)
        if k is None:
            raise ParameterError(f"follower {f.name!r} is not an ISM follower (no gain k)")
        u = result[f.leader].input[m]
        ks = np.abs(u[:, 0] * math.sin(f.phi_d) / f.sigma_d - u[:, 1])
        out[f.name] = {"k": float(k), "k_star_max": float(ks.max()),
                       "k_star_mean": float(ks.mean()),
                       "share_above_k": float(np.mean(ks > k)),
                       "late_abs_e_phi": float(np.abs(result.e_phi[m, j]).max())}
    return out


def pid_outcome_markdown(check: ClaimCheck) -> str:
    """What a PID's separation error did, from
    :func:`~formation_lib.thesis.claim_pid_separation_not_converging`: "settles at 4.07 s"
    or "does not settle (``|e|`` up to 2.28 m, 1.42 m at the end)".

    Parameters
    ----------
    check : ClaimCheck
        The claim's result on one run.
    """
    ev = check.evidence
    if "convergence_time" not in ev:
        raise ParameterError("check must come from claim_pid_separation_not_converging")
    if not check.holds:
        return f"settles at {ev['convergence_time']:.2f} s"
    stop = ", the run stopped" if ev["diverged"] else ""
    return (f"does not settle (|e| up to {ev['max_abs_error']:.3g} m, "
            f"{abs(ev['final_error']):.3g} m at the end{stop})")


_COUNT_WORDS = {2: "Both", 3: "All three", 4: "All four"}
_NUMBER_WORDS = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six"}


def verdict_count_markdown(verdicts: Sequence[Any]) -> str:
    """How many of a page's claim verdicts hold, as the sentence that opens its comment.

    "The claim holds.", "Both claims hold.", "Neither claim holds.", "None of the three
    holds.", "One of the two claims holds.", "Two of the three claims hold." (digits
    beyond six claims).

    Parameters
    ----------
    verdicts : sequence
        Objects with a ``holds`` attribute (``True``, ``False`` or ``None``: not
        comparable, which does not hold), such as
        :func:`~formation_lib.thesis.check_claims`'s verdicts.
    """
    n = len(verdicts)
    if n == 0:
        raise ParameterError("verdicts must hold at least one verdict")
    k = sum(1 for v in verdicts if v.holds is True)
    if n == 1:
        return "The claim holds." if k else "The claim does not hold."
    if k == n:
        return f"{_COUNT_WORDS.get(n, f'All {n}')} claims hold."
    if k == 0:
        return "Neither claim holds." if n == 2 else (
            f"None of the {_NUMBER_WORDS.get(n, str(n))} holds.")
    if k == 1:
        return f"One of the {_NUMBER_WORDS.get(n, str(n))} claims holds."
    if n in _NUMBER_WORDS:
        return f"{_NUMBER_WORDS[k].capitalize()} of the {_NUMBER_WORDS[n]} claims hold."
    return f"{k} of {n} claims hold."


def listing(items: Sequence[str], empty: str = "none") -> str:
    """Items as prose: "a", "a and b", "a, b and c"; ``empty`` when there are none.

    Examples
    --------
    >>> listing(["ISE"]), listing(["ISE", "IAE"]), listing(["ISE", "ITSE", "IAE"]), listing([])
    ('ISE', 'ISE and IAE', 'ISE, ITSE and IAE', 'none')
    """
    items = list(items)
    if not items:
        return empty
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]
