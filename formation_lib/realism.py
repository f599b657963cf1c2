"""What real robots add to the ideal model: limits, disturbances, noise, safety.

Each feature is off unless a scenario switches it on:

* :class:`Limits` -- saturation of ``v`` and ``omega``, and wheel-speed limits of a
  differential drive (wheel radius, track);
* :class:`Disturbance` -- additive velocity disturbance
  ``d(t) = bias + amplitude sin(2 pi f t)`` on ``v`` and on ``omega``;
* :class:`Safety` -- a control-barrier-function safety filter on the front
  point (inter-robot distance ``d_safe``, static obstacles), on top of any
  controller, in the spirit of the Robotarium's unicycle barrier certificates;
* :class:`Noise` -- seeded Gaussian noise on the poses the controllers measure
  (needs sampled-data control: noise is drawn once per control sample);
* :class:`Obstacle` -- a static disc;
* the controller's model of ``c`` (``c_model`` of a follower) may differ from the
  robot's ``c``.

In scenario files (top-level tables apply to every follower, a follower's own
table overrides them)::

    [sampling]
    rate = 50.0          # Hz
    delay = 0.02         # s, a whole number of control periods
    [noise]
    position_std = 0.01  # m
    heading_std = 0.01   # rad
    seed = 1
    [limits]
    v_max = 3.0
    omega_max = 6.0
    wheel_radius = 0.03
    track = 0.16
    wheel_speed_max = 60.0   # rad/s
    [disturbance]
    v_bias = 0.0
    v_amplitude = 0.1
    omega_bias = 0.0
    omega_amplitude = 0.2
    frequency = 1.0          # Hz
    [safety]
    d_safe = 0.3
    alpha = 5.0
    [[obstacles]]
    center = [3.0, 1.0]
    radius = 0.4
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from . import _kernel as K
from . import _rules
from ._checks import check_wheel
from .errors import ScenarioError

__all__ = ["Limits", "Disturbance", "Safety", "Noise", "Obstacle", "limits_from_spec",
           "disturbance_from_spec", "safety_from_spec", "noise_from_spec",
           "obstacle_from_spec"]


def _fields(table: str, where: str, spec: Mapping) -> dict:
    """The values of a realism table's fields, each checked against its rule (:mod:`._rules`)."""
    rules = _rules.REALISM[table]["fields"]
    return {key: _rules.check(f"{where}.{key}", value, rules[key], ScenarioError)
            for key, value in spec.items() if key in rules}


def _field(where: str, value: Any, low: float | None = None, low_open: bool = True,
           allow_inf: bool = False) -> None:
    """Validate a dataclass field built from Python (the specs are checked by ``_num``)."""
    if isinstance(value, (bool, str, bytes)) or not isinstance(value, (int, float, np.number)):
        raise ScenarioError(f"{where} must be a number, got {value!r}")
    x = float(value)
    if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
        raise ScenarioError(f"{where} must be finite{' or inf' if allow_inf else ''}, "
                            f"got {value!r}")
    if low is not None and ((low_open and x <= low) or (not low_open and x < low)):
        raise ScenarioError(f"{where} must be {'>' if low_open else '>='} {low:g}, got {value!r}")


def _table(where: str, spec: Any, allowed: set) -> Mapping:
    if not isinstance(spec, Mapping):
        raise ScenarioError(_rules.MESSAGES["not_table"].format(where=where, got=repr(spec)))
    for key in spec:
        if key not in allowed:
            raise ScenarioError(_rules.MESSAGES["unknown"].format(
                where=f"{where}.", key=key, hint="", allowed=", ".join(sorted(allowed))))
    return spec


