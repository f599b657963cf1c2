"""Scenarios: a formation, its controllers and a run, as data (TOML).

The schema (all lengths in m, angles in rad, times in s)::

    name = "analysis-circle"
    duration = 10.0
    dt = 0.001
    c = 0.1
    [leader]
    pose = [0.0, 0.0, 0.0]
    motion = { kind = "constant", v = 2.0, omega = 1.0 }
    [[followers]]
    name = "ISM"
    leader = "leader"            # or the name of another follower
    pose = [-1.25, 1.5, 0.0]
    sigma_d = 1.5
    phi_d = 2.0943951023931953
    controller = { kind = "ism", lambda = 1.0, k = 7.0, epsilon = 0.01 }

Optional top-level keys: ``description`` (str), ``sigma_min`` (m, default
1e-3: runs stop when a separation falls below it, so every ``sigma_d`` must exceed
it), ``record_every`` (record
every n-th step), ``[sampling]`` with ``rate`` (Hz; sampled-data control with
zero-order hold) and ``delay`` (s), and the free-form tables ``[notes]``
(choices made where the thesis is silent, with reasons) and ``[thesis]``
(which section, figures and tables the run reproduces). A follower may
override ``c`` and set ``c_model`` (the controller's value of ``c``).

Realism (see :mod:`formation_lib.realism`): ``[noise]``, ``[[obstacles]]``, and
``[limits]``, ``[disturbance]``, ``[safety]`` either at the top level (for
every follower) or inside a follower (overriding the top level).

Unknown keys are errors (they are usually typos); new keys are added to this
module so that old files keep loading.

Rules that hold everywhere: numbers are TOML numbers (``k = 7``, never
``k = "7"``); ``duration`` is a whole number of steps ``dt`` and at most
:data:`MAX_STEPS` of them; ``record_every`` is at most the number of steps;
robot names are non-empty, without commas, control characters or lone
surrogates, and unique after Unicode (NFC) normalisation.
``followers = []`` is valid: the leader is simulated alone. A scenario file is UTF-8 (a leading
byte-order mark is accepted and ignored, as by the book's in-browser engine) and
at most :data:`MAX_SCENARIO_BYTES` long; free-form tables nest at most
:data:`MAX_NESTING` levels. A key given twice in one table is refused with the
key named (JSON would silently keep the last value). A number too large for a
float (a 401-digit integer) is refused with its field named, as non-finite.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import sys
import tomllib
import unicodedata
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from . import _rules
from ._checks import (
    LEADER_NAME,
    MAX_NESTING,
    MAX_OBSTACLES,
    MAX_STEPS,
    check_delay,
    check_leaders,
    check_rate,
    check_separation,
    nesting,
    robot_name,
    whole_steps,
)
from .controllers import Controller, controller_from_spec
from .errors import ParameterError, ScenarioError
from .motions import Motion, motion_from_spec
from .realism import (
    Disturbance,
    Limits,
    Noise,
    Obstacle,
    Safety,
    disturbance_from_spec,
    limits_from_spec,
    noise_from_spec,
    obstacle_from_spec,
    safety_from_spec,
)

__all__ = ["Scenario", "LeaderSpec", "FollowerSpec", "load_scenario", "scenario_from_dict",
           "builtin_scenarios", "LEADER_NAME"]

#: Largest scenario file :func:`load_scenario` reads (bytes); override with its
#: ``max_bytes`` argument. Real scenarios are a few kB.
MAX_SCENARIO_BYTES = 4 * 1024 * 1024
# MAX_STEPS, MAX_NESTING and MAX_OBSTACLES live in ._checks, beside the rules that read them
# (the engine's translation of those rules reads the same values).

_TOP_KEYS = set(_rules.TOP["keys"])
_REQUIRED_TOP = tuple(_rules.TOP["required"])
_LEADER_KEYS = set(_rules.LEADER["keys"])
_FOLLOWER_KEYS = set(_rules.FOLLOWER["keys"])
_REQUIRED_FOLLOWER = tuple(_rules.FOLLOWER["required"])
_SAMPLING_KEYS = set(_rules.SAMPLING["keys"])


@dataclass(frozen=True)
class LeaderSpec:
    """The root leader: initial pose ``(x, y, theta)`` and its motion."""

    pose: tuple[float, float, float]
    motion: Motion


@dataclass(frozen=True)
class FollowerSpec:
    """A follower: whom it follows, where it starts, the formation it keeps, how.

    Attributes
    ----------
    name : str
        Unique robot name.
    leader : str
        ``"leader"`` or the name of another follower.
    pose : tuple of 3 floats
        Initial pose ``(x, y, theta)``.
    sigma_d : float
        Desired separation (m), > 0.
    phi_d : float
        Desired bearing (rad), in the leader's frame.
    controller : Controller
    c : float or None
        Front-point offset (m) overriding the scenario's ``c``.
    c_model : float or None
        The controller's value of ``c`` (model mismatch); defaults to the robot's.
    limits, disturbance, safety : optional
        Realism features of this follower (:mod:`formation_lib.realism`).
    """

    name: str
    leader: str
    pose: tuple[float, float, float]
    sigma_d: float
    phi_d: float
    controller: Controller
    c: float | None = None
    c_model: float | None = None
    limits: Limits | None = None
    disturbance: Disturbance | None = None
    safety: Safety | None = None


@dataclass(frozen=True)
class Scenario:
    """A complete, validated simulation scenario. Build with :func:`load_scenario`."""

    name: str
    duration: float
    dt: float
    c: float
    leader: LeaderSpec
    followers: tuple[FollowerSpec, ...]
    description: str = ""
    sigma_min: float = 1.0e-3
    record_every: int = 1
    sampling_rate: float | None = None
    sampling_delay: float = 0.0
    noise: Noise | None = None
    obstacles: tuple[Obstacle, ...] = ()
    notes: Mapping[str, Any] = field(default_factory=dict)
    thesis: Mapping[str, Any] = field(default_factory=dict)
    source: str | None = None

    @property
    def n_steps(self) -> int:
        """Number of integration steps, ``round(duration / dt)``."""
        return int(round(self.duration / self.dt))

    def follower(self, name: str) -> FollowerSpec:
        """The follower called ``name``."""
        wanted = unicodedata.normalize("NFC", name) if isinstance(name, str) else name
        for f in self.followers:
            if f.name == wanted:
                return f
        raise ScenarioError(f"no follower named {name!r}; followers: "
                            f"{', '.join(f.name for f in self.followers)}")

    def replace(self, **changes: Any) -> Scenario:
        """Copy with top-level fields changed, validated again."""
        merged = {**self.to_dict(), **_to_dict_changes(changes, self)}
        for key in ("sampling", "noise", "obstacles"):  # None: none
            if key in merged and merged[key] is None:
                del merged[key]
        return scenario_from_dict(merged, source=self.source)

    def with_follower(self, name: str, /, **changes: Any) -> Scenario:
        """Copy with one follower's fields changed (``controller`` may be a Controller).

        Parameters
        ----------
        name : str
            The follower's name (positional: ``name=...`` among the changes renames it).
        **changes
            Its fields to change (``controller``, ``sigma_d`` (m), ``phi_d`` (rad), ``pose``,
            ``name``, ...); ``controller`` may be a :class:`~formation_lib.Controller`.
        """
        wanted = self.follower(name).name  # as stored (NFC): a decomposed name changed none
        data = self.to_dict()
        for f in data["followers"]:
            if f["name"] == wanted:
                for key, value in changes.items():
                    f[key] = value.spec() if isinstance(value, Controller) else value
        return scenario_from_dict(data, source=self.source)

    def to_json(self, indent: int | None = 2) -> str:
        """The scenario as JSON, with the keys of the TOML schema.

        What the book's in-browser engine reads; :func:`load_scenario` reads it
        back (a ``.json`` file, or the parsed dictionary) to the same scenario.
        Values TOML has and JSON lacks (dates in ``notes``) become strings.
        ``indent`` is ``None`` (one line) or the spaces per level, an integer >= 0.
        """
        if indent is not None and (isinstance(indent, bool) or not isinstance(
                indent, (int, np.integer)) or indent < 0):
            raise ParameterError(f"indent must be None or an integer >= 0, got {indent!r}")
        return json.dumps(self.to_dict(), indent=None if indent is None else int(indent),
                          allow_nan=False, default=str)

    def to_dict(self) -> dict:
        """Plain dictionary in the TOML schema (round-trips through :func:`scenario_from_dict`)."""
        out: dict[str, Any] = {
            "name": self.name, "duration": self.duration, "dt": self.dt, "c": self.c,
            "leader": {"pose": list(self.leader.pose), "motion": self.leader.motion.spec()},
            "followers": [],
        }
        if self.description:
            out["description"] = self.description
        if self.sigma_min != 1.0e-3:
            out["sigma_min"] = self.sigma_min
        if self.record_every != 1:
            out["record_every"] = self.record_every
        if self.sampling_rate is not None:
            out["sampling"] = {"rate": self.sampling_rate}
            if self.sampling_delay:
                out["sampling"]["delay"] = self.sampling_delay
        if self.noise is not None:
            out["noise"] = self.noise.spec()
        if self.obstacles:
            out["obstacles"] = [o.spec() for o in self.obstacles]
        if self.notes:
            out["notes"] = dict(self.notes)
        if self.thesis:
            out["thesis"] = dict(self.thesis)
        for f in self.followers:
            d = {"name": f.name, "leader": f.leader, "pose": list(f.pose),
                 "sigma_d": f.sigma_d, "phi_d": f.phi_d, "controller": f.controller.spec()}
            if f.c is not None:
                d["c"] = f.c
            if f.c_model is not None:
                d["c_model"] = f.c_model
            if f.limits is not None:
                d["limits"] = f.limits.spec()
            if f.disturbance is not None:
                d["disturbance"] = f.disturbance.spec()
            if f.safety is not None:
                d["safety"] = f.safety.spec()
            out["followers"].append(d)
        return out


def _to_dict_changes(changes: Mapping[str, Any], current: Scenario) -> dict:
    """``changes`` of :meth:`Scenario.replace` in the keys of the scenario file.

    A sampling field not given keeps the scenario's value: a new ``sampling_delay`` alone
    removed the sampling layer (its rate read as ``None``), a new ``sampling_rate`` reset
    the delay to 0.
    """
    out = dict(changes)
    if "leader" in out and isinstance(out["leader"], LeaderSpec):
        out["leader"] = {"pose": list(out["leader"].pose), "motion": out["leader"].motion.spec()}
    if "sampling_rate" in out or "sampling_delay" in out:
        rate = out.pop("sampling_rate", current.sampling_rate)
        delay = out.pop("sampling_delay", current.sampling_delay if rate is not None else 0.0)
        if rate is not None:
            out["sampling"] = {"rate": rate, "delay": delay}
        elif isinstance(delay, bool) or delay != 0:
            raise ScenarioError(f"sampling_delay needs a sampling_rate (the scenario has "
                                f"none), got sampling_delay = {delay!r}")
        else:
            out["sampling"] = None
    # a Noise or Obstacle as its table; anything else as given, for the loader to judge
    if isinstance(out.get("noise"), Noise):
        out["noise"] = out["noise"].spec()
    if isinstance(out.get("obstacles"), (list, tuple)):
        out["obstacles"] = [o.spec() if isinstance(o, Obstacle) else o for o in out["obstacles"]]
    return out


def _digits(value: int) -> int:
    """Decimal digits of ``abs(value)``, without ``str`` (which refuses over 4300 digits)."""
    return max(1, math.ceil(abs(value).bit_length() * math.log10(2)))


def _huge_integers(data: Mapping) -> None:
    """Refuse an integer beyond the largest float anywhere but the free-form tables.

    ``float()`` of such an integer raises ``OverflowError``, which names no field;
    JavaScript reads the same text as infinity. Either way it is not finite.
    """
    stack: list[tuple[str, Any]] = [(str(k), v) for k, v in data.items()
                                    if k not in ("notes", "thesis")]
    stack.reverse()
    while stack:
        where, value = stack.pop()
        if isinstance(value, int) and not isinstance(value, bool) \
                and abs(value) > sys.float_info.max:
            raise ScenarioError(f"{where} must be finite, got a whole number of "
                                f"{_digits(value)} digits (the largest float is "
                                f"{sys.float_info.max:.3g})")
        if isinstance(value, Mapping):
            stack.extend(reversed([(f"{where}.{k}", v) for k, v in value.items()]))
        elif isinstance(value, (list, tuple)):
            stack.extend(reversed([(f"{where}[{n}]", v) for n, v in enumerate(value)]))


def _plain_number(value: Any) -> Any:
    """A numpy real number (a scalar or a 0-d array) as Python's ``int`` or ``float``.

    A dictionary built in Python holds them (``sigma_d = np.linspace(...)[k]``): they are
    numbers, as the controllers' own checks agree; anything else is returned unchanged.
    """
    if isinstance(value, (np.integer, np.floating)) or (
            isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"):
        return value.item()
    return value


def _number(where: str, value: Any, rule: tuple = ("finite", "")) -> float:
    """A number checked against its rule (:mod:`._rules`): ``("positive", "m")``, ..."""
    got = repr(value)
    value = _plain_number(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(_rules.MESSAGES["number"].format(where=where, got=got))
    try:
        x = float(value)
    except OverflowError:
        raise ScenarioError(f"{where} must be finite, got a whole number of "
                            f"{_digits(value)} digits") from None
    if not math.isfinite(x):
        raise ScenarioError(_rules.MESSAGES["finite"].format(where=where, got=got))
    message = _rules.number_message(where, value, rule[0], rule[1])
    if message:
        raise ScenarioError(message)
    return x


def _field(table: dict, where: str, data: Mapping, key: str) -> float:
    """Field ``key`` of ``data`` (or its default) checked against ``table``'s rule for it."""
    value = data[key] if key in data else table["defaults"][key]
    return _number(f"{where}{key}", value, table["fields"][key])


