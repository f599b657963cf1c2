"""Checks for the chapter-3 exercises in which the reader writes a control law.

A law is a plain Python function in the book's notation (see
:mod:`formation_lib.user_laws`)::

    law(t, pose_f, pose_l, u_l, z_d, c, state) -> (u_f, state_rate)

:func:`check_law` runs it, as the only follower, behind a leader that drives a
straight line (1 m/s) and behind one that drives the thesis' circle (2 m/s,
1 rad/s), from the thesis' initial pose of section 4.5.1, and reports what it
measured: whether both formation errors are inside a band (default +-1e-3 m and
rad) over the last second of the run, with their final values, and, given a
Lyapunov function, whether it never increases along the run. A slow law that
converges after the run's end is reported as "not inside the band", with its
final errors: the check measures, it does not extrapolate.

Examples
--------
A proportional law on the front point (the desired point's velocity plus a
correction, mapped to the inputs by ``M^{-1}``) converges on both paths:

>>> import numpy as np
>>> from formation_lib import geometry, kinematics
>>> def proportional(t, pose_f, pose_l, u_l, z_d, c, state, k=2.0):
...     P_d = geometry.desired_point(pose_l, *z_d)
...     P_f = kinematics.front_point(pose_f, c)
...     th_l = pose_l[2]
...     P_d_dot = (u_l[0] * np.array([np.cos(th_l), np.sin(th_l)])
...                + u_l[1] * z_d[0] * np.array([-np.sin(z_d[1] + th_l),
...                                              np.cos(z_d[1] + th_l)]))
...     u_f = kinematics.inverse_velocity_map(pose_f[2], c) @ (P_d_dot + k * (P_d - P_f))
...     return u_f, ()
>>> check = check_law(proportional, name="P", duration=6.0)
>>> check.passed
True
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, SimulationDiverged, check_positive
from ..geometry import follower_frame_errors
from ..scenario import scenario_from_dict
from ..simulator import SimulationResult, simulate
from ..user_laws import FunctionLaw

__all__ = ["PATHS", "exercise_scenario", "PathCheck", "LawCheck", "check_law",
           "backstepping_lyapunov"]

#: The two leader motions of the check: name -> (v_l in m/s, omega_l in rad/s).
PATHS: dict[str, tuple[float, float]] = {"line": (1.0, 0.0), "circle": (2.0, 1.0)}

# the follower of the thesis' section 4.5.1 (scenario analysis-fixed)
_POSE = (-1.25, 1.5, 0.0)
_SIGMA_D = 1.5
_PHI_D = 2.0 * math.pi / 3.0
_C = 0.1

#: A Lyapunov function along a run: ``V(pose_f, pose_l, z_d, c, state)`` with the
#: poses of shape (n, 3) and the law's state of shape (n, n_states); returns V, shape (n,).
Lyapunov = Callable[..., np.ndarray]


def exercise_scenario(law: FunctionLaw, path: str, duration: float = 10.0,
                      dt: float = 0.002) -> dict:
    """The scenario of the check: one follower ``"F"`` running ``law`` behind the leader.

    Parameters
    ----------
    law : FunctionLaw
    path : {"line", "circle"}
    duration, dt : float
        Length of the run and step (s).

    Returns
    -------
    dict
        A scenario dictionary (see :func:`formation_lib.scenario_from_dict`).
    """
    if not isinstance(path, str) or path not in PATHS:  # a list: unhashable
        raise ParameterError(f"path must be one of {', '.join(map(repr, PATHS))}, got {path!r}")
    v, w = PATHS[path]
    return {"name": f"exercise-{path}", "duration": duration, "dt": dt, "c": _C,
            "leader": {"pose": [0.0, 0.0, 0.0],
                       "motion": {"kind": "constant", "v": v, "omega": w}},
            "followers": [{"name": "F", "leader": "leader", "pose": list(_POSE),
                           "sigma_d": _SIGMA_D, "phi_d": _PHI_D, "controller": law}]}


@dataclass(frozen=True)
class PathCheck:
    """What holds for a law on one path.

    Attributes
    ----------
    path : str
    converged : bool
        Both errors within ``tolerance`` (m, rad) over the last second of the run.
    final_error : tuple of float
        ``(|e_sigma|, |e_phi|)`` at the end (m, rad); NaN if the run diverged.
    diverged : str or None
        The simulator's message if the run stopped.
    V_increase : float or None
        Largest increase of the Lyapunov function between two recorded samples,
        relative to ``V(0)``; ``None`` when no Lyapunov function was given.
    V_nonincreasing : bool or None
        ``V_increase <= 1e-9`` (rounding of the integration).
    result : SimulationResult or None
        The run (its valid part if it diverged).
    tolerance : float
        The band (m and rad) that ``converged`` refers to.
    duration : float
        Length of the run (s).

    Notes
    -----
    ``converged`` is what was measured: both errors inside the band over the
    last second. A law that converges slowly fails it without diverging, so the
    report says "not inside the band" and gives the final errors, never "does
    not converge".
    """

    path: str
    converged: bool
    final_error: tuple[float, float]
    diverged: str | None
    V_increase: float | None
    V_nonincreasing: bool | None
    result: SimulationResult | None
    tolerance: float = 1e-3
    duration: float = 10.0

    def line(self) -> str:
        """One line of the report."""
        if self.diverged is not None:
            return f"{self.path}: diverged ({self.diverged})"
        es, ep = self.final_error
        band = (f"the +-{self.tolerance:g} band over the last second of the "
                f"{self.duration:g} s run")
        verdict = f"both errors inside {band}" if self.converged else f"not inside {band}"
        text = (f"{self.path}: {verdict} "
                f"(final |e_sigma| = {es:.1e} m, |e_phi| = {ep:.1e} rad)")
        if self.V_nonincreasing is not None:
            text += ("; V never increases" if self.V_nonincreasing else
                     f"; V INCREASES (by up to {self.V_increase:.1e} V(0))")
        return text


@dataclass(frozen=True)
class LawCheck:
    """The report of :func:`check_law`: one :class:`PathCheck` per path."""

    name: str
    paths: tuple[PathCheck, ...]

    @property
    def passed(self) -> bool:
        """Every path's errors are inside the band, and V never increases where checked."""
        return all(p.converged and p.V_nonincreasing is not False for p in self.paths)

    def report(self) -> str:
        """The report as text, one line per path and a verdict."""
        lines = [f"{self.name}:"] + [f"  {p.line()}" for p in self.paths]
        lines.append("  all checks hold" if self.passed else "  some checks fail")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.report()


