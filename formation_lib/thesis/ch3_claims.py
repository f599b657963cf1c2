"""Chapter 3's reasoning as claims that can fail: a direction, a region, a reaching time.

Each function returns the verdict and the numbers it rests on, so that a page
takes its words ("gently", "inside", "reaches") from the same computation as its
numbers:

* :func:`claim_pid_gain_scale` -- thesis (3.34) with lateral gains ``K`` is the
  rescaled law with lateral gains ``c K``: the printed law turns ``1/c`` times too
  gently, and raising the turning gain is what stabilises its lateral loop;
* :func:`claim_scalar_reaching` -- ``s_dot = -K sgn(s) + D sin(omega t)``: when
  ``s = 0`` is reached although ``K <= D``, and whether it is held;
* :func:`ism_region` and :func:`claim_ism_start` -- the explicit region in which
  the ISM's convergence argument holds, and a run from a start inside or outside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import sympy as sp

from .. import _laws as law
from ..controllers import PID
from ..errors import ParameterError, check_finite, check_nonnegative, check_positive
from ..scenario import Scenario, load_scenario, scenario_from_dict
from ..simulator import SimulationResult, simulate
from ..symbolic import control as C
from ..symbolic import models as M
from ..user_laws import FunctionLaw

__all__ = [
    "RouthVerdict", "PIDGainScaleClaim", "pid_lateral_routh", "pid_line_scenario",
    "claim_pid_gain_scale", "ScalarReachingClaim", "claim_scalar_reaching",
    "ISMRegion", "ism_region", "ISMStartClaim", "claim_ism_start",
]

#: The thesis' PID gains (section 4.1): kp (1/s), ki (1/s^2), kd (1), and the
#: library's derivative filter tau (s).
THESIS_PID = MappingProxyType({"kp": 2.0, "ki": 4.0, "kd": 0.2, "tau": 0.01})


# ============================================================================ PID, ch3-3


@dataclass(frozen=True)
class RouthVerdict:
    """The lateral loop of the structural PID on a line, with its gains scaled.

    Attributes
    ----------
    scale : float
        Factor on all three lateral gains (1: the printed law, ``1/c``: the rescaled law).
    lhs, rhs : float
        The two sides of ``(c kp + v kd)(c ki + v kp) > (1 + c kd) v ki`` at the
        scaled gains.
    holds : bool
        ``lhs > rhs``: every root in the left half-plane.
    roots : tuple of complex
        The lateral cubic's roots (1/s), ordered by real part, then imaginary part.
    """

    scale: float
    lhs: float
    rhs: float
    holds: bool
    roots: tuple[complex, ...]


def pid_lateral_routh(scale: float, kp: float = 2.0, ki: float = 4.0, kd: float = 0.2,
                      c: float = 0.1, v: float = 1.0) -> RouthVerdict:
    """Routh verdict of the structural law's lateral loop with gains ``scale * K``.

    Parameters
    ----------
    scale : float
        Factor on the lateral gains, > 0.
    kp, ki, kd : float
        Gains (1/s, 1/s^2, 1), > 0.
    c : float
        Front-point offset (m), > 0.
    v : float
        Leader speed on the line (m/s), > 0.
    """
    for name, val in (("scale", scale), ("kp", kp), ("ki", ki), ("kd", kd), ("c", c), ("v", v)):
        check_positive(name, val)
    Kp, Ki, Kd = scale * kp, scale * ki, scale * kd
    lhs = (c * Kp + v * Kd) * (c * Ki + v * Kp)
    rhs = (1 + c * Kd) * v * Ki
    coeffs = [1 + c * Kd, v * Kd + c * Kp, v * Kp + c * Ki, v * Ki]
    roots = sorted((complex(r) for r in np.roots(coeffs)), key=lambda z: (z.real, z.imag))
    return RouthVerdict(float(scale), float(lhs), float(rhs), bool(lhs > rhs), tuple(roots))


@dataclass(frozen=True)
class PIDGainScaleClaim:
    """Thesis (3.34) with lateral gains ``K`` is the rescaled law with lateral gains ``c K``.

    Attributes
    ----------
    factor : Expr
        ``lambda`` such that the structural (sign-corrected printed) law at ``K``
        equals the rescaled law with lateral gains ``lambda K``, solved by sympy: ``c``.
    factor_value : float
        ``factor`` at the page's ``c`` (0.1 at c = 0.1 m).
    turns : str
        ``"gently"`` if ``factor_value < 1`` (the printed law turns less than the
        task-space law), ``"hard"`` if ``> 1``, ``"the same"`` at 1.
    times : float
        ``1 / factor_value``: how many times too gently (or hard) it turns.
    max_difference : float
        Largest difference (m, rad) between the simulated poses of the structural
        law at ``K`` and of the rescaled law with lateral gains ``factor_value K``.
    max_difference_inverse : float
        The same against lateral gains ``K / factor_value`` (the opposite direction).
    printed, rescaled : RouthVerdict
        The lateral loop at scale 1 and at scale ``1 / factor_value``.
    critical_scale : float
        Smallest scale of the lateral gains for which the Routh condition holds.
    destabilising : tuple of str
        Gains whose increase lowers the Routh margin at the printed law's gains.
    """

    factor: sp.Expr
    factor_value: float
    turns: str
    times: float
    max_difference: float
    max_difference_inverse: float
    printed: RouthVerdict
    rescaled: RouthVerdict
    critical_scale: float
    destabilising: tuple[str, ...]

    @property
    def holds(self) -> bool:
        """The runs agree at ``c K`` to rounding (1e-9) and disagree at ``K / c``."""
        return self.max_difference < 1e-9 and self.max_difference_inverse > 1e-6


def pid_line_scenario(controller, duration: float = 3.0, c: float = 0.1) -> Scenario:
    """ch3-3's line: leader at 1 m/s; one follower 6 cm from its slot (0.5 m, pi/2)."""
    check_positive("duration", duration, "s")
    check_positive("c", c, "m")
    pd = 0.5 * np.array([0.0, 1.0])
    axle = pd + np.array([0.05, -0.04]) - np.array([c, 0.0])
    return scenario_from_dict({
        "name": "pid-line", "duration": duration, "dt": 0.001, "c": c,
        "leader": {"pose": [0.0, 0.0, 0.0], "motion": {"kind": "constant", "v": 1.0,
                                                       "omega": 0.0}},
        "followers": [{"name": "F", "leader": "leader", "pose": [*axle, 0.0],
                       "sigma_d": 0.5, "phi_d": math.pi / 2, "controller": controller}]})


