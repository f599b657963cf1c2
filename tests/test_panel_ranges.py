"""Every slider of every live panel ends on a valid scenario (issue 22, item 4).

The sliders' ends come from one table, :data:`formation_lib.interactive.params.VALID_RANGES`.
Here that table is checked against both validators that refuse scenarios, Python's
(``build_scenario`` -> ``scenario_from_dict``) and the browser engine's (``scenarioFromDict``
under Node):

* every float control of every panel the book renders, at its minimum, its maximum and its
  own value, gives a scenario both accept;
* the table is the validators' rule, not a guess: at an open bound (``sigma_d = 0``) and just
  beyond a closed one (``epsilon = -step``) both refuse the scenario, and the message names
  the field;
* each slider's range is a whole number of steps, so the browser's range input can reach
  its maximum.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest
from noderun import run_cases

import formation_lib as fl
from formation_lib.interactive import params
from formation_lib.scenario import scenario_from_dict

ROOT = Path(__file__).resolve().parent.parent
RUNNER = ROOT / "tests" / "js_validate_runner.mjs"


def book_panels() -> list[tuple[str, str, str | None]]:
    """``(where, scenario, followers)`` of every chapter-4-style panel the book renders."""
    out = []
    for nb in sorted((ROOT / "notebooks").glob("*.ipynb")):
        for i, cell in enumerate(json.loads(nb.read_text())["cells"]):
            meta = cell.get("metadata", {}).get("fl_live") or {}
            for p in meta.get("panels", []):
                out.append((f"{nb.stem} cell {i}", p["scenario"], p.get("followers")))
    for md in [*sorted((ROOT / "book").glob("*.md")), ROOT / "tests/browser/fixtures/live_page.md"]:
        text = md.read_text()
        for m in re.finditer(r"```\{live-panel\}\s+(\S+)\n((?::\w+:.*\n)*)", text):
            opts = dict(re.findall(r":(\w+):\s*(.*)", m.group(2)))
            out.append((md.name, m.group(1), opts.get("followers")))
    return out


PANELS = book_panels()


def _node_validate(specs: dict[str, dict], tmp_path: Path) -> dict[str, str]:
    """``{id: ""}`` for specs the engine accepts, ``{id: message}`` for those it refuses."""
    out = run_cases(RUNNER, [{"id": k, "spec": v} for k, v in specs.items()], tmp_path,
                    timeout=300)
    return {r["id"]: r["message"] for r in out}


def test_the_book_has_panels():
    assert len(PANELS) >= 15, PANELS


def test_every_slider_end_is_valid(tmp_path):
    """Minimum, maximum and own value of every slider: Python and the engine accept them."""
    specs, problems = {}, []
    for where, scenario, followers in PANELS:
        model = params.panel_spec(scenario, followers)
        for c in model["controls"]:
            if c["kind"] != "float":
                continue
            steps = (c["max"] - c["min"]) / c["step"]
            if abs(steps - round(steps)) > 1e-6:
                problems.append(f"{where} {c['key']}: [{c['min']}, {c['max']}] is not a whole "
                                f"number of steps {c['step']}")
            for end in ("min", "max", "value"):
                ident = f"{where} / {scenario} / {followers} / {c['key']} = {end} {c[end]}"
                try:
                    sc = params.build_scenario(scenario, {c["key"]: c[end]}, followers)
                except ValueError as exc:
                    problems.append(f"{ident}: Python refuses it: {exc}")
                    continue
                specs[ident] = json.loads(sc.to_json())
    refused = {k: m for k, m in _node_validate(specs, tmp_path).items() if m}
    problems += [f"{k}: the engine refuses it: {m}" for k, m in refused.items()]
    assert len(specs) > 200
    assert not problems, "\n".join(problems)


def _bound_cases():
    """``(key, value outside the range)`` for every bounded entry of VALID_RANGES."""
    for key, rng in params.VALID_RANGES.items():
        if rng.low is not None:
            yield key, rng.low if rng.low_open else rng.low - 0.01
        if rng.high is not None:
            yield key, rng.high if rng.high_open else rng.high + 0.01


def _panel_with(key: str) -> tuple[str, str | None, dict]:
    for _where, scenario, followers in PANELS:
        for c in params.panel_spec(scenario, followers)["controls"]:
            if c["key"] == key:
                return scenario, followers, c
    raise AssertionError(f"no panel of the book has a control {key!r}")


#: The scenario field each panel key writes (what a refusal's message must name).
FIELD = {"lambda": "lambda", "phi_d_deg": "phi_d", "theta0_deg": "pose", "x0": "pose",
         "y0": "pose", "omega_scale": "omega"}


def test_valid_ranges_are_the_validators_rules(tmp_path):
    """Just outside each bounded range, both validators refuse and name the field; just
    inside (one step), both accept: the table says what the validators do."""
    specs, expect = {}, {}
    cases = list(_bound_cases())
    assert {k for k, _ in cases} >= {"sigma_d", "lambda", "k", "epsilon", "kp", "period"}
    seen = set()
    for key, bad in cases:
        try:
            scenario, followers, c = _panel_with(key)
        except AssertionError:
            continue                          # a key no panel of the book uses
        seen.add(key)
        sc = fl.load_scenario(scenario)
        model = params.panel_spec(sc, followers)
        data = params.apply_values(json.loads(sc.to_json()), params.panel_controls(sc, followers),
                                   {key: bad})
        field = FIELD.get(key, key)
        with pytest.raises(ValueError, match=re.escape(field)):
            scenario_from_dict(data)
        specs[f"{key} bad"] = data
        expect[f"{key} bad"] = field
        rng = params.VALID_RANGES[key]
        if rng.low is not None and bad <= rng.low:
            inside = rng.low + (c["step"] if rng.low_open else 0.0)
        else:
            inside = rng.high - (c["step"] if rng.high_open else 0.0)
        good = params.apply_values(json.loads(sc.to_json()), params.panel_controls(sc, followers),
                                   {key: inside})
        scenario_from_dict(good)
        specs[f"{key} good"] = good
        assert model["controls"]
    assert {"sigma_d", "lambda", "epsilon"} <= seen
    got = _node_validate(specs, tmp_path)
    for ident, message in got.items():
        if ident.endswith(" good"):
            assert message == "", f"{ident}: the engine refuses a valid value: {message}"
        else:
            assert expect[ident] in message, f"{ident}: the engine says {message!r}"


def test_an_unlisted_key_has_no_slider():
    with pytest.raises(fl.ParameterError, match="VALID_RANGES"):
        params.slider_bounds("gain_nobody_knows", 0.0, 1.0, 0.1, 0.5)


def test_an_open_bound_becomes_the_first_step():
    lo, hi = params.slider_bounds("sigma_d", 0.0, 3.0, 0.05, 1.5)
    assert lo == pytest.approx(0.05) and hi == 3.0
    assert params.VALID_RANGES["sigma_d"].contains(lo)
    assert not params.VALID_RANGES["sigma_d"].contains(0.0)
    assert not math.isnan(hi)


def _widget_message(widget: str, values: dict) -> str:
    """Python's verdict on a chapter-1/2 widget's values: '' or the refusal's message."""
    from formation_lib.interactive import _widgets_internal as w

    if widget == "drive":
        return w.drive_frame([(values["v"], values["omega"], values["T"])], c=values["c"],
                             dpi=20.0).message
    offset = w.GEOMETRY_OFFSET if values["perturb"] else None
    return w.geometry_frame(values["sigma_d"], math.radians(values["phi_d_deg"]), values["c"],
                            math.radians(values["heading_deg"]), follower_offset=offset,
                            dpi=20.0).message


