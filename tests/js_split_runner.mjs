// A run split across parts (book/_static/live/split.mjs) against the whole run, under Node:
// node tests/js_split_runner.mjs cases.json out.json. Each case {id, spec, parts, signals}
// answers {id, plan, whole, merged, differences}: the plan (null: kept whole), both
// replies' outcome and the first differences found (bit for bit, Object.is on every
// sample, signal and metric) between the merged reply and the whole run's.
import fs from "node:fs";
import { simulate } from "../book/_static/live/engine/index.mjs";
import { numpyNoise } from "../book/_static/live/nprandom.mjs";
import { splitPlan, runMessage, mergeReplies } from "../book/_static/live/split.mjs";

const noise = await numpyNoise();

function differences(a, b, path, out) {
  if (out.length >= 5) return out;
  if (ArrayBuffer.isView(a) || ArrayBuffer.isView(b)) {
    if (!ArrayBuffer.isView(a) || !ArrayBuffer.isView(b) || a.length !== b.length) {
      out.push(`${path}: lengths ${a?.length} and ${b?.length}`);
      return out;
    }
    for (let i = 0; i < a.length; i++) {
      if (!Object.is(a[i], b[i])) { out.push(`${path}[${i}]: ${a[i]} and ${b[i]}`); break; }
    }
    return out;
  }
  if (a && b && typeof a === "object" && typeof b === "object") {
    const ka = Object.keys(a), kb = Object.keys(b);
    if (ka.join(",") !== kb.join(",")) {
      out.push(`${path}: keys ${ka.join(",")} and ${kb.join(",")}`);
      return out;
    }
    for (const k of ka) differences(a[k], b[k], `${path}.${k}`, out);
    return out;
  }
  if (!Object.is(a, b)) out.push(`${path}: ${JSON.stringify(a)} and ${JSON.stringify(b)}`);
  return out;
}

const outcome = (m) => (m.ok ? "ok" : m.error.kind);
const cases = JSON.parse(fs.readFileSync(process.argv[2], "utf8"));
const out = cases.map(({ id, spec, parts, signals }) => {
  const options = { noise, ...(signals ? { signals } : {}) };
  const plan = splitPlan(spec, parts, signals ?? undefined);
  const whole = runMessage(() => simulate(spec, options)).message;
  if (plan === null) return { id, plan, whole: outcome(whole) };
  const replies = plan.groups.map((robots) => runMessage(() => simulate(spec, { ...options, robots })).message);
  const merged = mergeReplies(plan, replies);
  return { id, plan, whole: outcome(whole), merged: outcome(merged),
           error: whole.ok ? null : whole.error,
           samples: (whole.ok ? whole.result : whole.partial)?.t.length ?? 0,
           differences: differences(merged, whole, "reply", []) };
});
fs.writeFileSync(process.argv[3], JSON.stringify(out));
