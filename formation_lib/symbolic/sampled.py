"""The sampled boundary layer (section 5.1): the map of one control period, and its limit.

Held over a period ``T``, the ISM's layer alone is ``S[j + 1] = (1 - a) S[j]``,
``a = T k / epsilon``, stable for ``a < 2``. The held command also turns the robot within
the period, and that turn feeds back. :func:`turning_layer_map` derives the one-period
map of a front-point controller whose in-layer law asks for the velocity
``w = w0 - (a / T) e`` (``e`` the front point's error, m; ``w0`` the slot's velocity,
speed ``U``): the command ``(v, omega)`` that gives ``w`` at the sample is held, the
robot turns by ``omega T``, and its front point's velocity turns with it. Linearised
about a straight run (``omega = 0``), the error along the heading keeps ``1 - a``, but
across it the error and the heading form a pair whose characteristic polynomial reaches
``z = -1`` at ``a = 2 (1 - beta)``, ``beta = U T / (2 c)``: the limit that
:func:`formation_lib.resolution.turning_layer_limit` computes. No approximation beyond
the linearisation enters (the integral of the turn is taken to first order in
``omega``, which is exact for a Jacobian at ``omega = 0``); the ISM's integral term
``lambda`` is left out (its effect is of order ``lambda T``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from .common import _Frozen

__all__ = ["TurningLayerMap", "turning_layer_map"]


@dataclass(frozen=True)
class TurningLayerMap(_Frozen):
    """The linearised one-period map of a sampled layer that turns the robot.

    Attributes
    ----------
    a, T, U, c : Symbol
        ``a = T k / epsilon`` (dimensionless), the period (s), the slot's speed (m/s),
        the front point's offset (m); all positive.
    beta : Expr
        ``U T / (2 c)``, dimensionless.
    state : tuple of Symbol
        ``(e_along, e_across, theta)``: the front point's error along and across the
        heading (m) and the heading's deviation (rad).
    jacobian : Matrix
        The map's Jacobian at the straight run, 3 x 3, in ``state``'s order.
    along : Expr
        The along-track multiplier ``jacobian[0, 0]`` (``1 - a``; the row is decoupled).
    across : Matrix
        The 2 x 2 block of ``(e_across, theta)``.
    flip : Expr
        The block's characteristic polynomial at ``z = -1``: zero where a root leaves the
        unit circle through ``-1``.
    limit : Expr
        The ``a`` at which ``flip`` vanishes: ``2 (1 - beta)``.
    """

    a: sp.Symbol
    T: sp.Symbol
    U: sp.Symbol
    c: sp.Symbol
    beta: sp.Expr
    state: tuple
    jacobian: sp.Matrix
    along: sp.Expr
    across: sp.Matrix
    flip: sp.Expr
    limit: sp.Expr


@cache
def turning_layer_map() -> TurningLayerMap:
    """Derive :class:`TurningLayerMap` (straight run along ``x``, heading 0).

    The command at the sample: ``v = h . w`` and ``omega = h_perp . w / c`` with
    ``h = (cos theta, sin theta)``, so that the front point's velocity
    ``R(theta) (v, c omega)`` is ``w``. Held for ``T``:
    ``p(T) - p(0) = int_0^T R(theta + omega s) ds (v, c omega)`` and
    ``theta(T) = theta + omega T``; the slot moves by ``T w0``.

    Examples
    --------
    >>> m = turning_layer_map()
    >>> sp.simplify(m.limit - 2 * (1 - m.beta))
    0
    """
    a, T, U, c = sp.symbols("a T U c", positive=True)
    ex, ey, th, s, om = sp.symbols("e_along e_across theta s omega", real=True)
    w = sp.Matrix([U, 0]) - (a / T) * sp.Matrix([ex, ey])
    h = sp.Matrix([sp.cos(th), sp.sin(th)])
    h_perp = sp.Matrix([-sp.sin(th), sp.cos(th)])
    v = (h.T * w)[0]
    omega = (h_perp.T * w)[0] / c

    def rot(x):
        return sp.Matrix([[sp.cos(x), -sp.sin(x)], [sp.sin(x), sp.cos(x)]])

    # R(theta + omega s) to first order in omega: exact for the Jacobian at omega = 0
    turn = rot(th) * (sp.eye(2) + om * s * sp.Matrix([[0, -1], [1, 0]]))
    displacement = sp.integrate(turn, (s, 0, T)) * sp.Matrix([v, c * om])
    displacement = displacement.subs(om, omega)
    error_next = sp.Matrix([ex, ey]) + displacement - T * sp.Matrix([U, 0])
    state = (ex, ey, th)
    nxt = sp.Matrix([error_next[0], error_next[1], th + omega * T])
    at_run = {ex: 0, ey: 0, th: 0}
    jac = sp.simplify(nxt.jacobian(sp.Matrix(state)).subs(at_run))
    across = jac[1:, 1:]
    z = sp.Symbol("z")
    flip = sp.expand(across.charpoly(z).as_expr().subs(z, -1))
    (limit,) = sp.solve(sp.Eq(flip, 0), a)
    return TurningLayerMap(a, T, U, c, U * T / (2 * c), state, jac, sp.simplify(jac[0, 0]),
                           across, flip, sp.simplify(limit))
