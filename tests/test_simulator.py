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
from hypothesis import given, settings
from hypothesis import strategies as st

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
        leader = r[follower].leader
        assert leader == f.leader
        c = f.c or sc.c
        # sigma, phi recomputed from the recorded poses (headings wrapped there, not in
        # the kernel: rounding of cos/sin of angles ~10 rad apart, ~1e-15 relative)
        s, p = geo.separation_bearing(r[leader].pose, r[follower].pose, c)
        assert np.allclose(r.sigma[:, j], s, rtol=0, atol=1e-12)
        assert np.allclose(geo.wrap_angle(r.phi[:, j] - p), 0.0, rtol=0, atol=1e-12)
        assert np.array_equal(r.e_sigma[:, j], f.sigma_d - r.sigma[:, j])
        assert np.array_equal(r.e_phi[:, j], geo.wrap_angle(f.phi_d - r.phi[:, j]))
        assert np.array_equal(r[follower].errors()["separation"], r.e_sigma[:, j])
        assert np.allclose(r[follower].front_point, kin.front_point(
            r[follower].pose, c), rtol=0, atol=1e-14)
        assert np.allclose(r[follower].desired_point, geo.desired_point(
            r[leader].pose, f.sigma_d, f.phi_d), rtol=0, atol=1e-14)
        # the desired point and the front point agree at the end (every run converges)
        assert np.hypot(*(r[follower].desired_point[-1] - r[follower].front_point[-1])) \
            < 0.0066 * f.sigma_d
        assert set(r[follower].internals) == set(f.controller.internal_names)
        assert set(r[follower].controller_state) == set(f.controller.state_names)


