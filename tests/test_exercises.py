"""The chapter-3 exercise check: it passes the reference laws and catches wrong ones.

The reference laws are written here independently of the kernel, with the public
geometry and model functions, as a reader would write them.
"""

from __future__ import annotations

import numpy as np
import pytest

import formation_lib as fl
from formation_lib import geometry, kinematics, model
from formation_lib.interactive.exercises import (
    PATHS,
    backstepping_lyapunov,
    check_law,
    exercise_scenario,
)

pytestmark = pytest.mark.slow   # each check integrates two 10 s runs in Python


def ism_law(t, pose_f, pose_l, u_l, z_d, c, state, lam=1.0, k=7.0, eps=0.01,
            printed_gain=False):
    sigma, phi = geometry.separation_bearing(pose_l, pose_f, c)
    e = np.array([z_d[0] - sigma, geometry.wrap_angle(z_d[1] - phi)])
    S = e + lam * np.asarray(state)
    switching = np.clip(S / eps, -1.0, 1.0)
    if printed_gain:                      # K = [[k, 0], [k, 0]], as printed after (3.18)
        switching = np.array([switching[0], switching[0]])
    gamma = geometry.relative_orientation(phi, pose_l[2], pose_f[2])
    u_f = model.F_inverse(sigma, gamma, c) @ (lam * e + k * switching)
    return u_f, e


def pi_law(t, pose_f, pose_l, u_l, z_d, c, state, kp=2.0, ki=4.0, sign=-1.0):
    E = np.array(geometry.leader_frame_errors(pose_l, pose_f, z_d[0], z_d[1], c))
    th = pose_l[2]
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    J = np.array([[0.0, -1.0], [1.0, 0.0]])
    P_d_dot = (u_l[0] * np.array([np.cos(th), np.sin(th)])
               + u_l[1] * z_d[0] * np.array([-np.sin(z_d[1] + th), np.cos(z_d[1] + th)]))
    cmd = P_d_dot + R @ (sign * (kp * E + ki * np.asarray(state)) + u_l[1] * J @ E)
    return kinematics.inverse_velocity_map(pose_f[2], c) @ cmd, E


def bs_law(t, pose_f, pose_l, u_l, z_d, c, state, k1=10.0, k2=2.0, k3=1.0, sign3=1.0):
    x, y, th = geometry.follower_frame_errors(pose_l, pose_f, z_d[0], z_d[1], c,
                                              theta_d=state[0])
    alpha = pose_l[2] - pose_f[2]
    (v_l, w_l), (sd, pd) = u_l, z_d
    ff = v_l * np.sin(alpha) + sd * w_l * np.cos(pd + alpha)
    v = k1 * x + v_l * np.cos(alpha) - sd * w_l * np.sin(pd + alpha)
    w = (ff + k2 * y + sign3 * k3 * th) / c
    return (v, w), [(ff + 2.0 * k2 * y) / c]


def test_scenario_of_the_check():
    sc = fl.scenario_from_dict(exercise_scenario(fl.FunctionLaw(bs_law, states=("t",)),
                                                 "circle"))
    assert sc.leader.motion.spec()["omega"] == PATHS["circle"][1]
    with pytest.raises(fl.ParameterError, match="path"):
        exercise_scenario(fl.FunctionLaw(bs_law), "square")


def test_reference_laws_pass():
    checks = [check_law(ism_law, name="ISM", states=("I_sigma", "I_phi")),
              check_law(pi_law, name="PI", states=("I_tau", "I_v")),
              check_law(bs_law, name="BS", states=("theta_d",),
                        lyapunov=backstepping_lyapunov(2.0, 1.0))]
    for check in checks:
        assert check.passed, check.report()
        assert "all checks hold" in check.report()
    bs = checks[2]
    assert all(p.V_nonincreasing for p in bs.paths)


def test_wrong_laws_fail_where_the_analysis_says():
    # the printed gain matrix: no switching on the bearing channel, it drifts on the circle
    ism = check_law(lambda *a: ism_law(*a, printed_gain=True), name="ISM printed K",
                    states=("I_sigma", "I_phi"))
    assert not ism.passed
    assert not {p.path: p for p in ism.paths}["circle"].converged
    # the printed sign: positive feedback, diverges on both paths
    pid = check_law(lambda *a: pi_law(*a, sign=1.0), name="PI +", states=("I_tau", "I_v"))
    assert not any(p.converged for p in pid.paths)
    # a sign slip on k3: the heading error grows and V increases
    bs = check_law(lambda *a: bs_law(*a, sign3=-1.0), name="BS -k3", states=("theta_d",),
                   lyapunov=backstepping_lyapunov(2.0, 1.0))
    assert not bs.passed
    assert any(p.V_nonincreasing is False for p in bs.paths)
    assert "some checks fail" in bs.report()


def test_check_refuses_bad_input():
    with pytest.raises(fl.ParameterError, match="function"):
        check_law(3.0)
    with pytest.raises(fl.ParameterError, match="tolerance"):
        check_law(bs_law, tolerance=0.0)
    with pytest.raises(fl.ParameterError, match="k2"):
        backstepping_lyapunov(0.0, 1.0)


def _slow_proportional(t, pose_f, pose_l, u_l, z_d, c, state, k=0.3):
    """Front-point P law: the error obeys e_dot = -k e exactly, so it converges, slowly."""
    P_d = geometry.desired_point(pose_l, *z_d)
    P_f = kinematics.front_point(pose_f, c)
    th_l = pose_l[2]
    P_d_dot = (u_l[0] * np.array([np.cos(th_l), np.sin(th_l)])
               + u_l[1] * z_d[0] * np.array([-np.sin(z_d[1] + th_l), np.cos(z_d[1] + th_l)]))
    return kinematics.inverse_velocity_map(pose_f[2], c) @ (P_d_dot + k * (P_d - P_f)), ()


def test_slow_but_convergent_law_is_reported_as_measured():
    k = 0.3
    short = check_law(_slow_proportional, name="slow P", paths=("line",), duration=10.0, dt=0.01)
    (line,) = short.paths
    assert not short.passed and line.diverged is None
    # independent reason it is outside the band: |P_d - P_f| = |e(0)| exp(-k t) exactly
    r = line.result
    gap = np.hypot(*(r["F"].desired_point - r["F"].front_point).T)
    np.testing.assert_allclose(gap[-1], gap[0] * np.exp(-k * r.t[-1]), rtol=1e-6)
    assert gap[-1] > 1e-3
    text = short.report()
    assert "converge" not in text.lower()
    assert "not inside the +-0.001 band over the last second of the 10 s run" in text
    assert f"|e_sigma| = {line.final_error[0]:.1e} m" in text
    # the same law, given the time it needs (|e(0)| exp(-12) < 1e-3), is inside the band
    long = check_law(_slow_proportional, name="slow P", paths=("line",), duration=40.0,
                     dt=0.01)
    assert long.passed and "both errors inside the +-0.001 band" in long.report()
