"""Chapter 1's statement about the code: the simulator integrates with RK4, not exact arcs."""

from __future__ import annotations

import pytest

from formation_lib.thesis.ch1_claims import IntegratorClaim, claim_simulator_integrator


def test_simulator_is_rk4_of_the_closed_loop_not_the_exact_arc():
    v, omega, T, dt = 1.0, 2.0, 1.5, 0.05
    cl = claim_simulator_integrator(dt, v, omega, T)
    assert cl.integrator == "RK4"
    assert cl.rk4_difference < 1e-12
    assert cl.order == pytest.approx(4.0, abs=0.1)
    # With omega constant RK4 integrates theta exactly, and each position step is
    # Simpson's rule on v cos(theta(t)): error <= h^5 v omega^4 / 2880 per step.
    bound = T * dt ** 4 * v * omega ** 4 / 2880
    assert 1e-3 * bound < cl.exact_difference[0] <= bound


def test_integrator_word_boundaries():
    assert IntegratorClaim((0.1, 0.05), 1e-16, (1e-6, 6.25e-8), 4.0).integrator == "RK4"
    assert IntegratorClaim((0.1, 0.05), 1e-16, (1e-15, 1e-15), 0.0).integrator == "exact arcs"
    assert IntegratorClaim((0.1, 0.05), 1e-9, (1e-6, 6.25e-8), 4.0).integrator == "other"
    assert IntegratorClaim((0.1, 0.05), 1e-16, (1e-6, 2.5e-7), 2.0).integrator == "other"
