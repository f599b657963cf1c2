"""The simulator's contract: result arrays, batches, sampled-data mode, divergence.

Sampled-data predictions are derived here: between samples the followers apply a
held input while their controller states are advanced once per sample period T
by a forward-Euler step. Hence, for the fastest mode of each law:

* ISM inside the layer: S_{n+1} ~ (1 - T k/eps) S_n, stable iff T k/eps < 2;
* PID: the derivative filter is discretised exactly (factor exp(-T/tau)), and the
  error loop's stability follows from a 3x3 discrete matrix (test below);
* backstepping at the thesis' gains has no such fast mode at 50 Hz (k1 T = 0.2).
"""

from __future__ import annotations

import numpy as np
import pytest

import formation_lib as fl
from formation_lib import geometry as geo
from formation_lib import kinematics as kin


def keep_followers(scenario, names):
    """Copy of a scenario with only the followers ``names`` (their leaders must be kept)."""
    data = fl.load_scenario(scenario).to_dict()
    data["followers"] = [f for f in data["followers"] if f["name"] in names]
    return fl.scenario_from_dict(data)

# ------------------------------------------------------------------------ result arrays


@pytest.mark.parametrize("name", ["analysis-fixed", "circle-pid", "figure-eight-ism"])
def test_result_arrays_are_consistent(name, builtin):
    r = builtin(name)
    sc = r.scenario
    n, R = len(r.t), len(r.robots)
    assert r.robots[0] == "leader" and r.followers == r.robots[1:]
    assert r.poses.shape == (n, R, 3) and r.inputs.shape == (n, R, 2)
    assert r.sigma.shape == r.phi.shape == r.e_sigma.shape == r.e_phi.shape == (n, R - 1)
    assert n == sc.n_steps + 1
    assert np.allclose(np.diff(r.t), sc.dt, rtol=0, atol=1e-12)
    for arr in (r.poses, r.inputs, r.sigma, r.phi, r.e_sigma, r.e_phi, r.internals_raw,
                r.controller_states):
        assert np.all(np.isfinite(arr))
    assert np.all(r.poses[..., 2] >= -np.pi) and np.all(r.poses[..., 2] < np.pi)
    for j, follower in enumerate(r.followers):
        f = sc.follower(follower)
        leader = r.leader_of(follower)
        assert leader == f.leader
        c = f.c or sc.c
        # sigma, phi recomputed from the recorded poses (headings wrapped there, not in
        # the kernel: rounding of cos/sin of angles ~10 rad apart, ~1e-15 relative)
        s, p = geo.separation_bearing(r.pose(leader), r.pose(follower), c)
        assert np.allclose(r.sigma[:, j], s, rtol=0, atol=1e-12)
        assert np.allclose(geo.wrap_angle(r.phi[:, j] - p), 0.0, rtol=0, atol=1e-12)
        assert np.array_equal(r.e_sigma[:, j], f.sigma_d - r.sigma[:, j])
        assert np.array_equal(r.e_phi[:, j], geo.wrap_angle(f.phi_d - r.phi[:, j]))
        assert np.array_equal(r.errors(follower)["separation"], r.e_sigma[:, j])
        assert np.allclose(r.front_point(follower), kin.front_point(
            r.pose(follower), c), rtol=0, atol=1e-14)
        assert np.allclose(r.desired_point(follower), geo.desired_point(
            r.pose(leader), f.sigma_d, f.phi_d), rtol=0, atol=1e-14)
        # the desired point and the front point agree at the end (every run converges)
        assert np.hypot(*(r.desired_point(follower)[-1] - r.front_point(follower)[-1])) \
            < 0.0066 * f.sigma_d
        assert set(r.internals(follower)) == set(f.controller.internal_names)
        assert set(r.states(follower)) == set(f.controller.state_names)


def test_result_lookups_reject_unknown_names(builtin):
    r = builtin("analysis-fixed")
    with pytest.raises(ValueError, match="no robot named 'nobody'"):
        r.pose("nobody")
    with pytest.raises(ValueError, match="root leader"):
        r.internals("leader")
    assert r.index("BS") == r.robots.index("BS")


