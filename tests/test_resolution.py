"""The boundary-layer resolution check: RK4's limit, what it flags, and that it is right.

The limit comes from sympy (the stability polynomial), not from a run. That a flagged
run is an artefact is shown by a second method: the same scenario at a finer step.
The terminal ISM's error floor (a root of RK4's scaled step) is checked against the
scalar RK4 iteration itself and against the simulator's runs at two steps.
"""

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import formation_lib as fl
from formation_lib.resolution import (
    RK4_STABILITY_LIMIT,
    boundary_layer_resolution,
    rk4_terminal_fixed_point,
    terminal_error_floor,
    unresolved_message,
    unstable_sampled_message,
)

#: The scenario of the tests below: the 5.4 tuning's follower, one robot, no limits hit
#: at these gains, continuous-time control.
BASE = "analysis-fixed"
ROOT = Path(__file__).resolve().parent.parent


def _ism(step_ratio: float, dt: float = 0.002, k: float = 7.0) -> fl.Scenario:
    """``BASE`` at ``dt`` with ``epsilon`` chosen so that ``(k / epsilon) dt = step_ratio``."""
    sc = fl.load_scenario(BASE).replace(dt=dt)
    law = sc.followers[0].controller.replace(k=k, epsilon=k * dt / step_ratio)
    return sc.with_follower(sc.followers[0].name, controller=law)


