"""ISM: gain bounds chosen before the run, and the in-layer linearisation at the formation."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import formation_lib as fl
from formation_lib.symbolic import ism as I
from formation_lib.symbolic import models as M


def _circle_values(ism):
    fs, ld = M.formation_symbols(), M.robot_symbols("l")
    d = I.ism_derivation()
    lin = I.ism_layer_linearisation()
    return {fs.sigma_d: ism.sigma_d, fs.phi_d: ism.phi_d, ld.v: 2.0, ld.omega: 1.0,
            d.k: ism.controller.k, d.epsilon: ism.controller.epsilon,
            lin.lam: ism.controller.lam}


def test_layer_linearisation_structure():
    lin = I.ism_layer_linearisation()
    d = I.ism_derivation()
    k_eps = d.k / d.epsilon
    top_left = lin.A[:2, :2] - (-k_eps * sp.eye(2) + lin.G)
    assert sp.simplify(top_left) == sp.zeros(2, 2)
    assert sp.simplify(lin.A[:2, 2:] + lin.lam * lin.G) == sp.zeros(2, 2)
    assert lin.A[2:, :2] == sp.eye(2) and lin.A[2:, 2:] == -lin.lam * sp.eye(2)


def test_ism_error_decays_at_the_slowest_in_layer_eigenvalue_on_the_circle():
    sc = fl.load_scenario("analysis-fixed")
    ism = sc.follower("ISM")
    A = np.array(I.ism_layer_linearisation().A.subs(_circle_values(ism)), dtype=float)
    eig = np.linalg.eigvals(A)
    assert np.max(eig.real) < 0                      # Hurwitz: e = 0 is locally stable
    slowest = np.max(eig.real)
    r = fl.simulate(sc)
    j = r.followers.index("ISM")
    e = np.abs(r.e_sigma[:, j])
    window = (r.t > 3.0) & (r.t < 8.0)
    slope = np.polyfit(r.t[window], np.log(e[window]), 1)[0]
    assert slope == pytest.approx(slowest, rel=0.05)


def test_gain_bounds_hold_along_the_circle_run():
    sc = fl.load_scenario("analysis-fixed")
    ism = sc.follower("ISM")
    g = I.ism_gain_bounds()
    r = fl.simulate(sc)
    j = r.followers.index("ISM")
    e0 = float(r.e_sigma[0, j])
    eps = ism.controller.epsilon
    sigma_min = float(g.sigma_min_bound.subs({M.formation_symbols().sigma_d: ism.sigma_d,
                                              g.e0: e0, g.epsilon: eps}))
    v_max, w_max = 2.0, 1.0
    k = ism.controller.k
    assert k > v_max                                  # separation channel, in advance
    assert sigma_min > 0 and k > v_max / sigma_min + w_max   # bearing channel, in advance
    assert np.min(r.sigma[:, j]) >= sigma_min
    ul = r["leader"].input
    d = I.ism_derivation()
    f_sep = sp.lambdify([d.phi, *d.u_l], g.separation_term)
    f_brg = sp.lambdify([d.sigma, d.phi, *d.u_l], g.bearing_term)
    assert np.max(np.abs(f_sep(r.phi[:, j], ul[:, 0], ul[:, 1]))) <= v_max + 1e-12
    assert np.max(np.abs(f_brg(r.sigma[:, j], r.phi[:, j], ul[:, 0], ul[:, 1]))) <= \
        v_max / sigma_min + w_max
