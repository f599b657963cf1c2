"""Forensics of the thesis' tables: what its printed numbers say about the runs.

Velocities a follower needs on the circle, input settling, internal-consistency
checks of the printed tables (index bounds, equal rows), the initial errors, and
signal fingerprints that compare shapes rather than values.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .. import metrics
from ..errors import ParameterError, check_finite, check_positive
from ..geometry import wrap_angle
from ..scenario import Scenario, load_scenario
from ..simulator import SimulationResult
from .data import TABLE_CAPTIONS, TABLES
from .tables import (
    CONTROLLERS,
    INDEX_NAMES,
    INDEX_TABLES,
    THESIS_HORIZON,
    IndexRow,
)

__all__ = [
    "circle_follower_inputs",
    "ratio_spread",
    "input_settling",
    "Finding",
    "check_index_bounds",
    "check_equal_rows",
    "initial_errors",
    "thesis_consistency",
    "fingerprint",
    "log_error",
    "agreement",
    "findings_markdown",
]


# --------------------------------------------------------------------------- velocities


def circle_follower_inputs(sigma_d: float, phi_d: float, v_l: float, omega_l: float,
                           c: float) -> tuple[float, float]:
    """Steady inputs ``(v_f, omega_f)`` of a follower in formation behind a circling leader.

    The leader drives a circle of radius ``v_l / omega_l`` about the point
    ``(0, v_l / omega_l)`` of its own frame; a follower whose front point sits at
    ``sigma_d (cos phi_d, sin phi_d)`` in that frame turns with the leader
    (``omega_f = omega_l``) and its front point moves at ``|omega_l| R`` with
    ``R`` its distance from the centre. The front point's velocity has the
    components ``v_f`` along the heading and ``c omega_f`` across it, so
    ``v_f = |omega_l| sqrt(R^2 - c^2)``.

    Parameters
    ----------
    sigma_d : float
        Desired separation (m), > 0.
    phi_d : float
        Desired bearing (rad).
    v_l, omega_l : float
        Leader inputs (m/s, rad/s); ``omega_l`` must be non-zero.
    c : float
        Front-point offset (m), > 0.

    Returns
    -------
    tuple of float
        ``(v_f, omega_f)`` in m/s and rad/s.
    """
    for name, value in (("sigma_d", sigma_d), ("phi_d", phi_d), ("v_l", v_l),
                        ("omega_l", omega_l), ("c", c)):
        check_finite(name, value)  # "1" or None: named, not a bare TypeError
    if not sigma_d > 0:
        raise ParameterError(f"sigma_d must be > 0 m, got {sigma_d!r}")
    if not c > 0:
        raise ParameterError(f"c must be > 0 m, got {c!r}")
    if omega_l == 0:
        raise ParameterError("omega_l must be non-zero (a straight line has no centre)")
    cy = v_l / omega_l
    r = math.hypot(sigma_d * math.cos(phi_d), sigma_d * math.sin(phi_d) - cy)
    if r <= c:
        raise ParameterError(f"the front point is within c = {c:g} m of the circle's centre "
                             "(the follower would have to turn on the spot)")
    return abs(omega_l) * math.sqrt(r * r - c * c), float(omega_l)


def input_settling(result: SimulationResult, band: float = 0.05
                   ) -> dict[str, dict[str, float | None]]:
    """When each follower's ``v`` and ``omega`` settle to their final values.

    The settling time is the first instant after which ``|u - u(end)| <= band
    |u(end)|`` until the end (:func:`formation_lib.metrics.convergence_time`);
    the thesis reads the same kind of time off its Figure 4.29 ("will match the
    leader's linear velocity at ...").

    Parameters
    ----------
    result : SimulationResult
        A run (:func:`formation_lib.simulate`).
    band : float
        Relative band (dimensionless) around each input's final value.

    Returns
    -------
    dict
        ``{follower: {"v": s, "omega": s, "v_final": m/s, "omega_final": rad/s}}``.
    """
    check_positive("band", band)
    out = {}
    for name in result.followers:
        u = result[name].input
        entry: dict[str, float | None] = {}
        for k, key in enumerate(("v", "omega")):
            final = float(u[-1, k])
            entry[key] = metrics.convergence_time(result.t, u[:, k] - final, band, "desired",
                                                  final) if final != 0 else None
            entry[key + "_final"] = final
        out[name] = entry
    return out


# --------------------------------------------------------------------------- consistency


@dataclass(frozen=True)
class Finding:
    """A printed entry that violates an inequality every real signal obeys.

    ``lhs <= rhs`` should hold; it does not.
    """

    table: str
    controller: str
    rule: str
    lhs: float
    rhs: float
    message: str


def check_index_bounds(number: str, values: Mapping[str, Sequence[float]],
                       horizon: float = THESIS_HORIZON,
                       e_max: float | Mapping[str, float] | None = None,
                       slack: float = 1.0005) -> list[Finding]:
    """Inequalities every error signal on ``[0, T]`` satisfies, checked on a table.

    For any ``e(t)`` on ``[0, T]`` with ``|e| <= e_max``:

    * ``ITSE <= T ISE`` and ``ITAE <= T IAE`` (since ``t <= T``);
    * ``IAE^2 <= T ISE`` (Cauchy-Schwarz with 1 and ``|e|``);
    * ``ITAE^2 <= (T^2 / 2) ITSE`` (Cauchy-Schwarz with ``sqrt(t)`` and
      ``sqrt(t) |e|``);
    * ``ISE <= e_max IAE`` (only if ``e_max`` is given; per controller if a
      mapping).

    Parameters
    ----------
    number : str
        Table label used in the findings.
    values : mapping
        ``{controller: (ISE, ITSE, IAE, ITAE)}``.
    horizon : float
        ``T`` (s).
    e_max : float or mapping, optional
        A bound on ``|e|`` (m or rad).
    slack : float
        Relative allowance for the printed rounding (4 decimals).

    Returns
    -------
    list of Finding
        Empty if the table is consistent.
    """
    check_positive("horizon", horizon, "s")
    out = []
    T = float(horizon)
    for name, vals in values.items():
        if vals is None:
            continue
        ise, itse, iae, itae = (float(v) for v in vals)
        rules = [("ITSE <= T*ISE", itse, T * ise), ("ITAE <= T*IAE", itae, T * iae),
                 ("IAE^2 <= T*ISE", iae ** 2, T * ise),
                 ("ITAE^2 <= T^2/2*ITSE", itae ** 2, T * T / 2 * itse)]
        if e_max is not None:
            em = e_max[name] if isinstance(e_max, Mapping) else e_max
            if em is not None:
                rules.append(("ISE <= e_max*IAE", ise, float(em) * iae))
        for rule, lhs, rhs in rules:
            if lhs > rhs * slack + 1e-12:
                out.append(Finding(number, name, rule, lhs, rhs,
                                   f"Table {number} {name}: {rule} fails ({lhs:.4g} > "
                                   f"{rhs:.4g})"))
    return out


def check_equal_rows(tables: Mapping[str, Mapping[str, Sequence[float]]] | None = None,
                     min_equal: int = 2) -> list[Finding]:
    """Rows of different tables that share ``min_equal`` or more printed entries.

    Two different runs (or two different errors) agreeing to four printed
    digits on several indices is a sign of a copied row. Compares every pair
    of tables, controller by controller.

    Parameters
    ----------
    tables : mapping, optional
        ``{number: {controller: printed entries}}`` (default: the thesis' Tables 4.2-4.5).
    min_equal : int
        Shared entries (a count) that flag a pair of rows.
    """
    tables = TABLES if tables is None else tables
    out = []
    nums = sorted(tables)
    for a_i, a in enumerate(nums):
        for b in nums[a_i + 1:]:
            for name in CONTROLLERS:
                ra, rb = tables[a].get(name), tables[b].get(name)
                if ra is None or rb is None:
                    continue
                same = [n for n, x, y in zip(INDEX_NAMES, ra, rb) if x == y]
                if len(same) >= min_equal:
                    diff = [n for n in INDEX_NAMES if n not in same]
                    out.append(Finding(f"{a}/{b}", name, "equal entries", float(len(same)),
                                       float(min_equal - 1),
                                       f"Tables {a} and {b}, {name}: {', '.join(same)} "
                                       f"identical" + (f"; {', '.join(diff)} differ" if diff
                                                       else "")))
    return out


def initial_errors(scenario: Scenario | str = "analysis-fixed", point: str = "front"
                   ) -> dict[str, dict[str, float]]:
    """``{follower: {"separation": e(0), "bearing": e(0)}}`` from the initial poses alone.

    Geometry only (no simulation): the errors the printed initial poses imply.

    Parameters
    ----------
    scenario : Scenario or str
        The scenario (or a built-in name) whose initial poses are read.
    point : {"front", "axle"}
        Where the errors are measured.
    """
    if point not in ("front", "axle"):
        raise ParameterError(f"point must be one of ('front', 'axle'), got {point!r}")
    sc = load_scenario(scenario)
    lx, ly, lth = sc.leader.pose
    out = {}
    for f in sc.followers:
        c = sc.c if f.c is None else f.c
        off = c if point == "front" else 0.0
        px = f.pose[0] + off * math.cos(f.pose[2])
        py = f.pose[1] + off * math.sin(f.pose[2])
        sx, sy = lx - px, ly - py
        sigma = math.hypot(sx, sy)
        phi = float(wrap_angle(math.atan2(sy, sx) + math.pi - lth))
        out[f.name] = {"separation": f.sigma_d - sigma,
                       "bearing": float(wrap_angle(f.phi_d - phi))}
    return out


def thesis_consistency(horizon: float = THESIS_HORIZON, peak_factor: float | None = 2.0
                       ) -> list[Finding]:
    """Every inconsistency of the printed Tables 4.2-4.5.

    ``peak_factor`` bounds ``|e|`` by that multiple of the initial error the
    printed initial poses imply (a generous allowance for overshoot; ``None``
    skips the ``ISE <= e_max IAE`` rule). Also reports rows shared between
    tables (:func:`check_equal_rows`).

    Parameters
    ----------
    horizon : float
        Duration (s) of the printed runs the bounds assume.
    peak_factor : float or None
        Bound on ``|e|`` as a multiple (dimensionless) of the initial error; None skips
        the ``ISE <= e_max IAE`` rule.
    """
    out = []
    for number in INDEX_TABLES:
        _, scenario, error = TABLE_CAPTIONS[number]
        e_max = None
        if peak_factor is not None:
            e0 = initial_errors(scenario)
            e_max = {n: peak_factor * abs(e0[n][error]) for n in CONTROLLERS}
        out += check_index_bounds(number, TABLES[number], horizon, e_max)
    out += check_equal_rows()
    return out


# --------------------------------------------------------------------------- fingerprints


def fingerprint(values: Sequence[float] | None) -> dict[str, float | None]:
    """Three shape numbers of an error signal, from its four indices alone.

    * ``amplitude = ISE / IAE``: an ``abs(e)``-weighted mean of ``abs(e)``, a lower bound
      of ``max |e|`` (m or rad);
    * ``t_square = ITSE / ISE``: the ``e^2``-weighted mean time (s);
    * ``t_abs = ITAE / IAE``: the ``|e|``-weighted mean time (s).

    They separate "how big" from "when": a table entry and our value can
    disagree on size but agree on timing, or the reverse.
    """
    if values is None:
        return {"amplitude": None, "t_square": None, "t_abs": None}
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__") \
            or len(values) != 4:
        raise ParameterError(f"values must be the four indices ISE, ITSE, IAE, ITAE (or "
                             f"None), got {values!r}")
    if any(isinstance(v, (bool, str, bytes)) or not isinstance(v, numbers.Real)
           for v in values):
        raise ParameterError(f"values must be four numbers ISE, ITSE, IAE, ITAE, got "
                             f"{values!r}")
    ise, itse, iae, itae = (float(v) for v in values)
    return {"amplitude": ise / iae if iae > 0 else None,
            "t_square": itse / ise if ise > 0 else None,
            "t_abs": itae / iae if iae > 0 else None}


def log_error(ours: Sequence[float] | None, thesis: Sequence[float]) -> float | None:
    """Mean ``|log10(ours / thesis)|`` over the entries (decades off; 0.3 is a factor 2).

    ``None`` if ``ours`` is missing (a diverged run).

    Parameters
    ----------
    ours : sequence of float or None
        Our recomputed entries, in the index's own unit (None: a diverged run).
    thesis : sequence of float
        The printed entries, in the same units as ``ours`` (the ratio is dimensionless).
    """
    if ours is None:
        return None
    vals = [abs(math.log10(a / b)) for a, b in zip(ours, thesis) if a > 0 and b > 0]
    return float(np.mean(vals)) if vals else None


def ratio_spread(ratios: Sequence[float | None]) -> float | None:
    """The largest factor by which any ratio ours / thesis differs from 1.

    ``max(r, 1/r)`` over the ratios: 1.0 is exact, 1.2 "within 20 %", 2.0 "within a
    factor of two". A page's "within about N %" takes its N from here.

    Parameters
    ----------
    ratios : sequence of float or None
        Ratios ours / thesis (dimensionless); ``None`` entries (no printed value) skipped.

    Returns
    -------
    float or None
        The spread (>= 1), or ``None`` if no ratio is given or one is not positive.
    """
    vals = [r for r in ratios if r is not None]
    if not vals or any(not r > 0 for r in vals):
        return None
    return float(max(max(r, 1.0 / r) for r in vals))


def agreement(row: IndexRow, factor: float = 2.0) -> str:
    """Classify a row: ``"agrees"`` (every ratio within ``factor``), ``"same order"``
    (within 10), ``"disagrees"`` or ``"diverged"``.

    Parameters
    ----------
    row : IndexRow
        One controller's recomputed and printed indices.
    factor : float
        Largest ratio (dimensionless) of ours to the thesis' that still agrees, > 1.
    """
    if not factor > 1:
        raise ParameterError(f"factor must be > 1, got {factor!r}")
    if row.ours is None:
        return "diverged"
    worst = max(max(r, 1.0 / r) for r in row.ratio if r is not None and r > 0)
    if worst <= factor:
        return "agrees"
    if worst <= 10.0:
        return "same order"
    return "disagrees"


def findings_markdown(findings: Sequence[Finding]) -> str:
    """A Markdown table of consistency findings."""
    lines = ["| Table | Controller | Rule | Left | Right |", "|---|---|---|---:|---:|"]
    for f in findings:
        if f.rule == "equal entries":
            lines.append(f"| {f.table} | {f.controller} | {f.message.split(': ', 1)[1]} | | |")
        else:
            lines.append(f"| {f.table} | {f.controller} | {f.rule} | {f.lhs:.4g} | "
                         f"{f.rhs:.4g} |")
    return "\n".join(lines) + "\n"


