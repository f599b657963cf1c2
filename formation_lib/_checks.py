"""The scenario's cross-field rules and leader tree, for Python and the in-browser engine.

:mod:`~formation_lib.scenario` and :mod:`~formation_lib.simulator` call these functions;
``make js`` translates this file (``tools/pyjs.py``) to
``book/_static/live/engine/checks.gen.mjs``, which the engine calls. A rule changed here
changes in both. The functions keep to the plain subset the translator documents
(numbers, strings, lists, dicts and sets; f-strings with ``!r`` and ``g`` formats; ``for``,
``while``, ``if``; ``raise ScenarioError(...)``).
"""

from __future__ import annotations

import math
import sys
import unicodedata
from collections.abc import Mapping
from numbers import Real
from typing import Any

from ._rules import MESSAGES
from .errors import ParameterError, ScenarioError

__all__ = ["LEADER_NAME", "MAX_STEPS", "MAX_NESTING", "MAX_OBSTACLES", "whole_steps",
           "check_rate", "check_delay", "nesting", "check_leaders", "topological", "finite",
           "piecewise_segments", "check_ratio", "check_wheel", "robot_name",
           "RK4_STABILITY_LIMIT", "layer_rate", "layer_resolved", "unresolved_layer_message",
           "sampled_layer_rate", "sampled_layer_limit", "sampled_layer_stable",
           "unstable_sampled_layer_message", "check_separation"]

LEADER_NAME = "leader"
#: Most integration steps ``duration / dt`` in one run.
MAX_STEPS = 50_000_000
#: Deepest nesting of the free-form tables ``[notes]`` and ``[thesis]``.
MAX_NESTING = 32
#: Most ``[[obstacles]]`` in one scenario (the kernel's safety filter checks each).
MAX_OBSTACLES = 32
#: The largest finite float (an integer beyond it has no float).
MAX_FLOAT = sys.float_info.max
#: ``-z`` at the negative real root of ``R(z) = 1``, RK4's stability polynomial
#: ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`` (``tests/test_resolution.py`` solves it with
#: sympy): the largest ``(k / epsilon) dt`` at which RK4 does not amplify an ISM
#: boundary layer's mode (:mod:`formation_lib.resolution`).
RK4_STABILITY_LIMIT = 2.7852935634052816


def whole_steps(duration: float, dt: float) -> int:
    """The number of steps ``duration / dt``: at least 1, whole, at most :data:`MAX_STEPS`.

    Parameters
    ----------
    duration : float
        Length of the run (s), > 0.
    dt : float
        Integration step (s), > 0.
    """
    if dt > duration:
        raise ScenarioError(MESSAGES["dt"].format(duration=f"{duration:g}", got=repr(dt)))
    steps = duration / dt
    if steps > MAX_STEPS:
        raise ScenarioError(MESSAGES["max_steps"].format(
            max=f"{MAX_STEPS:.3g}", steps=f"{steps:.3g}", duration=f"{duration:g}",
            dt=f"{dt:g}"))
    if abs(steps - round(steps)) > 1e-9 * steps:
        raise ScenarioError(MESSAGES["whole_steps"].format(
            duration=f"{duration:g}", dt=f"{dt:g}", steps=f"{steps:.6g}",
            ceil=f"{math.ceil(steps) * dt:g}", floor=f"{math.floor(steps) * dt:g}"))
    return int(round(steps))


def check_rate(rate: float, duration: float, dt: float) -> None:
    """A control rate with one period per run at least, and a whole number of steps per period.

    Parameters
    ----------
    rate : float
        Control rate (Hz), > 0.
    duration, dt : float
        Length of the run and integration step (s).
    """
    if rate * duration < 1.0:
        raise ScenarioError(MESSAGES["rate_low"].format(inverse=f"{1 / duration:g}",
                                                        got=repr(rate)))
    if rate * dt > 1.0 + 1e-12:
        raise ScenarioError(MESSAGES["rate_high"].format(inverse=f"{1 / dt:g}", got=repr(rate)))
    per_step = 1.0 / (rate * dt)
    if abs(per_step - round(per_step)) > 1e-6:
        raise ScenarioError(MESSAGES["rate_steps"].format(dt=f"{dt:g}", got=repr(rate),
                                                          steps=f"{per_step:.4g}"))


