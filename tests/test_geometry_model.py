"""Formation geometry and the separation-bearing model z_dot = F u_f + L u_l.

Checks: the definitions of sigma, phi, gamma and the error coordinates against
independent vector computations; F F^-1 = I and det F = c / sigma at random
points with rounding-error bounds; singular cases raise errors naming the
parameter; and, along simulated trajectories, the derivative of (sigma, phi)
taken from the poses equals the model's F u_f + L u_l.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import formation_lib as fl
from formation_lib import geometry as geo
from formation_lib import kinematics as kin
from formation_lib import model

BUILTIN_NAMES = tuple(fl.builtin_scenarios())

EPS = np.finfo(float).eps
TINY = 16 * np.finfo(float).tiny

_pose = st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-10, 10))


def _rot(th):
    return np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])


# --------------------------------------------------------------------------- geometry

@settings(max_examples=200, deadline=None)
@given(_pose, st.floats(0.05, 10.0), st.floats(-10, 10), st.floats(-10, 10),
       st.floats(0.01, 1.0))
def test_separation_bearing_round_trip(leader, sigma, phi, theta_f, c):
    """pose_from_separation_bearing is the inverse of separation_bearing."""
    fp = geo.pose_from_separation_bearing(leader, sigma, phi, theta_f, c)
    s, p = geo.separation_bearing(leader, fp, c)
    scale = max(abs(leader[0]), abs(leader[1])) + sigma + c
    # positions of size `scale` carry rounding ~eps*scale; sigma inherits it directly
    assert abs(s - sigma) <= 16 * EPS * scale
    # the bearing of a point at distance sigma moves by (position error) / sigma
    assert abs(geo.wrap_angle(p - phi)) <= 16 * EPS * (scale / sigma + abs(phi) + abs(leader[2]))
    assert -np.pi <= p < np.pi


@settings(max_examples=200, deadline=None)
@given(_pose, _pose, st.floats(0.01, 1.0))
def test_separation_bearing_definition(leader, follower, c):
    """sigma: leader axle centre to follower front point; phi in the leader's frame."""
    lp = np.array(leader)
    fp = np.array(follower)
    front = fp[:2] + c * np.array([np.cos(fp[2]), np.sin(fp[2])])
    rel = front - lp[:2]
    if np.hypot(*rel) < 1e-3:
        return  # singular configuration, tested separately
    s, p = geo.separation_bearing(lp, fp, c)
    # both sides subtract positions of size `scale`: absolute rounding ~eps * scale
    scale = np.max(np.abs(lp[:2])) + np.max(np.abs(fp[:2])) + c + 1.0
    assert abs(s - np.hypot(*rel)) <= 16 * EPS * scale
    # P_f = P_l + sigma (cos(phi + theta_l), sin(phi + theta_l)) up to the same rounding
    recon = lp[:2] + s * np.array([np.cos(p + lp[2]), np.sin(p + lp[2])])
    assert np.max(np.abs(recon - front)) <= 64 * EPS * (scale + abs(lp[2]) * s)
    gamma = geo.relative_orientation(p, lp[2], fp[2])
    assert np.isclose(np.cos(gamma), np.cos(p + lp[2] - fp[2]), atol=1e-12)
    assert np.isclose(np.sin(gamma), np.sin(p + lp[2] - fp[2]), atol=1e-12)


@settings(max_examples=150, deadline=None)
@given(_pose, _pose, st.floats(0.1, 5.0), st.floats(-4, 4), st.floats(0.01, 1.0),
       st.floats(-4, 4))
def test_error_coordinates(leader, follower, sigma_d, phi_d, c, theta_d):
    """(3.36): R(theta_f)^T (P_d - P_f); (3.35): R(theta_l)^T (P_f - P_d); e = z_d - z."""
    lp = np.array(leader)
    fp = np.array(follower)
    front = fp[:2] + c * np.array([np.cos(fp[2]), np.sin(fp[2])])
    if np.hypot(*(front - lp[:2])) < 1e-3:
        return
    pd = lp[:2] + sigma_d * np.array([np.cos(phi_d + lp[2]), np.sin(phi_d + lp[2])])
    assert np.allclose(geo.desired_point(lp, sigma_d, phi_d), pd, rtol=0, atol=1e-12)
    scale = np.max(np.abs(lp[:2])) + np.hypot(*(front - lp[:2])) + sigma_d + 1
    tol = 64 * EPS * scale
    x_fe, y_fe, th_fe = geo.follower_frame_errors(lp, fp, sigma_d, phi_d, c, theta_d)
    assert np.allclose([x_fe, y_fe], _rot(fp[2]).T @ (pd - front), rtol=0, atol=tol)
    assert np.isclose(th_fe, geo.wrap_angle(theta_d - fp[2]), atol=1e-12)
    e_tau, e_v = geo.leader_frame_errors(lp, fp, sigma_d, phi_d, c)
    assert np.allclose([e_tau, e_v], _rot(lp[2]).T @ (front - pd), rtol=0, atol=tol)
    s, p = geo.separation_bearing(lp, fp, c)
    e_s, e_p = geo.formation_errors(lp, fp, sigma_d, phi_d, c)
    assert e_s == sigma_d - s
    assert np.isclose(e_p, geo.wrap_angle(phi_d - p), rtol=0, atol=0)


