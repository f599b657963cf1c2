"""A live panel's run split across workers equals the whole run, bit for bit (under Node).

``book/_static/live/split.mjs`` splits a run into parts that each run the root leader and
some of its subtrees (``simulate(spec, {robots})``), and merges the parts' replies (as the
workers send them: packed signals, per-follower metrics, or a stopped run's error and valid
part) into the whole run's. Checked against the whole run in the same process, every sample
of every signal and every metric with ``Object.is`` (so -0 and NaN count too), on scenarios
the panels never show: trees of followers with all three laws, input limits, disturbances,
a model mismatch, sampled-data control with delay and measurement noise, a run that stops
(its error and partial run), and two followers that stop at the same step in different
parts (the kernel names the one first in the whole run's order). Also the page's own way
(live/panel.mjs): the signals first, then the metrics, computed by the workers while the page
draws, a whole run's shared out to the workers it leaves idle. Scenarios whose robots are
coupled (a safety filter, obstacles, the minimum distance asked for), a chain (one subtree)
and an invalid scenario are not split.
"""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path

import pytest
from noderun import run_cases_by_id

ROOT = Path(__file__).resolve().parent.parent
RUNNER = ROOT / "tests" / "js_split_runner.mjs"
#: The signals a panel's worker returns (book/_static/live/common.mjs SIGNALS).
SIGNALS = ["x", "y", "theta", "v", "omega", "sigma", "phi", "e_sigma", "e_phi"]


def _spec(name: str) -> dict:
    sys.path.insert(0, str(ROOT / "book" / "_ext"))
    import live_panels

    import formation_lib as fl
    return live_panels.scenario_json(fl.load_scenario(name))


def _follower(base: dict, name: str, leader: str, law: str, **extra) -> dict:
    """A follower of analysis-fixed with law ``law`` ("ISM", "PID" or "BS"), renamed."""
    f = copy.deepcopy(next(f for f in base["followers"] if f["name"] == law))
    f.update(name=name, leader=leader, **extra)
    return f


def _cases() -> list[dict]:
    star = _spec("analysis-fixed")
    star["duration"] = 4.0
    tree = copy.deepcopy(star)
    tree["followers"] = [
        _follower(star, "A", "leader", "ISM"),
        _follower(star, "A1", "A", "PID", pose=[-2.5, 3.0, 0.0]),
        _follower(star, "A2", "A", "BS", pose=[-2.6, 2.7, 0.2], c_model=0.12),
        _follower(star, "B", "leader", "PID", limits={"v_max": 2.5, "omega_max": 3.0}),
        _follower(star, "C", "leader", "BS", disturbance={"v_bias": 0.05, "omega_amplitude": 0.2,
                                                          "frequency": 1.5}),
        _follower(star, "C1", "C", "ISM", pose=[-2.4, 3.1, -0.1],
                  disturbance={"omega_bias": -0.03},
                  limits={"wheel_radius": 0.05, "track": 0.3, "wheel_speed_max": 80.0}),
    ]
    sampled = copy.deepcopy(star)
    sampled["sampling"] = {"rate": 100.0, "delay": 0.02}
    sampled["noise"] = {"seed": 11, "position_std": 0.01, "heading_std": 0.005}
    stops = copy.deepcopy(star)           # the thesis' printed PID law diverges (chapter 3)
    stops["duration"] = 6.0
    stops["followers"][1]["controller"]["variant"] = "printed"
    tie = copy.deepcopy(stops)            # two identical printed PIDs, in different parts
    pid = stops["followers"][1]
    tie["followers"] = [_follower(stops, "P1", "leader", "PID"),
                        _follower(stops, "P2", "leader", "PID"),
                        # held to slow inputs, so that it does not stop before its leader
                        _follower(star, "P2-child", "P2", "BS", pose=[-2.5, 3.0, 0.0],
                                  limits={"v_max": 3.0, "omega_max": 3.0})]
    assert pid["controller"]["variant"] == "printed"
    safety = copy.deepcopy(star)
    safety["followers"][2]["safety"] = {"d_safe": 0.3, "alpha": 5.0}
    obstacles = copy.deepcopy(star)
    obstacles["obstacles"] = [{"center": [30.0, 30.0], "radius": 0.5}]
    chain = _spec("figure-eight-ism")
    chain["duration"] = 2.0
    invalid = copy.deepcopy(star)
    invalid["followers"][0]["sigma_d"] = -1.0
    cases = []
    for cid, spec, parts in [("star", star, 2), ("star", star, 3), ("tree", tree, 2),
                             ("tree", tree, 3), ("tree", tree, 8), ("sampled", sampled, 2),
                             ("stops", stops, 2), ("stops", stops, 3), ("tie", tie, 2)]:
        cases.append({"id": f"{cid}/{parts}", "spec": spec, "parts": parts, "signals": SIGNALS,
                      "split": True})
    for cid, spec, parts, signals in [
            ("safety", safety, 2, SIGNALS), ("obstacles", obstacles, 2, SIGNALS),
            ("chain", chain, 2, SIGNALS), ("invalid", invalid, 2, SIGNALS),
            ("one-part", star, 1, SIGNALS), ("all-signals", star, 2, None),
            ("min-distance", star, 2, [*SIGNALS, "min_distance"])]:
        cases.append({"id": cid, "spec": spec, "parts": parts, "signals": signals,
                      "split": False})
    return cases


