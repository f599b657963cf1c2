"""The kernel's parameter layout: one set of named columns, in Python and in the engine.

:mod:`formation_lib._kernel` names every column of the parameter rows (``P_*``) and of
the extension rows (``X_*``). The controllers' and motions' ``params()`` fill them, both
kernels read them, and ``tools/jsgen.py`` exports them to the browser engine's
``kernel.gen.mjs``. These tests hold the three together: the columns fit and do not
collide, the generated module exports the same values, ``params()`` puts each parameter
in its named column, and the engine's own parameter rows (``formationFromScenario``)
equal Python's for every controller and motion kind.
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from formation_lib import _kernel as K
from formation_lib import controllers as ctl
from formation_lib import motions as mo
from formation_lib import realism as re_
from formation_lib.scenario import scenario_from_dict
from formation_lib.simulator import Formation

ROOT = Path(__file__).resolve().parents[1]
GENERATED = ROOT / "book" / "_static" / "live" / "engine" / "kernel.gen.mjs"

#: Column groups of one row: the columns of a group must be distinct (a motion's row
#: holds its kind and then the columns of that kind).
GROUPS = {
    "ism": ("P_ISM_",),
    "pid": ("P_PID_",),
    "bs": ("P_BS_",),
    "constant": ("P_MOTION_KIND", "P_CONST_"),
    "piecewise": ("P_MOTION_KIND", "P_PIECE_"),
    "s_path": ("P_MOTION_KIND", "P_SPATH_"),
    "track": ("P_MOTION_KIND", "P_TRACK_"),
}


def _layout(prefixes: tuple[str, ...]) -> dict[str, int]:
    return {name: value for name, value in vars(K).items()
            if name.isupper() and name.startswith(prefixes) and isinstance(value, int)}


def _exports() -> dict[str, float]:
    text = GENERATED.read_text(encoding="utf-8")
    return {m.group(1): float(m.group(2))
            for m in re.finditer(r"^export const (\w+) = (-?[\d.e+]+);$", text, re.M)}


@pytest.mark.parametrize("group", sorted(GROUPS))
def test_each_row_layout_fits_and_its_columns_are_distinct(group):
    cols = _layout(GROUPS[group])
    assert len(cols) >= 2, cols
    assert all(0 <= c < K.N_PARAMS for c in cols.values()), cols
    assert len(set(cols.values())) == len(cols), cols


def test_every_parameter_column_belongs_to_a_group():
    grouped = set()
    for prefixes in GROUPS.values():
        grouped |= set(_layout(prefixes))
    assert set(_layout(("P_",))) == grouped


def test_extension_columns_are_distinct_and_fit():
    cols = _layout(("X_",))
    assert sorted(cols.values()) == list(range(K.N_EXT))


def test_the_generated_engine_exports_the_same_layout():
    exports = _exports()
    names = _layout(("P_", "X_", "N_", "KIND_", "MOTION_"))
    assert len(names) > 40
    missing = sorted(set(names) - set(exports))
    assert not missing, f"kernel.gen.mjs lacks {missing}: run make js"
    wrong = {n: (v, exports[n]) for n, v in names.items() if exports[n] != v}
    assert not wrong, f"kernel.gen.mjs disagrees with _kernel.py: {wrong}"


def _distinct_row(row: np.ndarray, cols: dict[str, int], values: dict[str, float]):
    for name, value in values.items():
        assert row[cols[name]] == value, (name, row)
    used = {cols[n] for n in values}
    assert np.all(row[[c for c in range(K.N_PARAMS) if c not in used]] == 0.0), row


def test_controller_params_fill_the_named_columns():
    ism = ctl.IntegralSlidingMode(lam=1.5, k=2.5, epsilon=0.25, q=3, p=5,
                                  gain_matrix="printed", start_on_surface=True)
    _distinct_row(ism.params(), vars(K), {"P_ISM_LAMBDA": 1.5, "P_ISM_K": 2.5,
                                          "P_ISM_EPSILON": 0.25, "P_ISM_RATIO": 0.6,
                                          "P_ISM_PRINTED": 1.0, "P_ISM_ON_SURFACE": 1.0})
    pid = ctl.PID(kp=1.5, ki=0.5, kd=0.25, tau=0.125, variant="rescaled")
    _distinct_row(pid.params(), vars(K), {"P_PID_KP": 1.5, "P_PID_KI": 0.5, "P_PID_KD": 0.25,
                                          "P_PID_TAU": 0.125, "P_PID_VARIANT": 3.0})
    bs = ctl.Backstepping(k1=1.5, k2=2.5, k3=3.5, variant="printed")
    _distinct_row(bs.params(), vars(K), {"P_BS_K1": 1.5, "P_BS_K2": 2.5, "P_BS_K3": 3.5,
                                         "P_BS_PRINTED": 1.0})


def test_motion_params_fill_the_named_columns():
    _distinct_row(mo.ConstantMotion(v=1.5, omega=0.25).params(), vars(K),
                  {"P_MOTION_KIND": K.MOTION_CONSTANT, "P_CONST_V": 1.5,
                   "P_CONST_OMEGA": 0.25})
    pw = mo.PiecewiseMotion(((0.0, 1.0, 0.0), (2.0, 1.0, 0.5)))
    _distinct_row(pw.params(3), vars(K), {"P_MOTION_KIND": K.MOTION_PIECEWISE,
                                          "P_PIECE_FIRST": 3.0, "P_PIECE_COUNT": 2.0})
    sp = mo.SPathMotion(v=1.5, omega_amplitude=0.25, period=7.0)
    _distinct_row(sp.params(), vars(K), {"P_MOTION_KIND": K.MOTION_S_PATH, "P_SPATH_V": 1.5,
                                         "P_SPATH_AMPLITUDE": 0.25, "P_SPATH_PERIOD": 7.0})
    tr = mo.TrackedPath(path="figure_eight", size=3.0, period=9.0, kx=1.5, ky=2.5, ktheta=3.5)
    _distinct_row(tr.params(), vars(K), {"P_MOTION_KIND": K.MOTION_TRACK, "P_TRACK_PATH": 2.0,
                                         "P_TRACK_P0": 3.0, "P_TRACK_P1": 9.0,
                                         "P_TRACK_KX": 1.5, "P_TRACK_KY": 2.5,
                                         "P_TRACK_KTHETA": 3.5})


def test_realism_tables_fill_the_named_extension_columns():
    ext = K.default_ext(np.array([0.25]))
    # the kernel's "no realism" row is the Limits() defaults, as the engine fills it
    assert np.array_equal(re_.Limits().fill_ext(ext[0].copy()), ext[0])
    re_.Limits(v_max=1.5, omega_max=2.5, wheel_radius=0.125, track=0.5,
               wheel_speed_max=9.0).fill_ext(ext[0])
    re_.Disturbance(v_bias=0.5, v_amplitude=0.75, omega_bias=-0.25, omega_amplitude=0.375,
                    frequency=2.0).fill_ext(ext[0])
    re_.Safety(d_safe=0.625, alpha=3.0).fill_ext(ext[0])
    want = {"X_CMODEL": 0.25, "X_VMAX": 1.5, "X_WMAX": 2.5, "X_WHEEL_R": 0.125,
            "X_TRACK": 0.5, "X_WHEEL_MAX": 9.0, "X_DV_BIAS": 0.5, "X_DV_AMP": 0.75,
            "X_DW_BIAS": -0.25, "X_DW_AMP": 0.375, "X_DIST_FREQ": 2.0, "X_SAFE_ON": 1.0,
            "X_SAFE_D": 0.625, "X_SAFE_ALPHA": 3.0}
    assert {n: ext[0, getattr(K, n)] for n in want} == want


_MOTIONS = [
    {"kind": "constant", "v": 1.25, "omega": 0.125},
    {"kind": "piecewise", "segments": [[0.0, 1.0, 0.0], [1.0, 1.0, 0.25]]},
    {"kind": "s_path", "v": 1.25, "omega_amplitude": 0.5, "period": 7.0},
    {"kind": "track", "path": "circle", "radius": 3.0, "speed": 1.5, "kx": 2.0, "ky": 9.0,
     "ktheta": 3.0},
]
_CONTROLLERS = [
    {"kind": "ism", "lambda": 1.5, "k": 2.5, "epsilon": 0.25, "q": 3, "p": 5,
     "gain_matrix": "printed", "start_on_surface": True},
    {"kind": "pid", "kp": 1.5, "ki": 0.5, "kd": 0.25, "tau": 0.125, "variant": "structural"},
    {"kind": "backstepping", "k1": 1.5, "k2": 2.5, "k3": 3.5, "variant": "printed"},
]


def _spec(motion: dict) -> dict:
    followers = [{"name": f"F{k}", "leader": "leader", "sigma_d": 1.0 + k, "phi_d": 2.0,
                  "pose": [-1.0 - k, -1.0, 0.0], "controller": c}
                 for k, c in enumerate(_CONTROLLERS)]
    return {"name": "layout", "duration": 1.0, "dt": 0.01, "c": 0.1,
            "leader": {"pose": [0.0, 0.0, 0.0], "motion": motion}, "followers": followers,
            "limits": {"v_max": 1.5, "wheel_radius": 0.125, "track": 0.5,
                       "wheel_speed_max": 9.0},
            "disturbance": {"v_bias": 0.5, "omega_amplitude": 0.375, "frequency": 2.0},
            "safety": {"d_safe": 0.625}}


def test_the_engine_fills_the_same_parameter_rows_as_python(tmp_path):
    specs = [_spec(m) for m in _MOTIONS]
    cases = tmp_path / "cases.json"
    cases.write_text(json.dumps(specs), encoding="utf-8")
    engine = (ROOT / "book" / "_static" / "live" / "engine" / "index.mjs").as_uri()
    script = (
        f"import fs from 'node:fs';\n"
        f"import {{ scenarioFromDict, formationFromScenario }} from '{engine}';\n"
        "const specs = JSON.parse(fs.readFileSync(process.argv[1], 'utf8'));\n"
        "const rows = specs.map((s) => { const f = formationFromScenario(scenarioFromDict(s));\n"
        "  return { shape: f.params.shape, data: Array.from(f.params),\n"
        "           ext: Array.from(f.ext) }; });\n"
        "process.stdout.write(JSON.stringify(rows));\n")
    out = subprocess.run(["node", "--input-type=module", "-e", script, str(cases)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    for spec, row in zip(specs, rows):
        py = Formation.from_scenario(scenario_from_dict(spec))
        js = np.asarray(row["data"], dtype=float).reshape(row["shape"])
        np.testing.assert_array_equal(js, py.params, err_msg=spec["leader"]["motion"]["kind"])
        # JSON has no Infinity: JSON.stringify writes null for the unlimited omega_max
        ext = np.array([np.inf if v is None else v for v in row["ext"]]).reshape(py.ext.shape)
        np.testing.assert_array_equal(ext, py.ext)