def test_follower_in_its_slot_has_zero_errors():
    leader = np.array([1.0, -2.0, 0.7])
    for phi_d in (2 * np.pi / 3, np.pi / 2, 4 * np.pi / 3, -0.3):
        fp = geo.pose_from_separation_bearing(leader, 1.5, phi_d, 0.7, 0.1)
        e = geo.formation_errors(leader, fp, 1.5, phi_d, 0.1)
        x, y, th = geo.follower_frame_errors(leader, fp, 1.5, phi_d, 0.1)
        et, ev = geo.leader_frame_errors(leader, fp, 1.5, phi_d, 0.1)
        assert np.max(np.abs([*e, x, y, th, et, ev])) <= 1e-14


# ------------------------------------------------------------------------------ model

_sigma = st.floats(1e-3, 50.0)
_gamma = st.floats(-10, 10)
_c = st.floats(1e-3, 2.0)


@settings(max_examples=300, deadline=None)
@given(_sigma, _gamma, _c)
def test_F_times_F_inverse_is_identity(sigma, gamma, c):
    F = model.F_matrix(sigma, gamma, c)
    Finv = model.F_inverse(sigma, gamma, c)
    # Rounding of a 2x2 product: |fl(AB) - AB| <= 2 eps |A||B| entrywise (plus the
    # rounding of the entries themselves, a few eps each): bound 8 eps |A||B|.
    # TINY: the additive underflow term of the rounding model (subnormal products)
    assert np.all(np.abs(F @ Finv - np.eye(2)) <= 8 * EPS * (np.abs(F) @ np.abs(Finv)) + TINY)
    assert np.all(np.abs(Finv @ F - np.eye(2)) <= 8 * EPS * (np.abs(Finv) @ np.abs(F)) + TINY)
    # det F = c / sigma: det of a 2x2 rounds at ~eps (|F11 F22| + |F12 F21|)
    det = np.linalg.det(F)
    mag = abs(F[0, 0] * F[1, 1]) + abs(F[0, 1] * F[1, 0])
    assert abs(det - c / sigma) <= 16 * EPS * mag + TINY
    assert model.det_F(sigma, c) == c / sigma


def test_F_vectorised_matches_scalar():
    rng = np.random.default_rng(3)
    sigma = rng.uniform(0.1, 5, 40)
    gamma = rng.uniform(-4, 4, 40)
    F = model.F_matrix(sigma, gamma, 0.1)
    assert F.shape == (40, 2, 2)
    for k in range(40):
        assert np.array_equal(F[k], model.F_matrix(sigma[k], gamma[k], 0.1))
    Finv = model.F_inverse(sigma, gamma, 0.1)
    assert np.allclose(np.linalg.inv(F), Finv, rtol=1e-12, atol=0)


@settings(max_examples=200, deadline=None)
@given(_sigma, st.floats(-4, 4), _gamma, st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
       st.tuples(st.floats(-5, 5), st.floats(-5, 5)), _c)
def test_zdot_is_F_uf_plus_L_ul(sigma, phi, gamma, uf, ul, c):
    z = model.zdot(sigma, phi, gamma, uf, ul, c)
    F = model.F_matrix(sigma, gamma, c)
    L = model.L_matrix(sigma, phi)
    assert np.allclose(z, F @ np.array(uf) + L @ np.array(ul), rtol=1e-13, atol=1e-13 * (
        1 + np.abs(F).sum() * 5 + np.abs(L).sum() * 5))
    # L's entries, derived from the definitions: L11 = -cos(phi) (not +cos as printed)
    assert np.allclose(L, [[-np.cos(phi), 0.0], [np.sin(phi) / sigma, -1.0]], rtol=0,
                       atol=1e-15 * (1 + 1 / sigma))


# ---------------------------------------------------------------------- singular cases

