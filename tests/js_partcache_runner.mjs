// A sequence of scenarios through a panel's part cache (book/_static/live/split.mjs'
// PartCache) against whole runs, under Node: node tests/js_partcache_runner.mjs cases.json
// out.json. Each case {id, specs, parts, blind} runs its specs one after the other through
// one cache, the page's way (live/panel.mjs: the changed subtrees' parts run, each replying
// its metrics with its signals, merged with the cached subtrees; a completed run is stored, a
// refusal clears the cache), and answers, per spec, {split, ran, cached, parts, outcome,
// differences}: whether the cache planned the run, the followers it ran, the subtrees it
// took from the cache, the parts it ran, and the first differences (Object.is on every
// sample, signal and metric) between its reply and the whole run's. `blind` names an input the cache's key
// leaves out ("leader", "dt", "noise", "order": the robots' order and indices), to see the
// comparison fail where the key matters.
import fs from "node:fs";
import { simulate } from "../book/_static/live/engine/index.mjs";
import { numpyNoise } from "../book/_static/live/nprandom.mjs";
import { SIGNALS } from "../book/_static/live/common.mjs";
import { PartCache, runWithMetrics, runMessage, subtreeKey } from "../book/_static/live/split.mjs";
import { differences } from "./js_compare.mjs";

const noise = await numpyNoise();

/** Keys that leave one input out: a cache that ignores it. */
const BLIND = {
  leader: (spec, names, tree) => subtreeKey({ ...spec, leader: null }, names, tree),
  dt: (spec, names, tree) => subtreeKey({ ...spec, dt: null }, names, tree),
  noise: (spec, names, tree) => subtreeKey({ ...spec, noise: null }, names, tree),
  order: (spec, names, tree) => {
    const { followers, ...rest } = spec;
    return JSON.stringify([rest, tree.map((i) => followers.find((f) => f.name === names[i]) ?? null)]);
  },
};

/** The whole run as a panel shows it: its signals, and the metrics of the table. */
function wholeRun(spec) {
  const whole = runMessage(() => simulate(spec, { noise, signals: SIGNALS })).message;
  if (!whole.ok) return whole;
  const metrics = {};
  for (const [name, m] of Object.entries(whole.result.metrics)) {
    metrics[name] = { separation: m.separation, bearing: m.bearing };
  }
  return { ok: true, result: { ...whole.result, metrics } };
}

/** One spec through the cache, as the page's runner does it. */
function cachedRun(cache, spec, parts) {
  const plan = cache.plan(spec, parts, SIGNALS);
  if (plan === null) {
    cache.clear();
    return { split: false, ran: null, cached: 0, parts: 1, reply: wholeRun(spec) };
  }
  const replies = plan.groups.map((robots) => runWithMetrics(
    () => simulate(spec, { noise, signals: SIGNALS, robots, metrics: false })));
  const reply = cache.merge(plan, replies.map((r) => r.message));
  if (reply.ok && reply.result.metrics === null) throw new Error("merged without metrics");
  if (reply.ok) cache.store(plan, reply.result, reply.result.metrics);
  else if (reply.error.kind !== "diverged") cache.clear();
  const ran = plan.groups.flatMap((g) => g.slice(1)).sort((a, b) => a - b)
    .map((i) => plan.names[i]);
  return { split: true, ran, cached: plan.cached.length, parts: plan.groups.length, reply };
}

const cases = JSON.parse(fs.readFileSync(process.argv[2], "utf8"));
const out = cases.map(({ id, specs, parts, blind }) => {
  const cache = new PartCache(blind ? BLIND[blind] : undefined);
  const steps = specs.map((spec) => {
    const { split, ran, cached, parts: run, reply } = cachedRun(cache, spec, parts);
    const whole = wholeRun(spec);
    return { split, ran, cached, parts: run, outcome: reply.ok ? "ok" : reply.error.kind,
             whole: whole.ok ? "ok" : whole.error.kind,
             samples: (reply.ok ? reply.result : reply.partial)?.t.length ?? 0,
             differences: differences(reply, whole, "reply", []) };
  });
  return { id, steps };
});
fs.writeFileSync(process.argv[3], JSON.stringify(out));
