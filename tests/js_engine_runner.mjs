// Batch runner for tests/test_js_engine.py: one node process simulates every case.
//
//   node tests/js_engine_runner.mjs CASES.json OUT.jsonl
//
// CASES.json is a list of {id, spec}; the strings "__nan__", "__inf__" and "__-inf__"
// stand for the non-finite numbers JSON cannot hold. OUT.jsonl gets one line per case:
// {id, ok: true, t, robots: {NAME: {signal: base64 Float64 little-endian}}, metrics} or
// {id, ok: false, kind, time, robot, reason, message}.

import fs from "node:fs";
import { simulate } from "../book/_static/live/engine/index.mjs";

const SPECIAL = { __nan__: NaN, __inf__: Infinity, "__-inf__": -Infinity };

function b64(arr) {
  const f = Float64Array.from(arr);
  return Buffer.from(f.buffer, f.byteOffset, f.byteLength).toString("base64");
}

function encodeRobot(r) {
  const out = {};
  for (const [k, v] of Object.entries(r)) {
    if (v instanceof Float64Array) out[k] = b64(v);
    else if (v && typeof v === "object") {
      out[k] = Object.fromEntries(Object.entries(v).map(([a, b]) => [a, b64(b)]));
    } else out[k] = v;
  }
  return out;
}

const [, , input, output] = process.argv;
const cases = JSON.parse(fs.readFileSync(input, "utf8"),
                         (k, v) => (typeof v === "string" && v in SPECIAL ? SPECIAL[v] : v));
const fd = fs.openSync(output, "w");
for (const { id, spec, options } of cases) {
  let line;
  try {
    // no wall-clock budget here: a loaded test machine must not cut a run off
    const r = simulate(spec, { timeBudgetMs: Infinity, ...(options || {}) });
    const robots = Object.fromEntries(Object.entries(r.robots).map(([n, x]) => [n, encodeRobot(x)]));
    line = { id, ok: true, names: r.names, t: b64(r.t), robots, metrics: r.metrics };
  } catch (exc) {
    if (exc && exc.kind) {
      line = { id, ok: false, kind: exc.kind, time: exc.time, robot: exc.robot,
               reason: exc.reason, message: exc.message };
    } else {
      line = { id, ok: false, kind: "crash", message: String(exc && exc.stack || exc) };
    }
  }
  fs.writeSync(fd, JSON.stringify(line) + "\n");
}
fs.closeSync(fd);
