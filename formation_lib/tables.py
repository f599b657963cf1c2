"""Tables 4.1-4.5 of the thesis recomputed, beside the printed numbers.

The thesis (section 4.5) compares the three controllers on two runs: a leader
on a circle (4.5.1, scenario ``analysis-fixed``) and on an S path (4.5.2,
``analysis-variable``). It prints

* Table 4.1: convergence times (s) of the separation error ``d_e`` and of the
  bearing ("heading") error ``h_e`` into a band of +-0.66 %;
* Tables 4.2-4.5: ISE, ITSE, IAE, ITAE of the separation and bearing errors.

This module recomputes them from simulations, returns them as plain
dataclasses holding *ours*, the *thesis'* numbers and their ratio
(ours / thesis), and renders them to Markdown, CSV and plain text (no pandas).
It also holds the tools the book's discussion uses: internal-consistency
checks of the printed tables, signal fingerprints, hypothesis variants (other
readings of what the thesis ran), and the thesis' qualitative claims as
functions.

CSV layouts (written by :mod:`formation_lib.reproduce`):

* ``table-4.1.csv``: ``controller,d_e,h_e`` -- convergence times (s) of the
  separation and bearing errors into ``tol * |desired value|`` (default
  0.66 %); empty where the error is still outside the band at the end of the
  run (the thesis' "-") or the run diverged;
* ``table-4.2.csv`` ... ``table-4.5.csv``: ``controller,ISE,ITSE,IAE,ITAE``
  (units m^2 s, m^2 s^2, m s, m s^2 for separation; rad for bearing);
  empty fields for a controller whose run diverged.

Rows are always in the order ``ISM, PID, BS``. Every function is
deterministic: same inputs, same text.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics
from ._io import atomic_write
from .controllers import PID, Backstepping, Controller, IntegralSlidingMode
from .errors import ParameterError, SimulationDiverged
from .geometry import wrap_angle
from .scenario import Scenario, load_scenario, scenario_from_dict
from .simulator import SimulationResult, simulate
from .thesis import CONVERGENCE_TABLE_4_1, TABLE_CAPTIONS, TABLES

__all__ = [
    "CONTROLLERS", "INDEX_NAMES", "INDEX_TABLES", "TABLE_NUMBERS", "THESIS_HORIZON",
    "AnalysisRun", "run_scenario", "error_signals", "ratio",
    "IndexRow", "IndexTable", "ConvergenceRow", "ConvergenceTable",
    "index_table", "convergence_table", "recompute_tables", "tables_markdown", "write_tables",
    "Finding", "check_index_bounds", "check_equal_rows", "thesis_consistency",
    "initial_errors", "fingerprint", "log_error", "circle_follower_inputs", "input_settling",
    "agreement", "findings_markdown", "variant_matrix_markdown",
    "Variant", "evaluate_variant", "standard_variants", "rank_variants",
    "convergence_variants", "scan_followers", "chattering_markdown",
    "ClaimCheck", "claim_bs_fastest", "claim_pid_separation_not_converging",
    "claim_best_on", "claim_ism_best_separation", "claim_pid_best_heading",
    "claim_chatter_at_start", "claim_rapidity_order", "claim_ism_high_start_velocity",
    "evaluate_claims", "standard_conditions", "claim_matrix", "claim_matrix_markdown",
    "CLAIM_LABELS",
]

#: The followers of the 4.5 runs, in the order the thesis prints them.
CONTROLLERS: tuple[str, ...] = ("ISM", "PID", "BS")
#: The four performance indices, in print order.
INDEX_NAMES: tuple[str, ...] = ("ISE", "ITSE", "IAE", "ITAE")
#: Tables of performance indices.
INDEX_TABLES: tuple[str, ...] = ("4.2", "4.3", "4.4", "4.5")
#: All five tables.
TABLE_NUMBERS: tuple[str, ...] = ("4.1",) + INDEX_TABLES
#: Horizon (s) assumed for the thesis' runs when checking its tables (its plots span ~10 s).
THESIS_HORIZON = 10.0

_POINTS = ("front", "axle")
_ERRORS = ("separation", "bearing")


# --------------------------------------------------------------------------- runs


@dataclass(frozen=True)
class AnalysisRun:
    """A simulation in which some followers may have diverged.

    Attributes
    ----------
    scenario : Scenario
        The scenario as given (all followers).
    result : SimulationResult or None
        The run of the followers that did not diverge (``None`` if all did).
    diverged : dict
        ``{follower: message}`` for each follower whose closed loop diverged.
    partial : dict
        ``{follower: SimulationResult}``: each diverged follower's run up to where it
        was stopped (how far it got before passing a divergence bound).
    """

    scenario: Scenario
    result: SimulationResult | None
    diverged: Mapping[str, str] = field(default_factory=dict)
    partial: Mapping[str, SimulationResult] = field(default_factory=dict)

    def has(self, follower: str) -> bool:
        """True if ``follower`` has a complete trajectory in :attr:`result`."""
        return self.result is not None and follower in self.result.followers


def _without(scenario: Scenario, names: Iterable[str]) -> Scenario | None:
    drop = set(names)
    data = scenario.to_dict()
    keep = [f for f in data["followers"] if f["name"] not in drop and f["leader"] not in drop]
    if not keep:
        return None
    data["followers"] = keep
    return scenario_from_dict(data, source=scenario.source)


def run_scenario(scenario: Scenario | str | Mapping) -> AnalysisRun:
    """Simulate a scenario; a follower whose loop diverges is removed and reported.

    The 4.5 followers all follow the leader and do not interact, so removing a
    diverged one does not change the others' trajectories.

    Returns
    -------
    AnalysisRun
    """
    sc = load_scenario(scenario)
    current: Scenario | None = sc
    diverged: dict[str, str] = {}
    partial: dict[str, SimulationResult] = {}
    while current is not None:
        try:
            return AnalysisRun(sc, simulate(current), diverged, partial)
        except SimulationDiverged as exc:
            if exc.robot == "leader" or exc.robot in diverged:
                raise
            diverged[exc.robot] = str(exc)
            if exc.partial is not None and len(exc.partial.t):
                partial[exc.robot] = exc.partial
            current = _without(current, [exc.robot])
    return AnalysisRun(sc, None, diverged, partial)


def _as_run(run: AnalysisRun | SimulationResult | Scenario | str | None,
            default: str) -> AnalysisRun:
    if run is None:
        return run_scenario(default)
    if isinstance(run, AnalysisRun):
        return run
    if isinstance(run, SimulationResult):
        return AnalysisRun(run.scenario, run, {})
    return run_scenario(run)


def _window(t: np.ndarray, horizon: float | None) -> np.ndarray:
    if horizon is None:
        return np.ones(len(t), dtype=bool)
    if not horizon > 0:
        raise ParameterError(f"horizon must be > 0 s, got {horizon!r}")
    return t <= horizon + 1e-9


def error_signals(result: SimulationResult, follower: str, point: str = "front"
                  ) -> dict[str, np.ndarray]:
    """Separation and bearing errors of one follower, measured at a chosen point.

    Parameters
    ----------
    result : SimulationResult
    follower : str
    point : {"front", "axle"}
        ``"front"`` (the book's definition, and what the controllers regulate):
        from the leader's axle centre to the follower's front point.
        ``"axle"``: to the follower's axle centre instead, a reading of the
        thesis' figures that its text does not exclude.

    Returns
    -------
    dict
        ``{"separation": sigma_d - sigma (m), "bearing": wrap(phi_d - phi) (rad)}``.
    """
    if point not in _POINTS:
        raise ParameterError(f"point must be one of {_POINTS}, got {point!r}")
    if point == "front":
        return result.errors(follower)
    i = result.index(follower)
    lp = result.poses[:, result.formation.parent[i]]
    fp = result.poses[:, i]
    sx, sy = lp[:, 0] - fp[:, 0], lp[:, 1] - fp[:, 1]
    sigma = np.hypot(sx, sy)
    phi = wrap_angle(np.arctan2(sy, sx) + np.pi - lp[:, 2])
    sd, pd = result.formation.sigma_d[i], result.formation.phi_d[i]
    return {"separation": sd - sigma, "bearing": wrap_angle(pd - phi)}


def ratio(ours: float | None, thesis: float | None) -> float | None:
    """``ours / thesis``; ``None`` if either is missing or the thesis' value is 0."""
    if ours is None or thesis is None or thesis == 0:
        return None
    return float(ours) / float(thesis)


# --------------------------------------------------------------------------- tables


def _fmt(v: float | None, spec: str = ".4g", missing: str = "–") -> str:
    return missing if v is None else format(v, spec)


def _csv_num(v: float | None) -> str:
    return "" if v is None else repr(float(v))


@dataclass(frozen=True)
class IndexRow:
    """One controller's ISE, ITSE, IAE, ITAE: ours, the thesis', and ours/thesis.

    ``ours`` is ``None`` if the controller's run diverged.
    """

    controller: str
    ours: tuple[float, float, float, float] | None
    thesis: tuple[float, float, float, float]

    @property
    def ratio(self) -> tuple[float | None, ...]:
        """``ours / thesis`` per index (``None`` where undefined)."""
        if self.ours is None:
            return (None,) * 4
        return tuple(ratio(a, b) for a, b in zip(self.ours, self.thesis))

    def as_dict(self) -> dict[str, Any]:
        return {"controller": self.controller,
                "ours": None if self.ours is None else dict(zip(INDEX_NAMES, self.ours)),
                "thesis": dict(zip(INDEX_NAMES, self.thesis)),
                "ratio": dict(zip(INDEX_NAMES, self.ratio))}


@dataclass(frozen=True, repr=False)
class IndexTable:
    """A recomputed Table 4.2-4.5.

    Attributes
    ----------
    number : str
        ``"4.2"`` ... ``"4.5"``.
    caption : str
        The thesis' caption.
    scenario : str
        Name of the scenario that was run (the table's own, unless another run
        was passed).
    error : str
        ``"separation"`` or ``"bearing"``.
    horizon : float
        Integration horizon (s).
    point : str
        Measured point (see :func:`error_signals`).
    rows : tuple of IndexRow
        In the order ISM, PID, BS.
    """

    number: str
    caption: str
    scenario: str
    error: str
    horizon: float
    point: str
    rows: tuple[IndexRow, ...]

    @property
    def title(self) -> str:
        return f"Table {self.number}: {self.caption}"

    def row(self, controller: str) -> IndexRow:
        """The row of ``controller``."""
        for r in self.rows:
            if r.controller == controller:
                return r
        raise ParameterError(f"controller must be one of {CONTROLLERS}, got {controller!r}")

    def ours(self) -> dict[str, tuple[float, ...] | None]:
        """``{controller: (ISE, ITSE, IAE, ITAE)}`` of our run."""
        return {r.controller: r.ours for r in self.rows}

    def value(self, controller: str, index: str, which: str = "ours") -> float | None:
        """One entry: ``which`` is ``"ours"``, ``"thesis"`` or ``"ratio"``."""
        if index not in INDEX_NAMES:
            raise ParameterError(f"index must be one of {INDEX_NAMES}, got {index!r}")
        r = self.row(controller)
        k = INDEX_NAMES.index(index)
        if which == "ours":
            return None if r.ours is None else r.ours[k]
        if which == "thesis":
            return r.thesis[k]
        if which == "ratio":
            return r.ratio[k]
        raise ParameterError(f"which must be 'ours', 'thesis' or 'ratio', got {which!r}")

    def to_csv(self) -> str:
        """``controller,ISE,ITSE,IAE,ITAE`` with our values (round-trip floats)."""
        lines = ["controller," + ",".join(INDEX_NAMES)]
        for r in self.rows:
            vals = (None,) * 4 if r.ours is None else r.ours
            lines.append(r.controller + "," + ",".join(_csv_num(v) for v in vals))
        return "\n".join(lines) + "\n"

    def to_markdown(self) -> str:
        """Markdown: per controller, a line of ours, one of the thesis', one of the ratios."""
        head = "| Controller | | " + " | ".join(INDEX_NAMES) + " |"
        lines = [head, "|---|---|" + "---:|" * 4]
        for r in self.rows:
            ours = ["diverged"] * 4 if r.ours is None else [_fmt(v) for v in r.ours]
            lines.append(f"| {r.controller} | ours | " + " | ".join(ours) + " |")
            lines.append("| | thesis | " + " | ".join(_fmt(v) for v in r.thesis) + " |")
            lines.append("| | ratio | " + " | ".join(_fmt(v, ".3g") for v in r.ratio) + " |")
        return "\n".join(lines) + "\n"

    def to_text(self) -> str:
        """Fixed-width plain text (what a notebook prints)."""
        lines = [f"{self.title} [{self.scenario}, {self.error}, T = {self.horizon:g} s, "
                 f"{self.point} point]",
                 f"{'':12s}" + "".join(f"{n:>10s}" for n in INDEX_NAMES)]
        for r in self.rows:
            ours = ["diverged"] * 4 if r.ours is None else [_fmt(v) for v in r.ours]
            lines.append(f"{r.controller + ' ours':12s}" + "".join(f"{s:>10s}" for s in ours))
            lines.append(f"{r.controller + ' thesis':12s}"
                         + "".join(f"{_fmt(v):>10s}" for v in r.thesis))
            lines.append(f"{r.controller + ' ratio':12s}"
                         + "".join(f"{_fmt(v, '.3g'):>10s}" for v in r.ratio))
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        cells = "".join(f"<th>{n}</th>" for n in INDEX_NAMES)
        body = []
        for r in self.rows:
            ours = ["diverged"] * 4 if r.ours is None else [_fmt(v) for v in r.ours]
            for k, (lab, vals) in enumerate((("ours", ours),
                                            ("thesis", [_fmt(v) for v in r.thesis]),
                                            ("ratio", [_fmt(v, ".3g") for v in r.ratio]))):
                first = f"<td rowspan='3'><b>{r.controller}</b></td>" if k == 0 else ""
                body.append("<tr>" + first + f"<td>{lab}</td>"
                            + "".join(f"<td style='text-align:right'>{s}</td>" for s in vals)
                            + "</tr>")
        return ("<table><thead><tr><th>Controller</th><th></th>" + cells + "</tr></thead>"
                "<tbody>" + "".join(body) + "</tbody></table>")

    def __str__(self) -> str:
        return self.to_text()

    def __repr__(self) -> str:
        return self.to_text()

    def as_dict(self) -> dict[str, Any]:
        return {"number": self.number, "caption": self.caption, "scenario": self.scenario,
                "error": self.error, "horizon": self.horizon, "point": self.point,
                "rows": [r.as_dict() for r in self.rows]}


@dataclass(frozen=True)
class ConvergenceRow:
    """One controller's convergence times (s): ours and the thesis' (``None``: never)."""

    controller: str
    separation: float | None
    bearing: float | None
    thesis_separation: float | None
    thesis_bearing: float | None
    diverged: bool = False

    @property
    def ratio_separation(self) -> float | None:
        return ratio(self.separation, self.thesis_separation)

    @property
    def ratio_bearing(self) -> float | None:
        return ratio(self.bearing, self.thesis_bearing)


@dataclass(frozen=True, repr=False)
class ConvergenceTable:
    """The recomputed Table 4.1 (convergence times into the band).

    Attributes
    ----------
    tol : float
        Relative (or absolute) band, 0.0066 by default.
    mode : str
        ``"desired"``, ``"initial"`` or ``"absolute"`` (see
        :func:`formation_lib.metrics.convergence_time`).
    """

    number: str
    caption: str
    scenario: str
    tol: float
    mode: str
    horizon: float
    point: str
    rows: tuple[ConvergenceRow, ...]

    @property
    def title(self) -> str:
        return f"Table {self.number}: {self.caption}"

    def row(self, controller: str) -> ConvergenceRow:
        for r in self.rows:
            if r.controller == controller:
                return r
        raise ParameterError(f"controller must be one of {CONTROLLERS}, got {controller!r}")

    def value(self, controller: str, error: str, which: str = "ours") -> float | None:
        """``error`` is ``"separation"`` (d_e) or ``"bearing"`` (h_e)."""
        if error not in _ERRORS:
            raise ParameterError(f"error must be 'separation' or 'bearing', got {error!r}")
        r = self.row(controller)
        if which == "ours":
            return getattr(r, error)
        if which == "thesis":
            return getattr(r, "thesis_" + error)
        if which == "ratio":
            return getattr(r, "ratio_" + error)
        raise ParameterError(f"which must be 'ours', 'thesis' or 'ratio', got {which!r}")

    def _never(self, r: ConvergenceRow) -> str:
        return "diverged" if r.diverged else "never"

    def to_csv(self) -> str:
        """``controller,d_e,h_e`` (s); empty where the error never settles."""
        lines = ["controller,d_e,h_e"]
        for r in self.rows:
            lines.append(f"{r.controller},{_csv_num(r.separation)},{_csv_num(r.bearing)}")
        return "\n".join(lines) + "\n"

    def to_markdown(self) -> str:
        lines = ["| Controller | d_e ours (s) | d_e thesis (s) | ratio | h_e ours (s) | "
                 "h_e thesis (s) | ratio |", "|---|---:|---:|---:|---:|---:|---:|"]
        for r in self.rows:
            nv = self._never(r)
            lines.append(f"| {r.controller} | {_fmt(r.separation, '.3g', nv)} | "
                         f"{_fmt(r.thesis_separation, '.3g')} | "
                         f"{_fmt(r.ratio_separation, '.3g')} | "
                         f"{_fmt(r.bearing, '.3g', nv)} | {_fmt(r.thesis_bearing, '.3g')} | "
                         f"{_fmt(r.ratio_bearing, '.3g')} |")
        return "\n".join(lines) + "\n"

    def to_text(self) -> str:
        lines = [f"{self.title} [{self.scenario}, band {self.tol:g} ({self.mode}), "
                 f"T = {self.horizon:g} s, {self.point} point]",
                 f"{'':5s}{'d_e ours':>10s}{'thesis':>8s}{'ratio':>9s}"
                 f"{'h_e ours':>10s}{'thesis':>8s}{'ratio':>9s}"]
        for r in self.rows:
            nv = self._never(r)
            lines.append(f"{r.controller:5s}{_fmt(r.separation, '.3g', nv):>10s}"
                         f"{_fmt(r.thesis_separation, '.3g'):>8s}"
                         f"{_fmt(r.ratio_separation, '.3g'):>9s}"
                         f"{_fmt(r.bearing, '.3g', nv):>10s}"
                         f"{_fmt(r.thesis_bearing, '.3g'):>8s}"
                         f"{_fmt(r.ratio_bearing, '.3g'):>9s}")
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        head = ("<tr><th>Controller</th><th>d_e ours (s)</th><th>d_e thesis (s)</th>"
                "<th>ratio</th><th>h_e ours (s)</th><th>h_e thesis (s)</th><th>ratio</th></tr>")
        body = []
        for r in self.rows:
            nv = self._never(r)
            vals = (_fmt(r.separation, ".3g", nv), _fmt(r.thesis_separation, ".3g"),
                    _fmt(r.ratio_separation, ".3g"), _fmt(r.bearing, ".3g", nv),
                    _fmt(r.thesis_bearing, ".3g"), _fmt(r.ratio_bearing, ".3g"))
            body.append(f"<tr><td><b>{r.controller}</b></td>"
                        + "".join(f"<td style='text-align:right'>{v}</td>" for v in vals)
                        + "</tr>")
        return "<table><thead>" + head + "</thead><tbody>" + "".join(body) + "</tbody></table>"

    def __str__(self) -> str:
        return self.to_text()

    def __repr__(self) -> str:
        return self.to_text()


def _caption(number: str) -> tuple[str, str, str | None]:
    if number not in TABLE_CAPTIONS:
        raise ParameterError(f"number must be one of {TABLE_NUMBERS}, got {number!r}")
    return TABLE_CAPTIONS[number]


def _horizon(run: AnalysisRun, horizon: float | None) -> float:
    return float(run.scenario.duration if horizon is None else min(horizon,
                                                                    run.scenario.duration))


def index_table(number: str, run: AnalysisRun | SimulationResult | None = None, *,
                horizon: float | None = None, point: str = "front",
                thesis: Mapping[str, Sequence[float]] | None = None) -> IndexTable:
    """Recompute Table ``number`` (``"4.2"`` ... ``"4.5"``).

    Parameters
    ----------
    number : str
    run : AnalysisRun or SimulationResult, optional
        A run of the table's scenario (simulated if omitted).
    horizon : float, optional
        Integrate over ``[0, horizon]`` (s) instead of the whole run.
    point : {"front", "axle"}
        Measured point (see :func:`error_signals`).
    thesis : mapping, optional
        Numbers to compare with (default: the printed table).
    """
    caption, scenario, error = _caption(number)
    if error is None:
        raise ParameterError("Table 4.1 holds convergence times: use convergence_table")
    run = _as_run(run, scenario)
    printed = TABLES[number] if thesis is None else thesis
    rows = []
    for name in CONTROLLERS:
        ours = None
        if run.has(name):
            res = run.result
            m = _window(res.t, horizon)
            e = error_signals(res, name, point)[error]
            ix = metrics.performance_indices(res.t[m], e[m])
            ours = (ix.ISE, ix.ITSE, ix.IAE, ix.ITAE)
        rows.append(IndexRow(name, ours, tuple(float(v) for v in printed[name])))
    return IndexTable(number, caption, run.scenario.name, error, _horizon(run, horizon), point,
                      tuple(rows))


def convergence_table(run: AnalysisRun | SimulationResult | None = None, *,
                      tol: float = metrics.DEFAULT_TOLERANCE, mode: str = "desired",
                      horizon: float | None = None, point: str = "front") -> ConvergenceTable:
    """Recompute Table 4.1: convergence times (s) of d_e and h_e.

    Parameters
    ----------
    run : AnalysisRun or SimulationResult, optional
        A run of ``analysis-fixed`` (simulated if omitted).
    tol, mode
        The band: ``tol`` times ``|desired value|`` (``mode="desired"``, the
        default: 0.66 % of sigma_d = 9.9 mm and of phi_d = 13.8 mrad), times
        ``|e(0)|`` (``"initial"``), or ``tol`` itself (``"absolute"``).
    horizon : float, optional
        Judge convergence on ``[0, horizon]`` only.
    point : {"front", "axle"}
    """
    caption, scenario, _ = _caption("4.1")
    run = _as_run(run, scenario)
    rows = []
    for name in CONTROLLERS:
        ts: dict[str, float | None] = {"separation": None, "bearing": None}
        if run.has(name):
            res = run.result
            i = res.index(name)
            m = _window(res.t, horizon)
            sig = error_signals(res, name, point)
            for err, desired in (("separation", res.formation.sigma_d[i]),
                                 ("bearing", res.formation.phi_d[i])):
                ts[err] = metrics.convergence_time(res.t[m], sig[err][m], tol, mode, desired)
        rows.append(ConvergenceRow(name, ts["separation"], ts["bearing"],
                                   CONVERGENCE_TABLE_4_1["separation"][name],
                                   CONVERGENCE_TABLE_4_1["bearing"][name],
                                   diverged=name in run.diverged))
    return ConvergenceTable("4.1", caption, run.scenario.name, float(tol), mode,
                            _horizon(run, horizon), point, tuple(rows))


def recompute_tables(runs: Mapping[str, AnalysisRun | SimulationResult] | None = None,
                     **kw: Any) -> dict[str, IndexTable | ConvergenceTable]:
    """All five tables, ``{"4.1": ConvergenceTable, "4.2": IndexTable, ...}``.

    Parameters
    ----------
    runs : mapping, optional
        ``{scenario name: run}``; missing scenarios are simulated (once each).
    **kw
        ``horizon`` and ``point``, passed to every table.
    """
    cache: dict[str, AnalysisRun] = {}
    for name, run in (runs or {}).items():
        cache[name] = _as_run(run, name)
    out: dict[str, IndexTable | ConvergenceTable] = {}
    for number in TABLE_NUMBERS:
        scenario = TABLE_CAPTIONS[number][1]
        if scenario not in cache:
            cache[scenario] = run_scenario(scenario)
        if number == "4.1":
            out[number] = convergence_table(cache[scenario], **kw)
        else:
            out[number] = index_table(number, cache[scenario], **kw)
    return out


def tables_markdown(tables: Mapping[str, IndexTable | ConvergenceTable]) -> str:
    """One Markdown document with every table, ours beside the thesis' and the ratio."""
    parts = ["# Tables 4.1-4.5 recomputed", "",
             "Each entry: our value, the thesis' printed value, and the ratio ours / thesis. "
             "Errors are e = desired - actual (separation in m, bearing in rad), measured at "
             "the follower's front point; indices by the trapezoidal rule over the whole run. "
             "A dash in Table 4.1 is the thesis' \"does not converge\".", ""]
    for number in TABLE_NUMBERS:
        if number not in tables:
            continue
        t = tables[number]
        if isinstance(t, ConvergenceTable):
            detail = (f"scenario `{t.scenario}`; band {100 * t.tol:g} % "
                      f"({t.mode} value); horizon {t.horizon:g} s")
        else:
            detail = f"scenario `{t.scenario}`; {t.error} error; horizon {t.horizon:g} s"
        parts += [f"## {t.title}", "", detail, "", t.to_markdown()]
    return "\n".join(parts)


def write_tables(tables: Mapping[str, IndexTable | ConvergenceTable], out_dir: str | Path
                 ) -> list[Path]:
    """Write ``table-4.N.csv`` for each table and ``tables.md``; return the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for number in TABLE_NUMBERS:
        if number in tables:
            p = out / f"table-{number}.csv"
            text = tables[number].to_csv()
            atomic_write(p, lambda fh, text=text: fh.write(text))
            paths.append(p)
    p = out / "tables.md"
    text = tables_markdown(tables)
    atomic_write(p, lambda fh: fh.write(text))
    paths.append(p)
    return paths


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

    Returns
    -------
    dict
        ``{follower: {"v": s, "omega": s, "v_final": m/s, "omega_final": rad/s}}``.
    """
    if not band > 0:
        raise ParameterError(f"band must be > 0, got {band!r}")
    out = {}
    for name in result.followers:
        u = result.input(name)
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
    if not horizon > 0:
        raise ParameterError(f"horizon must be > 0 s, got {horizon!r}")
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
    """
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
    ise, itse, iae, itae = (float(v) for v in values)
    return {"amplitude": ise / iae if iae > 0 else None,
            "t_square": itse / ise if ise > 0 else None,
            "t_abs": itae / iae if iae > 0 else None}


def log_error(ours: Sequence[float] | None, thesis: Sequence[float]) -> float | None:
    """Mean ``|log10(ours / thesis)|`` over the entries (decades off; 0.3 is a factor 2).

    ``None`` if ``ours`` is missing (a diverged run).
    """
    if ours is None:
        return None
    vals = [abs(math.log10(a / b)) for a, b in zip(ours, thesis) if a > 0 and b > 0]
    return float(np.mean(vals)) if vals else None


def agreement(row: IndexRow, factor: float = 2.0) -> str:
    """Classify a row: ``"agrees"`` (every ratio within ``factor``), ``"same order"``
    (within 10), ``"disagrees"`` or ``"diverged"``."""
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

    def changes(self, scenario: str) -> bool:
        """True if the variant changes the run or the reading of ``scenario``."""
        return self.scenarios is None or scenario in self.scenarios

    def applies_to(self, controller: str, scenario: str) -> bool:
        """True if the variant can change ``controller``'s row for ``scenario``."""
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
        Variant("PID printed", "(3.33)-(3.34) as printed (positive feedback)",
                {"PID": PID(pid.kp, pid.ki, pid.kd, pid.tau, "printed")}),
        Variant("PID structural", "the printed structure with negative feedback",
                {"PID": PID(pid.kp, pid.ki, pid.kd, pid.tau, "structural")}),
        Variant("BS printed", "(3.40) as printed: sin(phi_d + alpha) in omega_f",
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


def variant_matrix_markdown(records: Sequence[Mapping[str, Any]],
                            variants: Sequence[str] | None = None) -> str:
    """A Markdown matrix of :func:`rank_variants` records: rows are printed rows
    (table, controller), columns variants, entries the decade error (best in bold;
    a blank where the variant does not touch the row; "div." where it diverged)."""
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


def chattering_markdown(runs: Mapping[str, AnalysisRun | SimulationResult],
                        windows: Sequence[tuple[float, float]] = ((0.0, 0.1), (0.0, 0.5)),
                        min_reversals: int = 6) -> str:
    """Slope reversals of each follower's omega in each window, for several runs.

    A Markdown table: one row per run, one column per (controller, window);
    entries in bold are chattering (``>= min_reversals``, see
    :func:`claim_chatter_at_start`); "div." marks a diverged follower.
    """
    head = [f"{n} {a:g}-{b:g} s" for n in CONTROLLERS for a, b in windows]
    lines = ["| Run | " + " | ".join(head) + " |", "|---|" + "---:|" * len(head)]
    for label, run in runs.items():
        run = _as_run(run, "analysis-fixed")
        cells = []
        evs = [claim_chatter_at_start(run, window=w, min_reversals=min_reversals).evidence
               for w in windows]
        for n in CONTROLLERS:
            for ev in evs:
                e = ev[n]
                if e is None:
                    cells.append("div.")
                else:
                    cells.append(f"**{e['reversals']}**" if e["chatters"] else
                                 str(e["reversals"]))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def convergence_variants(run: AnalysisRun | SimulationResult | None = None,
                         bands: Sequence[tuple[str, float, str]] | None = None
                         ) -> list[ConvergenceTable]:
    """Table 4.1 under several readings of "+-0.66 %".

    ``bands`` is a list of ``(label, tol, mode)``; the default covers 0.66 % of
    the desired value, of the initial error, 0.0066 absolute, and 6.6 % of the
    desired value (a slipped decimal). The label is not stored; the tables come
    back in the same order.
    """
    run = _as_run(run, "analysis-fixed")
    if bands is None:
        bands = (("0.66 % of the desired value", 0.0066, "desired"),
                 ("0.66 % of the initial error", 0.0066, "initial"),
                 ("0.0066 absolute (m, rad)", 0.0066, "absolute"),
                 ("6.6 % of the desired value", 0.066, "desired"))
    return [convergence_table(run, tol=tol, mode=mode) for _, tol, mode in bands]


# --------------------------------------------------------------------------- claims


@dataclass(frozen=True)
class ClaimCheck:
    """A qualitative claim of the thesis, evaluated on one run or table.

    Attributes
    ----------
    claim : str
        The claim, in the thesis' words where possible.
    holds : bool
        What our evaluation finds.
    evidence : dict
        The numbers the verdict rests on.
    condition : str
        Under which run / reading it was evaluated.
    """

    claim: str
    holds: bool
    evidence: Mapping[str, Any]
    condition: str = ""

    def summary(self) -> str:
        """One line: verdict and claim."""
        return f"{'holds' if self.holds else 'fails'}: {self.claim}" + (
            f" [{self.condition}]" if self.condition else "")


def _conv_times(run: AnalysisRun | ConvergenceTable, tol: float, mode: str,
                source: str = "ours") -> dict[str, dict[str, Any]]:
    if source not in ("ours", "thesis"):
        raise ParameterError(f"source must be 'ours' or 'thesis', got {source!r}")
    tab = run if isinstance(run, ConvergenceTable) else convergence_table(run, tol=tol,
                                                                          mode=mode)
    if source == "thesis":
        return {r.controller: {"separation": r.thesis_separation, "bearing": r.thesis_bearing,
                               "diverged": False} for r in tab.rows}
    return {r.controller: {"separation": r.separation, "bearing": r.bearing,
                           "diverged": r.diverged} for r in tab.rows}


def _run_or_table(run, default: str):
    return run if isinstance(run, ConvergenceTable) else _as_run(run, default)


def claim_bs_fastest(run: AnalysisRun | SimulationResult | ConvergenceTable | None = None, *,
                     tol: float = metrics.DEFAULT_TOLERANCE, mode: str = "desired",
                     source: str = "ours", condition: str = "") -> ClaimCheck:
    """"The BS has the fastest response" (4.5.1): BS settles first on both errors.

    ``run`` may also be a :class:`ConvergenceTable`; ``source="thesis"`` then
    judges the thesis' own Table 4.1. A controller that never settles (or
    diverged) counts as infinitely slow.
    """
    ts = _conv_times(_run_or_table(run, "analysis-fixed"), tol, mode, source)
    holds = True
    for err in _ERRORS:
        bs = ts["BS"][err]
        for other in ("ISM", "PID"):
            o = ts[other][err]
            if bs is None or (o is not None and o <= bs):
                holds = False
    return ClaimCheck("backstepping converges fastest (both errors)", holds, ts,
                      condition or (source if source == "thesis" else ""))


def claim_pid_separation_not_converging(run: AnalysisRun | SimulationResult | None = None, *,
                                        tol: float = metrics.DEFAULT_TOLERANCE,
                                        mode: str = "desired", condition: str = ""
                                        ) -> ClaimCheck:
    """"The PID distance error does not converge": it is outside the band at the end.

    A diverged PID run also counts as not converging. Evidence: the
    convergence time, whether the run was stopped, the final error, and the
    largest ``|e|`` (m), which tells "settles slowly" from "runs away" (for a
    stopped run: the last recorded and the largest error before it was stopped).
    """
    run = _as_run(run, "analysis-fixed")
    ts = _conv_times(run, tol, mode)["PID"]
    final = peak = None
    source = run.result if run.has("PID") else run.partial.get("PID")
    if source is not None:
        e = source.errors("PID")["separation"]
        final, peak = float(e[-1]), float(np.max(np.abs(e)))
    ev = {"convergence_time": ts["separation"], "diverged": ts["diverged"],
          "final_error": final, "max_abs_error": peak}
    return ClaimCheck("PID's separation error does not converge",
                      ts["separation"] is None, ev, condition)


def claim_best_on(table: IndexTable, controller: str, condition: str = "",
                  source: str = "ours") -> ClaimCheck:
    """``controller`` has the smallest value of all four indices in ``table``.

    ``source="thesis"`` evaluates the claim on the printed numbers instead.
    Evidence: which controller is smallest per index.
    """
    if source not in ("ours", "thesis"):
        raise ParameterError(f"source must be 'ours' or 'thesis', got {source!r}")
    best = {}
    for k, n in enumerate(INDEX_NAMES):
        vals = {r.controller: (r.ours if source == "ours" else r.thesis) for r in table.rows}
        vals = {c: v[k] for c, v in vals.items() if v is not None}
        best[n] = min(vals, key=lambda c: (vals[c], CONTROLLERS.index(c)))
    wins = sum(1 for b in best.values() if b == controller)
    return ClaimCheck(f"{controller} is best on Table {table.number} ({table.error})",
                      wins == len(INDEX_NAMES), {"best": best, "wins": wins},
                      condition or source)


def claim_ism_best_separation(tables: Mapping[str, IndexTable], condition: str = "",
                              source: str = "ours") -> ClaimCheck:
    """"The outstanding control is ISM when it comes to keeping the separation".

    Holds if ISM is best on all four indices of every separation table given
    (4.2 and/or 4.4).
    """
    checks = [claim_best_on(tables[n], "ISM", condition, source) for n in ("4.2", "4.4")
              if n in tables]
    if not checks:
        raise ParameterError("tables must contain Table 4.2 or 4.4")
    return ClaimCheck("ISM is best on separation", all(c.holds for c in checks),
                      {c.claim: c.evidence for c in checks}, condition or source)


def claim_pid_best_heading(tables: Mapping[str, IndexTable], condition: str = "",
                           source: str = "ours") -> ClaimCheck:
    """"It's the PID for keeping the desired heading angle" (from Table 4.3).

    Holds if PID is best on all four indices of every bearing table given.
    """
    checks = [claim_best_on(tables[n], "PID", condition, source) for n in ("4.3", "4.5")
              if n in tables]
    if not checks:
        raise ParameterError("tables must contain Table 4.3 or 4.5")
    return ClaimCheck("PID is best on heading (bearing)", all(c.holds for c in checks),
                      {c.claim: c.evidence for c in checks}, condition or source)


def claim_chatter_at_start(run: AnalysisRun | SimulationResult | None = None, *,
                           window: tuple[float, float] = (0.0, 0.5), min_reversals: int = 6,
                           condition: str = "") -> ClaimCheck:
    """"Chattering in ISM and BS at t = [0, 0.1 s]": omega oscillates early.

    Counts the slope reversals of each follower's omega in ``window``
    (:func:`formation_lib.metrics.chattering`). A smooth transient of the
    thesis' closed loops has at most a few: their slowest oscillatory mode
    (the PID's, about 1.6 rad/s) has a period near 4 s, far longer than the
    window, and the fast modes are real. ``min_reversals`` (default 6: three
    oscillation periods) or more is chattering. Holds if ISM and BS chatter.
    """
    run = _as_run(run, "analysis-fixed")
    t0, t1 = window
    if not t1 > t0:
        raise ParameterError(f"window must be (start, end) with end > start, got {window!r}")
    ev: dict[str, Any] = {}
    for name in CONTROLLERS:
        if not run.has(name):
            ev[name] = None
            continue
        res = run.result
        m = (res.t >= t0) & (res.t <= t1)
        ch = metrics.chattering(res.t[m], res.input(name)[m, 1])
        ev[name] = {"reversals": ch["reversals"],
                    "total_variation": ch["total_variation"],
                    "chatters": ch["reversals"] >= min_reversals}
    holds = all(ev[n] is not None and ev[n]["chatters"] for n in ("ISM", "BS"))
    return ClaimCheck(f"ISM and BS chatter in omega during {t0:g}-{t1:g} s", holds, ev,
                      condition)


def claim_rapidity_order(run: AnalysisRun | SimulationResult | ConvergenceTable | None = None,
                         *, tol: float = metrics.DEFAULT_TOLERANCE, mode: str = "desired",
                         source: str = "ours", condition: str = "") -> ClaimCheck:
    """"BS is the fastest then PID and the slowest is ISM" (4.6).

    The response time of a controller is the later of its two convergence
    times (infinite if it never settles). Holds if BS < PID < ISM. As for
    :func:`claim_bs_fastest`, ``run`` may be a table and ``source="thesis"``.
    """
    ts = _conv_times(_run_or_table(run, "analysis-fixed"), tol, mode, source)
    resp = {}
    for n in CONTROLLERS:
        a, b = ts[n]["separation"], ts[n]["bearing"]
        resp[n] = math.inf if a is None or b is None else max(a, b)
    order = sorted(CONTROLLERS, key=lambda n: (resp[n], CONTROLLERS.index(n)))
    holds = order == ["BS", "PID", "ISM"] and math.isfinite(resp["BS"])
    return ClaimCheck("rapidity: BS fastest, then PID, ISM slowest", holds,
                      {"response_time": resp, "order": order},
                      condition or (source if source == "thesis" else ""))


def claim_ism_high_start_velocity(run: AnalysisRun | SimulationResult | None = None, *,
                                  window: float = 0.5, condition: str = "") -> ClaimCheck:
    """"ISM begins with very high velocities compared to the PID" (4.6).

    Holds if ISM's peak ``|v|`` and peak ``|omega|`` over ``[0, window]`` both
    exceed the PID's.
    """
    run = _as_run(run, "analysis-fixed")
    ev: dict[str, Any] = {}
    for name in CONTROLLERS:
        if not run.has(name):
            ev[name] = None
            continue
        res = run.result
        m = res.t <= window
        u = res.input(name)[m]
        ev[name] = {"peak_v": float(np.max(np.abs(u[:, 0]))),
                    "peak_omega": float(np.max(np.abs(u[:, 1])))}
    holds = (ev["ISM"] is not None and ev["PID"] is not None
             and ev["ISM"]["peak_v"] > ev["PID"]["peak_v"]
             and ev["ISM"]["peak_omega"] > ev["PID"]["peak_omega"])
    return ClaimCheck("ISM starts with much higher velocities than PID", holds, ev, condition)


def evaluate_claims(fixed: AnalysisRun | SimulationResult | None = None,
                    variable: AnalysisRun | SimulationResult | None = None,
                    condition: str = "") -> dict[str, ClaimCheck]:
    """Every claim on one pair of runs (4.5.1 fixed, 4.5.2 variable).

    Keys: ``bs_fastest``, ``pid_separation``, ``ism_separation``, ``pid_heading``,
    ``chatter``, ``rapidity``, ``ism_start_velocity`` (4.5.1 run), and
    ``bs_fastest_variable``, ``pid_separation_variable``, ``chatter_variable``
    (4.5.2 run; the thesis' claims of 4.5.2). The table claims use both runs.
    """
    fixed = _as_run(fixed, "analysis-fixed")
    variable = _as_run(variable, "analysis-variable")
    tabs = {n: index_table(n, fixed if TABLE_CAPTIONS[n][1] == "analysis-fixed" else variable)
            for n in INDEX_TABLES}
    return {
        "bs_fastest": claim_bs_fastest(fixed, condition=condition),
        "pid_separation": claim_pid_separation_not_converging(fixed, condition=condition),
        "ism_separation": claim_ism_best_separation(tabs, condition),
        "pid_heading": claim_pid_best_heading({"4.3": tabs["4.3"]}, condition),
        "chatter": claim_chatter_at_start(fixed, condition=condition),
        "rapidity": claim_rapidity_order(fixed, condition=condition),
        "ism_start_velocity": claim_ism_high_start_velocity(fixed, condition=condition),
        "bs_fastest_variable": claim_bs_fastest(variable, condition=condition),
        "pid_separation_variable": claim_pid_separation_not_converging(variable,
                                                                       condition=condition),
        "chatter_variable": claim_chatter_at_start(variable, window=(0.0, 0.1),
                                                   condition=condition),
    }


def standard_conditions() -> dict[str, Variant]:
    """Conditions under which the book evaluates the claims.

    ``corrected``: the book's default laws; ``printed``: all three laws as
    printed (ISM gain matrix, PID signs, BS sine); ``sampled``: the corrected
    laws sampled at 100 Hz (zero-order hold); ``ISM S(0)=0``: the ISM integral
    started on the surface; ``phi_d = 4 pi/3``: the 4.5.1 run with the desired
    bearing of the 4.3 circle (the reading that reproduces most of Tables 4.2
    and 4.3).
    """
    sc = load_scenario("analysis-fixed")
    ism = sc.follower("ISM").controller
    pid = sc.follower("PID").controller
    bs = sc.follower("BS").controller
    return {
        "corrected": Variant("corrected", "the book's corrected laws, continuous control"),
        "printed": Variant("printed", "the three laws as printed", {
            "ISM": IntegralSlidingMode(ism.lam, ism.k, ism.epsilon, gain_matrix="printed"),
            "PID": PID(pid.kp, pid.ki, pid.kd, pid.tau, "printed"),
            "BS": Backstepping(bs.k1, bs.k2, bs.k3, "printed")}),
        "sampled 100 Hz": Variant("sampled 100 Hz", "corrected laws, 100 Hz zero-order hold",
                                  sampling_rate=100.0),
        "ISM S(0)=0": Variant("ISM S(0)=0", "corrected laws, ISM started on its surface", {
            "ISM": IntegralSlidingMode(ism.lam, ism.k, ism.epsilon, start_on_surface=True)}),
        "phi_d = 4 pi/3": Variant("phi_d = 4 pi/3", "corrected laws, 4.5.1 run with the 4.3 "
                                  "circle's desired bearing",
                                  followers={n: {"phi_d": 4.0 * math.pi / 3.0}
                                             for n in CONTROLLERS},
                                  scenarios=("analysis-fixed",)),
    }


def claim_matrix(conditions: Mapping[str, Variant] | None = None
                 ) -> dict[str, dict[str, ClaimCheck]]:
    """``{condition: evaluate_claims(...)}`` for each condition (each run simulated once)."""
    conditions = standard_conditions() if conditions is None else conditions
    out = {}
    for label, v in conditions.items():
        fixed = run_scenario(v.apply("analysis-fixed"))
        variable = run_scenario(v.apply("analysis-variable"))
        out[label] = evaluate_claims(fixed, variable, condition=label)
    return out


#: Short names of the claims of :func:`evaluate_claims`, with the run they are judged on.
CLAIM_LABELS: dict[str, str] = {
    "bs_fastest": "BS converges fastest (4.5.1)",
    "pid_separation": "PID separation does not converge (4.5.1)",
    "ism_separation": "ISM best on separation (Tables 4.2, 4.4)",
    "pid_heading": "PID best on heading (Table 4.3)",
    "chatter": "ISM and BS chatter, 0-0.5 s (4.5.1)",
    "rapidity": "BS fastest, then PID, ISM slowest (4.6)",
    "ism_start_velocity": "ISM starts faster than PID (4.6)",
    "bs_fastest_variable": "BS converges fastest (4.5.2)",
    "pid_separation_variable": "PID separation does not converge (4.5.2)",
    "chatter_variable": "ISM and BS chatter, 0-0.1 s (4.5.2)",
}


def claim_matrix_markdown(matrix: Mapping[str, Mapping[str, ClaimCheck]],
                          labels: Mapping[str, str] | None = None) -> str:
    """A Markdown table of :func:`claim_matrix`: one row per claim, one column per condition.

    ``labels`` names the rows (default :data:`CLAIM_LABELS`).
    """
    labels = CLAIM_LABELS if labels is None else labels
    conds = list(matrix)
    keys = list(next(iter(matrix.values()))) if conds else []
    lines = ["| Claim | " + " | ".join(conds) + " |", "|---|" + "---|" * len(conds)]
    for k in keys:
        name = labels.get(k, matrix[conds[0]][k].claim)
        lines.append(f"| {name} | " + " | ".join("holds" if matrix[c][k].holds else "fails"
                                                  for c in conds) + " |")
    return "\n".join(lines) + "\n"
