"""Formations of many robots, and how errors travel along a chain (string stability).

A formation is a set of *slots*: where each follower's front point should be,
in the root leader's frame (x forward, y to the left, origin at the leader's
axle centre), plus a *topology*: whom each follower follows. From the slots
and the topology every follower gets its desired separation ``sigma_d`` and
bearing ``phi_d`` to its own leader (for a formation moving straight ahead:
every robot heading like the root leader, so a robot's axle centre lies ``c``
behind its front point). On a curve a chain of separation-bearing pairs is not
rigid: each pair keeps its own ``(sigma_d, phi_d)`` in its own leader's frame.

Builders (each returns a validated :class:`~formation_lib.Scenario`):

* :func:`line_abreast` -- side by side with the leader;
* :func:`wedge` -- a V behind the leader, two arms;
* :func:`column` -- one behind the other (a chain);
* :func:`tree` -- every robot leads ``branching`` robots behind it;
* :func:`echelon` -- a diagonal chain, each robot beside the one ahead, its slot a
  chosen distance ahead of (or behind) that robot's axle (a chosen link gain ``g``);
* :func:`formation_scenario` -- any slots and topology.

String stability (how an error at the head propagates along a chain):

* :func:`chain_of` -- the robots from the root leader down to a follower;
* :func:`position_errors` -- ``|P_f - P_d|``, each follower's front point to its
  desired point (m), the local error of every follower;
* :func:`peak_errors` -- the peak of that error per follower;
* :func:`chain_trend` -- the verdict word for peaks along a chain ("grows",
  "shrinks", "changes");
* :func:`amplification` -- ratios of successive peaks along a chain
  (all < 1: the error shrinks as it travels, the chain is string stable in the
  sense of the peak of the local errors);
* :func:`chain_response` -- a column that starts in formation except its head,
  which starts displaced: the run and the peaks along the chain.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..controllers import Controller
from ..errors import ParameterError
from ..motions import ConstantMotion, Motion
from ..scenario import LEADER_NAME, Scenario, scenario_from_dict

__all__ = ["formation_scenario", "line_abreast", "wedge", "column", "tree", "slot_geometry",
           "chain_of", "position_errors", "peak_errors", "amplification", "ChainResponse",
           "chain_response", "follower_names", "echelon", "chain_trend"]


def follower_names(n: int) -> tuple[str, ...]:
    """Default follower names ``F1`` ... ``Fn``."""
    return tuple(f"F{k}" for k in range(1, n + 1))


def _count(name: str, n: Any, low: int = 1, high: int = 64) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not low <= n <= high:
        raise ParameterError(f"{name} must be an integer in [{low}, {high}], got {n!r}")
    return int(n)


def _positive(name: str, x: Any, unit: str = "m") -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float, np.floating, np.integer)) \
            or not math.isfinite(float(x)) or float(x) <= 0:
        raise ParameterError(f"{name} must be a finite number > 0 {unit}, got {x!r}")
    return float(x)


def slot_geometry(slots, parents: Sequence[int], c: float | Sequence[float]
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Desired separation and bearing of every follower from the slots and topology.

    Parameters
    ----------
    slots : array_like, shape (F, 2)
        Front-point slots of the followers in the root leader's frame (m).
    parents : sequence of int, length F
        Leader of follower ``k``: ``-1`` for the root leader, otherwise the index
        of another follower (which must come earlier: ``parents[k] < k``).
    c : float or sequence of float
        Front-point offset of the followers (m); the root's axle is the origin.

    Returns
    -------
    sigma_d, phi_d : ndarray, shape (F,)
        ``sigma_d`` (m) from the leader's axle centre to the follower's slot and
        ``phi_d`` (rad) in the leader's frame, for a formation moving straight ahead.
    """
    slots = np.asarray(slots, dtype=float).reshape(-1, 2)
    n = len(slots)
    cs = np.broadcast_to(np.asarray(c, dtype=float), (n,))
    if len(parents) != n:
        raise ParameterError(f"parents must have one entry per slot ({n}), got {len(parents)}")
    sigma_d = np.empty(n)
    phi_d = np.empty(n)
    for k, p in enumerate(parents):
        if not -1 <= p < k:
            raise ParameterError(f"parents[{k}] must be -1 (root) or a follower index < {k}, "
                                 f"got {p!r}")
        axle = np.zeros(2) if p < 0 else slots[p] - np.array([cs[p], 0.0])
        rel = slots[k] - axle
        sigma_d[k] = math.hypot(rel[0], rel[1])
        if sigma_d[k] < 1e-9:
            raise ParameterError(f"slot {k} coincides with its leader's axle centre "
                                 f"(sigma_d = 0 is singular)")
        phi_d[k] = math.atan2(rel[1], rel[0])
    return sigma_d, phi_d


