"""Unicycle kinematics: closed forms, the exact step, the front point, angle wrapping.

Every expected value here comes from a closed form or from an integrator written
in this file; no number is copied from a run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import formation_lib as fl
from formation_lib import kinematics as kin
from formation_lib.geometry import wrap_angle

EPS = np.finfo(float).eps


def _leader_only(v: float, omega: float, pose, duration: float = 10.0, dt: float = 1e-3):
    return fl.scenario_from_dict({
        "name": "leader-only", "duration": duration, "dt": dt, "c": 0.1,
        "leader": {"pose": list(pose), "motion": {"kind": "constant", "v": v, "omega": omega}},
        "followers": [],
    })


def _closed_form(pose0, v, omega, t):
    """Pose under constant (v, omega): an arc of radius v/omega (or a segment)."""
    x0, y0, th0 = pose0
    th = th0 + omega * t
    if omega == 0.0:
        return np.stack([x0 + v * t * np.cos(th0), y0 + v * t * np.sin(th0), th], -1)
    R = v / omega
    return np.stack([x0 + R * (np.sin(th) - np.sin(th0)),
                     y0 - R * (np.cos(th) - np.cos(th0)), th], -1)


def _rk4(pose, u, dt, n):
    """Classical RK4 on the unicycle with ``n`` sub-steps (written here, independent)."""
    p = np.array(pose, dtype=float)
    v, w = u
    h = dt / n

    def f(q):
        return np.array([v * math.cos(q[2]), v * math.sin(q[2]), w])

    for _ in range(n):
        k1 = f(p)
        k2 = f(p + 0.5 * h * k1)
        k3 = f(p + 0.5 * h * k2)
        k4 = f(p + h * k3)
        p = p + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return p


def _simpson_bound(v, w, T, h):
    """Global error bound of RK4 on the unicycle with constant inputs.

    theta_dot = omega is integrated exactly; x_dot = v cos(theta0 + omega t) is an
    explicit function of t, for which one RK4 step *is* Simpson's rule: local error
    h^5/2880 max|f''''| = h^5 v omega^4 / 2880, so globally T h^4 |v| omega^4 / 2880.
    """
    return T * h ** 4 * abs(v) * w ** 4 / 2880.0


@pytest.mark.parametrize("v, omega, pose0", [
    (2.0, 1.0, (0.0, 0.0, 0.0)),          # the thesis' circle (4.3, 4.5.1)
    (1.5, -0.7, (1.0, -2.0, 1.0)),        # clockwise, rotated start
    (0.5, 3.0, (-3.0, 4.0, -2.5)),        # tight circle, several laps
    (1.0, 0.0, (0.5, 0.5, 0.3)),          # straight line (the limit omega -> 0)
    (-1.0, 0.5, (0.0, 0.0, 2.0)),         # reversing
])
def test_leader_circle_matches_closed_form(v, omega, pose0):
    sc = _leader_only(v, omega, pose0)
    r = fl.simulate(sc)
    t = r.t
    assert np.allclose(t, np.arange(sc.n_steps + 1) * sc.dt, rtol=0, atol=1e-12)
    expected = _closed_form(pose0, v, omega, t)
    got = r["leader"].pose
    n = sc.n_steps
    scale = abs(v) * sc.duration + np.max(np.abs(pose0)) + 1.0
    # RK4 truncation (Simpson bound) + worst-case accumulation of one rounding per
    # step on quantities of size `scale` (n * eps * scale, times 4 for the four stages).
    tol = _simpson_bound(v, omega, sc.duration, sc.dt) + 4 * n * EPS * scale
    assert np.max(np.abs(got[:, :2] - expected[:, :2])) <= tol
    # heading: recorded wrapped to [-pi, pi), equal to theta0 + omega t modulo 2 pi
    assert np.all(got[:, 2] >= -np.pi) and np.all(got[:, 2] < np.pi)
    assert np.max(np.abs(wrap_angle(got[:, 2] - expected[:, 2]))) <= 4 * n * EPS * scale
    # inputs are the motion's constants
    assert np.all(r["leader"].input == np.array([v, omega]))
    if omega != 0.0:
        R = v / omega
        centre = np.array([pose0[0] - R * np.sin(pose0[2]), pose0[1] + R * np.cos(pose0[2])])
        radius = np.hypot(got[:, 0] - centre[0], got[:, 1] - centre[1])
        # the radius is v / omega at every sample (same tolerance as the positions)
        assert np.max(np.abs(radius - abs(R))) <= 2 * tol


_POSES = st.tuples(st.floats(-10, 10), st.floats(-10, 10), st.floats(-4, 4))
_INPUTS = st.tuples(st.floats(-3, 3), st.one_of(st.just(0.0), st.just(1e-12), st.floats(-5, 5)))
_DTS = st.sampled_from([1e-3, 0.05, 0.5, 1.0, 3.0])


@settings(max_examples=150, deadline=None)
@given(_POSES, _INPUTS, _DTS)
def test_exact_step_matches_fine_rk4(pose, u, dt):
    n = 400
    ref = _rk4(pose, u, dt, n)
    got = kin.exact_step(pose, u, dt)
    # Simpson bound of the reference + rounding of n steps on values of size `scale`
    scale = abs(u[0]) * dt + max(abs(p) for p in pose) + 1.0
    tol = _simpson_bound(u[0], u[1], dt, dt / n) + 8 * n * EPS * scale
    assert np.max(np.abs(got - ref)) <= tol


@settings(max_examples=150, deadline=None)
@given(_POSES, _INPUTS, st.floats(1e-4, 5.0), st.floats(1e-4, 5.0))
def test_exact_step_composes(pose, u, a, b):
    """The flow property: a step of a followed by a step of b equals one step of a + b."""
    two = kin.exact_step(kin.exact_step(pose, u, a), u, b)
    one = kin.exact_step(pose, u, a + b)
    scale = abs(u[0]) * (a + b) + max(abs(p) for p in pose) + abs(u[1]) * (a + b) + 1.0
    # a few roundings of quantities of size `scale` (sin, cos, products, sums)
    assert np.max(np.abs(two - one)) <= 64 * EPS * scale


def test_exact_step_halves_and_straight_line():
    pose = np.array([0.3, -0.2, 0.7])
    u = np.array([1.3, 0.8])
    half = kin.exact_step(kin.exact_step(pose, u, 0.25), u, 0.25)
    assert np.allclose(half, kin.exact_step(pose, u, 0.5), rtol=0, atol=1e-15)
    # omega = 0: a straight segment of length v dt along theta, exactly
    seg = kin.exact_step(pose, np.array([2.0, 0.0]), 0.5)
    assert np.allclose(seg, [0.3 + np.cos(0.7), -0.2 + np.sin(0.7), 0.7], rtol=0, atol=1e-15)


def test_exact_step_vectorised_and_integrate_constant():
    rng = np.random.default_rng(1)
    poses = rng.uniform(-2, 2, (50, 3))
    us = rng.uniform(-2, 2, (50, 2))
    batch = kin.exact_step(poses, us, 0.3)
    one_by_one = np.array([kin.exact_step(p, u, 0.3) for p, u in zip(poses, us)])
    assert np.array_equal(batch, one_by_one)
    t = np.linspace(0, 4, 9)
    traj = kin.integrate_constant(poses[0], us[0], t)
    assert traj.shape == (9, 3)
    assert np.allclose(traj, _closed_form(poses[0], us[0][0], us[0][1], t), rtol=0, atol=1e-13)


def test_exact_step_rejects_non_finite_dt():
    with pytest.raises(ValueError, match="dt"):
        kin.exact_step([0, 0, 0], [1, 1], float("nan"))


def test_unicycle_rhs_definition():
    pose = np.array([[1.0, 2.0, 0.3], [0.0, 0.0, -2.0]])
    u = np.array([[2.0, 0.5], [-1.0, 3.0]])
    rhs = kin.unicycle_rhs(pose, u)
    expected = np.stack([u[:, 0] * np.cos(pose[:, 2]), u[:, 0] * np.sin(pose[:, 2]), u[:, 1]], 1)
    assert np.array_equal(rhs, expected)


@settings(max_examples=100, deadline=None)
@given(_POSES, st.tuples(st.floats(-3, 3), st.floats(-5, 5)), st.floats(0.01, 1.0))
def test_front_point_velocity_is_derivative_of_front_point(pose, u, c):
    """M(theta, c) u is the time derivative of the front point along the exact motion."""
    pose = np.array(pose)
    u = np.array(u)
    h = 1e-5
    p_plus = kin.front_point(kin.exact_step(pose, u, h), c)
    p_minus = kin.front_point(kin.exact_step(pose, u, -h), c)
    fd = (p_plus - p_minus) / (2 * h)
    vel = kin.front_point_velocity(pose, u, c)
    # central difference: h^2/6 max|P'''| with |P'''| <= |v| w^2 + c |w|^3, plus the
    # rounding of positions of size ~(|pose| + c) divided by 2h
    bound = h ** 2 / 6 * (abs(u[0]) * u[1] ** 2 + c * abs(u[1]) ** 3) \
        + 8 * EPS * (np.max(np.abs(pose)) + c + 1.0) / (2 * h)
    assert np.max(np.abs(fd - vel)) <= bound
    assert np.allclose(kin.velocity_map(pose[2], c) @ u, vel, rtol=0, atol=1e-14)


@settings(max_examples=100, deadline=None)
@given(st.floats(-10, 10), st.floats(0.01, 2.0))
def test_velocity_map_inverse_and_determinant(theta, c):
    M = kin.velocity_map(theta, c)
    Minv = kin.inverse_velocity_map(theta, c)
    # |M| |M^-1| entries are <= (1 + c)(1 + 1/c); a 2x2 product rounds at most
    # 2 eps times the sum of |products| per entry
    bound = 4 * EPS * (np.abs(M) @ np.abs(Minv))
    assert np.all(np.abs(M @ Minv - np.eye(2)) <= bound + 1e-300)
    assert np.all(np.abs(Minv @ M - np.eye(2)) <= 4 * EPS * (np.abs(Minv) @ np.abs(M)) + 1e-300)
    assert abs(np.linalg.det(M) - c) <= 8 * EPS * (1 + c)


def test_constraint_residual_front_point_and_axle():
    rng = np.random.default_rng(2)
    th = rng.uniform(-np.pi, np.pi, 100)
    u = rng.uniform(-2, 2, (100, 2))
    c = 0.1
    pose = np.stack([np.zeros(100), np.zeros(100), th], 1)
    # the front point moves with M u and rotates with omega: residual with c vanishes
    fp = kin.front_point_velocity(pose, u, c)
    front = np.stack([fp[:, 0], fp[:, 1], u[:, 1]], 1)
    assert np.max(np.abs(kin.constraint_residual(front, th, c))) <= 1e-14
    # the axle centre satisfies the no-slip constraint (c = 0)
    axle = kin.unicycle_rhs(pose, u)
    assert np.max(np.abs(kin.constraint_residual(axle, th, 0.0))) <= 1e-14
    # the matrix printed as (1.7), [[cos, -sin], [sin, cos], [0, 1]], violates (1.6)
    printed = np.stack([np.cos(th) * u[:, 0] - np.sin(th) * u[:, 1],
                        np.sin(th) * u[:, 0] + np.cos(th) * u[:, 1], u[:, 1]], 1)
    res = kin.constraint_residual(printed, th, c)
    # its residual is omega (1 - c): nonzero whenever omega != 0
    assert np.allclose(res, u[:, 1] * (1 - c), rtol=0, atol=1e-14)


def test_front_point_and_velocity_map_reject_c_zero():
    with pytest.raises(ValueError, match=r"\bc\b"):
        kin.front_point([0.0, 0.0, 0.0], 0.0)
    with pytest.raises(fl.SingularConfiguration, match=r"\bc = 0\b"):
        kin.inverse_velocity_map(0.3, 0.0)


# ----------------------------------------------------------------------------- wrapping

_ADVERSARIAL = [0.0, -0.0, np.pi, -np.pi, 3 * np.pi, -3 * np.pi, 2 * np.pi, -2 * np.pi,
                np.nextafter(np.pi, 0.0), np.nextafter(np.pi, 4.0),
                np.nextafter(-np.pi, 0.0), np.nextafter(-np.pi, -4.0),
                -np.pi - 1e-17, np.pi + 1e-16, 1e6, -1e6, 5e-324, -5e-324, 1e15]


def _check_wrapped(a, w):
    assert -np.pi <= w < np.pi, (a, w)
    # congruent to a modulo 2 pi: the mod of a value of size |a| rounds at ~eps |a|
    k = (a - w) / (2 * np.pi)
    assert abs(k - round(k)) <= 4 * EPS * (abs(a) + np.pi) / (2 * np.pi) + 1e-15, (a, w)


@pytest.mark.parametrize("a", _ADVERSARIAL)
def test_wrap_angle_adversarial(a):
    _check_wrapped(a, float(wrap_angle(a)))


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e6, 1e6, allow_nan=False))
def test_wrap_angle_range(a):
    _check_wrapped(a, float(wrap_angle(a)))


def test_wrap_angle_vectorised_and_idempotent():
    a = np.linspace(-50, 50, 10001)
    w = wrap_angle(a)
    assert w.shape == a.shape
    assert np.all((w >= -np.pi) & (w < np.pi))
    assert np.array_equal(wrap_angle(w), w)
    # pi itself maps to -pi (the interval is closed on the left)
    assert wrap_angle(np.pi) == -np.pi
