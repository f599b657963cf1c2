// Runs computed ahead by a live panel (book/_static/live/: split.mjs' ResultCache, aheadPlan
// and scenarioKey, pool.mjs' AheadPool, common.mjs' keyValue and aheadValues), under Node:
// node tests/js_ahead_runner.mjs cases.json out.json. Each case {id, kind, ...} answers
// {id, ...}: what the functions gave, for tests/test_live_ahead.py to judge.
//   kind "keys":   {pairs: [[a, b], ...]} -> {equal: [scenarioKey(a) === scenarioKey(b), ...]}
//   kind "cache":  {limits, ops: [["set", name, samples] | ["get", name]]} -> {after: [the
//                  names kept, least recently used first, after each op], kept: [set's answers]}
//   kind "keys-of-control": {control, value, keys, direction, count} -> {values, ahead}
//   kind "pool":   {size} -> {log}: a scripted AheadPool with fake workers
//   kind "hit":    {base, model, key, parts, between} -> {steps}: the panel's way
//                  (a real run, runs ahead in one part against a copy of the part cache, a
//                  real run of another value meanwhile, then moves served from what was
//                  computed ahead), each served move against a fresh run and a whole run
//   kind "pace":   {sequences: [[ms, ...], ...], options} -> {values: [paceEstimate], error}
//   kind "gate":   {cases: [aheadCount's arguments]} -> {counts, errors: [bad arguments']}
//   kind "backoff": {covered: [bool, ...], moves} -> {states: [backOff's state after each]}
//   kind "reader": {settleMs, script: [[op, ...args], ...]} -> {after: [a ReaderPace's
//                  state after each op]}
// The string "Infinity" in a case stands for Infinity (JSON has none).
import fs from "node:fs";
import { simulate } from "../book/_static/live/engine/index.mjs";
import { aheadValues, applyValues, keyValue, SIGNALS } from "../book/_static/live/common.mjs";
import { aheadCount, backOff, paceEstimate, ReaderPace } from "../book/_static/live/ahead.mjs";
import { AheadPool } from "../book/_static/live/pool.mjs";
import { aheadPlan, PartCache, ResultCache, runMessage, runWithMetrics,
         scenarioKey } from "../book/_static/live/split.mjs";
import { differences } from "./js_compare.mjs";

const [src, dst] = process.argv.slice(2);
const cases = JSON.parse(fs.readFileSync(src, "utf8"), (_k, v) => (v === "Infinity" ? Infinity : v));

function keys(c) {
  return { equal: c.pairs.map(([a, b]) => scenarioKey(a) === scenarioKey(b)) };
}

function cache(c) {
  const rc = new ResultCache(c.limits);
  const spec = (name) => ({ name });
  const after = [];
  const kept = [];
  for (const [op, name, samples] of c.ops) {
    if (op === "set") {
      kept.push(rc.set(spec(name), { result: { t: new Float64Array(samples), robots: {} }, name }));
    } else {
      rc.get(spec(name));
    }
    after.push([...rc.map.values()].map((e) => e.value.name));
  }
  let error = null;
  try {
    new ResultCache({ entries: 0 });
  } catch (err) {
    error = err.message;
  }
  return { after, kept, used: rc.used, error };
}

function keysOfControl(c) {
  return { values: c.keys.map((k) => keyValue(c.control, c.value, k)),
           ahead: aheadValues(c.control, c.value, c.direction, c.count) };
}

