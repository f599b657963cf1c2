"""Chapter 5's explorer twins in the browser agree with Python (issue 22, item 2).

For the realism explorer of section 5.1 (``book/_static/live/explorers.mjs`` against
``formation_lib.studies._twins_internal``), under Node, on every control end and choice with
the others at their values, and on a spread of combinations:

* the scenario the browser builds equals Python's (both read back through
  ``scenario_from_dict(...).to_dict()``, exactly);
* the run stops in both or in neither, and the numbers it shows (realism: ITAE of the
  position error, total variation of omega, energy, ``montecarlo.result_metrics``; scale:
  each follower's peak position error and the closest approach) equal Python's on the
  same scenario to ``max(1e-9, 100 * spread)`` relative, ``spread`` being how far
  Python's own number moves when the followers start 1e-15 m off (the rule of the
  chapter-4 panels' browser test); at least half of them are compared at 1e-9;
* safety: every follower's filtered commands sample by sample at 1e-9 over the part of the
  run that Python itself reproduces under 1e-15 m probes of the start (the whole run unless
  it is chaotic: a sampled controller with the filter on), the closest approach likewise.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

from noderun import run_cases_by_id

import formation_lib as fl
from formation_lib.errors import SimulationDiverged
from formation_lib.scenario import scenario_from_dict
from formation_lib.studies import _twins_internal as lt
from formation_lib.studies import montecarlo as mc

ROOT = Path(__file__).resolve().parent.parent
RUNNER = ROOT / "tests" / "js_twins_runner.mjs"
TOL = 1e-9
PROBE = 1e-15
#: As the chapter-4 panels' browser test: a number may differ by this many times its
#: own movement under the probe (the engine's sin and cos differ from numpy's at every
#: step, the probe only at the start), and never less than TOL.
SENSITIVITY_FACTOR = 100.0
KEYS = ("ITAE_position", "tv_omega", "energy")


def _node(cases: list[dict], tmp_path: Path) -> dict[str, dict]:
    return run_cases_by_id(RUNNER, cases, tmp_path, timeout=900)


def python_metrics(spec: dict) -> tuple[dict | None, str]:
    """montecarlo.result_metrics' three numbers on ``spec`` (the valid part of a stopped run)."""
    sc = scenario_from_dict(spec)
    try:
        r, msg = fl.simulate(sc), ""
    except SimulationDiverged as exc:
        r, msg = exc.partial, str(exc)
    if r is None or len(r.t) < 2:
        return None, msg
    m = mc.result_metrics(r)[sc.followers[0].name]
    return {k: m[k] for k in KEYS}, msg


def realism_settings() -> list[dict]:
    controls = lt.realism_controls()
    own = {c.key: c.value for c in controls}
    out = []
    for c in controls:
        ends = (c.min, c.max) if c.kind == "float" else [o for o in c.options if o != c.value]
        for x in ends:
            for ctrl in ("ISM", "PID", "BS"):
                out.append({**own, "controller": ctrl, c.key: x})
    for ctrl, rate, delay, bias, noise in itertools.product(("ISM", "PID", "BS"),
                                                            ("0", "100", "20"), (0.0, 2.0),
                                                            (0.0, -0.5), (0.0, 10.0)):
        out.append({**own, "controller": ctrl, "rate_hz": rate, "delay_periods": delay,
                    "omega_bias": bias, "v_max": 1.5, "omega_max": 4.0, "noise_mm": noise})
    return out