CASES = _cases()


@pytest.fixture(scope="module")
def replies(tmp_path_factory):
    cases = [{k: c[k] for k in ("id", "spec", "parts", "signals")} for c in CASES]
    return run_cases_by_id(RUNNER, cases, tmp_path_factory.mktemp("split"))


@pytest.mark.parametrize("case", [c for c in CASES if c["split"]], ids=lambda c: c["id"])
def test_a_split_run_merges_into_the_whole_run_bit_for_bit(replies, case):
    got = replies[case["id"]]
    plan = got["plan"]
    assert plan is not None, "this run's robots are independent given the leader: split it"
    groups, names = plan["groups"], plan["names"]
    spec = case["spec"]
    assert sorted(names[1:]) == sorted(f["name"] for f in spec["followers"])
    # every follower in exactly one part, with its own leader; the root leader in each
    leaders = {f["name"]: f["leader"] for f in spec["followers"]}
    roots = {n for n, lead in leaders.items() if lead == "leader"}
    assert len(groups) == min(case["parts"], len(roots))
    assert all(g[0] == 0 and g == sorted(g) for g in groups)
    members = [i for g in groups for i in g[1:]]
    assert sorted(members) == list(range(1, len(names)))
    for g in groups:
        held = {names[i] for i in g}
        assert all(leaders[n] in held for n in held - {"leader"}), g
    assert got["merged"] == got["whole"]
    assert got["differences"] == [], got["differences"]
    assert got["samples"] > 1
    # as the page gets it: the signals first, the metrics after (live/panel.mjs)
    assert got["twoSteps"] == [], got["twoSteps"]
    assert all(d == [] for d in got["shared"]), got["shared"]
    # as the page gets it now: each part's metrics with its signals (worker.mjs)
    assert got["oneMessage"] == [], got["oneMessage"]
    assert got["oneWhole"] == [], got["oneWhole"]


@pytest.mark.parametrize("cid", ["star/2", "tree/2", "sampled/2", "chain", "obstacles"])
def test_a_whole_runs_metrics_shared_out_to_workers_equal_its_own(replies, cid):
    """The metrics a panel shows of a run kept whole, computed in one, two or three shares
    (panel.mjs), equal the whole run's (simulate's followerMetrics)."""
    got = replies[cid]
    assert got["whole"] == "ok" and len(got["shared"]) == 3
    assert all(d == [] for d in got["shared"]), got["shared"]
    assert got["oneWhole"] == [], got["oneWhole"]      # and with its signals, in one message


def test_the_stopped_runs_stop_and_name_the_robot_first_in_order(replies):
    stops = replies["stops/2"]
    assert stops["whole"] == "diverged" and stops["error"]["robot"] == "PID"
    tie = replies["tie/2"]
    # P1 and P2 are the same robot (same leader, law and start), so they stop at the same
    # step; P2's subtree is the larger, in the first part, and P1, first in the whole run's
    # order, in the second: the merge must take the second part's error
    assert tie["whole"] == "diverged" and tie["error"]["robot"] == "P1"
    names = tie["plan"]["names"]
    first_part = {names[i] for i in tie["plan"]["groups"][0]}
    assert "P2" in first_part and "P1" not in first_part


@pytest.mark.parametrize("case", [c for c in CASES if not c["split"]], ids=lambda c: c["id"])
def test_a_coupled_or_unsplittable_run_stays_whole(replies, case):
    got = replies[case["id"]]
    assert got["plan"] is None
    assert got["whole"] == ("invalid" if case["id"] == "invalid" else "ok")


def test_the_plan_refuses_a_bad_part_count(tmp_path):
    from noderun import run_module
    out = run_module(
        'import { splitPlan } from "./book/_static/live/split.mjs";\n'
        'try { splitPlan({}, 0, []); } catch (e) { console.log(e.name + ": " + e.message); }\n')
    assert out.strip() == "RangeError: parts must be an integer >= 1 (workers), got 0"


def test_the_engine_refuses_a_robot_set_without_its_leaders(tmp_path):
    from noderun import run_module
    spec = json.dumps(CASES[2]["spec"])
    script = ('import { simulate } from "./book/_static/live/engine/index.mjs";\n'
              f"const spec = {spec};\n"
              "for (const robots of [[0, 2], [1, 2], [0, 0, 1], [0, 9], 'all']) {\n"
              "  try { simulate(spec, { robots }); console.log('ran'); }\n"
              "  catch (e) { console.log(e.name + ': ' + e.message); }\n}\n")
    lines = run_module(script).strip().splitlines()
    assert lines[0] == ("RangeError: options.robots must hold the leader of every robot it "
                        "holds: A1 follows A, left out")
    assert all(line.startswith("RangeError: options.robots must be increasing robot indices "
                               "from 0 (the root leader) to 6") for line in lines[1:]), lines