def _rescaled_with_lateral_scale(scale: float, kp: float, ki: float, kd: float, tau: float):
    """The rescaled law, along-track gains ``K`` and lateral gains ``scale K``, as a user law."""
    def rescaled(t, pose_f, pose_l, u_l, z_d, c, state):
        sigma, phi = law.separation_bearing.py_func(*pose_l, *pose_f, c)
        et, ev = law.leader_frame_errors.py_func(sigma, phi, z_d[0], z_d[1])
        d_t, d_v = (et - state[2]) / tau, (ev - state[3]) / tau
        v, _ = law.pid_rescaled_law.py_func(et, ev, state[0], state[1], d_t, d_v,
                                            kp, ki, kd, u_l[0], c)
        _, w = law.pid_rescaled_law.py_func(et, ev, state[0], state[1], d_t, d_v,
                                            scale * kp, scale * ki, scale * kd, u_l[0], c)
        return (v, w), (et, ev, d_t, d_v)
    return rescaled


def _max_pose_difference(a: SimulationResult, b: SimulationResult) -> float:
    return float(np.max(np.abs(a["F"].pose - b["F"].pose)))


def claim_pid_gain_scale(c: float = 0.1, duration: float = 3.0) -> PIDGainScaleClaim:
    """Which lateral gains of the rescaled law the printed law (3.34) amounts to.

    Symbolically: solve ``omega_rescaled(lambda K) = omega_structural(K)`` for
    ``lambda``. Numerically: simulate the structural law (fl.PID, compiled kernel)
    at the thesis' gains and the rescaled law with lateral gains ``lambda K`` (a
    user law in Python over the library's ``pid_rescaled_law``) on ch3-3's line;
    the poses agree to rounding, and disagree with ``K / lambda``.

    Parameters
    ----------
    c : float
        Front-point offset (m), > 0.
    duration : float
        Length of the runs (s), > 0; the structural law's error grows, so a few seconds.
    """
    check_positive("c", c, "m")
    p = C.pid_symbols()
    lam = sp.Symbol("lambda", positive=True)
    scaled = {p.kp: lam * p.kp, p.ki: lam * p.ki, p.kd: lam * p.kd}
    w_rescaled = C.pid_rescaled_law().u[1].subs(scaled, simultaneous=True)
    w_printed = C.pid_printed_law(-1).u[1]
    (factor,) = sp.solve(sp.Eq(w_rescaled, w_printed), lam)
    factor_value = float(factor.subs(M.offset_symbol(), c))
    turns = "gently" if factor_value < 1 else ("hard" if factor_value > 1 else "the same")
    g = THESIS_PID
    sc = pid_line_scenario(PID(variant="structural", **g), duration, c)
    ref = simulate(sc)
    fo = sc.followers[0]
    sigma, phi = law.separation_bearing.py_func(*sc.leader.pose, *fo.pose, c)
    E0 = law.leader_frame_errors.py_func(sigma, phi, fo.sigma_d, fo.phi_d)
    diffs = []
    for scale in (factor_value, 1.0 / factor_value):
        user = FunctionLaw(_rescaled_with_lateral_scale(scale, g["kp"], g["ki"], g["kd"],
                                                        g["tau"]),
                           name="rescaled", states=("I_tau", "I_v", "G_tau", "G_v"),
                           initial=(0.0, 0.0, float(E0[0]), float(E0[1])))
        diffs.append(_max_pose_difference(ref, simulate(sc.with_follower("F", controller=user))))
    printed = pid_lateral_routh(1.0, g["kp"], g["ki"], g["kd"], c)
    rescaled = pid_lateral_routh(1.0 / factor_value, g["kp"], g["ki"], g["kd"], c)
    # a2 a1 - a3 a0 = s [c^2 kp ki + c v kp^2 + v^2 kp kd] s - v ki at scale s (v = 1 m/s)
    kp, ki, kd, v = g["kp"], g["ki"], g["kd"], 1.0
    critical = v * ki / (c * c * kp * ki + c * v * kp * kp + v * v * kp * kd)
    margin = C.pid_structural_condition()
    expr = margin.lhs - margin.rhs
    at = {p.kp: kp, p.ki: ki, p.kd: kd, M.offset_symbol(): c,
          C.pid_line_linearisation("structural").v: v}
    destab = tuple(name for name, sym in (("kp", p.kp), ("ki", p.ki), ("kd", p.kd))
                   if float(sp.diff(expr, sym).subs(at)) < 0)
    return PIDGainScaleClaim(factor, factor_value, turns, 1.0 / factor_value, diffs[0],
                             diffs[1], printed, rescaled, float(critical), destab)


