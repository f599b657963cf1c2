"""Numbers, JSON and TOML edge cases, and memory (issue 25, classes 6, 7 and 8).

6. Every numeric input, in a file or on the command line, is refused with its
   field's name when it is non-finite or out of range, including integers beyond
   the largest float (a 401-digit ``duration``) or beyond 2^53 where an exact
   integer is due.
7. A key given twice is refused with the key (its path) named, in JSON and in
   TOML; a byte-order mark is accepted (``test_invalid_corpus`` checks the engine
   agrees); a lone surrogate is no robot name.
8. The noise arrays count against ``memory_limit``, and the limit is checked
   before they are drawn.
"""

from __future__ import annotations

import copy
import json

import pytest

import formation_lib as fl
from formation_lib import cli
from formation_lib.realism import Noise

HUGE = 10 ** 400  # a 401-digit integer: float() of it overflows


def _base() -> dict:
    spec = fl.load_scenario("line-pid").to_dict()
    spec["duration"] = 0.5
    return spec


# every numeric field a scenario has, as (path, setter)
def _set(path):
    def setter(spec, value):
        node = spec
        keys = path.replace("[", ".").replace("]", "").split(".")
        for k in keys[:-1]:
            node = node[int(k)] if k.isdigit() else node.setdefault(k, {})
        last = keys[-1]
        node[int(last) if last.isdigit() else last] = value
    return setter


NUMERIC_FIELDS = [
    "duration", "dt", "c", "sigma_min", "leader.pose[0]", "leader.pose[2]",
    "leader.motion.v", "leader.motion.omega", "followers[0].pose[1]",
    "followers[0].sigma_d", "followers[0].phi_d", "followers[0].c", "followers[0].c_model",
    "followers[0].controller.kp", "followers[0].controller.tau", "limits.v_max",
    "followers[0].limits.omega_max", "disturbance.v_bias", "followers[0].disturbance.frequency",
    "safety.d_safe", "sampling.rate", "obstacles[0].radius", "obstacles[0].center[0]",
]


def _with(path: str, value) -> dict:
    spec = _base()
    if path.startswith("sampling"):
        spec["sampling"] = {"rate": 100.0}
    if path.startswith("obstacles"):
        spec["obstacles"] = [{"center": [50.0, 50.0], "radius": 1.0}]
    _set(path)(spec, value)
    return spec


@pytest.mark.parametrize("path", NUMERIC_FIELDS)
@pytest.mark.parametrize("value", [HUGE, -HUGE, float("inf"), float("nan")],
                         ids=["huge", "-huge", "inf", "nan"])
def test_a_non_finite_number_is_refused_naming_its_field(path, value):
    with pytest.raises(fl.ScenarioError) as info:
        fl.scenario_from_dict(_with(path, value))
    message = str(info.value)
    assert message.startswith(path), message
    assert "\n" not in message and len(message) < 400  # never 401 digits echoed


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_a_401_digit_duration_in_a_file_names_duration(suffix, tmp_path):
    path = tmp_path / f"s{suffix}"
    if suffix == ".json":
        path.write_text(json.dumps(_base()).replace('"duration": 0.5', f'"duration": {HUGE}'))
    else:
        text = path.with_suffix(".json")
        text.write_text(json.dumps(_base()))
        toml = fl.load_scenario(text)
        lines = [f"duration = {HUGE}" if ln.startswith("duration") else ln
                 for ln in _toml(toml.to_dict()).splitlines()]
        path.write_text("\n".join(lines) + "\n")
    with pytest.raises(fl.ScenarioError, match=r": duration must be finite, got a whole "
                                               r"number of 401 digits"):
        fl.load_scenario(path)