def test_topological_order_of_a_tree():
    """Followers listed before their leaders are integrated after them; any tree works."""
    data = fl.load_scenario("analysis-fixed").replace(duration=1.0).to_dict()
    f = data["followers"]
    # a tree: BS follows the leader, ISM and PID follow BS; listed children first
    f[0]["leader"] = "BS"
    f[1]["leader"] = "BS"
    sc = fl.scenario_from_dict(data)
    r = fl.simulate(sc)
    assert r.robots.index("BS") < r.robots.index("ISM")
    assert r.leader_of("ISM") == "BS" and r.leader_of("PID") == "BS"
    assert r.leader_of("BS") == "leader"


# ------------------------------------------------------------------------------ batches

def _gain_sets(n: int):
    base = fl.load_scenario("analysis-fixed").replace(duration=2.0)
    out = []
    for b in range(n):
        out.append(base.with_follower("ISM", controller=fl.IntegralSlidingMode(
            lam=0.8 + 0.1 * b, k=6.0 + b)).with_follower(
            "PID", controller=fl.PID(kp=1.5 + 0.2 * b, ki=3.0 + 0.5 * b, kd=0.1 * b)).with_follower(
            "BS", controller=fl.Backstepping(k1=5.0 + b, k2=1.0 + 0.5 * b, k3=0.5 + 0.1 * b),
            pose=[-1.25 + 0.05 * b, 1.5, 0.1 * b]))
    return out


@pytest.mark.slow
def test_batch_equals_individual_runs_exactly():
    scs = _gain_sets(5)
    batch = fl.simulate_batch(scs)
    assert batch.ok.all() and all(m == "" for m in batch.messages)
    assert batch.poses.shape[0] == 5
    for b, sc in enumerate(scs):
        one = fl.simulate(sc)
        got = batch.run(b)
        for name in ("t", "poses", "inputs", "sigma", "phi", "e_sigma", "e_phi",
                     "internals_raw", "controller_states"):
            assert np.array_equal(getattr(got, name), getattr(one, name)), name
    # and serial batches equal threaded ones
    serial = fl.simulate_batch(scs, parallel=False)
    assert np.array_equal(serial.poses, batch.poses)


def test_batch_reports_a_diverging_member_without_raising():
    scs = _gain_sets(3)
    bad = scs[1].with_follower("BS", controller=fl.Backstepping(k1=1e5, k2=1e5, k3=1e4))
    batch = fl.simulate_batch([scs[0], bad, scs[2]])
    assert list(batch.ok) == [True, False, True]
    msg = batch.messages[1]
    assert "'BS'" in msg and "t = " in msg and "\n" not in msg
    assert batch.messages[0] == batch.messages[2] == ""
    part = batch.run(1)
    assert len(part.t) == batch.n_valid[1] < len(batch.t)
    assert np.all(np.isfinite(part.poses)) and np.all(np.isfinite(part.inputs))
    # the other members are untouched by the failure
    assert np.array_equal(batch.run(2).poses, fl.simulate(scs[2]).poses)
    with pytest.raises(fl.SimulationDiverged):
        fl.simulate(bad)


def test_batch_rejects_mixed_topologies_and_empty_input():
    a = fl.load_scenario("analysis-fixed").replace(duration=1.0)
    with pytest.raises(ValueError, match="same robots"):
        fl.simulate_batch([a, keep_followers(a, ["ISM", "PID"])])
    with pytest.raises(ValueError, match="controller kinds"):
        fl.simulate_batch([a, a.with_follower("BS", controller=fl.PID())])
    with pytest.raises(ValueError, match="dt"):
        fl.simulate_batch([a, a.replace(dt=0.002)])
    with pytest.raises(ValueError, match="at least one"):
        fl.simulate_batch([])


# ----------------------------------------------------------------- sampled-data mode

def _sampled(name: str, rate: float, **changes) -> fl.Scenario:
    return fl.load_scenario(name).replace(sampling_rate=rate, **changes)


