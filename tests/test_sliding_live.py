"""Chapter 3's two sliding-mode panels in the browser agree with Python (issue 22, item 1).

``book/_static/live/sliding.mjs`` is a port of ``formation_lib.studies.sliding_demos``: the
scalar sampled sliding-mode law (sign against saturation) and the formation's ISM follower
with a boundary layer and a sampling rate (the engine, generated from Python). Under Node,
on every slider end and a spread of settings between:

* scalar demo: every signal within ``1e-9 * max(1, |python|)`` sample by sample (the
  port does Python's operations in Python's order; only sin and cos differ, V8's against
  glibc's and numpy's, by an ulp or so), the band and the reaching time likewise, the
  switch count per second and the predicted regime equal. Where Python's own run moves by
  more than 1e-9 when the start moves by 1e-15 (an unstable layer, ``q = K Ts / epsilon >
  2``, multiplies every rounding difference by ``|1 - q|`` per sample), no trajectory can
  agree between two correct programs: there the regime is compared, and the band within
  5 % (or ten times Python's own spread); at most a fifth of the settings may be such;
* sampled ISM: the regime equal, a run that stops stopping in both; omega sample by
  sample within 1e-9, ``max |S|`` after 2 s within 1e-9 relative and omega's reversals
  per second equal. A chattering loop (the sign function, or a layer too thin for the
  rate) is chaotic, as above: there omega is compared over the first half of the samples
  before Python's own run, started 1e-15 m off, leaves 1e-9 (the rounding differences of
  sin and cos grow at the same exponential rate as the probe's, from a similar size).

Every slider end is a value Python accepts (no end is refused).
"""

from __future__ import annotations

import base64
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from noderun import run_cases_by_id

from formation_lib.studies import _sliding_internal as sd

ROOT = Path(__file__).resolve().parent.parent
RUNNER = ROOT / "tests" / "js_sliding_runner.mjs"
TOL = 1e-9
#: How far the sensitivity probe moves the start (m): a few units in the last place of 1.
PROBE = 1e-15


def _node(cases: list[dict], tmp_path: Path) -> dict[str, dict]:
    return run_cases_by_id(RUNNER, cases, tmp_path, timeout=600)


def _arr(b64: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype="<f8")


def _close(got: np.ndarray, want: np.ndarray, tol: float) -> float:
    """Largest error in units of ``tol * max(1, |want|)`` (<= 1 passes)."""
    assert got.shape == want.shape
    return float(np.max(np.abs(got - want) / (tol * np.maximum(1.0, np.abs(want)))))


def _scalar_settings() -> list[dict]:
    controls = {c.key: c for c in sd.scalar_smc_controls()}
    ends = {k: (c.min, c.value, c.max) for k, c in controls.items()}
    out = []
    # each slider at both ends with the others at their values, plus a grid between
    for key, (lo, _v, hi) in ends.items():
        for x in (lo, hi):
            out.append({k: (x if k == key else c.value) for k, c in controls.items()})
    for eps, lr, k, d in itertools.product((0.0, 0.005, 0.05, 0.2), (1.3, 2.0, 3.0),
                                           (0.5, 2.0), (0.0, 0.5, 1.5)):
        out.append({"epsilon": eps, "log10_rate": lr, "k": k, "disturbance": d})
    return out


def test_scalar_smc_agrees_with_python(tmp_path):
    settings = _scalar_settings()
    cases = []
    for i, v in enumerate(settings):
        params = {"k": v["k"], "epsilon": v["epsilon"], "rate": 10.0 ** v["log10_rate"],
                  "disturbance": v["disturbance"]}
        cases.append({"id": str(i), "kind": "scalar", "params": params})
    got = _node(cases, tmp_path)
    problems, chaotic = [], 0
    for c in cases:
        js = got[c["id"]]
        assert "error" not in js, f"{c['params']}: the port refuses a slider setting: {js}"
        py = sd.simulate_scalar_smc(**c["params"])
        where = json.dumps(c["params"])
        if js["regime"] != sd.layer_regime(py.k, py.epsilon, py.rate):
            problems.append(f"{where}: regime {js['regime']}")
        probe = sd.simulate_scalar_smc(**c["params"], x0=(1.0 + PROBE, 0.0))
        if _close(probe.s, py.s, TOL) > 1:
            # Python itself moves by more than TOL when the start moves by a few ulps: an
            # unstable layer (q > 2) amplifies every rounding difference by |1 - q| per
            # sample. Compare what is not a trajectory: the band, at the probe's spread.
            chaotic += 1
            spread = abs(probe.band - py.band) / py.band
            if not math.isclose(js["band"], py.band, rel_tol=max(0.05, 10 * spread)):
                problems.append(f"{where} (chaotic): band {js['band']} vs {py.band}")
            continue
        for name in ("t", "x", "s", "u"):
            err = _close(_arr(js[name]), getattr(py, name), TOL)
            if err > 1:
                problems.append(f"{where}: {name} off by {err:.3g} x tolerance")
        if not math.isclose(js["band"], py.band, rel_tol=TOL, abs_tol=TOL):
            problems.append(f"{where}: band {js['band']} vs {py.band}")
        if (js["reaching_time"] is None) != (py.reaching_time is None) or (
                py.reaching_time is not None
                and abs(js["reaching_time"] - py.reaching_time) > TOL):
            problems.append(f"{where}: reaching time {js['reaching_time']} vs {py.reaching_time}")
        if js["switches_per_second"] != pytest.approx(py.switches_per_second, rel=1e-12):
            problems.append(f"{where}: switches/s {js['switches_per_second']} vs "
                            f"{py.switches_per_second}")
    assert len(cases) > 50
    assert chaotic <= 0.2 * len(cases), f"{chaotic} of {len(cases)} runs are chaotic"
    assert not problems, "\n".join(problems[:20])