def _wheel_total_variation(sc: fl.Scenario, refine: int) -> float:
    """Total variation (rad/s) of the follower's angular rate, at ``dt / refine``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fl.ResolutionWarning)
        run = fl.simulate(sc.replace(dt=sc.dt / refine), record_every=refine)
    return float(np.abs(np.diff(run.inputs[:, 1], axis=0)).sum())


def test_limit_is_the_real_root_of_rk4s_stability_polynomial():
    z = sp.symbols("z")
    stability = sum(z**n / sp.factorial(n) for n in range(5))
    roots = [r for r in sp.real_roots(sp.Poly(stability - 1, z)) if r != 0]
    assert len(roots) == 1
    assert float(sp.N(-roots[0], 30)) == pytest.approx(RK4_STABILITY_LIMIT, rel=1e-15)
    # and the polynomial amplifies just beyond it, not just inside
    amp = sp.lambdify(z, stability)
    inside, beyond = -RK4_STABILITY_LIMIT * (1 - 1e-6), -RK4_STABILITY_LIMIT * (1 + 1e-6)
    assert abs(amp(inside)) < 1 < abs(amp(beyond))


def test_reports_every_continuous_ism_follower_and_only_those():
    line = fl.load_scenario("line-ism")
    report = boundary_layer_resolution(line)
    assert [r.follower for r in report] == [f.name for f in line.followers]
    for r, f in zip(report, line.followers):
        assert r.rate == f.controller.k / f.controller.epsilon and r.dt == line.dt
        assert r.resolved and unresolved_message(line) is None
    assert boundary_layer_resolution(fl.load_scenario("line-pid")) == ()
    sampled = _ism(10.0).replace(sampling_rate=50.0)
    assert boundary_layer_resolution(sampled) == ()           # the sampled law's own band
    sign = _ism(1.0)
    sign = sign.with_follower(sign.followers[0].name,
                              controller=sign.followers[0].controller.replace(epsilon=0.0))
    assert boundary_layer_resolution(sign) == ()              # no layer to resolve


@pytest.mark.parametrize("ratio", [RK4_STABILITY_LIMIT * 0.999, RK4_STABILITY_LIMIT * 1.001])
def test_flag_switches_at_the_limit(ratio):
    (r,) = boundary_layer_resolution(_ism(ratio))
    assert r.step_ratio == pytest.approx(ratio, rel=1e-12)
    assert r.resolved == (ratio < RK4_STABILITY_LIMIT)
    assert r.largest_dt == pytest.approx(0.002 * RK4_STABILITY_LIMIT / ratio, rel=1e-12)


def test_simulate_warns_with_the_numbers_and_the_way_out():
    sc = _ism(6.0)
    with pytest.warns(fl.ResolutionWarning) as caught:
        fl.simulate(sc, record_every=50)
    text = str(caught[0].message)
    assert "ISM" in text and "(k / epsilon) dt = 6" in text and "dt <= 0.000928" in text
    with warnings.catch_warnings():
        warnings.simplefilter("error", fl.ResolutionWarning)
        fl.simulate(_ism(1.0), record_every=50)               # resolved: silent


def test_simulate_batch_warns_once_naming_the_count():
    with pytest.warns(fl.ResolutionWarning, match=r"^1 of 3 batch members.*member 1:") as caught:
        fl.simulate_batch([_ism(1.0), _ism(6.0), _ism(2.0)], record_every=50)
    assert len([w for w in caught if issubclass(w.category, fl.ResolutionWarning)]) == 1


def test_a_flagged_run_is_an_artefact_of_dt_and_a_resolved_one_is_not():
    # Second method: the same scenario at a step eight times finer (every layer here then
    # sits at most at 10/8 of dt's ratio) is the reference. A run well inside the limit
    # agrees with it to 1 %; a flagged one does not.
    error = {}
    for ratio in (0.5, 1.0, 2.0, 6.0, 10.0):
        coarse = _wheel_total_variation(_ism(ratio), 1)
        fine = _wheel_total_variation(_ism(ratio), 8)
        error[ratio] = abs(coarse - fine) / fine
    assert error[0.5] < 0.01 and error[1.0] < 0.01
    assert error[6.0] > 0.1 and error[10.0] > 0.1
    # The limit is where the layer turns unstable, not where the run is accurate: the
    # error grows with the ratio already inside it.
    assert error[0.5] < error[1.0] < error[2.0]


def test_a_flagged_run_moves_with_its_last_bits_and_a_resolved_one_does_not():
    # Why the batch's 1e-9 agreement with the single runs cannot hold for such a member:
    # its own single run is not a function of its inputs at that level.
    def spread(sc):
        f = sc.followers[0]
        moved = [sc.with_follower(f.name, pose=(f.pose[0] + dx, *f.pose[1:]))
                 for dx in (0.0, 1e-15, 1e-13)]
        values = [_wheel_total_variation(m, 1) for m in moved]
        return (max(values) - min(values)) / min(values)

    assert spread(_ism(10.0)) > 1e-3
    assert spread(_ism(1.0)) < 1e-8


def test_a_panel_shows_the_warning_as_a_caveat_and_still_draws_the_run():
    from formation_lib.interactive.params import run_values

    with warnings.catch_warnings():
        warnings.simplefilter("error", fl.ResolutionWarning)  # none may escape the panel
        thin = run_values("line-ism", {"k": 25.0, "epsilon": 0.005})   # slider ends
        wide = run_values("line-ism", {"k": 25.0, "epsilon": 0.01})
    assert thin.ok and "not resolved" in thin.caveat and "(k / epsilon) dt = 5" in thin.caveat
    assert wide.ok and wide.caveat == ""


def test_the_in_browser_engine_gives_pythons_messages(tmp_path):
    from noderun import run_cases

    cases = []
    for name in ("line-ism", "line-pid", "figure-eight-ism"):
        cases.append(fl.load_scenario(name))
    for ratio in (1.0, RK4_STABILITY_LIMIT * 0.999, RK4_STABILITY_LIMIT * 1.001, 6.0):
        cases.append(_ism(ratio))
    three = fl.load_scenario("line-ism")
    for f, eps in zip(three.followers[:3], (0.01, 0.002, 0.001)):      # two of four, worst 8.5
        three = three.with_follower(f.name, controller=f.controller.replace(epsilon=eps))
    cases.append(three)
    cases.append(_ism(6.0).replace(sampling_rate=50.0))
    n_continuous = len(cases)
    # sampled: stable and unstable layers, with and without delay, a terminal form, a PID
    for a, rate, delay in ((0.9, 500.0, 0), (2.2, 500.0, 0), (0.99, 250.0, 1), (1.01, 250.0, 1),
                           (0.6, 100.0, 2), (14.0, 50.0, 3)):
        cases.append(_sampled_ism(a, rate, delay))
    cases.append(_sampled_ism(2.5, 200.0, 0, q=1, p=3))
    cases.append(three.replace(sampling={"rate": 50.0, "delay": 0.02}))
    cases.append(fl.load_scenario("line-pid").replace(sampling_rate=50.0))
    runner = tmp_path / "run.mjs"
    runner.write_text(
        'import { readFileSync, writeFileSync } from "node:fs";\n'
        'import { scenarioFromDict } from "../book/_static/live/engine/scenario.mjs";\n'
        'import { unresolvedMessage, unresolvedMessageOfSpec, unstableSampledMessage,'
        ' caveatOfSpec } from "../book/_static/live/engine/resolution.mjs";\n'
        'const specs = JSON.parse(readFileSync(process.argv[2], "utf8"));\n'
        'writeFileSync(process.argv[3], JSON.stringify(specs.map((s) => {\n'
        '  const sc = scenarioFromDict(s);\n'
        '  return [unresolvedMessage(sc), unresolvedMessageOfSpec(s), unstableSampledMessage(sc),'
        ' caveatOfSpec(s)];\n'
        '})));\n'
        .replace("../book", f"{ROOT}/book"))
    got = run_cases(runner, [sc.to_dict() for sc in cases], tmp_path)
    want = [unresolved_message(sc) for sc in cases]
    want_sampled = [unstable_sampled_message(sc) for sc in cases]
    assert [g[0] for g in got] == want
    assert [g[1] for g in got] == want     # the panel's shortcut (the table ran)
    assert [g[2] for g in got] == want_sampled
    # the panel's caveat: run_values' (the two never meet: a run is sampled or it is not)
    assert [g[3] for g in got] == [m or s for m, s in zip(want, want_sampled)]
    assert [m is not None for m in want[:n_continuous]] == [False] * 5 + [True] * 3 + [False]
    assert "of 'F2', 'F3' is not resolved" in want[n_continuous - 2]
    assert "= 8.5 exceeds" in want[n_continuous - 2]
    # the last of the first group is sampled too: a = 3000 1/s / 50 Hz = 60
    assert [m is not None for m in want_sampled] == (
        [False] * (n_continuous - 1) + [True]
        + [False, True, False, True, False, True, True, True, False])
    assert "a = T k / epsilon = 60 is at least" in want_sampled[n_continuous - 1]
    assert "of 'F1', 'F2', 'F3', 'F4' is unstable at 50 Hz with 1 period(s)" in want_sampled[-2]


def test_the_in_browser_engine_has_pythons_sampled_limits(tmp_path):
    from noderun import run_cases

    from formation_lib._checks import sampled_layer_limit

    runner = tmp_path / "run.mjs"
    runner.write_text(
        'import { readFileSync, writeFileSync } from "node:fs";\n'
        'import { sampled_layer_limit } from "../book/_static/live/engine/checks.gen.mjs";\n'
        'const ns = JSON.parse(readFileSync(process.argv[2], "utf8"));\n'
        'writeFileSync(process.argv[3], JSON.stringify(ns.map(sampled_layer_limit)));\n'
        .replace("../book", f"{ROOT}/book"))
    ns = list(range(1001))                    # every delay check_delay accepts
    got = run_cases(runner, ns, tmp_path)
    # the engine's Math.sin and the C library's may differ in the last bit
    for n, g in zip(ns, got):
        want = sampled_layer_limit(n)
        assert abs(g - want) <= math.ulp(want), n


def test_continuous_regime_of_chapter_3_follows_rk4_not_the_held_control():
    from formation_lib.studies import _sliding_internal as sliding

    # RK4's factor per step has no real root, so a continuous run's layer never zig-zags
    z = sp.symbols("z")
    stability = sp.Poly(sum(z**n / sp.factorial(n) for n in range(5)), z)
    assert sp.real_roots(stability) == []
    k, dt = 7.0, 0.001
    for kappa, held, continuous in ((0.7, "smooth", "smooth"), (1.5, "zig-zag", "smooth"),
                                    (2.5, "chattering", "smooth"),
                                    (3.5, "chattering", "numerical chattering")):
        eps = k * dt / kappa
        assert sliding.layer_regime(k, eps, 1.0 / dt) == held
        assert sliding.continuous_layer_regime(k, eps, dt) == continuous
    assert sliding.continuous_layer_regime(k, 0.0, dt) == "chattering"
    with pytest.raises(fl.ParameterError, match="dt"):
        sliding.continuous_layer_regime(k, 0.01, 0.0)
    # and the run agrees: inside the limit the continuous ISM's omega does not reverse
    # at every step, as it does beyond it
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fl.ResolutionWarning)
        inside = sliding.ism_sampled_run(epsilon=k * dt / 2.5, rate=None)
        beyond = sliding.ism_sampled_run(epsilon=k * dt / 3.5, rate=None)
    assert inside.regime == "smooth" and beyond.regime == "numerical chattering"
    assert inside.omega_reversals_per_second < 1.0 < 100.0 < beyond.omega_reversals_per_second


# ------------------------------------------------------------ the terminal ISM's error floor

def _rk4_scalar_limit(lam: float, ratio: float, dt: float, e0: float = 0.3) -> float:
    """Where plain RK4 on de/dt = -lam sig(e)^ratio ends: the second method (iteration)."""
    def rate(e):
        return -lam * np.sign(e) * abs(e) ** ratio
    e = e0
    for _ in range(20_000):
        k1 = rate(e)
        k2 = rate(e + 0.5 * dt * k1)
        k3 = rate(e + 0.5 * dt * k2)
        k4 = rate(e + dt * k3)
        e, before = e + dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6, e
        if e == before:
            break
    return e


@pytest.mark.parametrize("q, p, lam, dt", [(1, 3, 1.0, 1e-3), (1, 3, 2.5, 2e-3),
                                           (3, 5, 1.0, 1e-3), (1, 5, 0.7, 5e-4),
                                           (7, 9, 3.0, 1e-3)])
def test_the_terminal_floor_is_where_the_rk4_iteration_stops(q, p, lam, dt):
    law = fl.IntegralSlidingMode(lam=lam, k=7.0, q=q, p=p)
    floor = terminal_error_floor(law, dt)
    reached = _rk4_scalar_limit(lam, q / p, dt)
    assert floor > 0.0
    assert reached == pytest.approx(floor, rel=1e-9)


def test_the_floor_scaling_follows_from_the_step():
    # e = s x with s = (lam dt)^(1 / (1 - r)) turns a stage's argument e + c dt k, with
    # k = -lam e^r (e > 0), into s (x - c x^r): the step in x has no parameter left
    lam, dt, x, c = sp.symbols("lambda dt x c", positive=True)
    for r in (sp.Rational(1, 3), sp.Rational(3, 5), sp.Rational(1, 5)):
        s = (lam * dt) ** (1 / (1 - r))
        stage = s * x + c * dt * (-lam * (s * x) ** r)
        assert sp.simplify(sp.powsimp(stage / s - (x - c * x ** r), force=True)) == 0
    # the unscaled iteration (the second method) moves with (lam dt)^(1 / (1 - r)), and in
    # units of it stops at x_r
    for q, p in ((1, 3), (3, 5)):
        r = q / p
        coarse, fine = (_rk4_scalar_limit(1.0, r, dt) for dt in (1e-3, 5e-4))
        assert coarse / fine == pytest.approx(2.0 ** (1.0 / (1.0 - r)), rel=1e-9)
        assert coarse / 1e-3 ** (1 / (1 - r)) == pytest.approx(rk4_terminal_fixed_point(r),
                                                               rel=1e-9)


def test_a_plain_ism_has_no_floor_and_bad_input_is_named():
    assert terminal_error_floor(fl.IntegralSlidingMode(lam=1.0, k=7.0), 1e-3) == 0.0
    with pytest.raises(ValueError, match="dt must be"):
        terminal_error_floor(fl.IntegralSlidingMode(lam=1.0, k=7.0, q=1, p=3), 0.0)
    with pytest.raises(ValueError, match="ratio must be in"):
        rk4_terminal_fixed_point(1.0)
    with pytest.raises(TypeError, match="controller must be"):
        terminal_error_floor(fl.PID(kp=1.0, ki=0.0, kd=0.0), 1e-3)


def test_a_terminal_run_on_its_surface_stops_at_the_floor():
    # The thesis' circle, the ISM started on its surface with q/p = 1/3: there its
    # separation error obeys the theorem's ODE, so the run's tail sits at the scalar
    # floor (within the loop's other terms, a few per cent), and halving dt divides it by
    # 2^(1 / (1 - r)) = 2^1.5.
    sc = fl.load_scenario(BASE)
    law = sc.follower("ISM").controller.replace(q=1, p=3, start_on_surface=True)
    tails = {}
    for dt in (1e-3, 5e-4):
        run = fl.simulate(sc.with_follower("ISM", controller=law).replace(duration=6.0, dt=dt))
        e = run.e_sigma[run.t > 4.0, run.followers.index("ISM")]
        assert np.ptp(e) < 1e-3 * abs(e).max(), "the tail is not held at one value"
        tails[dt] = abs(float(e[-1]))
    for dt, tail in tails.items():
        assert tail == pytest.approx(terminal_error_floor(law, dt), rel=0.05)
    assert tails[1e-3] / tails[5e-4] == pytest.approx(2.0 ** 1.5, rel=0.05)


# --------------------------------------------------------------------------- sampled layer


def _sampled_ism(a: float, rate: float, delay_periods: int = 0, **law) -> fl.Scenario:
    """Section 4.5.1's ISM follower alone, sampled at ``rate`` (Hz) with ``delay_periods``
    periods of delay, its ``epsilon`` chosen so that ``T k / epsilon = a``."""
    from formation_lib.studies.montecarlo import single_follower

    sc = single_follower(fl.load_scenario(BASE), "ISM")
    f = sc.followers[0]
    ctrl = f.controller.replace(epsilon=f.controller.k / (a * rate), **law)
    return sc.with_follower(f.name, controller=ctrl).replace(
        sampling={"rate": rate, "delay": delay_periods / rate})


def _late_chattering(sc: fl.Scenario) -> float:
    """Total variation (rad/s) of the follower's angular rate after t = 5 s."""
    from formation_lib.signals import chattering

    r = fl.simulate(sc)
    return chattering(r.t, r.inputs[:, 1, 1], t_start=5.0)["total_variation"]