@dataclass(frozen=True)
class Limits:
    """Actuator limits (``inf`` = none).

    Attributes
    ----------
    v_max : float
        ``|v| <= v_max`` (m/s).
    omega_max : float
        ``|omega| <= omega_max`` (rad/s).
    wheel_radius, track : float
        Differential-drive geometry (m); 0 disables the wheel limit.
    wheel_speed_max : float
        Wheel angular speed limit (rad/s); both wheels are scaled together,
        which keeps the curvature.
    """

    v_max: float = math.inf
    omega_max: float = math.inf
    wheel_radius: float = 0.0
    track: float = 0.0
    wheel_speed_max: float = math.inf
    #: Columns of the kernel's extension row (``_rules.column_value`` pairs), as the
    #: engine fills them too.
    EXT: ClassVar[tuple] = ((K.X_VMAX, "v_max"), (K.X_WMAX, "omega_max"),
                            (K.X_WHEEL_R, "wheel_radius"), (K.X_TRACK, "track"),
                            (K.X_WHEEL_MAX, "wheel_speed_max"))

    def __post_init__(self):
        for key in ("v_max", "omega_max", "wheel_speed_max"):
            _field(f"limits.{key}", getattr(self, key), 0.0, allow_inf=True)
        for key in ("wheel_radius", "track"):
            _field(f"limits.{key}", getattr(self, key), 0.0, low_open=False)
        if self.wheel_radius > 0 and not self.track > 0:
            raise ScenarioError(f"limits.track must be > 0 with a wheel_radius, got "
                                f"{self.track!r}")

    def fill_ext(self, row: np.ndarray) -> np.ndarray:
        """Write this table's columns (:attr:`EXT`) into a kernel extension row."""
        return _rules.fill_row(row, self.EXT, {f.name: getattr(self, f.name) for f in fields(self)})

    def spec(self) -> dict:
        out = {}
        for key in ("v_max", "omega_max", "wheel_speed_max"):
            if math.isfinite(getattr(self, key)):
                out[key] = getattr(self, key)
        if self.wheel_radius > 0:
            out["wheel_radius"] = self.wheel_radius
            out["track"] = self.track
        return out


@dataclass(frozen=True)
class Disturbance:
    """Additive velocity disturbance ``bias + amplitude sin(2 pi frequency t)``."""

    v_bias: float = 0.0
    v_amplitude: float = 0.0
    omega_bias: float = 0.0
    omega_amplitude: float = 0.0
    frequency: float = 0.0

    def __post_init__(self):
        for key in ("v_bias", "v_amplitude", "omega_bias", "omega_amplitude"):
            _field(f"disturbance.{key}", getattr(self, key))
        _field("disturbance.frequency", self.frequency, 0.0, low_open=False)

    EXT: ClassVar[tuple] = ((K.X_DV_BIAS, "v_bias"), (K.X_DV_AMP, "v_amplitude"),
                            (K.X_DW_BIAS, "omega_bias"), (K.X_DW_AMP, "omega_amplitude"),
                            (K.X_DIST_FREQ, "frequency"))
    fill_ext = Limits.fill_ext

    def spec(self) -> dict:
        return {k: getattr(self, k) for k in ("v_bias", "v_amplitude", "omega_bias",
                                              "omega_amplitude", "frequency")}


@dataclass(frozen=True)
class Safety:
    """Safety filter: keep front points ``d_safe`` (m) apart; barrier rate ``alpha`` (1/s)."""

    d_safe: float = 0.3
    alpha: float = 5.0
    EXT: ClassVar[tuple] = ((K.X_SAFE_ON, 1.0), (K.X_SAFE_D, "d_safe"),
                            (K.X_SAFE_ALPHA, "alpha"))
    fill_ext = Limits.fill_ext

    def __post_init__(self):
        _field("safety.d_safe", self.d_safe, 0.0)
        _field("safety.alpha", self.alpha, 0.0)

    def spec(self) -> dict:
        return {"d_safe": self.d_safe, "alpha": self.alpha}


@dataclass(frozen=True)
class Noise:
    """Gaussian measurement noise on poses, drawn per control sample with ``seed``."""

    position_std: float = 0.0
    heading_std: float = 0.0
    seed: int = 0

    def __post_init__(self):
        _field("noise.position_std", self.position_std, 0.0, low_open=False)
        _field("noise.heading_std", self.heading_std, 0.0, low_open=False)
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) \
                or self.seed < 0:
            raise ScenarioError(f"noise.seed must be an integer >= 0, got {self.seed!r}")

    def draw(self, n_samples: int, n_robots: int) -> np.ndarray:
        """Noise array of shape (n_samples, n_robots, 3), reproducible from the seed.

        Parameters
        ----------
        n_samples : int
            Number of control samples (a count).
        n_robots : int
            Number of robots (a count).
        """
        rng = np.random.default_rng(self.seed)
        out = rng.standard_normal((n_samples, n_robots, 3))
        out[:, :, :2] *= self.position_std
        out[:, :, 2] *= self.heading_std
        return out

    def spec(self) -> dict:
        return {"position_std": self.position_std, "heading_std": self.heading_std,
                "seed": self.seed}


