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

CSV layouts (written by :mod:`formation_lib.thesis.reproduce`):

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

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import metrics
from .._io import atomic_write
from ..errors import ParameterError, SimulationDiverged, check_positive
from ..scenario import Scenario, load_scenario, scenario_from_dict
from ..simulator import SimulationResult, simulate
from .data import CONVERGENCE_TABLE_4_1, TABLE_CAPTIONS, TABLES
from .report import format_value

__all__ = [
    "CONTROLLERS",
    "INDEX_NAMES",
    "INDEX_TABLES",
    "TABLE_NUMBERS",
    "THESIS_HORIZON",
    "AnalysisRun",
    "run_scenario",
    "error_signals",
    "ratio",
    "IndexRow",
    "IndexTable",
    "ConvergenceRow",
    "ConvergenceTable",
    "index_table",
    "convergence_table",
    "recompute_tables",
    "band_reference",
    "tables_markdown",
    "write_tables",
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
    check_positive("horizon", horizon, "s")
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
    return result[follower].errors(point)


def ratio(ours: float | None, thesis: float | None) -> float | None:
    """``ours / thesis``; ``None`` if either is missing or the thesis' value is 0.

    Parameters
    ----------
    ours, thesis : float or None
        Two values in the same unit (the ratio is dimensionless).
    """
    if ours is None or thesis is None or thesis == 0:
        return None
    return float(ours) / float(thesis)


def band_reference(phi_d: float) -> float:
    """The representative of a desired bearing whose fraction is its band (rad).

    "0.66 % of the desired value" depends on which of the equivalent angles is
    stored: 4 pi/3 = 4.19 rad gives a band twice as wide as its equivalent
    -2 pi/3 = -2.09 rad. The band is defined on the representative in
    ``[0, 2 pi)``, the form in which the thesis writes every bearing (pi/2,
    2 pi/3, 3 pi/4, 4 pi/3), so equivalent angles give the same band and the
    same convergence times: the core's
    :func:`formation_lib.metrics.bearing_band_reference`, which the thesis' tables
    use too, made strict here because every thesis bearing is nonzero.

    Raises
    ------
    ParameterError
        If ``phi_d`` is not finite, or is a multiple of 2 pi (straight ahead):
        a band relative to a zero bearing would be empty.
    """
    ref = metrics.bearing_band_reference(phi_d)
    if ref == 0.0:
        raise ParameterError("phi_d must not be a multiple of 2 pi for a band relative to "
                             f"the desired bearing, got {phi_d!r}")
    return ref


# --------------------------------------------------------------------------- tables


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
        """One entry: ``which`` is ``"ours"``, ``"thesis"`` or ``"ratio"``.

        Parameters
        ----------
        controller : str
            ``"ISM"``, ``"PID"`` or ``"BS"``.
        index : str
            ``"ISE"``, ``"ITSE"``, ``"IAE"`` or ``"ITAE"``.
        which : {"ours", "thesis", "ratio"}
            Our value, the printed value (in the index's unit), or their ratio.
        """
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
            ours = ["diverged"] * 4 if r.ours is None else [format_value(v) for v in r.ours]
            lines.append(f"| {r.controller} | ours | " + " | ".join(ours) + " |")
            lines.append("| | thesis | " + " | ".join(format_value(v) for v in r.thesis) + " |")
            lines.append("| | ratio | "
                         + " | ".join(format_value(v, ".3g") for v in r.ratio) + " |")
        return "\n".join(lines) + "\n"

    def to_text(self) -> str:
        """Fixed-width plain text (what a notebook prints)."""
        lines = [f"{self.title} [{self.scenario}, {self.error}, T = {self.horizon:g} s, "
                 f"{self.point} point]",
                 f"{'':12s}" + "".join(f"{n:>10s}" for n in INDEX_NAMES)]
        for r in self.rows:
            ours = ["diverged"] * 4 if r.ours is None else [format_value(v) for v in r.ours]
            lines.append(f"{r.controller + ' ours':12s}" + "".join(f"{s:>10s}" for s in ours))
            lines.append(f"{r.controller + ' thesis':12s}"
                         + "".join(f"{format_value(v):>10s}" for v in r.thesis))
            lines.append(f"{r.controller + ' ratio':12s}"
                         + "".join(f"{format_value(v, '.3g'):>10s}" for v in r.ratio))
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        cells = "".join(f"<th>{n}</th>" for n in INDEX_NAMES)
        body = []
        for r in self.rows:
            ours = ["diverged"] * 4 if r.ours is None else [format_value(v) for v in r.ours]
            for k, (lab, vals) in enumerate((("ours", ours),
                                            ("thesis", [format_value(v) for v in r.thesis]),
                                            ("ratio", [format_value(v, ".3g") for v in r.ratio]))):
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
        """``error`` is ``"separation"`` (d_e) or ``"bearing"`` (h_e).

        Parameters
        ----------
        controller : str
            ``"ISM"``, ``"PID"`` or ``"BS"``.
        error : {"separation", "bearing"}
            The error (d_e or h_e).
        which : {"ours", "thesis", "ratio"}
            Our time (s), the printed time (s), or their ratio.
        """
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
            lines.append(f"| {r.controller} | {format_value(r.separation, '.3g', nv)} | "
                         f"{format_value(r.thesis_separation, '.3g')} | "
                         f"{format_value(r.ratio_separation, '.3g')} | "
                         f"{format_value(r.bearing, '.3g', nv)} | "
                         f"{format_value(r.thesis_bearing, '.3g')} | "
                         f"{format_value(r.ratio_bearing, '.3g')} |")
        return "\n".join(lines) + "\n"

    def to_text(self) -> str:
        lines = [f"{self.title} [{self.scenario}, band {self.tol:g} ({self.mode}), "
                 f"T = {self.horizon:g} s, {self.point} point]",
                 f"{'':5s}{'d_e ours':>10s}{'thesis':>8s}{'ratio':>9s}"
                 f"{'h_e ours':>10s}{'thesis':>8s}{'ratio':>9s}"]
        for r in self.rows:
            nv = self._never(r)
            lines.append(f"{r.controller:5s}{format_value(r.separation, '.3g', nv):>10s}"
                         f"{format_value(r.thesis_separation, '.3g'):>8s}"
                         f"{format_value(r.ratio_separation, '.3g'):>9s}"
                         f"{format_value(r.bearing, '.3g', nv):>10s}"
                         f"{format_value(r.thesis_bearing, '.3g'):>8s}"
                         f"{format_value(r.ratio_bearing, '.3g'):>9s}")
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        head = ("<tr><th>Controller</th><th>d_e ours (s)</th><th>d_e thesis (s)</th>"
                "<th>ratio</th><th>h_e ours (s)</th><th>h_e thesis (s)</th><th>ratio</th></tr>")
        body = []
        for r in self.rows:
            nv = self._never(r)
            vals = (format_value(r.separation, ".3g", nv), format_value(r.thesis_separation, ".3g"),
                    format_value(r.ratio_separation, ".3g"), format_value(r.bearing, ".3g", nv),
                    format_value(r.thesis_bearing, ".3g"), format_value(r.ratio_bearing, ".3g"))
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
        raise ParameterError("thesis Table 4.1 holds convergence times: use convergence_table")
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
        default: 0.66 % of sigma_d = 9.9 mm and of phi_d = 13.8 mrad, phi_d
        taken in ``[0, 2 pi)``, see :func:`band_reference`), times
        ``|e(0)|`` (``"initial"``), or ``tol`` itself (``"absolute"``).
    horizon : float, optional
        Judge convergence on ``[0, horizon]`` (s) only.
    point : {"front", "axle"}
    """
    caption, scenario, _ = _caption("4.1")
    run = _as_run(run, scenario)
    rows = []
    for name in CONTROLLERS:
        ts: dict[str, float | None] = {"separation": None, "bearing": None}
        if run.has(name):
            res = run.result
            m = _window(res.t, horizon)
            sig = error_signals(res, name, point)
            for err, desired in (("separation", res[name].sigma_d),
                                 ("bearing", band_reference(res[name].phi_d))):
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
    parts = ["# Thesis Tables 4.1-4.5 recomputed", "",
             "Each entry: our value, the thesis' printed value, and the ratio ours / thesis. "
             "Errors are e = desired - actual (separation in m, bearing in rad), measured at "
             "the follower's front point; indices by the trapezoidal rule over the whole run. "
             "A dash in thesis Table 4.1 is the thesis' \"does not converge\".", ""]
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
    """Write ``table-4.N.csv`` for each table and ``tables.md``; return the paths.

    Parameters
    ----------
    tables : mapping
        ``{number: IndexTable or ConvergenceTable}``.
    out_dir : str or Path
        The folder to write into (created if missing).
    """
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