def _bisected_limit(n: int) -> float:
    """The largest ``a`` whose ``z^(n+1) - z^n + a`` has every root inside the unit circle,
    by bisection on numpy's roots (a second method, not the closed form)."""
    def stable(a):
        poly = [1.0, -1.0] + [0.0] * (n - 1) + [a] if n else [1.0, a - 1.0]
        return np.abs(np.roots(poly)).max() < 1.0

    lo, hi = 1e-3, 2.5
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


@pytest.mark.parametrize("n", range(6))
def test_sampled_limit_is_where_the_delayed_layers_roots_leave_the_unit_circle(n):
    from formation_lib._checks import sampled_layer_limit

    limit = sampled_layer_limit(n)
    assert limit == pytest.approx(_bisected_limit(n), abs=1e-9)
    # and exactly: at that a the root z = exp(i pi / (2n + 1)) is on the circle
    z, a = sp.exp(sp.I * sp.pi / (2 * n + 1)), 2 * sp.sin(sp.pi / (4 * n + 2))
    assert abs(complex(sp.N(z ** (n + 1) - z ** n + a, 30))) < 1e-25
    assert float(a) == pytest.approx(limit, rel=1e-15)


def test_sampled_limit_refuses_a_delay_that_is_not_a_whole_number():
    from formation_lib._checks import sampled_layer_limit

    for bad in (-1, 1.5, math.nan):
        with pytest.raises(fl.ParameterError, match="delay_periods must be a whole number >= 0"):
            sampled_layer_limit(bad)