def test_widget_slider_ends_are_valid():
    """The chapter-1 drive and chapter-2 geometry widgets (Jupyter's and the book's live
    ones): every slider at its minimum and maximum is a value Python draws; one step beyond
    an open bound of VALID_RANGES (c = 0, sigma_d = 0) Python refuses, naming the key."""
    from formation_lib.interactive import _widgets_internal as w

    checked_outside = set()
    for widget, controls in (("drive", w.drive_controls()), ("geometry", w.geometry_controls())):
        own = {c.key: c.value for c in controls}
        for c in controls:
            if c.kind != "float":
                continue
            rng = params.VALID_RANGES[c.key]
            assert rng.contains(c.min) and rng.contains(c.max), (widget, c)
            for end in (c.min, c.max):
                msg = _widget_message(widget, {**own, c.key: end})
                assert msg == "", f"{widget} {c.key} = {end}: Python refuses it: {msg}"
            if rng.low is not None and rng.low_open:
                msg = _widget_message(widget, {**own, c.key: rng.low})
                assert c.key in msg, f"{widget} {c.key} = {rng.low}: {msg!r}"
                checked_outside.add(c.key)
    assert checked_outside == {"c", "sigma_d"}


def test_sliding_slider_ends_are_valid():
    """Chapter 3's scalar sliding-mode panel: every slider end runs in Python."""
    from formation_lib.studies import _sliding_internal as sl

    controls = sl.scalar_smc_controls()
    own = {c.key: c.value for c in controls}
    for c in controls:
        assert params.VALID_RANGES[c.key].contains(c.min), c
        assert params.VALID_RANGES[c.key].contains(c.max), c
        for end in (c.min, c.max):
            v = {**own, c.key: end}
            sl.simulate_scalar_smc(k=v["k"], epsilon=v["epsilon"], rate=10.0 ** v["log10_rate"],
                                   disturbance=v["disturbance"], duration=0.5)