def test_result_lookups_reject_unknown_names(builtin):
    r = builtin("analysis-fixed")
    with pytest.raises(ValueError, match="no robot named 'nobody'"):
        r["nobody"]
    with pytest.raises(ValueError, match="root leader"):
        _ = r["leader"].internals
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
    assert r["ISM"].leader == "BS" and r["PID"].leader == "BS"
    assert r["BS"].leader == "leader"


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
def test_batch_equals_individual_runs():
    """The equality rule of the speed issue: 1e-9 relative, 1e-9 absolute near zero (the
    lockstep kernel's polynomial trigonometry differs from the C library's in the last
    bits); threads or not, the same bits."""
    scs = _gain_sets(5)
    batch = fl.simulate_batch(scs)
    assert batch.ok.all() and all(m == "" for m in batch.messages)
    assert batch.poses.shape[0] == 5
    for b, sc in enumerate(scs):
        one = fl.simulate(sc)
        got = batch.result(b)
        for name in ("t", "poses", "inputs", "sigma", "phi", "e_sigma", "e_phi",
                     "internals_raw", "controller_states"):
            np.testing.assert_allclose(getattr(got, name), getattr(one, name), rtol=1e-9,
                                       atol=1e-9, err_msg=name)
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
    part = batch.result(1)
    assert len(part.t) == batch.n_valid[1] < len(batch.t)
    assert np.all(np.isfinite(part.poses)) and np.all(np.isfinite(part.inputs))
    # the other members are untouched by the failure
    np.testing.assert_allclose(batch.result(2).poses, fl.simulate(scs[2]).poses, rtol=1e-9,
                               atol=1e-9)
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
        u = r[follower].input
        blocks = u[: (len(u) // per) * per].reshape(-1, per, 2)
        assert np.all(blocks == blocks[:, :1, :])  # held within every period
        assert np.mean(np.any(blocks[1:, 0] != blocks[:-1, 0], axis=1)) > 0.9
        states = np.stack(list(r[follower].controller_state.values()), -1)
        sb = states[: (len(u) // per) * per].reshape(-1, per, states.shape[-1])
        assert np.all(sb == sb[:, :1, :])  # controller state updated once per sample
    lu = r["leader"].input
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
    s = r["ISM"].internals["S_sigma"][len(r.t) // 2:]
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


def test_printed_pid_chain_passes_a_divergence_bound():
    """Positive feedback grows without bound until a robot passes a divergence bound (its
    speed passes 1e3 m/s before its position leaves |x|, |y| <= 1e6 m)."""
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
    assert np.max(np.abs(exc.partial.e_sigma[-100:, j])) > 10 * abs(exc.partial.e_sigma[0, j])
    assert "|v| <= 1000 m/s" in str(exc) or "|omega| <= 1e+06 rad/s" in str(exc)
    assert np.all(np.abs(exc.partial.inputs[..., 0]) <= 1e3)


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


# ------------------------------------------------- issue 12: bounds, attribution, limits

def _bad_leads_good(n_good: int, bad_at: int, k1: float, reverse: bool) -> dict:
    """A chain leader -> ... -> BAD -> GOOD...: BAD's gain k1 overflows its input at once."""
    names = [f"G{i}" for i in range(n_good)]
    names.insert(bad_at, "BAD")
    fol = []
    for i, name in enumerate(names):
        ctrl = {"kind": "backstepping", "k1": k1} if name == "BAD" else {"kind": "backstepping"}
        behind = 3.0 if name == "BAD" else 0.0  # BAD starts 3 m behind its slot
        fol.append({"name": name, "leader": "leader" if i == 0 else names[i - 1],
                    "pose": [-(i + 1) * 1.0 - 0.1 - behind, 0.0, 0.0], "sigma_d": 1.0,
                    "phi_d": np.pi, "controller": ctrl})
    return {"name": "bad-good", "duration": 0.1, "dt": 0.001, "c": 0.1,
            "leader": {"pose": [0.0, 0.0, 0.0],
                       "motion": {"kind": "constant", "v": 1.0, "omega": 0.0}},
            "followers": fol[::-1] if reverse else fol}


def test_divergence_names_the_first_robot_that_failed():
    """BAD (k1 = 1e308) leading GOOD: BAD's input overflows, GOOD's follows from it; the
    message must blame BAD (the old check named the last robot it saw, GOOD)."""
    with pytest.raises(fl.SimulationDiverged) as info:
        fl.simulate(_bad_leads_good(1, 0, 1e308, False))
    _check_diverged(info.value, "BAD", "non-finite")
    assert info.value.time == 0.0


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 4).flatmap(lambda n: st.tuples(st.just(n), st.integers(0, n))),
       st.floats(1e306, 1e308), st.booleans())
def test_divergence_blames_the_diverging_robot_wherever_it_sits(where, k1, reverse):
    n_good, bad_at = where
    with pytest.raises(fl.SimulationDiverged) as info:
        fl.simulate(_bad_leads_good(n_good, bad_at, k1, reverse))
    assert info.value.robot == "BAD", str(info.value)


def test_unbounded_is_not_success_printed_pid_30_s():
    """The printed PID over 30 s: the follower ends kilometres away at ~1e7 m/s without a
    bound; now the run stops when it passes 1e3 m/s, naming when, who and why."""
    pd = 0.5 * np.array([0.0, 1.0])
    axle = pd + np.array([0.05, -0.04]) - np.array([0.1, 0.0])
    sc = fl.scenario_from_dict({
        "name": "pid-line", "duration": 30.0, "dt": 0.001, "c": 0.1,
        "leader": {"pose": [0.0, 0.0, 0.0], "motion": {"kind": "constant", "v": 1.0,
                                                       "omega": 0.0}},
        "followers": [{"name": "F", "leader": "leader", "pose": [*axle, 0.0], "sigma_d": 0.5,
                       "phi_d": np.pi / 2, "controller": {"kind": "pid",
                                                          "variant": "printed"}}]})
    with pytest.raises(fl.SimulationDiverged) as info:
        fl.simulate(sc)
    _check_diverged(info.value, "F", "|v| <= 1000 m/s")
    assert 3.0 < info.value.time < 30.0  # the book's 3 s demonstration is left alone
    assert np.all(np.abs(info.value.partial.inputs) <= 1e3)


def test_tiny_model_offset_stops_on_the_turn_rate_bound(recwarn):
    """c_model = 1e-300 divides by ~0: omega ~ 1e301 rad/s. It stops at t = 0 with the
    turn-rate bound, and no numpy RuntimeWarning escapes."""
    sc = fl.load_scenario("analysis-fixed").with_follower("ISM", c_model=1e-300)
    with pytest.raises(fl.SimulationDiverged) as info:
        fl.simulate(sc)
    _check_diverged(info.value, "ISM", "|omega| <= 1e+06 rad/s")
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_builtins_stay_well_inside_the_divergence_bounds(builtin):
    from formation_lib import _kernel as K

    for name in fl.builtin_scenarios():
        r = builtin(name)
        assert np.max(np.abs(r.inputs[..., 0])) < K.SPEED_BOUND / 4, name
        assert np.max(np.abs(r.inputs[..., 1])) < K.TURN_RATE_BOUND / 100, name


@pytest.mark.parametrize("bad", [1.5, -1, 0, 10 ** 30, True, "2", 10001])
def test_record_every_is_checked_at_the_entry_point(bad):
    sc = fl.load_scenario("analysis-fixed")
    for call in (lambda: fl.simulate(sc, record_every=bad),
                 lambda: fl.simulate_batch([sc], record_every=bad)):
        with pytest.raises(fl.ScenarioError, match="record_every") as info:
            call()
        assert "\n" not in str(info.value)


def test_record_every_up_to_the_step_count_is_fine():
    sc = fl.load_scenario("analysis-fixed").replace(duration=0.01)
    r = fl.simulate(sc, record_every=10)
    assert len(r.t) == 2 and r.t[-1] == pytest.approx(0.01)


@pytest.mark.parametrize("field, value", [("dt", 0.0), ("dt", float("nan")), ("c", -0.1),
                                          ("duration", float("inf")), ("record_every", 0),
                                          ("sigma_min", -1.0)])
def test_scenarios_built_by_hand_are_validated(field, value):
    """dataclasses.replace skips scenario_from_dict; simulate validates again."""
    import dataclasses

    sc = dataclasses.replace(fl.load_scenario("analysis-fixed"), **{field: value})
    with pytest.raises(fl.ScenarioError, match=field):
        fl.simulate(sc)


def test_loaded_scenarios_are_validated_once(monkeypatch):
    """What scenario_from_dict built carries its mark (a batch of 1,000 gain sets skips
    1,000 second rounds); a copy by dataclasses.replace does not, in a batch too."""
    import dataclasses

    from formation_lib import scenario as scenario_module

    sc = fl.load_scenario("analysis-fixed").replace(duration=0.01)
    bad = dataclasses.replace(sc, dt=-1.0)
    rounds = []
    original = scenario_module.scenario_from_dict

    def counted(*args, **kwargs):
        rounds.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(scenario_module, "scenario_from_dict", counted)
    assert fl.load_scenario(sc) is sc and rounds == []
    fl.simulate_batch([sc, sc], record_every=5)
    assert rounds == []
    with pytest.raises(fl.ScenarioError, match="dt"):
        fl.simulate_batch([sc, bad], record_every=5)
    assert rounds == [1]


def test_outputs_that_cannot_fit_are_refused_up_front():
    """5e7 steps of 5 robots need ~38 GB of outputs: refused before allocating, naming
    duration, dt, record_every, the robot count, the estimate and the limit."""
    from formation_lib.simulator import MAX_OUTPUT_BYTES, output_bytes

    sc = fl.load_scenario("line-ism").replace(duration=5.0e4)
    assert sc.n_steps == 50_000_000
    with pytest.raises(fl.ScenarioError) as info:
        fl.simulate(sc)
    msg = str(info.value)
    need = output_bytes(1, 5, sc.n_steps, 1)
    assert need == (sc.n_steps + 1) * (1 + 19 * 5) * 8
    for word in ("duration 50000 s", "dt 0.001 s", "record_every 1", "5 robots",
                 f"{need / 2 ** 20:.4g} MiB", f"{MAX_OUTPUT_BYTES / 2 ** 20:.4g} MiB",
                 "memory_limit"):
        assert word in msg, (word, msg)
    # recording every 1000th step fits; the limit is an argument
    assert output_bytes(1, 5, sc.n_steps, 1000) < MAX_OUTPUT_BYTES
    small = fl.load_scenario("analysis-fixed")
    with pytest.raises(fl.ScenarioError, match="memory_limit"):
        fl.simulate(small, memory_limit=1000)
    assert len(fl.simulate(small, memory_limit=10 ** 8).t) == 10001


def test_ten_thousand_followers_for_2_s_are_refused_not_killed():
    fol = [{"name": f"F{i}", "leader": "leader", "pose": [-1.0, 0.01 * i, 0.0],
            "sigma_d": 1.0, "phi_d": np.pi, "controller": {"kind": "backstepping"}}
           for i in range(10_000)]
    sc = fl.scenario_from_dict({"name": "star", "duration": 2.0, "dt": 0.001, "c": 0.1,
                                "leader": {"pose": [0.0, 0.0, 0.0], "motion": {
                                    "kind": "constant", "v": 1.0, "omega": 0.0}},
                                "followers": fol})
    with pytest.raises(fl.ScenarioError, match="10001 robots"):
        fl.simulate(sc)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 40), st.floats(-2, 2), st.floats(-2, 2)),
                min_size=1, max_size=120), st.booleans())