def test_realism_twin_agrees_with_python(tmp_path):
    model = lt.realism_model()
    settings = realism_settings()
    noise = {"start": model["noise_start"], "tables": model["ziggurat"]}
    cases = [{"id": str(i), "kind": "realism", "bases": model["bases"], "values": v,
              "half_track": lt.HALF_TRACK, "noise": noise}
             for i, v in enumerate(settings)]
    got = _node(cases, tmp_path)
    problems, exact = [], 0
    for c in cases:
        js = got[c["id"]]
        where = json.dumps(c["values"])
        assert "error" not in js, f"{where}: the twin refuses it: {js['error']}"
        v = dict(c["values"])
        want_spec = lt.realism_dict(**v)
        if scenario_from_dict(js["spec"]).to_dict() != want_spec:
            problems.append(f"{where}: the twin builds another scenario:\n{js['spec']}")
            continue
        py, msg = python_metrics(want_spec)
        if bool(msg) != bool(js["message"]):
            problems.append(f"{where}: Python {msg or 'completes'}; twin "
                            f"{js['message'] or 'completes'}")
            continue
        if py is None:
            assert js["metrics"] is None, where
            continue
        probe_spec = json.loads(json.dumps(want_spec))
        pose = probe_spec["followers"][0]["pose"]
        probe_spec["followers"][0]["pose"] = [pose[0] + PROBE, pose[1], pose[2]]
        moved, _ = python_metrics(probe_spec)
        for k in KEYS:
            spread = math.inf if moved is None else abs(moved[k] - py[k]) / max(abs(py[k]),
                                                                              1e-300)
            tol = max(TOL, SENSITIVITY_FACTOR * spread)
            exact += SENSITIVITY_FACTOR * spread <= TOL
            if not math.isclose(js["metrics"][k], py[k], rel_tol=tol, abs_tol=1e-12):
                problems.append(f"{where}: {k} {js['metrics'][k]!r} vs Python {py[k]!r} "
                                f"(tolerance {tol:.2g})")
    assert exact >= 0.5 * 3 * len(cases), f"only {exact} values compared at 1e-9"
    assert not problems, "\n".join(problems[:15])


def test_every_realism_control_end_is_valid():
    for v in realism_settings():
        scenario_from_dict(lt.realism_dict(**v))


def safety_settings() -> list[dict]:
    controls = lt.safety_controls()
    own = {c.key: c.value for c in controls}
    out = []
    for c in controls:
        if c.kind == "float":
            ends = (c.min, c.max)
        elif c.kind == "bool":
            ends = (not c.value,)
        else:
            ends = [o for o in c.options if o != c.value]
        for x in ends:
            for ctrl in ("ISM", "PID", "BS"):
                out.append({**own, "controller": ctrl, c.key: x, "duration": 4.0}
                           if c.key != "duration" else {**own, "controller": ctrl, c.key: x})
    return out


def _safety_python(values: dict) -> dict:
    return lt.safety_dict(**{k: v for k, v in values.items() if k != "log10_alpha"},
                          alpha=10.0 ** values["log10_alpha"])


def python_safety(spec: dict):
    """(result or valid part, message) of ``spec`` in Python."""
    try:
        return fl.simulate(scenario_from_dict(spec)), ""
    except SimulationDiverged as exc:
        return exc.partial, str(exc)


def safety_probes(spec: dict) -> list:
    """Python's runs of ``spec`` with one follower started ``PROBE`` m off along x (each
    follower, both signs): how far Python's own run moves under a perturbation far below
    any physical meaning (a probe that stops is ``None``)."""
    out = []
    for j in range(len(spec["followers"])):
        for sign in (1.0, -1.0):
            probe = json.loads(json.dumps(spec))
            pose = probe["followers"][j]["pose"]
            probe["followers"][j]["pose"] = [pose[0] + sign * PROBE, pose[1], pose[2]]
            out.append(python_safety(probe)[0])
    return out


def reproduced_samples(r, probes) -> int:
    """How many leading samples of ``r``'s follower commands every probe run reproduces
    to ``0.1 * TOL * max(1, |command|)``: the part of the run that is a property of the
    scenario rather than of the last bits of its arithmetic."""
    import numpy as np

    want = r.inputs[:, 1:]
    n = len(r.t)
    for m in probes:
        if m is None:
            return 0
        k = min(n, len(m.t))
        bad = np.any(np.abs(m.inputs[:k, 1:] - want[:k])
                     > 0.1 * TOL * np.maximum(1.0, np.abs(want[:k])), axis=(1, 2))
        n = int(np.argmax(bad)) if bad.any() else k
    return n


def closest_spread(r, probes) -> float:
    """How far Python's closest approach of two front points moves over the probe runs (m)."""
    import numpy as np

    closest = float(np.min(r.min_distance))
    if any(m is None for m in probes):
        return math.inf
    return max(abs(float(np.min(m.min_distance)) - closest) for m in probes)


