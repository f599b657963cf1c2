"""The thesis' qualitative claims about chapter 4, as functions that can fail.

Each ``claim_*`` function returns a :class:`ClaimCheck` (the sentence quoted,
what we measure, whether it holds and under which condition).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .. import metrics
from ..controllers import PID, Backstepping, IntegralSlidingMode
from ..errors import ParameterError
from ..scenario import Scenario, load_scenario, scenario_from_dict
from ..simulator import SimulationResult
from .data import TABLE_CAPTIONS
from .report import claims_html  # noqa: F401  (kept importable from here)
from .tables import (
    _ERRORS,
    CONTROLLERS,
    INDEX_NAMES,
    INDEX_TABLES,
    AnalysisRun,
    ConvergenceTable,
    IndexTable,
    _as_run,
    convergence_table,
    index_table,
    run_scenario,
)
from .variants import (
    Variant,
)

__all__ = [
    "chattering_markdown",
    "chatter_sensitivity",
    "shifted_start",
    "ClaimCheck",
    "FASTEST_DEFINITIONS",
    "response_times",
    "claim_bs_fastest",
    "claim_pid_separation_not_converging",
    "claim_best_on",
    "claim_ism_best_separation",
    "claim_pid_best_heading",
    "claim_chatter",
    "THESIS_QUOTES",
    "ThesisQuote",
    "claim_rapidity_order",
    "claim_converges_within",
    "STATED_TIMES_4_5_2",
    "START_WINDOW",
    "claim_ism_high_start_velocity",
    "evaluate_claims",
    "standard_conditions",
    "claim_matrix",
    "claim_matrix_markdown",
    "claim_verdicts",
    "claim_verdict_markdown",
    "CLAIM_LABELS",
]


# --------------------------------------------------------------------------- claims


@dataclass(frozen=True)
class ClaimCheck:
    """A qualitative claim of the thesis, evaluated on one run or table.

    Attributes
    ----------
    claim : str
        What we test, in our words.
    holds : bool
        What our evaluation finds.
    evidence : dict
        The numbers the verdict rests on.
    condition : str
        Under which run / reading it was evaluated.
    quote : str
        The thesis' sentence, verbatim (:data:`THESIS_QUOTES`), or "".
    section : str
        The thesis section the quote is from (``"4.5.1"``), or "".
    """

    claim: str
    holds: bool
    evidence: Mapping[str, Any]
    condition: str = ""
    quote: str = ""
    section: str = ""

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


#: The two readings of "fastest": the later of a controller's two convergence times (its
#: response time, in formation once both errors are in their bands), or each error alone.
FASTEST_DEFINITIONS: tuple[str, ...] = ("response", "each error")


def response_times(times: Mapping[str, Mapping[str, Any]]) -> dict[str, float]:
    """The later of each controller's separation and bearing times (inf: never settles)."""
    out = {}
    for n, ts in times.items():
        a, b = ts["separation"], ts["bearing"]
        out[n] = math.inf if a is None or b is None else max(a, b)
    return out


def _bs_first_each_error(ts: Mapping[str, Mapping[str, Any]]) -> bool:
    for err in _ERRORS:
        bs = ts["BS"][err]
        for other in ("ISM", "PID"):
            o = ts[other][err]
            if bs is None or (o is not None and o <= bs):
                return False
    return True


