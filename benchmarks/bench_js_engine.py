"""Speed of the book's in-browser engine under node, beside the numba kernel.

One section 4.5.1 run (scenario ``analysis-fixed``: leader and 3 followers,
10 s at dt = 1 ms, 10 001 samples) through ``simulate`` of
``book/_static/live/engine/index.mjs``: validation, the translated kernel,
recording and the metrics, as a live panel calls it; the kernel stage alone (the
engine's ``timings.kernel``) is printed beside the whole, and the calls of ``Math.cos``,
``sin``, ``atan2`` and ``sqrt`` (the engine's ``hypot``) per step in one more run. The
target of issue 10 is <= 10 ms in Chromium on a reader's machine; node runs the same
V8. The numba kernel's time for the same run (``formation_lib.simulate`` plus
``follower_metrics``) is printed beside it, measured on the same machine, since
absolute times vary 3-4x between machines; wall-clock and CPU times are both
printed (on a shared machine the wall clock includes waiting for a core).

With ``--chromium`` the same runs also go through headless Chromium (the Debian
package, driven by Playwright; the engine is served from 127.0.0.1).

Usage::

    python benchmarks/bench_js_engine.py [--runs 30] [--scenario analysis-fixed] [--chromium]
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
const cpu = [];
const kernel = [];
for (let k = 0; k < runs + 5; k++) {   // the first runs include compilation
  const stages = {};
  const c0 = process.cpuUsage();
  const t0 = performance.now();
  simulate(spec, { timeBudgetMs: Infinity, timings: stages });
  const t1 = performance.now();
  const c1 = process.cpuUsage(c0);
  if (k >= 5) {
    times.push(t1 - t0);
    cpu.push((c1.user + c1.system) / 1000);
    kernel.push(stages.kernel);
  }
}
// Calls of the engine's transcendental functions in one more run (counted by wrapping
// Math's, after the timed runs: the wrappers would slow them).
const calls = {};
for (const name of ["cos", "sin", "atan2", "sqrt", "hypot", "exp", "pow"]) {
  const f = Math[name];
  calls[name] = 0;
  Math[name] = (...a) => { calls[name] += 1; return f(...a); };
}
simulate(spec, { timeBudgetMs: Infinity });
console.log(JSON.stringify({ times, cpu, kernel, calls }));
"""


PAGE = """<!doctype html><meta charset="utf-8"><title>engine benchmark</title>
<script type="module">
import { simulate } from "./index.mjs";
const spec = await (await fetch("./bench-spec.json")).json();
const times = [];
for (let k = 0; k < %(runs)d + 5; k++) {
  const t0 = performance.now();
  simulate(spec, { timeBudgetMs: Infinity });
  const t1 = performance.now();
  if (k >= 5) times.push(t1 - t0);
}
window.benchTimes = times;
</script>"""


def chromium_times(spec_json: str, runs: int) -> list[float] | None:
    """Times (ms) of ``runs`` simulations in headless Chromium, or None without Chromium."""
    import functools
    import http.server
    import threading

    chromium = shutil.which("chromium") or "/usr/bin/chromium"
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return None
    if not Path(chromium).is_file():
        return None
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        for f in ENGINE.parent.glob("*.mjs"):
            shutil.copy(f, root / f.name)
        (root / "bench-spec.json").write_text(spec_json, encoding="utf-8")
        (root / "bench.html").write_text(PAGE % {"runs": runs}, encoding="utf-8")

        class Quiet(http.server.SimpleHTTPRequestHandler):
            def log_message(self, *args):
                pass

        handler = functools.partial(Quiet, directory=str(root))
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        try:
            with sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=chromium, headless=True,
                                             args=["--no-sandbox"])
                page = browser.new_page()
                page.goto(f"http://127.0.0.1:{server.server_address[1]}/bench.html")
                page.wait_for_function("window.benchTimes !== undefined", timeout=600_000)
                times = page.evaluate("window.benchTimes")
                browser.close()
        finally:
            server.shutdown()
    return times


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--scenario", default="analysis-fixed")
    parser.add_argument("--chromium", action="store_true",
                        help="also time the engine in headless Chromium")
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
    out = json.loads(proc.stdout)
    js, js_cpu, js_kernel = out["times"], out["cpu"], out["kernel"]
    fl.simulate(sc)  # compile / load the numba cache
    py, py_cpu = [], []
    for _ in range(max(5, args.runs // 3)):
        c0 = time.process_time()
        t0 = time.perf_counter()
        follower_metrics(fl.simulate(sc))
        py.append((time.perf_counter() - t0) * 1e3)
        py_cpu.append((time.process_time() - c0) * 1e3)
    n = len(sc.followers) + 1
    version = subprocess.run([node, "--version"], capture_output=True, text=True).stdout.strip()
    print(f"scenario {sc.name}: {n} robots, {sc.n_steps} steps of {sc.dt:g} s")
    med = statistics.median
    print(f"  JS engine (node {version}): wall median {med(js):.1f} ms (min {min(js):.1f}), "
          f"CPU median {med(js_cpu):.1f} ms (min {min(js_cpu):.1f}) over {len(js)} runs")
    print(f"    of which the translated kernel (_run_one): wall median {med(js_kernel):.1f} ms "
          f"(min {min(js_kernel):.1f})")
    per_step = ", ".join(f"{name} {count / sc.n_steps:.1f}"
                         for name, count in out["calls"].items() if count)
    print(f"    Math calls per step (one whole run: validation, kernel, metrics): {per_step}")
    print(f"  numba kernel + metrics:  wall median {med(py):.1f} ms (min {min(py):.1f}), "
          f"CPU median {med(py_cpu):.1f} ms (min {min(py_cpu):.1f}) over {len(py)} runs")
    if args.chromium:
        times = chromium_times(sc.to_json(), args.runs)
        if times is None:
            print("  Chromium: not available (Debian package chromium and playwright needed)")
        else:
            print(f"  JS engine (headless Chromium): wall median {med(times):.1f} ms "
                  f"(min {min(times):.1f}) over {len(times)} runs")
    print(f"  ratio JS / numba: wall {med(js) / med(py):.2f}, CPU {med(js_cpu) / med(py_cpu):.2f}"
          f" (medians; CPU time is the steadier measure on a loaded machine)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
