"""A live panel's runs computed ahead are exact runs, bounded, and never in a real run's way
(under Node).

While its workers are idle, a panel computes the runs of the next keyboard moves of the
slider in use (``book/_static/live/panel.mjs``: a step either way, then a page step) and
keeps them in a bounded cache keyed by the whole scenario (``split.mjs``' ``ResultCache``);
a move whose scenario is kept is shown from it. Here, through ``tests/js_ahead_runner.mjs``:

* the key: equal scenarios share it whatever their key order, any changed field splits it;
* the cache: least recently used evicted first, by count and by bytes;
* the keys' values (``common.mjs``' ``keyValue``, ``aheadValues``), against the values
  written out by hand from Chromium's rules (step, a tenth of the range, the ends);
* preemption (``pool.mjs``' ``AheadPool``, fake workers): ``preempt`` (a hidden page)
  terminates every worker computing ahead, a terminated worker's late reply is ignored, an
  idle one stays; ``drop`` starts nothing more, and a run computing finishes; ``yieldTo``
  (a real run) stops a run ahead while a warm worker is idle to replace it, else lets it
  finish (with no warm worker left, every worker would stay cold);
* a move served from a run computed ahead (one part, against a copy of the part cache,
  which meanwhile keeps another run) shows bit for bit what a fresh run of that scenario
  shows (``Object.is`` on every sample and metric), and its metrics equal Python's
  ``follower_metrics`` to 1e-9 (the engine's rules, tests/test_js_engine.py).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest
from noderun import run_cases_by_id

ROOT = Path(__file__).resolve().parent.parent
RUNNER = ROOT / "tests" / "js_ahead_runner.mjs"
REL = 1e-9


def _panel(name: str, followers):
    sys.path.insert(0, str(ROOT / "book" / "_ext"))
    import live_panels

    import formation_lib as fl
    from formation_lib.interactive.params import panel_spec
    sc = fl.load_scenario(name)
    return live_panels.scenario_json(sc), panel_spec(sc, followers)


def _control(model: dict, key: str) -> dict:
    return next(c for c in model["controls"] if c["key"] == key)


A = {"name": "a", "dt": 0.001, "leader": {"pose": [0, 0, 0], "motion": {"v": 1.0}},
     "followers": [{"name": "F", "sigma_d": 1.0, "controller": {"k": 2.0, "lambda": 1.0}}]}
REORDERED = {"followers": [{"controller": {"lambda": 1.0, "k": 2.0}, "sigma_d": 1.0, "name": "F"}],
             "leader": {"motion": {"v": 1.0}, "pose": [0, 0, 0]}, "dt": 0.001, "name": "a"}
CHANGED = json.loads(json.dumps(A))
CHANGED["followers"][0]["controller"]["k"] = 2.1
DT = {**A, "dt": 0.002}
ORDER = {**A, "leader": {"pose": [0, 0, 0], "motion": {"v": 1.0}}}
#: A slider of min 0.5, max 10, step 0.1 at 2.5, and one of min 0, max 1, step 0.25 at 0.
CONTROL = {"min": 0.5, "max": 10.0, "step": 0.1}
QUARTERS = {"min": 0.0, "max": 1.0, "step": 0.25}
KEYS = ["ArrowRight", "ArrowUp", "ArrowLeft", "ArrowDown", "PageUp", "PageDown", "Home", "End",
        "Enter"]


@pytest.fixture(scope="module")
def replies(tmp_path_factory):
    ism_base, ism_model = _panel("analysis-fixed", "ISM")
    eight_base, eight_model = _panel("figure-eight-ism", None)
    cases = [
        {"id": "keys", "kind": "keys",
         "pairs": [[A, REORDERED], [A, CHANGED], [A, DT], [A, ORDER]]},
        {"id": "count", "kind": "cache", "limits": {"entries": 3, "bytes": 1e6},
         "ops": [["set", "a", 10], ["set", "b", 10], ["set", "c", 10], ["get", "a"],
                 ["set", "d", 10], ["set", "b", 10]]},
        {"id": "bytes", "kind": "cache", "limits": {"entries": 8, "bytes": 2000},
         "ops": [["set", "a", 100], ["set", "b", 100], ["set", "c", 100], ["set", "big", 300]]},
        {"id": "steps", "kind": "keys-of-control", "control": CONTROL, "value": 2.5, "keys": KEYS,
         "direction": 1, "count": 6},
        {"id": "ends", "kind": "keys-of-control", "control": CONTROL, "value": 9.9, "keys": KEYS,
         "direction": -1, "count": 6},
        {"id": "quarters", "kind": "keys-of-control", "control": QUARTERS, "value": 0.0,
         "keys": KEYS, "direction": 1, "count": 4},
        {"id": "pool", "kind": "pool", "size": 2},
        {"id": "ism", "kind": "hit", "base": ism_base, "model": ism_model, "key": "k", "parts": 2,
         "between": 7.0},
        {"id": "leader", "kind": "hit", "base": ism_base, "model": ism_model, "key": "v",
         "parts": 2, "between": 0.7},
        {"id": "eight", "kind": "hit", "base": eight_base, "model": eight_model, "key": "k",
         "parts": 2, "between": 7.0},
    ]
    return run_cases_by_id(RUNNER, cases, tmp_path_factory.mktemp("ahead"))


def test_the_key_is_the_whole_scenario_in_any_key_order(replies):
    assert replies["keys"]["equal"] == [True, False, False, True]


def test_the_cache_evicts_the_least_recently_used_by_count(replies):
    got = replies["count"]
    assert got["after"] == [["a"], ["a", "b"], ["a", "b", "c"], ["b", "c", "a"],
                            ["c", "a", "d"], ["a", "d", "b"]]
    assert got["kept"] == [True] * 5
    assert got["used"] == 3 * 10 * 8          # Float64Array bytes of the three kept
    assert "entries must be an integer >= 1" in got["error"]


def test_the_cache_evicts_by_bytes_and_keeps_nothing_larger_than_its_budget(replies):
    got = replies["bytes"]
    # 800 B each: the third evicts the first; 2400 B is beyond the 2000 B budget
    assert got["after"] == [["a"], ["a", "b"], ["b", "c"], ["b", "c"]]
    assert got["kept"] == [True, True, True, False]


def test_key_values_follow_chromiums_range_input(replies):
    # step 0.1; page step a tenth of 9.5 (0.95) rounded to whole steps from 0.5
    assert replies["steps"]["values"] == [2.6, 2.6, 2.4, 2.4, 3.5, 1.6, 0.5, 10.0, None]
    assert replies["steps"]["ahead"] == [2.6, 2.4, 3.5, 1.6, 10.0, 0.5]
    # at 9.9 a page up stops at the maximum; direction -1 asks for the lower values first
    assert replies["ends"]["values"] == [10.0, 10.0, 9.8, 9.8, 10.0, 9.0, 0.5, 10.0, None]
    assert replies["ends"]["ahead"] == [9.8, 10.0, 9.0, 0.5]
    # at the minimum: no value below it; the page step is at least a step (0.25 > 0.1)
    assert replies["quarters"]["values"] == [0.25, 0.25, 0.0, 0.0, 0.25, 0.0, 0.0, 1.0, None]
    assert replies["quarters"]["ahead"] == [0.25, 1.0]


def test_runs_computed_ahead_are_preempted_or_dropped(replies):
    assert replies["pool"]["log"] == [
        "post w0 a", "post w1 b", "running 2",
        "post w0 c", "done a 1",
        "running 2 pending-d true",
        "terminate w0", "terminate w1", "preempted 2 running 0 pending-d false",
        "post w2 e", "done e 3",
        "post w2 f", "terminate w2", "done f null",
        "workers 3 running 0 preempted 2",
        "post w3 g", "post w4 h", "dropped, computing 2 pending-i false",
        "done g 4", "running 1 workers 5",
    ]


def test_a_real_run_stops_runs_ahead_that_a_warm_worker_can_replace(replies):
    assert replies["pool"]["spares"] == [
        "post w0 a", "post w0 b", "done a 1",
        "post w1 b", "done b 2",            # the spare's warm-up: a repeat of b
        "terminate w1", "yield 1 0",
        "post w0 c", "yield 0 1",
        "post w2 c", "done c 3",
        "post w0 d", "terminate w0", "yield 1 0",
        "post w2 e", "warm 1 running 1 preempted 2",
        "post w3 x", "cold yield 0 1",
    ]


def _python_metrics(spec: dict) -> dict:
    import formation_lib as fl
    return fl.follower_metrics(fl.simulate(fl.scenario_from_dict(spec)))


def _agree(key: str, js, py, dt: float) -> bool:
    """The engine's rules against Python (tests/test_js_engine.py): an index to 1e-9
    relative, the final error (a sample of a signal) to 1e-9 of max(1, |value|), a
    convergence time within one step; undefined (null) on both sides or neither."""
    if py is None or js is None or not math.isfinite(py):
        return (js is None or not math.isfinite(js)) and (py is None or not math.isfinite(py))
    if key == "convergence_time":
        return abs(js - py) <= dt * (1 + 1e-9)
    if key == "final_error":
        return abs(js - py) <= 1e-9 * max(1.0, abs(py))
    return abs(js - py) <= 1e-9 * abs(py) + 1e-15


@pytest.mark.parametrize("cid, parts", [("ism", 1), ("leader", 1), ("eight", None)])
def test_a_move_served_from_a_run_computed_ahead_equals_a_fresh_run(replies, cid, parts):
    steps = replies[cid]["steps"]
    assert len(steps) == 4
    for step in steps:
        what = f"{cid}, value {step['value']}"
        assert step["ok"] and step["samples"] > 1, what
        # one part of the split (the ISM alone, or all three), or a run not split
        assert step["groups"] == parts, what
        assert step["vsFresh"] == [], f"{what}: {step['vsFresh']}"
        assert step["vsWhole"] == [], f"{what}: {step['vsWhole']}"
    for step in steps[:2]:               # Python's numbers (two values per case: time)
        py = _python_metrics(step["spec"])
        for name, m in step["metrics"].items():
            for err in ("separation", "bearing"):
                for key, v in m[err].items():
                    assert _agree(key, v, py[name][err][key], step["spec"]["dt"]), \
                        (cid, step["value"], name, err, key, v, py[name][err][key])


def test_only_the_changed_subtree_is_computed_ahead(replies):
    names = replies["ism"]["steps"][0]["spec"]["followers"]
    ism = 1 + next(i for i, f in enumerate(names) if f["name"] == "ISM")
    assert all(s["group"] == [0, ism] for s in replies["ism"]["steps"])
    assert all(s["group"] == [0, 1, 2, 3] for s in replies["leader"]["steps"])