def _bad(message: str, /, **args: Any) -> ScenarioError:
    """The error of template ``message`` of the rules (``formation_lib._rules.MESSAGES``)."""
    return ScenarioError(_rules.MESSAGES[message].format(**args))


def _pose(where: str, value: Any) -> tuple[float, float, float]:
    if isinstance(value, np.ndarray) and value.ndim == 1:  # a numpy row, as Python numbers
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        raise _bad("pose", where=where, got=repr(value))
    if len(value) != 3:
        raise _bad("pose_length", where=where, n=len(value))
    return tuple(_number(f"{where}[{n}]", v) for n, v in enumerate(value))  # type: ignore


def _check_keys(where: str, data: Mapping, allowed: set, required: tuple) -> None:
    for key in required:
        if key not in data:
            raise ScenarioError(_rules.MESSAGES["missing"].format(where=where, key=key))
    for key in data:
        if key not in allowed:
            hint = _closest(key, allowed)
            raise ScenarioError(_rules.MESSAGES["unknown"].format(
                where=where, key=key, hint=f" (did you mean {hint!r}?)" if hint else "",
                allowed=", ".join(sorted(allowed))))


def _closest(key: str, allowed: set) -> str | None:
    import difflib
    match = difflib.get_close_matches(str(key), sorted(allowed), n=1, cutoff=0.6)
    return match[0] if match else None


