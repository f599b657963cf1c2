"""Chapter 5's shared scenarios, small helpers, and the "Try it" panels of its pages.

Private: chapter 5's figure code, not library API; it may change with the book.

Scenarios (each returns a validated :class:`~formation_lib.Scenario`):

* :func:`line` -- the leader straight ahead at 1 m/s, one follower ``F`` 0.5 m to its left;
* :func:`alone` -- the 4.5.1 analysis run with one follower only;
* :func:`reversed_start` -- the thesis' line formation (4.2), followers in reverse order;
* :func:`formation` -- the 16-follower formations of section 5.5 through a left turn.

Helpers: :func:`run_or_partial` (a stopped run gives its valid part and the message),
:func:`position_error`, :func:`settle_time`, :func:`rank_order`, :func:`gains_text`.

Panels: ``explore_realism``, ``explore_comparison``, ``explore_safety``,
``explore_tuning`` and ``explore_scale`` are the functions the pages hand to
``ipywidgets.interact`` or to :func:`formation_lib.interactive.capture.panel` (the same controls,
output captured in the kernel, which avoids the notebook-run stall of issue 14). Each draws
a figure and prints one line; none raises for a setting a slider can reach (a refused
setting or a stopped run prints a message).

Examples
--------
>>> from formation_lib.studies import _explore_internal as ex
>>> sc = ex.line(ex.THESIS["BS"], duration=1.0)
>>> sc.followers[0].name, sc.followers[0].sigma_d
('F', 0.5)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..controllers import PID, Backstepping, Controller, IntegralSlidingMode
from ..errors import SimulationDiverged
from ..motions import PiecewiseMotion
from ..resolution import unstable_sampled_message
from ..scenario import Scenario, load_scenario, scenario_from_dict
from . import formations as fm
from . import montecarlo as mc
from . import tuning as tu
from .precomputed import CONTROLLER_KIND, UNCERTAINTY, scaled_uncertainty

__all__ = ["THESIS", "COLORS", "LABELS", "GREEK", "REVERSED", "LINE_SCENARIOS", "BUILDERS",
           "LIMITS", "TURN", "line", "alone", "reversed_start", "formation", "run_or_partial",
           "position_error", "settle_time", "settle_text", "rank_order", "gains_text",
           "applied_inputs", "metric_boxes", "explore_realism", "explore_comparison",
           "explore_safety", "explore_tuning", "explore_scale"]

#: The thesis' controllers with its section-4.5 gains (epsilon: the book's 0.01 m).
THESIS: dict[str, Controller] = {
    "ISM": IntegralSlidingMode(lam=1.0, k=7.0, epsilon=0.01),
    "PID": PID(kp=2.0, ki=4.0, kd=0.2),
    "BS": Backstepping(k1=10.0, k2=2.0, k3=1.0),
}
#: One colour per controller on every chapter-5 figure.
COLORS = {"ISM": "tab:blue", "PID": "tab:orange", "BS": "tab:green", "PD": "tab:red"}
#: Table labels of the metrics of :func:`formation_lib.studies.montecarlo.result_metrics`.
LABELS = {
    "ITAE_sigma": "ITAE separation (m s²)", "ITAE_phi": "ITAE bearing (rad s²)",
    "ITAE_position": "ITAE position (m s²)", "t_conv_sigma": "convergence, separation (s)",
    "peak_v": "peak \\|v\\| (m/s)", "peak_omega": "peak \\|ω\\| (rad/s)",
    "tv_omega": "total variation of ω (rad/s)", "energy": "energy (m²/s)",
    "wheel_variation": "wheel variation (m/s)", "min_leader_distance": "min distance to leader (m)",
}
#: How gain names print.
GREEK = {"lam": "λ", "k": "k", "epsilon": "ε", "kp": "k_p", "ki": "k_i", "kd": "k_d",
         "k1": "k_1", "k2": "k_2", "k3": "k_3"}
#: Section 5.3's start: the followers in the reverse order of their slots (x, y, theta).
REVERSED = ((-1.0, 2.0, 0.0), (-1.0, 1.5, 0.0), (-1.0, 1.0, 0.0), (-1.0, 0.5, 0.0))
#: The thesis' line formation (4.2), one scenario file per controller.
LINE_SCENARIOS = {"ISM": "line-ism", "PID": "line-pid", "BS": "line-bs"}
#: Section 5.5's formation builders.
BUILDERS = {"line abreast": fm.line_abreast, "wedge": fm.wedge, "column": fm.column,
            "tree": fm.tree}
#: The real robot's limits as a scenario table.
LIMITS = {"limits": dict(mc.ROBOT_LIMITS)}
#: Section 5.5's leader: 1 m/s, a left turn of 0.15 rad/s from 2 s to 8 s.
TURN = PiecewiseMotion(segments_=((0.0, 1.0, 0.0), (2.0, 1.0, 0.15), (8.0, 1.0, 0.0)))


# --------------------------------------------------------------------------- scenarios


def line(controller: Controller, duration: float = 10.0, dt: float = 0.001, c: float = 0.1,
         pose=None, follower: Mapping[str, Any] | None = None, **top: Any) -> Scenario:
    """Leader straight ahead at 1 m/s; one follower ``F`` in its slot 0.5 m to the left.

    Parameters
    ----------
    controller : Controller
        The follower's law.
    duration, dt : float
        Run length and step (s).
    c : float
        Front-point offset (m).
    pose : (x, y, theta), optional
        The follower's initial pose (m, m, rad); default in its slot, ``(-c, 0.5, 0)``.
    follower : dict, optional
        More keys of the follower's table (``c_model``, ``limits``, ...).
    **top
        Top-level tables (``limits``, ``disturbance``, ``sampling``, ``noise``, ...).
    """
    pose = [-c, 0.5, 0.0] if pose is None else [float(p) for p in pose]
    f = {"name": "F", "leader": "leader", "pose": pose, "sigma_d": 0.5,
         "phi_d": math.pi / 2, "controller": controller.spec(), **(follower or {})}
    d = {"name": "line", "duration": duration, "dt": dt, "c": c,
         "leader": {"pose": [0.0, 0.0, 0.0],
                    "motion": {"kind": "constant", "v": 1.0, "omega": 0.0}},
         "followers": [f], **top}
    return scenario_from_dict(d)


def alone(name: str, scenario: Scenario | str = "analysis-fixed") -> Scenario:
    """The analysis scenario of section 4.5.1 (or ``scenario``) with follower ``name`` only."""
    return mc.single_follower(scenario, name)


def reversed_start(controller: str, **top: Any) -> Scenario:
    """The thesis' line formation (4.2) of ``controller`` ("ISM", "PID" or "BS"),
    followers in the reverse order of their slots (:data:`REVERSED`); ``top`` replaces
    top-level keys (``safety``, ``duration``, ``c``, ``limits``, ...)."""
    d = load_scenario(LINE_SCENARIOS[controller]).to_dict()
    for f, pose in zip(d["followers"], REVERSED):
        f["pose"] = list(pose)
    d.update(top)
    return scenario_from_dict(d)


def formation(kind: str, controller: Controller, n: int = 16, motion=TURN,
              duration: float = 12.0, limits: bool = True, **extra: Any) -> Scenario:
    """A section-5.5 formation: ``n`` followers of ``kind`` (:data:`BUILDERS`), spacing
    0.6 m, seeded jitter of 5 cm and 0.05 rad, ``dt`` = 2 ms, ``ROBOT_LIMITS`` if
    ``limits``; ``extra`` adds top-level tables."""
    return BUILDERS[kind](n, controller, spacing=0.6, motion=motion, duration=duration,
                          dt=0.002, jitter=(0.05, 0.05), seed=1,
                          extra={**(LIMITS if limits else {}), **extra})


# --------------------------------------------------------------------------- helpers


def run_or_partial(scenario: Scenario, **kwargs: Any):
    """Simulate; a stopped run returns ``(valid part, message)``, a complete one
    ``(result, "")``."""
    from ..simulator import simulate

    try:
        return simulate(scenario, **kwargs), ""
    except SimulationDiverged as exc:
        return exc.partial, str(exc)


def position_error(result, follower: str) -> np.ndarray:
    """``|P_f - P_d|`` of one follower over the run (m)."""
    return fm.position_errors(result)[:, result.followers.index(follower)]


def settle_time(result, band: float = 0.01) -> float:
    """First time (s) after which every follower stays within ``band`` (m) of its slot;
    nan if the run ends outside it."""
    err = fm.position_errors(result).max(axis=1)
    outside = np.nonzero(err > band)[0]
    if len(outside) == 0:
        return 0.0
    return math.nan if outside[-1] == len(err) - 1 else float(result.t[outside[-1] + 1])


def settle_text(result, band: float = 0.01) -> str:
    """:func:`settle_time` as text: ``"after 3.74 s"`` or ``"never"``."""
    t = settle_time(result, band)
    return "never" if math.isnan(t) else f"after {t:.2f} s"


def rank_order(values: Mapping[str, float], metric: str) -> str:
    """Controllers from best to worst by one metric: ``"BS < PID = ISM"`` ('=' within
    0.1 %)."""
    sign = 1.0 if mc.LOWER_IS_BETTER[metric] else -1.0
    items = sorted(values, key=lambda n: sign * values[n])
    out = items[0]
    for a, b in zip(items, items[1:]):
        out += (" = " if math.isclose(values[a], values[b], rel_tol=1e-3) else " < ") + b
    return out


def gains_text(gains: Mapping[str, float]) -> str:
    """``"k_p = 2, k_i = 4, k_d = 0.2"``."""
    return ", ".join(f"{GREEK.get(k, k)} = {v:.3g}" for k, v in gains.items())


def _message(msg: str) -> None:
    if msg:
        print("run stopped:", msg)


# --------------------------------------------------------------------------- panels


def explore_realism(controller: str = "ISM", v_max: float = 3.0, omega_max: float = 20.0,
                    rate_hz: int = 0, delay_periods: int = 0, noise_mm: float = 0.0,
                    omega_bias: float = 0.0, c_model: float = 0.1) -> None:
    """Section 5.1's panel: the 4.5.1 follower with limits, bias, sampling, noise, mismatch."""
    import matplotlib.pyplot as plt

    top: dict[str, Any] = {"limits": {"v_max": v_max, "omega_max": omega_max}}
    if omega_bias:
        top["disturbance"] = {"omega_bias": omega_bias}
    if rate_hz:
        top["sampling"] = {"rate": float(rate_hz), "delay": delay_periods / rate_hz}
        if noise_mm:
            top["noise"] = {"position_std": noise_mm / 1000, "heading_std": noise_mm / 1000,
                            "seed": 1}
    try:
        sc = alone(controller).replace(**top).with_follower(controller, c_model=c_model)
    except ValueError as exc:
        print(f"invalid settings: {exc}")
        return
    r, msg = run_or_partial(sc)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.2))
    axes[0].semilogy(r.t, np.maximum(position_error(r, controller), 1e-6),
                     color=COLORS[controller])
    axes[0].set_xlabel("t (s)")
    axes[0].set_ylabel("|P_f - P_d| (m)")
    axes[1].plot(r.t, r.inputs[:, 1, 1], color=COLORS[controller], lw=0.7)
    axes[1].set_xlabel("t (s)")
    axes[1].set_ylabel("ω (rad/s)")
    fig.tight_layout()
    plt.show()
    if len(r.t) > 1:
        m = mc.result_metrics(r)[controller]
        print(f"ITAE = {m['ITAE_position']:.3f} m s^2, TV(omega) = {m['tv_omega']:.1f} rad/s, "
              f"energy = {m['energy']:.2f} m^2/s")
    _message(msg)
    unstable = unstable_sampled_message(sc)
    if unstable:
        print("caveat:", unstable)


