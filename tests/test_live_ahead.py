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
  finish (with no warm worker left, every worker would stay cold); after ``drop`` and
  ``yieldTo`` no spare warms up until the next ``submit``;
* when, and how many (``ahead.mjs``): the reader's pace is the median of the last five
  intervals between settled moves (200 ms before any; a pause of more than 2 s is not a
  pace; bounded below by the settling time); the runs ahead of a move must be done, one
  after the other on each worker, by three quarters of that pace after the reader's last
  act; after three settled moves in a row that land on none of the values predicted,
  nothing is computed ahead until a move lands on one. The expected values are worked out
  by hand from those rules;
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



def _gate(pace, since, run, parallel=1, most=4, fraction=None):
    case = {"paceMs": pace, "sinceMs": since, "runMs": run, "parallel": parallel, "most": most}
    if fraction is not None:
        case["fraction"] = fraction
    return case


INF = "Infinity"
#: (aheadCount's arguments, its count by hand): the runs ahead must be done by 0.75 of the
#: pace after the reader's last act, one after the other per worker.
GATE = [
    (_gate(200, 60, 20), 4),       # 150 - 60 = 90 ms left: 4 runs of 20 ms (at most 4)
    (_gate(200, 60, 40), 2),       # 90 // 40
    (_gate(200, 60, 90), 1),
    (_gate(200, 60, 91), 0),       # one run would end after the deadline
    (_gate(400, 60, 91), 2),       # a slower reader: 300 - 60 = 240 ms left
    (_gate(200, 160, 1), 0),       # the deadline has passed
    (_gate(200, 60, 40, parallel=3), 4),   # 2 rounds of 3 workers, at most 4
    (_gate(200, 60, 40, most=1), 1),
    (_gate(200, 60, None), 1),     # run time unknown: one run, which measures it
    (_gate(INF, 60, 1e6), 4),      # no limit (setAhead's paceMs Infinity)
    (_gate(INF, 60, None), 4),
    (_gate(0, 0, 0), 0),           # paceMs 0: none
    (_gate(200, 60, 0), 4),
    (_gate(200, 60, 20, fraction=0.5), 2),  # 100 - 60 = 40 ms left
]
GATE_CASES = [case for case, _ in GATE]
GATE_BAD = [_gate(-1, 0, 1), _gate(200, -5, 1), _gate(200, 0, -1), _gate(200, 0, 1, parallel=0),
            _gate(200, 0, 1, most=1.5), _gate(200, 0, 1, fraction=0)]
#: Settled moves that land on a predicted value (True) or not, and the back-off after each
#: (misses in a row, off) with three moves.
BACKOFF_COVERED = [False, False, True, False, False, False, False, True, False]
BACKOFF_STATES = [(1, False), (2, False), (0, False), (1, False), (2, False), (3, True),
                  (4, True), (0, False), (1, False)]
