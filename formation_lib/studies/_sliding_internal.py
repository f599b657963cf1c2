"""Sliding-mode demonstrations for chapter 3: reaching, sign versus saturation, chattering.

Private: the figures of chapter 3's first page, not library API; they may change with the book.

Two small experiments, both with a *sampled* controller (a digital controller
that measures and updates its input every ``Ts = 1 / rate`` seconds and holds
it in between), because chattering is a property of the sampling (or of any
other delay), not of the ideal continuous law:

* :func:`simulate_scalar_smc` -- a double integrator ``x'' = u + d(t)`` with
  a matched disturbance ``d(t) = D sin(Omega t)``, sliding variable
  ``s = x' + lambda x`` and control ``u = -lambda x' - k sat(s / epsilon)``
  (``epsilon = 0``: ``-k sgn(s)``). Between samples the plant is integrated
  exactly, so what you see is the controller, not the integrator.
* :func:`ism_sampled_run` -- the formation's integral sliding mode (the
  ``ISM`` follower of a thesis scenario) with a sampling rate and a boundary
  layer of your choice.

:func:`layer_ratio` and :func:`sign_band` give the two numbers that predict
what those experiments show: with ``sgn`` the sliding variable rattles in a
band of width about ``(k + D) Ts``; with a boundary layer, the sampled loop
inside the layer is ``s_{n+1} = (1 - k Ts / epsilon) s_n + ...``, smooth for
``k Ts / epsilon <= 1`` (dead-beat at 1), a decaying zig-zag for
``1 < k Ts / epsilon < 2`` and chattering from ``k Ts / epsilon = 2`` on. In
continuous time the integrator's step plays the sampling's part with another rule
(:func:`continuous_layer_regime`): RK4 never zig-zags, and holds the layer up to
``k dt / epsilon`` = 2.785 (:mod:`formation_lib.resolution`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, check_finite, check_nonnegative, check_positive

__all__ = ["ScalarSMCRun", "simulate_scalar_smc", "sign_band", "layer_ratio", "layer_regime",
           "continuous_layer_regime",
           "ISMSampledRun", "ism_sampled_run", "ism_sampled_spec", "scalar_smc_controls",
           "ism_sampled_controls", "ISM_RATES"]


@dataclass(frozen=True)
class ScalarSMCRun:
    """A run of :func:`simulate_scalar_smc`.

    Attributes
    ----------
    t : ndarray
        Output times (s): every sample instant and ``substeps - 1`` points between.
    x, x_dot : ndarray
        Position (m) and velocity (m/s).
    s : ndarray
        Sliding variable ``x_dot + lambda x`` (m/s).
    u : ndarray
        Applied (held) control (m/s^2).
    d : ndarray
        Disturbance (m/s^2).
    k, lam, epsilon, rate, disturbance : float
        The parameters of the run.
    reaching_time : float or None
        First time ``|s|`` fell to ``max(epsilon, sign band)``; ``None`` if never.
    band : float
        ``max |s|`` over the second half of the run (m/s).
    switches_per_second : float
        Sign changes of the switching term per second over the second half.
    """

    t: np.ndarray
    x: np.ndarray
    x_dot: np.ndarray
    s: np.ndarray
    u: np.ndarray
    d: np.ndarray
    k: float
    lam: float
    epsilon: float
    rate: float
    disturbance: float
    reaching_time: float | None
    band: float
    switches_per_second: float


def sign_band(k: float, disturbance: float, rate: float) -> float:
    """Width ``(k + D) Ts`` (m/s) of the band in which a sampled ``sgn`` law keeps ``s``.

    Between two samples ``|s_dot| <= k + D`` (plus a term of order ``Ts``), and
    the sign of the control can only flip at a sample, so ``s`` overshoots
    zero by at most about that much.
    """
    check_positive("k", k)
    check_nonnegative("disturbance", disturbance)
    check_positive("rate", rate, "Hz")
    return (k + disturbance) / rate


def layer_ratio(k: float, epsilon: float, rate: float) -> float:
    """``k Ts / epsilon``: the sampled boundary layer's gain per sample (dimensionless)."""
    check_positive("k", k)
    check_positive("epsilon", epsilon)
    check_positive("rate", rate, "Hz")
    return k / (epsilon * rate)


