"""A live panel's part cache reruns only the changed subtrees, to the whole run's numbers
bit for bit (under Node).

``book/_static/live/split.mjs``' ``PartCache`` keeps a panel's last completed run subtree
by subtree of the root leader; a new scenario reruns the subtrees whose inputs changed and
takes the others from the cache. Here sequences of scenarios go through one cache the page's
way (``tests/js_partcache_runner.mjs``: the parts run in two steps, signals then metrics)
and each reply is compared with a whole run of the same scenario, every sample of every
signal and every metric with ``Object.is``: a follower's gain, then another's, the leader's
motion, dt, a follower's desired separation, a follower that diverges and one brought back,
an invalid scenario, the same scenario twice, sampled-data control with measurement noise
(its seed, the followers reordered) and a tree of followers. The same sequences through a
cache whose key leaves out the leader, dt, the noise or the robots' order must differ from
the whole runs where that input changes: the comparison sees a cache that is wrong.
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import pytest
from noderun import run_cases_by_id

ROOT = Path(__file__).resolve().parent.parent
RUNNER = ROOT / "tests" / "js_partcache_runner.mjs"
ALL = ["ISM", "PID", "BS"]


def _spec(name: str) -> dict:
    sys.path.insert(0, str(ROOT / "book" / "_ext"))
    import live_panels

    import formation_lib as fl
    return live_panels.scenario_json(fl.load_scenario(name))


def _follower(spec: dict, name: str) -> dict:
    return next(f for f in spec["followers"] if f["name"] == name)


def _changed(spec: dict, edit) -> dict:
    out = copy.deepcopy(spec)
    edit(out)
    return out


def _star() -> list[tuple[str, dict, list[str] | None]]:
    """(what changed, the scenario, the followers the cache must run: None, not split)."""
    s0 = _spec("analysis-fixed")
    s0["duration"] = 6.0
    s1 = _changed(s0, lambda s: _follower(s, "ISM")["controller"].update(k=5.0))
    s2 = _changed(s1, lambda s: _follower(s, "BS").update(sigma_d=1.2))
    # the thesis' printed PID law diverges (chapter 3): PID stops, the cached ISM and BS
    # are cut to its samples
    s3 = _changed(s2, lambda s: _follower(s, "PID")["controller"].update(variant="printed"))
    s4 = _changed(s2, lambda s: _follower(s, "PID")["controller"].update(kp=3.0))
    s5 = _changed(s4, lambda s: s["leader"]["motion"].update(omega=0.8))
    s6 = _changed(s5, lambda s: s.update(dt=0.002))
    s7 = _changed(s6, lambda s: _follower(s, "ISM").update(sigma_d=-1.0))
    return [("thesis' values", s0, ALL), ("ISM's gain k", s1, ["ISM"]),
            ("BS's sigma_d", s2, ["BS"]), ("PID diverges", s3, ["PID"]),
            ("PID back, another kp", s4, ["PID"]), ("the leader's omega", s5, ALL),
            ("dt", s6, ALL), ("an invalid sigma_d", s7, None),
            ("after the refusal", copy.deepcopy(s6), ALL),
            ("the same scenario again", copy.deepcopy(s6), [])]


def _sampled() -> list[tuple[str, dict, list[str] | None]]:
    s0 = _spec("analysis-fixed")
    s0["duration"] = 3.0
    s0["sampling"] = {"rate": 100.0, "delay": 0.02}
    s0["noise"] = {"seed": 11, "position_std": 0.01, "heading_std": 0.005}
    s1 = _changed(s0, lambda s: _follower(s, "ISM")["controller"].update(k=5.0))
    s2 = _changed(s1, lambda s: s["noise"].update(seed=12))
    # the measurement noise of a robot is drawn by its index: a new order reruns all
    s3 = _changed(s2, lambda s: s["followers"].reverse())
    s4 = _changed(s3, lambda s: _follower(s, "BS")["controller"].update(k1=8.0))
    return [("sampled with noise", s0, ALL), ("ISM's gain k", s1, ["ISM"]),
            ("the noise seed", s2, ALL), ("the followers reversed", s3, ["BS", "PID", "ISM"]),
            ("BS's gain k1", s4, ["BS"])]


def _tree() -> list[tuple[str, dict, list[str] | None]]:
    star = _spec("analysis-fixed")
    star["duration"] = 3.0

    def follower(name, leader, law, **extra):
        f = copy.deepcopy(_follower(star, law))
        f.update(name=name, leader=leader, **extra)
        return f
    s0 = copy.deepcopy(star)
    s0["followers"] = [
        follower("A", "leader", "ISM"),
        follower("A1", "A", "PID", pose=[-2.5, 3.0, 0.0]),
        follower("A2", "A", "BS", pose=[-2.6, 2.7, 0.2]),
        follower("B", "leader", "PID"),
        follower("C", "leader", "BS"),
        follower("C1", "C", "ISM", pose=[-2.4, 3.1, -0.1]),
    ]
    s1 = _changed(s0, lambda s: _follower(s, "C1")["controller"].update(k=5.0))
    s2 = _changed(s1, lambda s: _follower(s, "A2").update(c_model=0.12))

    def two(s):         # two subtrees at once: two parts run (of two workers), B cached
        _follower(s, "A1")["controller"].update(kp=3.0)
        _follower(s, "C")["controller"].update(k1=8.0)
    s3 = _changed(s2, two)
    return [("a tree", s0, ["A", "A1", "A2", "B", "C", "C1"]), ("C1's gain", s1, ["C", "C1"]),
            ("A2's model", s2, ["A", "A1", "A2"]),
            ("A1's and C's gains", s3, ["A", "A1", "A2", "C", "C1"])]


SEQUENCES = {"star": (_star(), 2), "sampled": (_sampled(), 2), "tree": (_tree(), 3),
             "tree-2": (_tree(), 2)}
#: A cache blind to one input, on a sequence where it changes, and the step that changes it.
BLIND = [("leader", "star", "the leader's omega"), ("dt", "star", "dt"),
         ("noise", "sampled", "the noise seed"), ("order", "sampled", "the followers reversed")]


@pytest.fixture(scope="module")
def replies(tmp_path_factory):
    cases = [{"id": sid, "specs": [s for _w, s, _r in steps], "parts": parts, "blind": None}
             for sid, (steps, parts) in SEQUENCES.items()]
    cases += [{"id": f"blind-{blind}", "specs": [s for _w, s, _r in SEQUENCES[sid][0]],
               "parts": SEQUENCES[sid][1], "blind": blind} for blind, sid, _step in BLIND]
    return run_cases_by_id(RUNNER, cases, tmp_path_factory.mktemp("partcache"))


@pytest.mark.parametrize("sid", list(SEQUENCES))
def test_the_cached_runs_equal_whole_runs_bit_for_bit(replies, sid):
    steps, _parts = SEQUENCES[sid]
    got = replies[sid]["steps"]
    assert len(got) == len(steps)
    for (what, _s, _r), step in zip(steps, got):
        assert step["outcome"] == step["whole"], f"{sid}, {what}: {step}"
        assert step["differences"] == [], f"{sid}, {what}: {step['differences']}"
        if step["outcome"] != "invalid":
            assert step["samples"] > 1, f"{sid}, {what}"


@pytest.mark.parametrize("sid", list(SEQUENCES))
def test_only_the_changed_subtrees_run(replies, sid):
    steps, _parts = SEQUENCES[sid]
    for (what, spec, ran), step in zip(steps, replies[sid]["steps"]):
        if ran is None:
            assert not step["split"], f"{sid}, {what}: an invalid scenario is not planned"
            continue
        assert step["split"], f"{sid}, {what}"
        assert step["ran"] == ran, f"{sid}, {what}: ran {step['ran']}, want {ran}"
        roots = [f["name"] for f in spec["followers"] if f["leader"] == "leader"]
        assert step["cached"] == len(roots) - sum(r in ran for r in roots), f"{sid}, {what}"


def test_the_stop_and_the_return_after_it(replies):
    """PID's printed law stops the run (ISM and BS from the cache, cut to its samples); PID
    brought back reruns alone: the stop kept the last completed run's ISM and BS."""
    steps = dict(zip([w for w, _s, _r in SEQUENCES["star"][0]], replies["star"]["steps"]))
    stop = steps["PID diverges"]
    assert stop["outcome"] == "diverged" and stop["cached"] == 2
    assert 1 < stop["samples"] < steps["BS's sigma_d"]["samples"]
    assert steps["PID back, another kp"]["ran"] == ["PID"]
    assert steps["an invalid sigma_d"]["outcome"] == "invalid"


