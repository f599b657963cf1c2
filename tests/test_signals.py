"""Named signals of a run (formation_lib.signals): one definition each, checked against an
independent computation from the raw arrays and the geometry module."""

from __future__ import annotations

import numpy as np
import pytest

import formation_lib as fl
from formation_lib import geometry, kinematics, model


@pytest.fixture(scope="module")
def chain():
    """A leader on a circle, F1 following it, F2 following F1 (two links: indices differ)."""
    return fl.simulate(fl.scenario_from_dict({
        "name": "chain", "duration": 3.0, "dt": 0.002, "c": 0.1,
        "leader": {"pose": [0.0, 0.0, 0.0],
                   "motion": {"kind": "constant", "v": 1.0, "omega": 0.2}},
        "followers": [
            {"name": "F1", "leader": "leader", "pose": [-0.8, 0.3, 0.1], "sigma_d": 0.6,
             "phi_d": 2.6, "controller": {"kind": "backstepping"}},
            {"name": "F2", "leader": "F1", "pose": [-1.5, 0.9, -0.2], "sigma_d": 0.6,
             "phi_d": -2.6, "controller": {"kind": "pid"}},
        ]}))


def test_robot_signals_are_the_right_rows(chain):
    for i, name in enumerate(chain.robots):
        s = chain[name]
        np.testing.assert_array_equal(s.pose, chain.poses[:, i])
        np.testing.assert_array_equal(s.v, chain.inputs[:, i, 0])
        np.testing.assert_array_equal(s.omega, chain.inputs[:, i, 1])
    # follower arrays are indexed by follower: F2 is column 1, robot 2
    np.testing.assert_array_equal(chain["F2"].sigma, chain.sigma[:, 1])
    np.testing.assert_array_equal(chain["F2"].e_phi, chain.e_phi[:, 1])
    assert chain["F2"].leader == "F1" and chain["F1"].leader == "leader"
    assert chain["leader"].leader is None


def test_sigma_and_phi_agree_with_the_geometry_module(chain):
    f2, f1 = chain["F2"], chain["F1"]
    sigma, phi = geometry.separation_bearing(f1.pose, f2.pose, f2.c)
    np.testing.assert_allclose(f2.sigma, sigma, atol=1e-12)
    np.testing.assert_allclose(geometry.wrap_angle(f2.phi - phi), 0.0, atol=1e-12)
    assert f2.sigma_d == 0.6 and f2.phi_d == -2.6


def test_position_error_is_zero_exactly_when_both_errors_are():
    # |P_f - P_d|^2 = sigma^2 + sigma_d^2 - 2 sigma sigma_d cos(phi - phi_d): law of cosines
    r = fl.simulate("analysis-fixed")
    for name in r.followers:
        s = r[name]
        expected = s.sigma**2 + s.sigma_d**2 - 2 * s.sigma * s.sigma_d * np.cos(s.e_phi)
        np.testing.assert_allclose(s.position_error**2, expected, rtol=1e-9, atol=1e-13)


def test_front_and_desired_points(chain):
    s = chain["F1"]
    np.testing.assert_allclose(s.front_point, kinematics.front_point(s.pose, s.c), atol=1e-14)
    lead = chain["leader"].pose
    expected = geometry.desired_point(lead, s.sigma_d, s.phi_d)
    np.testing.assert_allclose(s.desired_point, expected, atol=1e-14)


def test_formation_velocity_makes_the_model_stand_still(chain):
    # at sigma = sigma_d, phi = phi_d the model gives z_dot = F u* + L u_l = 0
    s = chain["F2"]
    lead = s.leader_signals
    gamma = s.phi_d + lead.theta - s.theta
    sd = np.full_like(gamma, s.sigma_d)
    zdot = model.zdot(sd, np.full_like(gamma, s.phi_d), gamma, s.formation_velocity,
                      lead.input, s.c)
    np.testing.assert_allclose(zdot, 0.0, atol=1e-12)


def test_axle_errors_measure_to_the_axle(chain):
    s = chain["F1"]
    e = s.errors("axle")
    lead = chain["leader"]
    sigma = np.hypot(lead.x - s.x, lead.y - s.y)
    np.testing.assert_allclose(e["separation"], s.sigma_d - sigma, atol=1e-12)
    with pytest.raises(ValueError, match="point must be one of"):
        s.errors("rear")


def test_the_root_leader_has_no_follower_signals(chain):
    with pytest.raises(AttributeError, match="root leader"):
        _ = chain["leader"].sigma
    with pytest.raises(ValueError, match="no robot named 'F9'"):
        chain["F9"]
    with pytest.raises(TypeError, match="robot name"):
        chain[0]
    assert "F1" in chain and "F9" not in chain


def test_convergence_summary_holds_its_definition():
    r = fl.simulate("analysis-fixed")
    summary = fl.signals.convergence_summary(r)
    assert set(summary) == set(r.followers)
    for name, row in summary.items():
        t_s = row["t_sigma"]
        # the definition: after t_sigma the error stays inside the band
        band = fl.metrics.DEFAULT_TOLERANCE * abs(r[name].sigma_d)
        assert t_s is not None and np.all(np.abs(r[name].e_sigma[r.t > t_s]) <= band)


def test_plot_layouts_and_bad_layout(chain):
    import matplotlib

    matplotlib.use("Agg")
    for layout in ("paths", "velocities", "errors"):
        fig = chain.plot(layout)
        assert fig.axes
    with pytest.raises(ValueError, match="layout must be one of"):
        chain.plot("bode")


def test_to_pandas_long_format(chain):
    import pandas as pd  # a test dependency (requirements.txt); the package does not need it

    df = chain.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert len(df) == len(chain.t) * len(chain.robots)
    f2 = df[df.robot == "F2"]
    np.testing.assert_array_equal(f2.sigma.to_numpy(), chain["F2"].sigma)
    assert df[df.robot == "leader"].sigma.isna().all()


def test_each_datum_has_one_name(chain):
    # the second names (result.states, batch.run, controller.with_gains) are gone, and a
    # robot's signals are reached by its name only: chain["F1"].controller_state
    for second in ("states", "signals", "controller_state", "pose", "input", "errors",
                   "internals", "front_point", "desired_point", "leader_of",
                   "convergence_summary"):
        assert not hasattr(chain, second), second
    assert not hasattr(fl.PID(), "with_gains")
    assert not hasattr(fl.BatchResult, "run")
    assert set(chain["F1"].controller_state) == set(fl.Backstepping.state_names)