def test_safety_twin_agrees_with_python(tmp_path):
    """Same scenario and outcome; the same filtered commands (every follower's v and omega,
    sample by sample, ``1e-9 * max(1, |python|)``) over the part of the run Python itself
    reproduces when one follower starts 1e-15 m off (the whole run for most settings); the
    closest approach to ``max(1e-9 relative, 100 * spread)``, ``spread`` how far Python's own
    closest approach moves under those probes.

    The sampled runs with the filter on are chaotic: a 1e-15 m change of the start (or the
    last bit of one sine, which the engine and numpy round differently) grows about tenfold
    every 50 ms there, and Python's own closest approach then spans centimetres (0.229 m to
    0.300 m at 50 Hz for the ISM). Those runs are compared over their reproducible first part.
    """
    import base64

    import numpy as np

    model = lt.safety_model()
    settings = safety_settings()
    cases = [{"id": str(i), "kind": "safety", "bases": model["bases"],
              "limits": model["limits"], "values": v} for i, v in enumerate(settings)]
    got = _node(cases, tmp_path)
    problems, whole, compared = [], 0, 0
    runs = {}  # Python's run of each case, computed once for the comparison and the total
    for c in cases:
        js = got[c["id"]]
        where = json.dumps(c["values"])
        assert "error" not in js, f"{where}: the twin refuses it: {js['error']}"
        want_spec = _safety_python(c["values"])
        if scenario_from_dict(js["spec"]).to_dict() != want_spec:
            problems.append(f"{where}: the twin builds another scenario")
            continue
        r, msg = runs[c["id"]] = python_safety(want_spec)
        if bool(msg) != bool(js["message"]):
            problems.append(f"{where}: Python {msg or 'completes'}; twin "
                            f"{js['message'] or 'completes'}")
            continue
        probes = safety_probes(want_spec)
        k = reproduced_samples(r, probes)
        whole += k == len(r.t)
        compared += k
        for j, name in enumerate(r.followers):
            for m, sig in enumerate(("v", "omega")):
                got_sig = np.frombuffer(base64.b64decode(js["commands"][name][sig]), "<f8")
                want = r.inputs[:, j + 1, m]
                # a run reproduced whole stops (or ends) at the same sample in the twin
                if (k == len(want) and got_sig.shape != want.shape) or len(got_sig) < k or \
                        np.any(np.abs(got_sig[:k] - want[:k])
                               > TOL * np.maximum(1.0, np.abs(want[:k]))):
                    problems.append(f"{where}: {name}'s filtered {sig} differs from Python's "
                                    f"within the first {k} samples")
        closest = float(np.min(r.min_distance))
        tol = max(TOL * closest, SENSITIVITY_FACTOR * closest_spread(r, probes))
        if not abs(js["closest"] - closest) <= tol:
            problems.append(f"{where}: closest approach {js['closest']} vs {closest} "
                            f"(tolerance {tol:.2g})")
    total = sum(len((runs.get(c["id"]) or python_safety(_safety_python(c["values"])))[0].t)
                for c in cases)
    print(f"safety twin: {whole} of {len(cases)} runs compared whole, sample by sample at "
          f"1e-9; {compared} of {total} samples in all")
    # never vacuous: as before the probe ensemble, at least 40 % of the runs whole; and at
    # least half of all samples
    assert whole >= 0.4 * len(cases), f"only {whole} of {len(cases)} runs compared whole"
    assert compared >= 0.5 * total, f"only {compared} of {total} samples compared"
    assert not problems, "\n".join(problems[:15])


def test_smaller_formations_are_prefixes_of_the_largest():
    """What the page relies on to carry one scenario per formation kind: at n followers,
    line abreast, wedge and column are the first n of the largest (its name aside)."""
    for kind in lt.PREFIX_KINDS:
        big = lt.scale_dict(kind, lt.SCALE_MAX, "ISM")
        for n in range(1, lt.SCALE_MAX):
            d = lt.scale_dict(kind, n, "ISM")
            assert d["followers"] == big["followers"][:n], (kind, n)
            assert {k: v for k, v in d.items() if k not in ("followers", "name")} == \
                {k: v for k, v in big.items() if k not in ("followers", "name")}, (kind, n)


