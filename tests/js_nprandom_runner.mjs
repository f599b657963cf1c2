// Runner for tests/test_numpy_stream.py: numpy's normal stream in the browser
// (book/_static/live/nprandom.mjs) under Node.
//
//   node tests/js_nprandom_runner.mjs CASES.json OUT.json
//
// CASES.json is {tables, starts: [{state, inc}, ...], n}; OUT.json gets, per start, the n
// draws as base64 little-endian Float64.
import fs from "node:fs";
import { PCG64, standardNormal } from "../book/_static/live/nprandom.mjs";

const [, , input, output] = process.argv;
const c = JSON.parse(fs.readFileSync(input, "utf8"));
const out = c.starts.map((s) =>
  Buffer.from(standardNormal(new PCG64(s), c.tables, c.n).buffer).toString("base64"));
fs.writeFileSync(output, JSON.stringify(out));
