"""Chapter 3's stability verdicts: the ISM layer's eigenvalues and the rescaled PID's speed."""

import math

import numpy as np
import pytest

from formation_lib.errors import ParameterError
from formation_lib.thesis.ch3_stability_claims import (
    claim_ism_layer_eigenvalues,
    claim_pid_rescaled_speed,
)


def _layer_eigenvalues_by_hand(k, epsilon, lam, v, sigma_d, phi_d):
    """Second method: for each eigenvalue g of G, mu^2 + (k/eps + lam - g) mu + k lam/eps = 0.

    From A x = mu x with x = (s, i): s = (mu + lam) i and
    ((k/eps + mu)(mu + lam) - mu G) i = 0, diagonal in G's eigenbasis.
    """
    G = np.array([[0.0, v * math.sin(phi_d)],
                  [-v * math.sin(phi_d) / sigma_d ** 2, v * math.cos(phi_d) / sigma_d]])
    kappa = k / epsilon
    out = []
    for g in np.linalg.eigvals(G):
        out.extend(np.roots([1.0, kappa + lam - g, kappa * lam]))
    return np.array(out)


def test_ism_layer_eigenvalues_match_the_hand_derivation_and_are_complex():
    cl = claim_ism_layer_eigenvalues()
    hand = _layer_eigenvalues_by_hand(7.0, 0.01, 1.0, 2.0, 1.5, 2 * math.pi / 3)
    for mu in hand:
        assert np.min(np.abs(cl.eigenvalues - mu)) < 1e-8 * max(1.0, abs(mu))
    assert cl.verdict == "negative real parts" and cl.stable
    # "all negative" would be wrong: the thesis' circle gives complex pairs
    assert cl.max_imag > 1e-3
    # two near -k/eps, two near -lambda (the page's description), to 1 %
    near_fast = np.sort(np.abs(cl.eigenvalues.real))[2:]
    near_slow = np.sort(np.abs(cl.eigenvalues.real))[:2]
    assert np.allclose(near_fast, cl.k_over_epsilon, rtol=0.01)
    assert np.allclose(near_slow, cl.lam, rtol=0.01)


def test_ism_layer_verdict_flips_where_the_largest_real_part_crosses_zero():
    # a follower ahead of its leader (cos phi_d > 0) with a slow surface and a thin gain
    args = dict(epsilon=0.01, lam=0.1, v=2.0, sigma_d=0.5, phi_d=math.pi / 3)
    lo, hi = 0.005, 0.01
    assert claim_ism_layer_eigenvalues(k=lo, **args).verdict == "a positive real part"
    assert claim_ism_layer_eigenvalues(k=hi, **args).verdict == "negative real parts"
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if claim_ism_layer_eigenvalues(k=mid, **args).stable:
            hi = mid
        else:
            lo = mid
    assert abs(claim_ism_layer_eigenvalues(k=hi, **args).max_real) < 1e-6


@pytest.mark.parametrize("bad", [dict(k=0.0), dict(epsilon=-1.0), dict(lam=0.0),
                                 dict(sigma_d=0.0), dict(v=math.nan)])
def test_ism_layer_claim_rejects_bad_input(bad):
    with pytest.raises(ParameterError, match=next(iter(bad))):
        claim_ism_layer_eigenvalues(**bad)


def test_rescaled_pid_coefficients_match_the_hand_derivation():
    # s^3 + (v + c s)(kd s^2 + kp s + ki) / c: a3 = 1 + kd, a2 = kp + v kd / c, ...
    for v in (2.0, 0.3, -0.7):
        cl = claim_pid_rescaled_speed(v)
        kp, ki, kd, c = 2.0, 4.0, 0.2, 0.1
        assert np.allclose(cl.coefficients, (1 + kd, kp + v * kd / c, ki + v * kp / c,
                                             v * ki / c), rtol=1e-12)
        # the page's margin formula, times 1/c^2
        margin = (c ** 2 * kp * ki + c * v * (kp ** 2 - ki) + v ** 2 * kp * kd) / c ** 2
        assert cl.margin == pytest.approx(margin, rel=1e-12)


def test_rescaled_pid_is_stable_forward_only():
    forward = claim_pid_rescaled_speed(1.0)
    assert forward.verdict == "stable" and forward.failing == ()
    assert forward.max_real < 0
    standing = claim_pid_rescaled_speed(0.0)
    assert standing.verdict == "marginal" and standing.failing == ("a0 > 0",)
    assert np.min(np.abs(standing.roots)) < 1e-12
    reversing = claim_pid_rescaled_speed(-1.0)
    assert reversing.verdict == "unstable" and "a0 > 0" in reversing.failing
    # the margin the page's formula gives is positive at every speed at the thesis' gains,
    # so it alone cannot decide: the word "every speed" needs v > 0
    assert reversing.margin > 0 and standing.margin > 0
    assert np.max(reversing.roots.real) > 0
    small = claim_pid_rescaled_speed(1e-3)
    assert small.verdict == "stable"


def test_rescaled_pid_claim_rejects_bad_input():
    with pytest.raises(ParameterError, match="kd"):
        claim_pid_rescaled_speed(1.0, kd=-0.1)
    with pytest.raises(ParameterError, match="c"):
        claim_pid_rescaled_speed(1.0, c=0.0)
    with pytest.raises(ParameterError, match="v"):
        claim_pid_rescaled_speed(math.inf)