@pytest.mark.parametrize("call, param", [
    (lambda: model.F_matrix(0.0, 0.3, 0.1), "sigma"),
    (lambda: model.F_inverse(0.0, 0.3, 0.1), "sigma"),
    (lambda: model.F_inverse(1.0, 0.3, 0.0), "c"),
    (lambda: model.F_matrix(1.0, 0.3, 0.0), "c"),
    (lambda: model.det_F(-1.0, 0.1), "sigma"),
    (lambda: model.det_F(1.0, 0.0), "c"),
    (lambda: model.L_matrix(0.0, 0.3), "sigma"),
    (lambda: model.zdot(0.0, 0.1, 0.2, (1, 1), (1, 1), 0.1), "sigma"),
    (lambda: model.F_matrix(np.array([1.0, 0.0]), 0.3, 0.1), "sigma"),
    # follower's front point exactly on the leader's axle centre
    (lambda: geo.separation_bearing([0.0, 0.0, 0.0], [-0.1, 0.0, 0.0], 0.1), "sigma"),
    (lambda: geo.separation_bearing([0.0, 0.0, 0.0], [-1.0, 0.0, 0.0], 0.0), "c"),
    (lambda: geo.pose_from_separation_bearing([0, 0, 0], 1.0, 0.0, 0.0, 0.0), "c"),
    (lambda: geo.desired_point([0, 0, 0], 0.0, 1.0), "sigma_d"),
])
def test_singular_cases_raise_naming_the_parameter(call, param):
    with pytest.raises(ValueError) as info:
        call()
    msg = str(info.value)
    assert "\n" not in msg
    # the message names the parameter as a word ("sigma" does not match "sigma_d")
    assert re.search(rf"\b{param}\b", msg), msg


def test_singular_configuration_is_value_error():
    assert issubclass(fl.SingularConfiguration, ValueError)
    with pytest.raises(fl.SingularConfiguration):
        model.F_inverse(1e-300 * 0, 0.0, 0.1)


def test_poses_of_wrong_shape_rejected():
    with pytest.raises(ValueError, match="3 entries"):
        geo.separation_bearing([0.0, 0.0], [1.0, 1.0, 0.0], 0.1)


# ------------------------------------------------- the model along simulated trajectories

def _model_rates(r: fl.SimulationResult, follower: str, c: float, flip_L11: bool = False):
    """(sigma, unwrapped phi) from the poses, and F u_f + L u_l from the recorded inputs."""
    i = r.index(follower)
    j = r.index(r[follower].leader)
    lp, fp = r.poses[:, j], r.poses[:, i]
    sigma, phi = geo.separation_bearing(lp, fp, c)
    gamma = geo.relative_orientation(phi, lp[:, 2], fp[:, 2])
    rates = model.zdot(sigma, phi, gamma, r.inputs[:, i], r.inputs[:, j], c)
    if flip_L11:  # the printed (2.13): L11 = +cos(phi)
        rates = rates.copy()
        rates[:, 0] += 2.0 * np.cos(phi) * r.inputs[:, j, 0]
    return sigma, np.unwrap(phi), rates


def _smooth_mask(r: fl.SimulationResult) -> np.ndarray:
    """Interior samples where every input of the formation is smooth and resolved.

    Central differences assume smooth signals. For a formation with sliding-mode
    followers, excluded is the time until 20 boundary-layer time constants
    (epsilon / k: 1.4 ms for the thesis' gains, comparable to dt) after the last entry
    into or exit from the layer of any of them: sat() has a kink at the layer's edge
    and the layer dynamics are too fast for the grid until they have relaxed. Around
    each switch of a piecewise leader (its input jumps) the 3 nearest samples are
    excluded, and the same 20 layer time constants after it (the jump of L u_l
    restarts the layer transient).
    """
    sc = r.scenario
    t = r.t[1:-1]
    ok = np.ones(t.shape, bool)
    settle = -np.inf
    layer = 0.0
    for name in r.followers:
        ctrl = r.scenario.follower(name).controller
        if isinstance(ctrl, fl.IntegralSlidingMode):
            layer = max(layer, 20 * ctrl.epsilon / ctrl.k)
            internals = r[name].internals
            for s in (internals["S_sigma"], internals["S_phi"]):
                inside = np.abs(s) <= ctrl.epsilon
                change = np.nonzero(inside[1:] != inside[:-1])[0]
                if len(change):
                    settle = max(settle, r.t[change[-1] + 1] + 20 * ctrl.epsilon / ctrl.k)
    settle = max(settle, layer)
    for row in getattr(sc.leader.motion, "segments_", ())[1:]:
        ok &= (t < row[0] - 3.5 * sc.dt) | (t > row[0] + max(3.5 * sc.dt, layer))
    return ok & (t > settle)