#: Instance attribute (not a field) that :func:`scenario_from_dict` sets on what it builds.
_CHECKED = "_checked_by_loader"


def scenario_from_dict(data: Mapping[str, Any], source: str | None = None) -> Scenario:
    """Validate a dictionary in the TOML schema and build a :class:`Scenario`.

    Parameters
    ----------
    data : mapping
        The scenario in the TOML schema (see this module's docstring).
    source : str, optional
        Where it came from (a file name), for error messages.

    Raises
    ------
    ScenarioError
        With a one-line message naming the field and its allowed range.
    """
    if not isinstance(data, Mapping):
        raise _bad("scenario", got=type(data).__name__)
    _check_keys("", data, _TOP_KEYS, _REQUIRED_TOP)
    _huge_integers(data)
    name = data["name"]
    if not isinstance(name, str) or not name:
        raise _bad("name", got=repr(name))
    if any(unicodedata.category(ch) == "Cc" for ch in name):
        raise _bad("control", where="name", got=repr(name))
    duration = _field(_rules.TOP, "", data, "duration")
    dt = _field(_rules.TOP, "", data, "dt")
    n_steps = whole_steps(duration, dt)
    c = _field(_rules.TOP, "", data, "c")
    sigma_min = _field(_rules.TOP, "", data, "sigma_min")
    record_every = _plain_number(data.get("record_every",
                                          _rules.TOP["defaults"]["record_every"]))
    if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
        raise _bad("record_every", got=repr(record_every))
    if record_every > n_steps:
        raise _bad("record_steps", n=n_steps, got=repr(record_every))
    description = data.get("description", _rules.TOP["defaults"]["description"])
    if not isinstance(description, str):
        raise _bad("description", got=repr(description))

    sampling_rate = None
    if "sampling" in data:
        samp = data["sampling"]
        if not isinstance(samp, Mapping):
            raise _bad("sampling", got=repr(samp))
        _check_keys("sampling.", samp, _SAMPLING_KEYS, _rules.SAMPLING["required"])
        sampling_rate = _field(_rules.SAMPLING, "sampling.", samp, "rate")
        check_rate(sampling_rate, duration, dt)
        sampling_delay = _field(_rules.SAMPLING, "sampling.", samp, "delay")
        check_delay(sampling_delay, sampling_rate)
    else:
        sampling_delay = 0.0
    noise = None
    if "noise" in data:
        noise = noise_from_spec(data["noise"], "noise")
        if sampling_rate is None:
            raise _bad("noise")
    obstacles = []
    if "obstacles" in data:
        if not isinstance(data["obstacles"], (list, tuple)):
            raise _bad("array", where="obstacles", got=repr(data["obstacles"]))
        for n, o in enumerate(data["obstacles"]):
            obstacles.append(obstacle_from_spec(o, f"obstacles[{n}]"))
        if len(obstacles) > MAX_OBSTACLES:
            raise _bad("obstacles_max", max=MAX_OBSTACLES, n=len(obstacles))
    default_limits = limits_from_spec(data["limits"], "limits") if "limits" in data else None
    default_dist = (disturbance_from_spec(data["disturbance"], "disturbance")
                    if "disturbance" in data else None)
    default_safety = safety_from_spec(data["safety"], "safety") if "safety" in data else None
    for free in ("notes", "thesis"):
        if free in data and not isinstance(data[free], Mapping):
            raise _bad("not_table", where=free, got=repr(data[free]))
        if free in data and nesting(data[free]) > MAX_NESTING:
            raise _bad("nested", where=free, max=MAX_NESTING)

    lead = data["leader"]
    if not isinstance(lead, Mapping):
        raise _bad("leader", got=repr(lead))
    _check_keys("leader.", lead, _LEADER_KEYS, _rules.LEADER["required"])
    leader_pose = _pose("leader.pose", lead["pose"])
    try:
        motion = motion_from_spec(lead["motion"], "leader.motion")
    except ParameterError as exc:
        raise ScenarioError(str(exc)) from None

    raw = data["followers"]
    if not isinstance(raw, (list, tuple)):
        raise _bad("array", where="followers", got=repr(raw))
    followers = []
    names = {LEADER_NAME}
    for n, f in enumerate(raw):
        where = f"followers[{n}]."
        if not isinstance(f, Mapping):
            raise _bad("not_table", where=f"followers[{n}]", got=repr(f))
        _check_keys(where, f, _FOLLOWER_KEYS, _REQUIRED_FOLLOWER)
        fname = robot_name(f"{where}name", f["name"])
        if fname in names:
            raise _bad("name_twice", where=where, name=repr(fname), leader=repr(LEADER_NAME))
        names.add(fname)
        fleader = f["leader"]
        if not isinstance(fleader, str):
            raise _bad("leader_name", where=where, got=repr(fleader))
        fleader = unicodedata.normalize("NFC", fleader)
        pose = _pose(f"{where}pose", f["pose"])
        sigma_d = _field(_rules.FOLLOWER, where, f, "sigma_d")
        check_separation(where, sigma_d, sigma_min)
        phi_d = _field(_rules.FOLLOWER, where, f, "phi_d")
        fc = _field(_rules.FOLLOWER, where, f, "c") if "c" in f else None
        c_model = _field(_rules.FOLLOWER, where, f, "c_model") if "c_model" in f else None
        try:
            ctrl = controller_from_spec(f["controller"], f"{where}controller")
        except ParameterError as exc:
            raise ScenarioError(str(exc)) from None
        flimits = (limits_from_spec(f["limits"], f"{where}limits", default_limits)
                   if "limits" in f else default_limits)
        fdist = (disturbance_from_spec(f["disturbance"], f"{where}disturbance")
                 if "disturbance" in f else default_dist)
        fsafe = safety_from_spec(f["safety"], f"{where}safety") if "safety" in f else default_safety
        followers.append(FollowerSpec(fname, fleader, pose, sigma_d, phi_d, ctrl, fc, c_model,
                                      flimits, fdist, fsafe))

    check_leaders(followers, names)

    scenario = Scenario(name=name, duration=duration, dt=dt, c=c,
                        leader=LeaderSpec(leader_pose, motion), followers=tuple(followers),
                        description=description, sigma_min=sigma_min,
                        record_every=record_every, sampling_rate=sampling_rate,
                        sampling_delay=sampling_delay, noise=noise, obstacles=tuple(obstacles),
                        notes=dict(data.get("notes", {})), thesis=dict(data.get("thesis", {})),
                        source=source)
    # every part of a scenario is frozen, so what passed these checks stays valid: the mark
    # spares load_scenario a second round (two thirds of simulate_batch's own time for
    # 1,000 gain sets); a scenario built by hand or by dataclasses.replace has none
    object.__setattr__(scenario, _CHECKED, True)
    return scenario