def test_an_integer_past_pythons_digit_limit_is_a_scenario_error(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(_toml(_base()).replace("duration = 0.5", "duration = " + "9" * 5000))
    with pytest.raises(fl.ScenarioError, match="not valid TOML"):
        fl.load_scenario(path)


def _toml(spec: dict) -> str:
    """A small TOML writer for the test's flat-enough specs."""
    def value(v):
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        return repr(v)

    out = [f"{k} = {value(v)}" for k, v in spec.items()
           if k not in ("leader", "followers", "notes", "thesis")]
    out.append("[leader]")
    out += [f"{k} = {value(v)}" for k, v in spec["leader"].items()]
    for f in spec["followers"]:
        out.append("[[followers]]")
        out += [f"{k} = {value(v)}" for k, v in f.items()]
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("key", ["q", "p"])
def test_an_ism_exponent_beyond_2_53_is_refused(key):
    spec = fl.load_scenario("line-ism").to_dict()
    spec["followers"][0]["controller"].update(q=1, p=1)
    spec["followers"][0]["controller"][key] = 2 ** 53 + 1
    if key == "q":
        spec["followers"][0]["controller"]["p"] = 2 ** 53 + 3
    with pytest.raises(fl.ScenarioError, match=rf"followers\[0\]\.controller\.{key} must be "
                                               rf"at most 2\^53"):
        fl.scenario_from_dict(spec)
    spec["followers"][0]["controller"].update(q=2 ** 53 - 1, p=2 ** 53 - 1)  # the largest odd
    fl.scenario_from_dict(spec)


def test_a_huge_integer_gain_through_the_api_is_a_parameter_error():
    with pytest.raises(fl.ParameterError, match="k must be finite"):
        fl.controllers.IntegralSlidingMode(k=HUGE)


@pytest.mark.parametrize("tol", ["inf", "nan", "-inf", "0", "-0.5"])
def test_tol_must_be_finite_and_positive(tol, monkeypatch, capsys):
    monkeypatch.setattr(cli, "simulate", lambda *a, **k: pytest.fail("the run started"))
    assert cli.main(["metrics", "line-pid", f"--tol={tol}"]) == 2
    err = capsys.readouterr().err
    assert err == f"error: --tol must be a finite number > 0, got {float(tol)!r}\n"


# ------------------------------------------------------------ 7. JSON and TOML

@pytest.mark.parametrize("old,new,path", [
    ('"dt": 0.001', '"dt": 0.5, "dt": 0.001', "dt"),
    ('"kind": "pid"', '"kind": "ism", "kind": "pid"', "followers[0].controller.kind"),
    ('"sigma_d": 0.5', '"sigma_d": 0.5, "sigma_d": 0.5', "followers[0].sigma_d"),
    ('"pose": [0.0, 0.0, 0.0]', '"pose": [0.0, 0.0, 0.0], "pose": [1.0, 0.0, 0.0]',
     "leader.pose"),
])
def test_a_duplicate_json_key_is_refused_naming_it(old, new, path, tmp_path):
    text = json.dumps(fl.load_scenario("line-pid").to_dict())
    assert old in text
    file = tmp_path / "dup.json"
    file.write_text(text.replace(old, new, 1))
    with pytest.raises(fl.ScenarioError) as info:
        fl.load_scenario(file)
    assert str(info.value).startswith(f"{file}: {path}: duplicate key"), str(info.value)


@pytest.mark.parametrize("edit,path", [
    (lambda t: t.replace("dt = 0.001\n", "dt = 0.5\ndt = 0.001\n"), "dt"),
    (lambda t: t + "[leader]\npose = [0.0, 0.0, 0.0]\n", "leader"),
    (lambda t: t.replace('kind = "pid"', 'kind = "pid", kind = "ism"'),
     "followers[0].controller.kind"),
    (lambda t: t.replace("sigma_d = 0.5", "sigma_d = 0.5\nsigma_d = 2.5", 1),
     "followers[0].sigma_d"),
])
def test_a_duplicate_toml_key_is_refused_naming_it(edit, path, tmp_path):
    text = _toml(fl.load_scenario("line-pid").to_dict())
    changed = edit(text)
    assert changed != text
    file = tmp_path / "dup.toml"
    file.write_text(changed)
    with pytest.raises(fl.ScenarioError) as info:
        fl.load_scenario(file)
    assert str(info.value).startswith(f"{file}: {path}: duplicate key"), str(info.value)


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_a_byte_order_mark_is_accepted_in_either_format(suffix, tmp_path):
    spec = _base()
    text = json.dumps(spec) if suffix == ".json" else _toml(spec)
    plain, marked = tmp_path / f"plain{suffix}", tmp_path / f"marked{suffix}"
    plain.write_text(text, encoding="utf-8")
    marked.write_text("\ufeff" + text, encoding="utf-8")
    assert fl.load_scenario(marked).to_dict() == fl.load_scenario(plain).to_dict()


@pytest.mark.parametrize("name", ["F\ud800", "\udfff", "a\udc00b"])
def test_a_lone_surrogate_is_no_robot_name(name):
    spec = _base()
    spec["followers"][0]["name"] = name
    with pytest.raises(fl.ScenarioError, match=r"followers\[0\]\.name must not contain"):
        fl.scenario_from_dict(spec)


# ------------------------------------------------------------ 8. memory

def _noisy(duration: float, rate: float) -> fl.Scenario:
    spec = fl.load_scenario("line-bs").to_dict()
    spec.update(duration=duration, dt=0.001, record_every=int(duration * 1000),
                sampling={"rate": rate}, noise={"position_std": 0.01, "seed": 3})
    return fl.scenario_from_dict(spec)


def test_noise_counts_against_the_memory_limit_before_it_is_drawn(monkeypatch):
    sc = _noisy(1000.0, 1000.0)  # 1e6 samples x R robots x 3 x 8 B: 24 MB per robot
    outputs = fl.simulator.output_bytes(1, len(sc.followers) + 1, sc.n_steps, sc.record_every)
    assert outputs < 10_000  # two samples recorded: only the noise is large
    monkeypatch.setattr(Noise, "draw", lambda *a: pytest.fail("drawn before the check"))
    for call in (lambda: fl.simulate(sc, memory_limit=20e6),
                 lambda: fl.simulate_batch([sc, sc], memory_limit=20e6)):
        with pytest.raises(fl.ScenarioError) as info:
            call()
        message = str(info.value)
        assert "noise" in message and "memory_limit" in message and "sampling.rate" in message


def test_noise_within_the_limit_still_runs():
    sc = _noisy(2.0, 100.0)
    res = fl.simulate(sc, memory_limit=1e6)
    assert res.t[-1] == pytest.approx(2.0)
    spec = copy.deepcopy(sc.to_dict())
    assert spec["noise"]["seed"] == 3
