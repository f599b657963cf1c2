"""Sliding mode, the basics (thesis (3.1)-(3.12)): reaching laws and their control."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

__all__ = ["ReachingLaw", "reaching_laws", "ReachingLawControl", "reaching_law_control"]
from .common import (
    _Frozen,
)


@dataclass(frozen=True)
class ReachingLaw(_Frozen):
    """One reaching law ``s_dot = rate(s)`` for a scalar sliding variable.

    Attributes
    ----------
    name : str
    equation : str
        Thesis equation number.
    s, t, s0 : Symbol
        Sliding variable, time (s), initial value ``s(0) > 0``.
    params : tuple of Symbol
        Positive gains (``K``, ``Q``, ``alpha``).
    rate : Expr
        ``s_dot`` as a function of ``s`` (any sign).
    reachability : Expr
        ``s * s_dot``; negative for ``s != 0`` iff the law attracts from both sides (3.5).
    solution : Expr
        ``s(t)`` from ``s0 > 0`` until it reaches 0.
    solution_residual : Expr
        ``d solution/dt - rate(solution)``: zero.
    reaching_time : Expr
        Time to reach ``s = 0`` from ``s0 > 0``.
    reaching_time_quadrature : Expr
        The same, as ``int_0^{s0} ds / |rate(s)|``.
    """

    name: str
    equation: str
    s: sp.Symbol
    t: sp.Symbol
    s0: sp.Symbol
    params: tuple
    rate: sp.Expr
    reachability: sp.Expr
    solution: sp.Expr
    solution_residual: sp.Expr
    reaching_time: sp.Expr
    reaching_time_quadrature: sp.Expr


@cache
def reaching_laws() -> dict[str, ReachingLaw]:
    """The reaching laws (3.9)-(3.11), solved from ``s(0) = s0 > 0``.

    Returns
    -------
    dict
        ``"constant"`` (3.9) ``s_dot = -K sgn(s)``; ``"proportional"`` (3.10)
        ``s_dot = -Q s - K sgn(s)``; ``"power"`` (3.11 corrected)
        ``s_dot = -K |s|^alpha sgn(s)``; ``"power_printed"`` (3.11 as printed)
        ``s_dot = -K |s|^alpha``, whose ``s * s_dot = -K s |s|^alpha`` is positive
        for ``s < 0``: without the ``sgn(s)`` it drives a negative ``s`` away from the
        surface.
    """
    s = sp.Symbol("s", real=True)
    t = sp.Symbol("t", nonnegative=True)
    s0 = sp.Symbol("s_0", positive=True)
    K, Q = sp.symbols("K Q", positive=True)
    a = sp.Symbol("alpha", positive=True)
    u = sp.Symbol("u", positive=True)  # integration variable on s > 0
    out = {}
    rates = {
        "constant": ("3.9", (K,), -K * sp.sign(s), s0 - K * t),
        "proportional": ("3.10", (K, Q), -Q * s - K * sp.sign(s),
                         (s0 + K / Q) * sp.exp(-Q * t) - K / Q),
        "power": ("3.11", (K, a), -K * sp.Abs(s) ** a * sp.sign(s),
                  (s0 ** (1 - a) - (1 - a) * K * t) ** (1 / (1 - a))),
        "power_printed": ("3.11", (K, a), -K * sp.Abs(s) ** a,
                          (s0 ** (1 - a) - (1 - a) * K * t) ** (1 / (1 - a))),
    }
    A = sp.Symbol("A", positive=True)  # s0^(1-alpha) - (1-alpha) K t > 0 before reaching
    A_dot = -(1 - a) * K
    for name, (eq, params, rate, sol) in rates.items():
        on_pos = rate.subs(s, u)  # s > 0 branch: sign = 1, |s| = s
        if name.startswith("power"):
            sol_A = A ** (1 / (1 - a))
            res = sp.simplify(sp.powdenest(sp.diff(sol_A, A) * A_dot - on_pos.subs(u, sol_A),
                                           force=True))
            t_r = s0 ** (1 - a) / ((1 - a) * K)
            quad = sp.integrate(1 / (-on_pos), (u, 0, s0), conds="none")
        else:
            res = sp.simplify(sp.diff(sol, t) - on_pos.subs(u, sol))
            t_r = sp.solve(sp.Eq(sol, 0), t)[0]
            quad = sp.integrate(1 / (-on_pos), (u, 0, s0))
        reach = sp.expand(s * rate).subs(s * sp.sign(s), sp.Abs(s))
        reach = sp.powsimp(reach.subs(sp.Abs(s) * sp.Abs(s) ** a, sp.Abs(s) ** (1 + a)))
        out[name] = ReachingLaw(name, eq, s, t, s0, params, rate, reach, sol, res,
                                sp.simplify(t_r), sp.simplify(sp.logcombine(quad, force=True)))
    return out


@dataclass(frozen=True)
class ReachingLawControl(_Frozen):
    """Equivalent control (3.7) and reaching-law control (3.12) on ``x_dot = A u + b``.

    For a scalar state ``x`` and input ``u`` with ``A(x, t)``, ``b(x, t)`` and the
    sliding variable ``s(x, t)`` arbitrary functions (the vector case is the same
    algebra with ``(ds/dx A)^{-1}`` a matrix inverse).

    Attributes
    ----------
    s_dot : Expr
        ``ds/dt = s_t + s_x (A u + b)`` for an arbitrary ``u``.
    u_eq : Expr
        (3.7).
    s_dot_eq : Expr
        ``s_dot`` under ``u_eq``: zero.
    u_reach : Expr
        (3.12) with ``Q f_s(s) + K sgn(s)``.
    s_dot_reach : Expr
        ``s_dot`` under (3.12): ``-Q f_s(s) - K sgn(s)``, the reaching law (3.8).
    u_eq_3_3 : Expr
        (3.3) as printed (no ``s_t``).
    u_eq_3_3_residual : Expr
        (3.3) minus (3.7): ``s_t / (s_x A)``: (3.3) holds only for a time-invariant ``s``.
    """

    x: sp.Symbol
    t: sp.Symbol
    u: sp.Symbol
    s_dot: sp.Expr
    u_eq: sp.Expr
    s_dot_eq: sp.Expr
    u_reach: sp.Expr
    s_dot_reach: sp.Expr
    u_eq_3_3: sp.Expr
    u_eq_3_3_residual: sp.Expr


@cache
def reaching_law_control() -> ReachingLawControl:
    """Check (3.3), (3.7) and (3.12) on a general scalar control-affine system."""
    x, t, u = sp.symbols("x t u", real=True)
    Q, K = sp.symbols("Q K", positive=True)
    A = sp.Function("A")(x, t)
    b = sp.Function("b")(x, t)
    s = sp.Function("s")(x, t)
    f = sp.Function("f_s")(s)
    s_x, s_t = sp.diff(s, x), sp.diff(s, t)
    s_dot = s_t + s_x * (A * u + b)
    u_eq = -(s_t + s_x * b) / (s_x * A)
    u_reach = -(s_t + s_x * b + Q * f + K * sp.sign(s)) / (s_x * A)
    u_33 = -(s_x * b) / (s_x * A)
    return ReachingLawControl(x, t, u, s_dot, u_eq, sp.cancel(s_dot.subs(u, u_eq)), u_reach,
                              sp.cancel(s_dot.subs(u, u_reach)), sp.simplify(u_33),
                              sp.simplify(u_33 - u_eq))


# ============================================================================ ISM


