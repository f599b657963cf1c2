"""Edge values at the public functions: NaN, wrong shapes, numpy numbers (the API probe).

Each case failed before its fix: a NaN passed a ``<= 0`` check and came back as NaN, a
pose of two entries was a bare ``IndexError``, a numpy number in a scenario was "not a
number", a controller gain given as a numpy scalar reached ``Scenario.to_json`` as a
string, ...
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

import formation_lib as fl
from formation_lib import geometry as geo
from formation_lib import kinematics as kin
from formation_lib import model

NAN = float("nan")
P_L, P_F = (0.0, 0.0, 0.0), (-1.0, 0.0, 0.0)


# --- geometry, model, kinematics: NaN and shapes -----------------------------------------

@pytest.mark.parametrize("call, field", [
    (lambda: geo.separation_bearing(P_L, P_F, NAN), "c"),
    (lambda: geo.separation_bearing(P_L, P_F, np.array([0.1, NAN])), "c"),
    (lambda: geo.separation_bearing(P_L, (NAN, 0.0, 0.0), 0.1), "follower_pose"),
    (lambda: geo.separation_bearing(P_L, P_F, 0.1, sigma_min=-1.0), "sigma_min"),
    (lambda: geo.separation_bearing(P_L, P_F, "0.1"), "c"),
    (lambda: geo.separation_bearing(P_L, P_F, None), "c"),
    (lambda: geo.desired_point(P_L, NAN, 0.0), "sigma_d"),
    (lambda: geo.desired_point(P_L, 1.0, math.inf), "phi_d"),
    (lambda: geo.desired_point((0.0, 0.0), 1.0, 0.0), "leader_pose"),
    (lambda: geo.formation_errors(P_L, P_F, 0.0, 0.0, 0.1), "sigma_d"),
    (lambda: geo.formation_errors(P_L, P_F, NAN, 0.0, 0.1), "sigma_d"),
    (lambda: geo.follower_frame_errors(P_L, P_F, 1.0, NAN, 0.1), "phi_d"),
    (lambda: geo.leader_frame_errors(P_L, P_F, -1.0, 0.0, 0.1), "sigma_d"),
    (lambda: geo.pose_from_separation_bearing(P_L, 0.0, 0.0, 0.0, 0.1), "sigma"),
    (lambda: geo.pose_from_separation_bearing(P_L, 1.0, 0.0, 0.0, NAN), "c"),
    (lambda: model.F_matrix(NAN, 0.0, 0.1), "sigma"),
    (lambda: model.F_inverse(1.0, 0.0, NAN), "c"),
    (lambda: model.F_matrix(1.0, 0.0, math.inf), "c"),
    (lambda: model.L_matrix(NAN, 0.0), "sigma"),
    (lambda: kin.front_point(P_L, np.array([0.1, 0.0])), "c"),
    (lambda: kin.front_point(P_L, np.array([NAN, 0.1])), "c"),
    (lambda: kin.front_point((0.0, 0.0), 0.1), "pose"),
    (lambda: kin.unicycle_rhs((0.0, 0.0), (1.0, 0.0)), "pose"),
    (lambda: kin.front_point_velocity(P_L, (1.0,), 0.1), "u"),
    (lambda: kin.front_point_velocity(P_L, (1.0, 0.0), NAN), "c"),
    (lambda: kin.velocity_map(0.0, NAN), "c"),
    (lambda: kin.inverse_velocity_map(0.0, NAN), "c"),
    (lambda: kin.inverse_velocity_map(0.3, 1e-320), "c"),     # was [[..], [-inf, inf]]
    (lambda: kin.inverse_velocity_map(0.0, np.array([0.1, 1e-320])), "c"),
    (lambda: kin.inverse_velocity_map(math.inf, 0.1), "theta"),  # was NaN, now not "c"
    (lambda: kin.velocity_map("0.3", 0.1), "theta"),
    (lambda: kin.exact_step(P_L, (1.0, 1.0), True), "dt"),
    (lambda: kin.exact_step(P_L, (1.0, 1.0), "0.1"), "dt"),
    (lambda: kin.exact_step(P_L, (1.0, 1.0), np.array([0.1, 0.2])), "dt"),
])
def test_a_bad_argument_is_refused_naming_it(call, field):
    with pytest.raises(ValueError) as info:  # ParameterError or SingularConfiguration
        call()
    assert isinstance(info.value, (fl.ParameterError, fl.SingularConfiguration))
    assert str(info.value).startswith(f"{field} must"), str(info.value)


@pytest.mark.parametrize("call, field", [
    (lambda: kin.unicycle_rhs((NAN, 0.0, 0.0), (1.0, 0.0)), "pose"),   # was [1, 0, 0]
    (lambda: kin.unicycle_rhs(P_L, (NAN, 0.0)), "u"),                  # was [nan, nan, 0]
    (lambda: kin.unicycle_rhs(P_L, ("1", "0")), "u"),                  # was read as 1, 0
    (lambda: kin.unicycle_rhs(P_L, (None, 0.0)), "u"),                 # was [nan, nan, 0]
    (lambda: kin.unicycle_rhs(P_L, [[1.0, 0.0], [1.0]]), "u"),         # numpy's ValueError
    (lambda: kin.unicycle_rhs(np.zeros((4, 3)), np.zeros((5, 2))), "pose and u"),
    (lambda: kin.front_point((math.inf, 0.0, 0.0), 0.1), "pose"),      # was [inf, 0]
    (lambda: kin.front_point(np.zeros((3, 3)), np.array([0.1, 0.2])), "pose and c"),
    (lambda: kin.front_point_velocity((0.0, 0.0, NAN), (1.0, 0.0), 0.1), "pose"),
    (lambda: kin.front_point_velocity(P_L, (math.inf, 0.0), 0.1), "u"),
    (lambda: kin.velocity_map(np.zeros(3), np.array([0.1, 0.2])), "theta and c"),
    (lambda: kin.exact_step((NAN, 0.0, 0.0), (1.0, 0.0), 0.1), "pose"),
    (lambda: kin.exact_step(P_L, (1.0, NAN), 0.1), "u"),
    (lambda: kin.integrate_constant(P_L, (1.0, 0.0), [0.0, NAN]), "t"),   # was "dt must"
    (lambda: kin.integrate_constant(P_L, (1.0, 0.0), ["0.1"]), "t"),
    (lambda: kin.integrate_constant(P_L, (1.0, 0.0), None), "t"),
    (lambda: kin.integrate_constant(P_L, (1.0, 0.0), np.zeros((2, 2))), "t"),  # TypeError
    (lambda: kin.integrate_constant((NAN, 0.0, 0.0), (1.0, 0.0), [0.1]), "pose0"),
    (lambda: kin.integrate_constant((NAN, 0.0, 0.0), (1.0, 0.0), []), "pose0"),
    (lambda: kin.constraint_residual((NAN, 0.0, 0.0), 0.0, 0.1), "pose_dot"),  # was nan
    (lambda: kin.constraint_residual((1.0, 0.0), 0.0, 0.1), "pose_dot"),  # an IndexError
    (lambda: kin.constraint_residual((1.0, 0.0, 0.0), NAN, 0.1), "theta"),
    (lambda: kin.constraint_residual((1.0, 0.0, 0.0), 0.0, NAN), "c"),
    (lambda: kin.constraint_residual((1.0, 0.0, 0.0), 0.0, "0.1"), "c"),  # UFuncTypeError
])
def test_kinematics_refuses_a_pose_input_or_time_that_is_no_finite_number(call, field):
    with pytest.raises(fl.ParameterError) as info:
        call()
    assert str(info.value).startswith(f"{field} must"), str(info.value)


def test_the_velocity_maps_take_an_array_of_offsets_with_one_heading():
    c = np.array([0.1, 1e-300])                 # was: all input arrays must have the same shape
    m, m_inv = kin.velocity_map(0.3, c), kin.inverse_velocity_map(0.3, c)
    assert m.shape == m_inv.shape == (2, 2, 2)
    np.testing.assert_allclose(m_inv[0] @ m[0], np.eye(2), atol=1e-12)


def test_integrate_constant_of_no_times_is_no_poses():
    assert kin.integrate_constant(P_L, (1.0, 0.5), []).shape == (0, 3)


@pytest.mark.parametrize("call, field", [
    (lambda: geo.desired_point(("0", "0", "0"), 1.0, 0.0), "leader_pose"),  # the origin
    (lambda: geo.desired_point([[0.0, 0.0, 0.0], [0.0]], 1.0, 0.0), "leader_pose"),
    (lambda: geo.separation_bearing(np.zeros((3, 3)), np.zeros((2, 3)) - [1, 0, 0], 0.1),
     "leader_pose and follower_pose"),                    # numba's "unable to broadcast"
    (lambda: geo.relative_orientation(NAN, 0.0, 0.0), "phi"),          # was nan
    (lambda: geo.relative_orientation(0.0, "1", 0.0), "leader_theta"),  # was read as 1
    (lambda: geo.follower_frame_errors(P_L, P_F, 1.0, 0.0, 0.1, theta_d=NAN), "theta_d"),
    (lambda: geo.pose_from_separation_bearing(P_L, 1.0, 0.0, NAN, 0.1), "theta_f"),
    (lambda: geo.pose_from_separation_bearing(P_L, math.inf, 0.0, 0.0, 0.1), "sigma"),
    (lambda: geo.pose_from_separation_bearing(P_L, 1.0, NAN, 0.0, 0.1), "phi"),  # "phi_d"
])
def test_geometry_refuses_a_pose_or_angle_that_is_no_finite_number(call, field):
    with pytest.raises(fl.ParameterError) as info:
        call()
    assert str(info.value).startswith(f"{field} must"), str(info.value)


@pytest.mark.parametrize("ctrl", [fl.PID(), fl.IntegralSlidingMode(), fl.Backstepping()],
                         ids=["pid", "ism", "bs"])
def test_a_control_at_zero_separation_is_singular(ctrl):
    # the front point on the leader's axle centre (sigma = 0): the kernel took the
    # bearing for -pi and returned a control
    with pytest.raises(fl.SingularConfiguration, match="^separation sigma = 0 m"):
        ctrl.control(P_L, (-0.1, 0.0, 0.0), (1.0, 0.0), 1.0, 0.0, 0.1)
    with pytest.raises(fl.SingularConfiguration, match="^separation sigma = 0 m"):
        ctrl.initial_state(P_L, (-0.1, 0.0, 0.0), 1.0, 0.0, 0.1)


@pytest.mark.parametrize("e0", [NAN, math.inf, "1", None])
def test_finite_time_refuses_an_error_that_is_no_finite_number(e0):
    for ism in (fl.IntegralSlidingMode(), fl.IntegralSlidingMode(q=1, p=3)):  # were inf
        with pytest.raises(fl.ParameterError, match="^e0 must"):
            ism.finite_time(e0)


@pytest.mark.parametrize("motion", [fl.ConstantMotion(), fl.PiecewiseMotion(),
                                    fl.SPathMotion()], ids=["constant", "piecewise", "s"])
@pytest.mark.parametrize("t", [NAN, "1", None, [0.0, math.inf]])
def test_a_motion_refuses_times_that_are_no_finite_numbers(motion, t):
    with pytest.raises(fl.ParameterError, match="^t must"):   # were inputs for no time
        motion.input(t)


@pytest.mark.parametrize("args, field", [
    ((99, 4.0, 20.0, 1.0), "code"),        # was the figure eight: NaN with period 0
    (("line", 1.0, 0.0, 1.0), "code"),
    ((True, 1.0, 0.0, 1.0), "code"),
    ((2, 4.0, 0.0, 1.0), "p1"),            # a figure eight of period 0: NaN
    ((1, 0.0, 1.0, 1.0), "p0"),            # a circle of radius 0: NaN
    ((0, NAN, 0.0, 1.0), "p0"),
    ((0, 1.0, 0.0, NAN), "t"),
])
def test_reference_path_refuses_a_bad_path(args, field):
    with pytest.raises(fl.ParameterError, match=f"^{field} must"):
        fl.motions.reference_path(*args)


# --- numpy numbers in scenarios, controllers and motions ---------------------------------

def _line(**top) -> dict:
    spec = fl.load_scenario("line-pid").to_dict()
    spec.update(duration=1.0, **top)
    spec["followers"] = spec["followers"][:1]
    return spec


@pytest.mark.parametrize("value", [np.float32(0.5), np.int64(1), np.array(0.5)],
                         ids=["float32", "int64", "0-d"])
def test_a_numpy_number_in_a_scenario_dictionary_is_a_number(value):
    spec = _line(record_every=np.int64(2))
    spec["followers"][0]["sigma_d"] = value
    spec["followers"][0]["pose"] = np.array([-0.8, 0.2, 0.0])
    s = fl.scenario_from_dict(spec)
    assert type(s.followers[0].sigma_d) is float and s.followers[0].sigma_d == float(value)
    assert s.followers[0].pose == (-0.8, 0.2, 0.0) and type(s.record_every) is int
    assert fl.load_scenario("line-pid").replace(dt=np.float32(0.5)).dt == 0.5


def test_with_follower_renames_a_follower_and_finds_it_by_any_normal_form():
    import unicodedata

    sc = fl.load_scenario("line-pid")
    renamed = sc.with_follower("F4", name="G4")   # was a TypeError: name given twice
    assert [f.name for f in renamed.followers] == ["F1", "F2", "F3", "G4"]
    spec = sc.to_dict()
    spec["followers"][0]["name"] = spec["followers"][1]["leader"] = "Fé"
    sc = fl.scenario_from_dict(spec)
    changed = sc.with_follower(unicodedata.normalize("NFD", "Fé"), sigma_d=2.5)
    assert changed.followers[0].sigma_d == 2.5     # was found, and left unchanged


def test_replace_keeps_the_sampling_fields_not_given():
    sampled = fl.load_scenario("line-pid").replace(sampling_rate=20.0, sampling_delay=0.05)
    moved = sampled.replace(sampling_delay=0.1)   # was: the sampling layer removed
    assert (moved.sampling_rate, moved.sampling_delay) == (20.0, 0.1)
    faster = sampled.replace(sampling_rate=40.0)  # was: the delay reset to 0
    assert (faster.sampling_rate, faster.sampling_delay) == (40.0, 0.05)
    assert sampled.replace(sampling_rate=None).sampling_rate is None
    with pytest.raises(fl.ScenarioError, match="^sampling_delay needs a sampling_rate"):
        fl.load_scenario("line-pid").replace(sampling_delay=0.1)   # was ignored


def test_replace_with_no_noise_or_obstacles_object_is_a_scenario_error():
    sc = fl.load_scenario("line-pid")
    for kwargs in ({"noise": 5}, {"noise": "x"}, {"obstacles": 5}):  # AttributeError, TypeError
        with pytest.raises(fl.ScenarioError, match=f"^{next(iter(kwargs))} must"):
            sc.replace(**kwargs)
    assert sc.replace(obstacles=None).obstacles == ()   # None: none, as noise=None


@pytest.mark.parametrize("ctrl", [fl.PID(kp=np.float32(2.5)), fl.PID(kp=np.array(2.5)),
                                  fl.IntegralSlidingMode(q=np.int64(3), p=np.int64(5),
                                                         start_on_surface=np.bool_(True))],
                         ids=["float32", "0-d", "ism-int64"])
def test_a_controller_with_numpy_gains_round_trips_through_json(ctrl):
    s = fl.load_scenario("line-pid").with_follower("F1", controller=ctrl)
    back = fl.scenario_from_dict(json.loads(s.to_json()))  # was: kp "2.5", a string
    assert back.followers[0].controller == s.followers[0].controller


def test_a_motion_with_numpy_fields_round_trips_through_json():
    for motion in (fl.ConstantMotion(v=np.float32(1.5), omega=np.int64(0)),
                   fl.PiecewiseMotion(np.array([[0, 1, 0], [2, 1, 0.5]], dtype=np.float32))):
        spec = json.loads(json.dumps(motion.spec()))
        assert fl.motion_from_spec(spec, "leader.motion") == motion


# --- metrics: arguments that gave a wrong answer or a bare exception ---------------------

T = np.linspace(0.0, 1.0, 11)
E = np.exp(-5.0 * T)


@pytest.mark.parametrize("kwargs, field", [
    ({"tol": 0.1, "mode": "desired", "desired": NAN}, "desired"),   # was 0.0: "converged"
    ({"tol": 0.1, "mode": "desired", "desired": math.inf}, "desired"),
    ({"tol": 0.1, "mode": "desired", "desired": "1"}, "desired"),
    ({"tol": "0.1", "mode": "absolute"}, "tol"),                     # was a TypeError
    ({"tol": None, "mode": "absolute"}, "tol"),
    ({"tol": True, "mode": "absolute"}, "tol"),
    ({"tol": math.inf, "mode": "absolute"}, "tol"),
    ({"tol": 0.1, "mode": ["absolute"]}, "mode"),                    # was unhashable
])
def test_convergence_time_refuses_a_bad_band_naming_it(kwargs, field):
    with pytest.raises(fl.ParameterError, match=f"^{field} must"):
        fl.convergence_time(T, E, **kwargs)


@pytest.mark.parametrize("t, u", [
    (T, np.column_stack([np.where(T > 0.5, NAN, 0.0), T])),  # was peak_v 0.0, int_v2 nan
    ([0.0, 1.0, 2.0], np.zeros((2, 2))),                     # was zeros, lengths ignored
    ([0.0, 1.0], [1.0, 2.0]),                                # was an IndexError
    ([], np.zeros((0, 2))),                                  # was peak_v -inf
])
def test_control_effort_refuses_a_bad_signal(t, u):
    with pytest.raises(fl.ParameterError, match="^t and u must"):
        fl.metrics.control_effort(t, u)


@pytest.mark.parametrize("t, e, field", [
    (["a"], [1.0], "t"),                        # was numpy's "could not convert string"
    (["1.0"], [1.0], "t"),                      # was read as the number 1.0
    ([0.0, 1.0], [1.0, [2.0]], "e"),            # was numpy's "inhomogeneous shape"
    ([0.0, 1.0], [True, False], "e"),
    ([0.0, 1.0], [1.0, None], "e"),
])
def test_performance_indices_refuses_samples_that_are_no_numbers(t, e, field):
    with pytest.raises(fl.ParameterError, match=f"^{field} must be an array of numbers"):
        fl.performance_indices(t, e)


def test_control_effort_refuses_inputs_that_are_no_numbers():
    with pytest.raises(fl.ParameterError, match="^u must be an array of numbers"):
        fl.metrics.control_effort([0.0, 1.0], [["a", "b"], ["c", "d"]])


def test_chattering_refuses_a_bad_signal():
    with pytest.raises(fl.ParameterError, match="^t and w must"):
        fl.metrics.chattering([0.0, 1.0, 2.0], [1.0, 2.0])          # was an IndexError
    with pytest.raises(fl.ParameterError, match="^t and w must be finite"):
        fl.metrics.chattering(T, np.where(T > 0.5, NAN, E))        # was total_variation nan
    with pytest.raises(fl.ParameterError, match="^t_start must"):
        fl.metrics.chattering(T, E, t_start=NAN)
    with pytest.raises(fl.ParameterError, match="^reference must"):
        fl.metrics.chatters(T, E, reference=[1.0, 2.0])            # was a broadcast error
    with pytest.raises(fl.ParameterError, match="^min_reversals must"):
        fl.metrics.chatters(T, E, min_reversals=True)


# --- results: batches, the solve_ivp reference, plots ------------------------------------

@pytest.fixture(scope="module")
def line_run():
    return fl.simulate(fl.load_scenario("line-pid").replace(duration=1.0))


def test_a_batch_member_out_of_range_names_b():
    batch = fl.simulate_batch([fl.load_scenario("line-pid").replace(duration=0.5)])
    assert batch.result(np.int64(0)).t.shape == batch.result(-1).t.shape
    for b in (1, -2, 0.0, True):  # were an IndexError, an IndexError and a TypeError
        with pytest.raises(fl.ParameterError, match=r"^b must be an integer from -1 to 0"):
            batch.result(b)


@pytest.mark.parametrize("value", [None, 3, "run", {"t": [0.0]}])
def test_follower_metrics_of_no_result_names_result(value):
    for call in (fl.follower_metrics, fl.metrics_table):   # were bare AttributeErrors
        with pytest.raises(fl.ParameterError, match="^result must be a SimulationResult"):
            call(value)


def test_follower_metrics_of_a_batch_points_to_its_runs():
    batch = fl.simulate_batch([fl.load_scenario("line-pid").replace(duration=0.5)])
    with pytest.raises(fl.ParameterError, match=r"batch\.result\(b\)\), got BatchResult$"):
        fl.follower_metrics(batch)
    assert set(fl.follower_metrics(batch.result(0))) == {"F1", "F2", "F3", "F4"}


def test_the_time_of_a_stopped_run_is_that_of_its_first_failed_state():
    # SimulationDiverged.time is when the run stopped (the step that failed its check), as
    # the kernel computes sample times (step * dt): not the last valid state's time, one
    # step earlier; the recorded part ends at or before that
    sc = fl.load_scenario("line-pid").replace(duration=5.0, dt=0.025)
    for f in sc.followers:
        sc = sc.with_follower(f.name, controller=fl.PID(variant="printed"))
    for every in (1, 4):
        with pytest.raises(fl.SimulationDiverged) as info:
            fl.simulate(sc, record_every=every)
        stop, t = info.value, info.value.partial.t
        step = round(stop.time / sc.dt)
        assert stop.time == step * sc.dt and f"t = {stop.time:.4g} s" in str(stop)
        assert t[-1] == (step - 1) // every * every * sc.dt < stop.time


def test_memory_limit_may_be_a_numpy_integer():
    sc = fl.load_scenario("line-pid").replace(duration=0.5)
    assert fl.simulate(sc, memory_limit=np.int64(10 ** 9)).t[-1] == 0.5


@pytest.mark.parametrize("kwargs, field", [
    ({"t_eval": []}, "t_eval"),                 # was an AttributeError
    ({"t_eval": [0.0, NAN]}, "t_eval"),         # NaN was dropped: one sample came back
    ({"t_eval": [0.0, 5.0]}, "t_eval"),
    ({"t_eval": [0.1, 0.0]}, "t_eval"),
    ({"rtol": NAN}, "rtol"),                    # was "robot 'leader' stopped at t = nan s"
    ({"atol": 0.0}, "atol"),
])
def test_solve_ivp_reference_refuses_bad_times_and_tolerances(kwargs, field):
    with pytest.raises(fl.ParameterError, match=f"^{field} must"):
        fl.solve_ivp_reference(fl.load_scenario("line-pid").replace(duration=0.2), **kwargs)


def test_solve_ivp_reference_counts_evaluations_in_any_integer():
    sc = fl.load_scenario("line-pid").replace(duration=0.2)
    t, _ = fl.solve_ivp_reference(sc, max_evaluations=np.int64(10 ** 6))  # was refused
    assert t[-1] == 0.2
    with pytest.raises(fl.SimulationDiverged, match="10 right-hand-side evaluations"):
        fl.solve_ivp_reference(sc, max_evaluations=np.int32(10))
    for bad in (0, True, 1.5, "10", np.float64(10.0)):   # were ScenarioErrors
        with pytest.raises(fl.ParameterError,
                           match=r"^max_evaluations must be an integer >= 1") as info:
            fl.solve_ivp_reference(sc, max_evaluations=bad)
        assert not isinstance(info.value, fl.ScenarioError)


def test_solve_ivp_reference_names_no_robot_when_the_integration_stops():
    from scipy.integrate import RK45

    class Failing(RK45):
        def _step_impl(self):
            return False, "a step that fails"

    sc = fl.load_scenario("line-pid").replace(duration=0.2)
    for kwargs, why in (({"max_evaluations": 10}, "integration stopped at t = "),
                        ({"method": Failing}, "integration failed: a step that fails")):
        with pytest.raises(fl.SimulationDiverged) as info:   # robot was "?"
            fl.solve_ivp_reference(sc, **kwargs)
        assert info.value.robot is None and str(info.value).startswith(
            f"scenario 'line-pid': solve_ivp: {why}"), str(info.value)


def test_solve_ivp_reference_refuses_an_unknown_method_and_runs_the_implicit_ones():
    sc = fl.load_scenario("line-pid").replace(duration=0.2)
    for bad in ("foo", None, 5, int):   # were scipy's ValueError listing its classes
        with pytest.raises(fl.ParameterError, match="^method must be one of RK23, .*LSODA"):
            fl.solve_ivp_reference(sc, method=bad)
    _, poses = fl.solve_ivp_reference(sc)
    for method in ("Radau", "BDF"):      # were numba's TypingError (a strided column)
        np.testing.assert_allclose(fl.solve_ivp_reference(sc, method=method)[1], poses,
                                   atol=1e-6)


def test_solve_ivp_reference_takes_recorded_times_that_pass_the_end_by_a_rounding():
    sc = fl.load_scenario("line-pid").replace(duration=0.3, dt=0.1)
    times = np.arange(4) * 0.1                  # 0.30000000000000004 > 0.3
    t, poses = fl.solve_ivp_reference(sc, times)
    assert t[-1] == 0.3 and poses.shape == (4, 5, 3)


def test_a_run_stopped_at_its_first_step_plots_empty_axes():
    spec = fl.load_scenario("line-pid").to_dict()
    spec.update(duration=1.0, c=1e-9)
    with pytest.raises(fl.SimulationDiverged) as info:
        fl.simulate(spec)
    assert info.value.partial.t.size == 0
    info.value.partial.plot("paths")            # was: range() arg 3 must not be zero


def test_plot_arguments_are_checked(line_run):
    for bad in (-1.0, math.inf, NAN, "1"):      # inf was an OverflowError
        with pytest.raises(fl.ParameterError, match="^glyph_every must"):
            line_run.plot("paths", glyph_every=bad)
    line_run.plot("paths", robots="F1")         # one name, not the robots 'F' and '1'
    line_run.plot("velocities", robots="F1")
    # the leader's index - 1 is -1: it plotted the last follower's errors as "leader"
    with pytest.raises(fl.ScenarioError, match="^followers must name followers"):
        line_run.plot("errors", followers=["leader"])


def test_convergence_summary_gives_one_slot_one_bearing_band():
    # -pi/2 and 3 pi/2 are one slot: the band is on the representative in [0, 2 pi), as
    # follower_metrics has it (convergence_summary used the stored value: 5.84 s vs 4.147 s)
    times = []
    for phi_d in (-math.pi / 2, 3 * math.pi / 2):
        sc = fl.load_scenario("line-pid").replace(duration=10.0).with_follower("F1",
                                                                               phi_d=phi_d)
        r = fl.simulate(sc)
        times.append(fl.signals.convergence_summary(r)["F1"]["t_phi"])
        assert times[-1] == fl.follower_metrics(r)["F1"]["bearing"]["convergence_time"]
    assert times[0] == times[1]
    with pytest.raises(fl.ParameterError, match="^band_v must"):
        fl.signals.convergence_summary(r, band_v=0.0)


def test_to_csv_into_a_missing_folder_names_it(line_run, tmp_path):
    with pytest.raises(ValueError, match="does not exist") as info:
        line_run.to_csv(tmp_path / "nope" / "out.csv")
    assert ".tmp" not in str(info.value)  # was the FileNotFoundError of its temporary file


# --- metrics: the chattering measures and the bearing band (round 4) ---------------------

T5 = np.linspace(0.0, 1.0, 5)
W5 = np.array([0.0, 1.0, 0.0, 1.0, 0.0])


@pytest.mark.parametrize("call, field", [
    (lambda: fl.metrics.chatters(T5, ["0", "1", "0", "1", "0"]), "w"),
    (lambda: fl.metrics.chatters(T5, [0.0, 1.0, NAN, 1.0, 0.0]), "w"),
    (lambda: fl.metrics.chatters(T5, W5, reference=NAN), "reference"),
    (lambda: fl.metrics.chatters(T5, W5, reference="0"), "reference"),
    (lambda: fl.metrics.chatters(T5, W5, window=(0.0,)), "window"),
    (lambda: fl.metrics.chatters(T5, W5, window="ab"), "window"),
    (lambda: fl.metrics.chatters(T5, W5, window=(None, None)), "window"),
    (lambda: fl.metrics.chatters(T5, W5, rel_threshold=NAN), "rel_threshold"),
    (lambda: fl.metrics.chatters(T5, W5, abs_threshold=-1.0), "abs_threshold"),
    (lambda: fl.metrics.chattering(T5, W5, rel_threshold=NAN), "rel_threshold"),
    (lambda: fl.metrics.chattering(T5, W5, abs_threshold="1"), "abs_threshold"),
    (lambda: fl.metrics.bearing_band_reference(None), "phi_d"),
    (lambda: fl.metrics.bearing_band_reference("1"), "phi_d"),
    (lambda: fl.metrics.bearing_band_reference(True), "phi_d"),
    (lambda: geo.separation_bearing(np.zeros((4, 3)), np.ones((4, 3)), np.array([0.1, 0.2])),
     "c"),
])
def test_chattering_measures_and_band_refuse_bad_input_by_name(call, field):
    """A NaN threshold counted no reversal at all, a string signal was read as numbers, a
    window of the wrong length was an IndexError, ``bearing_band_reference(None)`` a
    TypeError and ``"1"`` an angle; offsets that do not broadcast were numba's
    "unable to broadcast argument 1"."""
    with pytest.raises(fl.ParameterError, match=field):
        call()


def test_chatters_takes_numpy_integers_and_counts_as_before():
    """A numpy integer ``min_reversals`` was refused; the count itself is unchanged: the
    zigzag ``0, 1, 0, 1, 0`` reverses its slope three times, 0.25 s apart, so with
    ``max_gap`` 0.3 s the three form one burst."""
    got = fl.metrics.chatters(T5, W5, min_reversals=np.int64(3), max_gap=0.3)
    assert got["reversals"] == 3 and got["burst"] == 3 and got["chatters"]
    assert not fl.metrics.chatters(T5, W5, min_reversals=np.int64(4), max_gap=0.3)["chatters"]


# --- round 4: plotting, the interactive layer ----------------------------------------------

@pytest.fixture(scope="module")
def empty_run():
    spec = fl.load_scenario("line-pid").to_dict()
    spec.update(duration=1.0, c=1e-9)
    with pytest.raises(fl.SimulationDiverged) as info:
        fl.simulate(spec)
    return info.value.partial


@pytest.fixture()
def mpl_axes():
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    yield ax
    plt.close("all")


def _plotting_calls(run, ax):
    from formation_lib import plotting as P

    return [
        (lambda: P.plot_paths(None), "result"),              # were AttributeErrors
        (lambda: P.plot_velocities("run"), "result"),
        (lambda: P.plot_errors(3), "result"),
        (lambda: P.formation_velocity(None, "F1"), "result"),
        (lambda: P.formation_velocity(run, 1), "follower"),  # a TypeError
        (lambda: P.plot_paths(run, robots=5), "robots"),     # 'int' object is not iterable
        (lambda: P.plot_paths(run, robots=[]), "robots"),    # an empty figure
        (lambda: P.plot_velocities(run, robots=["leader"], include_leader=False), "robots"),
        (lambda: P.plot_errors(run, followers=[]), "followers"),
        (lambda: P.plot_velocities(run, axes=ax), "axes"),   # an IndexError
        (lambda: P.plot_errors(run, axes=[ax]), "axes"),
        (lambda: P.plot_paths(run, ax=[]), "ax"),
        (lambda: P.plot_paths(run, ax="a"), "ax"),           # an AttributeError
        (lambda: P.plot_paths(run, figsize=(-1.0, 2.0)), "figsize width"),
        (lambda: P.plot_paths(run, figsize="a"), "figsize"),
        (lambda: run.plot(["paths"]), "layout"),             # unhashable
        (lambda: P.robot_style(["F1"]), "name"),
        (lambda: P.robot_style("F9", 1.5), "index"),         # tuple indices must be integers
        (lambda: P.robot_color("F9", None), "index"),
        (lambda: P.draw_robot(ax, (0.0, 0.0)), "pose"),      # not enough values to unpack
        (lambda: P.draw_robot(ax, "abc"), "pose"),
        (lambda: P.draw_robot(ax, (NAN, 0.0, 0.0)), "pose"),  # drawn as nothing
        (lambda: P.draw_robot(ax, P_L, c=NAN), "c"),
        (lambda: P.draw_robot(ax, P_L, size=-1.0), "size"),
        (lambda: P.draw_robot(ax, P_L, alpha=2.0), "alpha"),  # matplotlib's ValueError
        (lambda: P.robot_glyph([0.0, 0.0]), "poses"),        # an IndexError
        (lambda: P.robot_glyph([]), "poses"),
        (lambda: P.robot_glyph(np.zeros((2, 2, 3))), "poses"),
        (lambda: P.robot_glyph([NAN, 0.0, 0.0]), "poses"),   # a NaN triangle
        (lambda: P.robot_glyph(P_L, size="1"), "size"),      # UFuncTypeError
        (lambda: P.decimate_envelope(np.arange(5000.0), np.arange(4000.0)), "t and y"),
        (lambda: P.decimate_envelope(np.arange(5.0), np.arange(4.0)), "t and y"),  # returned
        (lambda: P.decimate_envelope(np.arange(50.0), np.zeros((50, 2))), "y"),
        (lambda: P.decimate_envelope(["a"] * 5, np.arange(5.0)), "t"),
        (lambda: P.decimate_envelope(1.0, 2.0), "t"),        # len() of unsized object
        (lambda: P.decimate_envelope(np.arange(5.0), np.arange(5.0), NAN), "max_points"),
        (lambda: P.decimate_envelope(np.arange(5.0), np.arange(5.0), None), "max_points"),
    ]


@pytest.mark.parametrize("case", range(37))
def test_plotting_refuses_bad_input_naming_it(case, line_run, mpl_axes):
    call, field = _plotting_calls(line_run, mpl_axes)[case]
    with pytest.raises(fl.ParameterError, match=f"^{field} must"):
        call()


def _interactive_calls(run, empty):
    from formation_lib import interactive as I
    from formation_lib.interactive import exercises as X
    from formation_lib.interactive.live_figure import LiveFigure

    sc = run.scenario
    return [
        (lambda: I.resolve_targets("line-pid"), "scenario"),   # an AttributeError
        (lambda: I.resolve_targets(sc, 5), "followers"),      # not iterable
        (lambda: I.resolve_targets(sc, [["F1"]]), "followers: no follower named"),  # unhashable
        (lambda: I.build_scenario(sc, None), "values"),       # not iterable
        (lambda: I.slider_bounds("kp", NAN, 1.0, 0.1, 0.5), "lo"),   # came back (nan, 1)
        (lambda: I.slider_bounds("kp", "0", 1.0, 0.1, 0.5), "lo"),
        (lambda: I.control_help(["k"], "pid"), "key"),
        (lambda: I.Binding(("a",), ["set"]), "binding op"),
        (lambda: I.apply_values({}, [I.Control("a", "a", "float", 1.0,
                                               bindings=(I.Binding(("x", "y")),))],
                                {"a": 1.0}), "binding path of 'a'"),   # a KeyError
        (lambda: I.metrics_html(run, note=5), "note"),
        (lambda: I.formation_warning(None), "result"),
        (lambda: I.formation_warning(empty), "result"),       # an IndexError
        (lambda: I.PanelModel(sc, dpi=0), "dpi"),             # matplotlib's ValueError
        (lambda: I.PanelModel(sc, figsize=(-1.0, 2.0)), "figsize width"),
        (lambda: LiveFigure(layout=["x"]), "layout"),
        (lambda: LiveFigure(dpi=NAN), "dpi"),
        (lambda: LiveFigure(glyph_every=math.inf), "glyph_every"),  # an OverflowError
        (lambda: LiveFigure(max_points=0), "max_points"),     # a ZeroDivisionError
        (lambda: LiveFigure(max_points=NAN), "max_points"),
        (lambda: LiveFigure(shrink="a"), "shrink"),
        (lambda: LiveFigure().draw(None), "result"),
        (lambda: LiveFigure().to_png(20), "compress_level"),  # PIL's OSError
        (lambda: I.gain_scrub(sc, ["kp"], [1.0]), "gain"),
        (lambda: I.gain_scrub(sc, "kp", None), "values"),     # has no len()
        (lambda: I.gain_scrub(sc, "kp", 5), "values"),
        (lambda: I.gain_scrub(sc, "kp", [1.0], base_values=[1]), "base_values"),
        (lambda: I.gain_scrub(sc, "kp", [1.0], fps=0), "fps"),  # a ZeroDivisionError
        (lambda: I.formation_animation(None), "result"),
        (lambda: I.formation_animation(empty), "result"),     # zero-size array to reduction
        (lambda: I.formation_animation(run, n_frames="3"), "n_frames"),
        (lambda: I.formation_animation(run, n_frames=2.5), "n_frames"),
        (lambda: I.formation_animation(run, n_frames=2, trail=NAN), "trail"),
        (lambda: I.formation_animation(run, n_frames=2, fps=0), "fps"),
        (lambda: I.formation_animation(run, n_frames=2, dpi=0), "dpi"),
        (lambda: I.format_number("a"), "x"),                  # must be real number, not str
        (lambda: I.format_number(np.array([1.0])), "x"),
        (lambda: I.format_number(1.5, -1), "digits"),         # missing precision
        (lambda: I.stable_format("a", ".2f"), "x"),
        (lambda: I.stable_format(1.0, "zz"), "spec"),         # Unknown format code
        (lambda: I.bounded_by("a", 1.0), "value"),
        (lambda: I.lower_bound(1e308, 12), "value"),          # an OverflowError
        (lambda: I.listing(None), "items"),
        (lambda: I.listing("abc"), "items"),                  # "a, b and c"
        (lambda: I.scenario_markdown("line-pid", notes=5), "notes"),
        (lambda: I.scenario_markdown("line-pid", notes="abc"), "notes"),  # none shown
        (lambda: I.glue_shown("x", 1.0, 5), "spec"),          # not subscriptable
        (lambda: X.exercise_scenario(None, ["line"]), "path"),
        (lambda: X.backstepping_lyapunov("1", 1.0), "k2"),
        (lambda: X.backstepping_lyapunov(1.0, math.inf), "k3"),
        (lambda: X.check_law(lambda *a: ((0.0, 0.0), ()), tolerance="1"), "tolerance"),
        (lambda: X.check_law(lambda *a: ((0.0, 0.0), ()), tolerance=math.inf), "tolerance"),
    ]


@pytest.mark.parametrize("case", range(51))
def test_the_interactive_layer_refuses_bad_input_naming_it(case, line_run, empty_run):
    call, field = _interactive_calls(line_run, empty_run)[case]
    with pytest.raises(fl.ParameterError, match=f"^{field}" if ":" in field else f"^{field} must"):
        call()


def test_numpy_integers_and_many_frames_are_taken_and_valid_input_still_draws(line_run,
                                                                               mpl_axes):
    from formation_lib import interactive as I
    from formation_lib import plotting as P

    assert I.lower_bound(1.2851, np.int64(2)) == 1.28       # np.int64 was refused
    assert I.format_number(np.float32(1.5), np.int64(3)) == "1.5"
    short = fl.simulate(fl.load_scenario("line-pid").replace(duration=0.02, dt=0.01))
    # 10 ** 12 frames was a MemoryError: more frames than samples show each sample once
    assert I.count_frames(I.formation_animation(short, n_frames=10 ** 12, dpi=20,
                                                figsize=(2.0, 2.0))) == 3
    out = I.run_values(line_run.scenario, None)             # a slider panel's values
    assert not out.ok and out.message.startswith("invalid value: values must be a mapping")
    P.plot_velocities(line_run, axes=np.array([mpl_axes, mpl_axes]))   # still drawn
    assert P.robot_style("F9", np.int64(7)) == P.robot_style("F9", 1)
    assert P.robot_glyph(np.zeros((0, 3))).shape == (0, 3, 2)
    t, y = P.decimate_envelope(np.arange(5000.0), np.arange(5000.0), np.int64(100))
    assert len(t) == len(y) < 5000


# --- leftovers of round 4 ------------------------------------------------------------------

def test_round_four_leftovers_refuse_bad_input_by_name():
    """``convergence_summary(None)`` was an AttributeError, ``rounded("a", 2)`` and
    ``count_frames(None)`` bare TypeErrors."""
    from formation_lib.interactive.animation import count_frames
    from formation_lib.interactive.display import rounded
    from formation_lib.signals import convergence_summary

    for call, field in ((lambda: convergence_summary(None), "result"),
                        (lambda: rounded("a", 2), "x"),
                        (lambda: rounded(1.0, 2.5), "decimals"),
                        (lambda: count_frames(None), "html_text")):
        with pytest.raises(fl.ParameterError, match=field):
            call()
    assert rounded(np.float64(-1e-12), np.int64(3)) == 0.0


def test_a_valid_range_holds_no_nan_or_infinity():
    """``ValidRange.contains(nan)`` was True (every comparison with NaN is false, so no
    bound refused it), though the validators behind a range refuse NaN and infinities."""
    from formation_lib.interactive.params import ValidRange

    for rng in (ValidRange(), ValidRange(low=0.0, low_open=True), ValidRange(high=1.0)):
        assert not rng.contains(NAN)
        assert not rng.contains(math.inf) and not rng.contains(-math.inf)
    assert ValidRange(low=0.0, low_open=True).contains(0.5)
    assert not ValidRange(low=0.0, low_open=True).contains(0.0)


def test_check_law_takes_one_path_by_its_name():
    """``paths="line"`` was read letter by letter ("path must be one of" for "l")."""
    from formation_lib.interactive import exercises as X

    check = X.check_law(lambda *a: ((0.0, 0.0), ()), paths="line", duration=0.2)
    assert len(check.paths) == 1


# --- round 5: files, the command line's helpers, serve, the thesis layer ------------------

def test_load_scenario_names_a_folder_a_long_name_and_no_name(tmp_path):
    """A folder was "neither a built-in name nor an existing file", a name over the file
    system's limit a bare OSError (about the built-ins' folder), ``None`` or ``3`` looked
    up as the names "None" and "3"; a numpy ``max_bytes`` was refused."""
    (tmp_path / "folder").mkdir()
    with pytest.raises(fl.ScenarioError, match="is a folder; give a TOML or JSON file"):
        fl.load_scenario(tmp_path / "folder")
    with pytest.raises(fl.ScenarioError, match="cannot use it as a file name"):
        fl.load_scenario("x" * 5000)
    for value in (None, 3, [1]):
        with pytest.raises(fl.ScenarioError, match="^name_or_path must be a built-in name"):
            fl.load_scenario(value)
    path = tmp_path / "sc ü.json"
    path.write_text(fl.load_scenario("line-pid").to_json())
    assert fl.load_scenario(os.fsencode(path)).name == "line-pid"
    assert fl.load_scenario(path, max_bytes=np.int64(100_000)).name == "line-pid"


def test_to_json_refuses_an_indent_that_is_no_count():
    sc = fl.load_scenario("line-pid")
    for indent in (1.5, -1, True, "x"):  # 1.5 was a bare TypeError, -1 and "x" taken
        with pytest.raises(fl.ParameterError, match="^indent must be None or an integer"):
            sc.to_json(indent=indent)
    assert sc.to_json(indent=np.int64(2)) == sc.to_json()


def test_an_output_path_that_is_no_path_is_named(line_run, tmp_path):
    """``to_csv(None)`` was a bare TypeError, a NUL byte a bare "embedded null byte"."""
    for path, match in ((None, "^path must be a file path"), (3, "^path must be a file path"),
                        (str(tmp_path / "a\0b.csv"), "cannot hold a NUL byte")):
        with pytest.raises(fl.ParameterError, match=match):
            line_run.to_csv(path)
    line_run.to_csv(os.fsencode(tmp_path / "bytes.csv"))  # was a TypeError after the check
    assert (tmp_path / "bytes.csv").read_text().startswith("t,robot")


def test_make_server_refuses_no_port_no_host_and_no_folder(tmp_path):
    """``port=True`` listened on port 1, a numpy port was refused, ``directory=None`` was a
    bare TypeError, ``""`` served the current folder."""
    from formation_lib import serve

    (tmp_path / "index.html").write_text("<p>book</p>")
    for kwargs, match in ((dict(port=True), "^port must be"), (dict(host=3), "^host must be"),
                          (dict(directory=None), "^directory must be a folder path"),
                          (dict(directory=""), "an empty path would serve")):
        with pytest.raises(ValueError, match=match):
            serve.make_server(**{"directory": tmp_path, "port": 0, **kwargs})
    server = serve.make_server(tmp_path, port=np.int64(0))
    server.server_close()


def test_serve_main_returns_the_status_of_a_usage_error(capsys):
    """``serve.main(["--port", "x"])`` raised SystemExit instead of returning 2."""
    from formation_lib import serve

    assert serve.main(["--port", "x"]) == 2
    assert "invalid int value" in capsys.readouterr().err
    assert serve.main(["--help"]) == 0


def test_reproduce_names_its_file_and_folder_arguments(tmp_path):
    """``figure_filename(0)`` was "fig-4.00.png", ``("4.1")`` and ``table_filename(None)``
    a bare error or "table-None.csv", ``foreign_files(None)`` a TypeError, a NUL byte or
    an overlong folder name a bare ValueError or OSError."""
    from formation_lib.thesis import reproduce as R

    for number in (0, 34, "4.1", None, True, 4.5):
        with pytest.raises(fl.ParameterError, match="^number must be a thesis figure 1-33"):
            R.figure_filename(number)
    for number in (None, 4.1, "9.9", ""):
        with pytest.raises(fl.ParameterError, match=r"^number must be one of \('4.1'"):
            R.table_filename(number)
    assert R.figure_filename(np.int64(7)) == "fig-4.07.png"
    with pytest.raises(fl.ParameterError, match="^out_dir must be a folder path"):
        R.foreign_files(None)
    for out, match in (("a\0b", "NUL byte"), ("x" * 300, "cannot use it as a folder name")):
        with pytest.raises(fl.ParameterError, match=match):
            R.reproduce(tmp_path / out, progress=False)


def test_thesis_helpers_name_arguments_that_are_no_numbers():
    """Each was a bare TypeError or ValueError ("'>' not supported", "not enough values
    to unpack", "Unknown format code"), or took ``point="x"`` as the axle."""
    from formation_lib import thesis as T
    from formation_lib.thesis import ch4_claims as C4

    r = fl.simulate(fl.load_scenario("line-pid").replace(duration=0.5))
    cases = [(lambda: T.format_value("x"), "^value must be a number"),
             (lambda: T.format_value(1.0, spec="q"), "^spec 'q' is no format"),
             (lambda: T.format_value(1.0, spec=3), "^spec must be"),
             (lambda: T.format_seconds("1"), "^t must be a number"),
             (lambda: T.fingerprint([]), "^values must be the four indices"),
             (lambda: T.fingerprint(["1", 2, 3, 4]), "^values must be four numbers"),
             (lambda: C4.factor_off(None), "^ratio must be > 0"),
             (lambda: T.input_settling(r, band="x"), "^band must be a number"),
             (lambda: T.thesis_consistency(horizon="x"), "^horizon must be a number"),
             (lambda: C4.matching_bearings("1", 1.0, 1.0, 0.1), "^sigma_d must be a number"),
             (lambda: T.circle_follower_inputs(1.5, "2", 1.0, 1.0, 0.1), "^phi_d must be"),
             (lambda: T.initial_errors("analysis-fixed", point="x"), "^point must be one of")]
    for call, match in cases:
        with pytest.raises(fl.ParameterError, match=match):
            call()
    assert T.format_value(np.float64(0.123456)) == "0.1235"
    assert T.format_seconds(np.float32(1.5)) == "1.50 s"
    assert T.fingerprint([1.0, 2.0, 1.0, 2.0]) == {"amplitude": 1.0, "t_square": 2.0,
                                                   "t_abs": 2.0}
