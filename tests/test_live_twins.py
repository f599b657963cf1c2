"""Chapter 5's explorer twins in the browser agree with Python (issue 22, item 2).

For the realism explorer of section 5.1 (``book/_static/live/explorers.mjs`` against
``formation_lib.studies.live_twins``), under Node, on every control end and choice with
the others at their values, and on a spread of combinations:

* the scenario the browser builds equals Python's (both read back through
  ``scenario_from_dict(...).to_dict()``, exactly);
* the run stops in both or in neither, and the metrics it shows (ITAE of the position
  error, total variation of omega, energy: ``montecarlo.result_metrics``) equal Python's on
  the same scenario to 1e-9 relative, where Python's own result moves less than 1e-10 when
  the follower starts 1e-15 m off; elsewhere (a chattering or stopped run) to 100 times
  that movement.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import pytest

import formation_lib as fl
from formation_lib.errors import SimulationDiverged
from formation_lib.scenario import scenario_from_dict
from formation_lib.studies import live_twins as lt
from formation_lib.studies import montecarlo as mc

ROOT = Path(__file__).resolve().parent.parent
RUNNER = ROOT / "tests" / "js_twins_runner.mjs"
NODE = shutil.which("node") or shutil.which("nodejs")
TOL = 1e-9
PROBE = 1e-15
KEYS = ("ITAE_position", "tv_omega", "energy")


def _node(cases: list[dict], tmp_path: Path) -> dict[str, dict]:
    if NODE is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("node is not installed (CI=true)")
        pytest.skip("node is not installed")
    src, dst = tmp_path / "cases.json", tmp_path / "out.json"
    src.write_text(json.dumps(cases))
    proc = subprocess.run([NODE, str(RUNNER), str(src), str(dst)], capture_output=True,
                          text=True, cwd=ROOT, timeout=900)
    assert proc.returncode == 0, proc.stderr
    return {r["id"]: r for r in json.loads(dst.read_text())}


def python_metrics(spec: dict) -> tuple[dict | None, str]:
    """montecarlo.result_metrics' three numbers on ``spec`` (the valid part of a stopped run)."""
    sc = scenario_from_dict(spec)
    try:
        r, msg = fl.simulate(sc), ""
    except SimulationDiverged as exc:
        r, msg = exc.partial, str(exc)
    if r is None or len(r.t) < 2:
        return None, msg
    m = mc.result_metrics(r)[sc.followers[0].name]
    return {k: m[k] for k in KEYS}, msg


def realism_settings() -> list[dict]:
    controls = lt.realism_controls()
    own = {c.key: c.value for c in controls}
    out = []
    for c in controls:
        ends = (c.min, c.max) if c.kind == "float" else [o for o in c.options if o != c.value]
        for x in ends:
            for ctrl in ("ISM", "PID", "BS"):
                out.append({**own, "controller": ctrl, c.key: x})
    for ctrl, rate, delay, bias in itertools.product(("ISM", "PID", "BS"), ("0", "100", "20"),
                                                     (0.0, 2.0), (0.0, -0.5)):
        out.append({**own, "controller": ctrl, "rate_hz": rate, "delay_periods": delay,
                    "omega_bias": bias, "v_max": 1.5, "omega_max": 4.0})
    return out


def test_realism_twin_agrees_with_python(tmp_path):
    bases = lt.realism_bases()
    settings = realism_settings()
    cases = [{"id": str(i), "bases": bases, "values": v, "half_track": lt.HALF_TRACK}
             for i, v in enumerate(settings)]
    got = _node(cases, tmp_path)
    problems, exact = [], 0
    for c in cases:
        js = got[c["id"]]
        where = json.dumps(c["values"])
        assert "error" not in js, f"{where}: the twin refuses it: {js['error']}"
        v = dict(c["values"])
        want_spec = lt.realism_dict(**v)
        if scenario_from_dict(js["spec"]).to_dict() != want_spec:
            problems.append(f"{where}: the twin builds another scenario:\n{js['spec']}")
            continue
        py, msg = python_metrics(want_spec)
        if bool(msg) != bool(js["message"]):
            problems.append(f"{where}: Python {msg or 'completes'}; twin "
                            f"{js['message'] or 'completes'}")
            continue
        if py is None:
            assert js["metrics"] is None, where
            continue
        probe_spec = json.loads(json.dumps(want_spec))
        pose = probe_spec["followers"][0]["pose"]
        probe_spec["followers"][0]["pose"] = [pose[0] + PROBE, pose[1], pose[2]]
        moved, _ = python_metrics(probe_spec)
        for k in KEYS:
            spread = math.inf if moved is None else abs(moved[k] - py[k]) / max(abs(py[k]),
                                                                              1e-300)
            tol = TOL if spread < 0.1 * TOL else 100 * spread
            exact += tol == TOL
            if not math.isclose(js["metrics"][k], py[k], rel_tol=tol, abs_tol=1e-12):
                problems.append(f"{where}: {k} {js['metrics'][k]!r} vs Python {py[k]!r} "
                                f"(tolerance {tol:.2g})")
    assert exact >= 0.6 * 3 * len(cases), f"only {exact} values compared at 1e-9"
    assert not problems, "\n".join(problems[:15])


def test_every_realism_control_end_is_valid():
    for v in realism_settings():
        scenario_from_dict(lt.realism_dict(**v))