/** AheadPool with fake workers: what is posted, terminated and answered, in order. */
async function pool(c) {
  const log = [];
  const workers = [];
  const spawn = () => {
    const w = { n: workers.length, posted: [], terminated: false,
                postMessage(m) { this.posted.push(m); log.push(`post w${this.n} ${m.what}`); },
                terminate() { this.terminated = true; log.push(`terminate w${this.n}`); } };
    workers.push(w);
    return w;
  };
  const p = new AheadPool(c.size, spawn);
  const job = (what) => ({ key: what, message: { what }, done: (r) => log.push(`done ${what} ${r ? r.v : "null"}`) });
  const answer = (w, v) => w.onmessage({ data: { id: w.posted[w.posted.length - 1].id, v } });
  p.submit([job("a"), job("b"), job("c")]);
  log.push(`running ${p.running}`);
  answer(workers[0], 1);                // a done: w0 takes c
  p.submit([job("c"), job("d")]);       // c computing already: d waits
  log.push(`running ${p.running} pending-d ${p.pending("d")}`);
  const n = p.preempt();                // b and c computing: both stopped, d dropped
  log.push(`preempted ${n} running ${p.running} pending-d ${p.pending("d")}`);
  answer(workers[1], 2);                // a late reply of a terminated worker: ignored
  p.submit([job("e")]);                 // a new worker (w2) replaces w0
  answer(workers[2], 3);
  p.submit([job("f")]);                 // w2 is idle and warm: it takes f, no new worker
  workers[2].onerror({ preventDefault() {} });  // the worker fails: f done with null
  log.push(`workers ${workers.length} running ${p.running} preempted ${p.preempted}`);
  // a real run's way (drop): nothing more starts, the run computing finishes and is kept
  p.submit([job("g"), job("h"), job("i")]);   // two new workers (w2 failed): g, h computing
  log.push(`dropped, computing ${p.drop()} pending-i ${p.pending("i")}`);
  answer(workers[3], 4);
  log.push(`running ${p.running} workers ${workers.length}`);
  return { log, spares: spares() };
}

/** An AheadPool of one worker and one spare (warm after one run): what yieldTo stops. */
function spares() {
  const log = [];
  const workers = [];
  const spawn = () => {
    const w = { n: workers.length, posted: [],
                postMessage(m) { this.posted.push(m); log.push(`post w${this.n} ${m.what}`); },
                terminate() { log.push(`terminate w${this.n}`); } };
    workers.push(w);
    return w;
  };
  const p = new AheadPool(1, spawn, { spares: 1, warmRuns: 1 });
  const job = (what) => ({ key: what, message: { what }, done: (r) => log.push(`done ${what} ${r.v}`) });
  const answer = (w, v) => w.onmessage({ data: { id: w.posted[w.posted.length - 1].id, v } });
  const yielded = () => { const y = p.yieldTo(); log.push(`yield ${y.terminated} ${y.computing}`); };
  p.submit([job("a"), job("b")]);
  answer(workers[0], 1);                // w0 warm: b next on it, one at a time
  answer(workers[0], 2);                // nothing to compute: a spare (w1) warms up on b
  yielded();                            // the warm-up is cold: stopped
  p.submit([job("c")]);                 // on w0, the warmest
  yielded();                            // w0 is the only warm worker: c finishes
  answer(workers[0], 3);                // beside the real run: no warm-up starts
  log.push(`held running ${p.running}`);
  p.submit([]);                         // idle again: a new spare (w2) warms up
  answer(workers[2], 4);                // its reply is dropped: w2 warm
  p.submit([job("d")]);                 // on w0 (two runs more than w2)
  yielded();                            // w2 is warm and idle: d is stopped
  p.submit([job("e")]);                 // on w2
  log.push(`warm ${p.warm} running ${p.running} preempted ${p.preempted}`);
  // no warm worker yet: the first run finishes (stopped, the worker would stay cold)
  const q = new AheadPool(1, spawn, { spares: 1, warmRuns: 3 });
  q.submit([job("x")]);
  const y = q.yieldTo();
  log.push(`cold yield ${y.terminated} ${y.computing}`);
  return log;
}

const noise = undefined;

/** A real run the page's way: through the part cache in `parts` parts (or whole). */
function realRun(partCache, spec, parts) {
  const plan = partCache.plan(spec, parts, SIGNALS);
  if (plan === null) {
    partCache.clear();
    return runWithMetrics(() => simulate(spec, { signals: SIGNALS, metrics: false })).message;
  }
  const replies = plan.groups.map((robots) => runWithMetrics(
    () => simulate(spec, { signals: SIGNALS, robots, metrics: false })).message);
  const reply = partCache.merge(plan, replies);
  if (reply.ok) partCache.store(plan, reply.result, reply.result.metrics);
  return reply;
}

