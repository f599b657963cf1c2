"""When the safety filter's barrier QP has a solution under input limits (issue 19, item 10).

The filter of :mod:`formation_lib.realism` (kernel: ``_safety_filter``) keeps, for a
follower ``i`` with front point ``p_i`` and front-point velocity ``u = M(theta, c) (v,
omega)``, one linear row ``a_k . u >= b_k`` per neighbour or obstacle, with ``a_k = 2 (p_i
- q_k)`` and

* the root leader ``j``: ``b = -alpha h + a . u_j`` (its velocity is known);
* another filtered follower: ``b = -alpha h / 2 + a . w``, ``w`` the root leader's
  front-point velocity: each robot of the pair keeps half of the pair's relative-velocity
  constraint, relative to a velocity both see alike;
* an unfiltered follower: ``b = -alpha h``;
* an obstacle of radius ``r``: ``b = -alpha (|p_i - o|^2 - (r + d_safe/2)^2)``;

with ``h = |p_i - q|^2 - d_safe^2``. It solves ``min |u - u_nom|^2`` over these rows
*without* the input limits, then saturates. So:

* **feasible** (:func:`barrier_feasibility`): the QP *with* the limits has a solution iff
  some admissible ``(v, omega)`` meets every row, i.e. iff the largest worst-row margin
  ``max_u min_k (a_k . M u - b_k)`` over the admissible box is ``>= 0`` (a linear
  programme). A sufficient condition: every ``b_k <= 0``, for then stopping (``u = 0``) is
  admissible and meets every row. That always holds for static obstacles and unfiltered
  neighbours outside their discs; it fails when a neighbour (or the shared reference)
  moves towards the robot faster than the barrier allows, e.g. a leader driving at a
  follower faster than the follower's top speed.
* **infeasible**: the kernel's filter returns the velocity with the smallest worst
  violation of the rows (:func:`formation_lib._laws.min_norm_qp_2d`, status 1), which
  the limits then saturate. The robot does its best against the worst barrier and the
  barrier condition, hence the theorem's guarantee, is lost for that step:
  :func:`filter_feasibility` finds those samples in a run.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

__all__ = ["BarrierQP", "barrier_feasibility", "barrier_rows", "binding_neighbours",
           "FilterFeasibility", "filter_feasibility", "stalled", "LayerDrift", "layer_drift"]

_S_CAP = 1.0e6          # bounds the LP's margin variable when no row binds


@dataclass(frozen=True)
class BarrierQP:
    """Feasibility of the barrier rows within the input limits.

    Attributes
    ----------
    feasible : bool
        ``margin >= -tol``.
    margin : float
        ``max`` over admissible ``(v, omega)`` of ``min_k (a_k . M u - b_k)`` (m^2/s).
    v, omega : float
        An admissible input attaining it (m/s, rad/s).
    stop_feasible : bool
        Every ``b_k <= 0``: stopping meets every row (sufficient for ``feasible``).
    """

    feasible: bool
    margin: float
    v: float
    omega: float
    stop_feasible: bool


def _limit(limits: Mapping[str, float], key: str) -> float:
    x = float(limits.get(key, math.inf))
    if not x > 0:
        raise ParameterError(f"limits[{key!r}] must be > 0, got {x!r}")
    return x


def barrier_feasibility(A, b, theta: float, c: float, limits: Mapping[str, float],
                        tol: float = 1e-9) -> BarrierQP:
    """Whether some admissible input meets every row ``A[k] . u >= b[k]``.

    Parameters
    ----------
    A : array_like, shape (m, 2)
        Rows ``a_k`` (m), in the world frame of the front-point velocity ``u``.
    b : array_like, shape (m,)
        Right-hand sides (m^2/s).
    theta, c : float
        Heading (rad) and front-point offset (m): ``u = M(theta, c) (v, omega)``.
    limits : mapping
        ``v_max`` (m/s), ``omega_max`` (rad/s) and optionally ``wheel_radius`` (m),
        ``track`` (m), ``wheel_speed_max`` (rad/s), as in a scenario's ``[limits]``;
        a missing limit is unbounded.
    tol : float
        Feasibility tolerance on the margin (m^2/s).
    """
    from scipy.optimize import linprog

    A = np.atleast_2d(np.asarray(A, dtype=float)).reshape(-1, 2)
    b = np.asarray(b, dtype=float).ravel()
    if len(A) != len(b):
        raise ParameterError(f"A and b must have one row each per constraint, got "
                             f"{len(A)} and {len(b)}")
    if not (math.isfinite(c) and c > 0):
        raise ParameterError(f"c must be > 0 m, got {c!r}")
    M = np.array([[math.cos(theta), -c * math.sin(theta)],
                  [math.sin(theta), c * math.cos(theta)]])
    AM = A @ M                                            # rows in (v, omega)
    v_max, w_max = _limit(limits, "v_max"), _limit(limits, "omega_max")
    rows = [np.r_[-AM[k], 1.0] for k in range(len(b))]
    rhs = list(-b)
    r_w = float(limits.get("wheel_radius", 0.0))
    if r_w > 0 and math.isfinite(float(limits.get("wheel_speed_max", math.inf))):
        rim = r_w * _limit(limits, "wheel_speed_max")
        half = 0.5 * _limit(limits, "track")
        for sv, sw in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            rows.append(np.array([sv, sw * half, 0.0]))
            rhs.append(rim)
    bounds = [(-v_max if math.isfinite(v_max) else None, v_max if math.isfinite(v_max) else None),
              (-w_max if math.isfinite(w_max) else None, w_max if math.isfinite(w_max) else None),
              (None, _S_CAP)]
    res = linprog(np.array([0.0, 0.0, -1.0]), A_ub=np.array(rows) if rows else None,
                  b_ub=np.array(rhs) if rhs else None, bounds=bounds, method="highs")
    if res.status != 0:
        raise ParameterError(f"the feasibility programme failed: {res.message}")
    v, w, s = (float(x) for x in res.x)
    return BarrierQP(bool(s >= -tol), s, v, w, bool(np.all(b <= 0.0)))


def barrier_rows(result, follower: str, k: int, d_safe: float, alpha: float,
                 labels: bool = False):
    """The filter's rows ``(A, b)`` for ``follower`` at recorded sample ``k`` of a run,
    rebuilt from the poses and applied inputs as the kernel builds them (module docs);
    with ``labels``, also the name of each row's robot (``"obstacle n"`` for obstacles).

    Parameters
    ----------
    result : SimulationResult
        A run with the safety filter.
    follower : str
        The follower's name.
    k : int
        Recorded sample (a count).
    d_safe : float
        Safe distance between front points (m), > 0.
    alpha : float
        Barrier rate (1/s), > 0.
    labels : bool, optional
        Also return the name of each row's robot.
    """
    sc = result.scenario
    robots = result.robots
    i = robots.index(follower)
    fp = np.stack([result[n].front_point[k] for n in robots])
    th = result.poses[k, :, 2]
    u = result.inputs[k]

    def c_of(j):
        if j == 0:
            return sc.c
        f = sc.follower(robots[j])
        return sc.c if f.c is None else f.c

    def velocity(j):
        return np.array([u[j, 0] * math.cos(th[j]) - c_of(j) * u[j, 1] * math.sin(th[j]),
                         u[j, 0] * math.sin(th[j]) + c_of(j) * u[j, 1] * math.cos(th[j])])

    def filtered(j):
        return sc.follower(robots[j]).safety is not None or sc.safety is not None

    w = velocity(0)
    A, b, names = [], [], []
    for j, name in enumerate(robots):
        if j == i:
            continue
        names.append(name)
        d = fp[i] - fp[j]
        h = float(d @ d - d_safe ** 2)
        a = 2.0 * d
        if j == 0:
            b.append(-alpha * h + float(a @ w))
        elif filtered(j):
            b.append(-0.5 * alpha * h + float(a @ w))
        else:
            b.append(-alpha * h)
        A.append(a)
    for n_o, o in enumerate(sc.obstacles or ()):
        names.append(f"obstacle {n_o}")
        d = fp[i] - np.asarray(o.center, dtype=float)
        radius = float(o.radius)
        A.append(2.0 * d)
        b.append(-alpha * (float(d @ d) - (radius + 0.5 * d_safe) ** 2))
    if labels:
        return np.array(A).reshape(-1, 2), np.array(b), tuple(names)
    return np.array(A).reshape(-1, 2), np.array(b)


def binding_neighbours(result, follower: str, k: int, d_safe: float, alpha: float,
                       tol: float = 1e-6) -> tuple[str, ...]:
    """The robots (or obstacles) whose row binds, ``|a . u - b| <= tol`` (m^2/s), at the
    velocity ``follower`` applied at recorded sample ``k``.

    Parameters
    ----------
    result : SimulationResult
        A run with the safety filter.
    follower : str
        The follower's name.
    k : int
        Recorded sample (a count).
    d_safe : float
        Safe distance between front points (m), > 0.
    alpha : float
        Barrier rate (1/s), > 0.
    tol : float, optional
        Slack below which a row binds (m^2/s).
    """
    A, b, names = barrier_rows(result, follower, k, d_safe, alpha, labels=True)
    j = result.robots.index(follower)
    spec = result.scenario.follower(follower)
    c = result.scenario.c if spec.c is None else spec.c
    th = float(result.poses[k, j, 2])
    v, w = (float(x) for x in result.inputs[k, j])
    u = np.array([v * math.cos(th) - c * w * math.sin(th), v * math.sin(th) + c * w * math.cos(th)])
    return tuple(n for n, slack in zip(names, A @ u - b) if abs(slack) <= tol)


@dataclass(frozen=True)
class FilterFeasibility:
    """Per recorded sample and follower: ``feasible`` (N, F) and ``margin`` (N, F, m^2/s);
    ``infeasible_samples``: how many samples had some follower's QP infeasible."""

    feasible: np.ndarray
    margin: np.ndarray
    infeasible_samples: int


