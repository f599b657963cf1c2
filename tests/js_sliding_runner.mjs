// Runner for tests/test_sliding_live.py: chapter 3's sliding-mode demos (book/_static/live/
// sliding.mjs) on each case, under Node.
//
//   node tests/js_sliding_runner.mjs CASES.json OUT.json
//
// A case is {id, kind: "scalar", params} (simulateScalarSMC) or {id, kind: "ism", base,
// epsilon, rate} (ismSampledRun); OUT.json gets, per case, its numbers and signals (base64
// little-endian Float64) or {error: message}.
import fs from "node:fs";
import { simulateScalarSMC, ismSampledRun, layerRegime } from "../book/_static/live/sliding.mjs";

const b64 = (a) => Buffer.from(Float64Array.from(a).buffer).toString("base64");
const [, , input, output] = process.argv;
const out = JSON.parse(fs.readFileSync(input, "utf8")).map((c) => {
  try {
    if (c.kind === "scalar") {
      const r = simulateScalarSMC(c.params);
      return { id: c.id, t: b64(r.t), s: b64(r.s), u: b64(r.u), x: b64(r.x),
               reaching_time: r.reaching_time, band: r.band,
               switches_per_second: r.switches_per_second,
               regime: layerRegime(r.k, r.epsilon, r.rate) };
    }
    const r = ismSampledRun(c.base, c.epsilon, c.rate);
    const name = r.spec.followers[0].name;
    return { id: c.id, message: r.message, regime: r.regime,
             omega_reversals_per_second: Number.isNaN(r.omega_reversals_per_second) ? null : r.omega_reversals_per_second,
             S_band: Number.isNaN(r.S_band) ? null : r.S_band,
             omega: r.result ? b64(r.result.robots[name].omega) : null };
  } catch (exc) {
    return { id: c.id, error: String(exc && exc.message || exc) };
  }
});
fs.writeFileSync(output, JSON.stringify(out));
