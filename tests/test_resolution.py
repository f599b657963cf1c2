"""The boundary-layer resolution check: RK4's limit, what it flags, and that it is right.

The limit comes from sympy (the stability polynomial), not from a run. That a flagged
run is an artefact is shown by a second method: the same scenario at a finer step.
The terminal ISM's error floor (a root of RK4's scaled step) is checked against the
scalar RK4 iteration itself and against the simulator's runs at two steps.
"""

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
    runner = tmp_path / "run.mjs"
    runner.write_text(
        'import { readFileSync, writeFileSync } from "node:fs";\n'
        'import { scenarioFromDict } from "../book/_static/live/engine/scenario.mjs";\n'
        'import { unresolvedMessage, unresolvedMessageOfSpec }'
        ' from "../book/_static/live/engine/resolution.mjs";\n'
        'const specs = JSON.parse(readFileSync(process.argv[2], "utf8"));\n'
        'writeFileSync(process.argv[3], JSON.stringify(specs.map((s) =>'
        ' [unresolvedMessage(scenarioFromDict(s)), unresolvedMessageOfSpec(s)])));\n'
        .replace("../book", f"{ROOT}/book"))
    got = run_cases(runner, [sc.to_dict() for sc in cases], tmp_path)
    want = [unresolved_message(sc) for sc in cases]
    assert [validated for validated, _ in got] == want
    assert [of_spec for _, of_spec in got] == want     # the panel's shortcut (the table ran)
    assert [m is not None for m in want] == [False] * 5 + [True] * 3 + [False]
    assert "of 'F2', 'F3' is not resolved" in want[-2] and "= 8.5 exceeds" in want[-2]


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