def test_sampled_report_covers_every_layered_ism_and_names_the_way_out():
    from formation_lib.resolution import sampled_layer_stability, unstable_sampled_message

    line = fl.load_scenario("line-ism")
    assert sampled_layer_stability(line) == ()                      # continuous: RK4's check
    at50 = line.replace(sampling={"rate": 50.0, "delay": 0.02})
    report = sampled_layer_stability(at50)
    assert [r.follower for r in report] == [f.name for f in line.followers]
    k, eps = line.followers[0].controller.k, line.followers[0].controller.epsilon
    for r in report:
        assert r.ratio == pytest.approx(k / eps / 50.0) and r.delay_periods == 1
        assert r.limit == pytest.approx(1.0) and not r.stable
        assert r.lowest_sampling_rate == pytest.approx(k / eps)
    msg = unstable_sampled_message(at50)
    assert "unstable at 50 Hz with 1 period(s) of delay" in msg
    assert f"= {k / eps / 50.0:.3g} is at least" in msg and f"above {k / eps:.3g} Hz" in msg
    # wide enough for one period of delay: stable; a PID and the sign function: no layer
    wide = at50
    for f in line.followers:
        wide = wide.with_follower(f.name, controller=f.controller.replace(epsilon=2 * k / 50.0))
    assert all(r.stable for r in sampled_layer_stability(wide))
    assert unstable_sampled_message(wide) is None
    assert sampled_layer_stability(fl.load_scenario("line-pid").replace(sampling_rate=50.0)) == ()
    sign = at50.with_follower(line.followers[0].name,
                              controller=line.followers[0].controller.replace(epsilon=0.0))
    assert len(sampled_layer_stability(sign)) == len(line.followers) - 1
    # a terminal form has the same layer gain once sampled
    terminal = at50.with_follower(line.followers[0].name,
                                  controller=line.followers[0].controller.replace(q=1, p=3))
    assert sampled_layer_stability(terminal)[0].rate == pytest.approx(k / eps)


