"""Chapter 3's claims: the printed PID's gain scale, scalar reaching, the ISM's region."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq

from formation_lib.errors import ParameterError
from formation_lib.studies import _sliding_internal as sliding_demos
from formation_lib.symbolic import control as C
from formation_lib.symbolic import models as M
from formation_lib.thesis import ch3_claims as X


@pytest.fixture(scope="module")
def scale_claim():
    return X.claim_pid_gain_scale(duration=2.0)


def test_printed_law_is_the_rescaled_law_at_c_times_the_lateral_gains(scale_claim):
    cl = scale_claim
    assert cl.factor == M.offset_symbol()
    assert cl.factor_value == pytest.approx(0.1, rel=1e-15)
    assert cl.turns == "gently"
    assert cl.times == pytest.approx(10.0, rel=1e-12)
    # the same trajectory to rounding at c K, metres apart at K / c
    assert cl.max_difference < 1e-9
    assert cl.max_difference_inverse > 1e-3
    assert cl.holds


def test_turn_word_flips_with_c():
    """At c > 1 m the printed law turns harder than the task-space law."""
    cl = X.claim_pid_gain_scale(c=2.0, duration=0.5)
    assert cl.turns == "hard" and cl.times == pytest.approx(0.5)
    assert cl.max_difference < 1e-9


def test_routh_verdicts_at_the_thesis_gains(scale_claim):
    pr, rs = scale_claim.printed, scale_claim.rescaled
    # by hand: (c kp + v kd)(c ki + v kp) = (0.2 + 0.2)(0.4 + 2), (1 + c kd) v ki = 1.02 * 4
    assert pr.lhs == pytest.approx(0.4 * 2.4, rel=1e-12)
    assert pr.rhs == pytest.approx(1.02 * 4.0, rel=1e-12)
    assert not pr.holds and max(z.real for z in pr.roots) > 0
    assert rs.holds and max(z.real for z in rs.roots) < 0
    # second method: the roots of the rescaled variant's own lateral factor (sympy)
    lin = C.pid_line_linearisation("rescaled")
    p = C.pid_symbols()
    lateral = max(lin.factors_ideal, key=lambda f: sp.degree(f, lin.s))
    vals = {p.kp: 2, p.ki: 4, p.kd: sp.Rational(1, 5), M.offset_symbol(): sp.Rational(1, 10),
            lin.v: 1}
    coeffs = [float(a) for a in sp.Poly(sp.expand(lateral.subs(vals)), lin.s).all_coeffs()]
    ref = sorted(np.roots(coeffs), key=lambda z: (z.real, z.imag))
    np.testing.assert_allclose(np.array(rs.roots), np.array(ref), rtol=1e-9)


def test_critical_scale_is_the_routh_boundary(scale_claim):
    lam = sp.Symbol("lambda", positive=True)
    # a2 a1 - a3 a0 of the cubic with gains lambda K, solved by sympy
    c, v, kp, ki, kd = sp.Rational(1, 10), 1, 2, 4, sp.Rational(1, 5)
    a3, a2 = 1 + c * lam * kd, v * lam * kd + c * lam * kp
    a1, a0 = v * lam * kp + c * lam * ki, v * lam * ki
    (root,) = sp.solve(sp.expand(a2 * a1 - a3 * a0) / lam, lam)
    assert scale_claim.critical_scale == pytest.approx(float(root), rel=1e-12)
    crit = scale_claim.critical_scale
    assert not X.pid_lateral_routh(crit * (1 - 1e-6)).holds
    assert X.pid_lateral_routh(crit * (1 + 1e-6)).holds
    assert 1.0 < crit < scale_claim.times


def test_only_the_integral_gain_lowers_the_margin(scale_claim):
    assert scale_claim.destabilising == ("ki",)
    base = X.pid_lateral_routh(1.0)
    for name in ("kp", "ki", "kd"):
        gains = {"kp": 2.0, "ki": 4.0, "kd": 0.2}
        gains[name] *= 1.01
        up = X.pid_lateral_routh(1.0, **gains)
        lower = (up.lhs - up.rhs) < (base.lhs - base.rhs)
        assert lower == (name in scale_claim.destabilising)


def test_scalar_reaching_below_the_guarantee():
    for k in (1.0, 0.5):
        cl = X.claim_scalar_reaching(k, 2.0)
        assert not cl.guaranteed and cl.reached
        t_ref = brentq(lambda t, k=k: 2.0 - k * t - math.cos(2 * t), 1.5, 3.0)
        assert cl.reaching_time == pytest.approx(t_ref, abs=1e-9)
        # pushed through the surface, not held: |d(t_r)| > K
        assert cl.held is False and cl.leaves_at == pytest.approx(cl.reaching_time)
        # second method: the sampled simulation of the page, signum law at 10 kHz
        run = sliding_demos.simulate_scalar_smc(k=k, disturbance=2.0, rate=1e4, epsilon=0.0)
        assert run.reaching_time == pytest.approx(cl.reaching_time, abs=2e-3)
        after = run.t > run.reaching_time + 0.5
        assert np.max(np.abs(run.s[after])) > 100 * sliding_demos.sign_band(k, 2.0, 1e4)


def test_scalar_reaching_word_boundaries():
    assert not X.claim_scalar_reaching(0.1, 2.0).reached          # too weak within 6 s
    held = X.claim_scalar_reaching(2.5, 2.0)
    assert held.guaranteed and held.held and held.leaves_at is None
    run = sliding_demos.simulate_scalar_smc(k=2.5, disturbance=2.0, rate=1e4, epsilon=0.0)
    after = run.t > held.reaching_time + 0.01
    assert np.max(np.abs(run.s[after])) <= 2 * sliding_demos.sign_band(2.5, 2.0, 1e4)
    with pytest.raises(ParameterError, match="disturbance"):
        X.claim_scalar_reaching(1.0, -1.0)


def test_ism_layer_region_derivation():
    reg = C.ism_layer_region()
    assert reg.chain_residual == sp.zeros(2, 1)
    assert reg.frobenius_residual == 0 and reg.Q_det_residual == 0


def test_ism_layer_lyapunov_bound_at_random_points():
    """V_dot <= -lam|e|^2 + (1 + mu lam g)|e||w| - mu (k/eps - g)|w|^2 wherever ||G|| <= g."""
    reg = C.ism_layer_region()
    d = C.ism_derivation()
    lam = C.ism_layer_linearisation().lam
    syms = [*reg.e, *reg.w, d.sigma, d.phi, d.u_l[0], d.k, d.epsilon, lam, reg.mu]
    V_dot = sp.lambdify(syms, reg.V_dot, "numpy")
    rng = np.random.default_rng(19)
    v_max, sigma_min = 2.0, 0.7
    g = float(reg.g_bound.subs({reg.v_max: v_max, reg.sigma_min: sigma_min}))
    for _ in range(300):
        e, w = rng.normal(size=2), rng.normal(size=2) * 10 ** rng.uniform(-2, 2)
        sigma, phi = rng.uniform(sigma_min, 5.0), rng.uniform(-np.pi, np.pi)
        vl = rng.uniform(-v_max, v_max)
        k, eps, la = rng.uniform(1, 10), rng.uniform(0.005, 0.1), rng.uniform(0.2, 3)
        mu = 1.0 / (la * g)
        G = np.array([[0.0, vl * np.sin(phi)],
                      [-vl * np.sin(phi) / sigma ** 2, vl * np.cos(phi) / sigma]])
        assert np.linalg.norm(G, 2) <= np.linalg.norm(G) <= g + 1e-12
        ne, nw = np.linalg.norm(e), np.linalg.norm(w)
        bound = -la * ne ** 2 + (1 + mu * la * g) * ne * nw - mu * (k / eps - g) * nw ** 2
        assert V_dot(*e, *w, sigma, phi, vl, k, eps, la, mu) <= bound + 1e-9 * (1 + abs(bound))


def test_ism_region_boundaries():
    base = dict(k=7.0, epsilon=0.01, v_max=2.0, omega_max=1.0, sigma_d=1.5, e_sigma0=-0.39)
    inside = X.ism_region(**base)
    assert inside.inside and inside.sigma_min == pytest.approx(1.5 - 0.78)
    bearing = 2.0 / inside.sigma_min + 1.0
    assert not X.ism_region(**{**base, "k": bearing * (1 - 1e-9)}).inside
    assert X.ism_region(**{**base, "k": bearing * (1 + 1e-9)}).inside
    out = X.ism_region(**{**base, "e_sigma0": 0.76})
    assert not out.inside and "sigma_min > 0" in out.failed
    g = inside.g
    assert not X.ism_region(**{**base, "epsilon": 7.0 / (2 * g) * (1 + 1e-9)}).inside


def test_ism_starts_inside_and_outside_the_region():
    thesis = X.claim_ism_start()
    assert thesis.region.inside and thesis.converged
    outside = X.claim_ism_start((-0.3, 0.3, 0.0))
    assert not outside.region.inside and outside.region.failed[0] == "sigma_min > 0"
    assert outside.converged  # the region is sufficient, not necessary
    with pytest.raises(ParameterError, match="pose"):
        X.claim_ism_start((0.0, 1.0))