def metric_boxes(ax, result: mc.MonteCarloResult, metric: str) -> None:
    """Box plot of one metric of a Monte Carlo comparison, one box per controller (log
    scale; stopped runs left out)."""
    names = result.followers
    data = [np.maximum(result.metrics[n][metric][np.isfinite(result.metrics[n][metric])], 1e-6)
            for n in names]
    ax.boxplot(data)
    ax.set_xticks(range(1, len(names) + 1), names)
    ax.set_yscale("log")
    ax.set_title(LABELS[metric], fontsize=9)


def explore_comparison(scale: float = 1.0, rate_hz: int = 50, limits: bool = True,
                       seed: int = 0, n_runs: int = 30) -> None:
    """Section 5.2's panel: a small Monte Carlo with every spread times ``scale``."""
    import matplotlib.pyplot as plt

    try:
        extra = mc.robot_profile(rate=float(rate_hz) if rate_hz else None)
        if not limits:
            extra.pop("limits")
        u = scaled_uncertainty(UNCERTAINTY, scale)
        if rate_hz == 0:     # noise needs sampled-data control
            u = mc.Uncertainty(**{**u.__dict__, "noise_position_std": 0.0,
                                  "noise_heading_std": 0.0})
        base = load_scenario("analysis-fixed").replace(dt=0.002)
        res = mc.run_monte_carlo(base, u, n_runs, seed=seed, extra=extra, record_every=5,
                                 tol=0.02, mode="absolute")
    except ValueError as exc:
        print("invalid settings:", exc)
        return
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    metric_boxes(axes[0], res, "ITAE_position")
    metric_boxes(axes[1], res, "tv_omega")
    fig.tight_layout()
    plt.show()
    print("stopped runs:", res.failures(), "(noise is off in continuous time)" if not rate_hz
          else "")