def backstepping_lyapunov(k2: float, k3: float) -> Lyapunov:
    """``V = (x_fe^2 + y_fe^2)/2 + c k3 theta_fe^2 / (2 k2)`` with ``theta_d`` the law's state 0.

    Parameters
    ----------
    k2 : float
        Gain on ``y_fe`` (1/s), > 0.
    k3 : float
        Gain on ``theta_fe`` (m/(s rad)), > 0.
    """
    # "1" was a TypeError, inf a V of inf and NaN
    k2, k3 = check_positive("k2", k2, "1/s"), check_positive("k3", k3, "m/(s rad)")

    def V(pose_f, pose_l, z_d, c, state):
        x, y, th = follower_frame_errors(pose_l, pose_f, z_d[0], z_d[1], c,
                                         theta_d=state[:, 0])
        return 0.5 * (x * x + y * y) + c * k3 * th * th / (2.0 * k2)
    return V


def _one_path(ctrl: FunctionLaw, path: str, duration: float, dt: float, tolerance: float,
              lyapunov: Lyapunov | None) -> PathCheck:
    sc = scenario_from_dict(exercise_scenario(ctrl, path, duration, dt))
    try:
        r = simulate(sc)
        diverged = None
    except SimulationDiverged as exc:
        r, diverged = exc.partial, str(exc)
    if diverged is not None or len(r.t) < 2:
        return PathCheck(path, False, (math.nan, math.nan), diverged or "no samples", None,
                         None if lyapunov is None else False, r, tolerance, duration)
    sig = r["F"]
    es, ep = np.abs(sig.e_sigma), np.abs(sig.e_phi)
    last = r.t >= r.t[-1] - 1.0
    converged = bool(np.all(es[last] <= tolerance) and np.all(ep[last] <= tolerance))
    V_inc, V_ok = None, None
    if lyapunov is not None:
        states = r["F"].controller_state
        st = np.column_stack([states[n] for n in ctrl.states]) if ctrl.states else \
            np.zeros((len(r.t), 0))
        V = np.asarray(lyapunov(r["F"].pose, r["leader"].pose, (_SIGMA_D, _PHI_D), _C, st),
                       dtype=float)
        V_inc = float(max(np.max(np.diff(V)), 0.0) / max(V[0], 1e-300))
        V_ok = V_inc <= 1e-9
    return PathCheck(path, converged, (float(es[-1]), float(ep[-1])), None, V_inc, V_ok, r,
                     tolerance, duration)


def check_law(law: Callable, *, name: str = "your law", states: Sequence[str] = (),
              initial: Sequence[float] | None = None, lyapunov: Lyapunov | None = None,
              paths: Sequence[str] = ("line", "circle"), duration: float = 10.0,
              dt: float = 0.002, tolerance: float = 1e-3) -> LawCheck:
    """Run a reader's law on the line and the circle and report what holds.

    Parameters
    ----------
    law : callable
        ``law(t, pose_f, pose_l, u_l, z_d, c, state) -> (u_f, state_rate)``.
    name : str
        Label of the law in the report.
    states : sequence of str
        Names of the law's own states (for example ``("I_sigma", "I_phi")``).
    initial : sequence of float, optional
        Their initial values, in the law's own units (default zeros). A law that
        needs the initial pose (such as backstepping's ``theta_d(0) = theta_f(0)``)
        can read it from :data:`PATHS`' common start, heading 0 rad.
    lyapunov : callable, optional
        ``V(pose_f, pose_l, z_d, c, state)`` evaluated along each run (see
        :func:`backstepping_lyapunov`); the check then reports whether ``V`` ever
        increases.
    paths : sequence of {"line", "circle"}
    duration, dt : float
        Length of each run and its step (s).
    tolerance : float
        Convergence band for both errors (m and rad) over the last second.

    Returns
    -------
    LawCheck
        ``print(check)`` shows the report; ``check.passed`` the verdict.
    """
    if not callable(law):
        raise ParameterError(f"law must be a function, got {law!r}")
    tolerance = check_positive("tolerance", tolerance, "m and rad")  # "1": a TypeError
    if isinstance(paths, str):  # one path, not its letters
        paths = (paths,)
    ctrl = FunctionLaw(law, name=name, states=tuple(states), initial=initial)
    return LawCheck(name, tuple(_one_path(ctrl, p, duration, dt, tolerance, lyapunov)
                                for p in paths))