def _defaults(cls, attrs: Mapping[str, str] | None = None) -> dict:
    """Scenario key -> default of a dataclass's fields (``lambda`` for the field ``lam``)."""
    keys = {attr: key for key, attr in (attrs or {}).items()}
    return {keys.get(f.name, f.name): f.default for f in dataclasses.fields(cls)
            if f.default is not dataclasses.MISSING}


def engine_schema() -> dict:
    """The scenario rules as data, for the book's in-browser engine.

    The tables of ``formation_lib._rules`` (keys, required keys, field rules, message
    templates), each with the defaults of the dataclass it builds and its columns of the
    kernel's rows (``ROW``, ``EXT``), and this module's limits. ``make js`` writes them to
    ``book/_static/live/engine/scenario.gen.mjs``, which the engine validates with and
    fills its kernel rows from; ``make js-check`` fails when that file is stale.

    Returns
    -------
    dict
        JSON-ready, except that a default of no limit is ``inf`` (JavaScript ``Infinity``).
    """
    from .controllers import CONTROLLER_KINDS
    from .motions import ConstantMotion, PiecewiseMotion, SPathMotion, TrackedPath
    from .realism import Disturbance, Limits, Noise, Safety

    def with_defaults(table: dict, defaults: dict) -> dict:
        return {**table, "defaults": {k: v for k, v in defaults.items() if k in table["keys"]}}

    motions = {"constant": ConstantMotion, "s_path": SPathMotion, "track": TrackedPath}
    realism = {"limits": Limits, "disturbance": Disturbance, "safety": Safety, "noise": Noise}
    return {
        "bounds": _rules.BOUNDS,  # the messages: rules.gen.mjs, translated from _rules
        "limits": {"LEADER_NAME": LEADER_NAME, "MAX_STEPS": MAX_STEPS,
                   "MAX_NESTING": MAX_NESTING, "MAX_OBSTACLES": MAX_OBSTACLES,
                   "MAX_EXACT_INTEGER": _rules.MAX_EXACT_INTEGER},
        "top": _rules.TOP, "sampling": _rules.SAMPLING, "leader": _rules.LEADER,
        "follower": _rules.FOLLOWER, "controller_aliases": _rules.CONTROLLER_ALIASES,
        "controllers": {kind: {**with_defaults(table, _defaults(CONTROLLER_KINDS[kind],
                                                                table.get("attrs"))),
                               "internal_names": list(CONTROLLER_KINDS[kind].internal_names),
                               "state_names": list(CONTROLLER_KINDS[kind].state_names),
                               "code": CONTROLLER_KINDS[kind].kind_code,
                               "row": CONTROLLER_KINDS[kind].ROW}
                        for kind, table in _rules.CONTROLLERS.items()},
        "motions": {kind: {**with_defaults(table, _defaults(motions[kind]) if kind in motions
                                           else {}),
                           "row": {**motions, "piecewise": PiecewiseMotion}[kind].ROW}
                    for kind, table in _rules.MOTIONS.items()},
        "realism": {kind: {**with_defaults(table, _defaults(realism[kind]) if kind in realism
                                           else {}),
                           "ext": getattr(realism.get(kind), "EXT", ())}
                    for kind, table in _rules.REALISM.items()},
    }


