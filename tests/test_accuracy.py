"""Accuracy of the simulator: convergence order in dt and agreement with solve_ivp.

The kernel integrates the closed loop with classical RK4 at a fixed step. On a
smooth closed loop its global error is C dt^4: halving dt divides it by 16. Two
things make the order locally lower, and the tests choose scenarios accordingly:

* the ISM's sat() has a kink at the boundary layer's edge (the right-hand side's
  derivative jumps), and its layer time constant eps/k (1.4 ms) is close to dt;
* a piecewise leader's input jumps at the segment switches.

So the fourth-order tests use backstepping and PID behind a leader on a circle.
"""

from __future__ import annotations

import numpy as np
import pytest

import formation_lib as fl
from formation_lib import kinematics as kin
from formation_lib.geometry import wrap_angle

BUILTIN_NAMES = tuple(fl.builtin_scenarios())


def keep_followers(scenario, names):
    """Copy of a scenario with only the followers ``names`` (their leaders must be kept)."""
    data = fl.load_scenario(scenario).to_dict()
    data["followers"] = [f for f in data["followers"] if f["name"] in names]
    return fl.scenario_from_dict(data)


def pose_difference(a, b):
    """``a - b`` for poses (..., 3), the heading difference wrapped to [-pi, pi)."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d[..., 2] = wrap_angle(d[..., 2])
    return d

# RK4's real-axis stability limit: |1 + z + z^2/2 + z^3/6 + z^4/24| <= 1 for
# -2.785 <= z <= 0 (root of the stability polynomial, computed in the test below)
RK4_REAL_LIMIT = 2.785


def _circle(followers, duration=4.0) -> fl.Scenario:
    return keep_followers(fl.load_scenario("analysis-fixed").replace(duration=duration),
                          followers)


def _at(r: fl.SimulationResult, times: np.ndarray) -> np.ndarray:
    idx = np.round(times / r.scenario.dt).astype(int)
    assert np.allclose(r.t[idx], times, rtol=0, atol=1e-9)
    return r.poses[idx]


def test_rk4_real_stability_limit():
    roots = np.roots([1 / 24, 1 / 6, 1 / 2, 1])  # R(z) = 1, z != 0
    real = roots[np.abs(roots.imag) < 1e-9].real
    assert abs(real.min() + RK4_REAL_LIMIT) < 1e-3


@pytest.mark.parametrize("follower", ["PID", "BS"])
def test_fourth_order_convergence_against_reference(follower):
    """Error vs a tight solve_ivp reference shrinks ~16x per halving of dt."""
    sc = _circle([follower])
    times = np.linspace(0.0, sc.duration, 9)
    # dt = 2^-n s, so that the comparison times (multiples of 0.5 s) are on every grid
    if follower == "PID":
        _, ref = fl.solve_ivp_reference(sc, times, rtol=1e-12, atol=1e-14)
        dts = [2.0 ** -n for n in (7, 8, 9, 10)]
    else:  # BS's reference at rtol 1e-12 is slow; use the default (1e-10) and larger dt
        _, ref = fl.solve_ivp_reference(sc, times)
        dts = [2.0 ** -n for n in (5, 6, 7, 8)]
    errors = []
    for dt in dts:
        r = fl.simulate(sc.replace(dt=dt))
        errors.append(np.max(np.abs(pose_difference(_at(r, times), ref))))
    errors = np.array(errors)
    # every error is well above the reference's own error, of order rtol |y| (DOP853's
    # local error control), so the ratios measure the kernel
    rtol = 1e-12 if follower == "PID" else 1e-10
    assert errors[-1] > 5 * rtol * np.max(np.abs(ref))
    order = np.log2(errors[:-1] / errors[1:])
    # classical RK4: order 4; a margin of 0.4 for pre-asymptotic terms
    assert np.all(np.abs(order - 4.0) < 0.4), order


def test_fourth_order_by_richardson_without_reference():
    """Differences of successive halvings, |x(h) - x(h/2)| ~ C h^4 (1 - 2^-4): ratio 16."""
    sc = _circle(["BS", "PID"])
    times = np.linspace(0.0, sc.duration, 9)
    runs = [_at(fl.simulate(sc.replace(dt=2.0 ** -n)), times) for n in (7, 8, 9, 10)]
    diffs = np.array([np.max(np.abs(pose_difference(a, b))) for a, b in zip(runs, runs[1:])])
    order = np.log2(diffs[:-1] / diffs[1:])
    assert np.all(np.abs(order - 4.0) < 0.4), order


def test_ism_convergence_order_is_locally_lower():
    """The kink of sat() keeps the ISM closed loop convergent but below order 4, and
    erratically so (the error constant depends on where each kink falls on the grid):
    the successive differences shrink at every halving of dt = 2^-9 ... 2^-13 s, at an
    average order between 1.5 and 4.5."""
    sc = _circle(["ISM"])
    times = np.linspace(0.0, sc.duration, 9)
    runs = [_at(fl.simulate(sc.replace(dt=2.0 ** -n)), times) for n in (9, 10, 11, 12, 13)]
    diffs = np.array([np.max(np.abs(pose_difference(a, b))) for a, b in zip(runs, runs[1:])])
    assert np.all(diffs[1:] < diffs[:-1]), diffs
    average = np.log2(diffs[0] / diffs[-1]) / (len(diffs) - 1)
    assert 1.5 < average < 4.5, average
    assert diffs[-1] < 1e-7  # and it does converge


def test_ism_step_stability_limit():
    """Inside the layer S_dot = -(k/eps) S - L u_l: RK4 resolves that mode only for
    dt < 2.785 eps/k (4 ms for the thesis' gains, so the book's 1 ms is safe).

    Just below the limit S settles at -eps L u_l / k; just above it the layer mode is
    amplified by the stages, which then saturate, and S settles at a spurious value."""
    base = _circle(["ISM"], duration=3.0)
    ctrl = base.follower("ISM").controller
    dt_max = RK4_REAL_LIMIT * ctrl.epsilon / ctrl.k
    deviation = {}
    for factor in (0.9, 1.1):
        # a whole number of steps (within 0.2 % of the factor) ends the run at 3 s
        r = fl.simulate(base.replace(dt=base.duration / round(base.duration
                                                              / (dt_max * factor))))
        s = r["ISM"].internals["S_sigma"][-1]
        # (L u_l)_1 = -v_l cos(phi) for the leader's constant inputs
        target = -ctrl.epsilon * (-base.leader.motion.v * np.cos(r.phi[-1, 0])) / ctrl.k
        deviation[factor] = abs(s - target)
    # below: the quasi-static lag is ~(eps/k)^2 |d(L u_l)/dt| << 1e-3 eps
    assert deviation[0.9] < 1e-3 * ctrl.epsilon
    # above: off by a sizeable fraction of the layer
    assert deviation[1.1] > 0.1 * ctrl.epsilon


def test_agreement_with_solve_ivp_on_a_smooth_closed_loop(run):
    """The kernel at the book's dt (1 ms) and DOP853 at rtol 1e-10 agree to 1e-9.

    Backstepping and PID behind the circling leader of 4.5.1 over the whole 10 s;
    the ISM is left out (see the module docstring)."""
    sc = keep_followers("analysis-fixed", ["PID", "BS"])
    times = np.linspace(0.0, sc.duration, 41)
    _, ref = fl.solve_ivp_reference(sc, times)
    got = _at(run(sc), times)
    scale = 1.0 + np.abs(ref)
    assert np.max(np.abs(pose_difference(got, ref)) / scale) <= 1e-9


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_difference_to_solve_ivp_is_the_estimated_rk4_error(name, run):
    """On every built-in scenario (first 3 s, the transients), the kernel's difference to
    solve_ivp is what Richardson's estimate predicts for a fourth-order method:
    err(dt) = (16/15) |x(dt) - x(dt/2)|, so their ratio is ~1.07 (at most 1.25; with
    sliding-mode followers at most 2, the value for local order 1 at the kinks);
    plus DOP853's own tolerance."""
    sc = fl.load_scenario(name).replace(duration=3.0)
    times = np.linspace(0.0, sc.duration, 13)
    _, ref = fl.solve_ivp_reference(sc, times)
    coarse = _at(run(sc), times)
    fine = _at(run(sc.replace(dt=sc.dt / 2)), times)
    dev = np.max(np.abs(pose_difference(coarse, ref)))
    estimate = np.max(np.abs(pose_difference(coarse, fine)))
    ivp_tol = 1e-9 * (1.0 + np.max(np.abs(ref)))  # rtol 1e-10 on O(10) m, with margin
    # for local order p the factor is 1 / (1 - 2^-p): 1.07 for p = 4, 2 for p = 1
    smooth = not any(isinstance(f.controller, fl.IntegralSlidingMode) for f in sc.followers)
    high = 1.25 if smooth else 2.0
    assert dev <= high * estimate + ivp_tol, (dev, estimate)
    if smooth and estimate > 100 * ivp_tol:  # meaningful above DOP853's noise, and for a
        # smooth closed loop, whose error is C dt^4: the ratio is then at least 1
        # (at the ISM's kinks the error is not a smooth function of dt)
        assert 0.9 <= dev / estimate, dev / estimate


