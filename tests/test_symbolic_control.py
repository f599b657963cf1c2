"""The control laws the simulator runs are the ones chapter 3 derives.

Each symbolic law of :mod:`formation_lib.symbolic.control` is lambdified and
compared, at many seeded random points, with the numeric formula of
:mod:`formation_lib._laws` (through ``.py_func``) and with the controllers'
``.control(...)``, which runs the compiled kernel code. Closed loops are
checked against finite differences of the numeric geometry along both
unicycles (an independent route to the same derivative). Then the
predictions of the analysis are checked in simulations: where a printed law
fails, it fails where the analysis says, and by the predicted amount.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import formation_lib as fl
from formation_lib import _laws as law
from formation_lib.symbolic import control as C
from formation_lib.symbolic import models as M

N = 200  # random points per check


@pytest.fixture(scope="module")
def rng():
    return np.random.default_rng(20230601)


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


# ---------------------------------------------------------------- random configurations

def random_configs(rng, n=N):
    """Leader and follower poses with sigma comfortably away from 0, inputs, gains."""
    xl, yl = rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)
    thl, thf = rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, n)
    c = rng.uniform(0.05, 0.3, n)
    sigma = rng.uniform(0.3, 3.0, n)
    phi = rng.uniform(-np.pi, np.pi, n)
    # follower axle from its front point P_f = P_l + sigma (cos(phi + thl), sin(phi + thl))
    xf = xl + sigma * np.cos(phi + thl) - c * np.cos(thf)
    yf = yl + sigma * np.sin(phi + thl) - c * np.sin(thf)
    return dict(xl=xl, yl=yl, thl=thl, xf=xf, yf=yf, thf=thf, c=c,
                vl=rng.uniform(-2, 2, n), wl=rng.uniform(-1.5, 1.5, n),
                sigma_d=rng.uniform(0.3, 2.0, n), phi_d=rng.uniform(-np.pi, np.pi, n))


@pytest.fixture(scope="module")
def geometry_funcs():
    """sigma, phi (definitions of (2.12)) and gamma, lambdified from the symbolic model."""
    sb = M.separation_bearing_model()
    ld, fo = sb.leader, sb.follower
    args = [ld.x, ld.y, ld.theta, fo.x, fo.y, fo.theta, sb.c]
    f_sigma = C.numeric(args, sb.sigma_def)
    f_phi = C.numeric(args, sb.phi_def)
    fs = sb.symbols
    f_gamma = C.numeric([fs.phi, ld.theta, fo.theta], sb.gamma_def)

    def geo(g):
        a = (g["xl"], g["yl"], g["thl"], g["xf"], g["yf"], g["thf"], g["c"])
        sigma, phi = f_sigma(*a), wrap(f_phi(*a))
        return sigma, phi, wrap(f_gamma(phi, g["thl"], g["thf"]))
    return geo


def poses(g, i):
    return ((g["xl"][i], g["yl"][i], g["thl"][i]), (g["xf"][i], g["yf"][i], g["thf"][i]),
            (g["vl"][i], g["wl"][i]))


def advance(g, uf, h):
    """Both robots moved exactly for time h under constant inputs (negative h: backwards)."""
    out = dict(g)
    out["xl"], out["yl"], out["thl"] = law.exact_step.py_func(g["xl"], g["yl"], g["thl"],
                                                              g["vl"], g["wl"], h)
    out["xf"], out["yf"], out["thf"] = law.exact_step.py_func(g["xf"], g["yf"], g["thf"],
                                                              uf[0], uf[1], h)
    return out


# ====================================================================== sliding mode basics

def test_reaching_laws_solutions_and_times():
    laws = C.reaching_laws()
    for name, rl in laws.items():
        assert rl.solution_residual == 0, name
        assert sp.simplify(rl.reaching_time - rl.reaching_time_quadrature) == 0, name
        # the solution reaches zero at the reaching time (for the power laws: its base,
        # s0^(1-alpha) - (1-alpha) K t, raised to the positive power 1/(1-alpha))
        sol = rl.solution.base if name.startswith("power") else rl.solution
        assert sp.simplify(sol.subs(rl.t, rl.reaching_time)) == 0, name
    # numeric reaching times by integrating each law with scipy, from s0 = 1.3
    from scipy.integrate import solve_ivp
    K, Q, a = 2.0, 1.5, 0.5
    for name, rl in laws.items():
        if name == "power_printed":
            continue
        vals = dict(zip(rl.params, (K, Q) if name == "proportional" else (K, a)))
        rate = C.numeric([rl.s], rl.rate.subs(vals))

        def hit(t, y, rate=rate):
            return y[0]
        hit.terminal = True
        sol = solve_ivp(lambda t, y, rate=rate: [rate(y[0])], (0, 10), [1.3], events=hit,
                        rtol=1e-10, atol=1e-12)
        t_r = float(rl.reaching_time.subs(vals).subs(rl.s0, 1.3))
        assert sol.t_events[0][0] == pytest.approx(t_r, rel=1e-5), name


def test_printed_power_rate_law_repels_negative_s():
    rl = C.reaching_laws()["power_printed"]
    K, a = rl.params
    # s * s_dot at s = -1: positive (moves away from the surface)
    assert rl.reachability.subs({rl.s: -1, K: 2, a: sp.Rational(1, 2)}) == 2
    good = C.reaching_laws()["power"]
    s = good.s
    assert sp.simplify(good.reachability + K * sp.Abs(s) ** (1 + a)) == 0


def test_reaching_law_control_general_system():
    rc = C.reaching_law_control()
    assert rc.s_dot_eq == 0
    Q, K = sp.symbols("Q K", positive=True)
    s = sp.Function("s")(rc.x, rc.t)
    assert sp.simplify(rc.s_dot_reach - (-Q * sp.Function("f_s")(s) - K * sp.sign(s))) == 0
    assert rc.u_eq_3_3_residual != 0


# ====================================================================== ISM

@pytest.fixture(scope="module")
def ism():
    return C.ism_derivation()


def _ism_library_law(d):
    """(3.20) with the library's choices, in the symbols ism_law takes."""
    sw = sp.symbols("sw_sigma sw_phi", real=True)
    u = d.u.subs({d.switching[0]: sw[0], d.switching[1]: sw[1]}).subs(d.library_substitutions)
    lam = sp.Symbol("lambda", positive=True)
    args = [d.sigma, d.phi, d.gamma, d.e[0], d.e[1], lam, d.k, sw[0], sw[1], d.r, d.c]
    return C.numeric(args, u), args


