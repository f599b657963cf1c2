"""The book's in-browser engine (JavaScript, under Node) against the Python kernel.

Every built-in scenario and a few hundred hypothesis-generated ones (trees of
followers, every leader motion, every controller and variant, sampled-data
control with delay, limits, disturbances, model mismatch, the safety filter)
run through both at the same ``dt``; one ``node`` process runs the whole batch
(tests/js_engine_runner.mjs). The engine's kernel is translated from the
Python one by tools/jsgen.py, so the two do the same floating-point operations
except inside the elementary functions (V8's ``Math.sin`` is not glibc's
``sin``): results agree to rounding, not bit for bit.

Tolerances, as issue 10 sets them:

* recorded signals: ``|js - py| <= 1e-9 * max(1, |py|)`` (absolute below 1,
  relative above); angles (``theta``, ``phi``, ``e_phi``, ``theta_fe``) are
  compared modulo ``2 pi``, since a heading within rounding of ``-pi`` may wrap
  to either end;
* metrics: relative ``1e-9`` (``|js - py| <= 1e-9 |py|``), with an absolute
  floor of ``1e-15`` in the metric's unit for values that are zero up to
  rounding; ``final_error`` and the effort peaks (samples of signals) as signals;
  convergence times within one recorded step; chattering reversals equal;
* a run that stops must stop in both, for the same robot and reason, within
  one step of each other;
* a generated run whose Python result rounding alone moves by more than the
  tolerance (see :func:`ill_conditioned`: chaotic chattering, near-singular
  configurations) cannot agree to 1e-9 between two correct implementations:
  for those only a clean outcome is checked, and at least 60 % of the batch
  must be compared sample by sample.

Scenarios with measurement noise are not run: numpy's random draws are not
reproducible in JavaScript, and the engine refuses them with a message (tested).

Skips when no ``node`` is installed, unless ``CI=true`` (then it fails).
"""

from __future__ import annotations

import base64
import copy
import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from test_scenarios import invalid_specs, valid_specs
from tiers import skip_module_unless

import formation_lib as fl
from formation_lib.metrics import follower_metrics

ROOT = Path(__file__).resolve().parent.parent
RUNNER = ROOT / "tests" / "js_engine_runner.mjs"
NODE = shutil.which("node") or shutil.which("nodejs")

skip_module_unless(NODE, "node is not installed (the engine cross-check needs Node 18+; "
                   "Debian: apt-get install nodejs)")

SIGNAL_TOL = 1e-9
METRIC_RTOL = 1e-9
METRIC_ATOL = 1e-15
ANGLES = {"theta", "phi", "e_phi", "theta_fe"}
N_GENERATED = 300