/** A run ahead as the page computes it: one part, against a copy of the part cache. */
function planAhead(partCache, spec) {
  const { plan, cache: snapshot } = aheadPlan(partCache, spec, SIGNALS);
  return { spec, plan, snapshot };
}

function computeAhead({ spec, plan, snapshot }) {
  const reply = runWithMetrics(() => simulate(spec, plan
    ? { signals: SIGNALS, robots: plan.groups[0], metrics: false }
    : { signals: SIGNALS, metrics: false })).message;
  const merged = plan ? snapshot.merge(plan, [reply]) : reply;
  return { merged, groups: plan ? plan.groups.length : null, group: plan?.groups[0] ?? null };
}

/** The whole run as a panel shows it: its signals, and the metrics of the table. */
function wholeRun(spec) {
  const whole = runMessage(() => simulate(spec, { noise, signals: SIGNALS })).message;
  const metrics = {};
  for (const [name, m] of Object.entries(whole.result.metrics)) {
    metrics[name] = { separation: m.separation, bearing: m.bearing };
  }
  return { ok: true, result: { t: whole.result.t, robots: whole.result.robots, metrics } };
}

const strip = (reply) => ({ ok: reply.ok, result: { t: reply.result.t, robots: reply.result.robots,
                                                    metrics: reply.result.metrics } });

function hit(c) {
  const control = c.model.controls.find((cc) => cc.key === c.key);
  const partCache = new PartCache();
  const kept = new ResultCache();
  realRun(partCache, c.base, c.parts);
  const ahead = aheadValues(control, control.value, 1, 4);
  const planned = ahead.map((v) => planAhead(partCache, applyValues(c.base, c.model, { [c.key]: v })));
  // a real move meanwhile (another value): the part cache keeps another run
  realRun(partCache, applyValues(c.base, c.model, { [c.key]: c.between }), c.parts);
  const steps = [];
  for (const [j, p] of planned.entries()) {
    const { merged, groups, group } = computeAhead(p);
    kept.set(p.spec, { result: merged.result });
    const served = kept.get(p.spec);
    const fresh = realRun(partCache, p.spec, c.parts);
    const whole = wholeRun(p.spec);
    steps.push({ value: ahead[j], groups, group, spec: p.spec, ok: merged.ok,
                 samples: served.result.t.length,
                 vsFresh: differences(strip({ ok: true, result: served.result }), strip(fresh), "reply"),
                 vsWhole: differences(strip({ ok: true, result: served.result }), whole, "reply"),
                 metrics: served.result.metrics });
  }
  return { steps };
}

function errorOf(f) {
  try {
    f();
  } catch (err) {
    return err.message;
  }
  return null;
}

function pace(c) {
  return { values: c.sequences.map((s) => paceEstimate(s, c.options)),
           error: errorOf(() => paceEstimate([], { last: 0 })) };
}

function gate(c) {
  return { counts: c.cases.map((a) => aheadCount(a)), errors: c.bad.map((a) => errorOf(() => aheadCount(a))) };
}

function backoff(c) {
  let state = { misses: 0, off: false };
  const states = [];
  for (const covered of c.covered) {
    state = backOff(state, covered, c.moves);
    states.push(state);
  }
  return { states, error: errorOf(() => backOff(state, false, 0)) };
}

function reader(c) {
  const r = new ReaderPace({ settleMs: c.settleMs });
  const after = [];
  for (const [op, ...args] of c.script) {
    if (op === "predict") r.predicted = new Set(args[0]);
    else r[op](...args);
    after.push({ intervals: [...r.intervals], pace: r.pace(), runMs: r.runMs(), lastAct: r.lastAct,
                 misses: r.state.misses, off: r.off, backOffs: r.backOffs,
                 predicted: r.predicted !== null });
  }
  return { after, error: errorOf(() => new ReaderPace({ settleMs: -1 })) };
}

const KINDS = { keys, cache, "keys-of-control": keysOfControl, pool, hit, pace, gate, backoff, reader };
const out = [];
for (const c of cases) out.push({ id: c.id, ...(await KINDS[c.kind](c)) });
fs.writeFileSync(dst, JSON.stringify(out));
