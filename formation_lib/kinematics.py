"""Unicycle kinematics and the offset (front) point.

The unicycle (1.2)-(1.4): ``x_dot = v cos(theta)``, ``y_dot = v sin(theta)``,
``theta_dot = omega``. Its front point ``P = (x + c cos theta, y + c sin theta)``
moves with ``P_dot = M(theta, c) @ (v, omega)`` where

``M = [[cos theta, -c sin theta], [sin theta, c cos theta]]``, ``det M = c``.

The matrix printed as (1.7) in the thesis, ``[[cos, -sin], [sin, cos], [0, 1]]``,
violates its own constraint (1.6) (see the book's chapter 1 and errata).
All functions accept scalars or broadcastable arrays.
"""

from __future__ import annotations

import numpy as np

from . import _laws as law
from .errors import ParameterError, SingularConfiguration, check_finite, check_positive

__all__ = ["unicycle_rhs", "front_point", "front_point_velocity", "velocity_map",
           "inverse_velocity_map", "exact_step", "integrate_constant", "constraint_residual"]


def _rows(name: str, value, n: int, what: str) -> np.ndarray:
    """``value`` as a float array of finite numbers with ``n`` entries on its last axis,
    else ParameterError naming ``name`` (a NaN pose or input came back as NaN)."""
    try:
        arr = np.asarray(value)
    except ValueError:  # ragged rows
        raise ParameterError(f"{name} must be an array of numbers {what}, got {value!r}"
                             ) from None
    if arr.dtype.kind == "O":  # e.g. a None among numbers: each entry must be a number
        for x in arr.ravel():
            check_finite(name, x)
    elif arr.dtype.kind not in "iuf":  # strings ("1" is not 1) and bools are no numbers
        raise ParameterError(f"{name} must be an array of numbers {what}, got {value!r}")
    arr = arr.astype(float)
    if arr.shape[-1:] != (n,):
        raise ParameterError(f"{name} must have {n} entries {what} on its last axis, got "
                             f"shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite {what}, got {arr!r}")
    return arr


def _pose_u(pose, u, pose_name: str = "pose") -> tuple[np.ndarray, np.ndarray]:
    pose, u = (_rows(pose_name, pose, 3, "(x, y, theta)"), _rows("u", u, 2, "(v, omega)"))
    _together(**{pose_name: pose.shape[:-1], "u": u.shape[:-1]})
    return pose, u


def _together(**shapes) -> None:
    """The (leading) shapes of the named arguments broadcast together, else ParameterError
    naming them (numpy's "operands could not be broadcast" named none)."""
    try:
        np.broadcast_shapes(*shapes.values())
    except ValueError:
        raise ParameterError(f"{' and '.join(shapes)} must have shapes that broadcast "
                             f"together, got {', '.join(map(str, shapes.values()))}") from None


def _finite_c(c) -> None:
    """Each offset ``c`` a finite number (m); 0 is allowed where the formula is defined."""
    for x in np.asarray(c, dtype=object).ravel():
        check_finite("c", x)


def _headings(theta) -> np.ndarray:
    """Each heading ``theta`` a finite number (rad), as a float array."""
    arr = np.asarray(theta)
    if arr.dtype.kind not in "iuf":
        raise ParameterError(f"theta must be a number (rad) or an array of them, got "
                             f"{theta!r}")
    arr = arr.astype(float)
    if not np.all(np.isfinite(arr)):  # cos and sin of it are NaN
        raise ParameterError(f"theta must be finite (rad), got {theta!r}")
    return arr


def unicycle_rhs(pose, u) -> np.ndarray:
    """Unicycle state derivative.

    Parameters
    ----------
    pose : array_like, shape (..., 3)
        ``(x, y, theta)`` in m, m, rad.
    u : array_like, shape (..., 2)
        ``(v, omega)`` in m/s, rad/s.

    Returns
    -------
    ndarray, shape (..., 3)
        ``(x_dot, y_dot, theta_dot)``.
    """
    pose, u = _pose_u(pose, u)
    th = pose[..., 2]
    return np.stack(np.broadcast_arrays(u[..., 0] * np.cos(th), u[..., 0] * np.sin(th),
                                        u[..., 1]), axis=-1)


def front_point(pose, c: float) -> np.ndarray:
    """Front point ``c`` metres ahead of the axle centre, shape (..., 2).

    Parameters
    ----------
    pose : array_like, shape (..., 3)
        ``(x, y, theta)`` of the axle centre, in m, m, rad.
    c : float
        Distance (m) of the front point ahead of the axle centre, > 0.
    """
    pose = _rows("pose", pose, 3, "(x, y, theta)")
    if np.ndim(c) == 0:
        check_positive("c", c, "m")
    else:  # an array of offsets: each one finite and > 0, as a scalar is
        for x in np.asarray(c).ravel():
            check_positive("c", x, "m")
    _together(pose=pose.shape[:-1], c=np.shape(c))
    x, y = law.front_point.py_func(pose[..., 0], pose[..., 1], pose[..., 2], c)
    return np.stack([x, y], axis=-1)


def velocity_map(theta, c: float) -> np.ndarray:
    """Matrix ``M(theta, c)`` with ``P_dot = M @ (v, omega)``, shape (..., 2, 2).

    Parameters
    ----------
    theta : array_like
        Heading (rad).
    c : float
        Front-point offset (m).
    """
    _finite_c(c)
    th = _headings(theta)
    _together(theta=th.shape, c=np.shape(c))
    cos, sin = np.cos(th), np.sin(th)
    # broadcast: an array of offsets with one heading (np.stack wants equal shapes)
    a, b, d, e = np.broadcast_arrays(cos, -c * sin, sin, c * cos)
    return np.stack([np.stack([a, b], -1), np.stack([d, e], -1)], -2)