# ============================================================================ ch3-1


@dataclass(frozen=True)
class ScalarReachingClaim:
    """``s_dot = -K sgn(s) + D sin(omega t)`` from ``s(0) = s0 > 0``, in continuous time.

    Attributes
    ----------
    k, disturbance, omega, s0, horizon : float
    guaranteed : bool
        ``K > D``: the reaching theorem applies (``|s|`` falls at rate ``>= K - D``).
    reached : bool
        ``s = 0`` within the horizon.
    reaching_time : float or None
        First zero of ``s0 - K t + (D/omega)(1 - cos omega t)`` (s).
    held : bool or None
        After reaching, ``|d(t)| <= K`` for the rest of the horizon: the condition for a
        sliding motion on ``s = 0`` (with ``|d| > K`` the disturbance pushes ``s``
        through zero). ``None`` if not reached.
    leaves_at : float or None
        First time after reaching at which ``|d| > K`` (s); ``None`` if it never does.
    """

    k: float
    disturbance: float
    omega: float
    s0: float
    horizon: float
    guaranteed: bool
    reached: bool
    reaching_time: float | None
    held: bool | None
    leaves_at: float | None


def claim_scalar_reaching(k: float, disturbance: float, omega: float = 2.0, s0: float = 1.0,
                          horizon: float = 6.0) -> ScalarReachingClaim:
    """When the scalar sliding variable of ch3-1 reaches ``s = 0``, and whether it stays.

    Parameters
    ----------
    k : float
        Switching gain (m/s^2), > 0.
    disturbance : float
        Amplitude ``D`` (m/s^2), >= 0.
    omega : float
        Disturbance frequency (rad/s), > 0.
    s0 : float
        Initial sliding variable (m/s), > 0.
    horizon : float
        Time searched (s), > 0.
    """
    from scipy.optimize import brentq

    k = check_positive("k", k)
    D = check_nonnegative("disturbance", disturbance)
    omega = check_positive("omega", omega, "rad/s")
    s0 = check_positive("s0", s0)
    horizon = check_positive("horizon", horizon, "s")

    def s(t):
        return s0 - k * t + D / omega * (1.0 - np.cos(omega * t))
    # the grid is finer than any interval on which s could dip below zero and back
    t = np.linspace(0.0, horizon, int(math.ceil(horizon * 1000)) + 1)
    below = np.nonzero(s(t) <= 0.0)[0]
    if len(below) == 0:
        return ScalarReachingClaim(k, D, omega, s0, horizon, k > D, False, None, None, None)
    i = int(below[0])
    t_r = float(brentq(s, t[i - 1], t[i], xtol=1e-12))
    after = np.linspace(t_r, horizon, max(int(math.ceil((horizon - t_r) * 1000)), 1) + 1)
    over = np.nonzero(np.abs(D * np.sin(omega * after)) > k)[0]
    leaves = float(after[over[0]]) if len(over) else None
    return ScalarReachingClaim(k, D, omega, s0, horizon, k > D, True, t_r, leaves is None,
                               leaves)


