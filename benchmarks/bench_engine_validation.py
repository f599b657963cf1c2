"""Speed of the engine's scenario validation and kernel-array assembly under node.

``scenarioFromDict`` then ``formationFromScenario`` of ``book/_static/live/engine`` (what
every live-panel run does before it integrates), on a built-in scenario and on a long chain
of followers listed leader-last (the leader tree's and the topological order's worst case).
Their rules are translated from Python (``checks.gen.mjs``, ``rules.gen.mjs``), whose
helpers (``py.mjs``) are more general than hand-written JavaScript: this prints what that
costs. ``--engine DIR`` times another copy of the engine folder (an older commit's, from
``git archive``) the same way, for a before/after figure.

Usage::

    python benchmarks/bench_engine_validation.py [--runs 50] [--chain 2000] [--engine DIR]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ENGINE = ROOT / "book" / "_static" / "live" / "engine"

NODE_SCRIPT = r"""
import fs from "node:fs";
const { scenarioFromDict, formationFromScenario } = await import(process.argv[2]);
const specs = JSON.parse(fs.readFileSync(process.argv[3], "utf8"));
const runs = Number(process.argv[4]);
const out = {};
for (const [name, spec] of Object.entries(specs)) {
  const times = [];
  for (let k = 0; k < runs + 5; k++) {   // the first runs include compilation
    const t0 = performance.now();
    formationFromScenario(scenarioFromDict(spec));
    if (k >= 5) times.push(performance.now() - t0);
  }
  out[name] = times;
}
console.log(JSON.stringify(out));
"""


def _chain(n: int) -> dict:
    """A chain leader <- F0 <- F1 ... listed last-first: every follower's leader comes later."""
    import formation_lib as fl
    base = json.loads(fl.load_scenario("analysis-fixed").to_json())
    follower = base["followers"][0]
    followers = [{**follower, "name": f"F{k}", "leader": f"F{k - 1}" if k else "leader"}
                 for k in range(n)]
    return {**base, "name": f"chain-{n}", "followers": followers[::-1]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--chain", type=int, default=2000, help="followers in the long chain")
    parser.add_argument("--engine", type=Path, default=ENGINE, help="engine folder to time")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.chain < 1:
        parser.error("--runs and --chain must be >= 1")
    node = shutil.which("node") or shutil.which("nodejs")
    if node is None:
        print("node is not installed", file=sys.stderr)
        return 1
    sys.path.insert(0, str(ROOT))
    import formation_lib as fl
    specs = {"analysis-fixed": json.loads(fl.load_scenario("analysis-fixed").to_json()),
             f"chain-{args.chain}": _chain(args.chain)}
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "bench.mjs"
        script.write_text(NODE_SCRIPT, encoding="utf-8")
        (Path(tmp) / "specs.json").write_text(json.dumps(specs), encoding="utf-8")
        proc = subprocess.run([node, str(script), (args.engine / "index.mjs").as_uri(),
                               str(Path(tmp) / "specs.json"), str(args.runs)],
                              capture_output=True, text=True)
    if proc.returncode != 0:
        print(proc.stderr, file=sys.stderr)
        return 1
    times = json.loads(proc.stdout)
    which = "this checkout" if args.engine == ENGINE else str(args.engine)
    print(f"engine: {which}, {args.runs} runs each (median and min, ms)")
    for name, t in times.items():
        print(f"  {name:20s} median {statistics.median(t):8.3f}  min {min(t):8.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