def inverse_velocity_map(theta, c: float) -> np.ndarray:
    """``M(theta, c)^{-1}``; raises :class:`SingularConfiguration` for ``c = 0``.

    Its second row is ``(-sin theta / c, cos theta / c)``: an offset so close to 0 that
    ``1 / c`` overflows (``|c|`` below about 5.6e-309 m, a subnormal number) is refused too.

    Parameters
    ----------
    theta : array_like
        Heading (rad).
    c : float
        Front-point offset (m), nonzero.
    """
    _finite_c(c)
    if np.any(np.asarray(c) == 0.0):
        raise SingularConfiguration("c = 0: the front point coincides with the axle centre, "
                                    "M is singular (det M = c) and omega cannot be assigned")
    th = _headings(theta)
    _together(theta=th.shape, c=np.shape(c))
    cos, sin = np.cos(th), np.sin(th)
    with np.errstate(over="ignore"):
        a, b, d, e = np.broadcast_arrays(cos, sin, -sin / c, cos / c)
    out = np.stack([np.stack([a, b], -1), np.stack([d, e], -1)], -2)
    if not np.all(np.isfinite(out)):  # c != 0, but M is singular to within a float
        raise SingularConfiguration(f"c must be far enough from 0 that M^-1 is finite (its "
                                    f"entries are sin(theta) / c and cos(theta) / c: |c| of "
                                    f"at least about 5.6e-309 m), got {c!r}")
    return out


def front_point_velocity(pose, u, c: float) -> np.ndarray:
    """Velocity of the front point, shape (..., 2).

    Parameters
    ----------
    pose : array_like, shape (..., 3)
        ``(x, y, theta)`` of the axle centre, in m, m, rad.
    u : array_like, shape (..., 2)
        ``(v, omega)`` in m/s, rad/s.
    c : float
        Distance (m) of the front point ahead of the axle centre, > 0.
    """
    pose, u = _pose_u(pose, u)
    _finite_c(c)
    _together(pose=pose.shape[:-1], u=u.shape[:-1], c=np.shape(c))
    vx, vy = law.front_point_velocity.py_func(pose[..., 2], u[..., 0], u[..., 1], c)
    return np.stack(np.broadcast_arrays(vx, vy), axis=-1)


def constraint_residual(pose_dot, theta, c: float):
    """Residual of the constraint (1.6), ``y_dot cos theta - x_dot sin theta - c theta_dot``.

    For the axle centre of a unicycle the no-slip constraint is the residual with
    ``c = 0``; for the front point the residual with the robot's ``c`` vanishes.

    Parameters
    ----------
    pose_dot : array_like, shape (..., 3)
        ``(x_dot, y_dot, theta_dot)`` of the point, in m/s, m/s, rad/s.
    theta : array_like
        Heading (rad).
    c : float
        Offset (m) of the point ahead of the axle centre (0 for the axle centre).
    """
    pd = _rows("pose_dot", pose_dot, 3, "(x_dot, y_dot, theta_dot)")
    th = _headings(theta)
    _finite_c(c)
    _together(pose_dot=pd.shape[:-1], theta=th.shape, c=np.shape(c))
    return pd[..., 1] * np.cos(th) - pd[..., 0] * np.sin(th) - c * pd[..., 2]


def exact_step(pose, u, dt: float) -> np.ndarray:
    """Exact pose after ``dt`` seconds of constant ``(v, omega)`` (an arc or a segment).

    ``x += v dt sinc(omega dt / 2) cos(theta + omega dt / 2)`` and likewise for y,
    with ``sinc(h) = sin(h)/h``; exact for any ``omega`` including 0.

    Parameters
    ----------
    pose : array_like, shape (..., 3)
        ``(x, y, theta)`` of the axle centre, in m, m, rad.
    u : array_like, shape (..., 2)
        ``(v, omega)`` in m/s, rad/s.
    dt : float
        Duration (s) of the step, finite (negative steps back).
    """
    dt = check_finite("dt", dt)  # a number (not a bool, string or array), finite
    pose, u = _pose_u(pose, u)
    x, y, th = law.exact_step.py_func(pose[..., 0], pose[..., 1], pose[..., 2], u[..., 0],
                                      u[..., 1], dt)
    return np.stack(np.broadcast_arrays(x, y, th), axis=-1)


def integrate_constant(pose0, u, t) -> np.ndarray:
    """Poses at times ``t`` (array) from ``pose0`` under constant ``u``; shape (len(t), 3).

    Parameters
    ----------
    pose0 : array_like, shape (3,)
        Initial ``(x, y, theta)`` in m, m, rad.
    u : array_like, shape (..., 2)
        ``(v, omega)`` in m/s, rad/s.
    t : array_like
        Times (s) since ``pose0``.
    """
    pose0, u = _pose_u(pose0, u, "pose0")
    for x in np.asarray(t, dtype=object).ravel():  # each time a finite number, as dt is
        check_finite("t", x)
    times = np.atleast_1d(np.asarray(t, dtype=float))
    if times.ndim != 1:  # a time per pose: 2-D times were a TypeError
        raise ParameterError(f"t must be a number or a 1-D array of times (s), got shape "
                             f"{times.shape}")
    if times.size == 0:  # no times, no poses (np.stack of nothing would raise)
        return np.zeros((0, 3))
    return np.stack([exact_step(pose0, u, float(s)) for s in times])
