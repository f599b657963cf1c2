"""Monte Carlo sampling and the fair-comparison metrics.

Independent reasons for the expected values:

* energy: for constant inputs the trapezoidal rule is exact, ``(v^2 + b^2 w^2) T``;
  and ``r^2/2 (w_R^2 + w_L^2) = v^2 + b^2 w^2`` for any input (algebra);
* wheel variation: ``|dw_R| + |dw_L| = 2 max(|dv|, b |dw|) / r`` per increment;
* a follower starting in its slot with backstepping on a straight line stays there
  (the law feeds the leader's motion forward), so its error metrics vanish, its
  input is the leader's ``(1, 0)``, and its distance to the leader's front point
  is the slot's;
* the three followers of a ghost scenario never interact, so simulating them
  one at a time or together gives the same per-follower numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import formation_lib as fl
from formation_lib.studies import montecarlo as mc

BASE = fl.load_scenario("analysis-fixed").replace(duration=3.0, dt=0.002)


def test_energy_constant_inputs_and_wheel_identity():
    t = np.linspace(0.0, 2.0, 201)
    u = np.tile([0.7, -1.5], (len(t), 1))
    assert mc.energy(t, u, 0.08) == pytest.approx((0.49 + 0.08 ** 2 * 2.25) * 2.0, rel=1e-12)
    rng = np.random.default_rng(0)
    u = rng.normal(size=(300, 2))
    t = np.sort(rng.uniform(0, 3, 300))
    r_w, b = 0.03, 0.08
    wr = (u[:, 0] + b * u[:, 1]) / r_w
    wl = (u[:, 0] - b * u[:, 1]) / r_w
    wheels = np.trapezoid(r_w ** 2 / 2 * (wr ** 2 + wl ** 2), t)
    assert mc.energy(t, u, b) == pytest.approx(wheels, rel=1e-12)
    tv = np.sum(np.abs(np.diff(wr))) + np.sum(np.abs(np.diff(wl)))
    assert mc.wheel_variation(u, b) == pytest.approx(r_w / 2 * tv, rel=1e-12)
    with pytest.raises(fl.ParameterError):
        mc.energy(t, u, -1.0)


def test_uncertainty_validation():
    with pytest.raises(fl.ParameterError, match="position_spread"):
        mc.Uncertainty(position_spread=-0.1)
    with pytest.raises(fl.ParameterError, match="c_model_spread"):
        mc.Uncertainty(c_model_spread=1.0)
    with pytest.raises(fl.ParameterError, match="frequency"):
        mc.Uncertainty(frequency=(2.0, 1.0))
    with pytest.raises(fl.ScenarioError, match="sampling"):
        mc.sample_scenarios(BASE, mc.Uncertainty(noise_position_std=0.01), 3)
    with pytest.raises(fl.ParameterError, match="n_runs"):
        mc.sample_scenarios(BASE, mc.Uncertainty(), 0)


def test_sampling_is_seeded_and_applies_the_draws():
    u = mc.Uncertainty(position_spread=0.2, heading_spread=0.3, c_model_spread=0.25,
                       omega_bias_spread=0.1, v_amplitude=0.05, frequency=(0.5, 2.0),
                       noise_position_std=0.01)
    extra = {"sampling": {"rate": 50.0}}
    a, da = mc.sample_scenarios(BASE, u, 20, seed=4, extra=extra)
    b, _ = mc.sample_scenarios(BASE, u, 20, seed=4, extra=extra)
    c, dc = mc.sample_scenarios(BASE, u, 20, seed=5, extra=extra)
    assert [s.to_dict() for s in a] == [s.to_dict() for s in b]
    assert not np.array_equal(da["dx"], dc["dx"])
    for k, sc in enumerate(a):
        for f, f0 in zip(sc.followers, BASE.followers):
            np.testing.assert_allclose(np.subtract(f.pose, f0.pose),
                                       [da["dx"][k], da["dy"][k], da["dtheta"][k]], atol=1e-15)
            assert f.c_model == pytest.approx(da["c_model"][k])
            assert f.disturbance.omega_bias == da["omega_bias"][k]
        assert sc.noise.seed == da["noise_seed"][k]
    assert np.all(np.abs(da["dx"]) <= 0.2) and np.all(np.abs(da["dtheta"]) <= 0.3)
    assert np.all(np.abs(da["c_model"] - 0.1) <= 0.025 + 1e-15)
    assert np.all((da["frequency"] >= 0.5) & (da["frequency"] <= 2.0))
    # common random numbers: switching a feature off leaves the other draws unchanged
    _, d2 = mc.sample_scenarios(BASE, mc.Uncertainty(position_spread=0.2), 20, seed=4)
    np.testing.assert_array_equal(d2["dx"], da["dx"])


def test_no_uncertainty_reproduces_the_base():
    scs, _ = mc.sample_scenarios(BASE, mc.Uncertainty(), 2, seed=1)
    for s in scs:
        d, d0 = s.to_dict(), BASE.to_dict()
        d.pop("name")
        d0.pop("name")
        assert d == d0


def test_metrics_of_a_follower_in_formation():
    sd, pd, c = 0.5, math.pi / 2, 0.1
    ctrl = fl.Backstepping(k1=10.0, k2=2.0, k3=1.0)
    d = {"name": "still", "duration": 4.0, "dt": 0.002, "c": c,
         "leader": {"pose": [0.0, 0.0, 0.0], "motion": {"kind": "constant", "v": 1.0,
                                                      "omega": 0.0}},
         "followers": [{"name": "F", "leader": "leader", "pose": [-c, sd, 0.0],
                        "sigma_d": sd, "phi_d": pd, "controller": ctrl.spec()}]}
    r = fl.simulate(fl.scenario_from_dict(d))
    m = mc.result_metrics(r, half_track=0.08)["F"]
    for key in ("ISE_sigma", "ITAE_sigma", "ISE_phi", "ITAE_phi", "ITAE_position",
                "final_position", "tv_omega", "peak_omega"):
        assert m[key] == pytest.approx(0.0, abs=1e-9), key
    assert m["t_conv_sigma"] == 0.0
    assert m["peak_v"] == pytest.approx(1.0, abs=1e-12)
    assert m["energy"] == pytest.approx(4.0, rel=1e-9)
    assert m["int_v2"] == pytest.approx(4.0, rel=1e-9)
    assert m["min_leader_distance"] == pytest.approx(math.hypot(c, sd), rel=1e-12)
    assert m["min_distance"] == pytest.approx(math.hypot(c, sd), rel=1e-12)


def test_run_monte_carlo_deterministic_and_separate_equals_joint():
    u = mc.Uncertainty(position_spread=0.2, heading_spread=0.2, omega_bias_spread=0.2)
    a = mc.run_monte_carlo(BASE, u, 6, seed=2)
    b = mc.run_monte_carlo(BASE, u, 6, seed=2)
    joint = mc.run_monte_carlo(BASE, u, 6, seed=2, separate=False)
    assert a.followers == ("ISM", "PID", "BS")
    for n in a.followers:
        assert a.ok[n].all()
        for k in mc.METRIC_UNITS:
            np.testing.assert_array_equal(a.metrics[n][k], b.metrics[n][k])
            if k != "min_distance":       # ghosts sit on each other in the joint run
                np.testing.assert_allclose(joint.metrics[n][k], a.metrics[n][k],
                                           rtol=1e-12, atol=1e-14, err_msg=k)
    assert np.all(joint.metrics["BS"]["min_distance"] <= a.metrics["BS"]["min_distance"])


def test_noise_and_sampling_through_robot_profile():
    u = mc.Uncertainty(noise_position_std=0.005, noise_heading_std=0.005)
    res = mc.run_monte_carlo(BASE, u, 4, seed=0, extra=mc.robot_profile(50.0))
    lim = mc.ROBOT_LIMITS
    for n in res.followers:
        assert np.all(res.metrics[n]["peak_v"] <= lim["v_max"] + 1e-12)
        assert np.all(res.metrics[n]["peak_omega"] <= lim["omega_max"] + 1e-12)
        assert len(set(res.metrics[n]["tv_omega"])) == 4          # one noise seed per run
    with pytest.raises(fl.ParameterError, match="delay"):
        mc.robot_profile(None, delay=0.02)


def _fake(values: dict[str, list[float]], metric: str) -> mc.MonteCarloResult:
    names = tuple(values)
    metrics = {n: {k: np.full(len(v), np.nan) for k in mc.METRIC_UNITS}
               for n, v in values.items()}
    for n, v in values.items():
        metrics[n][metric] = np.asarray(v, dtype=float)
    ok = {n: np.isfinite(metrics[n][metric]) for n in names}
    return mc.MonteCarloResult(names, metrics, ok, {n: () for n in names}, {}, 0,
                               len(next(iter(values.values()))))


def test_summary_and_ranking():
    res = _fake({"A": [1.0, 2.0, 3.0], "B": [0.5, 0.5, 9.0], "C": [1.0, 2.0, 3.0]}, "energy")
    s = res.summary(["energy"])
    assert s["A"]["energy"] == 2.0 and s["B"]["energy"] == 0.5
    assert res.summary(["energy"], "mean")["B"]["energy"] == pytest.approx(10 / 3)
    assert res.ranking(["energy"]) == {"energy": {"A": 2, "B": 1, "C": 2}}
    far = _fake({"A": [0.2, 0.3], "B": [0.5, 0.6], "C": [np.nan, np.nan]}, "min_distance")
    assert far.ranking(["min_distance"]) == {"min_distance": {"A": 2, "B": 1, "C": 3}}
    assert far.failures() == {"A": 0, "B": 0, "C": 2}
    with pytest.raises(fl.ParameterError, match="stat"):
        res.summary(["energy"], "mode")
    with pytest.raises(fl.ParameterError, match="metric"):
        res.values("speed")


def test_single_follower_needs_the_root_leader():
    sc = fl.load_scenario("line-bs")
    assert [f.name for f in mc.single_follower(sc, "F1").followers] == ["F1"]
    with pytest.raises(fl.ScenarioError, match="root leader"):
        mc.single_follower(sc, "F2")