def _reject_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")


class _Table(dict):
    """A JSON object as parsed, remembering the first key it held twice."""

    duplicate: str | None = None


def _table_of_pairs(pairs: list[tuple[str, Any]]) -> _Table:
    out = _Table()
    for key, value in pairs:
        if key in out and out.duplicate is None:
            out.duplicate = key
        out[key] = value
    return out


def _duplicate_key(value: Any) -> str | None:
    """Path (``followers[0].controller.kind``) of the first key a parsed JSON object repeats."""
    stack: list[tuple[str, Any]] = [("", value)]
    while stack:
        where, item = stack.pop()
        if isinstance(item, _Table):
            if item.duplicate is not None:
                return f"{where}.{item.duplicate}" if where else item.duplicate
            stack.extend(reversed([(f"{where}.{k}" if where else k, v)
                                   for k, v in item.items()]))
        elif isinstance(item, list):
            stack.extend(reversed([(f"{where}[{n}]", v) for n, v in enumerate(item)]))
    return None


_TOML_POSITION = re.compile(r"\(at line (\d+), column \d+\)|\(at end of document\)")
_TOML_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?\s*(?:#.*)?$")
_TOML_KEY = re.compile(r"^\s*([^=#]+?)\s*=")


def _toml_key(part: str) -> str:
    return ".".join(k.strip().strip("\"'") for k in part.split("."))


def _toml_duplicate(text: str, exc: tomllib.TOMLDecodeError) -> str | None:
    """The dotted path of the key a TOML file repeats, from tomllib's error position."""
    message = str(exc)
    if not message.startswith(("Cannot overwrite", "Cannot declare", "Duplicate")):
        return None
    inline = re.match(r"Duplicate inline table key '([^']+)'", message)
    lines = text.splitlines()
    where = _TOML_POSITION.search(message)
    if where is None or not lines:
        return None
    line = int(where.group(1)) - 1 if where.group(1) else len(lines) - 1
    while line > 0 and not lines[line].strip():
        line -= 1
    line = min(line, len(lines) - 1)
    table, arrays = "", {}
    for n in range(line + 1):
        header = _TOML_HEADER.match(lines[n])
        if header:
            name = _toml_key(header.group(2))
            if header.group(1) == "[[":
                arrays[name] = arrays.get(name, -1) + 1
                table = f"{name}[{arrays[name]}]"
            else:
                table = name
            if n == line:
                return table
    key = _TOML_KEY.match(lines[line])
    if inline:
        name = (_toml_key(key.group(1)) + "." if key else "") + inline.group(1)
    elif key:
        name = _toml_key(key.group(1))
    else:
        return None
    return f"{table}.{name}" if table else name


def _builtin_dir():
    return resources.files("formation_lib") / "scenarios"


def builtin_scenarios() -> dict[str, str]:
    """Names of the built-in scenarios mapped to their one-line descriptions."""
    out = {}
    for entry in sorted(_builtin_dir().iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            try:
                with entry.open("rb") as fh:
                    data = tomllib.load(fh)
            except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
                raise ScenarioError(f"built-in scenario file {entry.name} is damaged: not "
                                    f"valid TOML ({exc}); reinstall formation_lib") from None
            out[entry.name[:-5]] = str(data.get("description", "")).strip().splitlines()[0] \
                if data.get("description") else ""
    return out


def _read_limited(path: Path, max_bytes: int) -> bytes:
    """The file's bytes, refusing files over ``max_bytes`` before reading them whole."""
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read ({exc.strerror})") from None
    if size > max_bytes:
        raise ScenarioError(f"{path}: scenario file of {size} bytes exceeds the limit of "
                            f"{max_bytes} bytes (max_bytes)")
    try:
        with path.open("rb") as fh:
            raw = fh.read(max_bytes + 1)  # special files report size 0: read at most the limit
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read ({exc.strerror})") from None
    if len(raw) > max_bytes:
        raise ScenarioError(f"{path}: scenario file exceeds the limit of {max_bytes} bytes "
                            f"(max_bytes)")
    return raw


def load_scenario(name_or_path: str | Path | Mapping | Scenario,
                  max_bytes: int = MAX_SCENARIO_BYTES) -> Scenario:
    """Load a built-in scenario by name, a TOML or JSON file by path, or validate a dictionary.

    A file whose name ends in ``.json`` is read as JSON (what
    :meth:`Scenario.to_json` and ``python -m formation_lib export`` write, and
    what the book's live panels keep in ``data-spec``); any other file as TOML.

    Parameters
    ----------
    name_or_path : str, Path, dict or Scenario
        A built-in name, a path to a TOML file, a dictionary in the schema, or a scenario.
    max_bytes : int
        Largest file accepted (bytes), default :data:`MAX_SCENARIO_BYTES`.

    Raises
    ------
    ScenarioError
        The file does not exist, is too large, is not TOML (or JSON), or does not follow
        the schema.
    """
    if isinstance(name_or_path, Scenario):
        # built by hand or by dataclasses.replace: validate it as a file would be
        if not vars(name_or_path).get(_CHECKED, False):
            scenario_from_dict(name_or_path.to_dict(), source=name_or_path.source)
        return name_or_path
    if isinstance(name_or_path, Mapping):
        return scenario_from_dict(name_or_path)
    if not isinstance(name_or_path, (str, bytes, os.PathLike)):  # None, 3: not a name "3"
        raise ScenarioError(f"name_or_path must be a built-in name, a file path, a dictionary "
                            f"or a Scenario, got {type(name_or_path).__name__}")
    text_name = os.fsdecode(os.fspath(name_or_path))
    builtin = _builtin_dir() / f"{text_name}.toml"
    path = Path(text_name)
    if isinstance(max_bytes, bool) or not isinstance(max_bytes, (int, np.integer)) \
            or max_bytes < 1:
        raise ScenarioError(f"max_bytes must be an integer >= 1, got {max_bytes!r}")
    max_bytes = int(max_bytes)
    try:
        is_builtin = "/" not in text_name and not text_name.endswith((".toml", ".json")) \
            and builtin.is_file()
        is_file = not is_builtin and (path.is_file() or (path.exists() and not path.is_dir()))
    except (OSError, ValueError) as exc:  # a name too long, a NUL byte
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise ScenarioError(f"scenario {text_name[:80]!r}: cannot use it as a file name "
                            f"({reason})") from None
    if is_builtin:
        raw = builtin.read_bytes()
        source = f"builtin:{text_name}"
    elif is_file:
        raw = _read_limited(path, max_bytes)
        source = str(path)
    elif path.is_dir():
        raise ScenarioError(f"scenario {text_name!r} is a folder; give a TOML or JSON file "
                            f"(or a built-in name)")
    else:
        known = ", ".join(builtin_scenarios())
        raise ScenarioError(f"scenario {text_name!r} is neither a built-in name ({known}) "
                            f"nor an existing file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        kind = "JSON" if text_name.lower().endswith(".json") else "TOML"
        raise ScenarioError(f"{source}: not valid {kind} (not UTF-8 text: {exc})") from None
    text = text.removeprefix("\ufeff")  # a byte-order mark, as some editors write
    too_deep = (f"{source}: nested too deeply (tables or arrays; at most {MAX_NESTING} "
                f"levels)")
    if text_name.lower().endswith(".json"):
        try:
            data = json.loads(text, parse_constant=_reject_constant,
                              object_pairs_hook=_table_of_pairs)
        except RecursionError:
            raise ScenarioError(too_deep) from None
        except (json.JSONDecodeError, ValueError) as exc:
            raise ScenarioError(f"{source}: not valid JSON ({exc})") from None
        twice = _duplicate_key(data)
        if twice is not None:
            raise ScenarioError(f"{source}: {twice}: duplicate key; a key may appear only "
                                f"once in a table (JSON would keep the last value)")
    else:
        try:
            data = tomllib.loads(text)
        except RecursionError:
            raise ScenarioError(too_deep) from None
        except tomllib.TOMLDecodeError as exc:
            twice = _toml_duplicate(text, exc)
            if twice is not None:
                raise ScenarioError(f"{source}: {twice}: duplicate key; a key may appear only "
                                    f"once in a table ({exc})") from None
            raise ScenarioError(f"{source}: not valid TOML ({exc})") from None
        except ValueError as exc:  # an integer of over 4300 digits
            raise ScenarioError(f"{source}: not valid TOML ({exc})") from None
    try:
        return scenario_from_dict(data, source=source)
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


