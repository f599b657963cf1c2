"""Leader motions: open-loop inputs and reference paths tracked by a controller.

* :class:`ConstantMotion` -- constant ``(v, omega)``: a line or a circle;
* :class:`PiecewiseMotion` -- piecewise-constant ``(v, omega)`` segments;
* :class:`SPathMotion` -- smooth S path, ``omega(t) = omega_a cos(2 pi t / T)``;
* :class:`TrackedPath` -- a reference path (line, circle, figure-eight) that the
  leader follows with a Kanayama-type tracking law (a backstepping design), as
  in the thesis' section 4.4.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from . import _kernel as K
from . import _laws as law
from . import _rules
from ._checks import piecewise_segments
from .errors import ParameterError, check_finite, check_positive

__all__ = ["Motion", "ConstantMotion", "PiecewiseMotion", "SPathMotion", "TrackedPath",
           "motion_from_spec", "reference_path"]


def _check_fields(motion: Motion) -> None:
    """Check a motion's fields against the scenario rules of its kind (:mod:`._rules`)."""
    for key, rule in _rules.MOTIONS[motion.spec_kind]["fields"].items():
        value = _rules.check(f"motion.{key}", getattr(motion, key), rule, ParameterError)
        # Python's own number (a numpy one would reach Scenario.to_json as a string)
        object.__setattr__(motion, key, value.item() if isinstance(value, np.generic) else value)


def _times(t) -> np.ndarray:
    """Time(s) ``t`` as a float array of finite numbers (s), else ParameterError naming
    ``t`` (a NaN time gave the inputs of no time, ``"1"`` those of 1 s)."""
    arr = np.asarray(t)
    if arr.dtype.kind not in "iuf":
        raise ParameterError(f"t must be a time (s) or an array of times, got {t!r}")
    arr = arr.astype(float)
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"t must be finite (s), got {t!r}")
    return arr


@dataclass(frozen=True)
class Motion:
    """Base class of leader motions."""

    spec_kind: ClassVar[str] = ""
    #: The kernel's parameter row, ``(column, value)`` pairs read by ``_rules.column_value``
    #: from the fields (``segments_`` as ``segments``) and ``segment_offset``; exported to
    #: the engine, which fills its rows from the same table.
    ROW: ClassVar[tuple] = ()

    def params(self, segment_offset: int = 0) -> np.ndarray:
        """Parameter vector in the layout of the simulation kernel."""
        data = {f.name.rstrip("_"): getattr(self, f.name) for f in fields(self)}
        data["segment_offset"] = segment_offset
        return _rules.fill_row(np.zeros(K.N_PARAMS), self.ROW, data)

    def segments(self) -> np.ndarray:
        """Rows ``(t_start, v, omega)`` this motion adds to the kernel's segment table."""
        return np.zeros((0, 3))

    def spec(self) -> dict:
        """Scenario-file dictionary of this motion."""
        raise NotImplementedError


@dataclass(frozen=True)
class ConstantMotion(Motion):
    """Constant inputs ``v`` (m/s) and ``omega`` (rad/s).

    A circle of radius ``v / omega`` when ``omega != 0``, a line otherwise.
    """

    v: float = 1.0
    omega: float = 0.0
    spec_kind: ClassVar[str] = "constant"
    ROW: ClassVar[tuple] = ((K.P_MOTION_KIND, K.MOTION_CONSTANT), (K.P_CONST_V, "v"),
                            (K.P_CONST_OMEGA, "omega"))

    def __post_init__(self):
        _check_fields(self)


    def input(self, t):
        """Inputs ``(v, omega)`` at time(s) ``t`` (s)."""
        t = _times(t)
        return np.full_like(t, self.v), np.full_like(t, self.omega)

    def spec(self) -> dict:
        return {"kind": "constant", "v": self.v, "omega": self.omega}