@pytest.mark.parametrize("blind, sid, changed", BLIND, ids=[b for b, _s, _c in BLIND])
def test_a_cache_blind_to_an_input_fails_the_comparison(replies, blind, sid, changed):
    steps = SEQUENCES[sid][0]
    got = dict(zip([w for w, _s, _r in steps], replies[f"blind-{blind}"]["steps"]))
    assert got[changed]["differences"], \
        f"a cache that ignores {blind} gave the whole run's numbers at '{changed}'"
    # before that input changes, the blind cache is as right as the real one
    for what, _s, _r in steps[:[w for w, _s, _r in steps].index(changed)]:
        assert got[what]["differences"] == [], f"blind-{blind}, {what}"


def test_the_cache_refuses_a_bad_part_count():
    from noderun import run_module
    out = run_module(
        'import { PartCache } from "./book/_static/live/split.mjs";\n'
        'try { new PartCache().plan({}, 1.5, []); } '
        'catch (e) { console.log(e.name + ": " + e.message); }\n')
    assert out.strip() == "RangeError: parts must be an integer >= 1 (workers), got 1.5"


def test_two_changed_subtrees_run_in_two_parts_beside_the_cached_one(replies):
    step = replies["tree-2"]["steps"][-1]
    assert step["ran"] == ["A", "A1", "A2", "C", "C1"] and step["cached"] == 1
    assert step["parts"] == 2 and step["differences"] == []
    # one changed subtree runs in one part, whatever the workers
    assert [s["parts"] for s in replies["tree"]["steps"][1:3]] == [1, 1]
