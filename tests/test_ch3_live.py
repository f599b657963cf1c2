"""Chapter 3's controller-page widgets in the browser agree with Python (issue 27, item 3).

``book/_static/live/chapter3.mjs`` is the twin of ``formation_lib.studies._ch3_internal``:
the ISM follower's sliding variables and boundary layer (ch3-2), the corrected PID error
loop's roots and response (ch3-3) and the backstepping Lyapunov function along a run
(ch3-4). Under Node, on every slider end and the pages' starting values:

* ISM and backstepping: the same engine run as Python's (generated from Python's kernel),
  continuous and not chaotic, so every signal agrees within ``1e-9`` relative to its
  scale (``max(1, |S|)``; ``V(0)`` for ``V``), and the entry time into the layer is the
  same sample (within one step ``dt``);
* PID: JavaScript solves the quadratic in closed form, Python takes numpy's companion
  matrix eigenvalues: two methods, which agree within ``1e-7`` relative (a double root
  is an eigenvalue only to about the square root of machine precision); the response
  is RK4 in JavaScript against the matrix exponential in Python, within ``1e-6`` of
  ``E(0)``.

Every slider end is a value Python accepts.
"""

from __future__ import annotations

import base64
from pathlib import Path

import numpy as np
import pytest
from noderun import run_cases_by_id

from formation_lib.studies import _ch3_internal as c3

ROOT = Path(__file__).resolve().parent.parent
RUNNER = ROOT / "tests" / "js_ch3_runner.mjs"
TOL = 1e-9
TOL_ROOTS = 1e-7
TOL_RESPONSE = 1e-6


def _node(cases: list[dict], tmp_path: Path) -> dict[str, dict]:
    out = run_cases_by_id(RUNNER, cases, tmp_path)
    errors = {k: v["error"] for k, v in out.items() if "error" in v}
    assert not errors, errors
    return out


def _f64(text: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), dtype="<f8")


def _ends(controls) -> list[dict]:
    """The starting values, and each slider at each end with the others at their start."""
    start = {c.key: c.value for c in controls}
    cases = [dict(start)]
    for c in controls:
        for end in (c.min, c.max):
            cases.append({**start, c.key: end})
    return cases


def test_pid_roots_and_response(tmp_path):
    values = _ends(c3.pid_roots_controls()) + [
        {"kp": 4.0, "ki": 4.0, "kd": 0.0},   # a double root at -2
        {"kp": 3.0, "ki": 1.0, "kd": 1.0},   # two real roots
    ]
    cases = [{"id": str(i), "kind": "pid", **v} for i, v in enumerate(values)]
    out = _node(cases, tmp_path)
    for case in cases:
        js = out[case["id"]]
        kp, ki, kd = case["kp"], case["ki"], case["kd"]
        py = c3.pid_error_roots(kp, ki, kd)
        got = np.array([complex(re, im) for re, im in js["roots"]])
        scale = max(1.0, float(np.max(np.abs(py))))
        assert np.max(np.abs(np.sort_complex(got) - np.sort_complex(py))) <= TOL_ROOTS * scale, \
            (case, got, py)
        q = c3.pid_roots_quantities(kp, ki, kd)
        for key in ("root_re", "root_im", "decay_rate"):
            assert js["quantities"][key] == pytest.approx(q[key], rel=TOL_ROOTS,
                                                          abs=TOL_ROOTS * scale), (case, key)
        t, e = c3.pid_error_response(kp, ki, kd)
        assert np.allclose(_f64(js["t"]), t, rtol=0, atol=1e-12)
        assert np.max(np.abs(_f64(js["e"]) - e)) <= TOL_RESPONSE, case


def test_pid_response_is_the_loop():
    # an independent check of Python's twin: the response is a sum of exp(root t) terms,
    # here a damped cosine at the thesis' gains (distinct complex roots)
    kp, ki, kd = 2.0, 4.0, 0.2
    t, e = c3.pid_error_response(kp, ki, kd)
    s1 = c3.pid_error_roots(kp, ki, kd)[-1]
    a, b = s1.real, abs(s1.imag)
    # E(0) = 1 and (1 + kd) E'(0) = -kp E(0): E = exp(a t) (cos bt + (-kp/(1+kd) - a)/b sin bt)
    c = (-kp / (1 + kd) - a) / b
    assert np.allclose(e, np.exp(a * t) * (np.cos(b * t) + c * np.sin(b * t)), atol=1e-12)


def test_ism_layer_runs(tmp_path):
    values = _ends(c3.ism_layer_controls())
    base = c3.ism_layer_spec()
    cases = [{"id": str(i), "kind": "ism", "base": base, **v} for i, v in enumerate(values)]
    out = _node(cases, tmp_path)
    dt = base["dt"]
    # no setting chatters (a chaotic loop, which two correct programs cannot agree on)
    assert all(v["k"] * dt / v["epsilon"] < 2 for v in values)
    for case, v in zip(cases, values, strict=True):
        js = out[case["id"]]
        r, entry, band = c3.ism_layer_run(v["k"], v["lam"], v["epsilon"])
        assert js["message"] == ""
        ints = r["ISM"].internals
        for key in ("S_sigma", "S_phi"):
            S = np.asarray(ints[key])
            assert np.max(np.abs(_f64(js[key]) - S) / np.maximum(1.0, np.abs(S))) <= TOL, \
                (v, key)
        assert js["band"] == pytest.approx(band, rel=TOL), v
        if entry is None:
            assert js["entry"] is None, v
        else:
            assert js["entry"] == pytest.approx(entry, abs=1.01 * dt), v


def test_bs_gains_runs(tmp_path):
    values = _ends(c3.bs_gains_controls())
    base = c3.bs_gains_spec()
    cases = [{"id": str(i), "kind": "bs", "base": base, **v} for i, v in enumerate(values)]
    out = _node(cases, tmp_path)
    for case, v in zip(cases, values, strict=True):
        js = out[case["id"]]
        r, path = c3.bs_gains_run(v["k1"], v["k2"], v["k3"])
        assert js["message"] == ""
        scale = path.V[0]
        assert np.max(np.abs(_f64(js["V"]) - path.V)) <= TOL * scale, v
        assert js["V0"] == pytest.approx(path.V[0], rel=TOL)
        assert js["max_rise"] == pytest.approx(path.max_rise, abs=TOL * scale)


def test_bs_level_path_is_the_kernels_V():
    # the figure's V, recomputed from the recorded errors, is the V the kernel records
    r, path = c3.bs_gains_run()
    V = np.asarray(r["BS"].internals["V"])
    assert np.allclose(path.V, V, rtol=1e-12, atol=1e-15 * V[0])
    assert path.max_rise <= 1e-12 * V[0]   # V never rises beyond rounding (theorem ch3-thm-bs)