@dataclass(frozen=True)
class PiecewiseMotion(Motion):
    """Piecewise-constant inputs.

    Parameters
    ----------
    segments_ : tuple of (t_start, v, omega)
        Start times (s) strictly increasing from 0, inputs in m/s and rad/s; each row
        holds until the next (scenario key ``segments``; :meth:`segments` returns the
        rows as an array).
    """

    segments_: tuple = ((0.0, 1.0, 0.0),)
    spec_kind: ClassVar[str] = "piecewise"
    ROW: ClassVar[tuple] = ((K.P_MOTION_KIND, K.MOTION_PIECEWISE),
                            (K.P_PIECE_FIRST, "segment_offset"),
                            (K.P_PIECE_COUNT, ("len", "segments")))

    def __post_init__(self):
        # the scenario file's rule, whether the rows are tuples, lists or numpy rows
        rows = self.segments_
        if isinstance(rows, np.ndarray):
            rows = rows.tolist()
        if isinstance(rows, (list, tuple)):
            rows = [list(r) if isinstance(r, (tuple, np.ndarray)) else r for r in rows]
        piecewise_segments("motion", {"segments": rows})
        # rows of Python floats, as the default: a numpy table compares, hashes and writes
        # to JSON (Scenario.to_json) as the same rows given as lists do
        object.__setattr__(self, "segments_",
                           tuple(tuple(float(x) for x in r) for r in rows))

    def segments(self) -> np.ndarray:
        return np.asarray(self.segments_, dtype=float).reshape(-1, 3)

    def input(self, t):
        """Inputs ``(v, omega)`` at time(s) ``t`` (s)."""
        seg = self.segments()
        idx = np.searchsorted(seg[:, 0], _times(t), side="right") - 1
        idx = np.clip(idx, 0, len(seg) - 1)
        return seg[idx, 1], seg[idx, 2]

    def spec(self) -> dict:
        return {"kind": "piecewise", "segments": self.segments().tolist()}


@dataclass(frozen=True)
class SPathMotion(Motion):
    """Smooth S path: constant ``v``, ``omega(t) = omega_amplitude cos(2 pi t / period)``.

    Over one period the heading swings left to
    ``omega_amplitude * period / (2 pi)`` and back, then right and back: an S.
    """

    v: float = 1.0
    omega_amplitude: float = 1.0
    period: float = 10.0
    spec_kind: ClassVar[str] = "s_path"
    ROW: ClassVar[tuple] = ((K.P_MOTION_KIND, K.MOTION_S_PATH), (K.P_SPATH_V, "v"),
                            (K.P_SPATH_AMPLITUDE, "omega_amplitude"),
                            (K.P_SPATH_PERIOD, "period"))

    def __post_init__(self):
        _check_fields(self)

    def input(self, t):
        """Inputs ``(v, omega)`` at time(s) ``t`` (s)."""
        t = _times(t)
        return np.full_like(t, self.v), self.omega_amplitude * np.cos(2 * np.pi * t / self.period)

    def spec(self) -> dict:
        return {"kind": "s_path", "v": self.v, "omega_amplitude": self.omega_amplitude,
                "period": self.period}


#: Path name -> the kernel's path code (its index in the scenario rule).
_PATHS = {name: code for code, name in enumerate(_rules.MOTIONS["track"]["fields"]["path"][2])}


@dataclass(frozen=True)
class TrackedPath(Motion):
    """A reference path tracked by the leader with a Kanayama-type law.

    Paths (all start at the origin):

    ``"line"``: along +x at ``speed`` (m/s).
    ``"circle"``: radius ``radius`` (m) at ``speed`` (m/s), counter-clockwise.
    ``"figure_eight"``: ``x = A sin(2 pi t / T)``, ``y = A/2 sin(4 pi t / T)`` with
    ``A = size`` (m), ``T = period`` (s).

    Tracking law: ``v = v_r cos e_theta + kx e_x``,
    ``omega = omega_r + v_r (ky e_y + ktheta sin e_theta)``; gains ``kx`` (1/s),
    ``ky`` (1/m^2), ``ktheta`` (1/m), all > 0.
    """

    path: str = "figure_eight"
    size: float = 4.0
    period: float = 20.0
    speed: float = 1.0
    radius: float = 2.0
    kx: float = 3.0
    ky: float = 10.0
    ktheta: float = 4.0
    spec_kind: ClassVar[str] = "track"
    #: The path's two parameters (_laws.reference_state) by path name.
    ROW: ClassVar[tuple] = (
        (K.P_MOTION_KIND, K.MOTION_TRACK), (K.P_TRACK_PATH, ("index", "path", tuple(_PATHS))),
        (K.P_TRACK_P0, ("by", "path", {"line": "speed", "circle": "radius",
                                       "figure_eight": "size"})),
        (K.P_TRACK_P1, ("by", "path", {"line": 0.0, "circle": "speed",
                                       "figure_eight": "period"})),
        (K.P_TRACK_KX, "kx"), (K.P_TRACK_KY, "ky"), (K.P_TRACK_KTHETA, "ktheta"))

    def __post_init__(self):
        _check_fields(self)

    def reference(self, t):
        """Reference ``(x, y, theta, v, omega)`` at time(s) ``t`` (s)."""
        row = self.params()
        return reference_path(int(row[K.P_TRACK_PATH]), row[K.P_TRACK_P0], row[K.P_TRACK_P1], t)

    def spec(self) -> dict:
        out = {"kind": "track", "path": self.path, "kx": self.kx, "ky": self.ky,
               "ktheta": self.ktheta}
        if self.path == "figure_eight":
            out.update(size=self.size, period=self.period)
        elif self.path == "circle":
            out.update(radius=self.radius, speed=self.speed)
        else:
            out.update(speed=self.speed)
        return out


