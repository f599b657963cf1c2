"""Backstepping as two design steps: virtual control, the 2 k2 of (3.38), zero dynamics."""

from __future__ import annotations

import numpy as np
import sympy as sp

import formation_lib as fl
from formation_lib.geometry import wrap_angle
from formation_lib.symbolic import control as C
from formation_lib.symbolic.backstepping import bs_design_steps


def test_virtual_control_step_and_the_cross_term():
    s = bs_design_steps()
    b = C.bs_derivation()
    assert sp.expand(s.V1_dot_virtual + b.k1 * b.x ** 2 + b.k2 * b.y ** 2) == 0
    # the step-2 law is the thesis' (3.40) with the cosine
    assert sp.simplify(s.omega_law - b.control["corrected"][1]) == 0
    # the cross term vanishes iff d (a - 1) = c; with d = c this is the thesis' a = 2
    assert sp.expand(s.cross_coefficient * b.c - b.k3 * (s.d * (s.a - 1) - b.c)) == 0
    assert s.a_for_d_equal_c == 2
    # at a = 2, d = c the general derivative is bs_lyapunov's V_dot
    assert sp.expand(s.V_dot_general.subs({s.a: 2, s.d: b.c}) - C.bs_lyapunov().V_dot) == 0
    # and a = 2 is what (3.38) prints
    thd = (s.feed_forward + s.a * b.k2 * b.y) / b.c
    assert sp.expand(thd.subs(s.a, 2) - b.theta_d_dot) == 0


def test_zero_dynamics_of_the_heading_on_the_line_and_on_the_circle():
    s = bs_design_steps()
    b = C.bs_derivation()
    assert sp.simplify(s.alpha_dot_line_slope + b.v_l / b.c) == 0
    # on the thesis' circle the heading settles where alpha_dot = 0 with a negative slope
    sc = fl.load_scenario("analysis-fixed")
    f = sc.follower("BS")
    r = fl.simulate(sc)
    alpha_end = float(wrap_angle(r["leader"].pose[-1, 2] - r["BS"].pose[-1, 2]))
    vals = {b.v_l: 2.0, b.omega_l: 1.0, b.sigma_d: f.sigma_d, b.phi_d: f.phi_d, b.c: sc.c}
    g = sp.lambdify(b.alpha, s.alpha_dot.subs(vals))
    dg = sp.lambdify(b.alpha, sp.diff(s.alpha_dot, b.alpha).subs(vals))
    # the root of alpha_dot nearest the simulated heading difference, by bisection
    lo, hi = alpha_end - 0.3, alpha_end + 0.3
    assert np.sign(g(lo)) != np.sign(g(hi))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sign(g(mid)) == np.sign(g(lo)) else (lo, mid)
    assert abs(alpha_end - 0.5 * (lo + hi)) < 1e-6
    assert dg(alpha_end) < 0


def test_one_step_reaches_the_real_input():
    """omega_f enters the lateral rate with gain -c: relative degree one, no recursion."""
    from formation_lib.symbolic import control as C

    steps = C.bs_design_steps()
    b = C.bs_derivation()
    assert sp.simplify(steps.lateral_input_gain + b.c) == 0
    # the gain vanishes only with c: at c = 0 a second (recursive) step would be needed
    assert steps.lateral_input_gain.subs(b.c, 0) == 0