# ============================================================================ ISM, ch3-2


@dataclass(frozen=True)
class ISMRegion:
    """The conditions under which ch3-2's convergence argument holds, from the start.

    Attributes
    ----------
    k, epsilon, v_max, omega_max, sigma_d, e_sigma0 : float
    sigma_min : float
        ``sigma_d - 2 max(|e_sigma(0)|, epsilon)`` (m).
    conditions : dict
        name -> ``(left, right, holds)`` for ``k > v_max``, ``sigma_min > 0``,
        ``k > v_max/sigma_min + omega_max`` and ``k/epsilon > 2 g``.
    g : float or None
        ``v_max sqrt(1 + sigma_min^-4)`` (1/s), the bound on ``||d(L u_l)/dz||``;
        ``None`` when ``sigma_min <= 0``.
    """

    k: float
    epsilon: float
    v_max: float
    omega_max: float
    sigma_d: float
    e_sigma0: float
    sigma_min: float
    conditions: dict
    g: float | None

    @property
    def inside(self) -> bool:
        """Every condition holds: the errors converge from this start."""
        return all(h for _, _, h in self.conditions.values())

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the conditions that fail."""
        return tuple(n for n, (_, _, h) in self.conditions.items() if not h)


def ism_region(k: float, epsilon: float, v_max: float, omega_max: float, sigma_d: float,
               e_sigma0: float) -> ISMRegion:
    """Evaluate the region of ch3-2's theorem (gain bounds and the in-layer bound).

    Parameters
    ----------
    k : float
        Switching gain (1/s on the bearing, m/s on the separation), > 0.
    epsilon : float
        Boundary-layer width, > 0 (the argument inside the layer needs a layer).
    v_max, omega_max : float
        Bounds on the leader's speed (m/s) and turn rate (rad/s), >= 0.
    sigma_d : float
        Desired separation (m), > 0.
    e_sigma0 : float
        Initial separation error ``sigma_d - sigma(0)`` (m).
    """
    k = check_positive("k", k)
    epsilon = check_positive("epsilon", epsilon)
    v_max = check_nonnegative("v_max", v_max, "m/s")
    omega_max = check_nonnegative("omega_max", omega_max, "rad/s")
    sigma_d = check_positive("sigma_d", sigma_d, "m")
    e0 = check_finite("e_sigma0", e_sigma0)
    reg = C.ism_layer_region()
    gb = C.ism_gain_bounds()
    sigma_min = float(gb.sigma_min_bound.subs({M.formation_symbols().sigma_d: sigma_d,
                                               gb.e0: e0, gb.epsilon: epsilon}))
    cond = {"k > v_max": (k, v_max, k > v_max),
            "sigma_min > 0": (sigma_min, 0.0, sigma_min > 0)}
    g = None
    if sigma_min > 0:
        bearing = v_max / sigma_min + omega_max
        g = float(reg.g_bound.subs({reg.v_max: v_max, reg.sigma_min: sigma_min}))
        cond["k > v_max/sigma_min + omega_max"] = (k, bearing, k > bearing)
        cond["k/epsilon > 2 g"] = (k / epsilon, 2 * g, k / epsilon > 2 * g)
    else:
        cond["k > v_max/sigma_min + omega_max"] = (k, math.inf, False)
        cond["k/epsilon > 2 g"] = (k / epsilon, math.inf, False)
    return ISMRegion(k, epsilon, v_max, omega_max, sigma_d, e0, sigma_min, cond, g)


@dataclass(frozen=True)
class ISMStartClaim:
    """The ISM follower of the thesis' circle from a given start: region and run.

    Attributes
    ----------
    pose : tuple of float
        The follower's start pose (m, m, rad).
    region : ISMRegion
    converged : bool
        Both errors within ``tolerance`` (m, rad) over the last second of the run.
    final_error : tuple of float
        ``(|e_sigma|, |e_phi|)`` at the end (m, rad).
    min_sigma : float
        Smallest separation along the run (m).
    e0 : tuple of float
        ``(e_sigma(0), e_phi(0))`` (m, rad).
    tolerance, duration : float
    """

    pose: tuple[float, float, float]
    region: ISMRegion
    converged: bool
    final_error: tuple[float, float]
    min_sigma: float
    e0: tuple[float, float]
    tolerance: float
    duration: float


def claim_ism_start(pose=None, scenario: str = "analysis-fixed",
                    tolerance: float = 1e-3) -> ISMStartClaim:
    """Run the thesis' circle with the ISM follower started at ``pose``; evaluate the region.

    The leader's inputs are constant, so ``v_max = |v_l|`` and ``omega_max = |omega_l|``.

    Parameters
    ----------
    pose : sequence of 3 float, optional
        The ISM follower's start pose; default the scenario's.
    scenario : str
        A built-in scenario with a follower ``"ISM"`` and a constant-input leader.
    tolerance : float
        Band for "converged" (m and rad), > 0.
    """
    tolerance = check_positive("tolerance", tolerance)
    sc = load_scenario(scenario)
    motion = sc.leader.motion.spec()
    if motion.get("kind") != "constant":
        raise ParameterError(f"scenario must have a constant-input leader, {scenario!r} has "
                             f"{motion.get('kind')!r}")
    if pose is not None:
        pose = [check_finite(f"pose[{i}]", x) for i, x in enumerate(pose)]
        if len(pose) != 3:
            raise ParameterError(f"pose must have 3 entries (x, y, theta), got {len(pose)}")
        sc = sc.with_follower("ISM", pose=pose)
    fo = sc.follower("ISM")
    ctrl = fo.controller
    if ctrl.q != ctrl.p or ctrl.gain_matrix != "diagonal" or ctrl.start_on_surface:
        raise ParameterError("the region is derived for q = p, the diagonal gain matrix and "
                             f"the integral started at zero; got {ctrl!r}")
    r = simulate(sc)
    j = r.followers.index("ISM")
    es, ep = np.abs(r.e_sigma[:, j]), np.abs(r.e_phi[:, j])
    last = r.t >= r.t[-1] - 1.0
    region = ism_region(ctrl.k, ctrl.epsilon, abs(motion["v"]), abs(motion["omega"]),
                        fo.sigma_d, float(r.e_sigma[0, j]))
    return ISMStartClaim(tuple(float(x) for x in fo.pose), region,
                         bool(np.all(es[last] <= tolerance) and np.all(ep[last] <= tolerance)),
                         (float(es[-1]), float(ep[-1])), float(r.sigma[:, j].min()),
                         (float(r.e_sigma[0, j]), float(r.e_phi[0, j])), tolerance,
                         float(r.t[-1]))
