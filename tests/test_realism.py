"""The realism features of the kernel: limits, disturbances, mismatch, sampling, noise, safety.

Every expected value here comes from an analysis of the closed loop, not from a run:

* saturation then disturbance: ``u = sat(u_cmd) + d(t)``, so ``|u - d(t)| <= limit``;
* wheel limits scale both wheels by one factor: the applied input is a
  positive multiple (<= 1) of the command, so the curvature ``omega / v`` is kept;
* corrected PID under a constant input disturbance ``d = (d_v, d_w)``: the
  front-point velocity gains ``M(theta) d``, so in the leader frame
  ``E_dot = -(kp E + ki I + kd D) + R(theta_l)^T M(theta_f) d``; on a line in
  steady state (``theta_f = theta_l = 0``) ``M d = (d_v, c d_w)``: with ``ki = 0``
  the error settles at ``E = (d_v, c d_w) / kp``; with ``ki > 0`` at ``E = 0``
  and ``ki I = (d_v, c d_w)``;
* backstepping on a line with a constant ``omega`` bias ``d``: the steady state
  needs ``theta_f = theta_l`` and ``omega_cmd = -d``; ``theta_d`` stops only if
  ``y_fe = 0``; ``v = k1 x_fe + v_l`` must equal ``v_l - d_v`` so ``x_fe = -d_v / k1``;
  then ``omega_cmd = k3 theta_fe / c = -d`` gives ``theta_fe = -c d / k3``;
* model mismatch: a controller that believes the front point is ``c_model``
  ahead controls *that* point exactly (its kinematics are the front-point
  kinematics with ``c_model``), so the axle trajectory is the one of a robot with
  ``c = c_model``, and the true front point sits ``(c - c_model)`` further along
  the heading: on a line, a steady offset of ``|c - c_model|`` along the heading;
* sampled data: the input applied during ``[k T, (k + 1) T)`` is the command
  computed at ``(k - n_delay) T``; before the first command arrives it is 0;
* ISM under sampling: inside the boundary layer ``S_dot = -(k / eps) S - L u_l``;
  held for one period ``T`` the layer's map is ``S+ = (1 - a) S + const`` with
  ``a = T k / eps``: stable iff ``a < 2``; with one period of delay
  ``S_{n+1} = S_n - a S_{n-1} + const``, roots of ``z^2 - z + a``: stable iff ``a < 1``;
* control barrier function: ``h = |p_i - p_j|^2 - d^2`` and
  ``dh/dt >= -alpha h`` keep ``h >= 0`` (each filtered follower takes half of a
  shared constraint, so the two halves add up); for an obstacle
  ``h = |p - o|^2 - (r + d/2)^2``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import formation_lib as fl
from formation_lib import _laws as law
from formation_lib.metrics import chattering
from formation_lib.realism import Noise

PI = math.pi


def line_scenario(controller, *, phi_d=PI / 2, sigma_d=0.5, pose=(-0.3, 0.6, 0.0),
                  duration=10.0, dt=0.001, c=0.1, v=1.0, omega=0.0, follower=None,
                  **top):
    """Leader straight ahead (or on a circle), one follower ``F``."""
    f = {"name": "F", "leader": "leader", "pose": list(pose), "sigma_d": sigma_d,
         "phi_d": phi_d, "controller": controller.spec()}
    f.update(follower or {})
    d = {"name": "realism-test", "duration": duration, "dt": dt, "c": c,
         "leader": {"pose": [0.0, 0.0, 0.0],
                    "motion": {"kind": "constant", "v": v, "omega": omega}},
         "followers": [f]}
    d.update(top)
    return fl.scenario_from_dict(d)


def in_formation_pose(sigma_d, phi_d, c=0.1):
    """Follower pose exactly in its slot behind a leader at the origin heading +x."""
    return (sigma_d * math.cos(phi_d) - c, sigma_d * math.sin(phi_d), 0.0)


def leader_frame_error(r, name="F"):
    """E = R(theta_l)^T (P_f - P_d) from the recorded poses (true c)."""
    lp = r[r[name].leader].pose
    d = r[name].front_point - r[name].desired_point
    ct, st = np.cos(lp[:, 2]), np.sin(lp[:, 2])
    return np.stack([ct * d[:, 0] + st * d[:, 1], -st * d[:, 0] + ct * d[:, 1]], axis=1)


ISM = fl.IntegralSlidingMode(lam=1.0, k=7.0, epsilon=0.01)
PID = fl.PID(kp=2.0, ki=4.0, kd=0.2)
BS = fl.Backstepping(k1=10.0, k2=2.0, k3=1.0)


# --------------------------------------------------------------------------- limits

@pytest.mark.parametrize("ctrl", [ISM, PID, BS], ids=["ISM", "PID", "BS"])
def test_saturation_then_disturbance_bounds_the_inputs(ctrl):
    dist = {"v_bias": 0.05, "v_amplitude": 0.04, "omega_bias": -0.1, "omega_amplitude": 0.2,
            "frequency": 1.5}
    sc = fl.load_scenario("analysis-fixed")
    sc = sc.replace(duration=4.0, limits={"v_max": 1.2, "omega_max": 2.0}, disturbance=dist)
    sc = fl.scenario_from_dict({**sc.to_dict(), "followers": [
        f for f in sc.to_dict()["followers"] if f["controller"]["kind"] == ctrl.spec_kind]})
    r = fl.simulate(sc)
    u = r.inputs[:, 1]
    phase = 2 * PI * dist["frequency"] * r.t
    cmd_v = u[:, 0] - (dist["v_bias"] + dist["v_amplitude"] * np.sin(phase))
    cmd_w = u[:, 1] - (dist["omega_bias"] + dist["omega_amplitude"] * np.sin(phase))
    tol = 1e-12
    assert np.all(np.abs(cmd_v) <= 1.2 + tol)
    assert np.all(np.abs(cmd_w) <= 2.0 + tol)
    # the limits are reached (the test is not vacuous): thesis gains ask for more
    assert np.max(np.abs(cmd_v)) == pytest.approx(1.2, abs=1e-12) or \
        np.max(np.abs(cmd_w)) == pytest.approx(2.0, abs=1e-12)
    assert np.all(np.abs(u[:, 0]) <= 1.2 + 0.05 + 0.04 + tol)


def test_saturate_inputs_law_keeps_curvature_and_wheel_bound():
    rng = np.random.default_rng(3)
    v = rng.uniform(-5, 5, 2000)
    w = rng.uniform(-40, 40, 2000)
    r_w, track, w_max = 0.03, 0.16, 60.0
    vs, ws = np.vectorize(law.saturate_inputs.py_func)(v, w, np.inf, np.inf, r_w, track, w_max)
    right = (vs + track / 2 * ws) / r_w
    left = (vs - track / 2 * ws) / r_w
    peak = np.maximum(np.abs(right), np.abs(left))
    assert np.all(peak <= w_max * (1 + 1e-12))
    scale = np.minimum(1.0, w_max / np.maximum(np.abs(v + track / 2 * w),
                                               np.abs(v - track / 2 * w)) * r_w)
    np.testing.assert_allclose(vs, scale * v, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ws, scale * w, rtol=1e-12, atol=1e-15)
    limited = scale < 1
    assert limited.sum() > 100
    np.testing.assert_allclose(peak[limited], w_max, rtol=1e-12)
    # curvature omega / v unchanged: v_s w - w_s v = 0
    np.testing.assert_allclose(vs * w - ws * v, 0.0, atol=1e-9)


@pytest.mark.parametrize("ctrl", [ISM, PID, BS], ids=["ISM", "PID", "BS"])
def test_wheel_limits_in_the_loop_scale_the_command(ctrl):
    lim = {"wheel_radius": 0.03, "track": 0.16, "wheel_speed_max": 40.0}
    sc = line_scenario(ctrl, duration=2.0, limits=lim)
    r = fl.simulate(sc)
    c = 0.1
    lead, fol = r["leader"].pose, r["F"].pose
    states = r.controller_states[:, 0, :ctrl.n_states]
    scaled = 0
    for k in range(0, len(r.t), 25):
        out = ctrl.control(lead[k], fol[k], r.inputs[k, 0], 0.5, PI / 2, c, state=states[k])
        v_nom, w_nom = out.u
        v, w = r.inputs[k, 1]
        peak = max(abs(v_nom + 0.08 * w_nom), abs(v_nom - 0.08 * w_nom)) / 0.03
        s = min(1.0, 40.0 / peak)
        assert v == pytest.approx(s * v_nom, rel=1e-9, abs=1e-12)
        assert w == pytest.approx(s * w_nom, rel=1e-9, abs=1e-12)
        scaled += s < 1
        assert max(abs(v + 0.08 * w), abs(v - 0.08 * w)) / 0.03 <= 40.0 * (1 + 1e-12)
    assert scaled >= 1


# --------------------------------------------------------------------- disturbances

@pytest.mark.parametrize("d_v, d_w", [(0.2, 0.0), (0.0, 0.5), (-0.1, 0.8)])
def test_pd_steady_offset_under_constant_disturbance(d_v, d_w):
    kp = 2.0
    ctrl = fl.PID(kp=kp, ki=0.0, kd=0.0)
    sc = line_scenario(ctrl, pose=in_formation_pose(0.5, PI / 2), duration=15.0,
                       disturbance={"v_bias": d_v, "omega_bias": d_w})
    r = fl.simulate(sc)
    E = leader_frame_error(r)
    np.testing.assert_allclose(E[-1], [d_v / kp, 0.1 * d_w / kp], atol=1e-6)
    # the controller's own E (same c) agrees
    internals = r["F"].internals
    np.testing.assert_allclose([internals["E_tau"][-1], internals["E_v"][-1]], E[-1], atol=1e-9)


def test_pid_integral_rejects_constant_disturbance():
    ctrl = fl.PID(kp=2.0, ki=1.0, kd=0.1)
    d_v, d_w = 0.15, 0.6
    sc = line_scenario(ctrl, pose=in_formation_pose(0.5, PI / 2), duration=30.0,
                       disturbance={"v_bias": d_v, "omega_bias": d_w})
    r = fl.simulate(sc)
    E = leader_frame_error(r)
    np.testing.assert_allclose(E[-1], 0.0, atol=1e-6)
    st = r["F"].controller_state
    np.testing.assert_allclose([st["integral_tau"][-1], st["integral_v"][-1]],
                               [d_v / 1.0, 0.1 * d_w / 1.0], atol=1e-5)


def test_backstepping_rejects_omega_bias_with_a_heading_offset():
    k1, k2, k3, c = 10.0, 2.0, 1.0, 0.1
    d_v, d_w = 0.1, 0.5
    ctrl = fl.Backstepping(k1=k1, k2=k2, k3=k3)
    sc = line_scenario(ctrl, pose=in_formation_pose(0.5, PI / 2), duration=20.0,
                       disturbance={"v_bias": d_v, "omega_bias": d_w})
    r = fl.simulate(sc)
    inn = r["F"].internals
    assert inn["x_fe"][-1] == pytest.approx(-d_v / k1, abs=1e-6)
    assert inn["y_fe"][-1] == pytest.approx(0.0, abs=1e-6)
    assert inn["theta_fe"][-1] == pytest.approx(-c * d_w / k3, abs=1e-6)
    assert r["F"].pose[-1, 2] == pytest.approx(0.0, abs=1e-6)


def test_sinusoidal_disturbance_is_applied_as_documented():
    dist = {"v_amplitude": 0.3, "omega_amplitude": 0.7, "frequency": 2.0}
    sc = line_scenario(BS, duration=1.0, disturbance=dist)
    base = fl.simulate(line_scenario(BS, duration=1.0))
    r = fl.simulate(sc)
    # at t = 0 both runs see the same state, so the inputs differ by d(0) = 0
    np.testing.assert_allclose(r.inputs[0], base.inputs[0], atol=1e-15)
    # the follower's applied input minus its command (from the law at the recorded state)
    k = 120
    out = BS.control(r["leader"].pose[k], r["F"].pose[k], r.inputs[k, 0], 0.5, PI / 2, 0.1,
                     state=r.controller_states[k, 0, :1])
    phase = 2 * PI * 2.0 * r.t[k]
    np.testing.assert_allclose(r.inputs[k, 1] - out.u,
                               [0.3 * math.sin(phase), 0.7 * math.sin(phase)], atol=1e-12)


# ------------------------------------------------------------------------ mismatch

@pytest.mark.parametrize("ctrl", [ISM, PID, BS], ids=["ISM", "PID", "BS"])
@pytest.mark.parametrize("c_model", [0.06, 0.15])
def test_c_model_mismatch_offsets_the_front_point_along_the_heading(ctrl, c_model):
    c = 0.1
    sc = line_scenario(ctrl, duration=20.0, follower={"c_model": c_model})
    r = fl.simulate(sc)
    # the axle moves exactly as a robot whose c is c_model
    twin = fl.simulate(line_scenario(ctrl, duration=20.0, follower={"c": c_model}))
    np.testing.assert_allclose(r.poses, twin.poses, rtol=0, atol=1e-12)
    # steady state: the true front point is (c - c_model) along the heading from the slot
    th = r["F"].pose[-1, 2]
    offset = r["F"].front_point[-1] - r["F"].desired_point[-1]
    np.testing.assert_allclose(offset, (c - c_model) * np.array([math.cos(th), math.sin(th)]),
                               atol=1e-6)
    assert np.linalg.norm(offset) == pytest.approx(abs(c - c_model), abs=1e-6)
    # the reported errors use the true c: sigma^2 = sigma_d^2 + (c - c_model)^2 for phi_d = pi/2
    sigma = r.sigma[-1, 0]
    assert sigma == pytest.approx(math.hypot(0.5, c - c_model), abs=1e-6)


# ------------------------------------------------------------------- sampled data

@pytest.mark.parametrize("n_delay", [0, 3])
def test_sampled_data_zero_order_hold_and_delay(n_delay):
    rate, dt = 50.0, 0.001
    per = int(round(1 / (rate * dt)))
    sc = line_scenario(BS, duration=0.3, sampling={"rate": rate, "delay": n_delay / rate})
    r = fl.simulate(sc)
    u = r.inputs[:, 1]
    first = n_delay * per
    # nothing before the first command arrives: zero input, the robot stays put
    assert np.all(u[:first] == 0.0)
    np.testing.assert_array_equal(r["F"].pose[:first + 1], np.tile(sc.follower("F").pose,
                                                                    (first + 1, 1)))
    # then the command computed at t = 0 from the initial poses, held for one period
    cmd0 = BS.control(sc.leader.pose, sc.follower("F").pose, (1.0, 0.0), 0.5, PI / 2, 0.1).u
    np.testing.assert_allclose(u[first:first + per], np.tile(cmd0, (per, 1)), rtol=1e-13)
    # zero-order hold: constant over every period
    for k0 in range(first, len(r.t) - per, per):
        assert np.all(u[k0:k0 + per] == u[k0])


def test_ism_sampling_stability_limit():
    """ISM boundary layer held for T: stable iff T k / eps < 2 (< 1 with one period of delay)."""
    sc = fl.load_scenario("analysis-fixed")
    sc = fl.scenario_from_dict({**sc.to_dict(), "followers": [sc.to_dict()["followers"][0]]})
    k, eps = 7.0, 0.01

    def late_tv(rate, delay_periods=0):
        s = sc.replace(sampling={"rate": rate, "delay": delay_periods / rate})
        r = fl.simulate(s)
        return chattering(r.t, r.inputs[:, 1, 1], t_start=6.0)["total_variation"]

    # a = T k / eps: 1.4 (stable), 2.1 (unstable); with one period of delay 0.7 and 1.4
    assert 1 / 500 * k / eps == pytest.approx(1.4)
    assert late_tv(500.0) < 1.0
    assert late_tv(1000 / 3) > 1000.0
    assert late_tv(1000.0, 1) < 1.0
    assert late_tv(500.0, 1) > 1000.0


# -------------------------------------------------------------------------- noise

def _noisy(seed, std=0.01, rate=50.0):
    return line_scenario(BS, duration=2.0, sampling={"rate": rate},
                         noise={"position_std": std, "heading_std": std, "seed": seed})


def test_noise_reproducible_by_seed_and_different_across_seeds():
    a = fl.simulate(_noisy(1))
    b = fl.simulate(_noisy(1))
    c = fl.simulate(_noisy(2))
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.inputs, b.inputs)
    assert np.max(np.abs(a.inputs[:, 1] - c.inputs[:, 1])) > 1e-3
    clean = fl.simulate(line_scenario(BS, duration=2.0, sampling={"rate": 50.0}))
    zero = fl.simulate(_noisy(5, std=0.0))
    np.testing.assert_array_equal(zero.poses, clean.poses)


def test_noise_enters_the_measurement_not_the_robot():
    sc = _noisy(7)
    r = fl.simulate(sc)
    rate, dt = 50.0, 0.001
    per = int(round(1 / (rate * dt)))
    n_samples = int(sc.duration * rate) + 2
    noise = Noise(0.01, 0.01, 7).draw(n_samples, 2)
    for k in (0, 1, 5, 40):
        step = k * per
        lead = r["leader"].pose[step] + noise[k, 0]
        fol = r["F"].pose[step] + noise[k, 1]
        state = (np.array([sc.follower("F").pose[2]]) if k == 0
                 else r.controller_states[step - 1, 0, :1])
        cmd = BS.control(lead, fol, (1.0, 0.0), 0.5, PI / 2, 0.1, state=state).u
        np.testing.assert_allclose(r.inputs[step, 1], cmd, rtol=1e-10, atol=1e-12)


def test_noise_draw_statistics():
    draw = Noise(position_std=0.02, heading_std=0.005, seed=11).draw(50_000, 2)
    # sample std of n normal draws: relative standard error 1/sqrt(2n) = 0.3 %; allow 5 sigma
    rel = 5 / math.sqrt(2 * 100_000)
    assert np.std(draw[:, :, :2]) == pytest.approx(0.02, rel=rel)
    assert np.std(draw[:, :, 2]) == pytest.approx(0.005, rel=5 / math.sqrt(2 * 100_000 / 2))
    assert abs(np.mean(draw[:, :, 0])) < 5 * 0.02 / math.sqrt(100_000)


def test_noise_needs_sampling():
    with pytest.raises(fl.ScenarioError, match="sampling"):
        line_scenario(BS, noise={"position_std": 0.01, "seed": 1})


# ------------------------------------------------------------------------- safety

CROSSING = (1.6, 1.2, 0.8, 0.4)   # lateral starts in reverse order of the slots


def crossing_line(name, safety=None, obstacles=None):
    """The thesis' five-robot line (4.2) with the followers starting in reverse order.

    F1's slot is the innermost (0.5 m left of the leader) but it starts outermost,
    so its transient crosses the paths of F2-F4, which also have to swap places.
    """
    d = fl.load_scenario(name).to_dict()
    for f, y in zip(d["followers"], CROSSING):
        f["pose"] = [-1.0, y, 0.0]
    if safety:
        d["safety"] = safety
    if obstacles:
        d["obstacles"] = obstacles
    return fl.scenario_from_dict(d)


@pytest.mark.parametrize("name", ["line-pid", "line-bs"])
def test_safety_filter_prevents_a_collision(name):
    d_safe = 0.3
    unfiltered = fl.simulate(crossing_line(name))
    assert unfiltered.min_distance.min() < 0.5 * d_safe       # they do collide
    r = fl.simulate(crossing_line(name, {"d_safe": d_safe, "alpha": 5.0}))
    assert r.min_distance.min() >= d_safe - 1e-3
    assert r.filter_active.any()
    # min_distance is the front-point distance to the nearest other robot
    fp = np.stack([r[n].front_point for n in r.robots], axis=1)
    gaps = np.linalg.norm(fp[:, :, None] - fp[:, None, :], axis=-1)
    gaps[:, np.arange(len(r.robots)), np.arange(len(r.robots))] = np.inf
    np.testing.assert_allclose(r.min_distance, gaps.min(axis=2)[:, 1:], atol=1e-12)


def test_safety_filter_is_inactive_far_from_everything():
    """No constraint can bind if alpha h / 2 >= 2 |d| (|u_i| + |u_j|) for every pair.

    (Every constraint reads 2 d.u_i >= b with b <= -alpha h / 2 + 2 |d| |u_j|, and
    2 d.u_i >= -2 |d| |u_i|.) Evaluated on the unfiltered run: if it holds there,
    the filtered run is the same run.
    """
    sc = fl.load_scenario("line-bs")
    d_safe = 0.1
    plain = fl.simulate(sc)
    fp = np.stack([plain[n].front_point for n in plain.robots], axis=1)
    th = plain.poses[:, :, 2]
    v, w = plain.inputs[:, :, 0], plain.inputs[:, :, 1]
    speed = np.hypot(v * np.cos(th) - 0.1 * w * np.sin(th), v * np.sin(th) + 0.1 * w * np.cos(th))
    dist = np.linalg.norm(fp[:, :, None] - fp[:, None, :], axis=-1)
    n = len(plain.robots)
    iu = np.triu_indices(n, 1)
    dd = dist[:, iu[0], iu[1]]
    need = 4 * dd * (speed[:, iu[0]] + speed[:, iu[1]]) / (dd ** 2 - d_safe ** 2)
    alpha = 1.5 * float(need.max())
    safe = fl.simulate(sc.replace(safety={"d_safe": d_safe, "alpha": alpha}))
    assert not safe.filter_active.any()
    # equal up to rounding: the kernel maps (v, omega) to the front-point velocity and back
    np.testing.assert_allclose(safe.poses, plain.poses, rtol=0, atol=1e-9)


def test_safety_filter_leaves_a_perfect_moving_formation_alone():
    """Robots moving in parallel do not approach: the pair's barrier is on the relative
    velocity. (The filter once bounded each robot's absolute velocity towards the other,
    2 d.u_i >= -alpha h / 2, and filtered the trailing robot of this line: 2 d.u = -0.6 <
    -alpha h / 2 = -0.43.)"""
    ctrl = BS
    slots = [(0.5, PI / 2), (0.5, PI / 2)]
    followers = []
    x, y = 0.0, 0.0
    for n, (sd, pd) in enumerate(slots, start=1):
        fx, fy = x + sd * math.cos(pd), y + sd * math.sin(pd)       # slot of the front point
        followers.append({"name": f"F{n}", "leader": "leader" if n == 1 else f"F{n - 1}",
                          "pose": [fx - 0.1, fy, 0.0], "sigma_d": sd, "phi_d": pd,
                          "controller": ctrl.spec()})
        x, y = fx - 0.1, fy
    d = {"name": "moving-line", "duration": 1.0, "dt": 0.001, "c": 0.1,
         "leader": {"pose": [0.0, 0.0, 0.0], "motion": {"kind": "constant", "v": 3.0,
                                                      "omega": 0.0}},
         "followers": followers, "safety": {"d_safe": 0.3, "alpha": 5.0}}
    r = fl.simulate(fl.scenario_from_dict(d))
    assert r.min_distance.min() > 0.5
    assert not r.filter_active.any()


def test_obstacle_clearance():
    d_safe, radius = 0.3, 0.2
    center = (3.0, 0.45)        # on the follower's path, slightly off its line (no deadlock)
    obs = [{"center": list(center), "radius": radius}]
    ctrl = BS
    pose = in_formation_pose(0.5, PI / 2)
    plain = fl.simulate(line_scenario(ctrl, pose=pose, duration=8.0, obstacles=obs))
    gap0 = np.linalg.norm(plain["F"].front_point - center, axis=1)
    assert gap0.min() < radius                                   # goes through it
    r = fl.simulate(line_scenario(ctrl, pose=pose, duration=8.0, obstacles=obs,
                                  safety={"d_safe": d_safe, "alpha": 5.0}))
    gap = np.linalg.norm(r["F"].front_point - center, axis=1)
    assert gap.min() >= radius + d_safe / 2 - 1e-3
    # and it gets back into formation after the obstacle
    assert np.linalg.norm(r["F"].front_point[-1] - r["F"].desired_point[-1]) < 1e-3


def test_filter_active_is_recorded_in_sampled_mode():
    # the filter runs at the samples; the flag must be held with the input
    rate = 100.0
    sc = crossing_line("line-bs", {"d_safe": 0.3, "alpha": 5.0})
    r = fl.simulate(sc.replace(sampling={"rate": rate}))
    assert r.filter_active.any()
    per = int(round(1 / (rate * sc.dt)))
    flags = r.filter_active[: (len(r.t) - 1) // per * per]
    blocks = flags.reshape(-1, per, flags.shape[1])
    assert np.all(blocks == blocks[:, :1])          # constant over every control period


def test_batch_run_keeps_filter_active():
    sc = crossing_line("line-bs", {"d_safe": 0.3, "alpha": 5.0})
    single = fl.simulate(sc)
    b = fl.simulate_batch([sc, sc])
    assert b.result(0).filter_active is not None
    np.testing.assert_array_equal(b.result(1).filter_active, single.filter_active)
    np.testing.assert_array_equal(b.filter_active[0], single.filter_active)
