"""The follower controllers (and the leader's tracking law) on the thesis scenarios.

Every bound on an error here comes from the analysis of the law, not from a run:

* backstepping: V = (x^2 + y^2)/2 + c k3 theta^2/(2 k2) has
  V_dot = -k1 x^2 - k2 y^2 - (k3^2/k2) theta^2 <= -2 min(k1, k2, k3/c) V, so V is
  non-increasing and V(t) <= V(0) exp(-2 min(k1, k2, k3/c) t);
* corrected PID: the front-point error obeys the linear, leader-independent
  E_dot = -(kp E + ki int E + kd D), D the filtered derivative, so E(t) is a matrix
  exponential;
* integral sliding mode: S_dot = -k sat(S/eps) - L u_l; the layer |S| <= eps is
  reached in at most |S(0)| / (k - max|L u_l|) and never left while k > |L u_l|;
  inside it S settles at -eps L u_l / k; and e_dot = -lambda e + S_dot (q = p).

Where a comparison with a simulated run needs an integration tolerance, it is
estimated a posteriori from the same run at dt/2 (for a method of order p >= 1,
|error(dt)| <= 2 |x(dt) - x(dt/2)| asymptotically).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

import formation_lib as fl
from formation_lib import model
from formation_lib.metrics import convergence_time

BUILTIN_NAMES = tuple(fl.builtin_scenarios())


def keep_followers(scenario, names):
    """Copy of a scenario with only the followers ``names`` (their leaders must be kept)."""
    data = fl.load_scenario(scenario).to_dict()
    data["followers"] = [f for f in data["followers"] if f["name"] in names]
    return fl.scenario_from_dict(data)

EPS = np.finfo(float).eps


def _followers_of(r: fl.SimulationResult, kind: type, **match):
    out = []
    for name in r.followers:
        ctrl = r.scenario.follower(name).controller
        if isinstance(ctrl, kind) and all(getattr(ctrl, k) == v for k, v in match.items()):
            out.append((name, ctrl))
    return out


def _leader_input_term(r: fl.SimulationResult, follower: str) -> np.ndarray:
    """L(sigma, phi) u_l along the run, shape (N, 2)."""
    j = r.index(follower) - 1
    parent = r.index(r[follower].leader)
    L = model.L_matrix(r.sigma[:, j], r.phi[:, j])
    return np.einsum("nij,nj->ni", L, r.inputs[:, parent])


def _fine(run, r: fl.SimulationResult) -> fl.SimulationResult:
    """The same scenario at dt/2 (cached), for a posteriori error estimates."""
    return run(r.scenario.replace(dt=r.scenario.dt / 2))


# ------------------------------------------------------------------------ backstepping

BS_SCENARIOS = [n for n in BUILTIN_NAMES
                if any(isinstance(f.controller, fl.Backstepping)
                       for f in fl.load_scenario(n).followers)]


def test_every_controller_kind_has_scenarios():
    kinds = {type(f.controller) for n in BUILTIN_NAMES for f in fl.load_scenario(n).followers}
    assert kinds == {fl.IntegralSlidingMode, fl.PID, fl.Backstepping}
    assert len(BUILTIN_NAMES) == 11


def _position_rounding(r: fl.SimulationResult, follower: str) -> np.ndarray:
    """Absolute rounding level of (x_fe, y_fe) at each sample (m).

    They are differences of coordinates of size P (leader and follower positions),
    each carried with ~eps P rounding per step; 16 eps (P + sigma_d + 1) covers the
    few operations between the state and x_fe, y_fe.
    """
    i = r.index(follower)
    j = r.index(r[follower].leader)
    P = np.maximum(np.abs(r.poses[:, i, :2]).max(1), np.abs(r.poses[:, j, :2]).max(1))
    return 16 * EPS * (P + r.scenario.follower(follower).sigma_d + 1.0)


def _v_floor(r: fl.SimulationResult, fine: fl.SimulationResult, follower: str, mu: float,
             dt: float) -> np.ndarray:
    """Level below which V is numerical noise, per sample.

    The computed state is perturbed each step by rounding (dx, above) and by the
    RK4 local error, while the loop contracts by 2 mu dt per step: the error
    coordinates can sit anywhere below ~ perturbation / (mu dt). The RK4 part is
    estimated from the dt/2 run: 2 |(x_fe, y_fe)(dt) - (x_fe, y_fe)(dt/2)|, taken as
    its running maximum over the decay time 1/mu.
    """
    a = r[follower].internals
    b = fine[follower].internals
    diff = np.hypot(a["x_fe"] - b["x_fe"][::2], a["y_fe"] - b["y_fe"][::2])
    w = max(1, int(round(1.0 / (mu * dt))))
    padded = np.concatenate([np.zeros(w), diff, np.zeros(w)])
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * w + 1).max(1)
    return (2 * windows + _position_rounding(r, follower) / (mu * dt)) ** 2


@pytest.mark.parametrize("name", BS_SCENARIOS)
def test_backstepping_lyapunov_decreases(name, builtin, run):
    """V is non-increasing along the run, until it reaches the numerical noise level.

    An increase larger than rounding is accepted only if it is an integration error,
    i.e. if it disappears when dt is halved: over the same interval the dt/2 run
    decreases, or increases by less than 1/8 of it (RK4: 1/16). This happens right
    after a switch of the piecewise leader, where V ~ 1e-19 and the post-switch
    transient's local error exceeds V's decrement per step.
    """
    r = builtin(name)
    fine = _fine(run, r)
    sc = r.scenario
    for follower, ctrl in _followers_of(r, fl.Backstepping):
        V = r[follower].internals["V"]
        Vf = fine[follower].internals["V"][::2]
        # a rounding change dx of x_fe, y_fe changes V by at most |x| dx + dx^2
        dx = _position_rounding(r, follower)
        tol = dx[1:] * np.sqrt(2 * V[:-1]) + dx[1:] ** 2
        increase = np.diff(V)
        increase_fine = np.diff(Vf)
        mu = min(ctrl.k1, ctrl.k2, ctrl.k3 / (sc.follower(follower).c or sc.c))
        checked = V[:-1] > _v_floor(r, fine, follower, mu, sc.dt)[:-1]
        assert checked[: len(checked) // 10].all()  # the whole transient is checked
        numerical = increase_fine <= np.maximum(tol, increase / 8)
        bad = np.nonzero((increase > tol) & checked & ~numerical)[0]
        assert len(bad) == 0, (follower, r.t[bad[:5]], increase[bad[:5]])
        # and V falls by many orders of magnitude
        assert V[-1] <= 1e-12 * V[0]


@pytest.mark.parametrize("name", BS_SCENARIOS)
def test_backstepping_exponential_bound_and_final_error(name, builtin, run):
    """V(t) <= V(0) exp(-2 mu t), mu = min(k1, k2, k3/c); final errors follow from V(T)."""
    r = builtin(name)
    fine = _fine(run, r)
    sc = r.scenario
    for follower, ctrl in _followers_of(r, fl.Backstepping):
        c = sc.follower(follower).c or sc.c
        sigma_d = sc.follower(follower).sigma_d
        V = r[follower].internals["V"]
        mu = min(ctrl.k1, ctrl.k2, ctrl.k3 / c)
        bound = V[0] * np.exp(-2 * mu * r.t)
        floor = _v_floor(r, fine, follower, mu, sc.dt)
        # 1e-9 relative: RK4's error on the smooth part of the run
        assert np.all(V <= bound * (1 + 1e-9) + floor)
        # |P_d - P_f| = |(x_fe, y_fe)| <= sqrt(2 V); |sigma - sigma_d| <= |P_d - P_f|
        # (triangle inequality) and the bearing error is the angle subtended at the
        # leader: |e_phi| <= arcsin(|P_d - P_f| / sigma_d)
        dist = np.sqrt(2 * (bound[-1] + floor[-1]))
        assert dist < 1e-6 * sigma_d  # the bound is a strong statement at the end
        j = r.index(follower) - 1
        assert abs(r.e_sigma[-1, j]) <= dist
        assert abs(r.e_phi[-1, j]) <= np.arcsin(min(1.0, dist / sigma_d)) + 1e-15


def test_backstepping_printed_equals_corrected_without_leader_rotation(run):
    """(3.40) printed uses sin(phi_d + alpha) where cos is needed; the term is multiplied
    by omega_l, so behind a leader on a straight line the two laws coincide exactly."""
    sc = keep_followers(fl.load_scenario("line-bs").replace(duration=3.0), ["F1"])
    a = run(sc)
    b = run(sc.with_follower("F1", controller=fl.Backstepping(variant="printed")))
    assert np.array_equal(a.poses, b.poses)
    assert np.array_equal(a.inputs, b.inputs)


def test_backstepping_printed_is_not_a_lyapunov_design_on_a_circle(run, builtin):
    """With omega_l != 0 the printed law leaves a cross term in V_dot: V increases."""
    sc = builtin("analysis-fixed").scenario
    r = run(sc.with_follower("BS", controller=fl.Backstepping(variant="printed")))
    V = r["BS"].internals["V"]
    # far above rounding (V(0) ~ 0.1): the printed law's V is not monotone
    assert np.max(np.diff(V)) > 1e-6 * V[0]
    # the corrected law on the same run is monotone (previous tests) -- a real difference
    Vc = builtin("analysis-fixed")["BS"].internals["V"]
    assert np.max(np.diff(Vc)) < 1e-12 * Vc[0]


# -------------------------------------------------------------------------------- PID

PID_SCENARIOS = [n for n in BUILTIN_NAMES
                 if any(isinstance(f.controller, fl.PID) for f in fl.load_scenario(n).followers)]


def _pid_matrix(ctrl: fl.PID) -> np.ndarray:
    """Per-axis error dynamics in the state (integral I, error E, filter state X).

    I_dot = E; D = (E - X)/tau; X_dot = D; E_dot = -(kp E + ki I + kd D).
    """
    kp, ki, kd, tau = ctrl.kp, ctrl.ki, ctrl.kd, ctrl.tau
    return np.array([[0.0, 1.0, 0.0],
                     [-ki, -kp - kd / tau, kd / tau],
                     [0.0, 1.0 / tau, -1.0 / tau]])


def _pid_analytic(ctrl: fl.PID, E0: np.ndarray, t: np.ndarray) -> np.ndarray:
    """E(t) for both axes from E(0), integral 0, filter state E(0) (no initial kick)."""
    h = t[1] - t[0]
    step = expm(_pid_matrix(ctrl) * h)
    x = np.zeros((len(t), 3, 2))
    x[0] = np.array([np.zeros(2), E0, E0])
    for k in range(1, len(t)):
        x[k] = step @ x[k - 1]
    return x[:, 1, :]


@pytest.mark.parametrize("name", PID_SCENARIOS)
def test_pid_error_dynamics_are_the_designed_linear_system(name, builtin, run):
    r = builtin(name)
    fine = _fine(run, r)
    for follower, ctrl in _followers_of(r, fl.PID, variant="corrected"):
        internals = r[follower].internals
        E = np.stack([internals["E_tau"], internals["E_v"]], 1)
        Ef = fine[follower].internals
        Ef = np.stack([Ef["E_tau"], Ef["E_v"]], 1)[::2]
        expected = _pid_analytic(ctrl, E[0], r.t)
        # integration error of this run estimated from the dt/2 run, plus rounding of
        # the matrix-exponential propagation (N steps of eps |E0|)
        tol = 2 * np.max(np.abs(E - Ef)) + len(r.t) * EPS * np.max(np.abs(E[0])) + 1e-14
        assert np.max(np.abs(E - expected)) <= tol, (follower, np.max(np.abs(E - expected)),
                                                     tol)
        # final separation/bearing errors follow: |e_sigma| <= |E| (triangle
        # inequality) and |e_phi| <= arcsin(|E| / sigma_d)
        dist = np.hypot(*expected[-1]) + tol
        j = r.index(follower) - 1
        sigma_d = r.scenario.follower(follower).sigma_d
        assert abs(r.e_sigma[-1, j]) <= dist
        assert abs(r.e_phi[-1, j]) <= np.arcsin(min(1.0, dist / sigma_d)) + 1e-15


def test_pid_printed_law_diverges(run, builtin):
    """(3.33)-(3.34) as printed add the error: positive feedback, the error grows."""
    sc = builtin("analysis-fixed").scenario
    with pytest.raises(fl.SimulationDiverged) as info:
        run(sc.with_follower("PID", controller=fl.PID(variant="printed")))
    # unbounded is not success: the run stops once the follower passes 1e3 m/s
    assert info.value.robot == "PID" and "|v| <= 1000 m/s" in str(info.value)
    r = info.value.partial
    j = r.index("PID") - 1
    # the corrected law's error decays like exp(-0.83 t) (dominant pole of the PID
    # system); the printed one ends orders of magnitude above where it started
    assert abs(r.e_sigma[-1, j]) > 100 * abs(r.e_sigma[0, j])
    assert np.all(np.isfinite(r.e_sigma)) and np.all(np.isfinite(r.e_phi))


def _structural_line(ki: float, duration: float = 30.0) -> fl.Scenario:
    """One follower behind a leader on a line, 1 mm left of its slot, structural PID."""
    return fl.scenario_from_dict({
        "name": "structural-line", "duration": duration, "dt": 0.001, "c": 0.1,
        "leader": {"pose": [0.0, 0.0, 0.0], "motion": {"kind": "constant", "v": 1.0,
                                                       "omega": 0.0}},
        "followers": [{"name": "F", "leader": "leader", "pose": [-0.1, 0.5 - 1e-3, 0.0],
                       "sigma_d": 0.5, "phi_d": np.pi / 2,
                       "controller": {"kind": "pid", "kp": 2.0, "ki": ki, "kd": 0.2,
                                      "variant": "structural"}}],
    })


def _lateral_rate(kp, ki, kd, tau, c, v):
    """Largest real part of the linearised lateral loop (states y, theta, I, filter X).

    y_dot = v theta + c omega, theta_dot = omega, I_dot = y, X_dot = (y - X)/tau,
    omega = -(kp y + ki I + kd (y - X)/tau). With tau -> 0 its characteristic
    polynomial is (1 + c kd) s^3 + (c kp + v kd) s^2 + (c ki + v kp) s + v ki.
    """
    w = np.array([-kp - kd / tau, 0.0, -ki, kd / tau])
    A = np.zeros((4, 4))
    A[0] = c * w
    A[0, 1] += v
    A[1] = w
    A[2, 0] = 1.0
    A[3] = [1.0 / tau, 0.0, 0.0, -1.0 / tau]
    return np.max(np.linalg.eigvals(A).real)


@pytest.mark.parametrize("ki", [4.0, 1.3, 0.5])
def test_structural_pid_stability_follows_routh_hurwitz(ki, run):
    kp, kd, tau, c, v = 2.0, 0.2, 0.01, 0.1, 1.0
    routh = (c * kp + v * kd) * (c * ki + v * kp) - (1 + c * kd) * v * ki
    rate = _lateral_rate(kp, ki, kd, tau, c, v)
    # the ideal-derivative Routh condition and the filtered loop agree on the sign
    assert np.sign(routh) == -np.sign(rate)
    try:
        r = run(_structural_line(ki))
        Ev = np.abs(r["F"].internals["E_v"])
    except fl.SimulationDiverged as exc:  # the unstable case may leave the box
        Ev = np.abs(exc.partial["F"].internals["E_v"])
    # envelope: peak |E_v| in 2 s windows, while it is still small (linear regime)
    w = int(round(2.0 / 0.001))
    n = len(Ev) // w
    env = np.array([Ev[k * w:(k + 1) * w].max() for k in range(n)])
    tc = (np.arange(n) + 0.5) * 2.0
    sel = (env < 0.03) & (tc > 3.0)
    assert sel.sum() >= 3
    fitted = np.polyfit(tc[sel], np.log(env[sel]), 1)[0]
    if routh < 0:  # the thesis' gains (ki = 4) are on this side
        assert env[sel][-1] > 2 * env[0]
    else:
        assert env[-1] < 0.5 * env[0]
    # the growth/decay rate is the linearisation's, within 25 % (non-dominant modes
    # and the 2 s envelope sampling of an oscillation shift the fit by ~10 %)
    assert abs(fitted - rate) <= 0.25 * abs(rate)


# ------------------------------------------------------------------ integral sliding mode

ISM_SCENARIOS = [n for n in BUILTIN_NAMES
                 if any(isinstance(f.controller, fl.IntegralSlidingMode)
                        for f in fl.load_scenario(n).followers)]


@pytest.mark.parametrize("name", ISM_SCENARIOS)
def test_ism_reaches_the_layer_in_time_and_stays(name, builtin):
    r = builtin(name)
    for follower, ctrl in _followers_of(r, fl.IntegralSlidingMode):
        internals = r[follower].internals
        S = np.stack([internals["S_sigma"], internals["S_phi"]], 1)
        j = r.index(follower) - 1
        # the integral starts at zero, so S(0) = e(0): there is a reaching phase
        assert np.allclose(S[0], [r.e_sigma[0, j], r.e_phi[0, j]], rtol=0, atol=1e-15)
        Lu = np.abs(_leader_input_term(r, follower))
        eps, k = ctrl.epsilon, ctrl.k
        inside = np.abs(S) <= eps * (1 + 1e-9)
        checked = 0
        for a in range(2):
            # suffix maximum of |L u_l|: from t onwards the switching gain dominates
            dominated = np.maximum.accumulate(Lu[::-1, a])[::-1] < k
            if dominated[0]:
                # outside the layer sign(S) S_dot <= -(k - max|L u_l|): reaching time bound
                first = int(np.argmax(inside[:, a]))
                assert inside[first, a]
                t_bound = abs(S[0, a]) / (k - Lu[:, a].max())
                assert r.t[first] <= t_bound + r.scenario.dt
            # once inside while dominated, never outside again
            start = np.nonzero(inside[:, a] & dominated)[0]
            if len(start):
                assert inside[start[0]:, a].all(), (follower, a, r.t[start[0]])
                checked += 1
        assert checked == 2, follower  # every channel ends in the layer


@pytest.mark.parametrize("name", ["analysis-fixed", "line-ism", "circle-ism",
                                  "figure-eight-ism"])
def test_ism_sliding_variable_settles_at_minus_eps_L_ul_over_k(name, builtin, run):
    """Inside the layer S_dot = -(k/eps) S - L u_l: S tracks -eps L u_l / k.

    The piecewise leader is left out: its input jumps, and S relaxes to the new
    value in a few eps/k after each jump.
    """
    r = builtin(name)
    fine = _fine(run, r)
    follower, ctrl = _followers_of(r, fl.IntegralSlidingMode)[0]  # follows the leader
    internals = r[follower].internals
    S = np.stack([internals["S_sigma"], internals["S_phi"]], 1)
    fi = fine[follower].internals
    Sf = np.stack([fi["S_sigma"], fi["S_phi"]], 1)[::2]
    target = -ctrl.epsilon * _leader_input_term(r, follower) / ctrl.k
    late = slice(len(r.t) // 2, None)
    # quasi-static lag: |S - target| <= (eps/k) max|d target/dt| once the initial
    # deviation (<= 2 eps) has decayed by exp(-(k/eps) t) (here e^-3500); plus the
    # integration error of this run, estimated from the dt/2 run
    rate = np.abs(np.gradient(target, r.t, axis=0))[late].max(0)
    integ = np.abs(S - Sf)[late].max(0)
    bound = 2 * ctrl.epsilon / ctrl.k * rate + 2 * integ + 1e-13
    assert np.all(np.abs(S - target)[late].max(0) <= bound)
    # and S is a small fraction of the layer: |L u_l| < k
    assert np.all(np.abs(S[late]) < ctrl.epsilon)


def _surface_identity(r: fl.SimulationResult, follower: str, ctrl):
    """e(T), the bound on |e(T)| and the residual of the signed identity (per channel)."""
    t = r.t
    internals = r[follower].internals
    S = np.stack([internals["S_sigma"], internals["S_phi"]], 1)
    S_dot = -ctrl.k * np.clip(S / ctrl.epsilon, -1, 1) - _leader_input_term(r, follower)
    j = r.index(follower) - 1
    e = np.stack([r.e_sigma[:, j], r.e_phi[:, j]], 1)
    assert np.max(np.abs(np.diff(e[:, 1]))) < np.pi  # no wrap of e_phi in the run
    weight = np.exp(-ctrl.lam * (t[-1] - t))[:, None]
    decay = e[0] * np.exp(-ctrl.lam * t[-1])

    def integral(f):
        # trapezoid rule; S_dot jumps where a piecewise leader switches (L u_l jumps),
        # and the sample at a switch holds the right limit: on the interval ending
        # there, use the left limit extrapolated from the two samples before (O(dt^2))
        right = f[1:].copy()
        for row in getattr(r.scenario.leader.motion, "segments_", ())[1:]:
            k = int(round(row[0] / r.scenario.dt))
            if 2 <= k < len(t):
                right[k - 1] = 2 * f[k - 1] - f[k - 2]
        return np.sum(0.5 * (f[:-1] + right) * np.diff(t)[:, None], axis=0)

    bound = np.abs(decay) + integral(weight * np.abs(S_dot))
    signed = decay + integral(weight * S_dot)
    return e[-1], bound, np.abs(e[-1] - signed)


@pytest.mark.parametrize("name", ISM_SCENARIOS)
def test_ism_error_obeys_the_surface_dynamics(name, builtin, run):
    """With q = p: S = e + lambda int e, so e_dot = -lambda e + S_dot and
    e(T) = e(0) exp(-lambda T) + int_0^T exp(-lambda (T - s)) S_dot(s) ds, with
    S_dot = -k sat(S/eps) - L u_l known from the run at every sample. Hence the
    final-error bound |e(T)| <= |e(0)| e^{-lambda T} + int e^{-lambda (T-s)} |S_dot| ds:
    once S is in the layer, S_dot ~ -(eps/k) d(L u_l)/dt is small and e decays at
    the rate lambda.
    """
    r = builtin(name)
    fine = _fine(run, r)
    for follower, ctrl in _followers_of(r, fl.IntegralSlidingMode, q=1, p=1,
                                        gain_matrix="diagonal"):
        e_T, bound, res = _surface_identity(r, follower, ctrl)
        _, _, res_fine = _surface_identity(fine, follower, ctrl)
        # The signed identity holds for the exact solution; on the run its residual is
        # the integration error (RK4, O(dt^4), largest in the fast layer transients:
        # eps/k ~ dt) plus the trapezoid error of the integral (O(dt^2)): halving dt
        # must shrink it at least 4x, down to the trapezoid/rounding floor 1e-8.
        assert np.all((res_fine <= res / 4) | (res_fine <= 1e-8)), (follower, res, res_fine)
        # the final-error bound, up to that integration error
        assert np.all(np.abs(e_T) <= bound + 2 * res + 1e-12), (follower, e_T, bound)


def test_ism_printed_gain_matrix_leaves_a_bearing_offset(run, builtin):
    """K = [[k, 0], [k, 0]] (printed after (3.18)) drives the bearing channel with
    k sat(S_sigma) = -(L u_l)_1 in steady state, so phi settles where
    lambda e_phi = (L u_l)_1 - (L u_l)_2 = -v_l cos(phi) - v_l sin(phi)/sigma_d + omega_l
    instead of at e_phi = 0."""
    sc = builtin("analysis-fixed").scenario
    r = run(sc.with_follower("ISM", controller=fl.IntegralSlidingMode(gain_matrix="printed")))
    j = r.index("ISM") - 1
    vl, wl = sc.leader.motion.v, sc.leader.motion.omega
    f = sc.follower("ISM")
    lam = f.controller.lam

    def g(e):
        phi = f.phi_d - e
        return lam * e + vl * np.cos(phi) + vl * np.sin(phi) / f.sigma_d - wl

    e_star = brentq(g, -0.5, 1.0)
    assert abs(e_star) > 0.1  # a visible, wrong formation
    # the transient decays at least like exp(-lambda t): e^-10 of O(1) rad < 1e-4
    assert abs(r.e_phi[-1, j] - e_star) < 1e-4
    # the separation channel still converges (its own switching term is intact)
    assert abs(r.e_sigma[-1, j]) < 1e-3 * f.sigma_d


def test_ism_start_on_surface_has_no_reaching_phase(run, builtin):
    sc = builtin("analysis-fixed").scenario
    r = run(sc.with_follower("ISM", controller=fl.IntegralSlidingMode(start_on_surface=True)))
    S = r["ISM"].internals
    assert abs(S["S_sigma"][0]) <= 1e-15 and abs(S["S_phi"][0]) <= 1e-15
    # the leader term moves S at most by |L u_l| dt per step before the layer responds
    assert np.all(np.abs(S["S_sigma"]) <= 0.01) and np.all(np.abs(S["S_phi"]) <= 0.01)


def test_ism_finite_time_formula(run):
    """(3.28): on the surface e_dot = -lambda e^{q/p} reaches 0 at
    |e0|^{1 - q/p} / (lambda (1 - q/p)); checked by integrating that ODE here."""
    from scipy.integrate import solve_ivp

    ctrl = fl.IntegralSlidingMode(lam=1.5, q=3, p=5)
    e0 = 0.4
    expected = ctrl.finite_time(e0)

    def rhs(t, e):
        return [-ctrl.lam * np.sign(e[0]) * abs(e[0]) ** ctrl.ratio]

    def hit(t, e):
        return e[0] - 1e-12

    hit.terminal = True
    sol = solve_ivp(rhs, (0, 10), [e0], events=hit, rtol=1e-12, atol=1e-14)
    t_hit = sol.t_events[0][0]
    # stopping at e = 1e-12 instead of 0 saves (1e-12)^(2/5)/(lam (1 - q/p)) ~ 2e-5 s
    assert abs(t_hit - expected) < 1e-4
    assert fl.IntegralSlidingMode().finite_time(e0) == float("inf")


# ---------------------------------------------------------- convergence on every scenario

@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_every_follower_ends_inside_the_thesis_band(name, builtin):
    """Table 4.1's band, +-0.66 % of the desired value, holds at the end of every run.

    The bounds above say why: BS decays like exp(-2 t) in V, the PID error like
    exp(-0.83 t) (its dominant pole), the ISM error like exp(-lambda t) on the surface.
    """
    r = builtin(name)
    for j, follower in enumerate(r.followers):
        f = r.scenario.follower(follower)
        ct_s = convergence_time(r.t, r.e_sigma[:, j], desired=f.sigma_d)
        ct_p = convergence_time(r.t, r.e_phi[:, j], desired=f.phi_d)
        assert ct_s is not None and ct_p is not None, follower
        assert ct_s < r.t[-1] and ct_p < r.t[-1]


@pytest.mark.parametrize("name", ["figure-eight-bs", "figure-eight-ism"])
def test_leader_tracking_lyapunov(name, builtin):
    """Kanayama's V = (e_x^2 + e_y^2)/2 + (1 - cos e_theta)/ky has
    V_dot = -kx e_x^2 - v_r ktheta sin^2(e_theta)/ky <= 0 (v_r > 0): non-increasing."""
    r = builtin(name)
    m = r.scenario.leader.motion
    xr, yr, thr, vr, _ = m.reference(r.t)
    assert np.all(vr > 0)
    p = r["leader"].pose
    dx, dy = xr - p[:, 0], yr - p[:, 1]
    ex = np.cos(p[:, 2]) * dx + np.sin(p[:, 2]) * dy
    ey = -np.sin(p[:, 2]) * dx + np.cos(p[:, 2]) * dy
    V = 0.5 * (ex ** 2 + ey ** 2) + (1 - np.cos(thr - p[:, 2])) / m.ky
    # rounding: e_x, e_y are differences of positions of size |p|: ~8 eps |p| each;
    # the cosine term rounds at eps / ky
    de = 8 * EPS * (np.abs(p[:, :2]).max(1) + np.abs(xr) + np.abs(yr) + 1)
    tol = de[1:] * np.sqrt(2 * V[:-1]) + de[1:] ** 2 + 4 * EPS / m.ky
    assert np.all(np.diff(V) <= tol)
    assert V[-1] < 1e-12 * V[0]


# ------------------------------------------------------------------ the control interface

@pytest.mark.parametrize("name", ["analysis-fixed", "circle-bs", "figure-eight-pid"])
def test_control_method_reproduces_the_simulated_inputs(name, builtin):
    r = builtin(name)
    sc = r.scenario
    for follower in r.followers:
        ctrl = sc.follower(follower).controller
        i = r.index(follower)
        j = r.index(r[follower].leader)
        for k in (0, 1, len(r.t) // 3, len(r.t) - 1):
            state = [v[k] for v in r[follower].controller_state.values()]
            out = ctrl.control(r.poses[k, j], r.poses[k, i], r.inputs[k, j],
                               sc.follower(follower).sigma_d, sc.follower(follower).phi_d,
                               sc.c, state=state)
            # recorded headings are wrapped, the kernel's are not: cos/sin of angles
            # differing by 2 pi n round differently, ~eps * (angle size) * gain
            scale = 1 + np.abs(r.inputs[k, i]).max()
            assert np.allclose(out.u, r.inputs[k, i], rtol=0, atol=1e-9 * scale)
            assert abs(out.sigma - r.sigma[k, i - 1]) <= 1e-12
            names = list(type(ctrl).internal_names)
            got = r[follower].internals
            for n in names:
                assert np.isclose(out.internals[n], got[n][k], rtol=1e-9, atol=1e-12)


def test_controller_specs_round_trip_and_validate():
    for ctrl in (fl.IntegralSlidingMode(lam=1.2, k=8.5, epsilon=0.02, q=3, p=5),
                 fl.PID(kp=1.0, ki=0.5, kd=0.1, tau=0.02, variant="structural"),
                 fl.Backstepping(k1=3.0, k2=1.0, k3=0.5, variant="printed")):
        assert fl.controller_from_spec(ctrl.spec()) == ctrl
        assert ctrl.replace() == ctrl
    with pytest.raises(ValueError, match="lambda"):
        fl.IntegralSlidingMode(lam=0.0)
    with pytest.raises(ValueError, match=r"\bq\b"):
        fl.IntegralSlidingMode(q=2)
    with pytest.raises(ValueError, match="q/p"):
        fl.IntegralSlidingMode(q=5, p=3)
    with pytest.raises(ValueError, match="kp"):
        fl.PID(kp=-1.0)
    with pytest.raises(ValueError, match="tau"):
        fl.PID(tau=0.0)
    with pytest.raises(ValueError, match="variant"):
        fl.PID(variant="textbook")
    with pytest.raises(ValueError, match="k3"):
        fl.Backstepping(k3=float("nan"))
    with pytest.raises(ValueError, match="no parameter 'k4'"):
        fl.Backstepping().replace(k4=1.0)
    with pytest.raises(ValueError, match="unknown key 'kq'"):
        fl.controller_from_spec({"kind": "pid", "kq": 1.0})
    with pytest.raises(ValueError, match="kind must be one of"):
        fl.controller_from_spec({"kind": "lqr"})


def test_control_rejects_bad_arguments():
    ctrl = fl.Backstepping()
    args = ([0.0, 0.0, 0.0], [-1.0, 1.0, 0.0], [1.0, 0.0], 1.0, 2.0, 0.1)
    out = ctrl.control(*args)
    assert np.all(np.isfinite(out.u))
    with pytest.raises(ValueError, match=r"\bc\b"):
        ctrl.control(*args[:5], 0.0)
    with pytest.raises(ValueError, match="sigma_d"):
        ctrl.control(*args[:3], 0.0, 2.0, 0.1)
    with pytest.raises(ValueError, match="follower_pose"):
        ctrl.control(args[0], [0.0, 1.0], *args[2:])
    with pytest.raises(ValueError, match="state"):
        ctrl.control(*args, state=[0.0, 0.0])
    with pytest.raises(ValueError, match="leader_pose"):
        ctrl.control([np.nan, 0.0, 0.0], *args[1:])