def explore_safety(controller: str = "BS", filtered: bool = True, d_safe: float = 0.3,
                   alpha: float = 5.0, limits: bool = False, rate_hz: int = 0,
                   duration: float = 10.0) -> None:
    """Section 5.3's panel: the reversed start with or without the safety filter."""
    import matplotlib.pyplot as plt

    top: dict[str, Any] = {"duration": duration}
    if filtered:
        top["safety"] = {"d_safe": d_safe, "alpha": alpha}
    if limits:
        top.update(LIMITS)
    if rate_hz:
        top["sampling"] = {"rate": float(rate_hz)}
    try:
        sc = reversed_start(controller, **top)
    except ValueError as exc:
        print("invalid settings:", exc)
        return
    r, msg = run_or_partial(sc)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.2))
    axes[0].plot(r.t, r.min_distance.min(axis=1), color=COLORS[controller])
    axes[0].axhline(d_safe, color="k", lw=0.8)
    axes[0].set_xlabel("t (s)")
    axes[0].set_ylabel("closest pair (m)")
    axes[1].semilogy(r.t, np.maximum(fm.position_errors(r), 1e-6))
    axes[1].set_xlabel("t (s)")
    axes[1].set_ylabel("|P_f - P_d| (m)")
    fig.tight_layout()
    plt.show()
    print(f"closest approach {r.min_distance.min():.3f} m")
    _message(msg)


