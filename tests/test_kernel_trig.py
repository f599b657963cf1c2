"""The single run's trigonometry shortcuts equal what they replace.

The kernel takes one cosine and sine of each heading per stage and builds the other
angles' from them (``_laws.angle_sum_cs``, ``bearing_cos_sin``), and wraps angles with
``wrap_scalar`` instead of a remainder call. Each shortcut is compared here with the
direct formula it stands for: ``wrap_scalar`` bit for bit with ``wrap`` (the same
numbers, by Sterbenz's lemma), the identities with ``np.cos``/``np.sin`` of the angle
itself at a few ulps, and the kernel's steps (``_measure_cs``, ``_laws.pid_step_cs``,
``backstepping_step_cs``) with the same steps composed from the angle-taking laws of
``_laws`` (``separation_bearing``, ``leader_frame_errors``, ``pid_task_space_law``,
``follower_frame_errors``, ``backstepping_law``, ..., each checked against its sympy
derivation in ``tests/test_symbolic_*.py``) at 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from formation_lib import _kernel as K
from formation_lib import _laws as law

N = 2000


@pytest.fixture(scope="module")
def rng():
    return np.random.default_rng(20261224)


@njit(cache=False, fastmath=False)
def _both_wraps(a):
    out = np.empty((a.size, 2))
    for k in range(a.size):
        out[k, 0] = law.wrap(a[k])
        out[k, 1] = law.wrap_scalar(a[k])
    return out


def _edges():
    """Angles at and an ulp or a few around every boundary of the shortcut's ranges."""
    pts = []
    for m in range(-7, 8):
        base = m * np.pi
        for direction in (np.inf, -np.inf):
            x = base
            for _ in range(6):
                pts.append(x)
                x = np.nextafter(x, direction)
    pts += [-law.TWO_PI - np.pi, law.TWO_PI - np.pi, 2 * law.TWO_PI - np.pi, 0.0, -0.0,
            5e-324, -5e-324, 1e300, -1e300, np.inf, -np.inf, np.nan]
    return np.array(pts)


def test_wrap_scalar_is_wrap_bit_for_bit(rng):
    a = np.concatenate([rng.uniform(-30.0, 30.0, 200_000), _edges()])
    got = _both_wraps(a)
    nan = np.isnan(got[:, 0])
    assert np.array_equal(nan, np.isnan(got[:, 1]))
    assert np.array_equal(got[~nan, 0].view(np.int64), got[~nan, 1].view(np.int64))
    # and the result lies in [-pi, pi) wherever it is finite
    fin = np.isfinite(got[:, 1])
    assert np.all((got[fin, 1] >= -np.pi) & (got[fin, 1] < np.pi))


def test_angle_identities_match_direct_trigonometry(rng):
    a = rng.uniform(-10.0, 10.0, N)
    b = rng.uniform(-10.0, 10.0, N)
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    cs, ss = law.angle_sum_cs(ca, sa, cb, sb)
    np.testing.assert_allclose(cs, np.cos(a + b), rtol=0, atol=2e-15)
    np.testing.assert_allclose(ss, np.sin(a + b), rtol=0, atol=2e-15)
    cd, sd = law.angle_difference_cs(ca, sa, cb, sb)
    np.testing.assert_allclose(cd, np.cos(a - b), rtol=0, atol=2e-15)
    np.testing.assert_allclose(sd, np.sin(a - b), rtol=0, atol=2e-15)


def test_bearing_cos_sin_is_cos_sin_of_the_bearing(rng):
    xl, yl, xf, yf = rng.uniform(-5.0, 5.0, (4, N))
    thl, thf = rng.uniform(-7.0, 7.0, (2, N))
    c = rng.uniform(0.05, 0.5, N)
    sigma, phi = law.separation_bearing.py_func(xl, yl, thl, xf, yf, thf, c)
    sx, sy = law.separation_vector.py_func(xl, yl, xf, yf, np.cos(thf), np.sin(thf), c)
    np.testing.assert_array_equal(np.hypot(sx, sy), sigma)
    cphi, sphi = law.bearing_cos_sin.py_func(sx, sy, sigma, np.cos(thl), np.sin(thl))
    keep = sigma > 1e-3  # the two formulas meet where the bearing is defined
    np.testing.assert_allclose(cphi[keep], np.cos(phi[keep]), rtol=0, atol=1e-14)
    np.testing.assert_allclose(sphi[keep], np.sin(phi[keep]), rtol=0, atol=1e-14)


def _scenario_point(rng):
    xl, yl, x, y = rng.uniform(-5.0, 5.0, 4)
    thl, th = rng.uniform(-7.0, 7.0, 2)
    c = rng.uniform(0.05, 0.5)
    c_true = c if rng.random() < 0.5 else rng.uniform(0.05, 0.5)
    return xl, yl, thl, x, y, th, c, c_true, rng.uniform(0.5, 3.0), rng.uniform(-np.pi, np.pi)


