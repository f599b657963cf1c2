"""Scenarios as data: built-ins, the TOML schema, and bad input.

Bad input of every kind listed in the design issue gives a ScenarioError (a
ValueError) with a one-line message naming the field; hypothesis generates many
valid specs (they load and simulate, or stop with a SimulationDiverged naming
time and robot) and mutates them into invalid ones.
"""

from __future__ import annotations

import copy
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import formation_lib as fl

BUILTIN_NAMES = tuple(fl.builtin_scenarios())

# ------------------------------------------------------------------------------ built-ins


def test_builtin_catalogue():
    names = fl.builtin_scenarios()
    expected = {f"{path}-{ctrl}" for path in ("line", "circle", "figure-eight")
                for ctrl in ("ism", "pid", "bs")} | {"analysis-fixed", "analysis-variable"}
    assert set(names) == expected
    for name, desc in names.items():
        assert desc and "\n" not in desc, name


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_builtin_loads_and_round_trips(name):
    sc = fl.load_scenario(name)
    assert sc.name == name and sc.source == f"builtin:{name}"
    assert sc.thesis.get("section", "").startswith("4.")
    assert sc.notes  # every choice the thesis leaves open is written down
    again = fl.scenario_from_dict(sc.to_dict())
    assert again.to_dict() == sc.to_dict()
    short = sc.replace(duration=0.2)
    assert np.array_equal(fl.simulate(short).poses,
                          fl.simulate(fl.scenario_from_dict(short.to_dict())).poses)


def test_builtin_matches_its_thesis_gains():
    """Chapter 4's gains: ISM lambda = 1.2, k = 8.5 on the line, 1 and 7 elsewhere; PID
    2, 4, 0.2; BS 10, 2, 1 (read from the thesis text, not from a run)."""
    ism_line = fl.load_scenario("line-ism").followers[0].controller
    assert (ism_line.lam, ism_line.k) == (1.2, 8.5)
    for name in ("circle-ism", "figure-eight-ism", "analysis-fixed"):
        ctrl = fl.load_scenario(name).followers[0].controller
        assert (ctrl.lam, ctrl.k) == (1.0, 7.0)
    pid = fl.load_scenario("line-pid").followers[0].controller
    assert (pid.kp, pid.ki, pid.kd) == (2.0, 4.0, 0.2)
    bs = fl.load_scenario("circle-bs").followers[0].controller
    assert (bs.k1, bs.k2, bs.k3) == (10.0, 2.0, 1.0)


MINIMAL = """\
name = "analysis-circle"
duration = 10.0   # s
dt = 0.001        # s
c = 0.1           # m
[leader]
pose = [0.0, 0.0, 0.0]
motion = { kind = "constant", v = 2.0, omega = 1.0 }
[[followers]]
name = "ISM"
leader = "leader"
pose = [-1.25, 1.5, 0.0]
sigma_d = 1.5
phi_d = 2.0943951023931953
controller = { kind = "ism", lambda = 1.0, k = 7.0, epsilon = 0.01 }
"""


def test_the_documented_minimal_schema_loads(tmp_path):
    path = tmp_path / "minimal.toml"
    path.write_text(MINIMAL)
    sc = fl.load_scenario(path)
    assert sc.followers[0].controller == fl.IntegralSlidingMode(lam=1.0, k=7.0, epsilon=0.01)
    assert sc.source == str(path)
    assert fl.load_scenario(str(path)).to_dict() == sc.to_dict()


# ---------------------------------------------------------------------- bad input (TOML)

