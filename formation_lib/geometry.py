"""Formation geometry: separation, bearing, relative orientation and errors.

Definitions (the thesis' (2.12), with its printing errors fixed):

* ``sigma``: distance from the leader's axle centre to the follower's front point;
* ``phi``: bearing of the follower's front point in the leader's frame,
  ``phi = atan2(s_y, s_x) + pi - theta_l`` with ``s = P_l - P_f``;
* ``gamma = phi + theta_l - theta_f``;
* desired front point ``P_d = P_l + sigma_d (cos(phi_d + theta_l), sin(phi_d + theta_l))``.

All functions broadcast over leading axes of poses of shape (..., 3), and
angles they return are wrapped to [-pi, pi).
"""

from __future__ import annotations

import numpy as np

from . import _laws as law
from .errors import ParameterError, SingularConfiguration, check_nonnegative

__all__ = ["wrap_angle", "separation_bearing", "relative_orientation", "desired_point",
           "follower_frame_errors", "leader_frame_errors", "formation_errors",
           "pose_from_separation_bearing"]


def wrap_angle(angle):
    """Wrap angle(s) to [-pi, pi)."""
    return law.wrap.py_func(np.asarray(angle, dtype=float))


def _pose(name: str, value) -> np.ndarray:
    try:  # numbers only: ("0", "0", "0") was the origin, a ragged list numpy's ValueError
        p = np.asarray(value)
    except ValueError:
        p = np.asarray(None)
    if p.dtype.kind not in "iuf":
        raise ParameterError(f"{name} must be an array of numbers (x, y, theta), got "
                             f"{value!r}"[:300])
    p = p.astype(float)
    if p.shape[-1:] != (3,):
        raise ParameterError(f"{name} must have 3 entries (x, y, theta) on its last axis, got "
                             f"shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ParameterError(f"{name} must be finite (m, m, rad), got {p.tolist()!r}")
    return p


def _poses(leader_pose, follower_pose):
    lp, fp = _pose("leader_pose", leader_pose), _pose("follower_pose", follower_pose)
    try:  # numba's "unable to broadcast argument 3 to output array" named neither
        np.broadcast_shapes(lp.shape, fp.shape)
    except ValueError:
        raise ParameterError(f"leader_pose and follower_pose must have shapes that broadcast "
                             f"together, got {lp.shape} and {fp.shape}") from None
    return lp, fp


def _angles(name: str, value) -> np.ndarray:
    """``value`` as an array of finite angles (rad), or :class:`ParameterError`."""
    arr = _numbers(name, value, "rad")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be a finite angle (rad), got {value!r}")
    return arr


def _numbers(name: str, value, unit: str) -> np.ndarray:
    """``value`` as an array of real numbers, or :class:`ParameterError` naming ``name``."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf":  # bools, strings, None and objects are no lengths
        raise ParameterError(f"{name} must be a number ({unit}) or an array of them, got "
                             f"{value!r}")
    return arr.astype(float)


def _check_desired(sigma_d, phi_d) -> None:
    """``sigma_d`` > 0 m and ``phi_d`` finite (rad), NaN refused (:class:`ParameterError`)."""
    if not np.all(_numbers("sigma_d", sigma_d, "m") > 0):  # NaN included
        raise ParameterError(f"sigma_d must be > 0 m, got {sigma_d!r}")
    if not np.all(np.isfinite(_numbers("sigma_d", sigma_d, "m"))):
        raise ParameterError(f"sigma_d must be finite (m), got {sigma_d!r}")
    if not np.all(np.isfinite(_numbers("phi_d", phi_d, "rad"))):
        raise ParameterError(f"phi_d must be a finite angle (rad), got {phi_d!r}")


def _check_c(c):
    # "not > 0" rather than "<= 0": a NaN offset is refused too, not passed on as NaN
    if not np.all(_numbers("c", c, "m") > 0.0):
        raise SingularConfiguration(f"c must be > 0 m (the front point must lie ahead of the "
                                    f"axle; c = 0 makes det M = c vanish), got {c!r}")
    if not np.all(np.isfinite(_numbers("c", c, "m"))):
        raise ParameterError(f"c must be finite (m), got {c!r}")


def separation_bearing(leader_pose, follower_pose, c: float, sigma_min: float = 0.0):
    """Separation ``sigma`` (m) and bearing ``phi`` (rad) of a follower.

    Parameters
    ----------
    leader_pose : array_like, shape (..., 3)
        The leader's ``(x, y, theta)`` in m, m, rad.
    follower_pose : array_like, shape (..., 3)
        The follower's ``(x, y, theta)`` in m, m, rad.
    c : float
        The follower's front-point offset (m), > 0.
    sigma_min : float
        Smallest separation (m) at which the bearing is defined, >= 0.

    Raises
    ------
    SingularConfiguration
        If ``c <= 0`` or ``sigma <= sigma_min`` somewhere (the bearing of a
        point on the leader's axle centre is undefined).
    """
    _check_c(c)
    check_nonnegative("sigma_min", sigma_min, "m")
    lp, fp = _poses(leader_pose, follower_pose)
    try:  # an array of offsets: numba's "unable to broadcast argument 1" named nothing
        np.broadcast_shapes(lp.shape[:-1], fp.shape[:-1], np.shape(c))
    except ValueError:
        raise ParameterError(f"c must be a number or an array that broadcasts with the poses' "
                             f"shapes {lp.shape[:-1]} and {fp.shape[:-1]}, got shape "
                             f"{np.shape(c)}") from None
    sigma, phi = law.separation_bearing.py_func(lp[..., 0], lp[..., 1], lp[..., 2],
                                                fp[..., 0], fp[..., 1], fp[..., 2], c)
    if np.any(sigma <= sigma_min):
        raise SingularConfiguration(
            f"separation sigma = {np.min(sigma):.3g} m <= {sigma_min:g} m: the follower's front "
            "point is on the leader's axle centre, the bearing is undefined and F is singular")
    return sigma, phi


def relative_orientation(phi, leader_theta, follower_theta):
    """``gamma = wrap(phi + theta_l - theta_f)``.

    Parameters
    ----------
    phi : array_like
        Bearing (rad).
    leader_theta, follower_theta : array_like
        Headings (rad).
    """
    return law.relative_gamma.py_func(_angles("phi", phi), _angles("leader_theta", leader_theta),
                                      _angles("follower_theta", follower_theta))


def desired_point(leader_pose, sigma_d, phi_d) -> np.ndarray:
    """Desired position of the follower's front point, shape (..., 2).

    Parameters
    ----------
    leader_pose : array_like, shape (..., 3)
        The leader's ``(x, y, theta)`` in m, m, rad.
    sigma_d : array_like
        Desired separation (m), > 0.
    phi_d : array_like
        Desired bearing (rad).
    """
    lp = _pose("leader_pose", leader_pose)
    _check_desired(sigma_d, phi_d)
    x, y = law.desired_point.py_func(lp[..., 0], lp[..., 1], lp[..., 2], sigma_d, phi_d)
    return np.stack(np.broadcast_arrays(x, y), axis=-1)


def pose_from_separation_bearing(leader_pose, sigma, phi, theta_f, c: float) -> np.ndarray:
    """Follower pose whose front point has separation ``sigma`` and bearing ``phi``.

    Parameters
    ----------
    leader_pose : array_like, shape (..., 3)
        The leader's ``(x, y, theta)`` in m, m, rad.
    sigma : array_like
        Separation (m) of the follower's front point, > 0.
    phi : array_like
        Bearing (rad) of the front point in the leader's frame.
    theta_f : array_like
        The follower's heading (rad).
    c : float
        The follower's front-point offset (m), > 0.
    """
    _check_c(c)
    if not np.all(_numbers("sigma", sigma, "m") > 0):
        raise ParameterError(f"sigma must be > 0 m, got {sigma!r}")
    if not np.all(np.isfinite(_numbers("sigma", sigma, "m"))):  # was named sigma_d
        raise ParameterError(f"sigma must be finite (m), got {sigma!r}")
    _angles("phi", phi)  # was named phi_d
    px, py = desired_point(leader_pose, sigma, phi)[..., 0], desired_point(
        leader_pose, sigma, phi)[..., 1]
    th = _angles("theta_f", theta_f)
    return np.stack(np.broadcast_arrays(px - c * np.cos(th), py - c * np.sin(th), th), axis=-1)


def follower_frame_errors(leader_pose, follower_pose, sigma_d, phi_d, c: float,
                          theta_d=None):
    """Errors (2.7)/(3.36): desired minus actual front point in the follower's frame.

    Returns ``(x_fe, y_fe, theta_fe)``; ``theta_fe = wrap(theta_d - theta_f)`` with
    ``theta_d`` defaulting to the leader's heading.

    Parameters
    ----------
    leader_pose : array_like, shape (..., 3)
        The leader's ``(x, y, theta)`` in m, m, rad.
    follower_pose : array_like, shape (..., 3)
        The follower's ``(x, y, theta)`` in m, m, rad.
    sigma_d : array_like
        Desired separation (m), > 0.
    phi_d : array_like
        Desired bearing (rad).
    c : float
        The follower's front-point offset (m), > 0.
    theta_d : array_like, optional
        Reference heading (rad); default the leader's heading.
    """
    _check_desired(sigma_d, phi_d)
    sigma, phi = separation_bearing(leader_pose, follower_pose, c)
    lp, fp = _poses(leader_pose, follower_pose)
    thd = lp[..., 2] if theta_d is None else _angles("theta_d", theta_d)
    return law.follower_frame_errors.py_func(sigma, phi, sigma_d, phi_d, lp[..., 2],
                                             fp[..., 2], thd)


def leader_frame_errors(leader_pose, follower_pose, sigma_d, phi_d, c: float):
    """Errors (3.35) ``(E_tau, E_v)``: actual minus desired front point, leader frame.

    Parameters
    ----------
    leader_pose : array_like, shape (..., 3)
        The leader's ``(x, y, theta)`` in m, m, rad.
    follower_pose : array_like, shape (..., 3)
        The follower's ``(x, y, theta)`` in m, m, rad.
    sigma_d : array_like
        Desired separation (m), > 0.
    phi_d : array_like
        Desired bearing (rad).
    c : float
        The follower's front-point offset (m), > 0.
    """
    _check_desired(sigma_d, phi_d)
    sigma, phi = separation_bearing(leader_pose, follower_pose, c)
    return law.leader_frame_errors.py_func(sigma, phi, sigma_d, phi_d)


def formation_errors(leader_pose, follower_pose, sigma_d, phi_d, c: float):
    """``(sigma_d - sigma, wrap(phi_d - phi))``: the errors ``e = z_d - z`` of (2.11).

    Parameters
    ----------
    leader_pose : array_like, shape (..., 3)
        The leader's ``(x, y, theta)`` in m, m, rad.
    follower_pose : array_like, shape (..., 3)
        The follower's ``(x, y, theta)`` in m, m, rad.
    sigma_d : array_like
        Desired separation (m), > 0.
    phi_d : array_like
        Desired bearing (rad).
    c : float
        The follower's front-point offset (m), > 0.
    """
    _check_desired(sigma_d, phi_d)
    sigma, phi = separation_bearing(leader_pose, follower_pose, c)
    return np.asarray(sigma_d) - sigma, wrap_angle(np.asarray(phi_d) - phi)