def test_ism_law_equals_numeric_formula(ism, rng):
    f, _ = _ism_library_law(ism)
    n = N
    sigma, phi, gam = rng.uniform(0.2, 3, n), rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)
    es, ep = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    lam, k, c = rng.uniform(0.1, 3, n), rng.uniform(0.5, 10, n), rng.uniform(0.05, 0.3, n)
    sws, swp = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    for ratio in (1.0, 1 / 3, 3 / 5):
        sym = np.array(f(sigma, phi, gam, es, ep, lam, k, sws, swp, ratio, c), dtype=float)
        num = law.ism_law.py_func(sigma, phi, gam, es, ep, 0 * es, 0 * ep, lam, k, k, sws, swp,
                                  ratio, c)
        np.testing.assert_allclose(sym.reshape(2, -1), np.array(num), rtol=1e-11, atol=1e-11)


@pytest.mark.parametrize("printed", [False, True])
def test_ism_step_cs_equals_symbolic(ism, rng, printed):
    """The batch kernel's ISM step (``_laws.ism_step_cs``: gamma's cosine and sine in place
    of gamma, q = p) is (3.20) with the library's choices, down to a near-singular sigma;
    with ``printed`` the gain matrix [[k, 0], [k, 0]] (both rows switch on S_sigma)."""
    f, _ = _ism_library_law(ism)
    n = N
    sigma = np.concatenate([rng.uniform(0.2, 3, n - 40), 10.0 ** rng.uniform(-9, -1, 40)])
    phi, gam = rng.uniform(-3, 3, n), rng.uniform(-np.pi, np.pi, n)
    es, ep = rng.uniform(-1, 1, n), rng.uniform(-np.pi, np.pi, n)
    xs, xp = rng.uniform(-0.5, 0.5, (2, n))
    lam, k, c = rng.uniform(0.1, 3, n), rng.uniform(0.5, 10, n), rng.uniform(0.05, 0.3, n)
    S = np.array([es + lam * xs, ep + lam * xp])
    for eps in (0.05, 0.0):
        sw = np.clip(S / eps, -1, 1) if eps > 0 else np.sign(S)
        swp = sw[0] if printed else sw[1]
        sym = np.array(f(sigma, phi, gam, es, ep, lam, k, sw[0], swp, 1.0, c), dtype=float)
        num = law.ism_step_cs.py_func(sigma, np.cos(gam), np.sin(gam), es, ep, xs, xp, lam, k,
                                      eps, printed, c)
        np.testing.assert_allclose(np.array(num[:2]), sym.reshape(2, -1), rtol=1e-11,
                                   atol=1e-11)
        np.testing.assert_allclose(np.array(num[2:]), S, rtol=1e-12, atol=1e-12)