def layer_regime(k: float, epsilon: float, rate: float) -> str:
    """``"smooth"`` (ratio <= 1), ``"zig-zag"`` (1 to 2) or ``"chattering"`` (>= 2).

    The sampled layer is ``s_{n+1} = (1 - kappa) s_n``: at ``kappa = 1`` it is dead-beat
    (no sign change, so smooth), at ``kappa = 2`` it no longer decays.
    ``epsilon = 0`` (the sign function) is always ``"chattering"``.
    """
    if epsilon == 0:
        return "chattering"
    kappa = layer_ratio(k, epsilon, rate)
    return "smooth" if kappa <= 1 else ("zig-zag" if kappa < 2 else "chattering")


def continuous_layer_regime(k: float, epsilon: float, dt: float) -> str:
    """``"smooth"`` while RK4 at step ``dt`` holds the layer, else ``"numerical chattering"``.

    In continuous time (no sampling) the only "sampling" is the integrator's: each RK4
    step multiplies the layer's mode by ``R(-kappa)``, ``kappa = k dt / epsilon``, and
    ``R`` (:data:`formation_lib.resolution.RK4_STABILITY_LIMIT`) is positive on the whole
    real axis, so unlike the held control of :func:`layer_regime` it never zig-zags: it
    decays up to the limit and grows beyond it, where the run chatters numerically.
    ``epsilon = 0`` (the sign function) is always ``"chattering"``.

    Parameters
    ----------
    k : float
        Switching gain (m/s, rad/s), > 0.
    epsilon : float
        Boundary-layer width (m, rad), >= 0.
    dt : float
        Integration step (s), > 0.
    """
    from ..resolution import RK4_STABILITY_LIMIT

    check_positive("k", k)
    check_nonnegative("epsilon", epsilon)
    check_positive("dt", dt)
    if epsilon == 0:
        return "chattering"
    return "smooth" if k * dt / epsilon <= RK4_STABILITY_LIMIT else "numerical chattering"