def python_scale(spec: dict):
    """(peaks, closest, message) of ``spec`` in Python, as explore_scale runs it."""
    from formation_lib.studies import formations as fm

    sc = scenario_from_dict(spec)
    try:
        r, msg = fl.simulate(sc, record_every=lt.SCALE_RECORD_EVERY), ""
    except SimulationDiverged as exc:
        r, msg = exc.partial, str(exc)
    if r is None or len(r.t) < 2:
        return None, None, msg
    return fm.position_errors(r).max(axis=0), float(r.min_distance.min()), msg


def test_scale_twin_agrees_with_python(tmp_path):
    """Same scenario for every formation, size, controller, turn end and limits; the same
    outcome; each follower's peak position error and the closest approach within 1e-9
    relative where Python's own values move less than that when the followers start
    1e-15 m off (else 100 times that movement)."""
    import numpy as np

    model = lt.scale_model()
    settings = []
    for kind, n, ctrl in itertools.product(model["bases"], (2, 7, 20), ("ISM", "PID", "BS")):
        settings.append({"kind": kind, "n": n, "controller": ctrl, "turn": 0.15,
                         "limits": True})
    for kind, turn, limits in itertools.product(model["bases"], (-0.5, 0.5), (True, False)):
        settings.append({"kind": kind, "n": 12, "controller": "BS", "turn": turn,
                         "limits": limits})
    cases = [{"id": str(i), "kind": "scale", "model": model, "values": v}
             for i, v in enumerate(settings)]
    got = _node(cases, tmp_path)
    problems, exact = [], 0
    for c in cases:
        js = got[c["id"]]
        where = json.dumps(c["values"])
        assert "error" not in js, f"{where}: the twin refuses it: {js['error']}"
        want_spec = lt.scale_dict(**c["values"])
        if scenario_from_dict(js["spec"]).to_dict() != want_spec:
            problems.append(f"{where}: the twin builds another scenario")
            continue
        peaks, closest, msg = python_scale(want_spec)
        if bool(msg) != bool(js["message"]):
            problems.append(f"{where}: Python {msg or 'completes'}; twin "
                            f"{js['message'] or 'completes'}")
            continue
        if peaks is None:
            continue                           # stopped at once: the outcome is the check
        probe = json.loads(json.dumps(want_spec))
        for f in probe["followers"]:
            f["pose"] = [f["pose"][0] + PROBE, f["pose"][1], f["pose"][2]]
        mp, mc_, _ = python_scale(probe)
        spread = max(float(np.max(np.abs(mp - peaks) / np.abs(peaks))),
                     abs(mc_ - closest) / abs(closest)) \
            if mp is not None and len(mp) == len(peaks) else math.inf
        tol = max(TOL, SENSITIVITY_FACTOR * spread)
        exact += SENSITIVITY_FACTOR * spread <= TOL
        if not np.allclose(js["peaks"], peaks, rtol=tol, atol=1e-12) or not math.isclose(
                js["closest"], closest, rel_tol=tol):
            problems.append(f"{where}: peaks/closest differ from Python's (tolerance {tol:.2g}): "
                            f"{js['peaks'][-3:]} {js['closest']} vs {list(peaks[-3:])} {closest}; "
                            f"{msg!r} / {js['message']!r}")
    assert exact >= 0.5 * len(cases), f"only {exact} of {len(cases)} runs compared at 1e-9"
    assert not problems, "\n".join(problems[:15])


def _tuning_cost(controller: str, gains: dict, effort: str, weight: float) -> float:
    p = lt.tuning_problem(controller, weight, effort)
    return float(p.evaluate_gains([gains]).cost[0])


def _tuning_tolerance(controller: str, gains: dict, effort: str, weight: float,
                      cost: float) -> float:
    """The usual rule, ``max(1e-9, 100 * spread)`` relative, ``spread`` how far Python's own
    J moves when the follower starts 1e-15 m off (either sign): the ISM at 50 Hz with a thin
    layer chatters, and its J is then not reproducible to 1e-9 by Python itself."""
    from formation_lib.studies import tuning as tu

    spread = 0.0
    for sign in (1.0, -1.0):
        p = lt.tuning_problem(controller, weight, effort)
        x, y, th = p.base.followers[0].pose
        probe = tu.TuningProblem(p.base.with_follower(controller, pose=(x + sign * PROBE, y, th)),
                                 controller, effort_weight=weight, effort=effort)
        moved = float(probe.evaluate_gains([gains]).cost[0])
        spread = max(spread, abs(moved - cost) / abs(cost))
    return max(TOL, SENSITIVITY_FACTOR * spread)


