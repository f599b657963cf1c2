"""The separation-bearing model ``z_dot = F(sigma, gamma) u_f + L(sigma, phi) u_l``.

Derived from the definitions in :mod:`formation_lib.geometry` (and checked
against the sympy derivation in :mod:`formation_lib.symbolic`):

``F = [[cos g, c sin g], [-sin g / sigma, c cos g / sigma]]``, ``det F = c / sigma``,
``F^{-1} = [[cos g, -sigma sin g], [sin g / c, sigma cos g / c]]``,
``L = [[-cos phi, 0], [sin phi / sigma, -1]]``.

The printed (2.13) gives ``L11 = +cos phi``, contradicting its own scalar
equation above it; (2.12) has the sign of ``c omega_f cos theta_f`` wrong; and
(2.14) defines ``gamma`` with the headings swapped.
"""

from __future__ import annotations

import numpy as np

from . import _laws as law
from .errors import ParameterError, SingularConfiguration

__all__ = ["F_matrix", "F_inverse", "L_matrix", "zdot", "det_F"]


def _check(sigma, c):
    for name, value in (("sigma", sigma), ("c", c)):
        arr = np.asarray(value)
        if arr.dtype.kind not in "iuf":
            raise ParameterError(f"{name} must be a number (m) or an array of them, got "
                                 f"{value!r}")
        if np.any(np.isinf(arr)):
            raise ParameterError(f"{name} must be finite (m), got {value!r}")
    # "not > 0": a NaN separation or offset is refused, not passed on as NaN
    if not np.all(np.asarray(sigma, dtype=float) > 0.0):
        raise SingularConfiguration(f"sigma must be > 0 m: F has a 1/sigma row and det F = "
                                    f"c/sigma blows up at sigma = 0, got {sigma!r}")
    if not np.all(np.asarray(c, dtype=float) > 0.0):
        raise SingularConfiguration(f"c must be > 0 m: det F = c/sigma vanishes at c = 0 and "
                                    f"F^-1 does not exist, got {c!r}")


def _mat(entries):
    a, b, cc, d = np.broadcast_arrays(*[np.asarray(e, dtype=float) for e in entries])
    return np.stack([np.stack([a, b], -1), np.stack([cc, d], -1)], -2)


def F_matrix(sigma, gamma, c: float) -> np.ndarray:
    """``F(sigma, gamma)``, shape (..., 2, 2).

    Parameters
    ----------
    sigma : array_like
        Separation (m), > 0.
    gamma : array_like
        ``phi + theta_l - theta_f`` (rad).
    c : float
        Front-point offset (m), > 0.
    """
    _check(sigma, c)
    return _mat(law.model_F.py_func(np.asarray(sigma, float), np.asarray(gamma, float), c))


def F_inverse(sigma, gamma, c: float) -> np.ndarray:
    """``F^{-1}(sigma, gamma)`` (the thesis' (3.17)), shape (..., 2, 2).

    Parameters
    ----------
    sigma : array_like
        Separation (m), > 0.
    gamma : array_like
        ``phi + theta_l - theta_f`` (rad).
    c : float
        Front-point offset (m), > 0.
    """
    _check(sigma, c)
    return _mat(law.model_F_inverse.py_func(np.asarray(sigma, float), np.asarray(gamma, float),
                                            c))


def det_F(sigma, c: float):
    """``det F = c / sigma``.

    Parameters
    ----------
    sigma : array_like
        Separation (m), > 0.
    c : float
        Front-point offset (m), > 0.
    """
    _check(sigma, c)
    return c / np.asarray(sigma, dtype=float)


def L_matrix(sigma, phi) -> np.ndarray:
    """``L(sigma, phi)``, shape (..., 2, 2).

    Parameters
    ----------
    sigma : array_like
        Separation (m), > 0.
    phi : array_like
        Bearing (rad).
    """
    _check(sigma, 1.0)
    return _mat(law.model_L.py_func(np.asarray(sigma, float), np.asarray(phi, float)))


def zdot(sigma, phi, gamma, u_f, u_l, c: float) -> np.ndarray:
    """``(sigma_dot, phi_dot)`` for follower input ``u_f`` and leader input ``u_l``.

    Parameters
    ----------
    sigma : array_like
        Separation (m), > 0.
    phi : array_like
        Bearing (rad).
    gamma : array_like
        ``phi + theta_l - theta_f`` (rad).
    u_f, u_l : array_like, shape (..., 2)
        Follower and leader inputs ``(v, omega)`` in m/s, rad/s.
    c : float
        Front-point offset (m), > 0.
    """
    _check(sigma, c)
    uf = np.asarray(u_f, dtype=float)
    ul = np.asarray(u_l, dtype=float)
    s, p = law.model_zdot.py_func(np.asarray(sigma, float), np.asarray(phi, float),
                                  np.asarray(gamma, float), uf[..., 0], uf[..., 1],
                                  ul[..., 0], ul[..., 1], c)
    return np.stack(np.broadcast_arrays(s, p), axis=-1)