#: A ReaderPace (settling 50 ms) scripted, and what each op leaves:
#: (intervals, pace, runMs, lastAct, misses, off, backOffs, a prediction pending).
READER = [
    (["asked", 0], ([], 200, None, 0, 0, False, 0, False)),         # the first: no interval
    (["asked", 30], ([], 200, None, 30, 0, False, 0, False)),       # a drag's frame: not settled
    (["asked", 230], ([200], 200, None, 230, 0, False, 0, False)),
    (["asked", 530], ([200, 300], 250, None, 530, 0, False, 0, False)),
    (["asked", 3530], ([200, 300], 250, None, 3530, 0, False, 0, False)),  # a pause
    (["asked", 3630], ([200, 300, 100], 200, None, 3630, 0, False, 0, False)),
    (["ran", 30], ([200, 300, 100], 200, 30, 3630, 0, False, 0, False)),
    (["ran", 0], ([200, 300, 100], 200, 30, 3630, 0, False, 0, False)),   # served: not a run
    (["ran", 90], ([200, 300, 100], 200, 60, 3630, 0, False, 0, False)),
    (["ran", 40], ([200, 300, 100], 200, 40, 3630, 0, False, 0, False)),
    (["ran", 200], ([200, 300, 100], 200, 90, 3630, 0, False, 0, False)),  # [90, 40, 200]
    (["acted", 3700], ([200, 300, 100], 200, 90, 3700, 0, False, 0, False)),
    (["acted", 3650], ([200, 300, 100], 200, 90, 3700, 0, False, 0, False)),
    (["landed", "x"], ([200, 300, 100], 200, 90, 3700, 0, False, 0, False)),  # none predicted
    (["predict", ["a", "b"]], ([200, 300, 100], 200, 90, 3700, 0, False, 0, True)),
    (["landed", "c"], ([200, 300, 100], 200, 90, 3700, 1, False, 0, False)),
    (["predict", ["a", "b"]], ([200, 300, 100], 200, 90, 3700, 1, False, 0, True)),
    (["landed", "c"], ([200, 300, 100], 200, 90, 3700, 2, False, 0, False)),
    (["predict", ["a", "b"]], ([200, 300, 100], 200, 90, 3700, 2, False, 0, True)),
    (["landed", "d"], ([200, 300, 100], 200, 90, 3700, 3, True, 1, False)),
    (["predict", ["a", "b"]], ([200, 300, 100], 200, 90, 3700, 3, True, 1, True)),
    (["landed", "e"], ([200, 300, 100], 200, 90, 3700, 4, True, 1, False)),
    (["predict", ["a", "b"]], ([200, 300, 100], 200, 90, 3700, 4, True, 1, True)),
    (["landed", "a"], ([200, 300, 100], 200, 90, 3700, 0, False, 1, False)),
    (["predict", ["a", "b"]], ([200, 300, 100], 200, 90, 3700, 0, False, 1, True)),
    (["landed", "z", True], ([200, 300, 100], 200, 90, 3700, 0, False, 1, False)),  # served
]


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
        {"id": "pace", "kind": "pace", "options": {"min": 50},
         "sequences": [[], [180], [100, 300, 200], [100, 200, 300, 400],
                       [1000, 1000, 150, 160, 170, 180, 190], [10, 20, 30], [5000]]},
        {"id": "gate", "kind": "gate", "cases": GATE_CASES, "bad": GATE_BAD},
        {"id": "backoff", "kind": "backoff", "moves": 3, "covered": BACKOFF_COVERED},
        {"id": "never", "kind": "backoff", "moves": "Infinity", "covered": [False] * 5},
        {"id": "reader", "kind": "reader", "settleMs": 50, "script": [op for op, _ in READER]},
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
        "done c 3", "held running 0",   # no spare warms up beside the real run
        "post w2 c",                    # the next submit: it does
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


def test_the_pace_is_the_median_of_the_last_intervals_bounded(replies):
    got = replies["pace"]
    # none: the prior; the median (of an even count: the middle two's mean); the last five
    # only; bounded below (here 50 ms) and above (2 s)
    assert got["values"] == [200, 180, 200, 250, 170, 50, 2000]
    assert "last must be an integer >= 1" in got["error"]


def test_the_runs_ahead_are_as_many_as_finish_well_before_the_next_move(replies):
    got = replies["gate"]
    assert got["counts"] == [count for _, count in GATE]
    errors = got["errors"]
    for name, err in zip(["paceMs", "sinceMs", "runMs", "parallel", "most", "fraction"], errors):
        assert err is not None and err.startswith(f"{name} must be"), (name, err)


def test_three_moves_not_foreseen_stop_computing_ahead_until_one_is(replies):
    got = replies["backoff"]["states"]
    assert [(s["misses"], s["off"]) for s in got] == BACKOFF_STATES
    assert not any(s["off"] for s in replies["never"]["states"])
    assert "moves must be an integer >= 1 or Infinity" in replies["backoff"]["error"]


def test_a_readers_pace_run_times_and_back_off(replies):
    got = replies["reader"]["after"]
    assert len(got) == len(READER)
    keys = ["intervals", "pace", "runMs", "lastAct", "misses", "off", "backOffs", "predicted"]
    for (op, want), state in zip(READER, got):
        assert [state[k] for k in keys] == list(want), (op, state)
    assert replies["reader"]["error"].startswith("settleMs must be")