def filter_feasibility(result, d_safe: float, alpha: float,
                       limits: Mapping[str, float]) -> FilterFeasibility:
    """:func:`barrier_feasibility` at every recorded sample of a run, for every follower.

    Parameters
    ----------
    result : SimulationResult
        A run with the safety filter.
    d_safe : float
        Safe distance between front points (m), > 0.
    alpha : float
        Barrier rate (1/s), > 0.
    limits : mapping
        Input limits ``v_max`` (m/s) and ``omega_max`` (rad/s).
    """
    if not (d_safe > 0 and alpha > 0):
        raise ParameterError(f"d_safe and alpha must be > 0, got {d_safe!r}, {alpha!r}")
    n, f = len(result.t), len(result.followers)
    feas = np.ones((n, f), dtype=bool)
    margin = np.full((n, f), np.nan)
    sc = result.scenario
    for j, name in enumerate(result.followers):
        spec = sc.follower(name)
        c = sc.c if spec.c is None else spec.c
        for k in range(n):
            A, b = barrier_rows(result, name, k, d_safe, alpha)
            qp = barrier_feasibility(A, b, float(result.poses[k, j + 1, 2]), c, limits)
            feas[k, j] = qp.feasible
            margin[k, j] = qp.margin
    return FilterFeasibility(feas, margin, int((~feas).any(axis=1).sum()))