def test_piecewise_leader_is_exact_between_switches():
    """With switch times on the grid, each RK4 step sees one constant input: the leader's
    pose equals the composition of exact arcs to RK4 accuracy (Simpson bound ~1e-14)
    plus rounding. (A kernel whose last stage of the step ending on a switch used the
    next segment was off by dt/6 times the sum of the jumps of omega in heading:
    6.7e-5 rad at dt = 1 ms for the 4.5.2 segments.)"""
    segs = [[0.0, 2.0, 0.4], [3.5, 2.0, -0.7], [5.5, 2.0, 0.0]]
    sc = fl.scenario_from_dict({
        "name": "piecewise", "duration": 10.0, "dt": 0.001, "c": 0.1,
        "leader": {"pose": [0.0, 0.0, 0.0], "motion": {"kind": "piecewise", "segments": segs}},
        "followers": []})
    r = fl.simulate(sc)
    p = np.zeros(3)
    for (t0, v, w), t1 in zip(segs, [3.5, 5.5, 10.0]):
        p = kin.exact_step(p, [v, w], t1 - t0)
    err = pose_difference(r.poses[-1, 0], p)
    # RK4 on constant inputs is Simpson's rule: T dt^4 v w^4 / 2880 < 1e-14; rounding
    # of 1e4 steps on coordinates of ~20 m: 1e4 * 4 eps * 20 ~ 2e-11
    assert np.max(np.abs(err)) <= 1e-10, err


def test_record_every_subsamples_the_same_run(builtin, run):
    full = builtin("analysis-fixed")
    sub = run(full.scenario, record_every=10)
    assert np.array_equal(sub.t, full.t[::10])
    assert np.array_equal(sub.poses, full.poses[::10])
    assert np.array_equal(sub.inputs, full.inputs[::10])
    assert np.array_equal(sub.internals_raw, full.internals_raw[::10])