def test_tuning_twin_scores_as_python(tmp_path):
    """The page's score of a gain vector is TuningProblem.evaluate_gains' cost: the same
    scoring scenario (exactly) and J to 1e-9 relative, for each controller and effort
    term, on the thesis' gains and on gains drawn across the search space (seeded), a run
    that stops costing FAIL_COST in both."""
    import numpy as np

    from formation_lib.studies import tuning as tu

    model = lt.tuning_model()
    rng = np.random.default_rng(7)
    cases = []
    for ctrl in ("ISM", "PID", "BS"):
        space = model["gains"][ctrl]
        pts = [{g["name"]: g["thesis"] for g in space}]
        for _ in range(4):
            pts.append({g["name"]: float(10.0 ** rng.uniform(*g["log_bounds"])) for g in space})
        for effort in lt.TUNING_EFFORTS:
            for gains in pts:
                cases.append({"id": str(len(cases)), "kind": "tuning-score", "model": model,
                              "controller": ctrl, "gains": gains, "effort": effort,
                              "weight": 0.05})
    got = _node(cases, tmp_path)
    problems, failed, exact = [], 0, 0
    for c in cases:
        js = got[c["id"]]
        where = f"{c['controller']} {c['effort']} {c['gains']}"
        assert "error" not in js, f"{where}: {js['error']}"
        want = lt.tuning_spec(c["controller"], c["gains"])
        assert scenario_from_dict(js["spec"]).to_dict() == want, where
        py = _tuning_cost(c["controller"], c["gains"], c["effort"], c["weight"])
        failed += py == tu.FAIL_COST
        tol = _tuning_tolerance(c["controller"], c["gains"], c["effort"], c["weight"], py)
        exact += tol == TOL
        if not math.isclose(js["cost"], py, rel_tol=tol):
            problems.append(f"{where}: J {js['cost']!r} vs Python {py!r} (tolerance {tol:.2g})")
    print(f"tuning twin: {exact} of {len(cases)} scores compared at 1e-9")
    assert failed < len(cases) // 2, "most scored runs stopped: the comparison is vacuous"
    assert exact >= len(cases) // 2, f"only {exact} of {len(cases)} scores compared at 1e-9"
    assert not problems, "\n".join(problems)


def test_tuning_twin_optimiser_result_is_python_s(tmp_path):
    """The page's optimiser (its own differential evolution, on explore_tuning's budget):
    its best score, re-evaluated by Python on the gains it shows, equals the score it
    shows (1e-9); it is no worse than the thesis' gains (its first member); each gain lies
    in its bounds; the ISM result's guarantee verdict is tuning.ism_guarantee's."""
    from formation_lib.studies import tuning as tu

    model = lt.tuning_model()
    cases = [{"id": f"{ctrl}-{seed}", "kind": "tuning-optimise", "model": model,
              "controller": ctrl, "effort": "wheel_variation", "weight": 10.0 ** -1.25,
              "seed": seed} for ctrl in ("ISM", "PID", "BS") for seed in (0, 3)]
    got = _node(cases, tmp_path)
    for c in cases:
        js = got[c["id"]]
        assert "error" not in js, f"{c['id']}: {js['error']}"
        best = js["best"]
        budget = lt.TUNING_BUDGET
        assert js["nfev"] == (budget["maxiter"] + 1) * budget["popsize"] * 3
        for g in model["gains"][c["controller"]]:
            lo, hi = (10.0 ** b for b in g["log_bounds"])
            assert lo * (1 - 1e-12) <= best["gains"][g["name"]] <= hi * (1 + 1e-12), (c["id"], g)
        py = _tuning_cost(c["controller"], best["gains"], c["effort"], c["weight"])
        tol = _tuning_tolerance(c["controller"], best["gains"], c["effort"], c["weight"], py)
        print(f"tuning twin {c['id']}: J shown {best['cost']!r}, Python {py!r} "
              f"(tolerance {tol:.2g})")
        assert math.isclose(best["cost"], py, rel_tol=tol), \
            f"{c['id']}: shown {best['cost']!r}, Python {py!r} (tolerance {tol:.2g})"
        thesis = {g["name"]: g["thesis"] for g in model["gains"][c["controller"]]}
        assert best["cost"] <= _tuning_cost(c["controller"], thesis, c["effort"],
                                            c["weight"]) * (1 + TOL), c["id"]
        assert js["history"] == sorted(js["history"], reverse=True), c["id"]
        if c["controller"] == "ISM":
            g = tu.ism_guarantee(best["gains"], lt.tuning_problem("ISM").base, "ISM")
            assert tuple(js["failed"]) == g.failed, (c["id"], js["failed"], g.failed)


