"""The lockstep batch kernel (formation_lib._batch_kernel) gives the single runs' results.

Every batch below is compared member by member with :func:`formation_lib.simulate` of
the same scenario (the per-member kernel of _kernel.py) under the equality rule of the
speed issue: every recorded signal within 1e-9 relative, 1e-9 absolute near zero. The
lockstep kernel computes the same law functions in the same order with polynomial
trigonometry and fused multiply-adds, so its members differ from the single runs in
the last bits (amplified by the dynamics); RK4's own error at dt = 1 ms is far larger
than 1e-9. A repeated batch gives the same bits. Each test also checks which path ran,
so a silent fallback cannot pass for the lockstep kernel (or the reverse).
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

import formation_lib as fl
from formation_lib import _batch_kernel as BK
from formation_lib import simulator as S

RTOL = 1e-9
ATOL = 1e-9
FIELDS = ("t", "poses", "inputs", "sigma", "phi", "e_sigma", "e_phi", "internals_raw",
          "controller_states", "min_distance", "filter_active")


@pytest.fixture
def path(monkeypatch):
    """Records which kernel each simulate_batch call used: 'lockstep' or 'per-member'."""
    used = []
    lockstep, per_member = BK.run_lockstep, S._execute

    def spy_lockstep(*args):
        used.append("lockstep")
        return lockstep(*args)

    def spy_execute(*args, **kwargs):
        if len(args[0]) > 1 or kwargs.get("parallel", args[2] if len(args) > 2 else False):
            used.append("per-member")
        return per_member(*args, **kwargs)

    monkeypatch.setattr(BK, "run_lockstep", spy_lockstep)
    monkeypatch.setattr(S, "_execute", spy_execute)
    return used


def assert_same(member: fl.SimulationResult, single: fl.SimulationResult) -> None:
    for name in FIELDS:
        got = np.asarray(getattr(member, name), dtype=float)
        want = np.asarray(getattr(single, name), dtype=float)
        assert got.shape == want.shape, name
        np.testing.assert_allclose(got, want, rtol=RTOL, atol=ATOL, err_msg=name)


def single(scenario, record_every):
    """The single run of ``scenario`` and, if it diverged, the exception."""
    try:
        return fl.simulate(scenario, record_every=record_every), None
    except fl.SimulationDiverged as stop:
        return stop.partial, stop


def check_batch(scenarios, record_every):
    batch = fl.simulate_batch(scenarios, record_every=record_every)
    for b, sc in enumerate(scenarios):
        want, stop = single(sc, record_every)
        assert_same(batch.result(b), want)
        if stop is None:
            assert batch.status[b] == 0 and batch.messages[b] == ""
        else:
            assert batch.status[b] != 0
            assert f"robot {stop.robot!r}" in batch.messages[b]
            assert f"t = {stop.time:.4g} s" in batch.messages[b]
            assert stop.reason in batch.messages[b]
    return batch


def gain_sets(scenario, n, seed):
    """``n`` copies of analysis-fixed with gains drawn like benchmarks/bench_speed.py."""
    rng = np.random.default_rng(seed)
    return [scenario
            .with_follower("ISM", controller=fl.IntegralSlidingMode(
                lam=rng.uniform(0.5, 2.0), k=rng.uniform(4.0, 10.0)))
            .with_follower("PID", controller=fl.PID(
                kp=rng.uniform(1.0, 4.0), ki=rng.uniform(1.0, 6.0), kd=rng.uniform(0.0, 0.4)))
            .with_follower("BS", controller=fl.Backstepping(
                k1=rng.uniform(5.0, 15.0), k2=rng.uniform(1.0, 4.0), k3=rng.uniform(0.5, 2.0)))
            for _ in range(n)]


@pytest.fixture(scope="module")
def fixed():
    return fl.load_scenario("analysis-fixed").replace(duration=2.0)


def test_ism_pid_backstepping_members_equal_single_runs(fixed, path):
    scs = gain_sets(fixed, 5, seed=1)
    # members also differ in geometry and start: not only the gains may vary
    scs[1] = scs[1].with_follower("PID", sigma_d=1.2, pose=[-1.0, 1.2, 0.3])
    scs[2] = scs[2].replace(c=0.15)
    batch = check_batch(scs, record_every=7)
    assert path == ["lockstep"]
    assert batch.ok.all()
    # the members are different runs (the comparison above is not trivially true)
    assert np.max(np.abs(batch.poses[0] - batch.poses[3])) > 1e-3


def test_more_members_than_a_chunk(fixed, path):
    scs = gain_sets(fixed.replace(duration=0.5), BK.CHUNK + 3, seed=2)
    check_batch(scs, record_every=50)
    assert path == ["lockstep"]


def test_tree_of_followers_and_tracking_leader(path):
    """figure-eight-ism: a chain of four behind a leader on a tracking law; the file
    order is reversed so that the topological sort has to reorder, and F2 gets a
    second follower (a branch)."""
    data = fl.load_scenario("figure-eight-ism").replace(duration=2.0).to_dict()
    extra = dict(data["followers"][2], name="F3b", phi_d=2.0, pose=[-1.6, 0.4, 0.0])
    data["followers"] = list(reversed(data["followers"])) + [extra]
    base = fl.scenario_from_dict(data)
    scs = [base.with_follower(f, controller=fl.IntegralSlidingMode(lam=lam, k=k, epsilon=0.01))
           for f, lam, k in (("F1", 1.0, 7.0), ("F2", 1.5, 5.0), ("F3b", 0.7, 9.0))]
    batch = check_batch(scs, record_every=10)
    assert path == ["lockstep"]
    parents = {f.name: f.leader for f in base.followers}
    assert parents["F3b"] == parents["F3"] and len(batch.robots) == 6


@pytest.mark.parametrize("form", ["sign function", "printed gain matrix", "both"])
def test_ism_switching_forms_equal_single_runs(fixed, path, form):
    """The ISM loop's other switching forms (the bits of ``mode``): epsilon = 0 and the
    printed gain matrix, in every member, each member its own gains. The sign function
    chatters, so its runs are short (the rule holds while the chattering stays in step)."""
    eps = 0.0 if form != "printed gain matrix" else 0.05
    matrix = "diagonal" if form == "sign function" else "printed"
    base = fixed.replace(duration=0.3 if eps == 0.0 else 2.0)
    scs = [base.with_follower("ISM", controller=fl.IntegralSlidingMode(
        lam=lam, k=k, epsilon=eps, gain_matrix=matrix)) for lam, k in ((1.0, 7.0), (1.6, 4.5))]
    batch = check_batch(scs, record_every=3)
    assert path == ["lockstep"]
    assert batch.ok.all()
    assert np.max(np.abs(batch.inputs[0] - batch.inputs[1])) > 1e-3


def test_member_measurements_equal_the_single_runs():
    """The ISM loop's separation, errors and gamma (its cosine and sine, and e_phi as
    the angle of phi_d - phi's) against ``_kernel._measure_cs`` and ``relative_gamma``
    of the same poses, at 1e-12 (e_phi modulo 2 pi: the two ends of (-pi, pi]); the PID
    and backstepping loops' sigma times the bearing's cosine and sine against its
    cosine and sine."""
    rng = np.random.default_rng(11)
    K = fl._kernel
    for _ in range(400):
        xl, yl, x, y = rng.uniform(-5.0, 5.0, 4)
        thl, th = rng.uniform(-7.0, 7.0, 2)
        c, sd, pd = rng.uniform(0.05, 0.5), rng.uniform(0.5, 3.0), rng.uniform(-np.pi, np.pi)
        if rng.random() < 0.2:  # near-singular: the follower's front point at the leader
            x, y = xl - c * np.cos(th) + 1e-7 * rng.normal(), yl - c * np.sin(th)
        sigma, phi, e_s, e_p = K._measure_cs(xl, yl, thl, np.cos(thl), np.sin(thl), x, y, th,
                                             np.cos(th), np.sin(th), c, c, sd, pd, False,
                                             True)[:4]
        gamma = fl._laws.relative_gamma(phi, thl, th)
        got = BK._ism_measure(xl, yl, np.cos(thl), np.sin(thl), x, y, np.cos(th), np.sin(th),
                              c, sd, np.cos(pd), np.sin(pd))
        np.testing.assert_allclose(got[:2], (sigma, e_s), rtol=1e-12, atol=1e-15)
        d = (got[2] - e_p + np.pi) % (2 * np.pi) - np.pi
        assert abs(d) <= 1e-12 * max(1.0, 1e-7 / sigma)
        np.testing.assert_allclose(got[3:], (np.cos(gamma), np.sin(gamma)), rtol=0,
                                   atol=1e-12 * max(1.0, 1e-7 / sigma))
        cphi, sphi = K._measure_cs(xl, yl, thl, np.cos(thl), np.sin(thl), x, y, th,
                                   np.cos(th), np.sin(th), c, c, sd, pd, False, False)[4:6]
        lean = BK._lean_measure(xl, yl, np.cos(thl), np.sin(thl), x, y, np.cos(th),
                                np.sin(th), c, sd)
        np.testing.assert_allclose(lean[:2], (sigma, e_s), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(lean[2:], (sigma * cphi, sigma * sphi), rtol=0,
                                   atol=1e-12 * max(1.0, sigma))


def test_realism_columns_equal_single_runs(fixed, path):
    """Limits, a disturbance and a model c in some members (the lockstep kernel's flags)."""
    scs = gain_sets(fixed, 3, seed=3)
    scs[0] = scs[0].with_follower("ISM", limits={"v_max": 2.5, "omega_max": 3.0})
    scs[1] = scs[1].with_follower("BS", disturbance={"v_bias": 0.05,
                                                                    "omega_amplitude": 0.2,
                                                                    "frequency": 0.5})
    scs[2] = scs[2].with_follower("PID", c_model=0.12)
    check_batch(scs, record_every=5)
    assert path == ["lockstep"]


@pytest.mark.parametrize("feature", ["limits", "disturbance", "model c", "none"])
def test_each_realism_flag_alone_equals_single_runs(fixed, path, feature):
    """One flag on (the general member loops) or none (the lean ones, which skip the
    limits, the disturbance and the second separation): the single runs' results."""
    scs = gain_sets(fixed.replace(duration=1.0), 2, seed=9)
    change = {"limits": ("BS", {"limits": {"v_max": 1.2, "omega_max": 2.0}}),
              "disturbance": ("ISM", {"disturbance": {"omega_bias": 0.1,
                                                      "v_amplitude": 0.05,
                                                      "frequency": 1.0}}),
              "model c": ("ISM", {"c_model": 0.11})}.get(feature)
    if change is not None:
        scs[1] = scs[1].with_follower(change[0], **change[1])
    check_batch(scs, record_every=4)
    assert path == ["lockstep"]
    plan = S._lockstep_plan([S.Formation.from_scenario(s) for s in scs], scs)
    assert plan[2:] == {"limits": (1, 0, 0), "disturbance": (0, 1, 0), "model c": (0, 0, 1),
                        "none": (0, 0, 0)}[feature]


def test_diverging_member_stops_alone(fixed, path):
    """The printed PID diverges at kp = 8 (speed bound near 0.6 s), not at kp = 0.5 or 2."""
    scs = [fixed.with_follower("PID", controller=fl.PID(kp=kp, ki=4.0, kd=0.2,
                                                        variant="printed"))
           for kp in (0.5, 8.0, 2.0)]
    batch = check_batch(scs, record_every=3)
    assert path == ["lockstep"]
    assert list(batch.ok) == [True, False, True]
    assert batch.status[1] == fl._kernel.TOO_FAST
    assert 0 < batch.n_valid[1] < batch.n_valid[0] == len(batch.t)
    assert np.all(np.isnan(batch.poses[1, batch.n_valid[1]:]))


@pytest.mark.parametrize("general", [False, True])
def test_members_stopping_on_the_separation_bound(fixed, path, general):
    """The separation bound of the check, in the lean loops (in the first stage's loop)
    and in a general batch (a limit in one member), where the PID's and backstepping's
    true separation is checked after the signals (and a model c makes it differ from
    the measured one). The PID at kp = 0.5 comes to 1.25 m of its leader within 2 s, at
    kp = 4 to 1.44 m: with sigma_min = 1.3 m the first stops mid-run, the second not."""
    base = fixed.replace(sigma_min=1.3)
    scs = [base.with_follower("PID", controller=fl.PID(kp=kp, ki=4.0, kd=0.2))
           for kp in (0.5, 4.0, 0.5)]
    if general:
        scs[1] = scs[1].with_follower("ISM", limits={"v_max": 2.5})
        scs[2] = scs[2].with_follower("PID", c_model=0.12)
    batch = check_batch(scs, record_every=3)
    assert path == ["lockstep"]
    assert list(batch.ok) == [False, True, False]
    assert batch.status[0] == batch.status[2] == fl._kernel.SINGULAR
    assert 0 < batch.n_valid[0] < batch.n_valid[1] == len(batch.t)
    assert S._lockstep_plan([S.Formation.from_scenario(s) for s in scs], scs)[2:] == (
        (1, 0, 1) if general else (0, 0, 0))


def test_member_stopped_at_the_first_step(fixed, path):
    scs = [fixed, fixed.with_follower("ISM", controller=fl.IntegralSlidingMode(lam=1.0, k=2e3))]
    batch = check_batch(scs, record_every=10)
    assert path == ["lockstep"] and batch.n_valid[1] == 0 and batch.ok[0]


@pytest.mark.parametrize("change", ["sampling", "mixed ISM switching"])
def test_unsupported_batches_fall_back(fixed, path, change):
    scs = gain_sets(fixed.replace(duration=1.0), 3, seed=4)
    if change == "sampling":
        scs = [s.replace(sampling={"rate": 100.0}) for s in scs]
    else:  # epsilon = 0 (the sign function) in one member only
        scs[1] = scs[1].with_follower("ISM", controller=fl.IntegralSlidingMode(
            lam=1.0, k=7.0, epsilon=0.0))
    check_batch(scs, record_every=10)
    assert path == ["per-member"]


def test_memory_limit_applies_to_the_lockstep_batch(fixed):
    scs = gain_sets(fixed, 4, seed=5)
    need = S.output_bytes(4, 4, fixed.n_steps, 1)
    with pytest.raises(fl.ScenarioError, match="memory_limit"):
        fl.simulate_batch(scs, record_every=1, memory_limit=need - 1)
    assert fl.simulate_batch(scs, record_every=1, memory_limit=need).ok.all()


def test_min_distance_formula():
    """Two followers 3 m apart, a leader far away: both distances are 3 m."""
    X = np.zeros((1, 1, 3, 3))
    X[0, 0, 0] = (100.0, 0.0, 0.0)
    X[0, 0, 1] = (0.0, 0.0, np.pi / 2)   # front point (0, c)
    X[0, 0, 2] = (3.0, 0.0, np.pi / 2)   # front point (3, c)
    sig = np.full((1, 1, 3, 6), np.nan)
    BK.min_distance(X, np.full((1, 3), 0.1), np.array([1]), sig)
    np.testing.assert_allclose(sig[0, 0, :, 4], [0.0, 3.0, 3.0], rtol=1e-14)


def test_repeated_batch_gives_the_same_bits(fixed, path):
    scs = gain_sets(fixed.replace(duration=1.0), BK.CHUNK + 5, seed=7)
    scs[3] = scs[3].with_follower("BS", limits={"v_max": 1.5})
    a = fl.simulate_batch(scs, record_every=10)
    b = fl.simulate_batch(scs, record_every=10)
    assert path == ["lockstep", "lockstep"]
    for name in FIELDS[1:]:
        x = np.asarray(getattr(a, name), dtype=float)
        y = np.asarray(getattr(b, name), dtype=float)
        assert np.array_equal(x.view(np.int64), y.view(np.int64)), name


def test_terminal_ism_falls_back(fixed, path):
    """q < p: a power per member, which the vectorised loop does not take."""
    scs = gain_sets(fixed.replace(duration=0.5), 2, seed=8)
    scs[0] = scs[0].with_follower("ISM", controller=fl.IntegralSlidingMode(lam=1.0, k=7.0,
                                                                             q=3, p=5))
    check_batch(scs, record_every=10)
    assert path == ["per-member"]


def test_tuning_and_monte_carlo_take_the_lockstep_kernel(path):
    from formation_lib.studies import montecarlo as mc
    from formation_lib.studies import tuning as tu

    base = fl.load_scenario("analysis-fixed").replace(duration=1.0)
    problem = tu.TuningProblem(base, "ISM")
    problem.evaluate_gains([{"lam": 1.0, "k": 6.0}, {"lam": 1.5, "k": 8.0}])
    assert path == ["lockstep"]
    mc.run_monte_carlo(base, mc.Uncertainty(position_spread=0.1), 3, seed=1)
    assert path == ["lockstep"] * 4  # one batch per follower


def _with_leader(scenario, **changes):
    data = scenario.to_dict()
    data["leader"].update(changes)
    return fl.scenario_from_dict(data)


def _leader_flag(scs):
    """:func:`simulator._leader_shared` of the stacked batch ``scs``."""
    _, X0, P, _, _, _, EXT, _ = S._members(scs)
    return S._leader_shared(X0, P, EXT)


def test_shared_leader_is_detected_bit_for_bit(fixed):
    scs = gain_sets(fixed, 4, seed=9)
    assert _leader_flag(scs) == 1
    for changed in (_with_leader(scs[2], pose=[0.1, 0.0, 0.0]),
                    _with_leader(scs[2], pose=[0.0, -0.0, 0.0]),  # only a sign bit
                    _with_leader(scs[2], motion={"kind": "constant", "v": 2.5, "omega": 1.0})):
        assert _leader_flag(scs[:2] + [changed] + scs[3:]) == 0


@pytest.mark.parametrize("scenario", ["analysis-fixed", "analysis-variable", "s-path"])
def test_shared_leader_gives_the_per_member_leaders_bits(fixed, monkeypatch, scenario):
    """A batch whose members share their leader (stepped once per chunk) gives the bits of
    the per-member path: the same members followed by one whose leader starts elsewhere
    (no leader shared), compared member by member. More than a chunk, and a member that
    diverges mid-run (its leader's rows move on after it stops) and one at the first step."""
    base = fixed if scenario == "analysis-fixed" else (
        fl.load_scenario("analysis-variable").replace(duration=2.0) if scenario != "s-path"
        else _with_leader(fixed, motion={"kind": "s_path", "v": 1.5, "omega_amplitude": 0.8,
                                         "period": 1.5}))
    # the printed PID in every member (a batch has one PID variant), diverging in one
    scs = [s.with_follower("PID", controller=s.follower("PID").controller.replace(
        variant="printed")) for s in gain_sets(base.replace(duration=1.0), BK.CHUNK + 3,
                                               seed=10)]
    scs[1] = scs[1].with_follower("PID", controller=fl.PID(kp=12.0, ki=4.0, kd=0.2,
                                                            variant="printed"))
    scs[BK.CHUNK + 1] = scs[BK.CHUNK + 1].with_follower(
        "ISM", controller=fl.IntegralSlidingMode(lam=1.0, k=2e3))
    flags = []
    run = BK.run_lockstep

    def spy(*args):
        flags.append(args[11])  # leader_shared
        return run(*args)

    monkeypatch.setattr(BK, "run_lockstep", spy)
    shared = fl.simulate_batch(scs, record_every=10)
    apart = fl.simulate_batch(scs + [_with_leader(scs[0], pose=[0.1, 0.0, 0.0])],
                              record_every=10)
    assert flags == [1, 0]
    assert not shared.ok[1] and 0 < shared.n_valid[1] < len(shared.t)
    assert not shared.ok[BK.CHUNK + 1] and shared.n_valid[BK.CHUNK + 1] == 0
    assert list(shared.status) == list(apart.status[:-1])
    assert shared.messages == apart.messages[:-1]
    for name in FIELDS:
        x = np.asarray(getattr(shared, name), dtype=float)
        y = np.asarray(getattr(apart, name), dtype=float)
        y = y if name == "t" else y[:-1]
        assert np.array_equal(x.view(np.int64), y.view(np.int64)), name


@njit
def _rotate(Xs, Xb, TRb, TR):
    BK._rotated_members(Xs, Xb, TRb, TR, Xs.shape[1])


@njit
def _direct(X, TR):
    BK._trig_members(X, TR, X.shape[1])


def test_rotated_cosines_and_sines_of_the_stage_headings():
    """Stages 2 to 4 turn stage 1's cosine and sine by the change of heading: within a few
    ulps of the C library's cosine and sine of the stage's own heading (the identity is
    exact, the Taylor polynomials exact to half an ulp for ``|d| <= ROTATE_MAX``, and each
    of the four rounded factors is within an ulp); a change beyond that, or a heading
    that is no number, takes the direct values, member by member."""
    rng = np.random.default_rng(11)
    n = 20_000
    Xb = np.zeros((3, n))
    Xb[2] = np.concatenate([rng.uniform(-4.0, 4.0, n // 2), rng.uniform(-1e3, 1e3, n // 2)])
    d = rng.uniform(-BK.ROTATE_MAX, BK.ROTATE_MAX, n)
    d[:8] = [BK.ROTATE_MAX, -BK.ROTATE_MAX, 0.0, -0.0, 1e-300, 0.5, -7.0, 40.0]
    Xs = Xb.copy()
    Xs[2] += d
    Xs[2, 8:11] = [np.nan, np.inf, -np.inf]
    TRb = np.empty((2, n))
    _direct(Xb, TRb)
    TR = np.empty((2, n))
    _rotate(Xs, Xb, TRb, TR)
    near = np.abs(Xs[2] - Xb[2]) <= BK.ROTATE_MAX
    assert not near[5:11].any() and near.sum() > 0.99 * n  # 0.5, -7, 40, the non-numbers
    eps = np.finfo(float).eps
    for row, exact in ((0, np.cos), (1, np.sin)):
        err = np.abs(TR[row, near] - exact(Xs[2, near]))
        assert err.max() <= 2.0 * eps, (row, err.max() / eps)
    # beyond the bound: the direct values' bits, whatever the other members hold
    TRd = np.empty((2, n))
    _direct(Xs, TRd)
    far = ~near & np.isfinite(Xs[2])
    assert np.array_equal(TR[:, far], TRd[:, far])
    assert np.isnan(TR[:, ~np.isfinite(Xs[2])]).all()
    alone = np.empty((2, 1))
    _rotate(Xs[:, :1], Xb[:, :1], TRb[:, :1], alone)
    assert np.array_equal(alone[:, 0], TR[:, 0])


def test_fast_turning_members_take_the_direct_cosines(path):
    """At dt = 10 ms the followers of section 4.5.1 turn by more than ROTATE_MAX within a
    stage (their recorded turn rates times dt / 2 say so; the ISM's boundary layer is
    widened so that dt resolves it, else its chattering amplifies every last bit): the
    members still equal their single runs, and a calm member keeps its bits beside a
    fast one."""
    base = fl.load_scenario("analysis-fixed").replace(duration=2.0, dt=0.01)
    scs = [s.with_follower("ISM", controller=s.follower("ISM").controller.replace(
        epsilon=0.5)) for s in gain_sets(base, 4, seed=12)]
    batch = check_batch(scs, record_every=1)
    assert path == ["lockstep"]
    turn = np.abs(np.asarray(batch.inputs)[..., 1]).max() * base.dt / 2
    assert turn > BK.ROTATE_MAX
    calm = fl.load_scenario("analysis-fixed").replace(duration=0.5)
    fast = calm.with_follower("BS", pose=[0.0, -1.0, 3.0],
                              controller=fl.Backstepping(k1=10.0, k2=2.0, k3=400.0))
    pair = fl.simulate_batch([calm, fast], record_every=5)
    alone = fl.simulate_batch([calm, calm], record_every=5)
    assert np.abs(np.asarray(pair.inputs)[1, :, 3, 1]).max() * calm.dt > BK.ROTATE_MAX
    for name in FIELDS[1:]:
        x = np.asarray(getattr(pair.result(0), name), dtype=float)
        y = np.asarray(getattr(alone.result(0), name), dtype=float)
        assert np.array_equal(x.view(np.int64), y.view(np.int64)), name
