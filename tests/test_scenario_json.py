"""Scenarios as JSON: Scenario.to_json, JSON files in load_scenario and the command line.

The JSON has the keys of the TOML schema (what the book's live panels keep in
``data-spec``); reading it back must give the same scenario and the same run.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_scenarios import valid_specs

import formation_lib as fl

ROOT = Path(__file__).resolve().parent.parent
BUILTIN_NAMES = tuple(fl.builtin_scenarios())


def _same_run(a: fl.Scenario, b: fl.Scenario):
    try:
        ra = fl.simulate(a)
    except fl.SimulationDiverged as exc:
        with pytest.raises(fl.SimulationDiverged) as info:
            fl.simulate(b)
        assert str(info.value) == str(exc)
        return
    rb = fl.simulate(b)
    assert ra.robots == rb.robots
    for name in ("t", "poses", "inputs", "sigma", "phi", "e_sigma", "e_phi", "internals_raw",
                 "controller_states", "min_distance", "filter_active"):
        np.testing.assert_array_equal(getattr(ra, name), getattr(rb, name), err_msg=name)


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_builtin_round_trips_through_a_json_file(name, tmp_path):
    sc = fl.load_scenario(name)
    path = tmp_path / f"{name}.json"
    path.write_text(sc.to_json(), encoding="utf-8")
    back = fl.load_scenario(path)
    assert back.to_dict() == sc.to_dict()
    assert json.loads(sc.to_json()) == sc.to_dict()
    _same_run(sc.replace(duration=0.5), back.replace(duration=0.5))


@st.composite
def specs_with_realism(draw):
    spec = draw(valid_specs())
    if "sampling" in spec and draw(st.booleans()):
        spec["noise"] = {"position_std": draw(st.floats(0.0, 0.05)),
                         "heading_std": draw(st.floats(0.0, 0.05)),
                         "seed": draw(st.integers(0, 2**31))}
    if draw(st.booleans()):
        spec["limits"] = {"v_max": draw(st.floats(0.5, 3.0))}
    return spec


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs_with_realism())
def test_generated_scenarios_round_trip_through_json(spec):
    sc = fl.scenario_from_dict(spec)
    text = sc.to_json()
    back = fl.load_scenario(json.loads(text))
    assert back.to_dict() == sc.to_dict()
    _same_run(sc, back)


def test_json_files_are_read_by_every_command(tmp_path, capfd):
    # `simulate` as a process, as a user runs it; the others through the same `main` in this
    # process (each process would pay an interpreter start and the numba import again)
    from formation_lib.__main__ import main

    def here(*args):
        capfd.readouterr()
        status = main(list(args))
        out, err = capfd.readouterr()
        assert status == 0, err
        return out

    sc = fl.load_scenario("line-bs").replace(duration=0.2)
    path = tmp_path / "short.json"
    env_cmd = [sys.executable, "-m", "formation_lib"]
    assert json.loads(here("export", "line-bs")) == fl.load_scenario("line-bs").to_dict()
    path.write_text(sc.to_json(), encoding="utf-8")
    out = tmp_path / "copy.json"
    here("export", str(path), "--out", str(out))
    assert json.loads(out.read_text()) == sc.to_dict()
    assert json.loads(here("metrics", str(path), "--json"))["scenario"] == "line-bs"
    sim = subprocess.run(env_cmd + ["simulate", str(path)], capture_output=True, text=True,
                         cwd=ROOT)
    assert sim.returncode == 0, sim.stderr
    assert sim.stdout.startswith("t,robot,x,y,theta")


@pytest.mark.parametrize("text, words", [("{not json", "not valid JSON"),
                                         ('{"name": NaN}', "not valid JSON"),
                                         ('[1, 2]', "must be a table")])
def test_bad_json_files_give_one_line_errors(text, words, tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(fl.ScenarioError) as info:
        fl.load_scenario(path)
    msg = str(info.value)
    assert words in msg and "\n" not in msg and "bad.json" in msg
