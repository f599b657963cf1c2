"""The sliding-mode demonstrations of chapter 3 (formation_lib.studies._sliding_internal).

The sampled scalar loop is checked against an independent integration of the
same plant with the same held inputs, and its chattering against the two
predictions of the chapter: the signum band (K + D) Ts and the boundary-layer
ratio K Ts / epsilon.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import formation_lib as fl
from formation_lib.studies import _sliding_internal as sliding


def test_exact_between_samples():
    run = sliding.simulate_scalar_smc(k=2.0, lam=1.0, epsilon=0.05, rate=50.0, duration=2.0,
                                      x0=(0.7, -0.3), disturbance=0.5, omega_d=2.0, substeps=4)
    # re-integrate with scipy, holding the run's own input on each sample interval
    Ts = 1.0 / 50.0
    y = np.array([0.7, -0.3])
    for i in range(100):
        u = run.u[4 * i]
        sol = solve_ivp(lambda t, z, u=u: [z[1], u + 0.5 * np.sin(2.0 * t)], (i * Ts, (i + 1) * Ts),
                        y, rtol=1e-12, atol=1e-13)
        y = sol.y[:, -1]
        np.testing.assert_allclose([run.x[4 * (i + 1)], run.x_dot[4 * (i + 1)]], y, atol=1e-9)
    np.testing.assert_allclose(run.s, run.x_dot + 1.0 * run.x)


@pytest.mark.parametrize("rate", [50.0, 100.0, 1000.0])
def test_sign_band(rate):
    run = sliding.simulate_scalar_smc(epsilon=0.0, rate=rate)
    assert run.reaching_time is not None
    assert run.band <= 1.1 * sliding.sign_band(2.0, 0.5, rate)
    assert run.switches_per_second > 0.3 * rate      # it switches at most samples


@pytest.mark.parametrize("rate,eps", [(50.0, 0.005), (50.0, 0.015), (100.0, 0.05), (100.0, 0.02),
                                      (1000.0, 0.005), (50.0, 0.05)])
def test_layer_regime_predicts_switching(rate, eps):
    run = sliding.simulate_scalar_smc(epsilon=eps, rate=rate)
    regime = sliding.layer_regime(2.0, eps, rate)
    if regime == "chattering":
        assert run.switches_per_second > 0.3 * rate
    else:
        # only the slow disturbance (2 rad/s) changes the sign: about 0.64 per second
        assert run.switches_per_second < 2.0


def test_layer_residual_is_eps_d_over_k():
    """Inside a smooth layer s follows eps d(t) / K (the quasi-static equilibrium)."""
    eps, k = 0.05, 2.0
    run = sliding.simulate_scalar_smc(k=k, epsilon=eps, rate=1000.0, duration=6.0)
    late = run.t > 3.0
    np.testing.assert_allclose(run.s[late], eps * run.d[late] / k, atol=2e-3)


def test_bad_parameters():
    with pytest.raises(fl.ParameterError, match="rate"):
        sliding.simulate_scalar_smc(rate=0.5)
    with pytest.raises(fl.ParameterError, match="epsilon"):
        sliding.simulate_scalar_smc(epsilon=-0.1)
    with pytest.raises(fl.ParameterError, match="substeps"):
        sliding.simulate_scalar_smc(substeps=0)
    with pytest.raises(fl.ParameterError, match="samples"):
        sliding.simulate_scalar_smc(rate=1.0e5, duration=10.0)
    with pytest.raises(fl.ParameterError, match="not an ISM"):
        sliding.ism_sampled_run(follower="PID")
    with pytest.raises(ValueError):
        sliding.ism_sampled_run(rate=300.0)      # does not divide 1/dt


def test_ism_sampled_regimes():
    smooth = sliding.ism_sampled_run(epsilon=0.05, rate=250.0)
    assert smooth.regime == "smooth" and smooth.omega_reversals_per_second == 0.0
    assert smooth.S_band < 0.05
    chat = sliding.ism_sampled_run(epsilon=0.01, rate=250.0)
    assert chat.regime == "chattering"
    assert chat.omega_reversals_per_second > 0.5 * 250.0
    cont = sliding.ism_sampled_run(epsilon=0.01, rate=None)
    assert cont.message == "" and cont.S_band <= 0.01


def test_layer_regime_boundaries_follow_the_sampled_map():
    """s_{n+1} = (1 - kappa) s_n: no sign change up to kappa = 1, decay below kappa = 2."""
    # kappa = k / (epsilon rate): 1 and 2 exactly at k = 2, rate = 100
    assert sliding.layer_ratio(2.0, 0.02, 100.0) == 1.0
    assert sliding.layer_regime(2.0, 0.02, 100.0) == "smooth"       # dead-beat
    assert sliding.layer_regime(2.0, 0.0199, 100.0) == "zig-zag"
    assert sliding.layer_regime(2.0, 0.01, 100.0) == "chattering"   # |1 - kappa| = 1
    assert sliding.layer_regime(2.0, 0.0101, 100.0) == "zig-zag"
    for kappa, flips in ((1.0, False), (1.01, True)):
        s = [1.0]
        for _ in range(5):
            s.append((1.0 - kappa) * s[-1])
        assert any(a * b < 0 for a, b in zip(s, s[1:])) is flips
