"""Chapter 3's idea figures (formation_lib.studies._ch3_internal): their numbers and refusals.

Each number a caption glues is checked against a second source: the PID roots against
the polynomial sympy derives from the model (``pid_line_linearisation``), the reaching
times against the bound ``|s(0)| / (K - D)``, the layer entry time on a signal whose
answer is known, the backstepping ``V`` against the kernel's own and against the
exponential bound of theorem ch3-thm-bs.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import sympy as sp  # noqa: E402

import formation_lib as fl  # noqa: E402
from formation_lib.errors import ParameterError  # noqa: E402
from formation_lib.studies import _ch3_internal as c3  # noqa: E402
from formation_lib.studies import _sliding_internal as sd  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.mark.parametrize("tau", [None, 0.01, 0.2])
@pytest.mark.parametrize("gains", [(2.0, 4.0, 0.2), (4.0, 4.0, 0.0), (0.5, 8.0, 1.5)])
def test_pid_roots_are_the_models_loop(gains, tau):
    from formation_lib.symbolic import control as C

    lin = C.pid_line_linearisation("corrected")
    p = C.pid_symbols()
    poly = (lin.factors_ideal if tau is None else lin.factors_filtered)[-1]
    values = {p.kp: gains[0], p.ki: gains[1], p.kd: gains[2]}
    if tau is not None:
        values[p.tau] = tau
    P = sp.Poly(sp.expand(poly.subs(values)), lin.s)
    want = np.sort_complex(np.roots([float(a) for a in P.all_coeffs()]))
    got = np.sort_complex(c3.pid_error_roots(*gains, tau))
    assert np.allclose(got, want, rtol=1e-7, atol=1e-7)


def test_pid_roots_refuse_bad_gains():
    with pytest.raises(ParameterError, match="kp"):
        c3.pid_error_roots(-1.0, 4.0, 0.2)
    with pytest.raises(ParameterError, match="tau"):
        c3.pid_error_roots(2.0, 4.0, 0.2, tau=0.0)
    with pytest.raises(ParameterError, match="n must be"):
        c3.pid_error_response(2.0, 4.0, 0.2, n=1)


def test_pid_figure_draws_the_controllers_gains():
    ctrl = fl.load_scenario("analysis-fixed").follower("PID").controller
    fig, (a, b) = plt.subplots(1, 2)
    c3.draw_pid_loop(a, ctrl)
    text = " ".join(t.get_text() for t in a.texts)
    assert f"$K_p$={ctrl.kp:g}" in text and f"$K_d$={ctrl.kd:g}" in text
    roots = c3.draw_pid_roots(b, ctrl.kp, ctrl.ki, ctrl.kd, ctrl.tau)
    assert np.all(roots.real < 0)            # the corrected loop is stable
    with pytest.raises(ParameterError, match="PID"):
        c3.draw_pid_loop(a, fl.load_scenario("analysis-fixed").follower("BS").controller)
    with pytest.raises(ParameterError, match="kd_range"):
        c3.draw_pid_roots(b, 2.0, 4.0, 0.2, kd_range=(1.0, 0.5))


def test_phase_portrait_reaches_within_the_bound():
    runs = [sd.simulate_scalar_smc(rate=1000.0, x0=x0) for x0 in c3.PHASE_STARTS]
    fig, ax = plt.subplots()
    reach = c3.draw_smc_phase_portrait(ax, runs, lam=runs[0].lam)
    for r, t_r in zip(runs, reach, strict=True):
        s0 = abs(r.x_dot[0] + r.lam * r.x[0])
        # |s| falls at least at K - D until the sign band: the reaching time is bounded
        assert t_r is not None and 0 <= t_r <= s0 / (r.k - r.disturbance) + 1 / r.rate
    with pytest.raises(ParameterError, match="lam"):
        c3.draw_smc_phase_portrait(ax, runs, lam=0.0)


def test_layer_entry_time_on_a_known_signal():
    t = np.linspace(0.0, 1.0, 101)
    S = np.column_stack([np.exp(-10 * t), 0.001 * np.ones_like(t)])
    # exp(-10 t) <= 0.01 from t = ln(100) / 10 = 0.4605...: the first sample after it
    assert c3.layer_entry_time(t, S, 0.01) == pytest.approx(0.47)
    assert c3.layer_entry_time(t, 0.001 * np.ones_like(t), 0.01) == 0.0
    assert c3.layer_entry_time(t, np.ones_like(t), 0.01) is None
    with pytest.raises(ParameterError, match="epsilon"):
        c3.layer_entry_time(t, S, 0.0)


def test_ism_layer_figure_and_run():
    sc = fl.load_scenario("analysis-fixed")
    eps = sc.follower("ISM").controller.epsilon
    r = fl.simulate(sc.replace(duration=2.0))
    fig, ax = plt.subplots()
    t_in = c3.draw_ism_layer(ax, r, "ISM", eps, t_max=0.5)
    ints = r["ISM"].internals
    after = r.t >= t_in
    assert np.all(np.abs(ints["S_sigma"][after]) <= eps)
    assert np.all(np.abs(ints["S_phi"][after]) <= eps)
    assert np.any(np.abs(ints["S_sigma"][r.t < t_in]) > eps)
    # the twin runs the same follower alone: the same sliding variables
    r2, t_in2, _band = c3.ism_layer_run(duration=2.0)
    assert t_in2 == pytest.approx(t_in)
    with pytest.raises(ParameterError, match="not an ISM"):
        c3.ism_layer_spec(follower="PID")


def test_bs_levels_follow_the_theorem():
    ctrl = fl.load_scenario("analysis-fixed").follower("BS").controller
    c = fl.load_scenario("analysis-fixed").c
    _r, path = c3.bs_gains_run(ctrl.k1, ctrl.k2, ctrl.k3)
    mu = min(ctrl.k1, ctrl.k2, ctrl.k3 / c)
    # theorem ch3-thm-bs: V(t) <= V(0) exp(-2 mu t), up to the rounding floor of V
    bound = path.V[0] * np.exp(-2 * mu * path.t)
    assert np.all(path.V <= bound * (1 + 1e-9) + 1e-20)
    fig, (a, b) = plt.subplots(1, 2)
    times = c3.draw_bs_levels(a, path, levels=4, ax_time=b)
    # each level set is drawn at the first instant V fell tenfold more
    for k, t in enumerate(times):
        i = int(np.searchsorted(path.t, t))
        assert path.V[i] <= path.V[0] * 10.0 ** -k < (path.V[i - 1] if i else np.inf)
    with pytest.raises(ParameterError, match="levels"):
        c3.draw_bs_levels(a, path, levels=0)
    with pytest.raises(ParameterError, match="k2"):
        c3.bs_level_path(_r, "BS", c, 0.0, ctrl.k3)


def test_twin_controls_are_accepted_by_the_controllers():
    # every slider end builds a controller the library accepts
    for controls, make in ((c3.pid_roots_controls(), lambda v: fl.PID(**v)),
                           (c3.bs_gains_controls(), lambda v: fl.Backstepping(**v))):
        start = {c.key: c.value for c in controls}
        for c in controls:
            for end in (c.min, c.max):
                make({**start, c.key: end})
    start = {c.key: c.value for c in c3.ism_layer_controls()}
    for c in c3.ism_layer_controls():
        for end in (c.min, c.max):
            v = {**start, c.key: end}
            fl.IntegralSlidingMode(k=v["k"], lam=v["lam"], epsilon=v["epsilon"])
