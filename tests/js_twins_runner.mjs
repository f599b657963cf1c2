// Runner for tests/test_live_twins.py: chapter 5's explorer twins (book/_static/live/
// explorers.mjs) under Node.
//
//   node tests/js_twins_runner.mjs CASES.json OUT.json
//
// A case is {id, kind: "realism", bases, values, half_track} or {id, kind: "safety", bases,
// limits, values} or {id, kind: "scale", model, values} or {id, kind: "tuning-score", model,
// controller, gains, effort, weight} or {id, kind: "tuning-optimise", model, controller,
// effort, weight, seed} or {id, kind: "comparison", model, values}; OUT.json gets, per case, {id, spec, message, ...numbers} (safety: each
// follower's commands v and omega, base64 little-endian Float64) or {id, error}.
import fs from "node:fs";
import { realismRun, safetyRun, scaleRun } from "../book/_static/live/explorers.mjs";
import { ismGuaranteeFailed, optimise, score, tuningSpec } from "../book/_static/live/tuning-compute.mjs";
import { comparisonRun, runSpec, singleFollower, summarise } from "../book/_static/live/comparison-compute.mjs";

const b64 = (a) => Buffer.from(Float64Array.from(a).buffer).toString("base64");
const [, , input, output] = process.argv;
const cases = JSON.parse(fs.readFileSync(input, "utf8"));
const out = [];
for (const c of cases) {
  try {
    if (c.kind === "tuning-score") {
      const r = score(c.model, c.controller, c.gains, c.effort, c.weight);
      out.push({ id: c.id, spec: tuningSpec(c.model, c.controller, c.gains), ...r });
      continue;
    }
    if (c.kind === "comparison-specs") {
      out.push({ id: c.id, specs: Array.from({ length: c.model.n_runs }, (_, b) => runSpec(c.model, c.values, b)) });
      continue;
    }
    if (c.kind === "comparison") {
      const runs = Array.from({ length: c.model.n_runs }, (_, b) => comparisonRun(c.model, c.values, b));
      const names = c.model.base.followers.map((f) => f.name);
      const specs = Array.from({ length: c.model.n_runs }, (_, b) => runSpec(c.model, c.values, b));
      out.push({ id: c.id, runs, summary: summarise(names, runs),
                 specs: specs.map((s) => names.map((n) => singleFollower(s, n))) });
      continue;
    }
    if (c.kind === "tuning-optimise") {
      const r = await optimise(c.model.gains[c.controller], { ...c.model.budget, seed: c.seed },
        (gains) => gains.map((g) => score(c.model, c.controller, g, c.effort, c.weight)));
      const failed = c.controller === "ISM" ? ismGuaranteeFailed(c.model.guarantee, r.best.gains) : null;
      out.push({ id: c.id, best: r.best, nfev: r.nfev, history: r.history, failed });
      continue;
    }
    if (c.kind === "scale") {
      const r = scaleRun(c.model, c.values);
      out.push({ id: c.id, spec: r.spec, message: r.message, closest: r.closest, peaks: r.peaks,
                 samples: r.result.t.length });
      continue;
    }
    if (c.kind === "safety") {
      const r = safetyRun(c.bases, c.limits, c.values);
      const commands = Object.fromEntries(r.result.followers.map((n) =>
        [n, { v: b64(r.result.robots[n].v), omega: b64(r.result.robots[n].omega) }]));
      out.push({ id: c.id, spec: r.spec, message: r.message, closest: r.closest, commands,
                 samples: r.result.t.length });
      continue;
    }
    const r = realismRun(c.bases, c.values, c.half_track, c.noise ?? null);
    const m = r.metrics && { ITAE_position: r.metrics.ITAE_position, tv_omega: r.metrics.tv_omega,
                             energy: r.metrics.energy };
    out.push({ id: c.id, spec: r.spec, message: r.message, metrics: m, samples: r.result.t.length });
  } catch (exc) {
    out.push({ id: c.id, error: String(exc && exc.message || exc) });
  }
}
fs.writeFileSync(output, JSON.stringify(out));
