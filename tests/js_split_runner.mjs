// A run split across parts (book/_static/live/split.mjs) against the whole run, under Node:
// node tests/js_split_runner.mjs cases.json out.json. Each case {id, spec, parts, signals}
// answers {id, plan, whole, merged, differences}: the plan (null: kept whole), both
// replies' outcome and the first differences found (bit for bit, Object.is on every
// sample, signal and metric) between the merged reply and the whole run's.
import fs from "node:fs";
import { simulate } from "../book/_static/live/engine/index.mjs";
import { numpyNoise } from "../book/_static/live/nprandom.mjs";
import { splitPlan, runMessage, runInTwo, runWithMetrics, metricsOf, mergeReplies,
         mergeMetrics } from "../book/_static/live/split.mjs";
import { differences } from "./js_compare.mjs";

const noise = await numpyNoise();

const outcome = (m) => (m.ok ? "ok" : m.error.kind);

/**
 * The page's way (live/panel.mjs): each part's signals first (runInTwo), merged, then the
 * metrics, each part's own followers' split in `shares` shares, the first computed where
 * the part ran, the others from the signals sent (metricsOf).
 */
function inTwoSteps(spec, options, groups, names, shares) {
  const replies = groups.map((robots) => runInTwo(
    () => simulate(spec, { ...options, ...(robots ? { robots } : {}), metrics: false }),
    (_name, i) => i % shares === 0));
  const plan = { names, groups: groups.map((g) => g ?? names.map((_n, i) => i)) };
  const merged = mergeReplies(plan, replies.map((r) => r.message));
  if (!merged.ok) return merged;
  const parts = [];
  for (const r of replies) {
    parts.push(r.metrics());
    const followers = Object.keys(r.message.result.robots).slice(1);
    for (let j = 1; j < shares; j++) {
      parts.push(metricsOf(r.message.result, followers.filter((_n, i) => i % shares === j)));
    }
  }
  merged.result.metrics = mergeMetrics(plan, parts);
  return merged;
}
/** The page's way since the metrics are cheap (worker.mjs): each part's metrics with its
 * signals in one message (runWithMetrics), the replies merged (mergeReplies). */
function inOneMessage(spec, options, groups, names) {
  const replies = groups.map((robots) => runWithMetrics(
    () => simulate(spec, { ...options, ...(robots ? { robots } : {}), metrics: false })));
  const plan = { names, groups: groups.map((g) => g ?? names.map((_n, i) => i)) };
  return mergeReplies(plan, replies.map((r) => r.message));
}

const cases = JSON.parse(fs.readFileSync(process.argv[2], "utf8"));
const out = cases.map(({ id, spec, parts, signals }) => {
  const options = { noise, ...(signals ? { signals } : {}) };
  const plan = splitPlan(spec, parts, signals ?? undefined);
  const whole = runMessage(() => simulate(spec, options)).message;
  // the whole run, its metrics shared out to one, two and three workers, against the whole
  // run's metrics that a panel shows (panelMetrics: separation and bearing)
  const names = whole.ok ? Object.keys(whole.result.robots) : null;
  const shown = whole.ok ? { ...whole, result: { ...whole.result, metrics: {} } } : whole;
  for (const [name, m] of Object.entries(whole.ok ? whole.result.metrics : {})) {
    shown.result.metrics[name] = { separation: m.separation, bearing: m.bearing };
  }
  const shared = !names ? [] : [1, 2, 3].map((m) => differences(
    inTwoSteps(spec, options, [null], names, m), shown, `shared/${m}`, []));
  const oneWhole = !names ? []
    : differences(inOneMessage(spec, options, [null], names), shown, "oneWhole", []);
  if (plan === null) return { id, plan, whole: outcome(whole), shared, oneWhole };
  const replies = plan.groups.map((robots) => runMessage(() => simulate(spec, { ...options, robots })).message);
  const merged = mergeReplies(plan, replies);
  const twoSteps = inTwoSteps(spec, options, plan.groups, plan.names, 1);
  return { id, plan, whole: outcome(whole), merged: outcome(merged), shared,
           twoSteps: differences(twoSteps, shown, "twoSteps", []), oneWhole,
           oneMessage: differences(inOneMessage(spec, options, plan.groups, plan.names), shown,
                                   "oneMessage", []),
           error: whole.ok ? null : whole.error,
           samples: (whole.ok ? whole.result : whole.partial)?.t.length ?? 0,
           differences: differences(merged, whole, "reply", []) };
});
fs.writeFileSync(process.argv[3], JSON.stringify(out));
