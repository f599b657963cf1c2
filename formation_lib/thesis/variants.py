"""Hypotheses about what the thesis ran: variants of the 4.5 scenarios, scored
against the printed tables.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..controllers import PID, Backstepping, Controller, IntegralSlidingMode
from ..errors import ParameterError
from ..scenario import Scenario, load_scenario
from ..simulator import SimulationResult
from .data import TABLE_CAPTIONS
from .forensics import (
    log_error,
)
from .report import format_value
from .tables import (
    CONTROLLERS,
    INDEX_TABLES,
    AnalysisRun,
    ConvergenceTable,
    IndexTable,
    _as_run,
    _caption,
    convergence_table,
    index_table,
    run_scenario,
)

__all__ = [
    "Variant",
    "evaluate_variant",
    "standard_variants",
    "rank_variants",
    "variant_effect",
    "variant_matrix_markdown",
    "scan_followers",
    "convergence_variants",
    "SLIP_BEARING",
    "slip_readings",
    "slip_readings_markdown",
]

#: The desired bearing of the thesis' 4.3 circle run (rad), the suspected slip of 4.5.1.
SLIP_BEARING = 4.0 * math.pi / 3.0


# --------------------------------------------------------------------------- hypotheses


@dataclass(frozen=True)
class Variant:
    """One reading of what the thesis ran and measured.

    Attributes
    ----------
    name : str
        Short label.
    description : str
        What is changed and why it is plausible.
    controllers : mapping
        ``{follower: Controller}`` replacing the scenario's controllers.
    followers : mapping
        ``{follower: {field: value}}`` changes to followers (e.g. ``phi_d``).
    sampling_rate : float or None
        Sampled-data control (Hz) with zero-order hold, ``None`` for continuous.
    horizon : float or None
        Integration horizon (s), ``None`` for the whole run.
    point : {"front", "axle"}
        Measured point.
    duration : float or None
        Simulated duration (s), ``None`` for the scenario's.
    scenarios : tuple of str or None
        The scenarios the variant changes (``None``: all); other scenarios
        are run as they are.
    band : {"desired", "initial", "absolute"}
        How Table 4.1's "+-0.66 %" is read by the convergence claims
        (:func:`formation_lib.metrics.convergence_time`).
    """

    name: str
    description: str
    controllers: Mapping[str, Controller] = field(default_factory=dict)
    followers: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    sampling_rate: float | None = None
    horizon: float | None = None
    point: str = "front"
    duration: float | None = None
    scenarios: tuple[str, ...] | None = None
    band: str = "desired"

    def __post_init__(self):
        if self.band not in ("desired", "initial", "absolute"):
            raise ParameterError("band must be 'desired', 'initial' or 'absolute', "
                                 f"got {self.band!r}")

    def changes(self, scenario: str) -> bool:
        """True if the variant changes the run or the reading of ``scenario``."""
        return self.scenarios is None or scenario in self.scenarios

    def applies_to(self, controller: str, scenario: str) -> bool:
        """True if the variant can change ``controller``'s row for ``scenario``.

        Parameters
        ----------
        controller : str
            ``"ISM"``, ``"PID"`` or ``"BS"``.
        scenario : str
            A scenario name (``"analysis-fixed"``, ``"analysis-variable"``).
        """
        if not self.changes(scenario):
            return False
        if (self.sampling_rate is not None or self.horizon is not None
                or self.point != "front" or self.duration is not None):
            return True
        touched = set(self.controllers) | set(self.followers)
        return not touched or controller in touched

    def apply(self, scenario: Scenario | str) -> Scenario:
        """The scenario this variant simulates."""
        sc = load_scenario(scenario)
        if not self.changes(sc.name):
            return sc
        for name, ctrl in self.controllers.items():
            sc = sc.with_follower(name, controller=ctrl)
        for name, ch in self.followers.items():
            sc = sc.with_follower(name, **dict(ch))
        changes: dict[str, Any] = {}
        if self.sampling_rate is not None:
            changes["sampling"] = {"rate": float(self.sampling_rate)}
        if self.duration is not None:
            changes["duration"] = float(self.duration)
        return sc.replace(**changes) if changes else sc


def evaluate_variant(variant: Variant, numbers: Sequence[str] = INDEX_TABLES,
                     cache: dict | None = None) -> dict[str, IndexTable]:
    """Recompute index tables under ``variant`` (each scenario simulated once).

    ``cache`` (a dict) lets several calls share runs keyed by the simulated
    scenario.

    Parameters
    ----------
    variant : Variant
        The reading to apply.
    numbers : sequence of str
        The index tables to recompute (``"4.2"`` ... ``"4.5"``).
    cache : dict, optional
        Runs shared between calls, keyed by the simulated scenario.
    """
    cache = {} if cache is None else cache
    out = {}
    for number in numbers:
        scenario = _caption(number)[1]
        sc = variant.apply(scenario)
        key = repr(sc.to_dict())
        if key not in cache:
            cache[key] = run_scenario(sc)
        on = variant.changes(scenario)
        out[number] = index_table(number, cache[key], horizon=variant.horizon if on else None,
                                  point=variant.point if on else "front")
    return out


def standard_variants(scenario: Scenario | str = "analysis-fixed") -> list[Variant]:
    """The readings of the thesis the book tests against Tables 4.2-4.5.

    Gains are the thesis' (``lambda = 1, k = 7``; ``kp, ki, kd = 2, 4, 0.2``;
    ``k1, k2, k3 = 10, 2, 1``); each variant changes one thing it leaves
    unstated or prints wrongly.
    """
    sc = load_scenario(scenario)
    ism = sc.follower("ISM").controller
    pid = sc.follower("PID").controller
    bs = sc.follower("BS").controller
    if not (isinstance(ism, IntegralSlidingMode) and isinstance(pid, PID)
            and isinstance(bs, Backstepping)):
        raise ParameterError("standard_variants needs a scenario with ISM, PID and BS followers")
    return [
        Variant("book", "the book's defaults: corrected laws, epsilon = 0.01, continuous "
                "control, front point, whole 10 s run"),
        Variant("horizon 5 s", "indices over the first 5 s only", horizon=5.0),
        Variant("horizon 20 s", "a 20 s run", duration=20.0),
        Variant("axle point", "errors measured at the follower's axle centre, not the "
                "controlled front point", point="axle"),
        Variant("ISM eps 0.1", "boundary layer 10 times wider",
                {"ISM": IntegralSlidingMode(ism.lam, ism.k, 0.1)}),
        Variant("ISM eps 1", "a boundary layer as wide as the errors",
                {"ISM": IntegralSlidingMode(ism.lam, ism.k, 1.0)}),
        Variant("ISM sgn", "no boundary layer (epsilon = 0, sgn)",
                {"ISM": IntegralSlidingMode(ism.lam, ism.k, 0.0)}),
        Variant("ISM S(0)=0", "integral initialised so that S(0) = 0, as the thesis' "
                "stability argument assumes",
                {"ISM": IntegralSlidingMode(ism.lam, ism.k, ism.epsilon,
                                            start_on_surface=True)}),
        Variant("ISM printed K", "the printed gain matrix [[k, 0], [k, 0]]",
                {"ISM": IntegralSlidingMode(ism.lam, ism.k, ism.epsilon,
                                            gain_matrix="printed")}),
        Variant("PID printed", "thesis (3.33)-(3.34) as printed (positive feedback)",
                {"PID": PID(pid.kp, pid.ki, pid.kd, pid.tau, "printed")}),
        Variant("PID structural", "the printed structure with negative feedback",
                {"PID": PID(pid.kp, pid.ki, pid.kd, pid.tau, "structural")}),
        Variant("PID rescaled", "the printed structure with negative feedback and the 1/c of "
                "the front-point map restored (chapter 3's stable repair; feeds forward v_l "
                "only)", {"PID": PID(pid.kp, pid.ki, pid.kd, pid.tau, "rescaled")}),
        Variant("BS printed", "thesis (3.40) as printed: sin(phi_d + alpha) in omega_f",
                {"BS": Backstepping(bs.k1, bs.k2, bs.k3, "printed")}),
        Variant("sampled 100 Hz", "controllers sampled at 100 Hz with zero-order hold "
                "(a fixed-step MATLAB loop at 10 ms)", sampling_rate=100.0),
        Variant("sampled 50 Hz", "controllers sampled at 50 Hz with zero-order hold",
                sampling_rate=50.0),
        Variant("4.5.1 with phi_d = 4 pi/3", "the 4.5.1 run with the desired bearing of the "
                "4.3 circle run (same leader input (2, 1)) instead of the stated 2 pi/3",
                followers={n: {"phi_d": 4.0 * math.pi / 3.0} for n in CONTROLLERS},
                scenarios=("analysis-fixed",)),
    ]


def rank_variants(variants: Sequence[Variant], numbers: Sequence[str] = INDEX_TABLES
                  ) -> list[dict[str, Any]]:
    """How well each variant reproduces each printed row.

    Returns one record per (variant, table, controller) the variant can change
    (:meth:`Variant.applies_to`; the unchanged ``book`` reading is always
    there) with the mean decade error :func:`log_error` (``None`` if that
    controller diverged), sorted by
    table, controller, then error (best first; diverged last; ties by variant
    order).

    Parameters
    ----------
    variants : sequence of Variant
        The readings to score.
    numbers : sequence of str
        The index tables to recompute (``"4.2"`` ... ``"4.5"``).
    """
    cache: dict = {}
    recs = []
    for vi, v in enumerate(variants):
        tabs = evaluate_variant(v, numbers, cache)
        for number in numbers:
            for ci, r in enumerate(tabs[number].rows):
                if not v.applies_to(r.controller, tabs[number].scenario):
                    continue
                recs.append({"variant": v.name, "table": number, "controller": r.controller,
                             "log_error": log_error(r.ours, r.thesis), "ours": r.ours,
                             "thesis": r.thesis, "_order": (number, ci, vi)})
    recs.sort(key=lambda d: (d["_order"][0], d["_order"][1],
                             math.inf if d["log_error"] is None else d["log_error"],
                             d["_order"][2]))
    for d in recs:
        del d["_order"]
    return recs


def variant_effect(records: Sequence[Mapping[str, Any]], variant: str, baseline: str = "book",
                   margin: float = 0.01) -> dict[str, list[str]]:
    """Which printed rows a variant brings closer to the thesis than ``baseline``, and which
    it moves away: the words "helps", "spoils" and "the best reading of" on a page.

    Parameters
    ----------
    records : sequence of dict
        :func:`rank_variants` records.
    variant : str
        The variant judged.
    baseline : str, optional
        The variant it is compared with (default the book's run).
    margin : float, optional
        Decades (of the mean decade error, :func:`log_error`) within which a row counts
        as unchanged; default 0.01, a factor of 1.023.

    Returns
    -------
    dict
        ``helps`` (rows with a decade error smaller by more than ``margin``), ``spoils``
        (larger by more than ``margin``, or diverged where the baseline did not), ``same``
        (within ``margin``), ``best`` (rows where ``variant`` is the
        best of all variants): lists of row labels such as ``"4.2 PID"``, in table order.
    """
    err: dict[tuple[str, str, str], float | None] = {}
    rows: list[tuple[str, str]] = []
    for r in records:
        key = (r["table"], r["controller"])
        if key not in rows:
            rows.append(key)
        err[(r["variant"], *key)] = r["log_error"]
    if not any(k[0] == variant for k in err):
        raise ParameterError(f"variant {variant!r} is not in the records")
    out: dict[str, list[str]] = {"helps": [], "spoils": [], "same": [], "best": []}
    for table, ctrl in rows:
        if (variant, table, ctrl) not in err or (baseline, table, ctrl) not in err:
            continue
        label = f"{table} {ctrl}"
        mine, base = err[(variant, table, ctrl)], err[(baseline, table, ctrl)]
        if (mine is None and base is None) or (
                mine is not None and base is not None and abs(mine - base) <= margin):
            out["same"].append(label)
        elif mine is None or (base is not None and mine > base):
            out["spoils"].append(label)
        else:
            out["helps"].append(label)
        finite = [e for (v, t, c), e in err.items() if (t, c) == (table, ctrl) and e is not None]
        if mine is not None and finite and mine == min(finite):
            out["best"].append(label)
    return out


def variant_matrix_markdown(records: Sequence[Mapping[str, Any]],
                            variants: Sequence[str] | None = None) -> str:
    """A Markdown matrix of :func:`rank_variants` records: rows are printed rows
    (table, controller), columns variants, entries the decade error (best in bold;
    a blank where the variant does not touch the row; "div." where it diverged).

    Parameters
    ----------
    records : sequence of mapping
        :func:`rank_variants` records.
    variants : sequence of str, optional
        Column order by variant name (default: as first seen).
    """
    keys: list[tuple[str, str]] = []
    names: list[str] = list(variants) if variants is not None else []
    cell: dict[tuple[str, str, str], float | None] = {}
    for r in records:
        k = (r["table"], r["controller"])
        if k not in keys:
            keys.append(k)
        if variants is None and r["variant"] not in names:
            names.append(r["variant"])
        cell[(r["table"], r["controller"], r["variant"])] = r["log_error"]
    keys.sort(key=lambda k: (k[0], CONTROLLERS.index(k[1])))
    lines = ["| Row | " + " | ".join(names) + " |", "|---|" + "---:|" * len(names)]
    for tab, ctrl in keys:
        vals = {n: cell[(tab, ctrl, n)] for n in names if (tab, ctrl, n) in cell}
        finite = [v for v in vals.values() if v is not None]
        best = min(finite) if finite else None
        out = []
        for n in names:
            if n not in vals:
                out.append("")
            elif vals[n] is None:
                out.append("div.")
            else:
                txt = f"{vals[n]:.2f}"
                out.append(f"**{txt}**" if vals[n] == best else txt)
        lines.append(f"| {tab} {ctrl} | " + " | ".join(out) + " |")
    return "\n".join(lines) + "\n"


def scan_followers(scenario: Scenario | str, key: str, values: Sequence[float],
                   numbers: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Set ``key`` (e.g. ``"phi_d"``) of every follower to each value and score the rows.

    Returns one record per (value, table, controller) with the decade error
    :func:`log_error` against the printed row; ``numbers`` defaults to the
    tables of ``scenario``.

    Parameters
    ----------
    scenario : Scenario or str
        The scenario (or a built-in name).
    key : str
        A follower field (``"phi_d"``, ``"sigma_d"``, ...).
    values : sequence of float
        The values to try, in the field's unit (rad for ``phi_d``, m for ``sigma_d``).
    numbers : sequence of str, optional
        The tables scored (default: the tables of ``scenario``).
    """
    sc = load_scenario(scenario)
    if numbers is None:
        numbers = [n for n in INDEX_TABLES if TABLE_CAPTIONS[n][1] == sc.name]
        if not numbers:
            raise ParameterError(f"scenario {sc.name!r} has no thesis table; pass numbers")
    recs = []
    for value in values:
        s2 = sc
        for f in sc.followers:
            s2 = s2.with_follower(f.name, **{key: float(value)})
        run = run_scenario(s2)
        for number in numbers:
            for r in index_table(number, run).rows:
                recs.append({"value": float(value), "table": number, "controller": r.controller,
                             "log_error": log_error(r.ours, r.thesis)})
    return recs


def convergence_variants(run: AnalysisRun | SimulationResult | None = None,
                         bands: Sequence[tuple[str, float, str]] | None = None
                         ) -> list[ConvergenceTable]:
    """Table 4.1 under several readings of "+-0.66 %".

    ``bands`` is a list of ``(label, tol, mode)``; the default covers 0.66 % of
    the desired value, of the initial error, 0.0066 absolute, and 6.6 % of the
    desired value (a slipped decimal). The label is not stored; the tables come
    back in the same order.

    Parameters
    ----------
    run : AnalysisRun or SimulationResult, optional
        A run of ``analysis-fixed`` (simulated if omitted).
    bands : sequence of (str, float, str), optional
        ``(label, tol, mode)`` of each reading: ``tol`` relative (dimensionless) or, with
        ``mode="absolute"``, in the error's unit (m, rad).
    """
    run = _as_run(run, "analysis-fixed")
    if bands is None:
        bands = (("0.66 % of the desired value", 0.0066, "desired"),
                 ("0.66 % of the initial error", 0.0066, "initial"),
                 ("0.0066 absolute (m, rad)", 0.0066, "absolute"),
                 ("6.6 % of the desired value", 0.066, "desired"))
    return [convergence_table(run, tol=tol, mode=mode) for _, tol, mode in bands]




def slip_readings(scenario: Scenario | str = "analysis-fixed",
                  slip: float = SLIP_BEARING) -> list[dict[str, Any]]:
    """Three readings of 4.5.1's desired bearing, scored against Tables 4.2 and 4.3.

    ``stated``: every follower at the stated ``phi_d``; ``slip, all three``:
    every follower at ``slip``; ``slip for ISM and BS``: the ISM and BS
    followers at ``slip``, the PID at the stated value. The three followers
    follow the leader and do not interact, so each printed row is scored
    against its own follower's run.

    Parameters
    ----------
    scenario : Scenario or str
        The 4.5.1 scenario (or its name).
    slip : float
        The slipped desired bearing (rad).

    Returns
    -------
    list of dict
        One per reading: ``name``, ``phi_d`` (``{follower: rad}``), ``tables``
        (``{"4.2": IndexTable, "4.3": IndexTable}``), ``log_error``
        (``{(table, controller): decade error}``, ``None`` if diverged) and
        ``mean_log_error`` over the six rows (``None`` if any diverged).
    """
    sc = load_scenario(scenario)
    numbers = [n for n in INDEX_TABLES if TABLE_CAPTIONS[n][1] == sc.name]
    if not numbers:
        raise ParameterError(f"scenario {sc.name!r} has no thesis table")
    stated = {n: sc.follower(n).phi_d for n in CONTROLLERS}
    readings = (("stated", stated),
                ("slip, all three", {n: float(slip) for n in CONTROLLERS}),
                ("slip for ISM and BS", {**stated, "ISM": float(slip), "BS": float(slip)}))
    out = []
    for name, phis in readings:
        s2 = sc
        for f, phi in phis.items():
            s2 = s2.with_follower(f, phi_d=phi)
        run = run_scenario(s2)
        tabs = {n: index_table(n, run) for n in numbers}
        errs = {(n, r.controller): log_error(r.ours, r.thesis)
                for n in numbers for r in tabs[n].rows}
        vals = list(errs.values())
        mean = None if any(v is None for v in vals) else sum(vals) / len(vals)
        out.append({"name": name, "phi_d": phis, "tables": tabs, "log_error": errs,
                    "mean_log_error": mean})
    return out


def slip_readings_markdown(readings: Sequence[Mapping[str, Any]]) -> str:
    """A Markdown table of :func:`slip_readings`: per printed row and reading, the
    decade error and the four ratios ours / thesis; the last row the mean (best in bold)."""
    names = [r["name"] for r in readings]
    lines = ["| Row | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    first = readings[0]["tables"]
    for number, tab in first.items():
        for row in tab.rows:
            cells = []
            for r in readings:
                ratios = r["tables"][number].row(row.controller).ratio
                err = r["log_error"][(number, row.controller)]
                cells.append(format_value(err, ".2f", "div.") + " ("
                             + ", ".join(format_value(x, ".2g") for x in ratios) + ")")
            lines.append(f"| {number} {row.controller} | " + " | ".join(cells) + " |")
    means = [r["mean_log_error"] for r in readings]
    best = min((m for m in means if m is not None), default=None)
    cells = [("**" + format_value(m, ".2f") + "**") if m is not None and m == best
             else format_value(m, ".2f", "div.") for m in means]
    lines.append("| mean decade error | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