def formation_scenario(slots, parents: Sequence[int], controller: Controller
                       | Sequence[Controller], *, name: str = "formation",
                       motion: Motion | None = None, duration: float = 10.0,
                       dt: float = 0.001, c: float = 0.1, leader_pose=(0.0, 0.0, 0.0),
                       offset=(0.0, 0.0, 0.0), offsets=None, jitter=(0.0, 0.0),
                       seed: int = 0, names: Sequence[str] | None = None,
                       extra: Mapping[str, Any] | None = None,
                       description: str = "") -> Scenario:
    """A scenario for followers in ``slots`` with leaders ``parents``.

    Parameters
    ----------
    slots : array_like, shape (F, 2)
        Front-point slots in the root leader's frame (m).
    parents : sequence of int
        See :func:`slot_geometry`.
    controller : Controller or sequence of Controller
        One controller for every follower, or one per follower.
    name, description : str
        Scenario name and description.
    motion : Motion, optional
        The root leader's motion (default: straight ahead at 1 m/s).
    duration, dt, c : float
        Run length (s), step (s), front-point offset (m).
    leader_pose : (x, y, theta)
        Initial pose of the root leader.
    offset : (dx, dy, dtheta)
        Every follower starts displaced by ``(dx, dy)`` (m, leader frame) and
        turned by ``dtheta`` (rad) from its slot.
    offsets : array_like, shape (F, 3), optional
        Per-follower displacements ``(dx, dy, dtheta)`` (m, m, rad), added to ``offset``.
    jitter : (position_std, heading_std)
        Seeded Gaussian perturbation of the initial poses (m, rad).
    seed : int
        Seed of the jitter.
    names : sequence of str, optional
        Follower names (default ``F1``...).
    extra : mapping, optional
        Extra top-level scenario keys (``limits``, ``safety``, ``sampling``, ...).

    Returns
    -------
    Scenario
    """
    slots = np.asarray(slots, dtype=float).reshape(-1, 2)
    n = len(slots)
    _count("number of followers", n)
    c = _positive("c", c)
    sigma_d, phi_d = slot_geometry(slots, parents, c)
    names = tuple(names) if names is not None else follower_names(n)
    if len(names) != n:
        raise ParameterError(f"names must have {n} entries, got {len(names)}")
    if isinstance(controller, Controller):
        ctrls = [controller] * n
    else:
        ctrls = list(controller)
        if len(ctrls) != n or not all(isinstance(k, Controller) for k in ctrls):
            raise ParameterError(f"controller must be a Controller or {n} Controllers")
    motion = motion if motion is not None else ConstantMotion(1.0, 0.0)
    x0, y0, th0 = (float(v) for v in leader_pose)
    rot = np.array([[math.cos(th0), -math.sin(th0)], [math.sin(th0), math.cos(th0)]])
    disp = np.zeros((n, 3)) + np.asarray(offset, dtype=float)
    if offsets is not None:
        disp = disp + np.asarray(offsets, dtype=float).reshape(n, 3)
    pos_std, head_std = (float(v) for v in jitter)
    if pos_std < 0 or head_std < 0:
        raise ParameterError(f"jitter must be (position_std >= 0, heading_std >= 0), "
                             f"got {jitter!r}")
    if pos_std > 0 or head_std > 0:
        rng = np.random.default_rng(seed)
        noise = rng.standard_normal((n, 3))
        disp[:, :2] += pos_std * noise[:, :2]
        disp[:, 2] += head_std * noise[:, 2]
    followers = []
    for k in range(n):
        p = parents[k]
        heading = th0 + disp[k, 2]
        front = np.array([x0, y0]) + rot @ (slots[k] + disp[k, :2])
        axle = front - c * np.array([math.cos(heading), math.sin(heading)])
        followers.append({"name": names[k], "leader": LEADER_NAME if p < 0 else names[p],
                          "pose": [float(axle[0]), float(axle[1]), float(heading)],
                          "sigma_d": float(sigma_d[k]), "phi_d": float(phi_d[k]),
                          "controller": ctrls[k].spec()})
    data: dict[str, Any] = {"name": name, "duration": float(duration), "dt": float(dt),
                            "c": c, "leader": {"pose": [x0, y0, th0], "motion": motion.spec()},
                            "followers": followers}
    if description:
        data["description"] = description
    if extra:
        data.update(dict(extra))
    return scenario_from_dict(data)


