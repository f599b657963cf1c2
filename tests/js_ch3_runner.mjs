// Runner for tests/test_ch3_live.py: chapter 3's controller-page widgets
// (book/_static/live/chapter3.mjs) under Node.
//
//   node tests/js_ch3_runner.mjs CASES.json OUT.json
//
// A case is {id, kind: "pid", kp, ki, kd} or {id, kind: "ism", base, k, lam, epsilon} or
// {id, kind: "bs", base, k1, k2, k3}; OUT.json gets, per case, its numbers and signals
// (base64 little-endian Float64) or {id, error}.
import fs from "node:fs";
import { bsGainsRun, ismLayerRun, pidErrorResponse, pidErrorRoots, pidRootsQuantities } from "../book/_static/live/chapter3.mjs";

const b64 = (a) => Buffer.from(Float64Array.from(a).buffer).toString("base64");
const [, , input, output] = process.argv;
const out = JSON.parse(fs.readFileSync(input, "utf8")).map((c) => {
  try {
    if (c.kind === "pid") {
      const { t, e } = pidErrorResponse(c.kp, c.ki, c.kd);
      return { id: c.id, roots: pidErrorRoots(c.kp, c.ki, c.kd), quantities: pidRootsQuantities(c.kp, c.ki, c.kd),
               t: b64(t), e: b64(e) };
    }
    if (c.kind === "ism") {
      const r = ismLayerRun(c.base, c.k, c.lam, c.epsilon);
      const ints = r.result && r.result.robots[r.spec.followers[0].name].internals;
      return { id: c.id, message: r.message, entry: r.entry, band: r.band,
               S_sigma: ints ? b64(ints.S_sigma) : null, S_phi: ints ? b64(ints.S_phi) : null };
    }
    const r = bsGainsRun(c.base, c.k1, c.k2, c.k3);
    return { id: c.id, message: r.message, V0: r.V0, V_end: r.Vend, max_rise: r.max_rise,
             V: r.V ? b64(r.V) : null };
  } catch (exc) {
    return { id: c.id, error: String(exc && exc.message || exc) };
  }
});
fs.writeFileSync(output, JSON.stringify(out));