def test_sampled_mode_holds_follower_inputs(run):
    """Zero-order hold at 50 Hz: each follower's input is constant over the 20 steps of a
    sample period, changes between periods, while the tracking leader's does not hold."""
    r = run(_sampled("figure-eight-bs", 50.0, duration=4.0))
    per = int(round(1.0 / (50.0 * r.scenario.dt)))
    assert per == 20
    for follower in r.followers:
        u = r.input(follower)
        blocks = u[: (len(u) // per) * per].reshape(-1, per, 2)
        assert np.all(blocks == blocks[:, :1, :])  # held within every period
        assert np.mean(np.any(blocks[1:, 0] != blocks[:-1, 0], axis=1)) > 0.9
        states = np.stack(list(r.states(follower).values()), -1)
        sb = states[: (len(u) // per) * per].reshape(-1, per, states.shape[-1])
        assert np.all(sb == sb[:, :1, :])  # controller state updated once per sample
    lu = r.input("leader")
    assert np.count_nonzero(np.diff(lu[:, 1])) > 0.9 * (len(lu) - 1)  # not held


def test_sampled_backstepping_converges_with_first_order_hold_error(run):
    """At 50, 100 and 200 Hz the BS chain on the figure-eight converges; the steady
    tracking error left by the hold is O(T): halving T halves it (ratio in [1.6, 2.5])."""
    late = []
    for rate in (50.0, 100.0, 200.0):
        r = run(_sampled("figure-eight-bs", rate))
        err = np.hypot(r.e_sigma, r.e_phi * 0.5)[len(r.t) // 2:]
        late.append(np.max(err))
        # converged: inside Table 4.1's band (0.66 % of sigma_d = 0.5 m)
        assert np.max(np.abs(r.e_sigma[-1])) < 0.0066 * 0.5
    ratios = np.array(late[:-1]) / np.array(late[1:])
    assert np.all((ratios > 1.6) & (ratios < 2.5)), ratios


def _sampled_pid_radius(T: float, ctrl: fl.PID) -> float:
    """Spectral radius of the sampled PID error loop, one axis, state (E, I, X).

    Between samples the commanded front-point velocity is held, so
    E_{n+1} = E_n - T (kp E_n + ki I_n + kd D_n) with D_n = (E_n - X_n)/tau;
    I_{n+1} = I_n + T E_n; the filter is discretised exactly,
    X_{n+1} = X_n + (1 - exp(-T/tau)) (E_n - X_n). (The leader's and the follower's
    rotation during the hold, omega T, are neglected.)
    """
    kp, ki, kd, tau = ctrl.kp, ctrl.ki, ctrl.kd, ctrl.tau
    a = 1.0 - np.exp(-T / tau)
    A = np.array([[1 - T * (kp + kd / tau), -T * ki, T * kd / tau],
                  [T, 1.0, 0.0],
                  [a, 0.0, 1.0 - a]])
    return float(np.max(np.abs(np.linalg.eigvals(A))))


@pytest.mark.parametrize("rate, stable", [(100.0, True), (50.0, True), (40.0, True),
                                          (8.0, False)])
def test_sampled_pid(rate, stable, run):
    """The PID keeps the formation at 40-100 Hz, where the sampled error loop has
    spectral radius < 1 and omega_l T <= 0.025 rad; at 8 Hz the radius is 2.7 and the
    formation is lost. At 40 Hz, T/tau = 2.5: a forward-Euler filter (factor
    1 - T/tau = -1.5) would be unstable, the exactly discretised one is not."""
    sc = keep_followers(_sampled("analysis-fixed", rate), ["PID"])
    ctrl = sc.follower("PID").controller
    radius = _sampled_pid_radius(1.0 / rate, ctrl)
    assert (radius < 1.0) == stable and (stable or radius > 2.0)
    try:
        r = run(sc)
        e = np.abs(r.e_sigma[:, 0])
        final, t = e[-1], r.t
    except fl.SimulationDiverged:
        final = np.inf
    band = 0.0066 * sc.follower("PID").sigma_d
    if stable:
        assert final < band
        # still decaying at the end: the last 2 s below the [5 s, 7 s] window
        assert e[t >= 8.0].max() < e[(t >= 5.0) & (t < 7.0)].max()
    else:
        assert final > 0.1  # metres: the formation is lost


@pytest.mark.parametrize("rate, stable", [(250.0, False), (500.0, True), (1000.0, True)])
def test_sampled_ism_layer_stability(rate, stable, run):
    """Held switching term: S_{n+1} = (1 - T k/eps) S_n - T L u_l; stable iff T k/eps < 2."""
    sc = keep_followers(_sampled("analysis-fixed", rate), ["ISM"])
    ctrl = sc.follower("ISM").controller
    assert (ctrl.k / ctrl.epsilon / rate < 2.0) == stable
    r = run(sc)
    s = r.internals("ISM")["S_sigma"][len(r.t) // 2:]
    target = -ctrl.epsilon * 2.0 * -np.cos(sc.follower("ISM").phi_d) / ctrl.k
    if stable:  # S settles at -eps (L u_l)_1 / k, (L u_l)_1 = -v_l cos(phi_d)
        assert np.max(np.abs(s - target)) < 0.1 * ctrl.epsilon
    else:  # the layer mode is amplified each sample: S swings across the layer
        assert np.max(np.abs(s - target)) > ctrl.epsilon


# ------------------------------------------------------------------------- divergence

def _check_diverged(exc: fl.SimulationDiverged, robot: str, reason_word: str):
    msg = str(exc)
    assert "\n" not in msg
    assert exc.robot == robot and f"'{robot}'" in msg
    assert reason_word in msg and reason_word in exc.reason
    assert f"t = {exc.time:.4g} s" in msg
    p = exc.partial
    assert p is not None and len(p.t) >= 0
    if len(p.t):
        assert p.t[-1] <= exc.time + 1e-12
    for arr in (p.poses, p.inputs, p.sigma, p.phi, p.e_sigma, p.e_phi, p.internals_raw,
                p.controller_states):
        assert np.all(np.isfinite(arr))  # nothing non-finite is handed back


def test_follower_on_top_of_its_leader_stops_at_once():
    """Front point on the leader's axle centre: sigma = 0 < sigma_min, F^-1 singular."""
    sc = fl.load_scenario("analysis-fixed").with_follower("BS", pose=[-0.1, 0.0, 0.0])
    with pytest.raises(fl.SimulationDiverged) as info:
        fl.simulate(sc)
    _check_diverged(info.value, "BS", "sigma_min")
    assert info.value.time == 0.0


def test_huge_gains_diverge_with_a_message():
    sc = fl.load_scenario("analysis-fixed").with_follower(
        "ISM", controller=fl.IntegralSlidingMode(k=1e5))
    with pytest.raises(fl.SimulationDiverged) as info:
        fl.simulate(sc)
    _check_diverged(info.value, "ISM", "diverged")
    assert info.value.time < 0.01


def test_printed_pid_chain_leaves_the_box():
    """Positive feedback grows without bound until a robot leaves |x|, |y| <= 1e6 m."""
    sc = fl.load_scenario("line-pid").replace(duration=30.0)
    for f in sc.followers:
        sc = sc.with_follower(f.name, controller=fl.PID(variant="printed"))
    with pytest.raises(fl.SimulationDiverged) as info:
        fl.simulate(sc)
    exc = info.value
    _check_diverged(exc, exc.robot, "diverged")
    assert exc.robot in ("F1", "F2", "F3", "F4")
    assert 1.0 < exc.time < 30.0
    # the partial run shows the growth: the last recorded error is far above the first
    j = exc.partial.index(exc.robot) - 1
    assert np.max(np.abs(exc.partial.e_sigma[-100:, j])) > 1e3 * abs(exc.partial.e_sigma[0, j])


def test_sigma_min_is_respected():
    """A follower that must pass through its leader's axle stops when sigma < sigma_min."""
    sc = fl.scenario_from_dict({
        "name": "collide", "duration": 5.0, "dt": 0.001, "c": 0.1, "sigma_min": 0.05,
        "leader": {"pose": [0.0, 0.0, 0.0], "motion": {"kind": "constant", "v": 0.0,
                                                       "omega": 0.0}},
        "followers": [{"name": "F", "leader": "leader", "pose": [-2.0, 0.0, 0.0],
                       "sigma_d": 1.0, "phi_d": 0.0,  # slot ahead of the leader
                       "controller": {"kind": "pid", "kp": 2.0, "ki": 0.0, "kd": 0.0}}]})
    with pytest.raises(fl.SimulationDiverged) as info:
        fl.simulate(sc)
    _check_diverged(info.value, "F", "sigma_min")
    assert np.min(info.value.partial.sigma) >= 0.05