def test_ism_controller_equals_symbolic(ism, rng, geometry_funcs):
    f, _ = _ism_library_law(ism)
    g = random_configs(rng, 60)
    sigma, phi, gam = geometry_funcs(g)
    sat = C.numeric([sp.Symbol("x")], C.sat(sp.Symbol("x")))
    cases = ((1.0, 7.0, 0.01, 1, 1), (1.2, 8.5, 0.3, 1, 3), (2.0, 3.0, 1.0, 3, 5))
    for (lam, k, eps, q, p) in cases:
        ctrl = fl.IntegralSlidingMode(lam=lam, k=k, epsilon=eps, q=q, p=p)
        for i in range(len(sigma)):
            state = rng.uniform(-0.5, 0.5, 2)
            es = g["sigma_d"][i] - sigma[i]
            ep = wrap(g["phi_d"][i] - phi[i])
            S = np.array([es, ep]) + lam * state
            u_sym = np.array(f(sigma[i], phi[i], gam[i], es, ep, lam, k, sat(S[0] / eps),
                               sat(S[1] / eps), q / p, g["c"][i]), dtype=float).ravel()
            lp, fp, ul = poses(g, i)
            out = ctrl.control(lp, fp, ul, g["sigma_d"][i], g["phi_d"][i], g["c"][i], state)
            np.testing.assert_allclose(out.u, u_sym, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose([out.internals["S_sigma"], out.internals["S_phi"]], S,
                                       rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(out.state_rate,
                                       np.sign([es, ep]) * np.abs([es, ep]) ** (q / p),
                                       rtol=1e-12, atol=1e-12)


def test_ism_closed_loop_matches_finite_differences(ism, rng, geometry_funcs):
    """S_dot = -k sat(S/eps) - L u_l: the leader term the print leaves out."""
    f, _ = _ism_library_law(ism)
    sw = sp.symbols("sw_sigma sw_phi", real=True)
    closed = ism.S_dot_closed.subs({ism.switching[0]: sw[0], ism.switching[1]: sw[1]})
    closed = closed.subs(ism.library_substitutions)
    fs = M.formation_symbols()
    ld = M.robot_symbols("l")
    f_closed = C.numeric([ism.k, sw[0], sw[1], fs.sigma, fs.phi, ld.v, ld.omega], closed)
    g = random_configs(rng, N)
    sigma, phi, gam = geometry_funcs(g)
    lam, k, eps, h = 1.3, 5.0, 0.2, 1e-6
    es, ep = g["sigma_d"] - sigma, wrap(g["phi_d"] - phi)
    I = rng.uniform(-0.3, 0.3, (2, N))
    S = np.array([es, ep]) + lam * I
    sws, swp = np.clip(S / eps, -1, 1)
    u = np.array(f(sigma, phi, gam, es, ep, lam, k, sws, swp, 1.0, g["c"]), dtype=float)
    u = u.reshape(2, -1)
    # z_dot by central differences of the geometry along both unicycles
    zp = geometry_funcs(advance(g, u, h))
    zm = geometry_funcs(advance(g, u, -h))
    sigma_dot = (zp[0] - zm[0]) / (2 * h)
    phi_dot = wrap(zp[1] - zm[1]) / (2 * h)
    S_dot_fd = np.array([-sigma_dot + lam * es, -phi_dot + lam * ep])
    S_dot_sym = np.array(f_closed(k, sws, swp, sigma, phi, g["vl"], g["wl"]),
                         dtype=float).reshape(2, -1)
    np.testing.assert_allclose(S_dot_fd, S_dot_sym, rtol=1e-5, atol=1e-5)
    # and the leader term is really there: without it the prediction is off
    Lu = np.array([-g["vl"] * np.cos(phi), g["vl"] * np.sin(phi) / sigma - g["wl"]])
    assert np.max(np.abs(S_dot_fd - (-k * np.array([sws, swp])))) > 0.1
    np.testing.assert_allclose(S_dot_fd, -k * np.array([sws, swp]) - Lu, rtol=1e-5, atol=1e-5)


def test_ism_structure(ism):
    assert ism.F_inv_residual == sp.zeros(2, 2)
    assert ism.S_dot_under_u_eq == sp.zeros(2, 1)
    Lu = ism.L * ism.u_l
    assert sp.simplify(ism.S_dot_under_printed_u_eq + ism.beta1 * Lu) == sp.zeros(2, 1)
    assert sp.simplify(ism.S_layer + ism.epsilon * Lu / ism.k) == sp.zeros(2, 1)


def test_ism_lyapunov_norm_and_leader_term(rng):
    ly = C.ism_lyapunov()
    S = ly.S
    k, v_l, w_l = sp.Symbol("k", positive=True), *sp.symbols("v_l omega_l", real=True)
    # with the leader at rest the residual is -k (|S|_1 - |S|_2) <= 0, zero only on the axes
    res0 = ly.V_dot_residual.subs({v_l: 0, w_l: 0})
    f = C.numeric([S[0], S[1], k], res0)
    vals = f(rng.uniform(-2, 2, N), rng.uniform(-2, 2, N), 3.0)
    assert np.all(vals <= 1e-12) and np.min(vals) < -0.1
    assert res0.subs({S[0]: 1, S[1]: 1, k: 1}) == sp.sqrt(2) - 2


def test_ism_finite_time(rng):
    ft = C.ism_finite_time()
    assert ft.solution_residual == 0
    assert ft.t_fin_residual == 0
    assert ft.quadrature(sp.Rational(1, 3)).is_finite
    assert ft.quadrature(1) == sp.oo and ft.quadrature(sp.Rational(5, 3)) == sp.oo
    f = C.numeric([ft.e0, ft.lam, ft.r], ft.t_fin)
    from scipy.integrate import solve_ivp
    for q, p in ((1, 3), (3, 5), (1, 5)):
        ctrl = fl.IntegralSlidingMode(lam=1.7, q=q, p=p)
        for e0 in rng.uniform(-2, 2, 5):
            assert ctrl.finite_time(e0) == pytest.approx(f(abs(e0), 1.7, q / p), rel=1e-12)
        # integrate e_dot = -lam sig(e, q/p) and find the time e reaches 0 from e0 = 0.8

        def hit(t, y):
            return y[0] - 1e-12
        hit.terminal = True
        r = q / p
        sol = solve_ivp(lambda t, y, r=r: [-1.7 * np.sign(y[0]) * abs(y[0]) ** r], (0, 20),
                        [0.8], events=hit, rtol=1e-11, atol=1e-14)
        assert sol.t_events[0][0] == pytest.approx(ctrl.finite_time(0.8), rel=1e-4)
    assert math.isinf(fl.IntegralSlidingMode(q=3, p=3).finite_time(0.5))


def test_ism_printed_gain_matrix_symbolic():
    gm = C.ism_gain_matrix()
    assert gm.det == 0 and gm.rank == 1
    assert gm.bearing_self_feedback == 0


# ---------------------------------------------------------------- ISM in simulation

def test_ism_sliding_variable_enters_layer_and_settles():
    """After |S_i(0)| / (k - max|(L u_l)_i|) every |S_i| <= epsilon, and S -> -eps L u_l / k.

    Outside the layer S_i S_i_dot <= -(k - |(L u_l)_i|) |S_i| (ism_lyapunov().channel_rate),
    so |S_i| falls at least at that rate until it reaches epsilon, and at |S_i| = epsilon
    it points inwards: the layer is invariant. Inside, S_dot = -(k/eps) S - L u_l, whose
    equilibrium -eps L u_l / k lies inside the layer because |L u_l| < k.
    """
    sc = fl.load_scenario("analysis-fixed")
    ctrl = sc.follower("ISM").controller
    r = fl.simulate(sc)
    S = np.stack([r["ISM"].internals["S_sigma"], r["ISM"].internals["S_phi"]])
    j = r.followers.index("ISM")
    ul = r["leader"].input
    Lu = np.stack([-ul[:, 0] * np.cos(r.phi[:, j]),
                   ul[:, 0] * np.sin(r.phi[:, j]) / r.sigma[:, j] - ul[:, 1]])
    margin = ctrl.k - np.max(np.abs(Lu), axis=1)
    assert np.all(margin > 0)
    eps = ctrl.epsilon
    np.testing.assert_allclose(S[:, 0], [r.e_sigma[0, j], r.e_phi[0, j]])  # S(0) = e(0) != 0
    for i in range(2):
        t_reach = max(abs(S[i, 0]) - eps, 0.0) / margin[i]
        after = r.t >= t_reach + 2 * sc.dt
        assert np.max(np.abs(S[i, after])) <= eps * (1 + 1e-9)
    np.testing.assert_allclose(S[:, -1], -eps * Lu[:, -1] / ctrl.k, rtol=1e-3)


def test_ism_start_on_surface_has_no_reaching_phase():
    sc = fl.load_scenario("analysis-fixed")
    ctrl = sc.follower("ISM").controller.replace(start_on_surface=True)
    r = fl.simulate(sc.with_follower("ISM", controller=ctrl).replace(duration=3.0))
    S = np.stack([r["ISM"].internals["S_sigma"], r["ISM"].internals["S_phi"]])
    assert np.max(np.abs(S[:, 0])) < 1e-12
    assert np.max(np.abs(S)) <= ctrl.epsilon * (1 + 1e-9)


def test_ism_printed_gain_matrix_loses_the_bearing():
    """With [[k, 0], [k, 0]] the bearing error settles where ism_gain_matrix predicts."""
    sc = fl.load_scenario("analysis-fixed")
    base = sc.follower("ISM").controller
    r_ok = fl.simulate(sc)
    r_pr = fl.simulate(sc.with_follower("ISM", controller=base.replace(gain_matrix="printed")))
    j = r_pr.followers.index("ISM")
    assert abs(r_ok.e_phi[-1, j]) < 1e-4
    gm = C.ism_gain_matrix()
    fs, ld = M.formation_symbols(), M.robot_symbols("l")
    offset = gm.bearing_offset.subs({gm.k1: base.k, gm.k2: base.k})
    f = C.numeric([fs.sigma, fs.phi, ld.v, ld.omega, sp.Symbol("lambda", positive=True)],
                  offset)
    fp = sc.follower("ISM")
    # the steady state solves e = offset(sigma_d, phi_d - e); the root between the start
    # (e_phi(0) = -0.13) and 0.6 rad, where e - offset changes sign
    from scipy.optimize import brentq
    e = brentq(lambda x: x - float(f(fp.sigma_d, fp.phi_d - x, 2.0, 1.0, base.lam)), -0.5, 0.6)
    assert abs(e) > 0.1
    assert r_pr.e_phi[-1, j] == pytest.approx(e, abs=2e-3)
    assert abs(r_pr.e_sigma[-1, j]) < 1e-4       # the separation is still held
    Sp = r_pr["ISM"].internals["S_phi"]
    slope = (Sp[-1] - Sp[-1001]) / (r_pr.t[-1] - r_pr.t[-1001])
    assert slope == pytest.approx(base.lam * e, rel=1e-2)   # S_phi drifts without bound


# ====================================================================== PID

def _pid_printed_numeric(sign):
    lw = C.pid_printed_law(sign)
    p = lw.symbols
    args = [*p.E, *p.I, *p.D, p.kp, p.ki, p.kd, *lw.arguments]
    return C.numeric(args, lw.u)


def test_pid_printed_and_structural_equal_numeric(rng):
    for sign in (1, -1):
        f = _pid_printed_numeric(sign)
        x = rng.uniform(-2, 2, (6, N))
        gains = rng.uniform(0, 5, (3, N))
        vl = rng.uniform(-2, 2, N)
        sym = np.array(f(*x, *gains, vl), dtype=float).reshape(2, -1)
        num = law.pid_printed_law.py_func(*x, *gains, vl, float(sign))
        np.testing.assert_allclose(sym, np.array(num), rtol=1e-12, atol=1e-12)


def _pid_corrected_numeric():
    lw = C.pid_corrected_law()
    p = lw.symbols
    args = [*p.E, *p.I, *p.D, p.kp, p.ki, p.kd, *lw.arguments]
    return C.numeric(args, lw.u)


def test_pid_corrected_equals_numeric(rng):
    f = _pid_corrected_numeric()
    x = rng.uniform(-2, 2, (6, N))
    gains = rng.uniform(0, 5, (3, N))
    g = random_configs(rng, N)
    rest = (g["thl"], g["thf"], g["vl"], g["wl"], g["sigma_d"], g["phi_d"], g["c"])
    sym = np.array(f(*x, *gains, *rest), dtype=float).reshape(2, -1)
    num = law.pid_task_space_law.py_func(*x, *gains, *rest)
    np.testing.assert_allclose(sym, np.array(num), rtol=1e-10, atol=1e-10)


def test_pid_controllers_equal_symbolic(rng, geometry_funcs):
    lf = M.leader_frame_errors()
    ld, fo = lf.leader, lf.follower
    fs = lf.symbols
    f_E = C.numeric([ld.x, ld.y, ld.theta, fo.x, fo.y, fo.theta, lf.c, fs.sigma_d, fs.phi_d],
                    lf.errors)
    funcs = {"printed": _pid_printed_numeric(1), "structural": _pid_printed_numeric(-1),
             "corrected": _pid_corrected_numeric()}
    g = random_configs(rng, 40)
    kp, ki, kd, tau = 2.0, 4.0, 0.2, 0.01
    for variant, f in funcs.items():
        ctrl = fl.PID(kp=kp, ki=ki, kd=kd, tau=tau, variant=variant)
        for i in range(40):
            lp, fp, ul = poses(g, i)
            E = np.array(f_E(*lp, *fp, g["c"][i], g["sigma_d"][i], g["phi_d"][i]),
                         dtype=float).ravel()
            state = rng.uniform(-0.5, 0.5, 4)
            D = (E - state[2:]) / tau
            if variant == "corrected":
                rest = (g["thl"][i], g["thf"][i], ul[0], ul[1], g["sigma_d"][i], g["phi_d"][i],
                        g["c"][i])
            else:
                rest = (ul[0],)
            u = np.array(f(*E, *state[:2], *D, kp, ki, kd, *rest), dtype=float).ravel()
            out = ctrl.control(lp, fp, ul, g["sigma_d"][i], g["phi_d"][i], g["c"][i], state)
            np.testing.assert_allclose(out.u, u, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose([out.internals[k] for k in ("E_tau", "E_v")], E,
                                       atol=1e-12)
            np.testing.assert_allclose(out.state_rate, np.concatenate([E, D]), rtol=1e-9,
                                       atol=1e-9)


def test_pid_corrected_error_dynamics_exact_and_numeric(rng):
    ed = C.pid_corrected_error_dynamics()
    assert ed.structure_residual == sp.zeros(2, 1)
    assert ed.M_M_inv == sp.eye(2)
    assert ed.residual == sp.zeros(2, 1)
    # numerically: finite differences of E along both unicycles under the corrected law
    lf = M.leader_frame_errors()
    ld, fo, fs = lf.leader, lf.follower, lf.symbols
    f_E = C.numeric([ld.x, ld.y, ld.theta, fo.x, fo.y, fo.theta, lf.c, fs.sigma_d, fs.phi_d],
                    lf.errors)
    g = random_configs(rng, N)
    E = np.array(f_E(g["xl"], g["yl"], g["thl"], g["xf"], g["yf"], g["thf"], g["c"],
                     g["sigma_d"], g["phi_d"]), dtype=float).reshape(2, -1)
    I, D = rng.uniform(-1, 1, (2, N)), rng.uniform(-1, 1, (2, N))
    kp, ki, kd = 2.0, 4.0, 0.2
    u = np.array(law.pid_task_space_law.py_func(E[0], E[1], I[0], I[1], D[0], D[1], kp, ki, kd,
                                                g["thl"], g["thf"], g["vl"], g["wl"],
                                                g["sigma_d"], g["phi_d"], g["c"]))
    h = 1e-6

    def E_at(gg):
        return np.array(f_E(gg["xl"], gg["yl"], gg["thl"], gg["xf"], gg["yf"], gg["thf"],
                            gg["c"], gg["sigma_d"], gg["phi_d"]), dtype=float).reshape(2, -1)
    E_dot = (E_at(advance(g, u, h)) - E_at(advance(g, u, -h))) / (2 * h)
    np.testing.assert_allclose(E_dot, -(kp * E + ki * I + kd * D), rtol=1e-6, atol=1e-6)


def test_pid_dimensions():
    d = C.pid_dimensions()
    Ld, Td = sp.symbols("L T", positive=True)
    assert d.continuous_v == {"kp": 1 / Td, "ki": Td ** -2, "kd": 1}
    assert d.continuous_omega["kp"] == 1 / (Ld * Td)
    assert all(v == Ld for v in d.ratio_v_over_omega.values())
    assert d.samples_v == {"kp": 1 / Td, "ki": 1 / Td, "kd": 1 / Td}
    p = C.pid_symbols()
    assert d.effective_gains["ki"].subs(d.Ts, sp.Rational(1, 1000)) == 1000 * p.ki


def _relative_rhs(ctrl, v, c, sigma_d, phi_d):
    """Closed loop in (X, Y, theta, I_tau, I_v, G_tau, G_v) via the controller's kernel code."""
    def rhs(x):
        out = ctrl.control((0.0, 0.0, 0.0), (x[0], x[1], x[2]), (v, 0.0), sigma_d, phi_d, c,
                           x[3:])
        vf, wf = out.u
        return np.concatenate([[vf * np.cos(x[2]) - v, vf * np.sin(x[2]), wf], out.state_rate])
    return rhs


@pytest.mark.parametrize("variant", ["printed", "structural", "corrected"])
def test_pid_linearisation_matches_kernel_jacobian(variant):
    lin = C.pid_line_linearisation(variant)
    p = C.pid_symbols()
    c_s, fs = M.offset_symbol(), M.formation_symbols()
    vals = {p.kp: 2.0, p.ki: 4.0, p.kd: 0.2, p.tau: 0.01, c_s: 0.1, lin.v: 1.0,
            fs.sigma_d: 0.5, fs.phi_d: math.pi / 2}
    A = np.array(lin.A.subs(vals), dtype=float)
    x0 = np.array([float(sp.sympify(lin.equilibrium[s]).subs(vals)) for s in lin.states])
    ctrl = fl.PID(kp=2.0, ki=4.0, kd=0.2, tau=0.01, variant=variant)
    rhs = _relative_rhs(ctrl, 1.0, 0.1, 0.5, math.pi / 2)
    np.testing.assert_allclose(rhs(x0), 0.0, atol=1e-12)
    h = 1e-6
    Jn = np.column_stack([(rhs(x0 + h * e) - rhs(x0 - h * e)) / (2 * h) for e in np.eye(7)])
    np.testing.assert_allclose(Jn, A, rtol=1e-6, atol=1e-4)
    cp = sp.Poly(lin.charpoly_filtered.subs(vals), lin.s)
    roots = np.sort_complex(np.roots([float(a) for a in cp.all_coeffs()]))
    eig = np.sort_complex(np.linalg.eigvals(Jn))
    np.testing.assert_allclose(roots, eig, rtol=1e-5, atol=1e-5)


def test_pid_structural_polynomial_and_condition():
    lin = C.pid_line_linearisation("structural")
    p = C.pid_symbols()
    c, v, s = M.offset_symbol(), lin.v, lin.s
    lateral = (1 + c * p.kd) * s ** 3 + (c * p.kp + v * p.kd) * s ** 2 + \
        (c * p.ki + v * p.kp) * s + v * p.ki
    longitudinal = (1 + p.kd) * s ** 2 + p.kp * s + p.ki
    assert sp.expand(lin.charpoly_ideal - lateral * longitudinal) == 0
    cond = C.pid_structural_condition()
    expected = (c * p.kp + v * p.kd) * (c * p.ki + v * p.kp) - (1 + c * p.kd) * v * p.ki
    assert sp.expand(cond.lhs - cond.rhs - expected) == 0
    thesis = {p.kp: 2, p.ki: 4, p.kd: sp.Rational(1, 5), c: sp.Rational(1, 10), v: 1}
    assert cond.subs(thesis) == sp.false
    corrected = C.pid_line_linearisation("corrected")
    assert sp.expand(corrected.charpoly_ideal - longitudinal ** 2 * (c * s + v) / c) == 0


def test_routh_hurwitz_against_roots(rng):
    s = sp.Symbol("s")
    agree = 0
    for _ in range(150):
        deg = int(rng.integers(1, 7))
        coeffs = list(rng.integers(-2, 6, deg + 1))
        coeffs[0] = int(rng.integers(1, 4))
        if coeffs[-1] == 0:
            coeffs[-1] = 1
        poly = sum(int(a) * s ** (deg - i) for i, a in enumerate(coeffs))
        rh = C.routh_hurwitz(poly, s)
        roots = np.roots(np.array(coeffs, dtype=float))
        if np.min(np.abs(roots.real)) < 1e-6:   # on the imaginary axis: marginal, skip
            continue
        assert rh.is_stable() == bool(np.all(roots.real < 0)), (coeffs, rh)
        agree += 1
    assert agree > 100
    # a symbolic case: s^3 + 2 s^2 + 3 s + a is stable iff 0 < a < 6
    a = sp.Symbol("a", real=True)
    rh = C.routh_hurwitz(s ** 3 + 2 * s ** 2 + 3 * s + a, s)
    assert rh.is_stable({a: 5}) and not rh.is_stable({a: 7}) and not rh.is_stable({a: -1})
    assert not C.routh_hurwitz(s ** 3 + s ** 2 + s + 1, s).is_stable()   # roots +-i


# ---------------------------------------------------------------- PID in simulation

def _line_scenario(controller, offset=(0.05, -0.04), theta=0.0, duration=10.0, v=1.0,
                   omega=0.0, sigma_d=0.5, phi_d=math.pi / 2, c=0.1):
    pd = np.array([sigma_d * math.cos(phi_d), sigma_d * math.sin(phi_d)])
    axle = pd + np.array(offset) - c * np.array([math.cos(theta), math.sin(theta)])
    return fl.scenario_from_dict({
        "name": "test-line", "duration": duration, "dt": 0.001, "c": c,
        "leader": {"pose": [0.0, 0.0, 0.0],
                   "motion": {"kind": "constant", "v": v, "omega": omega}},
        "followers": [{"name": "F", "leader": "leader", "pose": [*axle, theta],
                       "sigma_d": sigma_d, "phi_d": phi_d, "controller": controller.spec()}]})


def _front_error(r):
    i = r["F"].internals
    return np.hypot(i["E_tau"], i["E_v"])


def _dominant_root(lin, vals):
    cp = sp.Poly(lin.charpoly_filtered.subs(vals), lin.s)
    return float(np.max(np.roots([float(a) for a in cp.all_coeffs()]).real))


def test_printed_pid_diverges_on_the_line_at_the_predicted_rate():
    ctrl = fl.PID(kp=2.0, ki=4.0, kd=0.2, tau=0.01, variant="printed")
    sc = _line_scenario(ctrl, duration=4.0)
    try:
        r = fl.simulate(sc)
    except fl.SimulationDiverged as exc:
        r = exc.partial
    E = _front_error(r)
    assert E[-1] > 50 * E[0]
    p = C.pid_symbols()
    lin = C.pid_line_linearisation("printed")
    rate = _dominant_root(lin, {p.kp: 2, p.ki: 4, p.kd: 0.2, p.tau: 0.01,
                                M.offset_symbol(): 0.1, lin.v: 1.0})
    assert rate > 0
    # growth rate while the error is still small (before |E| first exceeds 20 |E(0)|)
    end = np.argmax(E > 20 * E[0])
    window = (E > 3 * E[0]) & (np.arange(len(E)) < end)
    slope = np.polyfit(r.t[window], np.log(E[window]), 1)[0]
    assert slope == pytest.approx(rate, rel=0.1)


def _linear_prediction(lin, vals, r, c=0.1):
    """|E(t)| of the linearised loop from the run's initial state (second method)."""
    from scipy.linalg import expm
    A = np.array(lin.A.subs(vals), dtype=float)
    eq = np.array([float(sp.sympify(lin.equilibrium[s]).subs(vals)) for s in lin.states])
    pose = r["F"].pose[0]
    st = r["F"].controller_state
    x0 = np.array([pose[0], pose[1], pose[2], st["integral_tau"][0], st["integral_v"][0],
                   st["filter_tau"][0], st["filter_v"][0]]) - eq
    step = expm(A * (r.t[1] - r.t[0]))          # recorded times are uniform
    xs = np.empty((len(r.t), 7))
    xs[0] = x0
    for k in range(1, len(r.t)):
        xs[k] = step @ xs[k - 1]
    return np.hypot(xs[:, 0], xs[:, 1] + c * xs[:, 2])   # E linearised: (dX, dY + c dtheta)


def test_structural_pid_unstable_at_thesis_gains_stable_with_routh_gains():
    p = C.pid_symbols()
    c_s, fs = M.offset_symbol(), M.formation_symbols()
    lin = C.pid_line_linearisation("structural")
    fixed = {p.kp: 2, p.kd: sp.Rational(1, 5), p.tau: sp.Rational(1, 100),
             c_s: sp.Rational(1, 10), lin.v: 1}
    geo = {fs.sigma_d: sp.Rational(1, 2), fs.phi_d: sp.pi / 2}
    # thesis gains violate the (filtered) Routh conditions and the run grows as predicted
    cond = C.pid_structural_condition(filtered=True)
    assert cond.subs({**fixed, p.ki: 4}) == sp.false
    thesis = fl.PID(kp=2.0, ki=4.0, kd=0.2, tau=0.01, variant="structural")
    r = fl.simulate(_line_scenario(thesis, duration=12.0))
    E = _front_error(r)
    assert _dominant_root(lin, {**fixed, p.ki: 4}) > 0
    assert np.max(E[r.t > 10.0]) > 20 * E[0]
    early = r.t <= 4.0
    pred = _linear_prediction(lin, {**fixed, **geo, p.ki: 4}, r)
    assert np.max(np.abs(E[early] - pred[early])) < 0.05 * np.max(E[early])
    # the ki the conditions allow, from the inequalities: an interval (0, ki_max)
    region = sp.Interval.open(0, sp.oo)
    for cnd in cond.args:
        region = region.intersect(sp.solve_univariate_inequality(cnd.subs(fixed), p.ki,
                                                                 relational=False))
    assert isinstance(region, sp.Interval) and region.start == 0
    ki_max = float(region.end)
    assert 0.5 < ki_max < 1.0
    ki = sp.nsimplify(0.5 * ki_max)
    assert cond.subs({**fixed, p.ki: ki}) == sp.true
    r2 = fl.simulate(_line_scenario(thesis.replace(ki=float(ki)), duration=30.0))
    E2 = _front_error(r2)
    assert _dominant_root(lin, {**fixed, p.ki: ki}) < 0
    pred2 = _linear_prediction(lin, {**fixed, **geo, p.ki: ki}, r2)
    assert np.max(np.abs(E2 - pred2)) < 0.05 * np.max(E2)
    assert np.max(E2[r2.t > 25.0]) < 0.2 * E2[0]


def test_corrected_pid_error_is_the_linear_pid_loop_on_any_path():
    """E_dot = -(kp E + ki I + kd D) exactly, so E(t) is the solution of that linear ODE."""
    from scipy.linalg import expm
    kp, ki, kd, tau = 2.0, 4.0, 0.2, 0.01
    ctrl = fl.PID(kp=kp, ki=ki, kd=kd, tau=tau)
    # per axis, states (E, I, G) with D = (E - G) / tau
    A = np.array([[-kp - kd / tau, -ki, kd / tau], [1.0, 0.0, 0.0], [1 / tau, 0.0, -1 / tau]])
    for omega in (0.0, 1.0):
        r = fl.simulate(_line_scenario(ctrl, offset=(0.3, -0.2), omega=omega, v=2.0,
                                       duration=6.0))
        i = r["F"].internals
        for name in ("E_tau", "E_v"):
            x0 = np.array([i[name][0], 0.0, i[name][0]])   # the filter starts at E(0)
            pred = np.array([(expm(A * t) @ x0)[0] for t in r.t[::100]])
            np.testing.assert_allclose(i[name][::100], pred, atol=1e-7)
        assert _front_error(r)[-1] < 1e-2 * _front_error(r)[0]


# ====================================================================== backstepping

@pytest.fixture(scope="module")
def bs():
    return C.bs_derivation()


def _bs_numeric(b, variant):
    v, w = b.control[variant]
    args = [b.x, b.y, b.theta, b.alpha, b.v_l, b.omega_l, b.sigma_d, b.phi_d, b.k1, b.k2, b.k3,
            b.c]
    return C.numeric(args, [v, w, b.theta_d_dot]), args


def test_bs_steps_follow(bs):
    assert bs.errors_residual == sp.zeros(3, 1)
    assert bs.rates_residual == sp.zeros(3, 1)
    assert bs.residual_3_41["corrected"] == sp.zeros(3, 1)
    r = bs.sigma_d * bs.omega_l * (sp.cos(bs.phi_d + bs.alpha) - sp.sin(bs.phi_d + bs.alpha))
    assert sp.simplify(bs.residual_3_41["printed"] - sp.Matrix([0, r, r / bs.c])) == \
        sp.zeros(3, 1)
    assert bs.residual_3_39[0] == 0 and bs.residual_3_39[1] == 0
    assert bs.residual_3_39[2] != 0


def test_bs_law_equals_numeric(bs, rng):
    x = rng.uniform(-1, 1, (3, N))
    alpha = rng.uniform(-np.pi, np.pi, N)
    vl, wl = rng.uniform(-2, 2, N), rng.uniform(-1.5, 1.5, N)
    sd, pd = rng.uniform(0.3, 2, N), rng.uniform(-np.pi, np.pi, N)
    k = rng.uniform(0.5, 10, (3, N))
    c = rng.uniform(0.05, 0.3, N)
    for variant, flag in (("corrected", 0.0), ("printed", 1.0)):
        f, _ = _bs_numeric(bs, variant)
        sym = np.array(f(*x, alpha, vl, wl, sd, pd, *k, c), dtype=float)
        num = np.array(law.backstepping_law.py_func(*x, alpha, vl, wl, sd, pd, *k, c, flag))
        np.testing.assert_allclose(sym, num, rtol=1e-11, atol=1e-11)
    lv = C.bs_lyapunov()
    fV = C.numeric([bs.x, bs.y, bs.theta, bs.k2, bs.k3, bs.c], lv.V)
    np.testing.assert_allclose(fV(*x, k[1], k[2], c),
                               law.backstepping_lyapunov.py_func(*x, k[1], k[2], c), rtol=1e-12)


def _bs_error_funcs():
    ce = M.cartesian_error_dynamics()
    ld, fo = ce.leader, ce.follower
    fs = ce.symbols
    args = [fs.sigma, fs.phi, ld.theta, fo.theta, fs.sigma_d, fs.phi_d, ce.theta_d]
    return C.numeric(args, ce.errors_sb)


def test_bs_controller_and_closed_loop(bs, rng, geometry_funcs):
    f_err = _bs_error_funcs()
    g = random_configs(rng, N)
    sigma, phi, _ = geometry_funcs(g)
    thd = g["thf"] + rng.uniform(-0.5, 0.5, N)
    err = np.array(f_err(sigma, phi, g["thl"], g["thf"], g["sigma_d"], g["phi_d"], thd),
                   dtype=float).reshape(3, -1)
    err[2] = wrap(err[2])
    alpha = g["thl"] - g["thf"]
    k1, k2, k3 = 10.0, 2.0, 1.0
    for variant in ("corrected", "printed"):
        f, _ = _bs_numeric(bs, variant)
        v, w, thd_dot = (np.array(a, dtype=float) for a in
                         f(*err, alpha, g["vl"], g["wl"], g["sigma_d"], g["phi_d"], k1, k2, k3,
                           g["c"]))
        ctrl = fl.Backstepping(k1=k1, k2=k2, k3=k3, variant=variant)
        for i in range(0, N, 5):
            lp, fp, ul = poses(g, i)
            out = ctrl.control(lp, fp, ul, g["sigma_d"][i], g["phi_d"][i], g["c"][i], [thd[i]])
            np.testing.assert_allclose(out.u, [v[i], w[i]], rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(out.state_rate, [thd_dot[i]], rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose([out.internals[n] for n in ("x_fe", "y_fe", "theta_fe")],
                                       err[:, i], atol=1e-12)
        # closed loop: finite differences of the errors along both unicycles
        h = 1e-6

        def errors_at(gg, thd_h):
            s_, p_, _ = geometry_funcs(gg)
            e = np.array(f_err(s_, p_, gg["thl"], gg["thf"], gg["sigma_d"], gg["phi_d"], thd_h),
                         dtype=float).reshape(3, -1)
            return e
        ep = errors_at(advance(g, (v, w), h), thd + h * thd_dot)
        em = errors_at(advance(g, (v, w), -h), thd - h * thd_dot)
        rates_fd = (ep - em) / (2 * h)
        cl = bs.closed_loop[variant]
        f_cl = C.numeric([bs.x, bs.y, bs.theta, bs.alpha, bs.omega_f, bs.omega_l, bs.sigma_d,
                          bs.phi_d, bs.k1, bs.k2, bs.k3, bs.c], cl)
        rates_sym = np.array(f_cl(*err, alpha, w, g["wl"], g["sigma_d"], g["phi_d"], k1, k2, k3,
                                  g["c"]), dtype=float).reshape(3, -1)
        np.testing.assert_allclose(rates_fd, rates_sym, rtol=1e-5, atol=1e-5)


def test_bs_lyapunov_symbolic():
    lv = C.bs_lyapunov()
    b = C.bs_derivation()
    assert sp.expand(lv.V_dot + b.k1 * b.x ** 2 + b.k2 * b.y ** 2 +
                     b.k3 ** 2 / b.k2 * b.theta ** 2) == 0
    assert sp.simplify(lv.V_dot_residual - b.k3 * (b.k3 - b.k2) * b.theta ** 2 / b.k2) == 0
    cross = sp.Poly(lv.V_dot_general, b.y, b.theta).coeff_monomial(b.y * b.theta)
    assert sp.simplify(cross - b.k3 * (lv.d / b.c - 1)) == 0


def test_bs_V_decreases_along_runs_as_derived():
    lv = C.bs_lyapunov()
    b = C.bs_derivation()
    f_Vdot = C.numeric([b.x, b.y, b.theta, b.k1, b.k2, b.k3], lv.V_dot)
    f_printed = C.numeric([b.x, b.y, b.theta, b.k1, b.k2, b.k3], lv.V_dot_printed)
    for name in ("analysis-fixed", "line-bs"):
        sc = fl.load_scenario(name)
        fname = "BS" if name == "analysis-fixed" else "F1"
        r = fl.simulate(sc.replace(duration=3.0))
        ctrl = sc.follower(fname).controller
        i = r[fname].internals
        V = i["V"]
        assert np.all(np.diff(V) <= 1e-12 * max(V[0], 1.0))
        assert V[-1] < 1e-6 * V[0]
        # V_dot <= -2 mu V with mu = min(k1, k2, k3 / c) (chapter 3): V <= V(0) exp(-2 mu t)
        mu = min(ctrl.k1, ctrl.k2, ctrl.k3 / sc.c)
        early = r.t < 2.0
        assert np.all(V[early] <= V[0] * np.exp(-2 * mu * r.t[early]) * (1 + 1e-6) + 1e-15)
        # V_dot by differences against the derived formula and the printed one
        dV = np.gradient(V, r.t)
        k = (ctrl.k1, ctrl.k2, ctrl.k3)
        derived = f_Vdot(i["x_fe"], i["y_fe"], i["theta_fe"], *k)
        printed = f_printed(i["x_fe"], i["y_fe"], i["theta_fe"], *k)
        window = (r.t > 0.01) & (r.t < 1.0)
        rel_derived = np.abs(dV[window] - derived[window]) / np.abs(derived[window])
        rel_printed = np.abs(dV[window] - printed[window]) / np.abs(derived[window])
        assert np.max(rel_derived) < 2e-3
        assert np.max(rel_printed) > 0.1


def test_printed_backstepping_circle_and_line():
    """On a circle the printed law parks theta_fe at r / k3; on a line it is the corrected law."""
    sc = fl.load_scenario("analysis-fixed")
    base = sc.follower("BS").controller
    r_c = fl.simulate(sc)
    r_p = fl.simulate(sc.with_follower("BS", controller=base.replace(variant="printed")))
    ic, ip = r_c["BS"].internals, r_p["BS"].internals
    assert abs(ic["theta_fe"][-1]) < 1e-6 and ic["V"][-1] < 1e-10
    eq = C.bs_printed_equilibrium()
    b = C.bs_derivation()
    f_theta = C.numeric([b.alpha, b.omega_l, b.sigma_d, b.phi_d, b.k3],
                        eq.equilibrium[b.theta])
    fp = sc.follower("BS")
    alpha = wrap(r_p["leader"].pose[-1, 2] - r_p["BS"].pose[-1, 2])
    predicted = float(f_theta(alpha, 1.0, fp.sigma_d, fp.phi_d, base.k3))
    assert abs(predicted) > 0.5
    assert ip["theta_fe"][-1] == pytest.approx(predicted, abs=1e-6)
    f_V = C.numeric([b.alpha, b.omega_l, b.sigma_d, b.phi_d, b.k2, b.k3, b.c],
                    eq.V_at_equilibrium)
    assert ip["V"][-1] == pytest.approx(float(f_V(alpha, 1.0, fp.sigma_d, fp.phi_d, base.k2,
                                                  base.k3, sc.c)), rel=1e-5)
    j = r_p.followers.index("BS")
    assert abs(r_p.e_sigma[-1, j]) < 1e-6 and abs(r_p.e_phi[-1, j]) < 1e-6
    # behind a leader on a straight line (omega_l = 0) the two laws are the same law; in
    # the thesis' chain only the first follower has such a leader
    line = fl.load_scenario("line-bs").replace(duration=2.0)
    first = line.follower("F1")
    printed_line = line.with_follower("F1", controller=first.controller.replace(
        variant="printed"))
    a, bb = fl.simulate(line), fl.simulate(printed_line)
    i = a.index("F1")
    np.testing.assert_array_equal(a.poses[:, i], bb.poses[:, i])