def _edit(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


BAD = {
    "missing dt": (_edit(MINIMAL, "dt = 0.001        # s\n", ""), "dt"),
    "missing sigma_d": (_edit(MINIMAL, "sigma_d = 1.5\n", ""), "sigma_d"),
    "missing leader table": (MINIMAL.split("[leader]")[0] + MINIMAL.split(
        'motion = { kind = "constant", v = 2.0, omega = 1.0 }\n')[1], "leader"),
    "mistyped dt": (_edit(MINIMAL, "dt = 0.001", 'dt = "fast"'), "dt"),
    "misspelled key": (_edit(MINIMAL, "sigma_d = 1.5", "sigma_dd = 1.5"), "sigma_d"),
    "unknown controller": (_edit(MINIMAL, 'kind = "ism"', 'kind = "lqr"'), "controller.kind"),
    "unknown gain": (_edit(MINIMAL, "epsilon = 0.01", "eps = 0.01"), "eps"),
    "duration 0": (_edit(MINIMAL, "duration = 10.0", "duration = 0.0"), "duration"),
    "duration < 0": (_edit(MINIMAL, "duration = 10.0", "duration = -1.0"), "duration"),
    "dt 0": (_edit(MINIMAL, "dt = 0.001", "dt = 0.0"), "dt"),
    "dt < 0": (_edit(MINIMAL, "dt = 0.001", "dt = -0.001"), "dt"),
    "sigma_d 0": (_edit(MINIMAL, "sigma_d = 1.5", "sigma_d = 0.0"), "sigma_d"),
    "sigma_d < 0": (_edit(MINIMAL, "sigma_d = 1.5", "sigma_d = -1.5"), "sigma_d"),
    "c 0": (_edit(MINIMAL, "c = 0.1", "c = 0.0"), "c"),
    "c < 0": (_edit(MINIMAL, "c = 0.1", "c = -0.1"), "c"),
    "nan duration": (_edit(MINIMAL, "duration = 10.0", "duration = nan"), "duration"),
    "nan pose": (_edit(MINIMAL, "pose = [-1.25, 1.5, 0.0]", "pose = [-1.25, nan, 0.0]"),
                 "pose"),
    "nan leader pose": (_edit(MINIMAL, "pose = [0.0, 0.0, 0.0]", "pose = [0.0, 0.0, nan]"),
                        "pose"),
    "nan phi_d": (_edit(MINIMAL, "phi_d = 2.0943951023931953", "phi_d = nan"), "phi_d"),
    "nan gain": (_edit(MINIMAL, "k = 7.0", "k = nan"), "k"),
    "inf gain": (_edit(MINIMAL, "lambda = 1.0", "lambda = inf"), "lambda"),
    "nan motion": (_edit(MINIMAL, "v = 2.0", "v = nan"), "v"),
    "pose of length 2": (_edit(MINIMAL, "pose = [-1.25, 1.5, 0.0]", "pose = [-1.25, 1.5]"),
                         "pose"),
    "pose of length 4": (_edit(MINIMAL, "pose = [0.0, 0.0, 0.0]", "pose = [0.0, 0.0, 0.0, 1.0]"),
                         "pose"),
    "leader does not exist": (_edit(MINIMAL, 'leader = "leader"', 'leader = "ghost"'), "leader"),
    "cycle": (_edit(MINIMAL, 'name = "ISM"\nleader = "leader"', 'name = "A"\nleader = "B"')
              + MINIMAL[MINIMAL.index("[[followers]]"):].replace('name = "ISM"', 'name = "B"')
              .replace('leader = "leader"', 'leader = "A"'), "cycle"),
    "duplicate name": (MINIMAL + MINIMAL[MINIMAL.index("[[followers]]"):], "name"),
    "not TOML": ("name = = 'broken'\n[[[", "TOML"),
    "sampling rate not dividing": (MINIMAL + "[sampling]\nrate = 300.0\n", "sampling.rate"),
    # issue 12: loose types and limits
    "motion kind an array": (_edit(MINIMAL, 'kind = "constant"', 'kind = ["constant"]'),
                             "motion.kind"),
    "controller kind an array": (_edit(MINIMAL, 'kind = "ism"', 'kind = ["ism"]'),
                                 "controller.kind"),
    "gain a string": (_edit(MINIMAL, "k = 7.0", 'k = "7"'), "k"),
    "motion v a string": (_edit(MINIMAL, "v = 2.0", 'v = "1"'), "v"),
    "gain a string with an underscore": (_edit(MINIMAL, "k = 7.0", 'k = "1_000"'), "k"),
    "sampling rate tiny": (MINIMAL + "[sampling]\nrate = 1e-300\n", "sampling.rate"),
    "notes nested 1000 deep": (MINIMAL + "[notes]\nx = " + "[" * 1000 + "]" * 1000 + "\n",
                               "nested"),
    "notes tables nested 40 deep": (MINIMAL + "[notes." + ".".join(["a"] * 40) + "]\nx = 1\n",
                                    "notes"),
    "notes tables nested 1000 deep": (MINIMAL + "[notes." + ".".join(["a"] * 1000)
                                      + "]\nx = 1\n", "nested"),
    "record_every above the steps": (_edit(MINIMAL, "c = 0.1", "c = 0.1\nrecord_every = 10001"),
                                     "record_every"),
    "duration off the step grid": (_edit(_edit(MINIMAL, "duration = 10.0", "duration = 1.0"),
                                         "dt = 0.001", "dt = 0.6"), "duration"),
    "newline in a name": (_edit(MINIMAL, 'name = "ISM"', 'name = "F\\nG"'), "name"),
    "carriage return in a name": (_edit(MINIMAL, 'name = "ISM"', 'name = "F\\rG"'), "name"),
    "NUL in a name": (_edit(MINIMAL, 'name = "ISM"', 'name = "F\\u0000G"'), "name"),
    "names equal after NFC": (MINIMAL.replace('name = "ISM"', 'name = "\u00e9"')
                              + MINIMAL[MINIMAL.index("[[followers]]"):].replace(
                                  'name = "ISM"', 'name = "e\u0301"'), "name"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenario_files(case, tmp_path):
    text, field = BAD[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(fl.ScenarioError) as info:
        fl.load_scenario(path)
    assert isinstance(info.value, ValueError)
    msg = str(info.value)
    assert "\n" not in msg, msg
    assert re.search(rf"\b{re.escape(field)}\b", msg), msg
    assert str(path) in msg  # the file is named too


def test_missing_file_and_unknown_name(tmp_path):
    for target in (tmp_path / "nope.toml", "no-such-scenario"):
        with pytest.raises(fl.ScenarioError) as info:
            fl.load_scenario(target)
        msg = str(info.value)
        assert "\n" not in msg and "neither a built-in name" in msg
        assert "analysis-fixed" in msg  # it lists what exists


def test_byte_order_mark_is_accepted(tmp_path):
    plain, bom = tmp_path / "plain.toml", tmp_path / "bom.toml"
    plain.write_text(MINIMAL, encoding="utf-8")
    bom.write_text(MINIMAL, encoding="utf-8-sig")  # what some editors write
    assert bom.read_bytes()[:3] == b"\xef\xbb\xbf"
    assert fl.load_scenario(bom).to_dict() == fl.load_scenario(plain).to_dict()


def test_oversized_file_is_refused_before_reading(tmp_path):
    path = tmp_path / "huge.toml"
    with path.open("wb") as fh:  # sparse: 1 GiB on paper, nothing on disk
        fh.truncate(1024 ** 3)
    with pytest.raises(fl.ScenarioError) as info:
        fl.load_scenario(path)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg and "max_bytes" in msg
    assert str(fl.scenario.MAX_SCENARIO_BYTES) in msg
    small = tmp_path / "small.toml"
    small.write_text(MINIMAL)
    with pytest.raises(fl.ScenarioError, match="max_bytes"):
        fl.load_scenario(small, max_bytes=100)  # the limit is overridable
    assert fl.load_scenario(small, max_bytes=len(MINIMAL)).name == "analysis-circle"


def test_special_file_is_read_up_to_the_limit_only():
    """/dev/zero reports size 0; the bounded read still stops at the limit."""
    with pytest.raises(fl.ScenarioError, match="max_bytes"):
        fl.load_scenario("/dev/zero", max_bytes=1000)


def test_leader_only_scenario_is_documented_and_simulates():
    """``followers = []`` is valid (documented in the schema): the leader alone."""
    assert "``followers = []`` is valid" in fl.scenario.__doc__
    sc = fl.scenario_from_dict(fl.load_scenario("analysis-fixed").to_dict() | {
        "followers": [], "duration": 0.1})
    r = fl.simulate(sc)
    assert r.robots == ("leader",) and r.sigma.shape == (101, 0)
    from formation_lib.metrics import follower_metrics

    assert follower_metrics(r) == {}


def _chain(n: int, reverse: bool) -> dict:
    fol = [{"name": f"F{i}", "leader": "leader" if i == 0 else f"F{i - 1}",
            "pose": [-0.5 * (i + 1), 0.0, 0.0], "sigma_d": 0.5, "phi_d": math.pi - 0.2,
            "controller": {"kind": "backstepping"}} for i in range(n)]
    return {"name": "chain", "duration": 0.002, "dt": 0.001, "c": 0.1,
            "leader": {"pose": [0.0, 0.0, 0.0],
                       "motion": {"kind": "constant", "v": 1.0, "omega": 0.0}},
            "followers": fol[::-1] if reverse else fol}


def test_a_10000_deep_chain_loads_in_topological_order():
    """Loading is linear: a 10,000-deep chain (in reverse file order, the worst case of
    the old pass-by-pass sort) loads; the old cubic check took hours here."""
    from formation_lib.simulator import Formation

    sc = fl.scenario_from_dict(_chain(10_000, reverse=True))
    names = Formation.from_scenario(sc).names
    assert names == ("leader",) + tuple(f"F{i}" for i in range(10_000))


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 12).flatmap(lambda n: st.tuples(st.just(n), st.permutations(range(n)),
                                                        st.lists(st.integers(0, 100), min_size=n,
                                                                 max_size=n))))
def test_topological_order_is_that_of_repeated_passes(case):
    """The linear sort equals the documented one: passes over the file order that place a
    follower once its leader is placed (written here independently, quadratic)."""
    from formation_lib.simulator import Formation

    n, perm, picks = case
    leaders = ["leader"] + [f"F{picks[i] % i}" if i else "leader" for i in range(1, n)]
    fol = [{"name": f"F{i}", "leader": leaders[i] if i else "leader",
            "pose": [-1.0 - i, 0.5 * i, 0.0], "sigma_d": 1.0, "phi_d": math.pi,
            "controller": {"kind": "backstepping"}} for i in range(n)]
    fol = [fol[k] for k in perm]
    spec = _chain(1, False) | {"followers": fol}
    order, placed, pending = [], {"leader"}, list(fol)
    while pending:
        rest = []
        for f in pending:
            if f["leader"] in placed:
                order.append(f["name"])
                placed.add(f["name"])
            else:
                rest.append(f)
        pending = rest
    assert Formation.from_scenario(fl.scenario_from_dict(spec)).names[1:] == tuple(order)


def test_damaged_builtin_is_named(monkeypatch, tmp_path):
    """A damaged built-in file makes ``scenarios`` name the file, not a bare TOML error."""
    import shutil

    from formation_lib import scenario as S

    folder = tmp_path / "scenarios"
    shutil.copytree(S._builtin_dir(), folder)
    (folder / "line-bs.toml").write_text("t,robot,x\n0,leader,1\n")
    monkeypatch.setattr(S, "_builtin_dir", lambda: folder)
    with pytest.raises(fl.ScenarioError, match="line-bs.toml"):
        S.builtin_scenarios()


def test_binary_file_is_rejected(tmp_path):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(fl.ScenarioError, match="not valid TOML"):
        fl.load_scenario(path)


# --------------------------------------------------------------- hypothesis: valid specs

_finite = st.floats(allow_nan=False, allow_infinity=False)
_names = st.sampled_from(["A", "B", "C", "D", "E"])


def _controller():
    ism = st.fixed_dictionaries(
        {"kind": st.just("ism"), "lambda": st.floats(0.2, 3.0), "k": st.floats(1.0, 10.0),
         "epsilon": st.sampled_from([0.0, 0.01, 0.1])},
        optional={"gain_matrix": st.sampled_from(["diagonal", "printed"]),
                  "start_on_surface": st.booleans()})
    terminal = st.sampled_from([{}, {"q": 1, "p": 1}, {"q": 3, "p": 5}, {"q": 1, "p": 3}])
    ism = st.builds(lambda a, b: {**a, **b}, ism, terminal)
    pid = st.fixed_dictionaries(
        {"kind": st.just("pid"), "kp": st.floats(0.0, 5.0), "ki": st.floats(0.0, 5.0),
         "kd": st.floats(0.0, 0.5)},
        optional={"tau": st.floats(0.01, 0.1),
                  "variant": st.sampled_from(["corrected", "printed", "structural",
                                             "rescaled"])})
    bs = st.fixed_dictionaries(
        {"kind": st.just("backstepping"), "k1": st.floats(0.5, 10.0), "k2": st.floats(0.5, 5.0),
         "k3": st.floats(0.1, 2.0)},
        optional={"variant": st.sampled_from(["corrected", "printed"])})
    return st.one_of(ism, pid, bs)


def _motion():
    constant = st.fixed_dictionaries({"kind": st.just("constant"), "v": st.floats(-2, 2),
                                      "omega": st.floats(-2, 2)})
    piecewise = st.lists(st.tuples(st.floats(0.01, 0.1), st.floats(-2, 2), st.floats(-2, 2)),
                         min_size=0, max_size=3).map(
        lambda rows: {"kind": "piecewise", "segments": [[0.0, 1.0, 0.3]] + [
            [round(sum(r[0] for r in rows[:n + 1]), 6), r[1], r[2]] for n, r in enumerate(rows)]})
    s_path = st.fixed_dictionaries({"kind": st.just("s_path"), "v": st.floats(0, 2),
                                    "omega_amplitude": st.floats(-1, 1),
                                    "period": st.floats(1, 20)})
    track = st.fixed_dictionaries({"kind": st.just("track"),
                                   "path": st.sampled_from(["line", "circle", "figure_eight"])},
                                  optional={"speed": st.floats(0.2, 2), "radius": st.floats(1, 5),
                                            "size": st.floats(1, 5), "period": st.floats(5, 30)})
    return st.one_of(constant, piecewise, s_path, track)


@st.composite
def valid_specs(draw):
    n = draw(st.integers(1, 4))
    names = ["A", "B", "C", "D"][:n]
    followers = []
    for k, name in enumerate(names):
        leader = draw(st.sampled_from(["leader"] + names[:k]))
        followers.append({
            "name": name, "leader": leader,
            "pose": [draw(st.floats(-3, 3)), draw(st.floats(-3, 3)), draw(st.floats(-4, 4))],
            "sigma_d": draw(st.floats(0.2, 3.0)), "phi_d": draw(st.floats(-4, 7)),
            "controller": draw(_controller())})
    if draw(st.booleans()):  # file order need not be topological
        followers = draw(st.permutations(followers))
    spec = {"name": "generated", "duration": 0.2, "dt": 0.01, "c": draw(st.floats(0.05, 0.5)),
            "leader": {"pose": [draw(st.floats(-3, 3)), draw(st.floats(-3, 3)),
                                draw(st.floats(-4, 4))], "motion": draw(_motion())},
            "followers": list(followers)}
    if draw(st.booleans()):
        spec["sampling"] = {"rate": draw(st.sampled_from([10.0, 20.0, 50.0, 100.0]))}
    return spec


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(valid_specs())
def test_valid_specs_load_and_simulate(spec):
    sc = fl.scenario_from_dict(spec)
    try:
        r = fl.simulate(sc)
    except fl.SimulationDiverged as exc:
        msg = str(exc)
        assert "\n" not in msg
        assert re.search(r"t = [0-9.e+-]+ s", msg), msg
        assert exc.robot in msg and exc.robot in ("leader", *[f["name"] for f in spec["followers"]])
        p = exc.partial
        for arr in (p.poses, p.inputs, p.sigma, p.phi, p.internals_raw):
            assert np.all(np.isfinite(arr))  # never NaN silently
        return
    assert r.poses.shape == (21, len(spec["followers"]) + 1, 3)
    for arr in (r.t, r.poses, r.inputs, r.sigma, r.phi, r.e_sigma, r.e_phi, r.internals_raw,
                r.controller_states):
        assert np.all(np.isfinite(arr))


# ------------------------------------------------------------- hypothesis: invalid specs

def _paths(spec):
    """(path, key) of the numeric fields that must be finite, with their positivity."""
    out = [(("duration",), True), (("dt",), True), (("c",), True)]
    for k in range(3):
        out.append((("leader", "pose", k), False))
    for n, f in enumerate(spec["followers"]):
        out += [(("followers", n, "sigma_d"), True), (("followers", n, "phi_d"), False)]
        out += [(("followers", n, "pose", k), False) for k in range(3)]
        for key in f["controller"]:
            if key in ("lambda", "k", "k1", "k2", "k3", "tau"):
                out.append((("followers", n, "controller", key), True))
            elif key in ("kp", "ki", "kd", "epsilon"):
                out.append((("followers", n, "controller", key), "nonneg"))
    m = spec["leader"]["motion"]
    for key in ("v", "omega", "omega_amplitude"):
        if key in m:
            out.append((("leader", "motion", key), False))
    for key in ("period", "speed", "radius", "size"):
        if key in m:
            out.append((("leader", "motion", key), True))
    return out


def _get(d, path):
    for p in path[:-1]:
        d = d[p]
    return d, path[-1]


def _label(path):
    """The text an error message must contain to name this field."""
    last = [p for p in path if isinstance(p, str)][-1]
    return last


@st.composite
def invalid_specs(draw):
    spec = copy.deepcopy(draw(valid_specs()))
    kind = draw(st.sampled_from(["delete", "type", "nonfinite", "nonpositive", "ghost_leader",
                                 "cycle", "duplicate", "pose_length", "unknown_key",
                                 "controller_kind", "motion_kind", "number_as_string",
                                 "control_character", "unnormalised_duplicate",
                                 "record_every", "off_grid"]))
    if kind == "number_as_string":  # numbers are TOML numbers everywhere (issue 12)
        path, _ = draw(st.sampled_from(_paths(spec)))
        d, key = _get(spec, path)
        d[key] = draw(st.sampled_from([repr(d[key]), "7", "1_000", " 1.0", "nan"]))
        return spec, _label(path)
    if kind == "control_character":
        n = draw(st.integers(0, len(spec["followers"]) - 1))
        ch = draw(st.sampled_from(["\n", "\r", "\x00", "\t", "\x1b", "\x7f", "\u2028"]))
        spec["followers"][n]["name"] = draw(st.sampled_from(["F", ""])) + ch + "G"
        return spec, "name"
    if kind == "unnormalised_duplicate":
        extra = copy.deepcopy(spec["followers"][0])
        spec["followers"][0]["name"] = "\u00e9"  # é, composed (NFC)
        extra["name"] = "e\u0301"  # é, decomposed (NFD)
        extra["leader"] = "leader"
        spec["followers"].append(extra)
        return spec, "name"
    if kind == "record_every":
        spec["record_every"] = draw(st.integers(21, 10 ** 30))  # 20 steps in valid_specs
        return spec, "record_every"
    if kind == "off_grid":
        spec["duration"] = draw(st.sampled_from([0.205, 0.2 + 1e-6, 0.219, 0.2001]))
        return spec, "duration"
    if kind == "delete":
        choices = [("name",), ("duration",), ("dt",), ("c",), ("leader",), ("followers",),
                   ("leader", "pose"), ("leader", "motion"), ("leader", "motion", "kind")]
        for n in range(len(spec["followers"])):
            choices += [("followers", n, key) for key in ("name", "leader", "pose", "sigma_d",
                                                           "phi_d", "controller")]
            choices.append(("followers", n, "controller", "kind"))
        if spec["leader"]["motion"]["kind"] == "constant":
            choices += [("leader", "motion", "v"), ("leader", "motion", "omega")]
        path = draw(st.sampled_from(choices))
        d, key = _get(spec, path)
        del d[key]
        return spec, _label(path)
    if kind == "type":
        path, _ = draw(st.sampled_from(_paths(spec)))
        d, key = _get(spec, path)
        d[key] = draw(st.sampled_from(["fast", [1.0], {"x": 1}, True, None]))
        return spec, _label(path)
    if kind == "nonfinite":
        path, _ = draw(st.sampled_from(_paths(spec)))
        d, key = _get(spec, path)
        d[key] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        return spec, _label(path)
    if kind == "nonpositive":
        options = [(p, pos) for p, pos in _paths(spec) if pos]
        path, pos = draw(st.sampled_from(options))
        d, key = _get(spec, path)
        if pos == "nonneg":
            d[key] = -draw(st.floats(1e-6, 10.0))
        else:
            d[key] = draw(st.sampled_from([0.0, -0.0, -1e-3, -5.0]))
        return spec, _label(path)
    if kind == "ghost_leader":
        n = draw(st.integers(0, len(spec["followers"]) - 1))
        spec["followers"][n]["leader"] = "ghost"
        return spec, "leader"
    if kind == "cycle":
        fs = spec["followers"]
        if len(fs) == 1:
            fs[0]["leader"] = fs[0]["name"]  # follows itself
        else:
            a, b = draw(st.permutations(range(len(fs))))[:2]
            fs[a]["leader"], fs[b]["leader"] = fs[b]["name"], fs[a]["name"]
        return spec, "cycle"
    if kind == "duplicate":
        spec["followers"].append(copy.deepcopy(spec["followers"][0]))
        if draw(st.booleans()):
            spec["followers"][-1]["name"] = "leader"  # the reserved name
        return spec, "name"
    if kind == "pose_length":
        target = draw(st.sampled_from(["leader"] + list(range(len(spec["followers"])))))
        pose = [0.0] * draw(st.sampled_from([0, 1, 2, 4, 5]))
        if target == "leader":
            spec["leader"]["pose"] = pose
        else:
            spec["followers"][target]["pose"] = pose
        return spec, "pose"
    if kind == "unknown_key":
        where = draw(st.sampled_from(["top", "leader", "follower"]))
        bad = draw(st.sampled_from(["sigmad", "durration", "phi", "gain", "x"]))
        {"top": spec, "leader": spec["leader"], "follower": spec["followers"][0]}[where][bad] = 1.0
        return spec, bad
    if kind == "controller_kind":
        spec["followers"][0]["controller"]["kind"] = draw(st.sampled_from(["lqr", "", "mpc", 3]))
        return spec, "controller.kind"
    spec["leader"]["motion"]["kind"] = draw(st.sampled_from(["spiral", "", None]))
    return spec, "motion.kind"


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(invalid_specs())
def test_invalid_specs_raise_one_line_errors_naming_the_field(case):
    spec, field = case
    with pytest.raises(fl.ScenarioError) as info:
        fl.scenario_from_dict(spec)
    assert isinstance(info.value, ValueError)
    msg = str(info.value)
    assert "\n" not in msg and msg.strip() == msg and msg, msg
    # the field is named as a word ("c" must not be found inside "cycle")
    assert re.search(rf"\b{re.escape(field)}\b", msg), (field, msg)


def test_scenario_must_be_a_table():
    for bad in ([], "analysis-fixed.toml", 3):
        with pytest.raises(fl.ScenarioError):
            fl.scenario_from_dict(bad)


def test_replace_and_with_follower_validate_again():
    sc = fl.load_scenario("analysis-fixed")
    with pytest.raises(fl.ScenarioError, match="duration"):
        sc.replace(duration=-1.0)
    with pytest.raises(fl.ScenarioError, match="sigma_d"):
        sc.with_follower("BS", sigma_d=0.0)
    with pytest.raises(fl.ScenarioError, match="no follower named"):
        sc.with_follower("XYZ", sigma_d=1.0)
    changed = sc.with_follower("BS", controller=fl.Backstepping(k1=3.0))
    assert changed.follower("BS").controller.k1 == 3.0
    assert sc.follower("BS").controller.k1 == 10.0  # the original is untouched


@pytest.mark.parametrize("rows", [((0.0, 1.0, 0.0), (2.0, 1.0, 0.5)),
                                  [[0.0, 1.0, 0.0], [2.0, 1.0, 0.5]],
                                  np.array([[0.0, 1.0, 0.0], [2.0, 1.0, 0.5]])])
def test_a_piecewise_motion_in_python_accepts_the_file_rows_in_any_container(rows):
    assert fl.PiecewiseMotion(segments_=rows).segments().tolist() == [[0.0, 1.0, 0.0],
                                                                        [2.0, 1.0, 0.5]]


@pytest.mark.parametrize("spec", [[[0.0, 1.0, 0.0], [0.0, 1.0, 0.5]], [[0.1, 1.0, 0.0]], [],
                                  [[0.0, 1.0]], [[0.0, 1.0, float("nan")]], 5,
                                  [[0.0, "fast", 0.0]], [[0.0, 1.0, 0.0], 3]])
def test_a_piecewise_motion_in_python_is_refused_as_its_scenario_file_is(spec):
    """One rule (``_checks.piecewise_segments``), so one message, both ways in."""
    with pytest.raises(fl.ParameterError) as from_file:
        fl.motions.motion_from_spec({"kind": "piecewise", "segments": spec}, "motion")
    rows = tuple(map(tuple, spec)) if isinstance(spec, list) and all(
        isinstance(r, list) for r in spec) else spec
    with pytest.raises(fl.ParameterError) as from_python:
        fl.PiecewiseMotion(segments_=rows)
    assert str(from_python.value) == str(from_file.value)
