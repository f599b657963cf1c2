"""Speed of the book's in-browser engine under node, beside the numba kernel.

One section 4.5.1 run (scenario ``analysis-fixed``: leader and 3 followers,
10 s at dt = 1 ms, 10 001 samples) through ``simulate`` of
``book/_static/live/engine/index.mjs``: validation, the translated kernel,
recording and the metrics, as a live panel calls it. The target of issue 10 is
<= 10 ms in Chromium on a reader's machine; node runs the same V8. The numba
kernel's time for the same run (``formation_lib.simulate`` plus
``follower_metrics``) is printed beside it, measured on the same machine, since
absolute times vary 3-4x between machines.

Usage::

    python benchmarks/bench_js_engine.py [--runs 30] [--scenario analysis-fixed]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ENGINE = ROOT / "book" / "_static" / "live" / "engine" / "index.mjs"

NODE_SCRIPT = r"""
import fs from "node:fs";
import { simulate } from "%(engine)s";
const spec = JSON.parse(fs.readFileSync(process.argv[2], "utf8"));
const runs = Number(process.argv[3]);
const times = [];
for (let k = 0; k < runs + 5; k++) {   // the first runs include compilation
  const t0 = performance.now();
  simulate(spec);
  const t1 = performance.now();
  if (k >= 5) times.push(t1 - t0);
}
console.log(JSON.stringify(times));
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--scenario", default="analysis-fixed")
    args = parser.parse_args(argv)
    node = shutil.which("node") or shutil.which("nodejs")
    if node is None:
        print("node is not installed", file=sys.stderr)
        return 1
    import formation_lib as fl
    from formation_lib.metrics import follower_metrics

    sc = fl.load_scenario(args.scenario)
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "spec.json"
        spec.write_text(sc.to_json(), encoding="utf-8")
        script = Path(tmp) / "bench.mjs"
        script.write_text(NODE_SCRIPT % {"engine": ENGINE.as_uri()}, encoding="utf-8")
        proc = subprocess.run([node, str(script), str(spec), str(args.runs)],
                              capture_output=True, text=True, check=True)
    js = json.loads(proc.stdout)
    fl.simulate(sc)  # compile / load the numba cache
    py = []
    for _ in range(max(5, args.runs // 3)):
        t0 = time.perf_counter()
        follower_metrics(fl.simulate(sc))
        py.append((time.perf_counter() - t0) * 1e3)
    n = len(sc.followers) + 1
    version = subprocess.run([node, "--version"], capture_output=True, text=True).stdout.strip()
    print(f"scenario {sc.name}: {n} robots, {sc.n_steps} steps of {sc.dt:g} s")
    print(f"  JS engine (node {version}): median {statistics.median(js):.1f} ms, "
          f"min {min(js):.1f} ms over {len(js)} runs")
    print(f"  numba kernel + metrics: median {statistics.median(py):.1f} ms, min {min(py):.1f} ms "
          f"over {len(py)} runs")
    print(f"  ratio JS / numba (medians): {statistics.median(js) / statistics.median(py):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