def check_delay(delay: float, rate: float) -> None:
    """A measurement delay of a whole number (at most 1000) of control periods.

    Parameters
    ----------
    delay : float
        The delay (s), >= 0.
    rate : float
        Control rate (Hz), > 0.
    """
    period = 1.0 / rate
    n_delay = delay / period
    if abs(n_delay - round(n_delay)) > 1e-6 or n_delay > 1000:
        raise ScenarioError(MESSAGES["delay"].format(period=f"{period:g}", got=repr(delay)))


def check_ratio(where: str, q: int, p: int) -> None:
    """The exponent ratio ``q/p`` of the integral sliding mode is at most 1.

    Parameters
    ----------
    where : str
        The controller's path with its dot (``followers[0].controller.``), or "".
    q, p : int
        The odd numerator and denominator of the exponent (dimensionless).
    """
    if q > p:
        raise ParameterError(MESSAGES["ratio"].format(where=where, q=q, p=p))


def check_wheel(where: str, given: list, refined: bool) -> None:
    """Wheel limits come as a set (wheel_radius, track, wheel_speed_max).

    Parameters
    ----------
    where : str
        The limits table's path (``limits``, ``followers[0].limits``).
    given : list of str
        The wheel keys the table gives.
    refined : bool
        Whether the table refines limits that have a wheel radius already.
    """
    if given and len(given) != 3 and not refined:
        raise ScenarioError(MESSAGES["wheel"].format(where=where, given=", ".join(given)))