def simulate_scalar_smc(k: float = 2.0, lam: float = 1.0, epsilon: float = 0.0,
                        rate: float = 100.0, duration: float = 6.0,
                        x0: tuple[float, float] = (1.0, 0.0), disturbance: float = 0.5,
                        omega_d: float = 2.0, substeps: int = 8) -> ScalarSMCRun:
    """Sampled sliding-mode control of ``x'' = u + D sin(omega_d t)``.

    Parameters
    ----------
    k : float
        Switching gain (m/s^2), > 0; it must exceed ``disturbance`` to reach the surface.
    lam : float
        Surface slope ``lambda`` (1/s), > 0: on ``s = 0``, ``x`` decays like ``exp(-lambda t)``.
    epsilon : float
        Boundary-layer width (m/s), >= 0; 0 gives ``sgn``.
    rate : float
        Controller sampling rate (Hz), between 1 and 100000.
    duration : float
        Simulated time (s), > 0 and at most 100000 samples.
    x0 : (float, float)
        Initial ``(x, x_dot)``.
    disturbance : float
        Amplitude ``D`` (m/s^2), >= 0.
    omega_d : float
        Disturbance frequency (rad/s), > 0.
    substeps : int
        Output points per sample interval (>= 1); the plant is exact at each.

    Raises
    ------
    ParameterError
        A parameter out of its range (the message names it).
    """
    check_positive("k", k)
    check_positive("lam", lam, "1/s")
    check_nonnegative("epsilon", epsilon)
    check_positive("rate", rate, "Hz")
    if not 1.0 <= rate <= 1.0e5:
        raise ParameterError(f"rate must be between 1 and 100000 Hz, got {rate!r}")
    check_positive("duration", duration, "s")
    check_nonnegative("disturbance", disturbance)
    check_positive("omega_d", omega_d, "rad/s")
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) \
            or substeps < 1:
        raise ParameterError(f"substeps must be an integer >= 1, got {substeps!r}")
    x, xd = (check_finite("x0[0]", x0[0]), check_finite("x0[1]", x0[1]))
    Ts = 1.0 / rate
    n = int(math.ceil(duration * rate - 1e-9))
    if n > 100_000:
        raise ParameterError(f"duration * rate must be <= 100000 samples, got {n}")
    D, W = float(disturbance), float(omega_d)
    m = int(substeps)
    tau = np.arange(m) * (Ts / m)                     # offsets inside one interval
    T = np.empty(n * m + 1)
    X = np.empty_like(T)
    XD = np.empty_like(T)
    U = np.empty_like(T)
    SW = np.empty(n)
    for i in range(n):
        t0 = i * Ts
        s = xd + lam * x
        sw = float(np.sign(s)) if epsilon == 0 else float(np.clip(s / epsilon, -1.0, 1.0))
        u = -lam * xd - k * sw
        SW[i] = sw
        c0, s0 = math.cos(W * t0), math.sin(W * t0)
        tt = t0 + tau
        # exact solution under constant u and d(t) = D sin(W t)
        XD[i * m:(i + 1) * m] = xd + u * tau + D / W * (c0 - np.cos(W * tt))
        X[i * m:(i + 1) * m] = (x + xd * tau + 0.5 * u * tau ** 2 + D / W * c0 * tau
                                - D / W ** 2 * (np.sin(W * tt) - s0))
        T[i * m:(i + 1) * m] = tt
        U[i * m:(i + 1) * m] = u
        t1 = t0 + Ts
        xd, x = (xd + u * Ts + D / W * (c0 - math.cos(W * t1)),
                 x + xd * Ts + 0.5 * u * Ts ** 2 + D / W * c0 * Ts
                 - D / W ** 2 * (math.sin(W * t1) - s0))
    T[-1], X[-1], XD[-1], U[-1] = n * Ts, x, xd, U[-2] if n else 0.0
    S = XD + lam * X
    dist = D * np.sin(W * T)
    target = max(epsilon, sign_band(k, D, rate))
    inside = np.nonzero(np.abs(S) <= target)[0]
    reach = float(T[inside[0]]) if len(inside) else None
    half = T >= 0.5 * T[-1]
    band = float(np.max(np.abs(S[half])))
    sw_half = SW[n // 2:]
    flips = int(np.count_nonzero(np.sign(sw_half[1:]) * np.sign(sw_half[:-1]) < 0))
    span = max(T[-1] - T[n // 2 * m], Ts)
    return ScalarSMCRun(T, X, XD, S, U, dist, float(k), float(lam), float(epsilon), float(rate),
                        D, reach, band, flips / span)


@dataclass(frozen=True)
class ISMSampledRun:
    """A run of :func:`ism_sampled_run`.

    Attributes
    ----------
    result : SimulationResult or None
        The run (``None`` if it stopped; see ``message``).
    message : str
        ``""`` or why the run stopped.
    epsilon, rate : float
    omega_reversals_per_second : float
        Reversals of the follower's ``omega`` per second after ``t_settle``.
    S_band : float
        ``max(|S_sigma|, |S_phi|)`` after ``t_settle``.
    regime : str
        :func:`layer_regime` for the ISM gain ``k`` at this ``epsilon`` and rate;
        :func:`continuous_layer_regime` at the scenario's ``dt`` for ``rate = None``.
    """

    result: object
    message: str
    epsilon: float
    rate: float | None
    omega_reversals_per_second: float
    S_band: float
    regime: str


def ism_sampled_run(epsilon: float = 0.01, rate: float | None = 100.0,
                    scenario: str = "analysis-fixed", follower: str = "ISM",
                    duration: float = 4.0, t_settle: float = 2.0) -> ISMSampledRun:
    """The formation's ISM follower with a boundary layer ``epsilon`` and a sampling rate.

    Parameters
    ----------
    epsilon : float
        Boundary-layer width, >= 0 (0: ``sgn``).
    rate : float or None
        Controller rate (Hz) with zero-order hold; ``None``: continuous (every
        integration stage). Must divide ``1/dt`` (1000 Hz for the thesis scenarios).
    scenario : str
        A built-in scenario with an ISM follower.
    follower : str
        Its name; the other followers are dropped.
    duration, t_settle : float
        Simulated time (s) and the start of the window the metrics use (s).
    """
    from ..errors import SimulationDiverged
    from ..metrics import chattering
    from ..scenario import scenario_from_dict
    from ..simulator import simulate

    if not 0 <= t_settle < duration:
        raise ParameterError(f"t_settle must be in [0, duration), got {t_settle!r}")
    data = ism_sampled_spec(epsilon, rate, scenario, follower, duration)
    run = scenario_from_dict(data)
    k = float(data["followers"][0]["controller"]["k"])
    regime = (layer_regime(k, float(epsilon), float(rate)) if rate
              else continuous_layer_regime(k, float(epsilon), run.dt))
    try:
        r = simulate(run)
    except SimulationDiverged as exc:
        return ISMSampledRun(None, str(exc), float(epsilon), rate, float("nan"), float("nan"),
                             regime)
    win = r.t >= t_settle
    w = r[follower].input[:, 1]
    rev = chattering(r.t, w, t_start=t_settle)["reversals"]
    ints = r[follower].internals
    band = float(max(np.max(np.abs(ints["S_sigma"][win])), np.max(np.abs(ints["S_phi"][win]))))
    return ISMSampledRun(r, "", float(epsilon), rate, rev / (duration - t_settle), band, regime)


def ism_sampled_spec(epsilon: float = 0.01, rate: float | None = 100.0,
                     scenario: str = "analysis-fixed", follower: str = "ISM",
                     duration: float = 4.0) -> dict:
    """The scenario (as the JSON dictionary of the TOML schema) :func:`ism_sampled_run` runs.

    The ``follower`` of ``scenario`` alone behind the leader, its controller's boundary
    layer set to ``epsilon``, the controller sampled at ``rate`` Hz (``None``: continuous)
    and the run cut to ``duration`` s. The book's live twin of the chapter-3 panel starts
    from this dictionary and changes only ``followers[0].controller.epsilon`` and
    ``sampling``.
    """
    from ..scenario import load_scenario

    check_nonnegative("epsilon", epsilon)
    check_positive("duration", duration, "s")
    sc = load_scenario(scenario)
    ctrl = sc.follower(follower).controller
    if getattr(ctrl, "spec_kind", "") != "ism":
        raise ParameterError(f"follower {follower!r} of {scenario!r} is not an ISM follower")
    data = sc.to_dict()
    data["followers"] = [f for f in data["followers"] if f["name"] == follower]
    data["followers"][0]["leader"] = "leader"
    data["followers"][0]["controller"] = ctrl.replace(epsilon=float(epsilon)).spec()
    data["duration"] = float(duration)
    data.pop("sampling", None)
    if rate is not None:
        check_positive("rate", rate, "Hz")
        data["sampling"] = {"rate": float(rate)}
    return data


#: The controller rates (Hz) the chapter-3 sampled-ISM panel offers (``None``: continuous);
#: each divides 1/dt = 1000 Hz of the thesis scenarios.
ISM_RATES: tuple[float | None, ...] = (None, 1000.0, 500.0, 250.0, 200.0, 100.0, 50.0)


def scalar_smc_controls(epsilon: float = 0.0, log10_rate: float = 2.0, k: float = 2.0,
                        disturbance: float = 0.5):
    """The sliders of chapter 3's scalar sliding-mode panel (Jupyter's and the book's).

    Keys: ``epsilon`` (m/s, >= 0), ``log10_rate`` (the sampling rate is ``10 **
    log10_rate`` Hz), ``k`` (m/s^2, > 0), ``disturbance`` (m/s^2, >= 0). Every end is a
    value :func:`simulate_scalar_smc` accepts (tests/test_sliding_live.py runs them).
    """
    from ..interactive.params import Control, slider_bounds

    def s(key, label, value, lo, hi, step, unit):
        lo, hi = slider_bounds(key, lo, hi, step, float(value))
        return Control(key, label, "float", float(value), lo, hi, step, unit=unit,
                       group="sliding mode")

    return (s("epsilon", "ε (m/s)", epsilon, 0.0, 0.2, 0.005, "m/s"),
            s("log10_rate", "log₁₀ rate (Hz)", log10_rate, 1.3, 3.3, 0.05, "log10 Hz"),
            s("k", "K (m/s²)", k, 0.2, 5.0, 0.1, "m/s²"),
            s("disturbance", "D (m/s²)", disturbance, 0.0, 2.0, 0.1, "m/s²"))


def ism_sampled_controls(epsilon: float = 0.01, rate: float | None = 1000.0):
    """The controls of chapter 3's sampled-ISM panel: ``epsilon`` (>= 0) and ``rate``.

    ``rate`` is a choice among :data:`ISM_RATES`, as the strings ``"continuous"`` and
    ``"1000"``, ``"500"``, ... (Hz).
    """
    from ..interactive.params import Control, slider_bounds

    options = tuple("continuous" if r is None else f"{r:g}" for r in ISM_RATES)
    value = "continuous" if rate is None else f"{float(rate):g}"
    lo, hi = slider_bounds("epsilon", 0.0, 0.1, 0.002, float(epsilon))
    return (Control("epsilon", "ε", "float", float(epsilon), lo, hi, 0.002,
                    group="sliding mode"),
            Control("rate", "rate (Hz)", "choice", value, options=options,
                    group="sliding mode"))