def explore_tuning(controller: str = "PID", weight: float = 0.05,
                   effort: str = "wheel_variation", seed: int = 0) -> None:
    """Section 5.4's panel: a small optimisation (3 generations) and its error beside the
    thesis' gains'."""
    import matplotlib.pyplot as plt

    base = load_scenario("analysis-fixed").replace(dt=0.002, **mc.robot_profile(rate=50.0))
    thesis = tu.THESIS_GAINS[CONTROLLER_KIND[controller]]
    try:
        p = tu.TuningProblem(base, controller, effort_weight=weight, effort=effort)
        res = tu.optimise(p, maxiter=3, popsize=4, seed=seed, x0=thesis)
    except ValueError as exc:
        print("invalid settings:", exc)
        return
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for label, gains in (("thesis", thesis), ("tuned", res.gains)):
        r, msg = run_or_partial(p.scenario_for(gains), record_every=5)
        if msg:
            print(f"{label}: run stopped: {msg}")
        ax.semilogy(r.t, np.maximum(fm.position_errors(r)[:, 0], 1e-6), label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|P_f - P_d| (m)")
    ax.legend()
    fig.tight_layout()
    plt.show()
    print(f"tuned: {gains_text(res.gains)}; ITAE {res.itae:.3f} m s^2, {effort} {res.effort:.3g}")


def explore_scale(kind: str = "wedge", n: int = 12, controller: str = "BS", turn: float = 0.15,
                  limits: bool = True) -> None:
    """Section 5.5's panel: a formation of ``n`` followers through a turn of ``turn`` rad/s."""
    import matplotlib.pyplot as plt

    from ..plotting import plot_paths

    try:
        motion = PiecewiseMotion(segments_=((0.0, 1.0, 0.0), (2.0, 1.0, turn), (8.0, 1.0, 0.0)))
        sc = formation(kind, THESIS[controller], n=n, motion=motion, limits=limits)
    except ValueError as exc:
        print("invalid settings:", exc)
        return
    r, msg = run_or_partial(sc, record_every=5)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    plot_paths(r, ax=axes[0], glyph_every=4.0, legend=False)
    axes[1].semilogy(np.arange(1, n + 1), np.maximum(fm.position_errors(r).max(axis=0), 1e-5),
                     "o-", color=COLORS[controller])
    axes[1].set_xlabel("follower")
    axes[1].set_ylabel("peak |P_f - P_d| (m)")
    fig.tight_layout()
    plt.show()
    print(f"closest approach {r.min_distance.min():.3f} m")
    _message(msg)


def applied_inputs(commands, limits: Mapping[str, float] = mc.ROBOT_LIMITS) -> np.ndarray:
    """What a robot with ``limits`` (a ``[limits]`` table) does with commands ``(v, omega)``.

    The kernel's own saturation: ``|v| <= v_max``, ``|omega| <= omega_max``, then both
    wheels scaled by one factor if a wheel speed exceeds ``wheel_speed_max``. Returns an
    array of shape ``(n, 2)``.
    """
    from .._laws import saturate_inputs

    saturate = saturate_inputs.py_func   # the same code, uncompiled: no JIT for 60 points
    lim = {"v_max": math.inf, "omega_max": math.inf, "wheel_radius": 0.0, "track": 0.0,
           "wheel_speed_max": math.inf, **limits}
    cmd = np.atleast_2d(np.asarray(commands, dtype=float))
    return np.array([saturate(v, w, lim["v_max"], lim["omega_max"], lim["wheel_radius"],
                              lim["track"], lim["wheel_speed_max"]) for v, w in cmd])