@dataclass(frozen=True)
class Obstacle:
    """A static disc obstacle: centre (m) and radius (m)."""

    center: tuple[float, float]
    radius: float

    def __post_init__(self):
        if not isinstance(self.center, (list, tuple, np.ndarray)) or len(self.center) != 2:
            raise ScenarioError(f"obstacle center must be [x, y], got {self.center!r}")
        _field("obstacle center[0]", self.center[0])
        _field("obstacle center[1]", self.center[1])
        _field("obstacle radius", self.radius, 0.0)

    def spec(self) -> dict:
        return {"center": list(self.center), "radius": self.radius}


def limits_from_spec(spec: Any, where: str = "limits", base: Limits | None = None) -> Limits:
    """Build :class:`Limits`; keys not given keep ``base``'s values.

    Parameters
    ----------
    spec : mapping
        The ``[limits]`` table of a scenario (a TOML table or a dictionary).
    where : str
        Where the table sits in the scenario, for error messages (a label, not a path).
    base : Limits, optional
        The limits a follower's table refines (the scenario's top-level ones).
    """
    rules = _rules.REALISM["limits"]
    spec = _table(where, spec, set(rules["keys"]))
    data = dict((base or Limits()).__dict__)
    data.update(_fields("limits", where, spec))
    check_wheel(where, [k for k in rules["wheel"] if k in spec],
                base is not None and base.wheel_radius > 0)
    return Limits(**data)


def disturbance_from_spec(spec: Any, where: str = "disturbance") -> Disturbance:
    """Build :class:`Disturbance` from a table.

    Parameters
    ----------
    spec : mapping
        The ``[disturbance]`` table of a scenario (a TOML table or a dictionary).
    where : str
        Where the table sits in the scenario, for error messages (a label, not a path).
    """
    spec = _table(where, spec, set(_rules.REALISM["disturbance"]["keys"]))
    return Disturbance(**_fields("disturbance", where, spec))


def safety_from_spec(spec: Any, where: str = "safety") -> Safety:
    """Build :class:`Safety` from a table.

    Parameters
    ----------
    spec : mapping
        The ``[safety]`` table of a scenario (a TOML table or a dictionary).
    where : str
        Where the table sits in the scenario, for error messages (a label, not a path).
    """
    spec = _table(where, spec, set(_rules.REALISM["safety"]["keys"]))
    return Safety(**_fields("safety", where, spec))


def noise_from_spec(spec: Any, where: str = "noise") -> Noise:
    """Build :class:`Noise` from a table.

    Parameters
    ----------
    spec : mapping
        The ``[noise]`` table of a scenario (a TOML table or a dictionary).
    where : str
        Where the table sits in the scenario, for error messages (a label, not a path).
    """
    spec = _table(where, spec, set(_rules.REALISM["noise"]["keys"]))
    return Noise(**_fields("noise", where, spec))


def obstacle_from_spec(spec: Any, where: str = "obstacles[0]") -> Obstacle:
    """Build :class:`Obstacle` from a table with ``center`` and ``radius``.

    Parameters
    ----------
    spec : mapping
        The ``[[obstacles]]`` table of a scenario (a TOML table or a dictionary).
    where : str
        Where the table sits in the scenario, for error messages (a label, not a path).
    """
    rules = _rules.REALISM["obstacle"]
    spec = _table(where, spec, set(rules["keys"]))
    for key in rules["required"]:
        if key not in spec:
            raise ScenarioError(_rules.MESSAGES["missing"].format(where=f"{where}.", key=key))
    center = spec["center"]
    if not isinstance(center, (list, tuple)) or len(center) != 2:
        raise ScenarioError(_rules.MESSAGES["center"].format(where=where, got=repr(center)))
    point = tuple(_rules.check(f"{where}.center[{n}]", x, ("finite", ""), ScenarioError)
                  for n, x in enumerate(center))
    return Obstacle(point, _fields("obstacle", where, spec)["radius"])