def _alternating(n: int) -> list[tuple[int, int]]:
    """(side, rank) for n robots placed alternately left (+1) and right (-1)."""
    return [(1 if k % 2 == 0 else -1, k // 2 + 1) for k in range(n)]


def line_abreast(n_followers: int, controller: Controller, spacing: float = 0.6,
                 topology: str = "star", **kwargs: Any) -> Scenario:
    """Followers side by side with the leader, alternately left and right.

    ``topology``: ``"star"`` (every follower keeps its slot to the root leader)
    or ``"chain"`` (each follows its inner neighbour on the same side).
    Other keyword arguments go to :func:`formation_scenario`.

    Parameters
    ----------
    n_followers : int
        Number of followers (a count), >= 1.
    controller : Controller
        The controller of every follower.
    spacing : float
        Distance (m) between neighbouring slots (front points), > 0.
    topology : {"star", "chain"}
        Every follower keeps its slot to the root leader, or to its inner neighbour.
    **kwargs
        Passed to :func:`formation_scenario` (``motion``, ``duration`` in s, ``dt`` in s,
        ``c`` in m, ``extra``, ...).
    """
    n = _count("n_followers", n_followers)
    s = _positive("spacing", spacing)
    if topology not in ("star", "chain"):
        raise ParameterError(f"topology must be 'star' or 'chain', got {topology!r}")
    slots, parents, last = [], [], {1: -1, -1: -1}
    for k, (side, rank) in enumerate(_alternating(n)):
        slots.append((0.0, side * rank * s))
        parents.append(-1 if topology == "star" else last[side])
        last[side] = k
    kwargs.setdefault("name", f"line-abreast-{n}")
    return formation_scenario(slots, parents, controller, **kwargs)


def wedge(n_followers: int, controller: Controller, spacing: float = 0.6,
          half_angle: float = math.radians(35.0), topology: str = "arms",
          **kwargs: Any) -> Scenario:
    """A V (wedge) behind the leader: robot ``k`` of an arm at ``k * spacing`` along it.

    ``half_angle`` (rad) between each arm and the leader's backward axis.
    ``topology``: ``"arms"`` (a chain along each arm) or ``"star"``.

    Parameters
    ----------
    n_followers : int
        Number of followers (a count), >= 1.
    controller : Controller
        The controller of every follower.
    spacing : float
        Distance (m) between neighbouring slots (front points), > 0.
    half_angle : float
        Angle (rad) between each arm and the leader's backward axis.
    topology : {"arms", "star"}
        A chain along each arm, or every follower on the root leader.
    **kwargs
        Passed to :func:`formation_scenario` (``motion``, ``duration`` in s, ``dt`` in s,
        ``c`` in m, ``extra``, ...).
    """
    n = _count("n_followers", n_followers)
    s = _positive("spacing", spacing)
    a = _positive("half_angle", half_angle, "rad")
    if a >= math.pi / 2:
        raise ParameterError(f"half_angle must be < pi/2 rad, got {half_angle!r}")
    if topology not in ("arms", "star"):
        raise ParameterError(f"topology must be 'arms' or 'star', got {topology!r}")
    slots, parents, last = [], [], {1: -1, -1: -1}
    for k, (side, rank) in enumerate(_alternating(n)):
        slots.append((-rank * s * math.cos(a), side * rank * s * math.sin(a)))
        parents.append(-1 if topology == "star" else last[side])
        last[side] = k
    kwargs.setdefault("name", f"wedge-{n}")
    return formation_scenario(slots, parents, controller, **kwargs)


def column(n_followers: int, controller: Controller, spacing: float = 0.6,
           topology: str = "chain", **kwargs: Any) -> Scenario:
    """One robot behind the other, ``spacing`` apart (front points).

    ``topology``: ``"chain"`` (each follows the one ahead: ``phi_d = pi``) or
    ``"star"`` (every one keeps its distance to the root leader).

    Parameters
    ----------
    n_followers : int
        Number of followers (a count), >= 1.
    controller : Controller
        The controller of every follower.
    spacing : float
        Distance (m) between neighbouring slots (front points), > 0.
    topology : {"chain", "star"}
        Each robot follows the one ahead, or every one the root leader.
    **kwargs
        Passed to :func:`formation_scenario` (``motion``, ``duration`` in s, ``dt`` in s,
        ``c`` in m, ``extra``, ...).
    """
    n = _count("n_followers", n_followers)
    s = _positive("spacing", spacing)
    if topology not in ("chain", "star"):
        raise ParameterError(f"topology must be 'chain' or 'star', got {topology!r}")
    slots = [(-(k + 1) * s, 0.0) for k in range(n)]
    parents = [-1 if topology == "star" else k - 1 for k in range(n)]
    kwargs.setdefault("name", f"column-{n}")
    return formation_scenario(slots, parents, controller, **kwargs)


def echelon(n_followers: int, controller: Controller, lateral: float = 0.5,
            ahead: float = -0.1, c: float = 0.1, **kwargs: Any) -> Scenario:
    """A diagonal chain: each follower ``lateral`` (m) to the right of the robot ahead, its
    slot ``ahead`` (m) in front of that robot's axle centre along the heading (negative:
    behind it), so every link has ``sigma_d cos(phi_d) = ahead`` and link gain
    ``g = ahead / c`` (:mod:`formation_lib.symbolic.string_stability`).
    """
    n = _count("n_followers", n_followers)
    lat = _positive("lateral", lateral)
    if isinstance(ahead, bool) or not isinstance(ahead, (int, float, np.floating)) \
            or not math.isfinite(float(ahead)):
        raise ParameterError(f"ahead must be a finite distance (m), got {ahead!r}")
    c = _positive("c", c)
    slots = []
    x, y = c, 0.0                      # the root's front point: its axle is the origin
    for _ in range(n):
        x, y = x - c + float(ahead), y - lat
        slots.append((x, y))
    parents = [k - 1 for k in range(n)]
    kwargs.setdefault("name", f"echelon-{n}")
    return formation_scenario(slots, parents, controller, c=c, **kwargs)


def tree(n_followers: int, controller: Controller, spacing: float = 0.6,
         branching: int = 2, lateral: float | None = None, **kwargs: Any) -> Scenario:
    """A tree: every robot leads up to ``branching`` robots one row behind it.

    Robots are added breadth first. Rows are ``spacing`` apart; within the last
    row's leaves neighbours are ``lateral`` apart (default ``spacing``), and a
    parent sits at the mean of its children's lateral positions (a tidy layout,
    so no two slots coincide).

    Parameters
    ----------
    n_followers : int
        Number of followers (a count), >= 1.
    controller : Controller
        The controller of every follower.
    spacing : float
        Distance (m) between rows, > 0.
    branching : int
        Followers (a count) each robot leads, >= 1.
    lateral : float, optional
        Distance (m) between neighbouring leaves of the last row (default ``spacing``).
    **kwargs
        Passed to :func:`formation_scenario` (``motion``, ``duration`` in s, ``dt`` in s,
        ``c`` in m, ``extra``, ...).
    """
    n = _count("n_followers", n_followers)
    s = _positive("spacing", spacing)
    b = _count("branching", branching, 1, 8)
    lat = s if lateral is None else _positive("lateral", lateral)
    parent = [-1] * n                         # -1: root leader
    children: dict[int, list[int]] = {-1: []}
    queue = [-1]
    k = 0
    while k < n:
        p = queue.pop(0)
        for _ in range(b):
            if k >= n:
                break
            parent[k] = p
            children.setdefault(p, []).append(k)
            children.setdefault(k, [])
            queue.append(k)
            k += 1
    depth = {-1: 0}
    for k in range(n):
        depth[k] = depth[parent[k]] + 1
    lateral_pos: dict[int, float] = {}
    counter = [0]

    def place(node: int) -> float:
        kids = children.get(node, [])
        if not kids:
            y = counter[0] * lat
            counter[0] += 1
        else:
            y = float(np.mean([place(ch) for ch in kids]))
        lateral_pos[node] = y
        return y

    place(-1)
    y_root = lateral_pos[-1]
    slots = [(-depth[k] * s, -(lateral_pos[k] - y_root)) for k in range(n)]
    kwargs.setdefault("name", f"tree-{n}")
    return formation_scenario(slots, parent, controller, **kwargs)


def chain_of(scenario: Scenario, follower: str) -> tuple[str, ...]:
    """Robot names from the root leader down to ``follower`` (both included).

    Parameters
    ----------
    scenario : Scenario
        The formation.
    follower : str
        A follower's name.
    """
    out = [follower]
    cur = scenario.follower(follower)
    while cur.leader != LEADER_NAME:
        out.append(cur.leader)
        cur = scenario.follower(cur.leader)
    out.append(LEADER_NAME)
    return tuple(reversed(out))


def position_errors(result) -> np.ndarray:
    """``|P_f - P_d|`` (m) of every follower, shape (N, F), from the recorded poses.

    The distance of each follower's front point (true ``c``) from its desired
    point (``sigma_d``, ``phi_d`` in its own leader's frame): the local error.
    """
    out = np.empty((len(result.t), len(result.followers)))
    for j, name in enumerate(result.followers):
        out[:, j] = result[name].position_error
    return out


def peak_errors(result, followers: Sequence[str] | None = None, t_start: float = 0.0
                ) -> np.ndarray:
    """Peak local position error (m) of each follower after ``t_start`` (s).

    Parameters
    ----------
    result : SimulationResult
        A run (:func:`formation_lib.simulate`).
    followers : sequence of str, optional
        Followers (default: all).
    t_start : float
        Start (s) of the window.
    """
    names = list(followers) if followers is not None else list(result.followers)
    err = position_errors(result)
    mask = result.t >= t_start
    if not mask.any():
        raise ParameterError(f"t_start must be <= the run's end {result.t[-1]:g} s, "
                             f"got {t_start!r}")
    idx = [result.followers.index(n) for n in names]
    return err[mask][:, idx].max(axis=0)


def chain_trend(peaks, head: float = 1.0) -> str:
    """How peaks change down a chain, from the head's ``head`` through ``peaks`` (one per
    follower, in chain order): "grows" (none below the one ahead and some above),
    "shrinks" (each below the one ahead), else "changes"."""
    p = np.asarray(peaks, dtype=float).ravel()
    if p.size == 0 or not np.all(np.isfinite(p)) or not math.isfinite(head):
        raise ParameterError(f"peaks must be a non-empty sequence of finite numbers, got "
                             f"{peaks!r}")
    steps = np.diff(np.concatenate(([float(head)], p)))
    if np.all(steps >= 0) and np.any(steps > 0):
        return "grows"
    if np.all(steps < 0):
        return "shrinks"
    return "changes"


def amplification(peaks) -> np.ndarray:
    """``peaks[k+1] / peaks[k]``: how the peak error grows (> 1) or shrinks along a chain."""
    try:
        p = np.asarray(peaks, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"peaks must be an array of numbers, got {peaks!r}") from None
    if p.ndim != 1 or len(p) < 2:
        raise ParameterError("peaks must be a 1-D array with at least 2 entries")
    if not np.all(np.isfinite(p)):
        raise ParameterError(f"peaks must be finite, got {p.tolist()}")
    if np.any(p[:-1] <= 0):
        raise ParameterError("peaks must be > 0 (a zero peak has no ratio)")
    return p[1:] / p[:-1]


@dataclass(frozen=True)
class ChainResponse:
    """A column run whose head started displaced.

    Attributes
    ----------
    result : SimulationResult
    names : tuple of str
        Followers in chain order (head first).
    peaks : ndarray
        Peak local position error per follower (m).
    ratios : ndarray
        ``peaks[k+1] / peaks[k]``.
    errors : ndarray, shape (N, F)
        Local position errors (m).
    peak_omega : ndarray
        Peak ``|omega|`` of each follower (rad/s).
    """

    result: Any
    names: tuple[str, ...]
    peaks: np.ndarray
    ratios: np.ndarray
    errors: np.ndarray
    peak_omega: np.ndarray


def chain_response(controller: Controller, n_followers: int = 10, spacing: float = 0.6,
                   head_offset=(0.0, 0.3), motion: Motion | None = None,
                   duration: float = 8.0, dt: float = 0.002, c: float = 0.1,
                   topology: str = "chain",
                   extra: Mapping[str, Any] | None = None) -> ChainResponse:
    """Run a column whose head (``F1``) starts ``head_offset`` (m, leader frame) off its slot.

    Every robot behind the head is displaced with it, so at ``t = 0`` only the
    head has an error: whatever error the others show later came down the chain.
    With ``topology="star"`` every robot follows the root leader instead (the
    same slots) and only the head starts displaced, so nothing can travel down
    a chain: the reference case.

    Parameters
    ----------
    controller : Controller
        The controller of every follower.
    n_followers : int
        Number of followers (a count), >= 1.
    spacing : float
        Distance (m) between neighbouring slots (front points), > 0.
    head_offset : (float, float)
        The head's initial displacement (m, m) from its slot, in the leader's frame.
    motion : Motion, optional
        The root leader's motion (default: straight ahead at 1 m/s).
    duration : float
        Simulated time (s).
    dt : float
        Integration step (s).
    c : float
        Front-point offset (m) of every robot.
    topology : {"chain", "star"}
        Each robot follows the one ahead, or every one the root leader.
    extra : mapping, optional
        Extra top-level scenario keys (``limits``, ``safety``, ...).

    Raises
    ------
    SimulationDiverged
        If the run stops (the exception carries the partial run).
    """
    from ..simulator import simulate

    n = _count("n_followers", n_followers, 2)
    dx, dy = (float(v) for v in head_offset)
    offsets = np.zeros((n, 3))
    rows = slice(None) if topology == "chain" else slice(0, 1)
    offsets[rows, 0] = dx
    offsets[rows, 1] = dy
    sc = column(n, controller, spacing=spacing, topology=topology, motion=motion,
                duration=duration, dt=dt, c=c, offsets=offsets, extra=extra,
                name=f"{topology}-{n}")
    r = simulate(sc)
    names = follower_names(n)
    err = position_errors(r)
    peaks = err.max(axis=0)
    peak_omega = np.abs(r.inputs[:, 1:, 1]).max(axis=0)
    return ChainResponse(r, names, peaks, peaks[1:] / np.maximum(peaks[:-1], 1e-300), err,
                         peak_omega)