def _measure_from_angles(xl, yl, thl, x, y, th, c, c_true, sd, pd):
    """``(sigma, phi, e_sigma, e_phi)`` measured (offset ``c``) and true (``c_true``), from
    ``_laws.separation_bearing`` of the poses."""
    out = []
    for offset in (c, c_true):
        sigma, phi = law.separation_bearing(xl, yl, thl, x, y, th, offset)
        out += [sigma, phi, sd - sigma, law.wrap(pd - phi)]
    return tuple(out)


def test_measure_cs_equals_the_separation_and_bearing_of_the_poses(rng):
    for _ in range(300):
        xl, yl, thl, x, y, th, c, c_true, sd, pd = _scenario_point(rng)
        old = _measure_from_angles(xl, yl, thl, x, y, th, c, c_true, sd, pd)
        new = K._measure_cs(xl, yl, thl, np.cos(thl), np.sin(thl), x, y, th, np.cos(th),
                            np.sin(th), c, c_true, sd, pd, c != c_true, True)
        # the measured and true signals: the same operations, the same bits
        assert new[:4] == old[:4] and new[6:] == old[4:]
        np.testing.assert_allclose(new[4:6], (np.cos(old[1]), np.sin(old[1])), rtol=0,
                                   atol=1e-14)
        # without the bearing: the same separation and cosines, phi and e_phi left 0
        lean = K._measure_cs(xl, yl, thl, np.cos(thl), np.sin(thl), x, y, th, np.cos(th),
                             np.sin(th), c, c_true, sd, pd, c != c_true, False)
        assert lean[0] == new[0] and lean[2] == new[2] and lean[4:6] == new[4:6]
        assert lean[1] == 0.0 and lean[3] == 0.0


def _pid_from_angles(sigma, phi, thl, th, vl, wl, i_t, i_v, f_t, f_v, sd, pd, kp, ki, kd, tau,
                     variant, c):
    """The PID step from the angles: the errors (3.35), their filtered derivatives and
    the variant's law, as ``_laws`` writes them."""
    et, ev = law.leader_frame_errors(sigma, phi, sd, pd)
    d_t = (et - f_t) / tau
    d_v = (ev - f_v) / tau
    if variant == 0:
        v, w = law.pid_task_space_law(et, ev, i_t, i_v, d_t, d_v, kp, ki, kd, thl, th, vl, wl,
                                      sd, pd, c)
    elif variant in (1, 2):
        v, w = law.pid_printed_law(et, ev, i_t, i_v, d_t, d_v, kp, ki, kd, vl,
                                   1.0 if variant == 1 else -1.0)
    else:
        v, w = law.pid_rescaled_law(et, ev, i_t, i_v, d_t, d_v, kp, ki, kd, vl, c)
    return v, w, et, ev, d_t, d_v


@pytest.mark.parametrize("variant", [0, 1, 2, 3])
def test_pid_step_cs_equals_the_laws_from_the_angles(rng, variant):
    for _ in range(200):
        xl, yl, thl, x, y, th, c, _, sd, pd = _scenario_point(rng)
        sigma, phi = law.separation_bearing(xl, yl, thl, x, y, th, c)
        cphi, sphi = np.cos(phi), np.sin(phi)
        vl, wl, i_t, i_v, f_t, f_v = rng.uniform(-2.0, 2.0, 6)
        kp, ki, kd = rng.uniform(0.1, 5.0, 3)
        tau = rng.uniform(0.005, 0.05)
        old = _pid_from_angles(sigma, phi, thl, th, vl, wl, i_t, i_v, f_t, f_v, sd, pd, kp, ki,
                               kd, tau, variant, c)
        new = law.pid_step_cs(sigma, cphi, sphi, np.cos(thl), np.sin(thl), np.cos(th),
                              np.sin(th), vl, wl, i_t, i_v, f_t, f_v, sd, np.cos(pd), np.sin(pd),
                              kp, ki, kd, tau, variant, c)
        np.testing.assert_allclose(new, old, rtol=1e-12, atol=1e-12)


def _bs_from_angles(sigma, phi, thl, th, vl, wl, thd, sd, pd, k1, k2, k3, printed, c):
    """The backstepping step from the angles: the errors (3.36), the law (3.40) with the
    reference-heading rate (3.38) and the Lyapunov function, as ``_laws`` writes them."""
    x_fe, y_fe, th_fe = law.follower_frame_errors(sigma, phi, sd, pd, thl, th, thd)
    v, w, thd_dot = law.backstepping_law(x_fe, y_fe, th_fe, thl - th, vl, wl, sd, pd, k1, k2,
                                         k3, c, printed)
    return v, w, thd_dot, x_fe, y_fe, th_fe, law.backstepping_lyapunov(x_fe, y_fe, th_fe, k2,
                                                                      k3, c)


