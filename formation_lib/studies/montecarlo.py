"""Monte Carlo runs of a formation and the metrics of a fair comparison.

The thesis ranks its controllers by error indices alone. A fair comparison
also asks what each controller costs: how hard it drives the motors, how
much it chatters, how much energy it spends, and how close it lets a robot
come to another. This module draws many perturbed copies of a scenario
(seeded, deterministic), runs them with :func:`~formation_lib.simulate_batch`
and returns one array of every metric per follower, one entry per run.

What may vary from run to run (:class:`Uncertainty`; all off by default):
initial poses, the controller's model of ``c`` (mismatch), constant and
sinusoidal velocity disturbances, and seeded measurement noise (which needs
sampled-data control). Every follower of a run gets the *same* draw, so the
three "ghost" followers of the thesis' analysis scenarios face identical
conditions; by default each follower is simulated on its own (one batch per
follower) so that one controller stopping a run does not stop the others.

The per-run metrics (:func:`result_metrics`), for every follower:

* ``ISE_sigma``, ``IAE_sigma``, ``ITAE_sigma`` (m^2 s, m s, m s^2): indices of the
  separation error; ``ISE_phi``, ``IAE_phi``, ``ITAE_phi`` (rad^2 s, rad s,
  rad s^2): of the bearing error;
* ``ITAE_position`` (m s^2): ITAE of ``|P_f - P_d|``, front point to slot;
* ``t_conv_sigma``, ``t_conv_phi`` (s): convergence times (NaN: never in the band);
* ``final_position`` (m): ``|P_f - P_d|`` at the end of the run;
* ``peak_v`` (m/s), ``peak_omega`` (rad/s): peak ``|v|`` and ``|omega|``;
* ``int_v2`` (m^2/s), ``int_omega2`` (rad^2/s): integrals of ``v^2`` and ``omega^2``;
* ``tv_omega`` (rad/s): total variation of ``omega`` (chattering); ``reversals``:
  sign changes of its increments;
* ``energy`` (m^2/s): integral of ``v^2 + (b omega)^2``, ``b`` the half track;
* ``wheel_variation`` (m/s): total variation of the wheel rim speeds, halved;
* ``min_leader_distance`` (m): closest approach of the front point to the
  leader's front point;
* ``min_distance`` (m): closest approach to any other robot (the kernel's
  ``min_distance``).

The energy proxy: a differential drive with wheel radius ``r`` and half track
``b`` has wheel speeds ``omega_{R,L} = (v +- b omega) / r``, so
``omega_R^2 + omega_L^2 = 2 (v^2 + b^2 omega^2) / r^2``: the energy metric is
``r^2 / 2`` times the integral of the squared wheel speeds, proportional to the
viscous (speed-squared) losses of the two motors. It counts turning at its
true cost (``b omega`` is the wheel rim speed it needs), unlike ``int_omega2``.

The integrals use the recorded samples (trapezoidal rule); the total
variation of a zero-order-hold input is exact when the recording interval
divides the control period, otherwise it is a lower bound.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ParameterError, ScenarioError
from ..metrics import (
    DEFAULT_TOLERANCE,
    chattering,
    control_effort,
    convergence_time,
    performance_indices,
)
from ..scenario import LEADER_NAME, Scenario, load_scenario, scenario_from_dict

__all__ = ["Uncertainty", "MonteCarloResult", "ROBOT_LIMITS", "robot_profile",
           "sample_scenarios", "run_monte_carlo", "result_metrics", "batch_metrics",
           "energy", "wheel_variation", "single_follower", "METRIC_UNITS", "LOWER_IS_BETTER"]

#: Actuator limits of a small differential-drive robot used across chapter 5:
#: 1.5 m/s, 4 rad/s, 3 cm wheels on a 16 cm track turning at most 60 rad/s.
ROBOT_LIMITS: dict[str, float] = {"v_max": 1.5, "omega_max": 4.0, "wheel_radius": 0.03,
                                  "track": 0.16, "wheel_speed_max": 60.0}

#: Units of the per-run metrics.
METRIC_UNITS: dict[str, str] = {
    "ISE_sigma": "m^2 s", "IAE_sigma": "m s", "ITAE_sigma": "m s^2",
    "ISE_phi": "rad^2 s", "IAE_phi": "rad s", "ITAE_phi": "rad s^2",
    "ITAE_position": "m s^2", "t_conv_sigma": "s", "t_conv_phi": "s",
    "final_position": "m", "peak_v": "m/s", "peak_omega": "rad/s", "int_v2": "m^2/s",
    "int_omega2": "rad^2/s", "tv_omega": "rad/s", "reversals": "1", "energy": "m^2/s",
    "wheel_variation": "m/s", "min_leader_distance": "m", "min_distance": "m",
}

#: Metrics where a larger value is better (all others: smaller is better).
LOWER_IS_BETTER: dict[str, bool] = {k: k not in ("min_leader_distance", "min_distance")
                                    for k in METRIC_UNITS}


def robot_profile(rate: float | None = 50.0, delay: float = 0.0,
                  limits: Mapping[str, float] | None = None) -> dict:
    """Top-level scenario tables of a "real" robot: :data:`ROBOT_LIMITS` and sampling.

    Parameters
    ----------
    rate : float or None
        Control rate (Hz); ``None``: continuous-time control.
    delay : float
        Input delay (s), a whole number of control periods.
    limits : mapping, optional
        Limits replacing :data:`ROBOT_LIMITS`.
    """
    out: dict[str, Any] = {"limits": dict(ROBOT_LIMITS if limits is None else limits)}
    if rate is not None:
        out["sampling"] = {"rate": float(rate), "delay": float(delay)}
    elif delay:
        raise ParameterError("delay needs a sampling rate (rate = None is continuous)")
    return out


def wheel_variation(u, half_track: float) -> float:
    """``sum_k max(|dv_k|, b |domega_k|)`` (m/s): ``r/2`` times the total variation of
    the two wheel speeds.

    With ``omega_{R,L} = (v +- b omega) / r``, ``|dw_R| + |dw_L| = 2 max(|dv|, b |domega|) / r``
    for every increment, so this is how much the wheels had to accelerate and
    brake in total, in rim speed (chattering and abrupt transients cost here).

    Parameters
    ----------
    u : array_like, shape (N, 2)
        Inputs ``(v, omega)`` in m/s, rad/s.
    half_track : float
        ``b``, half the wheel track (m), > 0.
    """
    u = np.asarray(u, dtype=float)
    if not half_track >= 0:
        raise ParameterError(f"half_track must be >= 0 m, got {half_track!r}")
    if len(u) < 2:
        return 0.0
    d = np.diff(u, axis=0)
    return float(np.sum(np.maximum(np.abs(d[:, 0]), half_track * np.abs(d[:, 1]))))


def energy(t, u, half_track: float) -> float:
    """``int (v^2 + (b omega)^2) dt`` (m^2/s) of inputs ``u`` (N, 2), ``b = half_track`` (m).

    Parameters
    ----------
    t : array_like, shape (N,)
        Times (s).
    u : array_like, shape (N, 2)
        Inputs ``(v, omega)`` in m/s, rad/s.
    half_track : float
        ``b``, half the wheel track (m), > 0.
    """
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    if not half_track >= 0:
        raise ParameterError(f"half_track must be >= 0 m, got {half_track!r}")
    y = u[:, 0] ** 2 + (half_track * u[:, 1]) ** 2
    return float(np.trapezoid(y, t)) if len(t) > 1 else 0.0


@dataclass(frozen=True)
class Uncertainty:
    """What varies between Monte Carlo runs (uniform draws, one per run).

    Attributes
    ----------
    position_spread : float
        Initial ``x`` and ``y`` of every follower move by ``U(-s, s)`` each (m).
    heading_spread : float
        Initial heading moves by ``U(-s, s)`` (rad).
    c_model_spread : float
        ``c_model = c (1 + U(-s, s))`` (relative, < 1).
    v_bias_spread, omega_bias_spread : float
        Constant disturbance ``U(-s, s)`` on ``v`` (m/s) and ``omega`` (rad/s).
    v_amplitude, omega_amplitude : float
        Amplitude ``U(0, a)`` of a sinusoidal disturbance (m/s, rad/s).
    frequency : (float, float)
        Its frequency, ``U(f_lo, f_hi)`` (Hz).
    noise_position_std, noise_heading_std : float
        Measurement noise (m, rad), a new seed per run; needs sampling.
    """

    position_spread: float = 0.0
    heading_spread: float = 0.0
    c_model_spread: float = 0.0
    v_bias_spread: float = 0.0
    omega_bias_spread: float = 0.0
    v_amplitude: float = 0.0
    omega_amplitude: float = 0.0
    frequency: tuple[float, float] = (0.0, 0.0)
    noise_position_std: float = 0.0
    noise_heading_std: float = 0.0

    def __post_init__(self):
        for key in ("position_spread", "heading_spread", "c_model_spread", "v_bias_spread",
                    "omega_bias_spread", "v_amplitude", "omega_amplitude",
                    "noise_position_std", "noise_heading_std"):
            x = getattr(self, key)
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) \
                    or x < 0:
                raise ParameterError(f"Uncertainty.{key} must be a finite number >= 0, "
                                     f"got {x!r}")
        if self.c_model_spread >= 1.0:
            raise ParameterError(f"Uncertainty.c_model_spread must be < 1 (c_model > 0), got "
                                 f"{self.c_model_spread!r}")
        lo, hi = self.frequency
        if not (0 <= lo <= hi and math.isfinite(hi)):
            raise ParameterError(f"Uncertainty.frequency must be (lo, hi) with 0 <= lo <= hi "
                                 f"Hz, got {self.frequency!r}")

    @property
    def needs_sampling(self) -> bool:
        """Measurement noise needs sampled-data control."""
        return self.noise_position_std > 0 or self.noise_heading_std > 0


def single_follower(scenario: Scenario | str | Mapping, follower: str) -> Scenario:
    """The scenario with only ``follower`` (who must follow the root leader).

    Parameters
    ----------
    scenario : Scenario, str or dict
        The scenario (or a built-in name or dictionary).
    follower : str
        The follower kept; it must follow the root leader.
    """
    sc = load_scenario(scenario)
    f = sc.follower(follower)
    if f.leader != LEADER_NAME:
        raise ScenarioError(f"follower {follower!r} follows {f.leader!r}, not the root leader: "
                            "it cannot be simulated alone")
    d = sc.to_dict()
    d["followers"] = [x for x in d["followers"] if x["name"] == follower]
    d["name"] = f"{sc.name}-{follower}"
    return scenario_from_dict(d)


def _draws(n_runs: int, seed: int) -> dict[str, np.ndarray]:
    """Raw uniform draws in a fixed order (common random numbers for every feature)."""
    rng = np.random.default_rng(seed)
    return {"pos": rng.uniform(-1.0, 1.0, (n_runs, 2)), "head": rng.uniform(-1.0, 1.0, n_runs),
            "c": rng.uniform(-1.0, 1.0, n_runs), "vb": rng.uniform(-1.0, 1.0, n_runs),
            "wb": rng.uniform(-1.0, 1.0, n_runs), "va": rng.uniform(0.0, 1.0, n_runs),
            "wa": rng.uniform(0.0, 1.0, n_runs), "f": rng.uniform(0.0, 1.0, n_runs),
            "noise_seed": rng.integers(0, 2**31 - 1, n_runs)}


def sample_scenarios(base: Scenario | str | Mapping, uncertainty: Uncertainty, n_runs: int,
                     seed: int = 0, extra: Mapping[str, Any] | None = None
                     ) -> tuple[list[Scenario], dict[str, np.ndarray]]:
    """``n_runs`` perturbed copies of ``base`` and the parameters drawn for each.

    Parameters
    ----------
    base : Scenario, name or dict
    uncertainty : Uncertainty
    n_runs : int
        Number of runs (1 to 100000).
    seed : int
        Seed of every draw (same seed, same scenarios).
    extra : mapping, optional
        Top-level tables added to every copy (e.g. :func:`robot_profile`).

    Returns
    -------
    scenarios : list of Scenario
    draws : dict of ndarray, shape (n_runs,) or (n_runs, 2)
        ``dx, dy`` (m), ``dtheta`` (rad), ``c_model`` (m, of the first follower),
        ``v_bias``, ``omega_bias``, ``v_amplitude``, ``omega_amplitude``,
        ``frequency``, ``noise_seed``.
    """
    if isinstance(n_runs, bool) or not isinstance(n_runs, (int, np.integer)) \
            or not 1 <= n_runs <= 100_000:
        raise ParameterError(f"n_runs must be an integer in [1, 100000], got {n_runs!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed must be an integer >= 0, got {seed!r}")
    sc = load_scenario(base)
    data = sc.to_dict()
    if extra:
        data.update({k: v for k, v in dict(extra).items()})
    if uncertainty.needs_sampling and "sampling" not in data:
        raise ScenarioError("measurement noise needs sampled-data control: give the base "
                            "scenario (or extra) a [sampling] rate")
    u = uncertainty
    raw = _draws(int(n_runs), int(seed))
    dx = u.position_spread * raw["pos"][:, 0]
    dy = u.position_spread * raw["pos"][:, 1]
    dth = u.heading_spread * raw["head"]
    c_rel = u.c_model_spread * raw["c"]
    vb = u.v_bias_spread * raw["vb"]
    wb = u.omega_bias_spread * raw["wb"]
    va = u.v_amplitude * raw["va"]
    wa = u.omega_amplitude * raw["wa"]
    f_lo, f_hi = u.frequency
    freq = f_lo + (f_hi - f_lo) * raw["f"]
    disturbed = any(x > 0 for x in (u.v_bias_spread, u.omega_bias_spread, u.v_amplitude,
                                    u.omega_amplitude))
    out = []
    for b in range(int(n_runs)):
        d = {k: v for k, v in data.items() if k != "followers"}
        d["name"] = f"{sc.name}-mc{b}"
        fol = []
        for f in data["followers"]:
            g = dict(f)
            x, y, th = g["pose"]
            g["pose"] = [x + float(dx[b]), y + float(dy[b]), th + float(dth[b])]
            if u.c_model_spread > 0:
                c_true = g.get("c", data["c"])
                g["c_model"] = float(c_true * (1.0 + c_rel[b]))
            if disturbed:
                g["disturbance"] = {"v_bias": float(vb[b]), "v_amplitude": float(va[b]),
                                    "omega_bias": float(wb[b]),
                                    "omega_amplitude": float(wa[b]),
                                    "frequency": float(freq[b])}
            fol.append(g)
        d["followers"] = fol
        if uncertainty.needs_sampling:
            d["noise"] = {"position_std": u.noise_position_std,
                          "heading_std": u.noise_heading_std,
                          "seed": int(raw["noise_seed"][b])}
        out.append(scenario_from_dict(d))
    c0 = data["followers"][0].get("c", data["c"]) if data["followers"] else data["c"]
    draws = {"dx": dx, "dy": dy, "dtheta": dth, "c_model": c0 * (1.0 + c_rel), "v_bias": vb,
             "omega_bias": wb, "v_amplitude": va, "omega_amplitude": wa, "frequency": freq,
             "noise_seed": raw["noise_seed"]}
    return out, draws


def result_metrics(result, half_track: float = 0.5 * ROBOT_LIMITS["track"],
                   tol: float = DEFAULT_TOLERANCE, mode: str = "desired",
                   chatter_from: float = 0.0) -> dict[str, dict[str, float]]:
    """Every metric of every follower of one run (see the module docstring).

    Parameters
    ----------
    result : SimulationResult
    half_track : float
        ``b`` of the energy metric (m); default half of :data:`ROBOT_LIMITS`' track.
    tol : float
        Relative band (dimensionless) of the convergence times, as in
        :func:`formation_lib.metrics.convergence_time`.
    mode : {"desired", "initial", "absolute"}
        What ``tol`` is relative to.
    chatter_from : float
        Total variation and reversals count from this time on (s).
    """
    out = {}
    form = result.formation
    t = result.t
    for j, name in enumerate(result.followers):
        i = j + 1
        m: dict[str, float] = {}
        for key, e, desired in (("sigma", result.e_sigma[:, j], form.sigma_d[i]),
                                ("phi", result.e_phi[:, j], form.phi_d[i])):
            idx = performance_indices(t, e)
            m[f"ISE_{key}"] = idx.ISE
            m[f"IAE_{key}"] = idx.IAE
            m[f"ITAE_{key}"] = idx.ITAE
            tc = convergence_time(t, e, tol, mode, desired)
            m[f"t_conv_{key}"] = math.nan if tc is None else tc
        pos = np.linalg.norm(result[name].front_point - result[name].desired_point, axis=1)
        m["ITAE_position"] = performance_indices(t, pos).ITAE
        m["final_position"] = float(pos[-1])
        u = result.inputs[:, i]
        m.update(control_effort(t, u))
        ch = chattering(t, u[:, 1], t_start=chatter_from)
        m["tv_omega"] = ch["total_variation"]
        m["reversals"] = float(ch["reversals"])
        m["energy"] = energy(t, u, half_track)
        m["wheel_variation"] = wheel_variation(u, half_track)
        lead = result[name].leader
        gap = np.linalg.norm(result[name].front_point - result[lead].front_point, axis=1)
        m["min_leader_distance"] = float(gap.min())
        md = result.min_distance
        m["min_distance"] = float(np.min(md[:, j])) if md is not None else math.nan
        out[name] = m
    return out


def batch_metrics(batch, **kwargs: Any) -> dict[str, dict[str, np.ndarray]]:
    """:func:`result_metrics` of every run of a :class:`~formation_lib.BatchResult`.

    Returns ``{follower: {metric: ndarray (B,)}}``; stopped runs give NaN.

    Parameters
    ----------
    batch : BatchResult
        A batch (:func:`formation_lib.simulate_batch`).
    **kwargs
        Passed to :func:`result_metrics` (``half_track`` in m, ``tol``, ``mode``,
        ``chatter_from`` in s).
    """
    B = len(batch.scenarios)
    out: dict[str, dict[str, np.ndarray]] = {n: {k: np.full(B, np.nan) for k in METRIC_UNITS}
                                             for n in batch.followers}
    for b in range(B):
        if not batch.ok[b]:
            continue
        for name, m in result_metrics(batch.result(b), **kwargs).items():
            for k, v in m.items():
                out[name][k][b] = v
    return out


@dataclass(frozen=True)
class MonteCarloResult:
    """Metrics of ``n_runs`` perturbed runs, per follower.

    Attributes
    ----------
    followers : tuple of str
    metrics : dict
        ``{follower: {metric: ndarray (n_runs,)}}``, NaN where the run stopped.
    ok : dict
        ``{follower: bool ndarray (n_runs,)}``: the run completed.
    messages : dict
        ``{follower: tuple of str}``: why a run stopped ("" if it did not).
    draws : dict
        The drawn parameters (see :func:`sample_scenarios`).
    seed, n_runs : int
    """

    followers: tuple[str, ...]
    metrics: dict[str, dict[str, np.ndarray]]
    ok: dict[str, np.ndarray]
    messages: dict[str, tuple[str, ...]]
    draws: dict[str, np.ndarray]
    seed: int
    n_runs: int
    scenarios: tuple[Scenario, ...] = field(repr=False, default=())

    def values(self, metric: str) -> dict[str, np.ndarray]:
        """``{follower: ndarray}`` of one metric."""
        if metric not in METRIC_UNITS:
            raise ParameterError(f"metric must be one of {', '.join(METRIC_UNITS)}, got "
                                 f"{metric!r}")
        return {n: self.metrics[n][metric] for n in self.followers}

    def failures(self) -> dict[str, int]:
        """Number of stopped runs per follower."""
        return {n: int(np.count_nonzero(~self.ok[n])) for n in self.followers}

    def summary(self, metrics: Sequence[str], stat: str = "median"
                ) -> dict[str, dict[str, float]]:
        """``{follower: {metric: statistic over completed runs}}``.

        ``stat``: ``"median"``, ``"mean"``, ``"p90"`` (90th percentile) or ``"max"``.

        Parameters
        ----------
        metrics : sequence of str
            Metric names (:data:`METRIC_UNITS`).
        stat : {"median", "mean", "p90", "max"}
            The statistic over the completed runs.
        """
        funcs = {"median": np.median, "mean": np.mean, "max": np.max,
                 "p90": lambda a: np.percentile(a, 90)}
        if stat not in funcs:
            raise ParameterError(f"stat must be one of {', '.join(funcs)}, got {stat!r}")
        out: dict[str, dict[str, float]] = {}
        for n in self.followers:
            out[n] = {}
            for k in metrics:
                a = self.values(k)[n]
                a = a[np.isfinite(a)]
                out[n][k] = float(funcs[stat](a)) if len(a) else math.nan
        return out

    def ranking(self, metrics: Sequence[str], stat: str = "median"
                ) -> dict[str, dict[str, int]]:
        """``{metric: {follower: rank}}``, 1 the best (ties share the better rank).

        NaN statistics (every run stopped) rank last.

        Parameters
        ----------
        metrics : sequence of str
            Metric names (:data:`METRIC_UNITS`).
        stat : {"median", "mean", "p90", "max"}
            The statistic ranked.
        """
        summ = self.summary(metrics, stat)
        out: dict[str, dict[str, int]] = {}
        for k in metrics:
            sign = 1.0 if LOWER_IS_BETTER[k] else -1.0
            vals = {n: sign * summ[n][k] if math.isfinite(summ[n][k]) else math.inf
                    for n in self.followers}
            out[k] = {n: 1 + sum(1 for m in self.followers if vals[m] < vals[n])
                      for n in self.followers}
        return out


def run_monte_carlo(base: Scenario | str | Mapping, uncertainty: Uncertainty, n_runs: int,
                    seed: int = 0, extra: Mapping[str, Any] | None = None,
                    separate: bool = True, record_every: int = 10, executor=None,
                    **metric_kwargs: Any) -> MonteCarloResult:
    """Draw, simulate and measure ``n_runs`` perturbed copies of ``base``.

    Parameters
    ----------
    base, uncertainty, n_runs, seed, extra
        See :func:`sample_scenarios`.
    separate : bool
        Simulate each follower on its own (every follower must follow the root
        leader), so a stopped run stops only that follower; otherwise the whole
        formation runs together.
    record_every : int
        Record every n-th integration step (the metrics use the recorded samples).
    executor : concurrent.futures.Executor, optional
        Where the batches run (see :func:`formation_lib.simulate_batch`): default in
        this process; a process pool or a Dask/Ray executor for large studies. The
        numbers do not depend on it (the draws are made here, from ``seed``).
    **metric_kwargs
        Passed to :func:`result_metrics` (``half_track``, ``tol``, ``mode``,
        ``chatter_from``).

    Returns
    -------
    MonteCarloResult
        Deterministic: the same arguments give the same numbers.
    """
    from ..simulator import simulate_batch

    scenarios, draws = sample_scenarios(base, uncertainty, n_runs, seed, extra)
    names = tuple(f.name for f in scenarios[0].followers)
    metrics: dict[str, dict[str, np.ndarray]] = {}
    ok: dict[str, np.ndarray] = {}
    messages: dict[str, tuple[str, ...]] = {}
    if separate:
        for name in names:
            batch = simulate_batch([single_follower(s, name) for s in scenarios],
                                   record_every=record_every, executor=executor)
            metrics[name] = batch_metrics(batch, **metric_kwargs)[name]
            ok[name] = batch.ok.copy()
            messages[name] = batch.messages
    else:
        batch = simulate_batch(scenarios, record_every=record_every, executor=executor)
        metrics = batch_metrics(batch, **metric_kwargs)
        for name in names:
            ok[name] = batch.ok.copy()
            messages[name] = batch.messages
    return MonteCarloResult(names, metrics, ok, messages, draws, int(seed), int(n_runs),
                            tuple(scenarios))