def _encode(obj):
    """JSON-safe copy: non-finite floats as the runner's placeholders."""
    if isinstance(obj, dict):
        return {k: _encode(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_encode(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return "__nan__" if obj != obj else ("__inf__" if obj > 0 else "__-inf__")
    return obj


def run_js(cases: list[dict], tmp_path: Path) -> dict:
    """Run ``[{id, spec}]`` through the engine in one node process; results by id."""
    assert NODE is not None, "CI=true but node is not installed"
    src = tmp_path / "cases.json"
    out = tmp_path / "results.jsonl"
    src.write_text(json.dumps(_encode(cases)), encoding="utf-8")
    proc = subprocess.run([NODE, str(RUNNER), str(src), str(out)], capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-4000:]
    results = {}
    with open(out, encoding="utf-8") as fh:
        for line in fh:
            r = json.loads(line)
            results[r["id"]] = r
    return results


def _array(b64: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype="<f8")


def _python(spec: dict):
    """('ok', result) | ('diverged', exc) | ('invalid', exc)."""
    try:
        sc = fl.scenario_from_dict(spec)
    except fl.ScenarioError as exc:
        return "invalid", exc
    try:
        return "ok", fl.simulate(sc)
    except fl.SimulationDiverged as exc:
        return "diverged", exc


def _py_signals(res: fl.SimulationResult) -> dict:
    out = {}
    for i, name in enumerate(res.robots):
        sig = {"x": res.poses[:, i, 0], "y": res.poses[:, i, 1], "theta": res.poses[:, i, 2],
               "v": res.inputs[:, i, 0], "omega": res.inputs[:, i, 1]}
        fp = res[name].front_point
        sig["front_x"], sig["front_y"] = fp[:, 0], fp[:, 1]
        if i > 0:
            j = i - 1
            sig.update(sigma=res.sigma[:, j], phi=res.phi[:, j], e_sigma=res.e_sigma[:, j],
                       e_phi=res.e_phi[:, j], min_distance=res.min_distance[:, j],
                       filter_active=res.filter_active[:, j].astype(float))
            dp = res[name].desired_point
            sig["desired_x"], sig["desired_y"] = dp[:, 0], dp[:, 1]
            sig["internals"] = res[name].internals
            sig["controller_state"] = res[name].controller_state
        out[name] = sig
    return out


class Worst:
    """Largest deviations seen, for the report printed at the end of a test."""

    def __init__(self):
        self.signal = 0.0
        self.metric = 0.0
        self.convergence = 0.0

    def __str__(self):
        return (f"max signal deviation {self.signal:.3g} (abs below 1, rel above), max metric "
                f"deviation {self.metric:.3g} (rel), max convergence-time difference "
                f"{self.convergence:.3g} s")


def _compare_signal(where, name, py, js, worst: Worst):
    py = np.asarray(py, dtype=float)
    assert js.shape == py.shape, f"{where}: {name} has {js.shape} samples, Python {py.shape}"
    diff = np.abs(js - py)
    if name in ANGLES:
        diff = np.abs((js - py + np.pi) % (2 * np.pi) - np.pi)
    scale = np.maximum(1.0, np.abs(py))
    dev = diff / scale
    k = int(np.argmax(dev)) if dev.size else 0
    if dev.size:
        worst.signal = max(worst.signal, float(dev[k]))
        assert dev[k] <= SIGNAL_TOL, (f"{where}: {name}[{k}] = {js[k]!r} in JS, {py[k]!r} in "
                                      f"Python (deviation {dev[k]:.3g})")


def _compare_metric(where, py, js, worst: Worst):
    if py is None or js is None:
        assert py is None and js is None, f"{where}: Python {py!r}, JS {js!r}"
        return
    if isinstance(py, int) and not isinstance(py, bool):
        assert js == py, f"{where}: Python {py}, JS {js}"
        return
    diff = abs(js - py)
    if abs(py) > 0:
        worst.metric = max(worst.metric, diff / abs(py) if diff > METRIC_ATOL else 0.0)
    assert diff <= METRIC_RTOL * abs(py) + METRIC_ATOL, (
        f"{where}: Python {py!r}, JS {js!r} (relative deviation {diff / max(abs(py), 1e-300):.3g})")


def compare(case_id, spec, py_outcome, js, worst: Worst):
    status, value = py_outcome
    where = f"case {case_id}"
    if status == "invalid":
        assert not js["ok"] and js["kind"] == "invalid", (
            f"{where}: Python rejects the scenario ({value}) but the engine "
            f"{'runs it' if js['ok'] else 'says ' + js['message']}")
        return
    sc = fl.scenario_from_dict(spec)
    step = sc.dt * sc.record_every
    if status == "diverged":
        assert not js["ok"] and js["kind"] == "diverged", (
            f"{where}: Python stops ({value}) but the engine "
            f"{'completes the run' if js['ok'] else 'says ' + js['message']}")
        assert js["robot"] == value.robot, f"{where}: {js['message']} / Python: {value}"
        assert js["reason"] == value.reason, f"{where}: {js['message']} / Python: {value}"
        assert abs(js["time"] - value.time) <= sc.dt * (1 + 1e-9), \
            f"{where}: {js['message']} / Python: {value}"
        return
    res = value
    assert js["ok"], f"{where}: Python completes the run but the engine says {js['message']}"
    assert js["names"] == list(res.robots)
    _compare_signal(where, "t", res.t, _array(js["t"]), worst)
    for robot, sig in _py_signals(res).items():
        jr = js["robots"][robot]
        for name, py in sig.items():
            if isinstance(py, dict):
                assert set(jr[name]) == set(py), f"{where}: {robot}.{name} keys"
                for sub, arr in py.items():
                    _compare_signal(f"{where} {robot}.{name}", sub, arr, _array(jr[name][sub]),
                                    worst)
            else:
                _compare_signal(f"{where} {robot}", name, py, _array(jr[name]), worst)
    py_metrics = follower_metrics(res)
    assert set(js["metrics"]) == set(py_metrics)
    for robot, groups in py_metrics.items():
        assert set(js["metrics"][robot]) == set(groups), f"{where}: metric groups of {robot}"
        for group, values in groups.items():
            jm = js["metrics"][robot][group]
            assert set(jm) == set(values), f"{where}: metric keys of {robot}/{group}"
            for key, pv in values.items():
                label = f"{where}: {robot}/{group}/{key}"
                if key == "convergence_time":
                    if pv is None or jm[key] is None:
                        assert pv is None and jm[key] is None, f"{label}: {pv} vs {jm[key]}"
                    else:
                        worst.convergence = max(worst.convergence, abs(jm[key] - pv))
                        assert abs(jm[key] - pv) <= step * (1 + 1e-9), f"{label}: {pv} vs {jm[key]}"
                elif key == "final_error" or (group in ("effort", "chattering")
                                              and key != "reversals"):
                    # samples (final error), peaks and total variations of signals, not
                    # integrals: compared as the signals are
                    dev = abs(jm[key] - pv) / max(1.0, abs(pv))
                    worst.signal = max(worst.signal, dev)
                    assert dev <= SIGNAL_TOL, f"{label}: {pv} vs {jm[key]}"
                elif key == "reversals":
                    assert abs(jm[key] - pv) <= 0, f"{label}: {pv} vs {jm[key]}"
                else:
                    _compare_metric(label, pv, jm[key], worst)


# ------------------------------------------------------------------- the metric keys

def test_engine_metric_keys_are_those_of_the_cli(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "formation_lib", "metrics", "line-bs", "--json"],
                          capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr
    cli = json.loads(proc.stdout)["followers"]
    js = run_js([{"id": 0, "spec": fl.load_scenario("line-bs").to_dict()}], tmp_path)[0]
    for name, groups in cli.items():
        assert set(js["metrics"][name]) == set(groups)
        for group, values in groups.items():
            assert set(js["metrics"][name][group]) == set(values)


# ------------------------------------------------------------------- built-ins

def test_every_builtin_scenario_agrees_with_python(tmp_path):
    names = [n for n in fl.builtin_scenarios() if fl.load_scenario(n).noise is None]
    cases = [{"id": k, "spec": json.loads(fl.load_scenario(n).to_json())}
             for k, n in enumerate(names)]
    results = run_js(cases, tmp_path)
    worst = Worst()
    for case in cases:
        compare(names[case["id"]], case["spec"], _python(case["spec"]), results[case["id"]],
                worst)
    print(f"built-ins: {worst}")


# ------------------------------------------------------------------- generated scenarios

@st.composite
def engine_specs(draw):
    """valid_specs (tests/test_scenarios.py) with longer runs and the realism features."""
    spec = copy.deepcopy(draw(valid_specs()))
    spec["duration"] = draw(st.sampled_from([0.2, 1.0, 2.0]))
    if draw(st.booleans()):
        spec["record_every"] = draw(st.sampled_from([2, 5]))
    if "sampling" in spec and draw(st.booleans()):
        rate = spec["sampling"]["rate"]
        spec["sampling"]["delay"] = draw(st.integers(1, 3)) / rate
    for f in spec["followers"]:
        ctrl = f["controller"]
        if ctrl["kind"] == "ism" and ctrl["epsilon"] == 0.0 and draw(st.integers(0, 3)) > 0:
            # a discontinuous sliding mode chatters chaotically (rounding decides every
            # switch): keep a few, compare most with a boundary layer
            ctrl["epsilon"] = draw(st.sampled_from([0.05, 0.2]))
        if draw(st.integers(0, 3)) == 0:
            f["c_model"] = draw(st.floats(0.05, 0.5))
        if draw(st.integers(0, 3)) == 0:
            f["c"] = draw(st.floats(0.05, 0.5))
        if draw(st.integers(0, 3)) == 0:
            lim = {"v_max": draw(st.floats(0.3, 3.0)), "omega_max": draw(st.floats(0.5, 6.0))}
            if draw(st.booleans()):
                lim.update(wheel_radius=0.03, track=0.16,
                           wheel_speed_max=draw(st.floats(20.0, 100.0)))
            f["limits"] = lim
        if draw(st.integers(0, 3)) == 0:
            f["disturbance"] = {"v_bias": draw(st.floats(-0.2, 0.2)),
                                "v_amplitude": draw(st.floats(0.0, 0.2)),
                                "omega_bias": draw(st.floats(-0.2, 0.2)),
                                "omega_amplitude": draw(st.floats(0.0, 0.3)),
                                "frequency": draw(st.floats(0.0, 2.0))}
    if draw(st.integers(0, 4)) == 0:
        spec["safety"] = {"d_safe": draw(st.floats(0.1, 0.5)), "alpha": draw(st.floats(1.0, 10.0))}
        if draw(st.booleans()):
            spec["obstacles"] = [{"center": [draw(st.floats(-3, 3)), draw(st.floats(-3, 3))],
                                  "radius": draw(st.floats(0.1, 0.8))}]
    return spec


def _draw(strategy, n: int) -> list:
    """``n`` examples of a strategy, reproducibly (derandomised), for one batched run."""
    out = []

    @settings(max_examples=n, database=None, derandomize=True, phases=[Phase.generate],
              deadline=None, suppress_health_check=list(HealthCheck))
    @given(strategy)
    def collect(example):
        out.append(example)

    collect()
    return out


def _deviation(a: dict, b: dict, shift=(0.0, 0.0)) -> float:
    """Largest deviation between two sets of Python signals (b translated by -shift)."""
    worst = 0.0
    for robot, sig in a.items():
        for name, arr in sig.items():
            pairs = arr.items() if isinstance(arr, dict) else [(name, arr)]
            other = b[robot][name]
            for sub, x in pairs:
                y = np.asarray(other[sub] if isinstance(other, dict) else other, float)
                if sub.endswith("x"):
                    y = y - shift[0]
                elif sub.endswith("y"):
                    y = y - shift[1]
                d = np.abs(np.asarray(x, float) - y)
                if sub in ANGLES:
                    d = np.abs((d + np.pi) % (2 * np.pi) - np.pi)
                worst = max(worst, float(np.max(d / np.maximum(1.0, np.abs(x)), initial=0.0)))
    return worst


def _same_outcome(a, b) -> bool:
    if a[0] != b[0]:
        return False
    if a[0] == "diverged":
        return a[1].robot == b[1].robot and a[1].reason == b[1].reason \
            and abs(a[1].time - b[1].time) <= 1e-12
    return True


def ill_conditioned(spec: dict, py_outcome) -> bool:
    """Whether rounding alone moves this Python run by more than the engine may differ.

    The engine and the kernel differ by rounding only (V8's elementary functions
    are not glibc's). Three probes measure how much rounding-sized changes move
    the Python run itself:

    * the whole formation translated by (0.3, -0.7) m (and its obstacles):
      the closed loop is exactly translation invariant unless the leader tracks
      a fixed reference path, so whatever moves is rounding, amplified (a
      follower passing close to its leader, where F^-1 is near singular, say);
    * the followers' initial poses shifted by 1e-12 and by 1e-15 (m, m, rad), amplified by
      the dynamics (chaotic chattering of a discontinuous or too finely sampled sliding
      mode, say).

    A run that the first moves by more than 1e-10, the second by more than 1e-8 (an
    amplification of 1e4) or by more than the engine's tolerance at 1e-15, or whose
    outcome any of them changes, cannot be expected to agree to 1e-9 between two
    correct implementations.
    """
    ref = _py_signals(py_outcome[1]) if py_outcome[0] == "ok" else None
    probes = []
    # a switching loop can land a probe of one size on the same side of every switch by
    # chance (a sampled terminal ISM moved 7.5e-9 for 1e-12 but 2.2e-7 for 1e-15): two sizes
    for size, limit in ((1e-12, 1e-8), (1e-15, SIGNAL_TOL)):
        shifted = copy.deepcopy(spec)
        for f in shifted["followers"]:
            f["pose"] = [f["pose"][0] + size, f["pose"][1] - size, f["pose"][2] + size]
        probes.append((shifted, (0.0, 0.0), limit))
    if spec["leader"]["motion"]["kind"] != "track":
        dx, dy = 0.3, -0.7  # not dyadic: every coordinate rounds differently
        moved = copy.deepcopy(spec)
        for robot in [moved["leader"], *moved["followers"]]:
            robot["pose"][0] += dx
            robot["pose"][1] += dy
        for o in moved.get("obstacles", []):
            o["center"][0] += dx
            o["center"][1] += dy
        probes.append((moved, (dx, dy), 1e-10))
    for probe, shift, limit in probes:
        out = _python(probe)
        if not _same_outcome(out, py_outcome):
            return True
        if ref is not None and _deviation(ref, _py_signals(out[1]), shift) > limit:
            return True
    return False


def test_generated_scenarios_agree_with_python(tmp_path):
    specs = _draw(engine_specs(), N_GENERATED)
    cases = [{"id": k, "spec": s} for k, s in enumerate(specs)]
    results = run_js(cases, tmp_path)
    worst = Worst()
    outcomes = {"ok": 0, "diverged": 0, "invalid": 0, "ill-conditioned": 0}
    for case in cases:
        py = _python(case["spec"])
        js = results[case["id"]]
        if py[0] != "invalid" and ill_conditioned(case["spec"], py):
            # chaotic: only the kind of outcome can be checked, and that it is clean
            outcomes["ill-conditioned"] += 1
            assert js["ok"] or js["kind"] == "diverged", js
            continue
        outcomes[py[0]] += 1
        try:
            compare(case["id"], case["spec"], py, js, worst)
        except AssertionError as exc:
            raise AssertionError(f"{exc}\nscenario: {json.dumps(case['spec'])}") from None
    print(f"generated: {len(cases)} scenarios {outcomes}; {worst}")
    assert outcomes["invalid"] == 0
    # the comparison is not vacuous: most of the batch is compared sample by sample
    assert outcomes["ok"] + outcomes["diverged"] >= 0.6 * len(cases)


def test_invalid_scenarios_are_rejected_by_both(tmp_path):
    drawn = _draw(invalid_specs(), 150)
    cases = [{"id": k, "spec": spec} for k, (spec, _) in enumerate(drawn)]
    results = run_js(cases, tmp_path)
    for k, (spec, field) in enumerate(drawn):
        with pytest.raises(fl.ScenarioError):
            fl.scenario_from_dict(spec)
        js = results[k]
        assert not js["ok"] and js["kind"] == "invalid", (spec, js)
        msg = js["message"]
        assert "\n" not in msg and msg.strip() == msg and msg, msg
        assert re.search(rf"\b{re.escape(field)}\b", msg), (field, msg)


def test_noise_is_refused_with_a_message(tmp_path):
    spec = fl.load_scenario("line-ism").to_dict()
    spec["sampling"] = {"rate": 50.0}
    spec["noise"] = {"position_std": 0.01, "heading_std": 0.01, "seed": 1}
    fl.scenario_from_dict(spec)  # valid in Python
    js = run_js([{"id": 0, "spec": spec}], tmp_path)[0]
    assert not js["ok"] and js["kind"] == "invalid"
    assert "noise" in js["message"] and "Python" in js["message"]


def test_long_runs_are_refused_or_cut_off(tmp_path):
    spec = fl.load_scenario("line-ism").to_dict()
    spec["duration"] = 5000.0  # 5e6 steps x 2 robots: refused up front
    long_run = copy.deepcopy(spec)
    long_run["duration"] = 200.0  # accepted, but cut off by a budget of 1 ms

    results = run_js([{"id": 0, "spec": spec},
                      {"id": 1, "spec": long_run, "options": {"timeBudgetMs": 1}}], tmp_path)
    for r in results.values():
        assert not r["ok"] and r["kind"] == "budget", r
        assert "dt" in r["message"]


# ------------------------------------------------------------------- runs that stop

def _diverging_cases() -> list[dict]:
    """Runs that stop for each reason, at a well-defined step (no chaotic blow-up)."""
    cases = []
    for ctrl in ("ism", "pid", "bs"):  # a follower started within sigma_min: singular at once
        spec = fl.load_scenario(f"line-{ctrl}").to_dict()
        spec["duration"] = 3.0
        spec["sigma_min"] = 0.3
        spec["followers"][0]["pose"] = [-0.2, 0.1, 0.0]
        cases.append(spec)
    # a follower whose slot lies ahead of its resting leader must pass it: it stops mid-run
    cases.append({
        "name": "collide", "duration": 5.0, "dt": 0.001, "c": 0.1, "sigma_min": 0.05,
        "leader": {"pose": [0.0, 0.0, 0.0], "motion": {"kind": "constant", "v": 0.0,
                                                       "omega": 0.0}},
        "followers": [{"name": "F", "leader": "leader", "pose": [-2.0, 0.0, 0.0],
                       "sigma_d": 1.0, "phi_d": 0.0,
                       "controller": {"kind": "pid", "kp": 2.0, "ki": 0.0, "kd": 0.0}}]})
    spec = fl.load_scenario("line-bs").to_dict()  # a follower started onto its leader
    spec["followers"][0]["pose"] = [0.05, 0.0, 3.1]
    spec["sigma_min"] = 0.05
    cases.append(spec)
    spec = fl.load_scenario("circle-ism").to_dict()  # a leader that leaves the box
    spec["leader"]["motion"] = {"kind": "constant", "v": 1.1e5, "omega": 0.0}
    spec["duration"] = 12.0
    spec["dt"] = 0.01
    cases.append(spec)
    spec = fl.load_scenario("line-ism").to_dict()  # an absurd gain: the input overflows
    spec["followers"][0]["controller"]["k"] = 1e308
    cases.append(spec)
    return cases


def test_runs_that_stop_stop_alike(tmp_path):
    specs = _diverging_cases()
    results = run_js([{"id": k, "spec": s} for k, s in enumerate(specs)], tmp_path)
    stopped = 0
    worst = Worst()
    for k, spec in enumerate(specs):
        py = _python(spec)
        compare(k, spec, py, results[k], worst)
        if py[0] == "diverged":
            stopped += 1
            assert results[k]["message"] == str(py[1]), (results[k]["message"], str(py[1]))
    assert stopped == len(specs)  # the cases above do stop


def _line_bs(**changes) -> dict:
    spec = fl.load_scenario("line-bs").to_dict()
    spec.update(changes)
    return spec


RULES = {  # name: (spec, whether the engine words it exactly as Python)
    "steps": (_line_bs(dt=0.003), True),
    "sigma_d below sigma_min": (_line_bs(sigma_min=0.6), True),
    "record_every": (_line_bs(duration=0.01, dt=0.001, record_every=20), True),
    "sampling": (_line_bs(duration=0.01, dt=0.001, sampling={"rate": 50.0}), True),
    "cycle": (_line_bs(followers=[
        {**fl.load_scenario("line-bs").to_dict()["followers"][0], "name": "A", "leader": "B"},
        {**fl.load_scenario("line-bs").to_dict()["followers"][0], "name": "B", "leader": "A"}]),
        True),
    "control character": (_line_bs(followers=[
        {**fl.load_scenario("line-bs").to_dict()["followers"][0], "name": "F\u200b1"}]), False),
    "NFC duplicate": (_line_bs(followers=[
        {**fl.load_scenario("line-bs").to_dict()["followers"][0], "name": "e\u0301"},
        {**fl.load_scenario("line-bs").to_dict()["followers"][0], "name": "\u00e9"}]), False),
}


def test_schema_rules_match_python(tmp_path):
    names = sorted(RULES)
    results = run_js([{"id": k, "spec": RULES[n][0]} for k, n in enumerate(names)], tmp_path)
    for k, name in enumerate(names):
        spec, exact = RULES[name]
        with pytest.raises(fl.ScenarioError) as info:
            fl.scenario_from_dict(spec)
        js = results[k]
        assert not js["ok"] and js["kind"] == "invalid", (name, js)
        if exact:  # JSON has one kind of number: Python's "50.0" is the engine's "50"
            py_msg = re.sub(r"(\d)\.0\b", r"\1", str(info.value))
            assert js["message"] == py_msg, (name, js["message"], py_msg)


def test_equivalent_bearings_give_equal_convergence_times(tmp_path):
    """A desired bearing stored as 4 pi/3 or as -2 pi/3 (or 4 pi/3 + 2 pi) is one slot.

    The band of "0.66 % of the desired value" is taken on the representative in
    [0, 2 pi) (``metrics.bearing_band_reference``), in Python and in the engine, so
    the bearing's convergence time must not depend on how the angle was written;
    with the stored value, -2 pi/3 would get a band half as wide.
    """
    base = fl.load_scenario("analysis-fixed").to_dict()
    base["duration"] = 6.0
    specs = {}
    for label, phi in (("4pi/3", 4 * math.pi / 3), ("-2pi/3", -2 * math.pi / 3),
                       ("4pi/3+2pi", 4 * math.pi / 3 + 2 * math.pi)):
        spec = json.loads(json.dumps(base))
        for f in spec["followers"]:
            f["phi_d"] = phi
        specs[label] = spec
    results = run_js([{"id": k, "spec": s} for k, s in specs.items()], tmp_path)
    times = {}
    for label, spec in specs.items():
        outcome, res = _python(spec)
        assert outcome == "ok", res
        py = fl.follower_metrics(res)
        js = results[label]["metrics"]
        for name, entry in py.items():
            t_py = entry["bearing"]["convergence_time"]
            assert js[name]["bearing"]["convergence_time"] == t_py, (label, name)
            times.setdefault(name, set()).add(t_py)
    for name, seen in times.items():
        assert len(seen) == 1, (name, seen)
    assert any(t is not None for s in times.values() for t in s)


def test_a_slot_straight_ahead_has_no_convergence_time_in_either_engine(tmp_path):
    """phi_d = 0 (the slider's minimum): its band is empty, so the time is None in both.

    On a straight line the bearing error of such a slot ends in exact zeros, at a sample
    that depends on the last bit of atan2; the rule of ``metrics.convergence_time`` for an
    empty band makes both engines say None instead of two different times.
    """
    spec = fl.load_scenario("line-bs").to_dict()
    for f in spec["followers"]:
        f["phi_d"] = 0.0
    outcome, res = _python(spec)
    assert outcome == "ok", res
    js = run_js([{"id": 0, "spec": spec}], tmp_path)[0]["metrics"]
    for name, entry in fl.follower_metrics(res).items():
        assert entry["bearing"]["convergence_time"] is None
        assert js[name]["bearing"]["convergence_time"] is None
        assert np.any(res[name].e_phi != 0.0)


def test_a_run_without_minimum_distances_differs_only_there(tmp_path):
    """A caller that reads no minimum distance (a live panel: signals without
    "min_distance") runs the kernel with its WITH_MIN_DISTANCE switch off: every signal it
    returns is the full run's, bit for bit; a run asking for all signals afterwards computes
    the distances again (the switch is set back, also after a run that stops), equal to the
    first full run's and to Python's."""
    from noderun import run_module

    spec = json.loads(fl.load_scenario("analysis-fixed").to_json())
    bad = json.loads(fl.load_scenario("analysis-fixed").to_json())
    bad["followers"][0]["pose"] = [-0.1, 0.0, 0.0]   # its front point on the leader: it stops
    src = tmp_path / "spec.json"
    src.write_text(json.dumps({"spec": spec, "bad": bad}))
    script = (
        "import { readFileSync } from 'node:fs';\n"
        "import { simulate, kernel } from './book/_static/live/engine/index.mjs';\n"
        f"const {{ spec, bad }} = JSON.parse(readFileSync({json.dumps(str(src))}, 'utf8'));\n"
        "const lean = ['x', 'y', 'theta', 'v', 'omega', 'sigma', 'phi', 'e_sigma', 'e_phi'];\n"
        "const full = simulate(spec, { metrics: false });\n"
        "const part = simulate(spec, { metrics: false, signals: lean });\n"
        "const switchAfter = kernel.SWITCHES.WITH_MIN_DISTANCE;\n"
        "let stopped = null;\n"
        "try { simulate(bad, { metrics: false, signals: lean }); }\n"
        "catch (e) { stopped = e.kind; }\n"
        "const again = simulate(spec, { metrics: false });\n"
        "const same = (a, b) => a.length === b.length && a.every((x, i) => Object.is(x, b[i]));\n"
        "const out = { switchAfter, stopped, switchAfterStop: kernel.SWITCHES.WITH_MIN_DISTANCE,\n"
        "              leanEqual: {}, minAgain: {}, leanMin: {}, min: {} };\n"
        "for (const f of full.followers) {\n"
        "  out.leanEqual[f] = lean.every((k) => same(full.robots[f][k], part.robots[f][k]));\n"
        "  out.leanMin[f] = part.robots[f].min_distance;\n"
        "  out.minAgain[f] = same(full.robots[f].min_distance, again.robots[f].min_distance);\n"
        "  out.min[f] = Array.from(full.robots[f].min_distance.slice(0, 2000));\n"
        "}\n"
        "console.log(JSON.stringify(out));\n")
    got = json.loads(run_module(script))
    assert got["switchAfter"] == 1 and got["switchAfterStop"] == 1
    assert got["stopped"] == "diverged"
    py = fl.simulate(fl.load_scenario("analysis-fixed"))
    for name in py.followers:
        assert got["leanEqual"][name], name
        assert got["leanMin"][name] is None, name          # not computed, not returned
        assert got["minAgain"][name], name
        np.testing.assert_allclose(got["min"][name], py[name].min_distance[:2000],
                                   rtol=SIGNAL_TOL, atol=SIGNAL_TOL, err_msg=name)
