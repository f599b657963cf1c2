"""What the live panels draw and copy less of, and why it shows the same (under Node).

* ``decimationIndices`` (book/_static/live/common.mjs) keeps, for the time charts, each pixel
  column's first, last, lowest and highest sample of every curve. Checked against an
  independent numpy computation of the columns on seeded random walks, sines with spikes,
  steps and constant stretches: every column's min and max of every curve, its first and
  last sample and the curves' global extremes are kept; the kept points are samples
  (indices, increasing); a series short enough to draw whole is kept whole.
* ``simulate(spec, {signals})`` (the worker copies out only the signals the panel uses)
  returns those signals and the metrics bit for bit as the full result does, in the same
  process; the signals left out are null.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tiers import skip_module_unless

ROOT = Path(__file__).resolve().parent.parent
LIVE = ROOT / "book" / "_static" / "live"
NODE = shutil.which("node") or shutil.which("nodejs")

skip_module_unless(NODE, "node is not installed (Debian: apt-get install nodejs)")

DECIMATE_JS = """
import fs from "fs";
const { decimationIndices } = await import(process.argv[2]);
const cases = JSON.parse(fs.readFileSync(process.argv[3], "utf8"));
const out = cases.map(({ t, series, columns }) => {
  try {
    return Array.from(decimationIndices(Float64Array.from(t),
                                        series.map((s) => Float64Array.from(s)), columns));
  } catch (err) {
    return { error: `${err.name}: ${err.message}` };
  }
});
fs.writeFileSync(process.argv[4], JSON.stringify(out));
"""

SIGNALS_JS = """
import fs from "fs";
const { simulate } = await import(process.argv[2] + "/engine/index.mjs");
const { SIGNALS } = await import(process.argv[2] + "/common.mjs");
const spec = JSON.parse(fs.readFileSync(process.argv[3], "utf8"));
const full = simulate(spec);
const some = simulate(spec, { signals: SIGNALS });
const out = { signals: SIGNALS, robots: {} };
for (const name of full.names) {
  const a = full.robots[name], b = some.robots[name];
  out.robots[name] = {};
  for (const k of ["x", "y", "theta", "v", "omega", "sigma", "phi", "e_sigma", "e_phi",
                   "min_distance", "filter_active"]) {
    const fa = a[k], fb = b[k];
    out.robots[name][k] = fb == null ? "null"          // null, or not a signal of the leader
      : fa == null ? "null-in-full"
      : fa.length === fb.length && fa.every((v, i) => Object.is(v, fb[i])) ? "equal" : "differ";
  }
}
out.metrics_equal = JSON.stringify(full.metrics) === JSON.stringify(some.metrics);
out.has_metrics = Object.keys(some.metrics).length;
fs.writeFileSync(process.argv[4], JSON.stringify(out));
"""


def _node(script: str, tmp_path: Path, *args: str) -> object:
    js = tmp_path / "run.mjs"
    js.write_text(script, encoding="utf-8")
    out = tmp_path / "out.json"
    proc = subprocess.run([NODE, str(js), *args, str(out)], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-4000:]
    return json.loads(out.read_text(encoding="utf-8"))


def _series(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    t = np.arange(n) * 1e-3
    walk = np.cumsum(rng.normal(size=n))
    spikes = np.sin(7.0 * t) + np.where(rng.random(n) < 0.002, 5.0 * rng.normal(size=n), 0.0)
    steps = np.repeat(rng.normal(size=n // 50 + 1), 50)[:n]
    flat = np.zeros(n)
    return [walk, spikes, steps, flat]


def _columns(t: np.ndarray, columns: int) -> np.ndarray:
    """The pixel column of every sample: [t0, t_last] cut into equal columns."""
    return np.minimum(columns - 1, np.floor((t - t[0]) * (columns / (t[-1] - t[0])))).astype(int)


def test_decimation_keeps_every_columns_extremes_and_ends(tmp_path):
    rng = np.random.default_rng(20261224)
    cases = []
    for n, columns in [(10001, 280), (20001, 560), (10001, 1), (10001, 7), (3001, 2000),
                       (1000, 250), (5003, 331)]:
        t = np.arange(n) * 1e-3
        cases.append({"t": t.tolist(), "series": [s.tolist() for s in _series(rng, n)],
                      "columns": columns})
    src = tmp_path / "cases.json"
    src.write_text(json.dumps(cases), encoding="utf-8")
    got = _node(DECIMATE_JS, tmp_path, str(LIVE / "common.mjs"), str(src))
    for case, idx in zip(cases, got):
        t, columns = np.array(case["t"]), case["columns"]
        n = len(t)
        idx = np.array(idx)
        where = f"n={n}, columns={columns}"
        if n <= 4 * columns:
            assert np.array_equal(idx, np.arange(n)), f"{where}: a short series is kept whole"
            continue
        assert np.all(np.diff(idx) > 0) and idx[0] == 0 and idx[-1] == n - 1, where
        assert len(idx) < n, f"{where}: nothing was left out"
        col = _columns(t, columns)
        kept = np.zeros(n, bool)
        kept[idx] = True
        for c in np.unique(col):
            members = np.flatnonzero(col == c)
            assert kept[members[0]] and kept[members[-1]], f"{where}: column {c}'s ends"
            for k, y in enumerate(case["series"]):
                y = np.asarray(y)
                ys, yk = y[members], y[members[kept[members]]]
                assert yk.min() == ys.min() and yk.max() == ys.max(), \
                    f"{where}: curve {k}, column {c}: kept [{yk.min()}, {yk.max()}], " \
                    f"samples [{ys.min()}, {ys.max()}]"
        # at most the two ends and two extremes of each curve per column
        assert len(idx) <= len(np.unique(col)) * (2 + 2 * len(case["series"])), where


@pytest.mark.parametrize("columns", [0, -3, 2.5])
def test_decimation_refuses_a_bad_column_count(tmp_path, columns):
    cases = [{"t": [0.0, 1.0, 2.0], "series": [[0.0, 1.0, 0.0]], "columns": columns}]
    src = tmp_path / "cases.json"
    src.write_text(json.dumps(cases), encoding="utf-8")
    (got,) = _node(DECIMATE_JS, tmp_path, str(LIVE / "common.mjs"), str(src))
    assert "RangeError" in got["error"] and "columns must be an integer >= 1" in got["error"]


def test_selected_signals_equal_the_full_result(tmp_path):
    sys.path.insert(0, str(ROOT / "book" / "_ext"))
    import live_panels

    import formation_lib as fl

    spec = live_panels.scenario_json(fl.load_scenario("analysis-fixed"))
    src = tmp_path / "spec.json"
    src.write_text(json.dumps(spec), encoding="utf-8")
    got = _node(SIGNALS_JS, tmp_path, str(LIVE), str(src))
    assert got["metrics_equal"] and got["has_metrics"] == len(spec["followers"])
    wanted = set(got["signals"])
    for name, sig in got["robots"].items():
        for k, verdict in sig.items():
            if name == "leader" and k in {"sigma", "phi", "e_sigma", "e_phi", "min_distance",
                                          "filter_active"}:
                assert verdict in {"null", "null-in-full"}, f"{name}.{k}: {verdict}"
            elif k in wanted:
                assert verdict == "equal", f"{name}.{k}: {verdict}"
            else:
                assert verdict == "null", f"{name}.{k} was not asked for: {verdict}"