COMPARISON_METRICS = ("ITAE_position", "tv_omega")


def _comparison_python(values: dict, probe: float = 0.0):
    """comparison_study on ``values``, every follower started ``probe`` m off along x."""
    if not probe:
        return lt.comparison_study(values["scale"], values["rate_hz"], values["limits"],
                                   values["seed"])
    base, u, extra = lt._comparison_setup(values["scale"], values["rate_hz"], values["limits"])
    for f in base.followers:
        x, y, th = f.pose
        base = base.with_follower(f.name, pose=(x + probe, y, th))
    return mc.run_monte_carlo(base, u, lt.COMPARISON_RUNS, seed=int(values["seed"]),
                              extra=extra, record_every=5, tol=0.02, mode="absolute")


def test_comparison_twin_equals_python(tmp_path):
    """Section 5.2's Monte Carlo in the browser: the same 30 scenarios per controller as
    montecarlo.sample_scenarios (exactly, noise seeds included), the same runs stopped, and
    each run's ITAE_position and tv_omega and their medians equal Python's to
    ``max(1e-9, 100 * spread)`` relative, ``spread`` how far Python's own number moves when
    the followers start 1e-15 m off (either side); at least two thirds of the numbers at 1e-9 (the
    sampled ISM chatters: its runs are chaotic, the others are not)."""
    import numpy as np

    model = lt.comparison_model()
    settings = [dict(scale=1.0, rate_hz="50", limits=True, seed=0),
                dict(scale=0.0, rate_hz="0", limits=False, seed=3),
                dict(scale=3.0, rate_hz="500", limits=True, seed=20),
                dict(scale=0.25, rate_hz="20", limits=False, seed=11)]
    cases = [{"id": str(i), "kind": "comparison", "model": model, "values": v}
             for i, v in enumerate(settings)]
    got = _node(cases, tmp_path)
    problems, exact, total = [], 0, 0

    def compare(where, shown, want, moved):
        nonlocal exact, total
        if not np.isfinite(want):
            if shown is not None and np.isfinite(shown):
                problems.append(f"{where}: shown {shown!r}, Python stopped")
            return
        spread = max(abs(m - want) / abs(want) if np.isfinite(m) else math.inf for m in moved)
        tol = max(TOL, SENSITIVITY_FACTOR * spread)
        total += 1
        exact += tol == TOL
        if not math.isclose(shown, want, rel_tol=tol):
            problems.append(f"{where}: {shown!r} vs Python {want!r} (tolerance {tol:.2g})")

    for c in cases:
        js = got[c["id"]]
        v = c["values"]
        assert "error" not in js, f"{v}: {js['error']}"
        res = _comparison_python(v)
        moved = [_comparison_python(v, PROBE), _comparison_python(v, -PROBE)]
        for b in range(lt.COMPARISON_RUNS):
            for j, name in enumerate(res.followers):
                want_spec = mc.single_follower(res.scenarios[b], name).to_dict()
                assert scenario_from_dict(js["specs"][b][j]).to_dict() == want_spec, (v, b, name)
        summary = res.summary(COMPARISON_METRICS)
        probe_summary = [m.summary(COMPARISON_METRICS) for m in moved]
        for name in res.followers:
            ok = [js["runs"][b][name]["ok"] for b in range(lt.COMPARISON_RUNS)]
            if ok != res.ok[name].tolist():
                problems.append(f"{v} {name}: stopped runs differ")
                continue
            assert js["summary"][name]["stopped"] == res.failures()[name]
            for k in COMPARISON_METRICS:
                for b in range(lt.COMPARISON_RUNS):
                    compare(f"{v} {name} run {b} {k}", js["runs"][b][name][k],
                            res.metrics[name][k][b], [m.metrics[name][k][b] for m in moved])
                compare(f"{v} {name} median {k}", js["summary"][name][k], summary[name][k],
                        [m[name][k] for m in probe_summary])
    print(f"comparison twin: {exact} of {total} numbers compared at 1e-9")
    assert exact >= 2 * total // 3, f"only {exact} of {total} numbers compared at 1e-9"
    assert not problems, "\n".join(problems[:15])