def reference_path(code: int, p0: float, p1: float, t):
    """Vectorised reference state of a path; see :class:`TrackedPath`.

    Parameters
    ----------
    code : int
        The path: 0 line, 1 circle, 2 figure eight.
    p0, p1 : float
        The path's two parameters: speed (m/s) and 0 for the line; radius (m) and speed
        (m/s) for the circle; size (m) and period (s) for the figure eight.
    t : array_like
        Times (s).
    """
    # a code out of range was the figure eight (NaN with a period 0), as was a string
    if isinstance(code, bool) or not isinstance(code, (int, np.integer)) \
            or code not in _PATHS.values():
        raise ParameterError(f"code must be 0 (line), 1 (circle) or 2 (figure eight), got "
                             f"{code!r}")
    p0, p1 = check_finite("p0", p0), check_finite("p1", p1)
    if code == 1:
        check_positive("p0", p0, "m (the circle's radius)")
    elif code == 2:
        check_positive("p1", p1, "s (the figure eight's period)")
    t = _times(t)
    f = np.vectorize(lambda s: law.reference_state(code, p0, p1, s))
    return tuple(np.asarray(a, dtype=float) for a in f(t))


_MOTION_KEYS = {kind: set(table["keys"]) for kind, table in _rules.MOTIONS.items()}


def motion_from_spec(spec: Mapping[str, Any], where: str = "leader.motion") -> Motion:
    """Build a leader motion from a scenario dictionary.

    Parameters
    ----------
    spec : mapping
        The ``[leader.motion]`` table of a scenario (a TOML table or a dictionary).
    where : str
        Where the table sits in the scenario, for error messages (a label, not a path).
    """
    if not isinstance(spec, Mapping):
        raise ParameterError(f"{where} must be a table like {{ kind = \"constant\", v = 1.0, "
                             f"omega = 0.0 }}, got {spec!r}")
    kind = spec.get("kind")
    if not isinstance(kind, str) or kind not in _MOTION_KEYS:
        raise ParameterError(_rules.MESSAGES["kind"].format(
            where=where, allowed=", ".join(_MOTION_KEYS), got=repr(kind)))
    extra = set(spec) - _MOTION_KEYS[kind] - {"kind"}
    if extra:
        raise ParameterError(_rules.MESSAGES["unknown_for_kind"].format(
            where=where, key=repr(sorted(extra)[0]), kind=repr(kind),
            allowed=", ".join(sorted(_MOTION_KEYS[kind]))))
    kwargs = {k: v for k, v in spec.items() if k != "kind"}
    if kind == "piecewise":  # its messages name ``where`` already (and so do the engine's)
        return PiecewiseMotion(segments_=tuple(map(tuple, piecewise_segments(where, spec))))
    try:
        if kind == "constant":
            for key in _rules.MOTIONS["constant"]["required"]:
                if key not in kwargs:
                    raise ParameterError(f"motion.{key} is missing (a number)")
            return ConstantMotion(**kwargs)
        if kind == "s_path":
            return SPathMotion(**kwargs)
        return TrackedPath(**kwargs)
    except ParameterError as exc:
        msg = str(exc)
        if msg.startswith("motion."):
            msg = msg[len("motion."):]
        raise ParameterError(f"{where}.{msg}") from None
    except TypeError as exc:  # wrong value types that the dataclass rejected
        raise ParameterError(f"{where}: {exc}") from None