def test_piecewise_lookup_matches_searchsorted(rows, on_grid):
    """The kernel's binary search picks the segment numpy's searchsorted picks at the
    midpoint of every step (switches on or off the step grid)."""
    dt = 0.01
    t0, segs = 0.0, [[0.0, 1.0, 0.0]]
    for gap, v, w in rows:
        t0 += gap * dt * (1.0 if on_grid else 1.37)
        segs.append([round(t0, 9), v, w])
    duration = round(t0 + 5 * dt, 2)
    sc = fl.scenario_from_dict({"name": "pw", "duration": duration, "dt": dt, "c": 0.1,
                                "leader": {"pose": [0.0, 0.0, 0.0], "motion": {
                                    "kind": "piecewise", "segments": segs}},
                                "followers": []})
    r = fl.simulate(sc)
    v, w = sc.leader.motion.input(r.t + 0.5 * dt)
    np.testing.assert_array_equal(r.inputs[:, 0, 0], v)
    np.testing.assert_array_equal(r.inputs[:, 0, 1], w)


def test_solve_ivp_reference_is_bounded_on_a_diverging_case():
    sc = fl.load_scenario("analysis-fixed").with_follower("ISM", c_model=1e-300)
    with pytest.raises(fl.SimulationDiverged, match="ISM.*turn rate"):
        fl.solve_ivp_reference(sc)
    # a loop whose step shrinks without end runs out of its evaluation budget
    with pytest.raises(fl.SimulationDiverged, match="max_evaluations"):
        fl.solve_ivp_reference(keep_followers("analysis-fixed", ["BS"]), max_evaluations=50)
    with pytest.raises(fl.ParameterError, match="^max_evaluations must"):
        fl.solve_ivp_reference("analysis-fixed", max_evaluations=0)


def test_csv_quotes_names_and_keeps_nine_fields():
    """Names may hold quotes or spaces (never commas or control characters): the csv
    module quotes them, every row has 9 fields and the names read back."""
    import csv
    import io

    data = fl.load_scenario("analysis-fixed").replace(duration=0.01).to_dict()
    data["followers"][0]["name"] = 'F "one"'
    data["followers"][1]["name"] = "two words"
    r = fl.simulate(fl.scenario_from_dict(data))
    buf = io.StringIO()
    r.write_csv(buf)
    rows = list(csv.reader(io.StringIO(buf.getvalue())))
    assert {len(row) for row in rows} == {9}
    assert [row[1] for row in rows[1:5]] == list(r.robots)