def test_run_widgets_slider_ends_are_valid(tmp_path):
    """The tuning and fair-comparison explorers' slider ends (each with the other values
    at their own) are settings Python runs and the page builds the same scenarios for."""
    tc = {c.key: c for c in lt.tuning_controls()}
    for w in (tc["log10_weight"].min, tc["log10_weight"].max):
        lt.tuning_problem("PID", 10.0 ** w).evaluate_gains([{"kp": 2.0, "ki": 4.0, "kd": 0.2}])
    model = lt.comparison_model()
    controls = lt.comparison_controls()
    own = {c.key: c.value for c in controls}
    cases = []
    for c in controls:
        if c.kind == "float":
            for end in (c.min, c.max):
                cases.append({"id": str(len(cases)), "kind": "comparison-specs", "model": model,
                              "values": {**own, c.key: end}})
    got = _node(cases, tmp_path)
    for c in cases:
        js = got[c["id"]]
        assert "error" not in js, f"{c['values']}: {js['error']}"
        v = c["values"]
        base, u, extra = lt._comparison_setup(v["scale"], v["rate_hz"], v["limits"])
        scs, _ = mc.sample_scenarios(base, u, lt.COMPARISON_RUNS, int(v["seed"]), extra)
        for b in (0, lt.COMPARISON_RUNS - 1):
            assert scenario_from_dict(js["specs"][b]).to_dict() == scs[b].to_dict(), (v, b)


def test_realism_twin_shows_pythons_caveat_for_an_unstable_sampled_layer(tmp_path):
    from noderun import run_cases

    from formation_lib.resolution import unstable_sampled_message

    model = lt.realism_model()
    own = {c.key: c.value for c in lt.realism_controls()}
    # the ISM's a = T k / epsilon: 14 and 14 (delay 1) at 50 Hz, 0.7 at 1000 Hz; 7 at 100 Hz
    # with two periods; a PID and a continuous ISM have no sampled layer
    settings = [{**own, "controller": "ISM", "rate_hz": "50", "delay_periods": 0.0},
                {**own, "controller": "ISM", "rate_hz": "50", "delay_periods": 1.0},
                {**own, "controller": "ISM", "rate_hz": "1000", "delay_periods": 0.0},
                {**own, "controller": "ISM", "rate_hz": "100", "delay_periods": 2.0},
                {**own, "controller": "PID", "rate_hz": "50", "delay_periods": 0.0},
                {**own, "controller": "ISM", "rate_hz": "0", "delay_periods": 0.0}]
    runner = tmp_path / "run.mjs"
    runner.write_text(
        'import { readFileSync, writeFileSync } from "node:fs";\n'
        f'import {{ compute }} from "{ROOT}/book/_static/live/study-compute.mjs";\n'
        'const c = JSON.parse(readFileSync(process.argv[2], "utf8"));\n'
        'writeFileSync(process.argv[3], JSON.stringify(c.settings.map((v) => {\n'
        '  const out = compute("realism", v, c.model);\n'
        '  return { ok: out.ok, warn: out.warn, line: out.line };\n'
        '})));\n')
    got = run_cases(runner, {"settings": settings, "model": model}, tmp_path)
    want = [unstable_sampled_message(scenario_from_dict(lt.realism_dict(**v))) for v in settings]
    assert len(settings) >= 5 and sum(w is not None for w in want) >= 2
    assert any(w is None for w in want)
    for v, g, w in zip(settings, got, want):
        assert g["ok"], v
        assert g["warn"] == (w is not None), (v, g["line"])
        if w is not None:
            assert g["line"].endswith(f"; caveat: {w}"), (v, g["line"])
        else:
            assert "caveat" not in g["line"], (v, g["line"])