def claim_bs_fastest(run: AnalysisRun | SimulationResult | ConvergenceTable | None = None, *,
                     tol: float = metrics.DEFAULT_TOLERANCE, mode: str = "desired",
                     source: str = "ours", definition: str = "response",
                     condition: str = "") -> ClaimCheck:
    """"The BS has the fastest response" (4.5.1).

    Two definitions of "fastest" (:data:`FASTEST_DEFINITIONS`):

    ``"response"`` (default)
        BS has the smallest response time, the later of its two convergence
        times (:func:`response_times`): the formation is held once *both*
        errors are in their bands. This is what "the fastest response" says,
        and the definition :func:`claim_rapidity_order` (4.6) ranks by.
    ``"each error"``
        BS settles first on the separation *and* first on the bearing.

    ``"each error"`` implies ``"response"``, not the converse. The evidence
    holds both verdicts (``verdicts``), the times per error and the response
    times. ``run`` may also be a :class:`ConvergenceTable`; ``source="thesis"``
    then judges the thesis' own Table 4.1. A controller that never settles (or
    diverged) counts as infinitely slow.

    Parameters
    ----------
    run : AnalysisRun, SimulationResult or ConvergenceTable, optional
        A run of ``analysis-fixed`` (simulated if omitted), or a convergence table.
    tol : float
        Relative band (dimensionless) of the convergence times (default 0.66 %).
    mode : {"desired", "initial", "absolute"}
        What ``tol`` is relative to (see :func:`formation_lib.metrics.convergence_time`).
    source : {"ours", "thesis"}
        Evaluate on our recomputed numbers or on the thesis' printed ones.
    definition : {"response", "each error"}
        What "fastest" means (:data:`FASTEST_DEFINITIONS`).
    condition : str
        Label of the run or reading the verdict is under (stored in the ClaimCheck).
    """
    if definition not in FASTEST_DEFINITIONS:
        raise ParameterError(f"definition must be one of {FASTEST_DEFINITIONS}, "
                             f"got {definition!r}")
    ts = _conv_times(_run_or_table(run, "analysis-fixed"), tol, mode, source)
    resp = response_times(ts)
    others = min(resp["ISM"], resp["PID"])
    verdicts = {"response": math.isfinite(resp["BS"]) and resp["BS"] < others,
                "each error": _bs_first_each_error(ts)}
    ev = {**ts, "response_time": resp, "verdicts": verdicts}
    what = ("response time" if definition == "response" else "each error")
    return ClaimCheck(f"backstepping converges fastest ({what})", verdicts[definition], ev,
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

    Parameters
    ----------
    run : AnalysisRun or SimulationResult, optional
        A run of ``analysis-fixed`` (simulated if omitted).
    tol : float
        Relative band (dimensionless) of the convergence times (default 0.66 %).
    mode : {"desired", "initial", "absolute"}
        What ``tol`` is relative to (see :func:`formation_lib.metrics.convergence_time`).
    condition : str
        Label of the run or reading the verdict is under (stored in the ClaimCheck).
    """
    run = _as_run(run, "analysis-fixed")
    ts = _conv_times(run, tol, mode)["PID"]
    final = peak = None
    source = run.result if run.has("PID") else run.partial.get("PID")
    if source is not None:
        e = source["PID"].errors()["separation"]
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

    Parameters
    ----------
    table : IndexTable
        One recomputed index table (4.2-4.5).
    controller : str
        The controller claimed best (``"ISM"``, ``"PID"``, ``"BS"``).
    condition : str
        Label of the run or reading the verdict is under (stored in the ClaimCheck).
    source : {"ours", "thesis"}
        Evaluate on our recomputed numbers or on the thesis' printed ones.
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

    Parameters
    ----------
    tables : mapping
        ``{number: IndexTable}`` of the separation tables (4.2 and/or 4.4).
    condition : str
        Label of the run or reading the verdict is under (stored in the ClaimCheck).
    source : {"ours", "thesis"}
        Evaluate on our recomputed numbers or on the thesis' printed ones.
    """
    checks = [claim_best_on(tables[n], "ISM", condition, source) for n in ("4.2", "4.4")
              if n in tables]
    if not checks:
        raise ParameterError("tables must contain thesis Table 4.2 or 4.4")
    return ClaimCheck("ISM is best on separation", all(c.holds for c in checks),
                      {c.claim: c.evidence for c in checks}, condition or source)


def claim_pid_best_heading(tables: Mapping[str, IndexTable], condition: str = "",
                           source: str = "ours") -> ClaimCheck:
    """"It's the PID for keeping the desired heading angle" (from Table 4.3).

    Holds if PID is best on all four indices of every bearing table given.

    Parameters
    ----------
    tables : mapping
        ``{number: IndexTable}`` of the bearing tables (4.3 and/or 4.5).
    condition : str
        Label of the run or reading the verdict is under (stored in the ClaimCheck).
    source : {"ours", "thesis"}
        Evaluate on our recomputed numbers or on the thesis' printed ones.
    """
    checks = [claim_best_on(tables[n], "PID", condition, source) for n in ("4.3", "4.5")
              if n in tables]
    if not checks:
        raise ParameterError("tables must contain thesis Table 4.3 or 4.5")
    return ClaimCheck("PID is best on heading (bearing)", all(c.holds for c in checks),
                      {c.claim: c.evidence for c in checks}, condition or source)


def claim_chatter(run: AnalysisRun | SimulationResult | None = None, *,
                  controllers: Sequence[str] = ("ISM",),
                  window: tuple[float, float] | None = None,
                  condition: str = "") -> ClaimCheck:
    """``controllers``' angular velocities chatter in ``window`` (default: the whole run).

    Chattering is the book's one definition, :func:`formation_lib.metrics.chatters`:
    omega's deviation from its formation value reverses its slope at least
    :data:`~formation_lib.metrics.CHATTER_MIN_REVERSALS` times in a row, each reversal
    within :data:`~formation_lib.metrics.CHATTER_MAX_GAP` s of the previous one. A single
    spike, or a transient at the closed loops' own rates, is not chattering. Holds if every
    follower named chatters; the evidence holds the verdict of all three.

    Parameters
    ----------
    run : AnalysisRun or SimulationResult, optional
        A run of ``analysis-fixed`` (simulated if omitted).
    controllers : sequence of str, optional
        The followers that must chatter for the claim to hold (default the ISM).
    window : (float, float), optional
        Start and end (s) of the window judged; default the whole run.
    condition : str
        Label of the run or reading the verdict is under (stored in the ClaimCheck).
    """
    run = _as_run(run, "analysis-fixed")
    if window is not None and not window[1] > window[0]:
        raise ParameterError(f"window must be (start, end) with end > start, got {window!r}")
    unknown = [c for c in controllers if c not in CONTROLLERS]
    if unknown or not controllers:
        raise ParameterError(f"controllers must be some of {CONTROLLERS}, got {controllers!r}")
    ev: dict[str, Any] = {}
    for name in CONTROLLERS:
        if not run.has(name):
            ev[name] = None
            continue
        s = run.result[name]
        ev[name] = metrics.chatters(run.result.t, s.omega, window,
                                    reference=s.formation_velocity[:, 1])
    holds = all(ev[n] is not None and ev[n]["chatters"] for n in controllers)
    span = "the whole run" if window is None else f"{window[0]:g}-{window[1]:g} s"
    return ClaimCheck(f"{' and '.join(controllers)} chatter in omega during {span}", holds, ev,
                      condition)


def claim_rapidity_order(run: AnalysisRun | SimulationResult | ConvergenceTable | None = None,
                         *, tol: float = metrics.DEFAULT_TOLERANCE, mode: str = "desired",
                         source: str = "ours", condition: str = "") -> ClaimCheck:
    """"BS is the fastest then PID and the slowest is ISM" (4.6).

    The response time of a controller is the later of its two convergence
    times (infinite if it never settles). Holds if BS < PID < ISM. As for
    :func:`claim_bs_fastest`, ``run`` may be a table and ``source="thesis"``.

    Parameters
    ----------
    run : AnalysisRun, SimulationResult or ConvergenceTable, optional
        A run of ``analysis-fixed`` (simulated if omitted), or a convergence table.
    tol : float
        Relative band (dimensionless) of the convergence times (default 0.66 %).
    mode : {"desired", "initial", "absolute"}
        What ``tol`` is relative to (see :func:`formation_lib.metrics.convergence_time`).
    source : {"ours", "thesis"}
        Evaluate on our recomputed numbers or on the thesis' printed ones.
    condition : str
        Label of the run or reading the verdict is under (stored in the ClaimCheck).
    """
    ts = _conv_times(_run_or_table(run, "analysis-fixed"), tol, mode, source)
    resp = response_times(ts)
    order = sorted(CONTROLLERS, key=lambda n: (resp[n], CONTROLLERS.index(n)))
    holds = order == ["BS", "PID", "ISM"] and math.isfinite(resp["BS"])
    return ClaimCheck("rapidity: BS fastest, then PID, ISM slowest", holds,
                      {"response_time": resp, "order": order},
                      condition or (source if source == "thesis" else ""))


#: The start window (s) over which "ISM begins with very high velocities" (4.6) is judged.
START_WINDOW: float = 0.5


def claim_ism_high_start_velocity(run: AnalysisRun | SimulationResult | None = None, *,
                                  window: float = START_WINDOW, condition: str = ""
                                  ) -> ClaimCheck:
    """"ISM begins with very high velocities compared to the PID" (4.6).

    Holds if ISM's peak ``|v|`` and peak ``|omega|`` over ``[0, window]`` both
    exceed the PID's.

    Parameters
    ----------
    run : AnalysisRun or SimulationResult, optional
        A run of ``analysis-fixed`` (simulated if omitted).
    window : float
        End (s) of the starting window ``[0, window]``.
    condition : str
        Label of the run or reading the verdict is under (stored in the ClaimCheck).
    """
    run = _as_run(run, "analysis-fixed")
    ev: dict[str, Any] = {}
    for name in CONTROLLERS:
        if not run.has(name):
            ev[name] = None
            continue
        res = run.result
        m = res.t <= window
        u = res[name].input[m]
        ev[name] = {"peak_v": float(np.max(np.abs(u[:, 0]))),
                    "peak_omega": float(np.max(np.abs(u[:, 1])))}
    holds = (ev["ISM"] is not None and ev["PID"] is not None
             and ev["ISM"]["peak_v"] > ev["PID"]["peak_v"]
             and ev["ISM"]["peak_omega"] > ev["PID"]["peak_omega"])
    return ClaimCheck("ISM starts with much higher velocities than PID", holds, ev, condition)


#: The bounds of thesis 4.5.2's sentence "The BS converges in less than 1s, ISM converges
#: within 2s while the PID does not converge." (s); a unit test finds them in the quote.
STATED_TIMES_4_5_2: dict[str, float] = {"BS": 1.0, "ISM": 2.0}


def claim_converges_within(run: AnalysisRun | SimulationResult | ConvergenceTable | None = None,
                           limits: Mapping[str, float] = STATED_TIMES_4_5_2, *,
                           tol: float = metrics.DEFAULT_TOLERANCE, mode: str = "desired",
                           condition: str = "") -> ClaimCheck:
    """Each named controller's response time is below its limit (thesis 4.5.2, as stated).

    The response time is the later of a follower's two convergence times
    (:func:`~formation_lib.thesis.claims.response_times`): the follower holds its slot
    once both errors are in their bands. A follower that never settles, or diverged, is
    infinitely slow. Evidence: the response times, the limits and the margin of each
    (limit minus time, s; negative where the bound is broken).

    Parameters
    ----------
    run : AnalysisRun, SimulationResult or ConvergenceTable, optional
        A run of ``analysis-variable`` (simulated if omitted), or a convergence table.
    limits : mapping
        ``{controller: bound (s)}``, each > 0 (default :data:`STATED_TIMES_4_5_2`).
    tol : float
        Relative band (dimensionless) of the convergence times (default 0.66 %).
    mode : {"desired", "initial", "absolute"}
        What ``tol`` is relative to (see :func:`formation_lib.metrics.convergence_time`).
    condition : str
        Label of the run or reading the verdict is under (stored in the ClaimCheck).
    """
    unknown = [c for c in limits if c not in CONTROLLERS]
    if unknown or not limits:
        raise ParameterError(f"limits must name some of {CONTROLLERS}, got {dict(limits)!r}")
    bad = {c: v for c, v in limits.items() if not (isinstance(v, (int, float)) and v > 0
                                                   and math.isfinite(v))}
    if bad:
        raise ParameterError(f"limits must be finite times > 0 s, got {bad!r}")
    table = run if isinstance(run, ConvergenceTable) else convergence_table(
        _as_run(run, "analysis-variable"), tol=tol, mode=mode)
    times = {r.controller: {"separation": r.separation, "bearing": r.bearing}
             for r in table.rows if not r.diverged}
    resp = response_times({c: times.get(c, {"separation": None, "bearing": None})
                           for c in CONTROLLERS})
    margin = {c: limits[c] - resp[c] for c in limits}
    holds = all(resp[c] < limits[c] for c in limits)
    names = ", ".join(f"{c} within {limits[c]:g} s" for c in limits)
    return ClaimCheck(f"response times: {names}", holds,
                      {"response_time": resp, "limits": dict(limits), "margin": margin},
                      condition)


def evaluate_claims(fixed: AnalysisRun | SimulationResult | None = None,
                    variable: AnalysisRun | SimulationResult | None = None,
                    condition: str = "", mode: str = "desired") -> dict[str, ClaimCheck]:
    """Every claim on one pair of runs (4.5.1 fixed, 4.5.2 variable).

    Keys: ``bs_fastest`` (by response time), ``bs_fastest_each_error`` (the
    other definition of "fastest", :func:`claim_bs_fastest`),
    ``pid_separation``, ``ism_separation`` (Table 4.2), ``pid_heading`` (Table 4.3),
    ``chatter`` (the ISM, the whole run), ``rapidity``, ``ism_start_velocity`` (4.5.1
    run), and ``times_variable`` (BS and ISM within the times 4.5.2 states,
    :func:`claim_converges_within`), ``pid_separation_variable``,
    ``ism_separation_variable`` (Table 4.4), ``chatter_variable`` (ISM and BS, 0-0.1 s)
    (4.5.2 run). Each check carries the thesis sentence it tests, verbatim, and its
    section (:data:`THESIS_QUOTES`).
    ``mode`` is the band of the convergence claims (``"desired"``: 0.66 % of the
    desired value; ``"initial"``: of the initial error).

    Parameters
    ----------
    fixed : AnalysisRun or SimulationResult, optional
        The run of 4.5.1 (``analysis-fixed``; simulated if omitted).
    variable : AnalysisRun or SimulationResult, optional
        The run of 4.5.2 (``analysis-variable``; simulated if omitted).
    condition : str
        Label of the run or reading the verdict is under (stored in the ClaimCheck).
    mode : {"desired", "initial", "absolute"}
        What ``tol`` is relative to (see :func:`formation_lib.metrics.convergence_time`).
    """
    fixed = _as_run(fixed, "analysis-fixed")
    variable = _as_run(variable, "analysis-variable")
    tabs = {n: index_table(n, fixed if TABLE_CAPTIONS[n][1] == "analysis-fixed" else variable)
            for n in INDEX_TABLES}
    out = {
        "bs_fastest": claim_bs_fastest(fixed, mode=mode, condition=condition),
        "bs_fastest_each_error": claim_bs_fastest(fixed, mode=mode, definition="each error",
                                                  condition=condition),
        "pid_separation": claim_pid_separation_not_converging(fixed, mode=mode,
                                                              condition=condition),
        "ism_separation": claim_ism_best_separation({"4.2": tabs["4.2"]}, condition),
        "pid_heading": claim_pid_best_heading({"4.3": tabs["4.3"]}, condition),
        "chatter": claim_chatter(fixed, controllers=("ISM",), condition=condition),
        "rapidity": claim_rapidity_order(fixed, mode=mode, condition=condition),
        "ism_start_velocity": claim_ism_high_start_velocity(fixed, condition=condition),
        "times_variable": claim_converges_within(variable, mode=mode, condition=condition),
        "pid_separation_variable": claim_pid_separation_not_converging(variable, mode=mode,
                                                                       condition=condition),
        "ism_separation_variable": claim_ism_best_separation({"4.4": tabs["4.4"]}, condition),
        "chatter_variable": claim_chatter(variable, controllers=("ISM", "BS"),
                                          window=(0.0, 0.1), condition=condition),
    }
    return {k: replace(c, quote=THESIS_QUOTES[k].sentence, section=THESIS_QUOTES[k].section)
            for k, c in out.items()}


def standard_conditions() -> dict[str, Variant]:
    """Conditions under which the book evaluates the claims.

    ``corrected``: the book's default laws; ``printed``: all three laws as
    printed (ISM gain matrix, PID signs, BS sine); ``PID v_l only``: the
    corrected ISM and BS with the printed PID structure in negative feedback
    (``variant="structural"``), a PID that, like the thesis' law, feeds
    forward the leader's ``v_l`` only (the corrected PID also feeds forward the
    desired point's velocity and ``omega_l``); ``PID rescaled``: that structure with
    the ``1/c`` of the front-point map restored, the repair chapter 3 shows stable and the
    closest to the thesis' law; ``sampled 100 Hz``: the
    corrected laws sampled at 100 Hz (zero-order hold); ``ISM S(0)=0``: the ISM
    integral started on the surface; ``phi_d = 4 pi/3``: the 4.5.1 run with the
    desired bearing of the 4.3 circle for all three followers; ``4 pi/3 for
    ISM, BS``: the slip for the ISM and BS followers only, the PID at the
    stated 2 pi/3 (:func:`~formation_lib.thesis.variants.slip_readings`);
    ``... initial band``: that mixed slip, with Table 4.1's band read as
    0.66 % of the initial error.
    """
    sc = load_scenario("analysis-fixed")
    ism = sc.follower("ISM").controller
    pid = sc.follower("PID").controller
    bs = sc.follower("BS").controller
    slip = 4.0 * math.pi / 3.0
    mixed = {"ISM": {"phi_d": slip}, "BS": {"phi_d": slip}}
    return {
        "corrected": Variant("corrected", "the book's corrected laws, continuous control"),
        "printed": Variant("printed", "the three laws as printed", {
            "ISM": IntegralSlidingMode(ism.lam, ism.k, ism.epsilon, gain_matrix="printed"),
            "PID": PID(pid.kp, pid.ki, pid.kd, pid.tau, "printed"),
            "BS": Backstepping(bs.k1, bs.k2, bs.k3, "printed")}),
        "PID v_l only": Variant("PID v_l only", "the printed PID structure in negative "
                                "feedback: feeds forward v_l only", {
                                    "PID": PID(pid.kp, pid.ki, pid.kd, pid.tau, "structural")}),
        "PID rescaled": Variant("PID rescaled", "the printed PID structure in negative feedback "
                                "with the 1/c of the front-point map restored (chapter 3's stable "
                                "repair): feeds forward v_l only", {
                                    "PID": PID(pid.kp, pid.ki, pid.kd, pid.tau, "rescaled")}),
        "sampled 100 Hz": Variant("sampled 100 Hz", "corrected laws, 100 Hz zero-order hold",
                                  sampling_rate=100.0),
        "ISM S(0)=0": Variant("ISM S(0)=0", "corrected laws, ISM started on its surface", {
            "ISM": IntegralSlidingMode(ism.lam, ism.k, ism.epsilon, start_on_surface=True)}),
        "phi_d = 4 pi/3": Variant("phi_d = 4 pi/3", "corrected laws, 4.5.1 run with the 4.3 "
                                  "circle's desired bearing",
                                  followers={n: {"phi_d": slip} for n in CONTROLLERS},
                                  scenarios=("analysis-fixed",)),
        "4 pi/3 for ISM, BS": Variant("4 pi/3 for ISM, BS", "the slip for the ISM and BS "
                                      "followers, the PID at the stated 2 pi/3",
                                      followers=mixed, scenarios=("analysis-fixed",)),
        "4 pi/3 for ISM, BS, initial band": Variant(
            "4 pi/3 for ISM, BS, initial band", "the mixed slip, thesis Table 4.1's band 0.66 % of "
            "the initial error", followers=mixed, scenarios=("analysis-fixed",),
            band="initial"),
    }


def claim_matrix(conditions: Mapping[str, Variant] | None = None
                 ) -> dict[str, dict[str, ClaimCheck]]:
    """``{condition: evaluate_claims(...)}`` for each condition (each run simulated once)."""
    conditions = standard_conditions() if conditions is None else conditions
    out = {}
    for label, v in conditions.items():
        fixed = run_scenario(v.apply("analysis-fixed"))
        variable = run_scenario(v.apply("analysis-variable"))
        out[label] = evaluate_claims(fixed, variable, condition=label, mode=v.band)
    return out


@dataclass(frozen=True)
class ThesisQuote:
    """A sentence of the thesis, verbatim, and the section it is in.

    Parameters
    ----------
    section : str
        The thesis section (``"4.5.1"``).
    sentence : str
        The sentence, verbatim (a unit test finds it in the thesis text).
    """

    section: str
    sentence: str


_Q451_TABLES = ("From tables (4.2) and (4.3), it's obvious that the outstanding control is ISM "
                "when it comes to keeping the desired separation while it's the PID for keeping "
                "the desired heading angle.")
_Q452_TIMES = ("The BS converges in less than 1s, ISM converges within 2s while the PID does "
               "not converge.")

#: The thesis sentence each claim of :func:`evaluate_claims` tests, verbatim (a unit test
#: finds each in the thesis text), with its section.
#:
#: :meta hide-value:
THESIS_QUOTES: dict[str, ThesisQuote] = {
    "bs_fastest": ThesisQuote("4.5.1", "The BS has the fastest response."),
    "bs_fastest_each_error": ThesisQuote("4.5.1", "The BS has the fastest response."),
    "pid_separation": ThesisQuote("4.5.1", "The PID distance error does not converge to zero."),
    "ism_separation": ThesisQuote("4.5.1", _Q451_TABLES),
    "pid_heading": ThesisQuote("4.5.1", _Q451_TABLES),
    "chatter": ThesisQuote("4.5.1", "Some chattering in ISM angular velocity is noticed."),
    "rapidity": ThesisQuote("4.6", "In terms of rapidity(response time), BS is the fastest then "
                                   "PID and the slowest is ISM."),
    "ism_start_velocity": ThesisQuote(
        "4.6", "In regards to stability, ISM begins with very high velocities compared to the "
               "PID which is the most stable and BS shows instability but it can be reduced."),
    "times_variable": ThesisQuote("4.5.2", _Q452_TIMES),
    "pid_separation_variable": ThesisQuote("4.5.2", _Q452_TIMES),
    "ism_separation_variable": ThesisQuote(
        "4.5.2", "In regards to the separation the finest control is ISM, the BS performance is "
                 "acceptable."),
    "chatter_variable": ThesisQuote(
        "4.5.2", "Figure(4.32) describes the followers speeds, we can see chattering in ISM and "
                 "BS at $t = [0, 0.1s]$ and some at $t = 3.5s$ and $t = 5.5s$ otherwise their "
                 "plots are corresponding."),
}

#: Short names of the claims of :func:`evaluate_claims`, with the run they are judged on.
CLAIM_LABELS: dict[str, str] = {
    "bs_fastest": "BS converges fastest (thesis 4.5.1; response time)",
    "bs_fastest_each_error": "BS converges fastest (thesis 4.5.1; each error)",
    "pid_separation": "PID separation does not converge (thesis 4.5.1)",
    "ism_separation": "ISM best on separation (thesis Table 4.2, 4.5.1)",
    "pid_heading": "PID best on heading (thesis Table 4.3, 4.5.1)",
    "chatter": "ISM chatters in omega (thesis 4.5.1)",
    "rapidity": "BS fastest, then PID, ISM slowest (thesis 4.6)",
    "ism_start_velocity": "ISM starts faster than PID (thesis 4.6)",
    "times_variable": "BS within 1 s, ISM within 2 s (thesis 4.5.2)",
    "pid_separation_variable": "PID separation does not converge (thesis 4.5.2)",
    "ism_separation_variable": "ISM best on separation (thesis Table 4.4, 4.5.2)",
    "chatter_variable": "ISM and BS chatter, 0-0.1 s (thesis 4.5.2)",
}


def claim_matrix_markdown(matrix: Mapping[str, Mapping[str, ClaimCheck]],
                          labels: Mapping[str, str] | None = None) -> str:
    """A Markdown table of :func:`claim_matrix`: one row per claim, one column per condition.

    ``labels`` names the rows (default :data:`CLAIM_LABELS`).

    Parameters
    ----------
    matrix : mapping
        :func:`claim_matrix`'s ``{claim: {condition: ClaimCheck}}``.
    labels : mapping, optional
        Row names by claim key (default :data:`CLAIM_LABELS`).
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


def claim_verdicts(matrix: Mapping[str, Mapping[str, ClaimCheck]], key: str
                   ) -> dict[str, list[str]]:
    """Under which conditions one claim of :func:`claim_matrix` holds and fails.

    Parameters
    ----------
    matrix : mapping
        ``{condition: {claim key: ClaimCheck}}`` (:func:`claim_matrix`).
    key : str
        A claim of :func:`evaluate_claims` (``"bs_fastest"``, ...).

    Returns
    -------
    dict
        ``{"holds": [conditions], "fails": [conditions]}``, in the matrix's order.
    """
    if not matrix or key not in next(iter(matrix.values())):
        raise ParameterError(f"key must be one of {list(CLAIM_LABELS)}, got {key!r}")
    out: dict[str, list[str]] = {"holds": [], "fails": []}
    for condition, checks in matrix.items():
        out["holds" if checks[key].holds else "fails"].append(condition)
    return out


def claim_verdict_markdown(matrix: Mapping[str, Mapping[str, ClaimCheck]], key: str) -> str:
    """One sentence: where a claim holds and where it fails, from :func:`claim_verdicts`.

    The sentence a page shows for a verdict is this function's, never typed: "holds
    under every condition", "holds under no condition", or "holds under a, b; fails
    under c, d" (conditions in *italics*).

    Parameters
    ----------
    matrix : mapping
        ``{condition: {claim key: ClaimCheck}}`` (:func:`claim_matrix`).
    key : str
        A claim of :func:`evaluate_claims`.
    """
    v = claim_verdicts(matrix, key)

    def names(conditions):
        return ", ".join(f"*{c}*" for c in conditions)

    if not v["fails"]:
        return f"holds under every condition ({len(v['holds'])})"
    if not v["holds"]:
        return f"holds under no condition (fails under all {len(v['fails'])})"
    return f"holds under {names(v['holds'])}; fails under {names(v['fails'])}"


CHATTER_WINDOWS: tuple[tuple[float, float] | None, ...] = ((0.0, 0.1), (0.0, 0.5), None)


def shifted_start(scenario: Scenario, shift: float) -> Scenario:
    """``scenario`` with every follower's initial position ``shift`` m further along x.

    The perturbation of :func:`chatter_sensitivity`: the leader, every gain, desired
    separation and bearing stay as they are.

    Parameters
    ----------
    scenario : Scenario
        The scenario to move.
    shift : float
        How far (m) every follower starts further along x; finite.

    Returns
    -------
    Scenario
        A new scenario (``scenario`` is not changed).

    Examples
    --------
    >>> import formation_lib as fl
    >>> s = fl.load_scenario("analysis-fixed")
    >>> shifted_start(s, 0.5).followers[0].pose[0] - s.followers[0].pose[0]
    0.5
    """
    if not (isinstance(shift, (int, float)) and not isinstance(shift, bool)
            and math.isfinite(shift)):
        raise ParameterError(f"shift must be a finite number of metres, got {shift!r}")
    data = scenario.to_dict()
    for f in data["followers"]:
        f["pose"] = [f["pose"][0] + shift, *f["pose"][1:]]
    return scenario_from_dict(data, source=scenario.source)


def chatter_sensitivity(runs: Mapping[str, AnalysisRun | SimulationResult], *,
                        shift: float = 1e-9,
                        shifted: Mapping[str, AnalysisRun | SimulationResult] | None = None,
                        windows: Sequence[tuple[float, float] | None] = CHATTER_WINDOWS,
                        ) -> ClaimCheck:
    """Whether the burst counts of :func:`chattering_markdown` belong to the controllers.

    A count that moves when the start moves by a nanometre is set by this run's rounding
    (a sampled loop near a limit cycle, an increment at the counting threshold), not by the
    controller: another CPU or libm may print another count. The claim "every count and
    every verdict is unchanged when every follower starts ``shift`` m further along x"
    holds when nothing moves.

    Parameters
    ----------
    runs : mapping
        ``{label: run}`` as given to :func:`chattering_markdown`.
    shift : float, optional
        How far (m) every follower's initial position is moved along x, default 1e-9 m;
        finite and > 0.
    shifted : mapping, optional
        The moved runs, ``{label: run}`` with the labels of ``runs``; simulated from each
        run's scenario with its followers moved by ``shift`` when omitted.
    windows : sequence of (float, float) or None, optional
        Windows (s) as in :func:`chattering_markdown` (``None``: the whole run).

    Returns
    -------
    ClaimCheck
        ``evidence``: ``entries`` (one dict per label, controller and window that both
        runs completed: ``label``, ``controller``, ``window``, ``burst``,
        ``shifted_burst``, ``chatters``, ``shifted_chatters``), ``moved`` (the entries
        whose count differs), ``flipped`` (those whose verdict differs), ``shift`` (m),
        ``labels`` and ``windows`` (what was compared, for :func:`chattering_markdown`).
    """
    if not (isinstance(shift, (int, float)) and not isinstance(shift, bool)
            and math.isfinite(shift) and shift > 0):
        raise ParameterError(f"shift must be a finite number of metres > 0, got {shift!r}")
    if shifted is not None and set(shifted) != set(runs):
        raise ParameterError(f"shifted must have the labels of runs {sorted(runs)}, got "
                             f"{sorted(shifted)}")
    entries = []
    for label, run in runs.items():
        run = _as_run(run, "analysis-fixed")
        other = _as_run(shifted[label], "analysis-fixed") if shifted is not None else \
            run_scenario(shifted_start(run.scenario, float(shift)))
        for w in windows:
            ev = claim_chatter(run, controllers=CONTROLLERS, window=w).evidence
            ev2 = claim_chatter(other, controllers=CONTROLLERS, window=w).evidence
            for name in CONTROLLERS:
                a, b = ev[name], ev2[name]
                if a is None or b is None:
                    continue
                entries.append({"label": label, "controller": name, "window": w,
                                "burst": a["burst"], "shifted_burst": b["burst"],
                                "chatters": a["chatters"], "shifted_chatters": b["chatters"]})
    moved = [e for e in entries if e["burst"] != e["shifted_burst"]]
    flipped = [e for e in entries if e["chatters"] != e["shifted_chatters"]]
    return ClaimCheck(f"every burst count and chattering verdict is unchanged when every "
                      f"follower starts {shift:g} m further along x", not moved and not flipped,
                      {"entries": entries, "moved": moved, "flipped": flipped,
                       "shift": float(shift), "labels": list(runs),
                       "windows": list(windows)})


def chattering_markdown(runs: Mapping[str, AnalysisRun | SimulationResult],
                        windows: Sequence[tuple[float, float] | None] = CHATTER_WINDOWS,
                        sensitivity: ClaimCheck | None = None) -> str:
    """Chattering of each follower's omega in each window, for several runs.

    A Markdown table: one row per run, one column per (controller, window; ``None`` is the
    whole run). Each entry is the longest burst of fast slope reversals
    (:func:`formation_lib.metrics.chatters`); bold: the follower chatters; "div.": it
    diverged. With ``sensitivity``, an entry whose count a shifted start moves shows what
    both runs agree on, marked "†": "≥ n" (both chatter, ``n`` the reversals that make
    chattering), "< n" (neither does), or "varies" (the verdict itself moved).

    Parameters
    ----------
    runs : mapping
        ``{label: run}`` (AnalysisRun or SimulationResult), one row each.
    windows : sequence of (float, float) or None
        Windows (s), one column per controller and window; ``None``: the whole run.
    sensitivity : ClaimCheck, optional
        :func:`chatter_sensitivity` of the same ``runs`` and ``windows``.
    """
    def span(w):
        return "run" if w is None else f"{w[0]:g}-{w[1]:g} s"

    n = metrics.CHATTER_MIN_REVERSALS
    # an entry the sensitivity did not compare would print unmarked, as if a nanometre kept it
    if sensitivity is not None:
        for what, ours in (("labels", list(runs)), ("windows", list(windows))):
            theirs = sensitivity.evidence.get(what)
            if theirs != ours:
                raise ParameterError(
                    f"sensitivity must come from chatter_sensitivity of the same runs and "
                    f"windows: it compared the {what} {theirs}, the table has {ours}")
    moved = {} if sensitivity is None else {
        (e["label"], e["controller"], e["window"]): e for e in sensitivity.evidence["moved"]}
    head = [f"{name} {span(w)}" for name in CONTROLLERS for w in windows]
    lines = ["| Run | " + " | ".join(head) + " |", "|---|" + "---:|" * len(head)]
    for label, run in runs.items():
        run = _as_run(run, "analysis-fixed")
        evs = [claim_chatter(run, controllers=CONTROLLERS, window=w).evidence for w in windows]
        cells = []
        for name in CONTROLLERS:
            for w, ev in zip(windows, evs, strict=True):
                e = ev[name]
                m = moved.get((label, name, w))
                if e is None:
                    cells.append("div.")
                elif m is not None:
                    cells.append(f"**≥ {n}**†" if m["chatters"] and m["shifted_chatters"] else
                                 f"< {n}†" if not (m["chatters"] or m["shifted_chatters"]) else
                                 "varies†")
                else:
                    cells.append(f"**{e['burst']}**" if e["chatters"] else str(e["burst"]))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
