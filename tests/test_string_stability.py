"""String stability of a link (ch5-5): G(s) derived in sympy, checked against the simulator.

Independent reasons: two sympy derivations (kinematics, zero dynamics of the law) must
agree; the H-infinity norm max(1, |g|) against the supremum of |G(jw)| on a dense grid;
the exact chain step response against a numerical integration of the linear chain; and
the predicted DC and high-frequency gains, and |G(jw)| at two frequencies, against runs
of the nonlinear closed loop (backstepping, the kernel).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

import formation_lib as fl
from formation_lib.errors import ParameterError
from formation_lib.studies import formations as fm
from formation_lib.symbolic import string_stability as ss

BS = fl.Backstepping(k1=10.0, k2=2.0, k3=1.0)


def test_two_derivations_agree():
    lt = ss.link_transfer()
    assert sp.simplify(lt.G - (lt.v + lt.a * lt.s) / (lt.v + lt.c * lt.s)) == 0
    assert lt.residual == 0
    assert lt.dc_gain == 1
    assert sp.simplify(lt.hf_gain - lt.a / lt.c) == 0
    # the magnitude is monotone in w > 0, rising iff |a| > c
    w = sp.Symbol("w", positive=True)
    slope = lt.magnitude_slope.subs(lt.w, w)
    assert sp.simplify(slope / ((lt.a ** 2 - lt.c ** 2) * w)).is_positive


@pytest.mark.parametrize("sigma_d, phi_d", [(0.5, math.pi), (0.05, math.pi), (0.5, 0.3),
                                            (0.2, -2.0), (0.7, math.pi / 2), (0.1, 0.0)])
def test_hinf_norm_is_the_supremum_of_the_magnitude(sigma_d, phi_d):
    w = np.geomspace(1e-3, 1e5, 20001)
    sup = ss.magnitude(w, sigma_d, phi_d, c=0.1, v=1.0).max()
    assert ss.hinf_norm(sigma_d, phi_d, 0.1) == pytest.approx(max(sup, 1.0), rel=1e-6)
    stable = abs(sigma_d * math.cos(phi_d)) <= 0.1
    assert (ss.hinf_norm(sigma_d, phi_d, 0.1) <= 1.0) == stable


def test_chain_step_response_matches_the_linear_ode():
    sigma_d, phi_d, c, v, n = 0.5, math.pi, 0.1, 1.0, 4
    a = sigma_d * math.cos(phi_d)
    t = np.linspace(0.0, 2.0, 401)
    pred = ss.chain_step_response(t, n, sigma_d, phi_d, c, v, omega_step=0.15)

    # theta_k: v theta_k + c theta_k' = v theta_{k-1} + a theta_{k-1}', theta_0' = 0.15;
    # omega_k = theta_k' (zero initial headings; omega_k(0+) follows from the jump)
    def rhs(_, th):
        out = np.empty(n + 1)
        out[0] = 0.15
        for k in range(1, n + 1):
            out[k] = (v * th[k - 1] + a * out[k - 1] - v * th[k]) / c
        return out

    sol = solve_ivp(rhs, (0.0, 2.0), np.zeros(n + 1), t_eval=t, rtol=1e-10, atol=1e-12)
    omega = np.array([rhs(None, y)[1:] for y in sol.y.T])
    np.testing.assert_allclose(pred, omega, rtol=1e-6, atol=1e-8)
    g = a / c
    np.testing.assert_allclose(pred[0], 0.15 * g ** np.arange(1, n + 1), rtol=1e-12)


def test_step_down_a_column_dc_and_high_frequency_gains():
    """A steady turn passes unchanged (DC gain 1); the step's jump is multiplied by g."""
    spacing, c, w_l = 0.6, 0.1, 0.15
    sc = fm.column(4, BS, spacing=spacing, motion=fl.ConstantMotion(1.0, w_l), duration=4.0,
                   dt=0.0005)
    r = fl.simulate(sc)
    omega = r.inputs[:, 1:, 1]
    gains = np.array([ss.link_gain(x.sigma_d, x.phi_d, c) for x in sc.followers])
    assert np.all(np.abs(gains) > 1)                   # string unstable: the jump grows
    np.testing.assert_allclose(omega[0], w_l * np.cumprod(gains), rtol=1e-6)
    np.testing.assert_allclose(omega[-1], w_l, rtol=1e-3)
    # the whole transient of the first link follows the linear prediction
    f = sc.followers[0]
    pred = ss.chain_step_response(r.t, 1, f.sigma_d, f.phi_d, c, 1.0, w_l)[:, 0]
    assert np.max(np.abs(omega[:, 0] - pred)) < 0.02 * abs(w_l * gains[0])


@pytest.mark.parametrize("period", [2.0, 0.25])
def test_magnitude_against_a_sinusoidal_leader(period):
    """|G(jw)| predicts the amplitude of the follower's turn rate."""
    amp, c, spacing = 0.02, 0.1, 0.6
    sc = fm.column(1, BS, spacing=spacing, duration=6 * period + 2.0, dt=0.0005,
                   motion=fl.SPathMotion(v=1.0, omega_amplitude=amp, period=period))
    r = fl.simulate(sc)
    f = sc.followers[0]
    late = r.t > r.t[-1] - 2 * period
    measured = 0.5 * np.ptp(r.inputs[late, 1, 1]) / amp
    predicted = ss.magnitude(2 * math.pi / period, f.sigma_d, f.phi_d, c, 1.0)
    assert measured == pytest.approx(float(predicted), rel=0.02)
    assert 1.0 < measured < ss.hinf_norm(f.sigma_d, f.phi_d, c)


def test_bad_input_is_refused():
    with pytest.raises(ParameterError, match="c must be > 0"):
        ss.link_gain(0.5, 0.0, 0.0)
    with pytest.raises(ParameterError, match="v must be > 0"):
        ss.magnitude(1.0, 0.5, 0.0, 0.1, 0.0)
    with pytest.raises(ParameterError, match="n_links"):
        ss.chain_step_response([0.0], 0, 0.5, 0.0, 0.1, 1.0)
