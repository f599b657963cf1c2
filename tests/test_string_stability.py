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


# --- the peak (L_inf -> L_inf) gain: issue 19 item 2 -------------------------------------

def test_impulse_response_and_its_l1_norm_in_sympy():
    ir = ss.impulse_response()
    assert sp.simplify(ir.delta_weight - ir.g) == 0
    assert sp.simplify(ir.smooth - (1 - ir.g) * sp.exp(-ir.t / ir.tau) / ir.tau) == 0
    assert ir.laplace_residual == 0
    assert sp.simplify(ir.l1_norm - (sp.Abs(ir.g) + sp.Abs(1 - ir.g))) == 0
    for g, peak in ((-1, 3), (-0.5, 2), (0, 1), (0.5, 1), (1, 1), (2, 3)):
        assert float(ir.l1_norm.subs(ir.g, g)) == pytest.approx(peak, abs=1e-12)


@pytest.mark.parametrize("a, energy, peak", [
    (-0.10, True, False),      # exactly c behind: ||G||_inf = 1, but peak gain 3
    (-0.001, True, False),     # just behind the axle: peak gain 1.02
    (0.0, True, True),         # on the axle (a side slot): both
    (0.05, True, True),
    (0.10, True, True),        # exactly c ahead: both
    (0.1001, False, False),    # just beyond c ahead: neither
])
def test_both_verdicts_flip_at_their_own_boundaries(a, energy, peak):
    sigma_d = 0.5
    phi_d = -math.acos(a / sigma_d)
    v = ss.string_stability(sigma_d, phi_d, 0.1)
    assert v.energy_stable is energy
    assert v.peak_stable is peak
    assert v.peak == pytest.approx(abs(a / 0.1) + abs(1 - a / 0.1), abs=1e-12)


def test_chain_peak_gain_against_a_numerical_integral_and_the_worst_input():
    """Closed form (incomplete gamma between sign changes) against a trapezoid integral of
    |h|, and against the exact response to the sign-switching input it constructs."""
    for gains in ([-1.0], [-0.5], [-2.0] + [-1.0] * 8, [0.3, -0.7, 1.5], [0.5] * 3):
        b = ss.chain_coefficients(gains)
        x = np.linspace(0.0, 120.0, 1_200_001)
        smooth = sum(b[m] * x ** (m - 1) / math.factorial(m - 1) for m in range(1, len(b)))
        numeric = abs(b[0]) + np.trapezoid(np.abs(smooth * np.exp(-x)), x)
        assert ss.chain_peak_gain(gains) == pytest.approx(numeric, rel=1e-6)
        t_end = 4.0
        switches, u0 = ss.chain_worst_input(gains, 0.1, 1.0, t_end)
        t = np.linspace(0.0, t_end + 1e-4, 400_002)
        reached = np.abs(ss.chain_response(t, gains, 0.1, 1.0, switches, u0)[:, -1]).max()
        assert reached == pytest.approx(ss.chain_peak_gain(gains), rel=1e-3)
    assert ss.chain_peak_gain([-1.0]) == pytest.approx(3.0, abs=1e-12)
    assert ss.chain_peak_gain([-0.5]) == pytest.approx(2.0, abs=1e-12)
    assert ss.chain_peak_gain([0.5] * 3) == pytest.approx(1.0, abs=1e-12)


def test_chain_pulse_response_matches_the_linear_ode():
    gains, c, v, T = [-2.0, -1.0, 0.5], 0.1, 1.0, 0.05
    t = np.linspace(0.0, 1.0, 2001)
    pred = ss.chain_pulse_response(t, gains, c, v, T)

    def rhs(tt, th):
        out = np.empty(len(gains) + 1)
        out[0] = 1.0 if tt < T else 0.0
        for k, g in enumerate(gains, start=1):
            out[k] = (v * th[k - 1] + g * c * out[k - 1] - v * th[k]) / c
        return out

    sol = solve_ivp(rhs, (0.0, 1.0), np.zeros(len(gains) + 1), t_eval=t, rtol=1e-10,
                    atol=1e-12, max_step=1e-3)
    omega = np.array([rhs(tt, y)[1:] for tt, y in zip(t, sol.y.T)])
    late = t > T + 5e-3                    # away from the pulse's edge, where rhs jumps
    np.testing.assert_allclose(pred[late], omega[late], rtol=1e-5, atol=1e-6)