def _fd_residual(r, follower, flip_L11=False):
    sc = r.scenario
    c = sc.follower(follower).c or sc.c
    sigma, phi, rates = _model_rates(r, follower, c, flip_L11)
    h = sc.dt
    mask = _smooth_mask(r)
    out = []
    for k, z in enumerate((sigma, phi)):
        fd = (z[2:] - z[:-2]) / (2 * h)
        out.append(np.max(np.abs(fd - rates[1:-1, k])[mask]))
    return np.array(out), mask.mean()


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_model_matches_finite_differences_along_runs(name, builtin, run):
    """d/dt (sigma, phi) from the poses = F u_f + L u_l, to finite-difference accuracy.

    The central difference has truncation error (h^2/6) z''' and the RK4 trajectory
    differs from the exact one by O(h^4): so if the model is right, the residual
    falls by ~4x when dt is halved, down to the rounding floor (eps |z| / h ~ 1e-12).
    At the tails of the five-robot chains the initial transients (|omega| up to
    ~350 rad/s, omega dt ~ 0.35) are not yet asymptotic at dt = 1 ms (measured
    ratios down to ~2.5), so the test asks for at least a 2x decrease. A model error
    delta would not shrink: the ratio (delta + a) / (delta + a/4) falls below 2 as
    soon as delta exceeds a quarter of the finer run's truncation error a/4.
    """
    coarse = builtin(name)
    fine = run(coarse.scenario.replace(dt=coarse.scenario.dt / 2))
    for follower in coarse.followers:
        rc, kept_c = _fd_residual(coarse, follower)
        rf, kept_f = _fd_residual(fine, follower)
        assert kept_c > 0.2 and kept_f > 0.2  # enough of the run is checked
        floor = 1e-10
        for k in range(2):
            assert rf[k] <= floor or rf[k] <= rc[k] / 2.0, (follower, k, rc[k], rf[k])


def test_printed_L11_fails_the_same_check(builtin, run):
    """Negative control: with the printed L11 = +cos(phi) the residual does not shrink."""
    coarse = builtin("analysis-fixed")
    fine = run(coarse.scenario.replace(dt=coarse.scenario.dt / 2))
    for follower in coarse.followers:
        rc, _ = _fd_residual(coarse, follower, flip_L11=True)
        rf, _ = _fd_residual(fine, follower, flip_L11=True)
        # the error 2 v_l cos(phi) (~2 m/s here) does not go away with dt
        assert rf[0] > 0.5 * rc[0] and rf[0] > 1.0


@pytest.mark.parametrize("name", ["analysis-fixed", "line-ism", "figure-eight-pid"])
def test_model_matches_chain_rule_everywhere(name, builtin):
    """Pointwise, including transients and kinks: sigma_dot and phi_dot by the chain rule.

    With s = P_f - P_l (front point minus leader axle centre), sigma_dot = s.s_dot / sigma
    and phi_dot = (s x s_dot) / sigma^2 - omega_l, where s_dot = M(theta_f) u_f -
    v_l (cos theta_l, sin theta_l): a vector derivation independent of F and L.
    """
    r = builtin(name)
    sc = r.scenario
    for follower in r.followers:
        i = r.index(follower)
        j = r.index(r[follower].leader)
        lp, fp = r.poses[:, j], r.poses[:, i]
        uf, ul = r.inputs[:, i], r.inputs[:, j]
        c = sc.follower(follower).c or sc.c
        s = fp[:, :2] + c * np.stack([np.cos(fp[:, 2]), np.sin(fp[:, 2])], 1) - lp[:, :2]
        sd = kin.front_point_velocity(fp, uf, c) \
            - ul[:, :1] * np.stack([np.cos(lp[:, 2]), np.sin(lp[:, 2])], 1)
        sig = np.hypot(s[:, 0], s[:, 1])
        sig_dot = (s * sd).sum(1) / sig
        phi_dot = (s[:, 0] * sd[:, 1] - s[:, 1] * sd[:, 0]) / sig ** 2 - ul[:, 1]
        _, _, rates = _model_rates(r, follower, c)
        scale = np.abs(sd).sum(1) * (1 + 1 / sig) + np.abs(ul[:, 1]) + np.abs(uf).sum(1)
        # two evaluations of the same quantity in different algebra: rounding only
        assert np.all(np.abs(rates[:, 0] - sig_dot) <= 1e-12 * scale)
        assert np.all(np.abs(rates[:, 1] - phi_dot) <= 1e-12 * scale)