@pytest.mark.parametrize("printed", [0.0, 1.0])
def test_bs_step_cs_equals_the_laws_from_the_angles(rng, printed):
    for _ in range(200):
        xl, yl, thl, x, y, th, c, _, sd, pd = _scenario_point(rng)
        sigma, phi = law.separation_bearing(xl, yl, thl, x, y, th, c)
        vl, wl = rng.uniform(-2.0, 2.0, 2)
        thd = rng.uniform(-7.0, 7.0)
        k1, k2, k3 = rng.uniform(0.1, 10.0, 3)
        old = _bs_from_angles(sigma, phi, thl, th, vl, wl, thd, sd, pd, k1, k2, k3, printed, c)
        new = law.backstepping_step_cs(sigma, np.cos(phi), np.sin(phi), np.cos(thl),
                                       np.sin(thl), th, np.cos(th), np.sin(th), vl, wl, thd, sd,
                                       np.cos(pd), np.sin(pd), k1, k2, k3, printed, c)
        np.testing.assert_allclose(new, old, rtol=1e-12, atol=1e-11)


def test_inner_stages_without_signals_give_the_same_rates(rng):
    """``_rhs`` with ``signals`` = 0 (the inner RK4 stages) skips the bearing of PID and
    backstepping followers: the rates and inputs must be the same bits as with it."""
    from formation_lib import load_scenario
    from formation_lib.simulator import Formation

    form = Formation.from_scenario(load_scenario("analysis-fixed"))
    n = len(form.names)
    X0 = K.initial_state(form.poses, form.parent, form.kind, form.params, form.sigma_d,
                         form.phi_d, form.c, form.ext).reshape(n, -1)
    for _ in range(50):
        X = X0.copy()
        X[:, :3] += rng.normal(0.0, 0.5, (n, 3))
        X[1:, 3:] += rng.normal(0.0, 0.1, (n - 1, X.shape[1] - 3))
        out = []
        for signals in (1, 0):
            trig = np.zeros((n, 4))
            K._fill_phi_d_trig(form.phi_d, trig)
            dX, U = np.zeros_like(X), np.zeros((n, 2))
            AUX, SIG = np.zeros((n, K.N_AUX)), np.zeros((n, K.N_SIG))
            K._rhs(0.25, X, form.parent, form.kind, form.params, form.sigma_d, form.phi_d,
                   form.c, form.ext, form.obstacles, 0, form.segments, 0, U, dX, U, AUX, SIG,
                   np.empty((K.MAX_CONSTRAINTS, 3)), np.empty(K.MAX_CONSTRAINTS), trig,
                   signals)
            out.append((dX, U, SIG))
        assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])
        assert np.all(out[0][2][1:, 0] > 0.0) and np.all(out[1][2][1:, :4] == 0.0)


@pytest.mark.parametrize("epsilon", [0.05, 0.0])
@pytest.mark.parametrize("printed", [False, True])
def test_ism_step_cs_equals_the_ism_step_from_the_angles(rng, epsilon, printed):
    """The batch kernel's ISM step from gamma's cosine and sine against the single run's
    ``_kernel._ism_step`` (gamma from the angles, :func:`_laws.ism_law` with the exponent
    1), down to the singular separation: sigma from 3 m to 1e-9 m, and 0."""
    sigmas = np.concatenate([rng.uniform(0.2, 3.0, 150), 10.0 ** rng.uniform(-9.0, -1.0, 50),
                             [0.0]])
    for sigma in sigmas:
        phi, thl, th = rng.uniform(-np.pi, np.pi), rng.uniform(-7.0, 7.0), rng.uniform(-7, 7)
        e_s, e_p = rng.uniform(-1.5, 1.5), rng.uniform(-np.pi, np.pi)
        xi_s, xi_p = rng.uniform(-0.5, 0.5, 2)
        lam, gain, c = rng.uniform(0.1, 3.0), rng.uniform(0.5, 10.0), rng.uniform(0.05, 0.3)
        old = K._ism_step(sigma, phi, e_s, e_p, thl, th, xi_s, xi_p, lam, gain, epsilon, 1.0,
                          printed, c)
        gamma = law.relative_gamma(phi, thl, th)
        new = law.ism_step_cs(sigma, np.cos(gamma), np.sin(gamma), e_s, e_p, xi_s, xi_p, lam,
                              gain, epsilon, printed, c)
        # (v, omega) at 1e-12; the sliding variables are the same operations, the same
        # bits; the rates of the integrals are the errors (the exponent 1)
        np.testing.assert_allclose(new[:2], old[:2], rtol=1e-12, atol=1e-12)
        assert new[2:] == old[4:]
        assert old[2:4] == (e_s, e_p)