def stalled(t, points: Mapping[str, np.ndarray], window: float,
            tol: float) -> tuple[str, ...]:
    """The robots whose point moved less than ``tol`` over the last ``window`` of a run.

    A follower held on a barrier while its slot moves on (a deadlock of the filter) is
    one of these; so is every robot that keeps its slot behind it in a chain.

    Parameters
    ----------
    t : array_like
        Sample times (s), increasing.
    points : mapping of str to array_like
        Each robot's point (front point), shape ``(len(t), 2)`` (m).
    window : float
        Length of the final stretch examined (s), in ``(0, t[-1] - t[0]]``.
    tol : float
        Largest distance (m, > 0) between the point's first and last position in the
        window, and from every position in it to the last, for a robot to count as
        stalled.

    Returns
    -------
    tuple of str
        The stalled robots, in the order of ``points``.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ParameterError("t must be a 1-D array of at least 2 sample times")
    span = float(t[-1] - t[0])
    if not 0 < window <= span:
        raise ParameterError(f"window must be in (0, {span:g}] s, got {window!r}")
    if not tol > 0:
        raise ParameterError(f"tol must be > 0 m, got {tol!r}")
    late = t >= t[-1] - window
    out = []
    for name, p in points.items():
        p = np.asarray(p, dtype=float)
        if p.shape != (t.size, 2):
            raise ParameterError(f"points[{name!r}] must have shape ({t.size}, 2), got "
                                 f"{p.shape}")
        if np.linalg.norm(p[late] - p[-1], axis=1).max() < tol:
            out.append(name)
    return tuple(out)


@dataclass(frozen=True)
class LayerDrift:
    """Where a saturated sliding variable is heading, from its late run.

    Attributes
    ----------
    rate : float
        Mean ``dS/dt`` over the stretch examined (unit of S per s).
    word : str
        "towards" (``|S|`` falls: the integral unwinds towards the layer) or "away from".
    predicted : float
        The time (s) at which ``|S|`` reaches ``epsilon`` at that rate; ``inf`` when it
        moves away from the layer.
    outside : bool
        ``|S| > epsilon`` at the end: the switching term is saturated, its push the full
        ``k`` whatever ``|S|``.
    """

    rate: float
    word: str
    predicted: float
    outside: bool


def layer_drift(t, S, epsilon: float, t_from: float) -> LayerDrift:
    """Extrapolate a sliding variable outside its boundary layer to the layer's edge.

    Outside the layer ``|S| <= epsilon`` the switching term is saturated, so a larger
    ``|S|`` pushes no harder; with a constant error ``e`` the integral part moves ``S`` at
    ``dS/dt = lambda e``, towards the layer or away from it.

    Parameters
    ----------
    t, S : array_like
        Sample times (s) and the sliding variable (its own unit, e.g. m), same length.
    epsilon : float
        Boundary-layer half width (unit of S, > 0).
    t_from : float
        Start (s) of the stretch whose mean rate is extrapolated, before ``t[-1]``.
    """
    t = np.asarray(t, dtype=float)
    S = np.asarray(S, dtype=float)
    if t.ndim != 1 or t.shape != S.shape or t.size < 2:
        raise ParameterError("t and S must be 1-D arrays of one equal length >= 2")
    if not epsilon > 0:
        raise ParameterError(f"epsilon must be > 0, got {epsilon!r}")
    if not t[0] <= t_from < t[-1]:
        raise ParameterError(f"t_from must be in [{t[0]:g}, {t[-1]:g}) s, got {t_from!r}")
    k0 = int(np.searchsorted(t, t_from))
    rate = float((S[-1] - S[k0]) / (t[-1] - t[k0]))
    end = abs(float(S[-1]))
    towards = rate * S[-1] < 0
    if end <= epsilon:
        predicted = float(t[-1])
    elif towards:
        predicted = float(t[-1] + (end - epsilon) / abs(rate))
    else:
        predicted = math.inf
    return LayerDrift(rate, "towards" if towards else "away from", predicted, end > epsilon)
