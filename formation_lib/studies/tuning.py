"""Gain tuning: ITAE against control effort, under the robot's limits.

The thesis tuned its gains by hand ("many tests were done so the optimal
constants for each controller to be smoother were found"). Here each
controller's gains are optimised by :func:`scipy.optimize.differential_evolution`
for the cost

.. math:: J = \\mathrm{ITAE}_{pos} + w \\, E,

where :math:`\\mathrm{ITAE}_{pos} = \\int t\\,|P_f - P_d|\\,dt` (m s^2) is the ITAE of
the distance of the follower's front point from its desired point (one number
for both separation and bearing) and :math:`E = \\int (v^2 + (b\\omega)^2) dt`
(m^2/s) the energy proxy of :func:`formation_lib.studies.montecarlo.energy`, or the
wheel variation (m/s) of :func:`~formation_lib.studies.montecarlo.wheel_variation`.
``J`` is in m s^2, so ``w`` carries the unit that makes ``w E`` one: s^3/m for the
energy, s^3 for the wheel variation (:func:`effort_weight_unit`). Sweeping the weight
``w`` traces a Pareto front of error against effort.

The ISM's switching gain ``k`` is searched freely; :func:`ism_guarantee` says whether a
result keeps the conditions of chapter 3's argument (``k > v_max`` in advance, ``k >
|(L u_l)_j|`` per channel at the formation) and what the in-layer loop is (PI), and
:func:`layer_occupancy` measures when a run's surface leaves its layer.

Evaluation is population based: differential evolution runs with
``vectorized=True`` and every generation is one call of
:func:`~formation_lib.simulate_batch` (parallel threads), seeded, so a run of
the optimiser is deterministic. Gains are searched on a log10 scale within
the bounds of a :class:`GainSpace`. A run that stops (diverges, collides with
its leader) costs :data:`FAIL_COST`.

Budgets are small on purpose (a few hundred simulations per optimisation) so
that the book's notebook runs in seconds; the optimum found is the best of
what was evaluated, not a certified global minimum.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..controllers import Controller
from ..errors import ParameterError
from ..metrics import performance_indices
from ..scenario import Scenario, load_scenario
from .montecarlo import ROBOT_LIMITS, energy, single_follower, wheel_variation

__all__ = ["GainSpace", "GAIN_SPACES", "THESIS_GAINS", "TuningProblem", "Evaluation",
           "TuningResult", "ParetoSweep", "optimise", "pareto_mask", "pareto_sweep",
           "FAIL_COST", "effort_weight_unit", "ISMGuarantee", "ism_guarantee",
           "LayerOccupancy", "layer_occupancy"]

#: Cost of a run that stopped (diverged or collided).
FAIL_COST = 1.0e6


@dataclass(frozen=True)
class GainSpace:
    """Which gains of a controller the optimiser may change, and their bounds.

    Attributes
    ----------
    names : tuple of str
        Controller fields (e.g. ``("kp", "ki", "kd")``).
    bounds : tuple of (low, high)
        Bounds of each gain (> 0, searched on a log10 scale).
    """

    names: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]

    def __post_init__(self):
        if len(self.names) != len(self.bounds) or not self.names:
            raise ParameterError("GainSpace needs one (low, high) bound per gain name")
        for n, (lo, hi) in zip(self.names, self.bounds):
            if not (0 < lo < hi and math.isfinite(hi)):
                raise ParameterError(f"bounds of {n!r} must satisfy 0 < low < high, "
                                     f"got {(lo, hi)!r}")

    @property
    def log_bounds(self) -> list[tuple[float, float]]:
        return [(math.log10(lo), math.log10(hi)) for lo, hi in self.bounds]

    def gains(self, x) -> dict[str, float]:
        """``{name: 10 ** x_i}`` for a point ``x`` of the log10 search space."""
        return {n: float(10.0 ** v) for n, v in zip(self.names, np.asarray(x, dtype=float))}


#: Default search spaces, by controller kind (the ``kind`` of a scenario file).
GAIN_SPACES: dict[str, GainSpace] = {
    "ism": GainSpace(("lam", "k", "epsilon"), ((0.1, 20.0), (0.3, 30.0), (0.002, 1.0))),
    "pid": GainSpace(("kp", "ki", "kd"), ((0.1, 30.0), (0.01, 30.0), (0.001, 2.0))),
    "backstepping": GainSpace(("k1", "k2", "k3"), ((0.1, 50.0), (0.1, 30.0), (0.05, 30.0))),
}

#: The thesis' hand-tuned gains of section 4.5 (epsilon: the book's 0.01).
THESIS_GAINS: dict[str, dict[str, float]] = {
    "ism": {"lam": 1.0, "k": 7.0, "epsilon": 0.01},
    "pid": {"kp": 2.0, "ki": 4.0, "kd": 0.2},
    "backstepping": {"k1": 10.0, "k2": 2.0, "k3": 1.0},
}


@dataclass(frozen=True)
class Evaluation:
    """Costs of a population of gain vectors (arrays of shape (S,)).

    ``itae`` (m s^2), ``effort`` (m^2/s), ``ok`` (completed), ``cost`` (``J``).
    """

    itae: np.ndarray
    effort: np.ndarray
    ok: np.ndarray
    cost: np.ndarray


@dataclass(frozen=True)
class TuningProblem:
    """Tune one follower of a scenario.

    Parameters
    ----------
    scenario : Scenario, name or dict
        The run that scores a gain vector. Only ``follower`` is kept.
    follower : str
        The follower to tune (it must follow the root leader).
    effort_weight : float
        ``w`` in ``J = ITAE + w E``, >= 0, in :func:`effort_weight_unit` (s^3 for the
        wheel variation, s^3/m for the energy), so that ``w E`` is in m s^2 like the ITAE.
    space : GainSpace, optional
        Default: :data:`GAIN_SPACES` of the follower's controller kind.
    half_track : float
        ``b`` of the effort metrics (m).
    effort : {"energy", "wheel_variation"}
        ``E``: the energy proxy (m^2/s) or the total variation of the wheel rim
        speeds (m/s) of :mod:`formation_lib.studies.montecarlo`.
    record_every : int
        Recording interval (steps) of the scoring runs.
    executor : concurrent.futures.Executor, optional
        Where the scoring batches run (see :func:`formation_lib.simulate_batch`):
        default in this process; a process pool or a Dask/Ray executor scales a
        tuning run out. The scores do not depend on it.
    """

    scenario: Any
    follower: str
    effort_weight: float = 0.0
    space: GainSpace | None = None
    half_track: float = 0.5 * ROBOT_LIMITS["track"]
    effort: str = "energy"
    record_every: int = 5
    executor: Any = field(default=None, repr=False, compare=False)
    _base: Scenario = field(init=False, repr=False)

    def __post_init__(self):
        base = single_follower(load_scenario(self.scenario), self.follower)
        object.__setattr__(self, "_base", base)
        kind = base.followers[0].controller.spec_kind
        if self.space is None:
            object.__setattr__(self, "space", GAIN_SPACES[kind])
        if self.effort not in ("energy", "wheel_variation"):
            raise ParameterError(f"effort must be 'energy' or 'wheel_variation', got "
                                 f"{self.effort!r}")
        w = self.effort_weight
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w) \
                or w < 0:
            raise ParameterError(f"effort_weight must be a finite number >= 0, got {w!r}")

    @property
    def base(self) -> Scenario:
        """The single-follower scoring scenario."""
        return self._base

    @property
    def kind(self) -> str:
        return self._base.followers[0].controller.spec_kind

    def controller(self, gains: Mapping[str, float]) -> Controller:
        """The follower's controller with ``gains`` changed."""
        return self._base.followers[0].controller.replace(**dict(gains))

    def scenario_for(self, gains: Mapping[str, float]) -> Scenario:
        """The scoring scenario with ``gains``."""
        return self._base.with_follower(self.follower, controller=self.controller(gains))

    def evaluate_gains(self, gain_list: Sequence[Mapping[str, float]],
                       effort_weight: float | None = None) -> Evaluation:
        """Score a list of gain dictionaries with one batch simulation.

        Parameters
        ----------
        gain_list : sequence of mapping
            Gain dictionaries (``{"kp": ..., ...}``, each gain in its unit: see
            :data:`GAIN_SPACES`).
        effort_weight : float, optional
            ``w`` in ``J = ITAE + w E`` (s), >= 0; default the problem's.
        """
        from ..simulator import simulate_batch

        w = self.effort_weight if effort_weight is None else float(effort_weight)
        scs = [self.scenario_for(g) for g in gain_list]
        batch = simulate_batch(scs, record_every=self.record_every, executor=self.executor)
        S = len(scs)
        itae = np.full(S, np.nan)
        eff = np.full(S, np.nan)
        for b in range(S):
            if not batch.ok[b]:
                continue
            r = batch.result(b)
            name = self.follower
            pos = np.linalg.norm(r[name].front_point - r[name].desired_point, axis=1)
            itae[b] = performance_indices(r.t, pos).ITAE
            if self.effort == "energy":
                eff[b] = energy(r.t, r.inputs[:, 1], self.half_track)
            else:
                eff[b] = wheel_variation(r.inputs[:, 1], self.half_track)
        ok = batch.ok.copy() & np.isfinite(itae) & np.isfinite(eff)
        cost = np.where(ok, itae + w * np.nan_to_num(eff), FAIL_COST)
        return Evaluation(itae, eff, ok, cost)

    def evaluate(self, X) -> Evaluation:
        """Score points ``X`` of the log10 search space, shape (S, n_gains)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return self.evaluate_gains([self.space.gains(x) for x in X])


@dataclass(frozen=True)
class TuningResult:
    """Outcome of :func:`optimise`.

    Attributes
    ----------
    gains : dict
        Best gains found.
    cost, itae, effort : float
        Their ``J``, ITAE (m s^2) and energy (m^2/s).
    nfev : int
        Simulations run.
    history_gains : ndarray, shape (nfev, n_gains)
        Every evaluated gain vector (linear scale) ...
    history_itae, history_effort, history_ok : ndarray, shape (nfev,)
        ... and its scores.
    effort_weight : float
    """

    gains: dict[str, float]
    cost: float
    itae: float
    effort: float
    nfev: int
    history_gains: np.ndarray
    history_itae: np.ndarray
    history_effort: np.ndarray
    history_ok: np.ndarray
    effort_weight: float


def optimise(problem: TuningProblem, maxiter: int = 12, popsize: int = 6, seed: int = 0,
             x0: Mapping[str, float] | None = None) -> TuningResult:
    """Minimise ``J`` by differential evolution (vectorised: one batch per generation).

    Parameters
    ----------
    problem : TuningProblem
    maxiter, popsize : int
        Generations and population multiplier of
        :func:`scipy.optimize.differential_evolution` (population ``popsize *
        n_gains``); about ``(maxiter + 1) popsize n_gains`` simulations.
    seed : int
        Seed of the optimiser (same seed, same result).
    x0 : dict, optional
        Gains to seed the population with (e.g. the thesis' gains).
    """
    from scipy.optimize import differential_evolution

    for name, v, lo in (("maxiter", maxiter, 1), ("popsize", popsize, 2)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ParameterError(f"{name} must be an integer >= {lo}, got {v!r}")
    space = problem.space
    hist_x: list[np.ndarray] = []
    hist_ev: list[Evaluation] = []

    def func(xt):
        X = np.asarray(xt, dtype=float).T          # (S, d)
        ev = problem.evaluate(X)
        hist_x.append(X.copy())
        hist_ev.append(ev)
        return ev.cost

    start = None
    if x0 is not None:
        start = np.array([math.log10(float(x0[n])) for n in space.names])
        lb = np.array([b[0] for b in space.log_bounds])
        ub = np.array([b[1] for b in space.log_bounds])
        start = np.clip(start, lb, ub)
    differential_evolution(func, space.log_bounds, maxiter=maxiter, popsize=popsize,
                           seed=seed, polish=False, vectorized=True, updating="deferred",
                           init="latinhypercube", tol=0.0,
                           x0=start)
    X = np.concatenate(hist_x)
    itae = np.concatenate([e.itae for e in hist_ev])
    eff = np.concatenate([e.effort for e in hist_ev])
    ok = np.concatenate([e.ok for e in hist_ev])
    cost = np.concatenate([e.cost for e in hist_ev])
    best = int(np.argmin(cost))
    return TuningResult(space.gains(X[best]), float(cost[best]), float(itae[best]),
                        float(eff[best]), len(X), 10.0 ** X, itae, eff, ok,
                        float(problem.effort_weight))


def pareto_mask(error, effort) -> np.ndarray:
    """Boolean mask of the points not dominated in (error, effort), both minimised.

    A point is dominated if another is no worse in both and better in one.
    Non-finite points are never on the front.

    Parameters
    ----------
    error, effort : array_like, shape (N,)
        The two objectives of each point, in their own units (each only compared with
        itself).
    """
    a = np.asarray(error, dtype=float)
    b = np.asarray(effort, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ParameterError("error and effort must be 1-D arrays of equal length")
    finite = np.isfinite(a) & np.isfinite(b)
    mask = np.zeros(len(a), dtype=bool)
    order = np.lexsort((b, a))                      # by error, then effort
    best_b = math.inf
    for k in order:
        if not finite[k]:
            continue
        if b[k] < best_b:
            mask[k] = True
            best_b = b[k]
    return mask


@dataclass(frozen=True)
class ParetoSweep:
    """Optima for several effort weights, and every evaluated point.

    ``optima[k]`` is the :class:`TuningResult` for ``weights[k]``; ``itae``,
    ``effort`` pool every evaluation of every optimisation and ``front`` marks
    the non-dominated ones.
    """

    weights: tuple[float, ...]
    optima: tuple[TuningResult, ...]
    gains: np.ndarray
    itae: np.ndarray
    effort: np.ndarray
    front: np.ndarray


def pareto_sweep(problem: TuningProblem, weights: Sequence[float], maxiter: int = 10,
                 popsize: int = 6, seed: int = 0,
                 x0: Mapping[str, float] | None = None) -> ParetoSweep:
    """Optimise for every weight in ``weights`` (same seed) and pool the evaluations.

    Parameters
    ----------
    problem : TuningProblem
        The problem; its ``effort_weight`` is replaced by each weight.
    weights : sequence of float
        Effort weights ``w`` (s), >= 0.
    maxiter : int
        Generations (a count) of each optimisation.
    popsize : int
        Population (a count, per gain) of each optimisation.
    seed : int
        Seed of every optimisation.
    x0 : mapping, optional
        A starting gain dictionary (each gain in its unit).
    """
    optima = []
    for w in weights:
        p = TuningProblem(problem.scenario, problem.follower, float(w), problem.space,
                          problem.half_track, problem.effort, problem.record_every)
        optima.append(optimise(p, maxiter=maxiter, popsize=popsize, seed=seed, x0=x0))
    gains = np.concatenate([o.history_gains for o in optima])
    itae = np.concatenate([np.where(o.history_ok, o.history_itae, np.nan) for o in optima])
    eff = np.concatenate([np.where(o.history_ok, o.history_effort, np.nan) for o in optima])
    return ParetoSweep(tuple(float(w) for w in weights), tuple(optima), gains, itae, eff,
                       pareto_mask(itae, eff))


def effort_weight_unit(effort: str) -> str:
    """Unit of ``w`` in ``J = ITAE + w E``: ITAE (m s^2) over the unit of ``E``."""
    units = {"wheel_variation": "s³", "energy": "s³/m"}
    if effort not in units:
        raise ParameterError(f"effort must be 'energy' or 'wheel_variation', got {effort!r}")
    return units[effort]


@dataclass(frozen=True)
class ISMGuarantee:
    """An ISM gain vector against the conditions of chapter 3's argument, on one scenario.

    Attributes
    ----------
    lam, k, epsilon : float
        The gains.
    v_max : float
        The leader's speed (m/s), the bound in advance of the separation channel's term.
    leader_term : tuple of float
        ``(L u_l)`` at the formation, (separation m/s, bearing rad/s), from the sympy
        terms of :func:`formation_lib.symbolic.ism.ism_gain_bounds`.
    advance_bound : bool
        ``k > v_max`` (chapter 3-2's bound in advance: ``|S_sigma|`` never leaves
        ``max(|e_sigma(0)|, epsilon)``).
    in_layer : tuple of bool
        Per channel, ``k > |(L u_l)_j|``: the in-layer equilibrium ``S = -epsilon L u_l
        / k`` lies inside the layer. Where it fails, ``S_j`` cannot rest in the layer even
        at the formation: it saturates and drifts at ``|(L u_l)_j| - k``.
    poles : tuple of float
        In the layer (the leader term frozen) ``S' = -(k/epsilon) S - L u_l``,
        ``I' = S - lambda I``: poles ``-lambda`` and ``-k/epsilon`` (1/s).
    integral_gain : float
        ``lambda k / epsilon`` (1/s^2): in the layer the loop on ``e`` is PI.
    integral_end : tuple of float
        ``lambda I`` at the in-layer equilibrium, ``-epsilon (L u_l)_j / k``: the
        integral cancels the leader term, so ``e -> 0``.
    proportional_offset : tuple of float
        The error a proportional law with the same in-layer gain ``lambda + k/epsilon``
        would keep: ``e = -(L u_l)_j / (lambda + k/epsilon)``.
    drift : tuple of float
        ``|(L u_l)_j| - k`` where ``in_layer`` fails (the rate at which a saturated
        ``|S_j|`` grows), else 0.
    region : ISMRegion
        Every condition of chapter 3-2's theorem from the scenario's start
        (:func:`formation_lib.thesis.ch3_claims.ism_region`): ``k > v_max``,
        ``sigma_min > 0``, the bearing channel's ``k > v_max/sigma_min + omega_max`` and
        the layer's ``k/epsilon > 2 g``.
    """

    lam: float
    k: float
    epsilon: float
    v_max: float
    leader_term: tuple[float, float]
    advance_bound: bool
    in_layer: tuple[bool, bool]
    poles: tuple[float, float]
    integral_gain: float
    integral_end: tuple[float, float]
    proportional_offset: tuple[float, float]
    drift: tuple[float, float]
    region: Any = None

    @property
    def guaranteed(self) -> bool:
        """Every condition: the theorem's (in advance, from the start) and at the formation."""
        theorem = self.region is None or self.region.inside
        return self.advance_bound and all(self.in_layer) and theorem

    @property
    def failed(self) -> tuple[str, ...]:
        """The names of the conditions that fail."""
        out = [] if self.advance_bound else ["k > v_max"]
        out += [f"k > |(L u_l)_{ch}|" for ch, ok in zip(("sigma", "phi"), self.in_layer)
                if not ok]
        if self.region is not None:
            out += [n for n in self.region.failed if n not in out]
        return tuple(out)


def ism_guarantee(gains: Mapping[str, float], scenario: Scenario | str | Mapping,
                  follower: str) -> ISMGuarantee:
    """Check ISM ``gains`` (``lam``, ``k``, ``epsilon``) against the guarantee's
    conditions on ``scenario``'s ``follower`` (a leader with constant inputs)."""
    import sympy as sp

    from ..motions import ConstantMotion
    from ..symbolic.ism import ism_gain_bounds

    sc = load_scenario(scenario)
    lam, k, eps = (float(gains[n]) for n in ("lam", "k", "epsilon"))
    for n, x in (("lam", lam), ("k", k), ("epsilon", eps)):
        if not (math.isfinite(x) and x > 0):
            raise ParameterError(f"gains[{n!r}] must be a finite number > 0, got {x!r}")
    motion = sc.leader.motion
    if not isinstance(motion, ConstantMotion):
        raise ParameterError(f"the leader's motion must be constant (v, omega), got "
                             f"{type(motion).__name__}")
    f = sc.follower(follower)
    b = ism_gain_bounds()
    sym = {str(x): x for x in b.separation_term.free_symbols | b.bearing_term.free_symbols}
    values = {"v_l": motion.v, "omega_l": motion.omega, "sigma": f.sigma_d, "phi": f.phi_d}
    subs = {sym[n]: v for n, v in values.items() if n in sym}
    term = (float(sp.N(b.separation_term.subs(subs))), float(sp.N(b.bearing_term.subs(subs))))
    in_layer = tuple(bool(k > abs(x)) for x in term)
    from ..thesis.ch3_claims import ism_region
    from ..thesis.forensics import initial_errors

    e0 = initial_errors(sc)[follower]["separation"]
    region = ism_region(k, eps, abs(motion.v), abs(motion.omega), f.sigma_d, e0)
    return ISMGuarantee(
        lam, k, eps, abs(motion.v), term, bool(k > abs(motion.v)), in_layer,
        (-lam, -k / eps), lam * k / eps, tuple(-eps * x / k for x in term),
        tuple(-x / (lam + k / eps) for x in term),
        tuple(0.0 if ok else abs(x) - k for ok, x in zip(in_layer, term)), region)


@dataclass(frozen=True)
class LayerOccupancy:
    """Where a run's sliding variables were, per channel (separation, bearing).

    ``outside``: fraction of the recorded samples with ``|S_j| > epsilon``;
    ``last_inside``: the last time (s) ``S_j`` was inside (``nan``: never);
    ``slope``: the least-squares rate of ``|S_j|`` over the run's second half (1/s times
    the unit of ``S_j``); ``final_error``: ``(e_sigma, e_phi)`` at the end.
    """

    outside: tuple[float, float]
    last_inside: tuple[float, float]
    slope: tuple[float, float]
    final_error: tuple[float, float]


def layer_occupancy(result, follower: str, epsilon: float) -> LayerOccupancy:
    """Measure an ISM run's surface against its layer ``epsilon``.

    Parameters
    ----------
    result : SimulationResult
        A run with an ISM follower.
    follower : str
        The ISM follower's name.
    epsilon : float
        Its boundary-layer width (m for the separation channel, rad for the bearing), > 0.
    """
    if not (math.isfinite(epsilon) and epsilon > 0):
        raise ParameterError(f"epsilon must be > 0, got {epsilon!r}")
    ints = result[follower].internals
    t = result.t
    j = result.followers.index(follower)
    half = t >= 0.5 * t[-1]
    out, last, slope = [], [], []
    for key in ("S_sigma", "S_phi"):
        s = np.asarray(ints[key], dtype=float)
        inside = np.abs(s) <= epsilon
        out.append(float(np.mean(~inside)))
        last.append(float(t[np.nonzero(inside)[0][-1]]) if inside.any() else math.nan)
        slope.append(float(np.polyfit(t[half], np.abs(s[half]), 1)[0]))
    return LayerOccupancy(tuple(out), tuple(last), tuple(slope),
                          (float(result.e_sigma[-1, j]), float(result.e_phi[-1, j])))
