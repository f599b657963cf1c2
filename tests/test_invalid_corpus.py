"""One corpus of hostile scenario files, refused alike by Python and the in-browser engine.

``tests/fixtures/invalid_scenarios/`` holds scenario files as a careless or
malicious user would write them (see its README): inherited JavaScript
properties as kinds or path names, kinds given as lists, integers written as
floats, duplicate keys, a byte-order mark, numbers beyond the largest float,
wrong types, out-of-range values and cross-field violations. ``cases.json``
names, for each file, the field that must be named (``null`` where there is
none, as for text that is not JSON: then ``starts``, the words both messages
begin with).

Each file runs through :func:`formation_lib.load_scenario` and, as the same
text, through the engine (``book/_static/live/engine``, under Node). Both must
refuse it: Python with a :class:`~formation_lib.ScenarioError`, the engine with
an error of kind ``"invalid"``; and both messages must begin with the expected
field (Python's after the file name it prefixes).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from test_js_engine import run_js

import formation_lib as fl

CORPUS = Path(__file__).resolve().parent / "fixtures" / "invalid_scenarios"
CASES: dict[str, dict] = json.loads((CORPUS / "cases.json").read_text(encoding="utf-8"))
# a field path as the loaders write it: followers[0].controller.kind, __proto__, dt; a
# cross-field rule names its fields with a slash (duration/dt, followers[0].controller.q/p)
_FIELD = re.compile(r"^([A-Za-z_]\w*(?:/\w+)?(?:\[\d+\])?(?:\.\w+(?:/\w+)?(?:\[\d+\])?)*)"
                    r"(?=[ :]|$)")


def _field(message: str) -> str | None:
    match = _FIELD.match(message)
    return match.group(1) if match else None


def _python_message(path: Path) -> str:
    with pytest.raises(fl.ScenarioError) as info:
        fl.load_scenario(path)
    message = str(info.value)
    prefix = f"{path}: "
    assert message.startswith(prefix), message
    return message[len(prefix):]


def test_the_corpus_lists_every_file_and_only_them():
    on_disk = sorted(p.name for p in CORPUS.glob("*.json") if p.name != "cases.json")
    assert on_disk == sorted(CASES)
    assert len(CASES) >= 40
    # the cross-field rules (q <= p, whole steps, sampling, wheel limits, leaders, names) too
    assert sum(name.startswith("cross-") for name in CASES) >= 15


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    """The engine's verdict on every corpus file, given as text (one node process)."""
    cases = [{"id": name, "spec": (CORPUS / name).read_bytes().decode("utf-8")}
             for name in sorted(CASES)]
    return run_js(cases, tmp_path_factory.mktemp("corpus"))


@pytest.mark.parametrize("name", sorted(CASES))
def test_both_engines_refuse_naming_the_same_field(name, engine):
    expected = CASES[name]["field"]
    py = _python_message(CORPUS / name)
    js = engine[name]
    assert not js["ok"] and js["kind"] == "invalid", (name, js)
    assert "\n" not in js["message"] and "\n" not in py
    if expected is None:  # no field to name (not JSON, not an object): the same words
        starts = CASES[name]["starts"]
        assert py.startswith(starts), (name, py)
        assert js["message"].startswith(starts), (name, js["message"])
        return
    assert _field(py) == expected, (name, py)
    assert _field(js["message"]) == expected, (name, js["message"], py)


def test_inherited_properties_are_refused_when_the_spec_is_an_object(tmp_path):
    """The live panels hand the engine parsed objects, not text: the same verdicts."""
    names = [n for n in sorted(CASES) if n.startswith(("controller-kind", "motion-kind",
                                                       "track-path", "unknown", "limits",
                                                       "leader-unknown", "sampling-proto"))]
    assert len(names) >= 15
    cases = [{"id": n, "spec": json.loads((CORPUS / n).read_text(encoding="utf-8"))}
             for n in names]
    results = run_js(cases, tmp_path)
    for n in names:
        js = results[n]
        assert not js["ok"] and js["kind"] == "invalid", (n, js)
        assert _field(js["message"]) == CASES[n]["field"], (n, js["message"])


def test_a_byte_order_mark_is_accepted_by_both_alike(tmp_path):
    """The rule the CLI documents: a leading BOM is ignored, by Python and the engine."""
    spec = fl.load_scenario("line-pid").to_dict()
    spec["duration"] = 0.5
    text = "\ufeff" + json.dumps(spec)
    path = tmp_path / "bom.json"
    path.write_bytes(text.encode("utf-8"))
    assert path.read_bytes()[:3] == b"\xef\xbb\xbf"
    py = fl.simulate(fl.load_scenario(path))
    js = run_js([{"id": 0, "spec": text}, {"id": 1, "spec": json.dumps(spec)}], tmp_path)
    assert js[0]["ok"] and js[1]["ok"], js
    assert js[0]["t"] == js[1]["t"] and js[0]["robots"] == js[1]["robots"]  # same run, same bits
    assert js[0]["names"] == list(py.robots)


def test_integers_written_as_integers_are_still_accepted(tmp_path):
    """The float-literal rule refuses ``q = 1.0``, not ``q = 1`` (nor ``q = 3, p = 5``)."""
    spec = fl.load_scenario("line-ism").to_dict()
    spec["duration"] = 0.5
    spec["record_every"] = 2
    spec["followers"][0]["controller"].update(q=3, p=5)
    text = json.dumps(spec)
    assert '"q": 3' in text and '"record_every": 2' in text
    fl.scenario_from_dict(json.loads(text))
    js = run_js([{"id": 0, "spec": text}], tmp_path)[0]
    assert js["ok"], js


def test_a_leader_tree_error_names_its_follower_in_the_engine(tmp_path):
    """The translated leader-tree rules raise without a robot; the engine adds the follower
    the message names (followers[n]), for the panel's "robot ..." line."""
    cases = [{"id": n, "spec": json.loads((CORPUS / n).read_text(encoding="utf-8"))}
             for n in ("cross-leader-cycle.json", "cross-leader-does-not-exist.json")]
    results = run_js(cases, tmp_path)
    for case in cases:
        js = results[case["id"]]
        n = int(re.match(r"followers\[(\d+)\]", js["message"]).group(1))
        assert js["robot"] == case["spec"]["followers"][n]["name"], (case["id"], js)
