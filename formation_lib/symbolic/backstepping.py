"""Backstepping (thesis (3.36)-(3.44)): derivation, Lyapunov function and where the
printed law leaves the heading error."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from . import models as M

__all__ = [
    "BSDerivation", "bs_derivation", "BSLyapunov", "bs_lyapunov", "BSPrintedEquilibrium",
    "bs_printed_equilibrium", "BSDesignSteps", "bs_design_steps",
]
from .common import (
    _Frozen,
    _simplify,
)


@dataclass(frozen=True)
class BSDerivation(_Frozen):
    """The backstepping design (3.36)-(3.41) in the error symbols.

    Attributes
    ----------
    x, y, theta : Symbol
        ``x_fe``, ``y_fe``, ``theta_fe``.
    alpha : Symbol
        ``theta_l - theta_f`` (2.8).
    k1, k2, k3 : Symbol
    errors : Matrix (3, 1)
        (3.36) in ``sigma, phi`` and the poses (from
        :func:`~formation_lib.symbolic.models.cartesian_error_dynamics`).
    errors_residual : Matrix (3, 1)
        (3.36) minus the definition ``R(theta_f)^T (P_d - P_f)``: zero.
    rates : Matrix (3, 1)
        (3.37) in the error symbols; ``rates_residual`` (printed minus derived from the
        poses) is zero.
    theta_d_dot : Expr
        (3.38).
    rates_with_reference : Matrix (3, 1)
        (3.37) with (3.38) for ``omega_d``.
    printed_3_39 : Matrix (3, 1)
        (3.39) as printed (third line ``(...)/(c - omega_f)``).
    residual_3_39 : Matrix (3, 1)
        Printed minus derived: nonzero third entry.
    control : dict
        ``{"printed": (v_f, omega_f), "corrected": (v_f, omega_f)}``: (3.40) with
        ``sin(phi_d + alpha)`` in ``omega_f`` as printed, and with ``cos``.
    closed_loop : dict
        ``{"printed": Matrix, "corrected": Matrix}``: the rates under each law, with
        ``omega_f`` kept as a symbol where (3.41) keeps it.
    printed_3_41 : Matrix (3, 1)
        (3.41) as printed.
    residual_3_41 : dict
        Closed loop minus (3.41): zero for ``"corrected"``; for ``"printed"``
        ``(0, r, r / c)`` with ``r = sigma_d omega_l (cos - sin)(phi_d + alpha)``.
    """

    x: sp.Symbol
    y: sp.Symbol
    theta: sp.Symbol
    alpha: sp.Symbol
    k1: sp.Symbol
    k2: sp.Symbol
    k3: sp.Symbol
    c: sp.Symbol
    sigma_d: sp.Symbol
    phi_d: sp.Symbol
    v_l: sp.Symbol
    omega_l: sp.Symbol
    v_f: sp.Symbol
    omega_f: sp.Symbol
    errors: sp.Matrix
    errors_residual: sp.Matrix
    rates: sp.Matrix
    rates_residual: sp.Matrix
    theta_d_dot: sp.Expr
    rates_with_reference: sp.Matrix
    printed_3_39: sp.Matrix
    residual_3_39: sp.Matrix
    control: dict
    closed_loop: dict
    printed_3_41: sp.Matrix
    residual_3_41: dict


def _bs_symbols():
    k1, k2, k3 = sp.symbols("k_1 k_2 k_3", positive=True)
    alpha = sp.Symbol("alpha", real=True)
    return k1, k2, k3, alpha


@cache
def bs_derivation() -> BSDerivation:
    """Derive the backstepping closed loop and compare each printed step."""
    ce = M.cartesian_error_dynamics()
    k1, k2, k3, al = _bs_symbols()
    x, y, th = ce.x_fe, ce.y_fe, ce.theta_fe
    c, sd, pd = ce.c, ce.symbols.sigma_d, ce.symbols.phi_d
    vl, wl, vf, wf = ce.leader.v, ce.leader.omega, ce.follower.v, ce.follower.omega
    alpha_expr = ce.alpha
    rates = sp.Matrix(ce.error_rates_printed_3_37).subs(alpha_expr, al)
    thd_dot = (vl * sp.sin(al) + sd * wl * sp.cos(pd + al) + 2 * k2 * y) / c
    with_ref = rates.subs(ce.omega_d, thd_dot)
    printed_339 = sp.Matrix([
        wf * y - vf + vl * sp.cos(al) - sd * wl * sp.sin(pd + al),
        -wf * x - c * wf + vl * sp.sin(al) + sd * wl * sp.cos(pd + al),
        (vl * sp.sin(al) + sd * wl * sp.cos(pd + al) + 2 * k2 * y) / (c - wf)])
    v_law = k1 * x + vl * sp.cos(al) - sd * wl * sp.sin(pd + al)
    control = {
        "printed": (v_law, (vl * sp.sin(al) + sd * wl * sp.sin(pd + al) + k2 * y + k3 * th) / c),
        "corrected": (v_law, (vl * sp.sin(al) + sd * wl * sp.cos(pd + al) + k2 * y + k3 * th)
                      / c),
    }
    printed_341 = sp.Matrix([wf * y - k1 * x, -wf * x - k2 * y - k3 * th,
                             (-k3 * th + k2 * y) / c])
    closed, resid = {}, {}
    for name, (vv, ww) in control.items():
        # v_f and the "-c omega_f" and "-omega_f" terms take the law; omega_f multiplying
        # the errors (the rotation of the follower frame) stays a symbol, as in (3.41)
        cl = sp.Matrix([with_ref[0].subs(vf, vv),
                        sp.expand(with_ref[1] + c * wf - c * ww),
                        sp.expand(with_ref[2] + wf - ww)])
        closed[name] = sp.ImmutableMatrix(sp.expand(cl))
        resid[name] = sp.ImmutableMatrix(sp.expand(cl - printed_341).applyfunc(sp.factor_terms))
    return BSDerivation(
        x, y, th, al, k1, k2, k3, c, sd, pd, vl, wl, vf, wf, sp.Matrix(ce.errors_sb),
        sp.Matrix(ce.errors_sb_residual), rates, sp.Matrix(ce.rates_3_37_residual), thd_dot,
        with_ref, printed_339, _simplify(printed_339 - with_ref), control, closed, printed_341,
        resid)


@dataclass(frozen=True)
class BSLyapunov(_Frozen):
    """The Lyapunov function (3.42) and its derivative (3.43)-(3.44).

    Attributes
    ----------
    d : Symbol
        The symbol ``d`` of (3.42), never defined in the thesis.
    V_general : Expr
        (3.42) with ``d``.
    V_dot_general : Expr
        (3.43) along (3.41): contains ``k3 (d/c - 1) y theta``, a cross term of no
        definite sign; it vanishes only for ``d = c``.
    V : Expr
        (3.42) with ``d = c``: ``(x^2 + y^2)/2 + c k3 theta^2 / (2 k2)``.
    V_dot : Expr
        ``-k1 x^2 - k2 y^2 - (k3^2/k2) theta^2``.
    V_dot_printed : Expr
        (3.44) as printed: ``-k1 x^2 - k2 y^2 - k3 theta^2``.
    V_dot_residual : Expr
        Printed minus derived: ``k3 (k3 - k2) theta^2 / k2``, zero only if ``k3 = k2``.
    V_dot_printed_law : Expr
        ``V_dot`` along the closed loop of the *printed* (3.40): the derived ``V_dot``
        plus ``r (y + k3 theta / k2)``, not sign-definite.
    """

    d: sp.Symbol
    V_general: sp.Expr
    V_dot_general: sp.Expr
    V: sp.Expr
    V_dot: sp.Expr
    V_dot_printed: sp.Expr
    V_dot_residual: sp.Expr
    V_dot_printed_law: sp.Expr


@cache
def bs_lyapunov() -> BSLyapunov:
    """Differentiate (3.42) along (3.41), with the undefined ``d`` kept symbolic."""
    b = bs_derivation()
    d = sp.Symbol("d", positive=True)
    x, y, th, k1, k2, k3, c = b.x, b.y, b.theta, b.k1, b.k2, b.k3, b.c
    Vg = (x ** 2 + y ** 2) / 2 + d * k3 * th ** 2 / (2 * k2)
    grad = sp.Matrix([[sp.diff(Vg, x), sp.diff(Vg, y), sp.diff(Vg, th)]])
    Vdg = sp.expand((grad * b.printed_3_41)[0])
    V = Vg.subs(d, c)
    Vd = sp.expand(Vdg.subs(d, c))
    printed = -k1 * x ** 2 - k2 * y ** 2 - k3 * th ** 2
    grad_c = grad.subs(d, c)
    Vd_pl = sp.expand((grad_c * b.closed_loop["printed"])[0])
    r = b.sigma_d * b.omega_l * (sp.cos(b.phi_d + b.alpha) - sp.sin(b.phi_d + b.alpha))
    Vd_pl_form = Vd + r * (y + k3 * th / k2)
    if sp.expand(Vd_pl - Vd_pl_form) != 0:  # pragma: no cover - a derivation check
        raise AssertionError("V_dot along the printed law is not V_dot + r (y + k3 theta/k2)")
    return BSLyapunov(d, Vg, Vdg, V, Vd, printed, sp.factor(sp.expand(printed - Vd)),
                      Vd_pl_form)


@dataclass(frozen=True)
class BSPrintedEquilibrium(_Frozen):
    """Equilibria of the printed backstepping closed loop when ``omega_l != 0``.

    Attributes
    ----------
    residual : Expr
        ``r = sigma_d omega_l (cos(phi_d + alpha) - sin(phi_d + alpha))``.
    equilibrium : dict
        ``x = y = 0``, ``theta = r / k3``: the formation errors vanish, but the
        reference-heading error does not, so ``V`` stays at ``c r^2 / (2 k2 k3)``.
    V_at_equilibrium : Expr
    """

    residual: sp.Expr
    equilibrium: dict
    V_at_equilibrium: sp.Expr


@cache
def bs_printed_equilibrium() -> BSPrintedEquilibrium:
    """Solve the printed closed loop for its equilibria (``x = y = 0``)."""
    b = bs_derivation()
    lv = bs_lyapunov()
    r = b.sigma_d * b.omega_l * (sp.cos(b.phi_d + b.alpha) - sp.sin(b.phi_d + b.alpha))
    cl = b.closed_loop["printed"]
    sol = sp.solve([cl[1].subs({b.x: 0, b.y: 0}), cl[2].subs({b.x: 0, b.y: 0})], [b.theta],
                   dict=True)[0]
    theta_eq = r / b.k3
    if sp.simplify(sol[b.theta] - theta_eq) != 0:  # pragma: no cover - a derivation check
        raise AssertionError("printed backstepping equilibrium is not r / k3")
    eq = {b.x: sp.Integer(0), b.y: sp.Integer(0), b.theta: theta_eq}
    return BSPrintedEquilibrium(r, eq, sp.factor(lv.V.subs(eq)))




@dataclass(frozen=True)
class BSDesignSteps(_Frozen):
    """The backstepping design as two steps, and the heading's zero dynamics.

    Step 1 treats ``omega_f`` in the lateral rate as a *virtual control* of the
    position subsystem ``(x_fe, y_fe)``; step 2 adds the heading error that the
    actual ``omega_f`` leaves and picks the reference-heading rate (3.38) so that
    the cross term of the augmented Lyapunov function vanishes.

    Attributes
    ----------
    V1 : Expr
        ``(x^2 + y^2) / 2``, the position part of (3.42).
    feed_forward : Expr
        ``v_l sin(alpha) + sigma_d omega_l cos(phi_d + alpha)``: the desired point's
        lateral velocity in the follower's frame, what ``-c omega_f`` must cancel.
    omega_virtual : Expr
        The stabilising function ``(feed_forward + k2 y) / c``.
    V1_dot_virtual : Expr
        ``V1_dot`` along (3.37) with ``v_f`` of (3.40) and ``omega_f = omega_virtual``
        (the frame rotation ``omega_f (x y - y x)`` cancels): ``-k1 x^2 - k2 y^2``.
    omega_law : Expr
        (3.40) with the cosine: ``omega_virtual + k3 theta / c``; the heading error
        ``theta`` is what separates the actual from the virtual control.
    a, d : Symbol
        ``theta_d_dot = (feed_forward + a k2 y) / c`` (the thesis has ``a = 2``) and
        the weight ``d`` of (3.42).
    theta_dot_general : Expr
        ``theta_fe_dot = ((a - 1) k2 y - k3 theta) / c`` under ``omega_law``.
    V_dot_general : Expr
        Derivative of ``V1 + d k3 theta^2 / (2 k2)`` along the closed loop.
    cross_coefficient : Expr
        Coefficient of ``y theta`` in ``V_dot_general``:
        ``k3 (d (a - 1) - c) / c``; zero iff ``d (a - 1) = c``.
    a_for_d_equal_c : Expr
        The ``a`` that removes the cross term when ``d = c``: 2, the thesis' ``2 k2``.
    alpha_dot : Expr
        The zero dynamics: ``alpha_dot = omega_l - omega_f`` on the invariant set
        ``x = y = theta = 0``, ``omega_l - feed_forward / c``.
    alpha_dot_line_slope : Expr
        ``d alpha_dot / d alpha`` at ``alpha = 0`` for ``omega_l = 0``: ``-v_l / c``,
        stable for a leader driving forward, as the PID's heading root.
    lateral_input_gain : Expr
        ``d y_fe_dot / d omega_f`` at ``x_fe = 0``: ``-c``. Nonzero, so the real input
        acts on the position errors with no integrator in between (relative degree
        one), and one virtual-control step reaches it: no recursion is needed.
    """

    V1: sp.Expr
    feed_forward: sp.Expr
    omega_virtual: sp.Expr
    V1_dot_virtual: sp.Expr
    omega_law: sp.Expr
    a: sp.Symbol
    d: sp.Symbol
    theta_dot_general: sp.Expr
    V_dot_general: sp.Expr
    cross_coefficient: sp.Expr
    a_for_d_equal_c: sp.Expr
    alpha_dot: sp.Expr
    alpha_dot_line_slope: sp.Expr
    lateral_input_gain: sp.Expr


@cache
def bs_design_steps() -> BSDesignSteps:
    """The virtual-control step, the choice of ``2 k2`` in (3.38), and the zero dynamics."""
    b = bs_derivation()
    x, y, th, k2, k3, c = b.x, b.y, b.theta, b.k2, b.k3, b.c
    al, sd, pd, vl, wl, vf, wf = b.alpha, b.sigma_d, b.phi_d, b.v_l, b.omega_l, b.v_f, b.omega_f
    V1 = (x ** 2 + y ** 2) / 2
    ff = vl * sp.sin(al) + sd * wl * sp.cos(pd + al)
    w_virtual = (ff + k2 * y) / c
    v_law = b.control["corrected"][0]
    # omega_f rotates the frame (terms in x, y: kept symbolic) and moves the front
    # point sideways (-c omega_f: the virtual control acts here)
    rates = b.rates
    x_dot = rates[0].subs(vf, v_law)
    y_dot = sp.expand(rates[1] + c * wf - c * w_virtual)
    V1_dot = sp.expand(x * x_dot + y * y_dot)
    w_law = w_virtual + k3 * th / c
    a, d = sp.Symbol("a", positive=True), sp.Symbol("d", positive=True)
    thd_dot = (ff + a * k2 * y) / c
    th_dot = sp.expand(thd_dot - w_law)
    y_dot_law = sp.expand(rates[1] + c * wf - c * w_law)
    V = V1 + d * k3 * th ** 2 / (2 * k2)
    V_dot = sp.expand(sp.diff(V, x) * x_dot + sp.diff(V, y) * y_dot_law + sp.diff(V, th) * th_dot)
    cross = sp.factor(sp.Poly(V_dot, x, y, th).coeff_monomial(y * th))
    a_c = sp.solve(sp.Eq(cross.subs(d, c), 0), a)
    if len(a_c) != 1:  # pragma: no cover - a derivation check
        raise AssertionError("the cross term does not fix a unique a")
    alpha_dot = wl - ff / c
    slope = sp.simplify(sp.diff(alpha_dot, al).subs({al: 0, wl: 0}))
    return BSDesignSteps(V1, ff, w_virtual, V1_dot, w_law, a, d, sp.factor(th_dot), V_dot,
                         cross, a_c[0], alpha_dot, slope,
                         sp.simplify(sp.diff(rates[1], wf).subs(x, 0)))
