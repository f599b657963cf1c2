"""The signals of one robot in a run, by name, and the signals derived from them.

A :class:`~formation_lib.SimulationResult` stores every robot's histories in arrays
indexed by robot (``poses``, ``inputs``: the leader first) or by follower
(``sigma``, ``e_sigma``, ...: the leader has none). Indexing those arrays by hand
is an off-by-one waiting to happen; ``result["BS"]`` instead gives a
:class:`RobotSignals`, where every signal has a name, a unit and one definition:

>>> import formation_lib as fl
>>> result = fl.simulate("analysis-fixed")
>>> bs = result["BS"]
>>> bs.leader, bs.sigma.shape == bs.t.shape
('leader', True)
>>> float(abs(bs.e_sigma[-1])) < 1e-3                  # converged separation error (m)
True

The derived signals (front and desired points, the position error, the velocity
that would hold the formation exactly, the errors measured at the axle instead of
the front point, the convergence summary) are computed here and nowhere else;
plotting, the panels, the thesis tables and the notebooks read them from here.
Like python-control's ``TimeResponseData``, the result keeps the raw arrays for
speed and offers names on top of them.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any, Protocol

import numpy as np

from . import _laws as law
from .errors import ParameterError, ScenarioError, check_positive
from .metrics import (
    DEFAULT_TOLERANCE,
    _check_result,
    bearing_band_reference,
    chattering,
    chatters,
    convergence_time,
)
from .model import F_inverse, L_matrix

__all__ = ["RobotSignals", "RecordedRun", "NotAFollower", "FOLLOWER_SIGNALS", "ROBOT_SIGNALS",
           "convergence_summary"]

#: Signals every robot has: name -> unit.
ROBOT_SIGNALS: dict[str, str] = {
    "t": "s", "x": "m", "y": "m", "theta": "rad", "v": "m/s", "omega": "rad/s",
}
#: Signals only a follower has (measured to its own leader): name -> unit.
FOLLOWER_SIGNALS: dict[str, str] = {
    "sigma": "m", "phi": "rad", "e_sigma": "m", "e_phi": "rad", "position_error": "m",
}

_POINTS = ("front", "axle")


class RecordedRun(Protocol):
    """What the signals read of a run: the arrays of a
    :class:`~formation_lib.SimulationResult` (which satisfies this protocol).

    Written here, not imported from the simulator, so that the simulator can build on
    this module without this module depending on it.
    """

    t: np.ndarray
    robots: tuple[str, ...]
    poses: np.ndarray
    inputs: np.ndarray
    sigma: np.ndarray
    phi: np.ndarray
    e_sigma: np.ndarray
    e_phi: np.ndarray
    internals_raw: np.ndarray
    controller_states: np.ndarray
    min_distance: np.ndarray | None
    formation: Any

    @property
    def followers(self) -> tuple[str, ...]: ...

    def index(self, robot: str) -> int: ...

    def __getitem__(self, robot: str) -> RobotSignals: ...


class NotAFollower(ScenarioError, AttributeError):
    """A follower's signal asked of the root leader: a scenario error (``ValueError``),
    and an ``AttributeError`` so that ``hasattr(result["leader"], "sigma")`` is False."""


class RobotSignals:
    """The named signals of one robot of a :class:`~formation_lib.SimulationResult`.

    Attributes
    ----------
    name : str
        The robot's name.
    leader : str or None
        Its leader's name; ``None`` for the root leader.
    t : ndarray, shape (N,)
        Recorded times (s).
    x, y, theta : ndarray, shape (N,)
        Pose of the axle centre (m, m, rad; ``theta`` wrapped to [-pi, pi)).
    v, omega : ndarray, shape (N,)
        Applied inputs (m/s, rad/s).
    c : float
        Distance (m) of the front point ahead of the axle.

    Followers also have ``sigma``, ``phi`` (separation (m) and bearing (rad) of
    the front point from the leader's axle centre), ``e_sigma = sigma_d - sigma``,
    ``e_phi = wrap(phi_d - phi)``, ``sigma_d``, ``phi_d`` (the desired values) and
    the derived signals below; asking the root leader for one raises
    :class:`AttributeError` naming the robot.
    """

    def __init__(self, result: RecordedRun, name: str) -> None:
        self._result = result
        self.name = name
        self._i = result.index(name)
        form = result.formation
        self._parent = int(form.parent[self._i])
        self.leader = None if self._parent < 0 else result.robots[self._parent]
        self.c = float(form.c[self._i])

    def __repr__(self) -> str:
        role = "root leader" if self.leader is None else f"follower of {self.leader!r}"
        return f"<RobotSignals {self.name!r}: {role}, {len(self.t)} samples>"

    # ------------------------------------------------------------------ every robot
    @property
    def is_follower(self) -> bool:
        """Whether the robot follows a leader (the root leader does not)."""
        return self.leader is not None

    @property
    def t(self) -> np.ndarray:
        return self._result.t

    @property
    def pose(self) -> np.ndarray:
        """``(x, y, theta)``, shape (N, 3)."""
        return self._result.poses[:, self._i]

    @property
    def input(self) -> np.ndarray:
        """``(v, omega)``, shape (N, 2)."""
        return self._result.inputs[:, self._i]

    @property
    def x(self) -> np.ndarray:
        return self.pose[:, 0]

    @property
    def y(self) -> np.ndarray:
        return self.pose[:, 1]

    @property
    def theta(self) -> np.ndarray:
        return self.pose[:, 2]

    @property
    def v(self) -> np.ndarray:
        return self.input[:, 0]

    @property
    def omega(self) -> np.ndarray:
        return self.input[:, 1]

    @cached_property
    def front_point(self) -> np.ndarray:
        """The point ``c`` ahead of the axle centre (m), shape (N, 2)."""
        px, py = law.front_point.py_func(self.x, self.y, self.theta, self.c)
        return np.stack([px, py], axis=1)

    # ------------------------------------------------------------------ followers only
    def _follower(self, what: str) -> int:
        if self.leader is None:
            raise NotAFollower(f"{self.name!r} is the root leader: it has no {what} "
                                 "(only followers are measured against a leader)")
        return self._i - 1

    @property
    def sigma(self) -> np.ndarray:
        return self._result.sigma[:, self._follower("sigma")]

    @property
    def phi(self) -> np.ndarray:
        return self._result.phi[:, self._follower("phi")]

    @property
    def e_sigma(self) -> np.ndarray:
        return self._result.e_sigma[:, self._follower("e_sigma")]

    @property
    def e_phi(self) -> np.ndarray:
        return self._result.e_phi[:, self._follower("e_phi")]

    @property
    def sigma_d(self) -> float:
        """Desired separation (m)."""
        self._follower("sigma_d")
        return float(self._result.formation.sigma_d[self._i])

    @property
    def phi_d(self) -> float:
        """Desired bearing (rad), as the scenario stores it."""
        self._follower("phi_d")
        return float(self._result.formation.phi_d[self._i])

    @property
    def leader_signals(self) -> RobotSignals:
        """The signals of this robot's leader."""
        self._follower("leader")
        return self._result[self.leader]

    @cached_property
    def desired_point(self) -> np.ndarray:
        """Where the front point should be (m), shape (N, 2): ``sigma_d``, ``phi_d`` in the
        leader's frame, from the leader's axle centre."""
        self._follower("desired point")
        lead = self._result.poses[:, self._parent]
        px, py = law.desired_point.py_func(lead[:, 0], lead[:, 1], lead[:, 2],
                                           self.sigma_d, self.phi_d)
        return np.stack([px, py], axis=1)

    @cached_property
    def position_error(self) -> np.ndarray:
        """``|P_f - P_d|`` (m), shape (N,): the front point's distance from its slot."""
        return np.linalg.norm(self.front_point - self.desired_point, axis=1)

    @cached_property
    def formation_velocity(self) -> np.ndarray:
        """The input that holds the formation exactly, shape (N, 2) (m/s, rad/s).

        With zero formation error and ``z_dot = F u_f + L u_l = 0``,
        ``u* = -F^{-1}(sigma_d, gamma) L(sigma_d, phi_d) u_l``, where
        ``gamma = phi_d + theta_l - theta_f`` uses the follower's actual heading and
        ``u_l`` its leader's actual input. Once the errors have converged the
        follower's ``(v, omega)`` equals ``u*``.
        """
        self._follower("formation velocity")
        lead_pose = self._result.poses[:, self._parent]
        gamma = self.phi_d + lead_pose[:, 2] - self.theta
        sd = np.full_like(gamma, self.sigma_d)
        finv = F_inverse(sd, gamma, self.c)
        lmat = L_matrix(sd, np.full_like(gamma, self.phi_d))
        ul = self._result.inputs[:, self._parent]
        return -np.einsum("nij,njk,nk->ni", finv, lmat, ul)

    def errors(self, point: str = "front") -> dict[str, np.ndarray]:
        """Separation and bearing errors, measured at the front point or the axle centre.

        Parameters
        ----------
        point : {"front", "axle"}
            ``"front"`` (the book's definition, what the controllers regulate): from
            the leader's axle centre to the follower's front point. ``"axle"``: to the
            follower's axle centre instead.

        Returns
        -------
        dict
            ``{"separation": sigma_d - sigma (m), "bearing": wrap(phi_d - phi) (rad)}``.
        """
        if point not in _POINTS:
            raise ParameterError(f"point must be one of {_POINTS}, got {point!r}")
        self._follower("errors")
        if point == "front":
            return {"separation": self.e_sigma, "bearing": self.e_phi}
        lead = self._result.poses[:, self._parent]
        sigma, phi = law.separation_bearing.py_func(lead[:, 0], lead[:, 1], lead[:, 2],
                                                    self.x, self.y, self.theta, 0.0)
        return {"separation": self.sigma_d - sigma,
                "bearing": law.wrap.py_func(self.phi_d - phi)}

    @property
    def internals(self) -> dict[str, np.ndarray]:
        """The controller's named internals (e.g. ``S_sigma``, ``V``), each shape (N,)."""
        j = self._follower("controller")
        ctrl = self._result.formation.controllers[self._i]
        return {n: self._result.internals_raw[:, j, m] for m, n in enumerate(ctrl.internal_names)}

    @property
    def controller_state(self) -> dict[str, np.ndarray]:
        """The controller's own states (integrals, filter states, reference heading)."""
        j = self._follower("controller")
        ctrl = self._result.formation.controllers[self._i]
        return {n: self._result.controller_states[:, j, m]
                for m, n in enumerate(ctrl.state_names)}

    @property
    def min_distance(self) -> np.ndarray | None:
        """Distance (m) from the front point to the nearest other robot's, or None."""
        j = self._follower("min_distance")
        md = self._result.min_distance
        return None if md is None else md[:, j]

    def to_dict(self) -> dict[str, np.ndarray]:
        """Every time signal of this robot by name (the follower signals for followers)."""
        out = {n: getattr(self, n) for n in ROBOT_SIGNALS}
        if self.is_follower:
            out.update({n: getattr(self, n) for n in FOLLOWER_SIGNALS})
        return out


def convergence_summary(result: RecordedRun, band_v: float = 0.05,
                        band_omega: float = 0.05, tol: float = DEFAULT_TOLERANCE,
                        residual_after: float | None = None,
                        chatter_window: tuple[float, float] = (0.0, 0.5)
                        ) -> dict[str, dict[str, Any]]:
    """What the thesis' chapter-4 claims are about, per follower.

    Parameters
    ----------
    result : SimulationResult
    band_v, band_omega : float
        Bands (m/s, rad/s) for the velocity convergence times.
    tol : float
        Relative band of the error convergence times (default ±0.66 % of the
        desired value, as in Table 4.1).
    residual_after : float, optional
        Start (s) of the window of the residual errors (default: half the run).
    chatter_window : (float, float)
        Window (s) in which omega's slope reversals are counted (the start, where
        the thesis reports chattering; later reversals on a curved path are the
        path's, not chattering).

    Returns
    -------
    dict
        ``{follower: {...}}`` with ``t_sigma``, ``t_phi`` (s, or None: the error
        is outside the band at the end), ``t_v``, ``t_omega`` (s: the time after
        which ``|v - v*|`` and ``|omega - omega*|`` stay within their bands, where
        ``(v*, omega*)`` is :attr:`RobotSignals.formation_velocity`),
        ``peak_v``, ``peak_omega`` (m/s, rad/s), ``residual_sigma`` (m),
        ``residual_phi`` (rad) (largest ``|e|`` after ``residual_after``),
        ``reversals`` (slope reversals of omega in ``chatter_window``,
        :func:`formation_lib.metrics.chattering`), ``chatter_burst`` and
        ``chatter_burst_path`` (the longest burst of fast slope reversals of omega's
        deviation from its formation value, in ``chatter_window`` and over the whole run:
        :func:`formation_lib.metrics.chatters`, the book's definition of chattering).
    """
    _check_result(result)  # None was an AttributeError
    if len(result.t) == 0:  # t[-1] was an IndexError
        raise ParameterError("result has no samples (a run stopped at its first step): "
                             "no convergence to summarise")
    band_v = check_positive("band_v", band_v, "m/s")  # named, not as convergence_time's tol
    band_omega = check_positive("band_omega", band_omega, "rad/s")
    t = result.t
    t_res = t[-1] / 2 if residual_after is None else float(residual_after)
    late = t >= t_res
    win = (t >= chatter_window[0]) & (t <= chatter_window[1])
    out: dict[str, dict[str, Any]] = {}
    for name in result.followers:
        s = result[name]
        ustar = s.formation_velocity
        out[name] = {
            "t_sigma": convergence_time(t, s.e_sigma, tol, "desired", s.sigma_d),
            # the band of follower_metrics: the same slot (-pi/2 or 3 pi/2) has one band
            "t_phi": convergence_time(t, s.e_phi, tol, "desired",
                                      bearing_band_reference(s.phi_d)),
            "t_v": convergence_time(t, s.v - ustar[:, 0], band_v, "absolute"),
            "t_omega": convergence_time(t, s.omega - ustar[:, 1], band_omega, "absolute"),
            "peak_v": float(np.max(np.abs(s.v))),
            "peak_omega": float(np.max(np.abs(s.omega))),
            "residual_sigma": float(np.max(np.abs(s.e_sigma[late]))),
            "residual_phi": float(np.max(np.abs(s.e_phi[late]))),
            "reversals": chattering(t[win], s.omega[win])["reversals"],
            "chatter_burst": chatters(t, s.omega, tuple(chatter_window),
                                      reference=ustar[:, 1])["burst"],
            "chatter_burst_path": chatters(t, s.omega, reference=ustar[:, 1])["burst"],
        }
    return out
