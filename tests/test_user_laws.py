"""User-written control laws (formation_lib.user_laws) through simulate()."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import formation_lib as fl
from formation_lib import _laws


def proportional(k):
    """Front-point law P_f' = P_d' + k (P_d - P_f): the position error decays as exp(-k t)."""
    def law(t, pose_f, pose_l, u_l, z_d, c, state):
        px, py = _laws.front_point.py_func(*pose_f, c)
        dx, dy = _laws.desired_point.py_func(*pose_l, *z_d)
        vx, vy = _laws.desired_point_velocity.py_func(pose_l[2], *u_l, *z_d)
        return _laws.front_point_inverse.py_func(pose_f[2], vx + k * (dx - px),
                                                 vy + k * (dy - py), c), ()
    return law


def builtin_as_function(ctrl):
    """A built-in law evaluated through its public control(): the same numbers as the kernel."""
    def law(t, pose_f, pose_l, u_l, z_d, c, state):
        out = ctrl.control(pose_l, pose_f, u_l, z_d[0], z_d[1], c, state=state)
        return out.u, out.state_rate
    return law


def short(name, duration=2.0):
    return dataclasses.replace(fl.load_scenario(name), duration=duration)


def test_error_decays_exactly_as_the_closed_form():
    k = 2.0
    sc = short("line-bs", 3.0)
    r = fl.simulate(sc.with_follower("F1", controller=fl.FunctionLaw(proportional(k))))
    e = r["F1"].position_error
    # the closed loop of this law is e' = -k e exactly (for the front point), so
    # e(t) = e(0) exp(-k t); RK4 at dt = 1 ms is accurate to ~1e-10 relative here
    np.testing.assert_allclose(e, e[0] * np.exp(-k * r.t), rtol=1e-8, atol=1e-12)


def test_a_builtin_law_as_a_function_reproduces_the_kernel_bit_for_bit():
    # line-bs is a chain leader -> F1 -> F2 -> ...: F2.. follow the user-law robot F1
    sc = short("line-bs")
    f1 = sc.follower("F1")
    ctrl = f1.controller
    init = ctrl.initial_state(sc.leader.pose, f1.pose, f1.sigma_d, f1.phi_d, sc.c)
    law = fl.FunctionLaw(builtin_as_function(ctrl), name="BS", states=ctrl.state_names,
                         initial=tuple(init))
    kernel = fl.simulate(sc)
    user = fl.simulate(sc.with_follower("F1", controller=law))
    np.testing.assert_array_equal(user.poses, kernel.poses)
    np.testing.assert_array_equal(user.inputs, kernel.inputs)
    np.testing.assert_array_equal(user.e_sigma, kernel.e_sigma)
    np.testing.assert_array_equal(user["F1"].controller_state["theta_d"],
                                  kernel["F1"].controller_state["theta_d"])


def test_wrong_shapes_name_the_robot_and_the_time():
    sc = short("line-bs", 0.1)
    bad = fl.FunctionLaw(lambda *a: ((1.0, 0.0, 3.0), ()), name="three")
    with pytest.raises(fl.ParameterError, match=r"'three' of 'F1' returned u_f with 3 entries"):
        fl.simulate(sc.with_follower("F1", controller=bad))
    bad = fl.FunctionLaw(lambda *a: ((1.0, 0.0), (1.0,)), name="rate")
    with pytest.raises(fl.ParameterError, match="state rate with 1 entries"):
        fl.simulate(sc.with_follower("F1", controller=bad))
    bad = fl.FunctionLaw(lambda *a: 1.0, name="scalar")
    with pytest.raises(fl.ParameterError, match="must return \\(u_f, state_rate\\)"):
        fl.simulate(sc.with_follower("F1", controller=bad))


def test_nan_stops_the_run_with_when_who_and_why():
    sc = short("line-bs", 1.0)

    def law(t, *args):
        return ((np.nan if t > 0.5 else 1.0), 0.0), ()

    with pytest.raises(fl.SimulationDiverged) as info:
        fl.simulate(sc.with_follower("F2", controller=fl.FunctionLaw(law)))
    assert info.value.robot == "F2"
    assert 0.5 < info.value.time <= 0.502
    assert "non-finite" in str(info.value)


def test_kernel_only_features_are_refused_up_front():
    sc = short("line-bs", 0.1).replace(sampling={"rate": 100.0})
    with pytest.raises(fl.ParameterError, match=r"\[sampling\] cannot be used"):
        fl.simulate(sc.with_follower("F1", controller=fl.FunctionLaw(proportional(1.0))))


def test_bad_law_definitions():
    with pytest.raises(fl.ParameterError, match="law must be a function"):
        fl.FunctionLaw(3.0)
    with pytest.raises(fl.ParameterError, match="at most 4 states"):
        fl.FunctionLaw(proportional(1.0), states=("a", "b", "c", "d", "e"))
    with pytest.raises(fl.ParameterError, match="initial must have 1 finite entries"):
        fl.FunctionLaw(proportional(1.0), states=("a",), initial=(1.0, 2.0))