def robot_name(where: str, value: Any) -> str:
    """A robot name: non-empty, without commas, control or format characters, NFC-normalised.

    Parameters
    ----------
    where : str
        The field's path (``followers[0].name``).
    value : object
        The name given.
    """
    if not isinstance(value, str) or not value or "," in value:
        raise ScenarioError(MESSAGES["robot_name"].format(where=where, got=repr(value)))
    # Cs: a lone surrogate (JSON can carry one; UTF-8 cannot)
    if any(unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp", "Cs") for ch in value):
        raise ScenarioError(MESSAGES["control"].format(where=where, got=repr(value)))
    return unicodedata.normalize("NFC", value)


def nesting(value: Any) -> int:
    """Depth of nested tables and arrays, counted up to ``MAX_NESTING + 1`` (no recursion)."""
    deepest = 0
    stack = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        deepest = max(deepest, depth)
        if depth > MAX_NESTING:
            break
        if isinstance(item, Mapping):
            stack.extend([(v, depth + 1) for v in item.values()])
        elif isinstance(item, (list, tuple)):
            stack.extend([(v, depth + 1) for v in item])
    return deepest


def check_leaders(followers: list, names: set) -> None:
    """Every leader exists and every chain of leaders ends at the root (linear time).

    Parameters
    ----------
    followers : list
        The followers (each with ``name`` and ``leader``), in file order.
    names : set of str
        Every robot's name, the root leader's included.
    """
    by_name = {f.name: f for f in followers}
    for n, f in enumerate(followers):
        if f.leader != LEADER_NAME and f.leader not in by_name:
            raise ScenarioError(MESSAGES["no_leader"].format(n=n, name=repr(f.leader),
                                                             robots=", ".join(sorted(names))))
    done = {LEADER_NAME}
    for n, f in enumerate(followers):
        path: list[str] = []
        on_path: set[str] = set()
        cur = f.name
        while cur not in done:
            if cur in on_path:
                loop = path[path.index(cur):] + [cur]
                raise ScenarioError(MESSAGES["cycle"].format(n=n, loop=" -> ".join(loop),
                                                             leader=repr(LEADER_NAME)))
            path.append(cur)
            on_path.add(cur)
            cur = by_name[cur].leader
        done.update(path)


def topological(followers: list) -> list:
    """Followers in topological order, stable in file order, in linear time.

    The order is that of repeated passes over the file that place a follower once
    its leader is placed: a follower goes in its leader's pass if it comes after its
    leader in the file, else in the next pass.

    Parameters
    ----------
    followers : list
        The followers (each with ``name`` and ``leader``), in file order.
    """
    position = {f.name: n for n, f in enumerate(followers)}
    by_name = {f.name: f for f in followers}
    rank = {LEADER_NAME: 0}
    for f in followers:
        path = []
        cur = f
        while cur.name not in rank:  # walk up to a ranked robot, then rank the way down
            path.append(cur)
            if cur.leader in rank:
                break
            if len(path) > len(followers) or cur.leader not in by_name:
                raise ScenarioError("followers: every chain of leaders must end at "
                                    f"{LEADER_NAME!r}")
            cur = by_name[cur.leader]
        for g in reversed(path):
            late = g.leader != LEADER_NAME and position[g.leader] > position[g.name]
            rank[g.name] = rank[g.leader] + (1 if late else 0)
    return sorted(followers, key=lambda f: (rank[f.name], position[f.name]))


def finite(where: str, value: Any) -> float:
    """``value`` as a float if it is a finite number (not a bool), else the rules' error.

    Parameters
    ----------
    where : str
        The field's path in the message.
    value : object
        The value given (any unit).
    """
    if isinstance(value, bool) or not isinstance(value, Real):  # numpy's numbers are Real
        raise ParameterError(MESSAGES["number"].format(where=where, got=repr(value)))
    if isinstance(value, int):  # compared, not converted: float() of a huge one overflows
        huge = abs(value) > MAX_FLOAT
    else:
        huge = not math.isfinite(value)
    if huge:
        raise ParameterError(MESSAGES["finite"].format(where=where, got=repr(value)))
    return float(value)


def piecewise_segments(where: str, spec: Mapping) -> list:
    """The rows ``[t_start, v, omega]`` of a piecewise motion: from 0, strictly increasing.

    Parameters
    ----------
    where : str
        Where the motion table sits (``leader.motion``), for messages.
    spec : mapping
        The motion table, with ``segments``: rows of the start time (s), speed (m/s) and
        turn rate (rad/s) that hold until the next row's start.
    """
    if "segments" not in spec:
        raise ParameterError(f"{where}.segments is missing ([[t_start, v, omega], ...])")
    segs = spec["segments"]
    if not isinstance(segs, (list, tuple)):
        raise ParameterError(f"{where}.segments must be a list of [t_start, v, omega], "
                             f"got {segs!r}")
    if len(segs) == 0:
        raise ParameterError(f"{where}.segments must have at least one [t_start, v, omega]")
    rows = []
    last = -math.inf
    for n, row in enumerate(segs):
        if not isinstance(row, (list, tuple)) or len(row) != 3:
            raise ParameterError(f"{where}.segments[{n}] must be [t_start, v, omega], "
                                 f"got {row!r}")
        t0 = finite(f"{where}.segments[{n}].t_start", row[0])
        rows.append([t0, finite(f"{where}.segments[{n}].v", row[1]),
                     finite(f"{where}.segments[{n}].omega", row[2])])
        if n == 0 and t0 != 0.0:
            raise ParameterError(f"{where}.segments[0].t_start must be 0, got {t0!r}")
        if t0 <= last:
            raise ParameterError(f"{where}.segments[{n}].t_start must be > {last!r} (strictly "
                                 f"increasing), got {t0!r}")
        last = t0
    return rows


def layer_rate(kind: str, epsilon: float, k: float, q: int, p: int) -> float:
    """The boundary layer's decay rate ``k / epsilon`` (1/s) of a controller, or 0.0.

    Only an ISM (``kind`` "ism") with a layer (``epsilon > 0``) and ``q == p`` has one:
    the sign function has no layer, and a terminal form no linear rate (its surface's
    rate is not Lipschitz at zero; sampled, it has :func:`sampled_layer_rate`).

    Parameters
    ----------
    kind, epsilon, k
        As :func:`sampled_layer_rate`: the controller's kind, the layer's width, the
        switching gain.
    q, p : int
        The odd numerator and denominator of the exponent (dimensionless).
    """
    if q == p:
        return sampled_layer_rate(kind, epsilon, k)
    return 0.0


def layer_resolved(rate: float, dt: float) -> bool:
    """Whether RK4 at step ``dt`` (s) holds a layer of decay rate ``rate`` (1/s).

    Parameters
    ----------
    rate : float
        The layer's decay rate ``k / epsilon`` (1/s), >= 0.
    dt : float
        Integration step (s), > 0.
    """
    return rate * dt <= RK4_STABILITY_LIMIT


def unresolved_layer_message(names: str, dt: float, rate: float) -> str:
    """The warning for boundary layers of decay rate ``rate`` that ``dt`` does not resolve.

    Parameters
    ----------
    names : str
        The followers, as they are to be named (quoted, comma-separated).
    dt : float
        Integration step (s), > 0.
    rate : float
        The fastest of their layers' rates ``k / epsilon`` (1/s), > 0.
    """
    return MESSAGES["unresolved_layer"].format(
        names=names, dt=f"{dt:g}", ratio=f"{rate * dt:.3g}", limit=f"{RK4_STABILITY_LIMIT:.5g}",
        largest_dt=f"{RK4_STABILITY_LIMIT / rate:.3g}")


def sampled_layer_rate(kind: str, epsilon: float, k: float) -> float:
    """The boundary layer's loop gain ``k / epsilon`` (1/s) of a sampled controller, or 0.0.

    Every ISM with a layer (``epsilon > 0``) has one, the terminal forms (``q < p``)
    included: inside the layer the switching term is ``k S / epsilon`` whatever the
    surface, and a held command moves ``S`` by ``T k / epsilon`` times itself per period.
    The sign function has no layer.

    Parameters
    ----------
    kind : str
        The controller's kind ("ism", "pid", "backstepping", ...).
    epsilon : float
        The layer's width (the channel's unit), >= 0.
    k : float
        The switching gain (the channel's unit per s), > 0.
    """
    if kind == "ism" and epsilon > 0:
        return k / epsilon
    return 0.0


def sampled_layer_limit(delay_periods: int) -> float:
    """The largest stable ``a = T k / epsilon`` of a sampled boundary layer, dimensionless.

    Held over a period ``T`` and measured ``n`` periods late, the layer is the map
    ``S[j + 1] = S[j] - a S[j - n]``, with the characteristic polynomial
    ``z^(n + 1) - z^n + a``. Its roots leave the unit circle at
    ``a = 2 sin(pi / (4 n + 2))``: 2 without delay, 1 with one period, 0.618 with two.

    Parameters
    ----------
    delay_periods : int
        The measurement delay ``n`` in whole control periods, >= 0.
    """
    if not (delay_periods >= 0 and round(delay_periods) == delay_periods):
        raise ParameterError(f"delay_periods must be a whole number >= 0, got {delay_periods!r}")
    return 2.0 * math.sin(math.pi / (4 * delay_periods + 2))


def sampled_layer_stable(rate: float, period: float, delay_periods: int) -> bool:
    """Whether a layer of loop gain ``rate`` (1/s), held over ``period`` (s), is stable.

    Strictly below :func:`sampled_layer_limit`: at the limit a root lies on the unit
    circle and the layer's mode does not decay.

    Parameters
    ----------
    rate : float
        The layer's loop gain ``k / epsilon`` (1/s), >= 0.
    period : float
        The control period ``T`` (s), > 0.
    delay_periods : int
        The measurement delay in whole control periods, >= 0.
    """
    return rate * period < sampled_layer_limit(delay_periods)


def unstable_sampled_layer_message(names: str, sampling_rate: float, delay_periods: int,
                                   rate: float) -> str:
    """The caveat for sampled boundary layers of loop gain ``rate`` beyond their limit.

    Parameters
    ----------
    names : str
        The followers, as they are to be named (quoted, comma-separated).
    sampling_rate : float
        The control rate ``1 / T`` (Hz), > 0.
    delay_periods : int
        The measurement delay in whole control periods, >= 0.
    rate : float
        The largest of their layers' loop gains ``k / epsilon`` (1/s), > 0.
    """
    limit = sampled_layer_limit(delay_periods)
    return MESSAGES["unstable_sampled_layer"].format(
        names=names, rate=f"{sampling_rate:g}", delay=f"{delay_periods:g}",
        ratio=f"{rate / sampling_rate:.3g}", limit=f"{limit:.4g}",
        lowest_rate=f"{rate / limit:.3g}")


def check_separation(where: str, sigma_d: float, sigma_min: float) -> None:
    """A desired separation above the run's stop bound ``sigma_min``.

    A run stops once a separation falls below ``sigma_min`` (the models divide by it), so
    a slot at or below it could never be held.

    Parameters
    ----------
    where : str
        The follower's key prefix (``"followers[0]."``).
    sigma_d : float
        The desired separation (m), > 0.
    sigma_min : float
        The scenario's stop bound (m), > 0.
    """
    if not sigma_d > sigma_min:
        raise ScenarioError(MESSAGES["sigma_d_min"].format(where=where, sigma_min=f"{sigma_min:g}",
                                                           got=repr(sigma_d)))
