"""Chapter 1's statement about the code, as a claim that can fail: how the simulator integrates.

The simulator (:mod:`formation_lib.simulator`) integrates the closed loop, poses and
controller states together, with the classical fourth-order Runge-Kutta method,
recomputing every input at every stage. It never calls
:func:`formation_lib.kinematics.exact_step`, the exact arc under constant inputs.
:func:`claim_simulator_integrator` checks both halves: the simulated closed loop
equals an RK4 integration of the kernel's right-hand side to rounding, and a robot
with constant inputs differs from the exact arc by RK4's truncation error, which
falls 2^4 = 16-fold when the step is halved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _kernel as K
from ..controllers import Backstepping
from ..errors import check_positive
from ..kinematics import integrate_constant
from ..scenario import Scenario, scenario_from_dict
from ..simulator import Formation, simulate

__all__ = ["IntegratorClaim", "integrator_scenario", "rk4_closed_loop",
           "claim_simulator_integrator"]


def integrator_scenario(dt: float, v: float = 1.0, omega: float = 2.0,
                        duration: float = 1.5) -> Scenario:
    """A leader on a circle (constant ``v`` m/s, ``omega`` rad/s) and one backstepping follower."""
    check_positive("dt", dt, "s")
    check_positive("duration", duration, "s")
    return scenario_from_dict({
        "name": "integrator-check", "duration": duration, "dt": dt, "c": 0.1,
        "leader": {"pose": [0.0, 0.0, 0.3], "motion": {"kind": "constant", "v": v,
                                                       "omega": omega}},
        "followers": [{"name": "F", "leader": "leader", "pose": [-0.6, 0.4, 0.2],
                       "sigma_d": 0.5, "phi_d": 2.0, "controller": Backstepping().spec()}]})


def rk4_closed_loop(scenario: Scenario) -> np.ndarray:
    """Classical RK4 of the kernel's closed-loop right-hand side; poses (n_steps + 1, R, 3).

    Written here, step by step, as the second method the simulator is compared with.
    """
    f = Formation.from_scenario(scenario)
    y = K.initial_state(f.poses, f.parent, f.kind, f.params, f.sigma_d, f.phi_d, f.c, f.ext)
    n_state = 3 + K.N_CTRL

    def rhs(t, state):
        return K.closed_loop_rhs(t, state, f.parent, f.kind, f.params, f.sigma_d, f.phi_d,
                                 f.c, f.ext, f.obstacles, f.n_obstacles, f.segments)
    h = scenario.dt
    out = [y.reshape(-1, n_state)[:, :3].copy()]
    for n in range(scenario.n_steps):
        t = n * h
        k1 = rhs(t, y)
        k2 = rhs(t + 0.5 * h, y + 0.5 * h * k1)
        k3 = rhs(t + 0.5 * h, y + 0.5 * h * k2)
        k4 = rhs(t + h, y + h * k3)
        y = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        out.append(y.reshape(-1, n_state)[:, :3].copy())
    return np.array(out)


def _pose_difference(a: np.ndarray, b: np.ndarray) -> float:
    """Largest difference of two pose arrays (..., 3); headings compared modulo 2 pi."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d[..., 2] = np.angle(np.exp(1j * d[..., 2]))
    return float(np.max(np.abs(d)))


@dataclass(frozen=True)
class IntegratorClaim:
    """How the simulator integrates, measured.

    Attributes
    ----------
    dt : tuple of float
        The two steps used (s): ``dt`` and ``dt / 2``.
    rk4_difference : float
        Largest difference (m, rad; headings modulo 2 pi) between the simulated
        poses of every robot and :func:`rk4_closed_loop`, at ``dt``.
    exact_difference : tuple of float
        Largest difference (m, rad) between the leader's simulated poses (constant
        inputs) and the exact arc :func:`formation_lib.kinematics.integrate_constant`,
        at ``dt`` and ``dt / 2``.
    order : float
        ``log2`` of the ratio of the two: RK4's global order (4).
    """

    dt: tuple[float, float]
    rk4_difference: float
    exact_difference: tuple[float, float]
    order: float

    @property
    def integrator(self) -> str:
        """``"RK4"`` when the simulator equals RK4 to rounding (1e-12) and differs from
        the exact arc at fourth order (``order`` within 0.3 of 4); ``"exact arcs"`` when it
        equals the exact arc to rounding; ``"other"`` otherwise."""
        if max(self.exact_difference) < 1e-12:
            return "exact arcs"
        if self.rk4_difference < 1e-12 and abs(self.order - 4.0) < 0.3:
            return "RK4"
        return "other"


def claim_simulator_integrator(dt: float = 0.05, v: float = 1.0, omega: float = 2.0,
                               duration: float = 1.5) -> IntegratorClaim:
    """Compare the simulator with RK4 of its own right-hand side and with the exact arc.

    Parameters
    ----------
    dt : float
        The coarser step (s), > 0; large enough that RK4's error is far above rounding.
    v, omega : float
        The leader's constant inputs (m/s, rad/s).
    duration : float
        Length of the runs (s), a multiple of ``dt``.
    """
    check_positive("dt", dt, "s")
    diffs = []
    rk4 = math.nan
    for h in (dt, dt / 2):
        sc = integrator_scenario(h, v, omega, duration)
        r = simulate(sc)
        sim = np.stack([r[name].pose for name in ("leader", "F")], axis=1)
        if h == dt:
            rk4 = _pose_difference(sim, rk4_closed_loop(sc))
        exact = integrate_constant(sc.leader.pose, np.array([v, omega]), r.t)
        diffs.append(_pose_difference(r["leader"].pose, exact))
    order = math.log2(diffs[0] / diffs[1]) if diffs[1] > 0 else math.inf
    return IntegratorClaim((dt, dt / 2), rk4, (diffs[0], diffs[1]), order)
