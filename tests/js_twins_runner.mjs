// Runner for tests/test_live_twins.py: chapter 5's explorer twins (book/_static/live/
// explorers.mjs) under Node.
//
//   node tests/js_twins_runner.mjs CASES.json OUT.json
//
// A case is {id, bases, values, half_track}; OUT.json gets, per case, {id, spec, message, metrics}
// (metrics without the signals) or {id, error}.
import fs from "node:fs";
import { realismRun } from "../book/_static/live/explorers.mjs";

const [, , input, output] = process.argv;
const out = JSON.parse(fs.readFileSync(input, "utf8")).map((c) => {
  try {
    const r = realismRun(c.bases, c.values, c.half_track);
    const m = r.metrics && { ITAE_position: r.metrics.ITAE_position, tv_omega: r.metrics.tv_omega,
                             energy: r.metrics.energy };
    return { id: c.id, spec: r.spec, message: r.message, metrics: m, samples: r.result.t.length };
  } catch (exc) {
    return { id: c.id, error: String(exc && exc.message || exc) };
  }
});
fs.writeFileSync(output, JSON.stringify(out));