@pytest.mark.parametrize("delay_periods", [0, 1])
def test_the_sampled_limit_separates_smooth_runs_from_chattering_ones(delay_periods):
    from formation_lib._checks import sampled_layer_limit

    limit = sampled_layer_limit(delay_periods)
    # at 500 Hz the held command hardly turns the robot: the limit is where the layer's
    # map puts it (below it the rate's total variation is about 1e-4 rad/s, above 1e5)
    assert _late_chattering(_sampled_ism(0.9 * limit, 500.0, delay_periods)) < 1e-2
    assert _late_chattering(_sampled_ism(1.1 * limit, 500.0, delay_periods)) > 1e3


def _in_slot(sc: fl.Scenario) -> fl.Scenario:
    """``sc`` started where its continuous-time run ends: the follower in its slot (a
    constant leader motion is the same from any of its poses)."""
    r = fl.simulate(sc.replace(sampling=None))
    d = sc.to_dict()
    d["leader"]["pose"] = [float(x) for x in r.poses[-1, 0]]
    d["followers"][0]["pose"] = [float(x) for x in r.poses[-1, 1]]
    return fl.scenario_from_dict(d)


def test_the_turning_limit_is_the_symbolic_one_and_bounds_the_maps_spectrum():
    from formation_lib.resolution import turning_layer_limit
    from formation_lib.symbolic.sampled import turning_layer_map

    m = turning_layer_map()
    limit = sp.lambdify((m.U, m.T, m.c), m.limit)
    jac = sp.lambdify((m.a, m.U, m.T, m.c), m.jacobian)
    assert sp.simplify(m.along - (1 - m.a)) == 0            # along the heading: the map alone
    for U, T, c in ((1.0, 0.02, 0.1), (2.0, 0.01, 0.1), (1.0, 0.02, 0.3), (3.0, 0.005, 0.05)):
        want = turning_layer_limit(U, T, c)
        assert want == pytest.approx(limit(U, T, c), rel=1e-12)
        # a second method: the spectral radius of the Jacobian itself either side
        radius = [np.abs(np.linalg.eigvals(np.array(jac(x * want, U, T, c), dtype=float))).max()
                  for x in (0.5, 0.98, 1.02)]
        assert radius[0] < 1 and radius[1] < 1 < radius[2], (U, T, c, radius)
    assert turning_layer_limit(0.0, 0.02, 0.1) == 2.0           # no motion: the map alone
    assert turning_layer_limit(20.0, 0.02, 0.1) == 0.0          # beta = 2: nothing is stable
    for bad, match in (((-1.0, 0.02, 0.1), "speed must be >= 0"),
                       ((1.0, 0.0, 0.1), "period must be > 0"),
                       ((1.0, 0.02, 0.0), "c must be > 0"),
                       ((math.nan, 0.02, 0.1), "speed must be a finite number")):
        with pytest.raises(fl.ParameterError, match=match):
            turning_layer_limit(*bad)


