// Runner for tests/test_live_twins.py: chapter 5's explorer twins (book/_static/live/
// explorers.mjs) under Node.
//
//   node tests/js_twins_runner.mjs CASES.json OUT.json
//
// A case is {id, kind: "realism", bases, values, half_track} or {id, kind: "safety", bases,
// limits, values} or {id, kind: "scale", model, values}; OUT.json gets, per case, {id, spec, message, ...numbers} (safety: each
// follower's commands v and omega, base64 little-endian Float64) or {id, error}.
import fs from "node:fs";
import { realismRun, safetyRun, scaleRun } from "../book/_static/live/explorers.mjs";

const b64 = (a) => Buffer.from(Float64Array.from(a).buffer).toString("base64");
const [, , input, output] = process.argv;
const out = JSON.parse(fs.readFileSync(input, "utf8")).map((c) => {
  try {
    if (c.kind === "scale") {
      const r = scaleRun(c.model, c.values);
      return { id: c.id, spec: r.spec, message: r.message, closest: r.closest, peaks: r.peaks,
               samples: r.result.t.length };
    }
    if (c.kind === "safety") {
      const r = safetyRun(c.bases, c.limits, c.values);
      const commands = Object.fromEntries(r.result.followers.map((n) =>
        [n, { v: b64(r.result.robots[n].v), omega: b64(r.result.robots[n].omega) }]));
      return { id: c.id, spec: r.spec, message: r.message, closest: r.closest, commands,
               samples: r.result.t.length };
    }
    const r = realismRun(c.bases, c.values, c.half_track);
    const m = r.metrics && { ITAE_position: r.metrics.ITAE_position, tv_omega: r.metrics.tv_omega,
                             energy: r.metrics.energy };
    return { id: c.id, spec: r.spec, message: r.message, metrics: m, samples: r.result.t.length };
  } catch (exc) {
    return { id: c.id, error: String(exc && exc.message || exc) };
  }
});
fs.writeFileSync(output, JSON.stringify(out));