def _pulse_run(gain, n, duration, amp=0.005):
    motion = fl.PiecewiseMotion(segments_=((0.0, 1.0, 0.0), (0.5, 1.0, amp),
                                           (0.5 + duration, 1.0, 0.0)))
    sc = fm.echelon(n, BS, ahead=gain * 0.1, motion=motion, duration=2.0, dt=0.0005)
    r = fl.simulate(sc)
    return r, np.abs(r.inputs[:, 1:, 1]).max(axis=0) / amp


@pytest.mark.parametrize("gain, duration, n", [(-0.5, 0.3, 1), (-1.0, 0.05, 4), (0.5, 0.3, 3)])
def test_predicted_peak_ratios_against_the_closed_loop(gain, duration, n):
    """A small turn pulse of the leader through an echelon of BS followers (in their slots):
    each follower's peak turn rate over the pulse's, against the linear prediction."""
    r, measured = _pulse_run(gain, n, duration)
    t = np.linspace(0.0, 1.5, 150_001)
    predicted = np.abs(ss.chain_pulse_response(t, [gain] * n, 0.1, 1.0, duration)).max(axis=0)
    np.testing.assert_allclose(measured, predicted, rtol=1e-2)
    assert fm.position_errors(r).max() < 1e-9            # the slots demand these turns
    grows = bool(np.any(predicted > 1.0 + 1e-9))
    assert grows is (not ss.string_stability(0.5, -math.acos(gain * 0.1 / 0.5), 0.1).peak_stable)


def test_a_sign_switching_leader_reaches_the_peak_gain_in_the_closed_loop():
    amp, c = 0.005, 0.1
    for gain in (-1.0, -0.5):
        switches, u0 = ss.chain_worst_input([gain], c, 1.0, 1.0)
        rows = [(0.0, 1.0, 0.0), (0.5, 1.0, u0 * amp)]
        for k, ts in enumerate(switches, start=1):
            rows.append((0.5 + ts, 1.0, u0 * amp * (-1) ** k))
        sc = fm.echelon(1, BS, ahead=gain * c, motion=fl.PiecewiseMotion(segments_=tuple(rows)),
                        duration=2.0, dt=0.0005)
        peak = np.abs(fl.simulate(sc).inputs[:, 1, 1]).max() / amp
        assert peak == pytest.approx(ss.peak_gain(0.5, -math.acos(gain * c / 0.5), c),
                                     rel=1e-2)


def test_no_column_is_peak_string_stable():
    for n, s in ((1, 0.05), (9, 0.2), (8, 0.15), (4, 0.6), (3, 0.12)):
        col = ss.column_string_stability(n, s, 0.1)
        assert not col.peak_stable
        assert col.gains[0] < 0 and col.peak_gains[0] > 1
        assert col.cascade_peak_gain > 1
    # the exercise's s <= 2c makes the links after the first energy string stable only
    col = ss.column_string_stability(8, 0.15, 0.1)
    np.testing.assert_allclose(col.gains[1:], -0.5)
    assert not col.energy_stable                 # the first link, g = -1.5
    col9 = ss.column_string_stability(9, 0.2, 0.1)
    assert 13.0 < col9.cascade_peak_gain < 13.4


def test_peak_bad_input_is_refused():
    with pytest.raises(ParameterError, match="gains"):
        ss.chain_peak_gain([])
    with pytest.raises(ParameterError, match="duration"):
        ss.chain_pulse_response([0.0], [0.5], 0.1, 1.0, 0.0)
    with pytest.raises(ParameterError, match="spacing"):
        ss.column_string_stability(3, -0.1, 0.1)
    with pytest.raises(ParameterError, match="ahead"):
        fm.echelon(2, BS, ahead=float("nan"))