def _probe_ism(epsilon: float, rate):
    """omega of the sampled-ISM run with the follower started PROBE m off (or None)."""
    import formation_lib as fl
    from formation_lib.errors import SimulationDiverged
    from formation_lib.scenario import scenario_from_dict

    data = sd.ism_sampled_spec(epsilon=epsilon, rate=rate)
    pose = data["followers"][0]["pose"]
    data["followers"][0]["pose"] = [pose[0] + PROBE, pose[1], pose[2]]
    try:
        return fl.simulate(scenario_from_dict(data))["ISM"].input[:, 1]
    except SimulationDiverged:
        return None


def _reliable_prefix(probe: np.ndarray, want: np.ndarray) -> int:
    """Samples before Python's own run, started PROBE off, leaves the tolerance."""
    off = np.nonzero(np.abs(probe - want) > TOL * np.maximum(1.0, np.abs(want)))[0]
    return len(want) if len(off) == 0 else int(off[0])


def test_ism_sampled_agrees_with_python(tmp_path):
    """Every rate at both ends of the epsilon slider and between. Where Python's own run
    moves beyond 1e-9 when the follower starts 1e-15 m off (a chattering loop), omega is
    compared over the first half of the samples before that and the regime and outcome
    in full; elsewhere every
    sample, the band and the reversal count."""
    base = sd.ism_sampled_spec()
    eps_ctrl = sd.ism_sampled_controls()[0]
    cases = []
    for eps in (eps_ctrl.min, 0.002, 0.01, 0.05, eps_ctrl.max):
        for rate in sd.ISM_RATES:
            cases.append({"id": f"{eps}/{rate}", "kind": "ism", "base": base, "epsilon": eps,
                          "rate": rate})
    got = _node(cases, tmp_path)
    problems, compared, chaotic = [], 0, 0
    for c in cases:
        js = got[c["id"]]
        assert "error" not in js, f"{c['id']}: {js['error']}"
        py = sd.ism_sampled_run(epsilon=c["epsilon"], rate=c["rate"])
        where = c["id"]
        if js["regime"] != py.regime:
            problems.append(f"{where}: regime {js['regime']} vs {py.regime}")
        if (py.result is None) != (js["omega"] is None):
            problems.append(f"{where}: Python {py.message or 'completes'}; the page "
                            f"{js['message'] or 'completes'}")
            continue
        if py.result is None:
            continue
        want = py.result["ISM"].input[:, 1]
        probe = _probe_ism(c["epsilon"], c["rate"])
        n = _reliable_prefix(probe, want) if probe is not None else 0
        omega = _arr(js["omega"])
        if n < len(want):
            chaotic += 1
            if n and _close(omega[:n // 2], want[:n // 2], TOL) > 1:
                problems.append(f"{where}: omega differs within its first {n // 2} samples, "
                                "where Python's own run is reproducible")
            continue
        compared += 1
        if not math.isclose(js["S_band"], py.S_band, rel_tol=TOL, abs_tol=1e-12):
            problems.append(f"{where}: max |S| {js['S_band']} vs {py.S_band}")
        if js["omega_reversals_per_second"] != py.omega_reversals_per_second:
            problems.append(f"{where}: omega reversals/s {js['omega_reversals_per_second']} "
                            f"vs {py.omega_reversals_per_second}")
        err = _close(omega, want, TOL)
        if err > 1:
            problems.append(f"{where}: omega off by {err:.3g} x tolerance")
    assert compared >= 10, f"only {compared} runs compared sample by sample ({chaotic} chaotic)"
    assert not problems, "\n".join(problems)


def test_every_slider_end_is_accepted():
    for c in sd.scalar_smc_controls():
        for x in (c.min, c.max):
            v = {k.key: k.value for k in sd.scalar_smc_controls()} | {c.key: x}
            sd.simulate_scalar_smc(k=v["k"], epsilon=v["epsilon"],
                                   rate=10.0 ** v["log10_rate"], disturbance=v["disturbance"])
    eps = sd.ism_sampled_controls()[0]
    for x in (eps.min, eps.max):
        sd.ism_sampled_spec(epsilon=x)