def test_runs_in_their_slot_chatter_beyond_the_turning_limit_below_the_maps():
    from formation_lib.resolution import turning_layer_limit
    from formation_lib.studies._explore_internal import THESIS, line

    # a straight line at U = 1 m/s, the follower in its slot, 50 Hz: at a = 1.9 (below the
    # map's 2) the loop chatters with c = 0.1 m (limit 1.8) and is smooth with c = 0.3 m
    # (limit 1.93); a = 1.7 is smooth with both
    def run(a, c):
        law = THESIS["ISM"].replace(epsilon=THESIS["ISM"].k / (a * 50.0))
        return _late_chattering(line(law, duration=10.0, c=c, sampling={"rate": 50.0}))

    assert turning_layer_limit(1.0, 0.02, 0.1) < 1.9 < turning_layer_limit(1.0, 0.02, 0.3) < 2
    assert run(1.9, 0.1) > 1e3
    assert run(1.9, 0.3) < 1e-2
    assert run(1.7, 0.1) < 1e-2 and run(1.7, 0.3) < 1e-2


def test_from_a_far_start_a_slow_loop_can_chatter_below_both_limits():
    # the thesis' start of 4.5.1 at 50 Hz: a = 1.3 is below the map's 2 and the turning
    # limit (about 1.8 at the slot's 1 m/s), and the loop started in its slot is smooth
    # there; from the far start the reaching transient leaves it chattering (two regimes
    # at the same gains), as it is at a = 1 smooth from both
    assert _late_chattering(_sampled_ism(1.3, 50.0)) > 1e3
    assert _late_chattering(_in_slot(_sampled_ism(1.3, 50.0))) < 1e-2
    assert _late_chattering(_sampled_ism(1.0, 50.0)) < 1e-2


def test_simulate_does_not_warn_but_a_panel_shows_the_unstable_layer():
    from formation_lib.interactive.params import run_values

    with warnings.catch_warnings():
        warnings.simplefilter("error", fl.ResolutionWarning)   # a sampled run: no warning
        fl.simulate(_sampled_ism(3.0, 100.0))
        at50 = fl.load_scenario("line-ism").replace(sampling={"rate": 50.0})
        out = run_values(at50, {"k": 7.0, "epsilon": 0.01})
    assert out.ok
    assert "unstable at 50 Hz" in out.caveat and "a = T k / epsilon = 14" in out.caveat
