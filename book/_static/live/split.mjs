// One run split across workers where nothing couples the robots. Given its leader's
// poses and inputs, a follower's closed loop reads only its own leader's (the kernel's
// _rhs), so the subtrees of the root leader are independent: each part runs the root
// leader (whose motion reads no follower) and some of the subtrees, and the parts merged
// are the whole run, bit for bit (tests/test_live_split.py). What does couple robots
// keeps a run whole: a safety filter (it reads the other robots' poses), obstacles, and
// the minimum distance to another robot (computed from the unwrapped headings, which the
// record does not keep, so a merge could not recompute it bit for bit).
// The same independence lets a panel keep its last run subtree by subtree (PartCache) and
// rerun only the subtrees a new scenario changes (tests/test_live_partcache.py).
import { scenarioFromDict, formationFromScenario } from "./engine/index.mjs";
import { DEFAULT_TOLERANCE, followerMetrics } from "./engine/metrics.mjs";
import { errorInfo, packResult } from "./common.mjs";
import { X_SAFE_ON, N_EXT } from "./engine/kernel.gen.mjs";

/**
 * The subtrees of the root leader in a run of `spec`, when they can run apart: null for an
 * invalid scenario (the whole run reports it), coupled robots (a safety filter, obstacles,
 * the minimum distance asked for, all signals asked for) or fewer than two subtrees.
 *
 * @param {object} spec  the scenario JSON
 * @param {string[]|undefined} signals  the signals the run returns (undefined: all)
 * @returns {{names: string[], trees: number[][]}|null}  names: the whole run's robots in
 *   its order; trees: each subtree's robot indices, increasing, in the order of their roots
 */
export function subtreesOf(spec, signals) {
  if (signals === undefined || signals.includes("min_distance")) return null;
  let form;
  try {
    form = formationFromScenario(scenarioFromDict(spec));
  } catch {
    return null;
  }
  const n = form.names.length;
  if (form.n_obstacles > 0) return null;
  for (let i = 0; i < n; i++) if (form.ext[i * N_EXT + X_SAFE_ON] > 0.5) return null;
  // the subtree of every child of the root leader (topological order: a leader comes first)
  const top = new Int32Array(n).fill(-1);
  const subtrees = new Map();
  for (let i = 1; i < n; i++) {
    top[i] = form.parent[i] === 0 ? i : top[form.parent[i]];
    if (!subtrees.has(top[i])) subtrees.set(top[i], []);
    subtrees.get(top[i]).push(i);
  }
  if (subtrees.size < 2) return null;
  return { names: form.names.slice(), trees: [...subtrees.values()] };
}

/**
 * Subtrees packed into at most `parts` groups, each [0, its robots...] increasing: the
 * largest subtree first to the group with fewest robots (the parts' kernels take about as
 * long as they have robots, and every part also runs the leader).
 */
function packTrees(trees, parts) {
  const groups = Array.from({ length: Math.min(parts, trees.length) }, () => [0]);
  const bySize = [...trees].sort((a, b) => b.length - a.length || a[0] - b[0]);
  for (const tree of bySize) {
    let g = groups[0];
    for (const h of groups) if (h.length < g.length) g = h;
    g.push(...tree);
  }
  for (const g of groups) g.sort((a, b) => a - b);
  return groups;
}

/**
 * How to split a run of `spec` into at most `parts` parts, or null when it stays whole.
 *
 * @param {object} spec  the scenario JSON
 * @param {number} parts  the most parts (workers) wanted, >= 1
 * @param {string[]|undefined} signals  the signals the run returns (undefined: all)
 * @returns {{names: string[], groups: number[][]}|null}  names: the whole run's robots
 *   in its order; groups: each part's robot indices, increasing, 0 (the root leader) first.
 *   null for one part, an invalid scenario (the whole run reports it), coupled robots or
 *   fewer than two subtrees of the root leader.
 */
export function splitPlan(spec, parts, signals) {
  checkParts(parts);
  if (parts < 2) return null;
  const sub = subtreesOf(spec, signals);
  return sub && { names: sub.names, groups: packTrees(sub.trees, parts) };
}

function checkParts(parts) {
  if (!Number.isInteger(parts) || parts < 1) {
    throw new RangeError(`parts must be an integer >= 1 (workers), got ${parts}`);
  }
}

/**
 * A run as the worker replies it: {ok: true, result} (packResult's) or {ok: false, error
 * (errorInfo's), partial (packed, or null)}; and the buffers to transfer.
 *
 * @param {function} run  () => the engine's result (it throws a SimulationError)
 */
export function runMessage(run) {
  try {
    const { result, buffers } = packResult(run());
    return { message: { ok: true, result }, buffers };
  } catch (err) {
    return stopped(err);
  }
}

function stopped(err) {
  if (err && err.partial && err.partial.t && err.partial.t.length > 1) {
    const { result, buffers } = packResult(err.partial);
    return { message: { ok: false, error: errorInfo(err), partial: result }, buffers };
  }
  return { message: { ok: false, error: errorInfo(err), partial: null }, buffers: [] };
}

/**
 * A run replied in two steps, so that the page draws the signals while the worker computes
 * the metrics: runMessage's reply with `result.metrics` null, and `metrics`, a function
 * giving the metrics a panel shows (panelMetrics) of the followers `share` picks
 * (share(name, k): follower k, named name, in the run's order), or null for a stopped
 * run. Every signal is transferred; the metrics' inputs are copied first (in the worker,
 * off the page's thread), for the metrics after.
 *
 * @param {function} run  () => the engine's result, computed without metrics
 *   (simulate(spec, {metrics: false, ...}))
 * @param {function} [share]  which followers' metrics this worker computes (default: all)
 */
export function runInTwo(run, share = () => true) {
  let raw;
  try {
    raw = run();
  } catch (err) {
    return { ...stopped(err), metrics: null };
  }
  const followers = raw.followers.filter(share);
  const own = { t: raw.t.slice(), followers, robots: {} };
  for (const name of followers) {
    const r = raw.robots[name];
    own.robots[name] = { sigma_d: r.sigma_d, phi_d: r.phi_d, e_sigma: r.e_sigma.slice(),
                         e_phi: r.e_phi.slice() };
  }
  const { result, buffers } = packResult(raw);
  result.metrics = null;
  // the desired values as the engine read them, for another worker's share (metricsOf)
  result.desired = {};
  for (const name of raw.followers) {
    result.desired[name] = { sigma_d: raw.robots[name].sigma_d, phi_d: raw.robots[name].phi_d };
  }
  return { message: { ok: true, result }, buffers, metrics: () => panelMetrics(own) };
}

/**
 * A run replied in one message, its followers' metrics with its signals: runInTwo's reply
 * with `result.metrics` filled (panelMetrics of every follower it ran), or a stopped run's
 * (runMessage's). The metrics are one pass over each error signal, a fraction of a
 * millisecond; sent apart, they reached the page only after the browser had drawn a frame
 * between the two messages, which made a third of a panel's move.
 *
 * @param {function} run  () => the engine's result, computed without metrics
 * @param {object} [timings]  receives `metrics`, their milliseconds
 */
export function runWithMetrics(run, timings = {}) {
  const reply = runInTwo(run);
  if (!reply.metrics) return reply;
  const t0 = performance.now();
  try {
    reply.message.result.metrics = reply.metrics();
  } catch (err) {
    return { ...stopped(err), metrics: null };
  } finally {
    timings.metrics = performance.now() - t0;
  }
  return { message: reply.message, buffers: reply.buffers, metrics: null };
}

/**
 * The metrics a panel shows: each follower's separation and bearing indices, convergence
 * times and final errors, as simulate() computes them (followerMetrics with the engine's
 * defaults; the effort and chattering, which no panel shows, are left out).
 *
 * @param {{t: Float64Array, followers: string[], robots: object}} result  a run: t, and
 *   each follower's e_sigma, e_phi, sigma_d and phi_d
 */
export function panelMetrics(result) {
  return followerMetrics(result, DEFAULT_TOLERANCE, "desired", true);
}

/**
 * The metrics of some followers of a completed run, from the signals the page received
 * (another worker's share of runInTwo's reply).
 *
 * @param {{t: Float64Array, robots: object, desired: object}} result  runInTwo's result,
 *   or its part: t, and the followers' e_sigma, e_phi and desired values
 * @param {string[]} names  the followers, in the run's order
 */
export function metricsOf(result, names) {
  const robots = {};
  for (const name of names) robots[name] = { ...result.robots[name], ...result.desired[name] };
  return panelMetrics({ t: result.t, followers: names, robots });
}

/** The signals of `parts` (packed results, in the plan's group order) as one result. */
function mergeSignals(plan, parts, count) {
  const robots = {};
  plan.names.forEach((name, i) => {
    const g = plan.groups.findIndex((grp) => grp.includes(i));
    const own = parts[g].robots[name];
    const r = {};
    for (const [k, a] of Object.entries(own)) r[k] = a.length === count ? a : a.slice(0, count);
    robots[name] = r;
  });
  const t = parts[0].t;
  return { t: t.length === count ? t : t.slice(0, count), robots };
}

/**
 * The whole run's follower metrics from its parts' (in the plan's group order): each
 * follower's from the part that ran it, in the whole run's order.
 */
export function mergeMetrics(plan, parts) {
  const out = {};
  for (const name of plan.names.slice(1)) out[name] = parts.find((m) => name in m)[name];
  return out;
}

/**
 * The whole run's reply from the replies of its parts (runMessage's, in the plan's group
 * order): the robots in the whole run's order, each follower's metrics from its part; a
 * stopped run is the one that stopped first (at the same time, the robot first in the
 * whole run's order, as the kernel's _check names it), with every robot's samples up to it.
 *
 * @param {{names: string[], groups: number[][]}} plan  splitPlan's
 * @param {object[]} replies  one per group
 * @returns {object} {ok: true, result} or {ok: false, error, partial}
 */
export function mergeReplies(plan, replies) {
  if (replies.length !== plan.groups.length) {
    throw new RangeError(`replies must hold one reply per part (${plan.groups.length}), ` +
                         `got ${replies.length}`);
  }
  if (replies.every((m) => m.ok)) {
    const count = replies[0].result.t.length;
    const result = mergeSignals(plan, replies.map((m) => m.result), count);
    result.metrics = null;
    if (replies.every((m) => m.result.metrics)) {
      result.metrics = mergeMetrics(plan, replies.map((m) => m.result.metrics));
    }
    return { ok: true, result };
  }
  // a refusal (invalid, budget, a failed worker) is the whole run's answer as it stands
  const failed = replies.filter((m) => !m.ok);
  const other = failed.find((m) => m.error.kind !== "diverged");
  if (other) return { ok: false, error: other.error, partial: null };
  const rank = (m) => plan.names.indexOf(m.error.robot);
  const first = failed.reduce((a, b) => (b.error.time < a.error.time
    || (b.error.time === a.error.time && rank(b) < rank(a)) ? b : a));
  if (!first.partial) return { ok: false, error: first.error, partial: null };
  const count = first.partial.t.length;
  const samples = replies.map((m) => (m.ok ? m.result : m.partial));
  if (samples.some((s) => !s || s.t.length < count)) {
    return { ok: false, error: first.error, partial: null };
  }
  const partial = mergeSignals(plan, samples, count);
  partial.metrics = first.partial.metrics;    // a stopped run has none (packResult's)
  return { ok: false, error: first.error, partial };
}

// ---------------------------------------------------------------- the part cache

/**
 * What the result of subtree `tree` of a run of `spec` depends on, as a string: every field
 * of the scenario but the followers (leader, duration, dt, c, sampling, noise, ...), the
 * whole run's robots in their order (the measurement noise of a robot is drawn by its index
 * among them, and the run's limits count them), the subtree's robot indices, and its
 * followers' entries. Two runs whose keys of a subtree are equal compute the same closed
 * loop for its robots, bit for bit (the engine is deterministic).
 *
 * @param {object} spec  the scenario JSON
 * @param {string[]} names  the whole run's robots, in its order (subtreesOf's)
 * @param {number[]} tree  the subtree's robot indices ([0]: the root leader alone)
 */
export function subtreeKey(spec, names, tree) {
  const { followers, ...rest } = spec;
  const byName = new Map(followers.map((f) => [f.name, f]));
  return JSON.stringify([rest, names, tree, tree.map((i) => byName.get(names[i]) ?? null)]);
}

/**
 * The last completed run of one panel, subtree by subtree, so that a new scenario reruns
 * only the subtrees of the root leader whose inputs changed (a gain slider of one follower:
 * its subtree alone), and takes the others' signals and metrics from here. Given the
 * leader's motion, a subtree's closed loop reads nothing of the others (splitPlan), so a
 * reused subtree is what a whole run of the new scenario computes for its robots.
 *
 * Use: plan(spec) -> run plan.groups (as splitPlan's, the changed subtrees only) -> merge()
 * their replies with the cached subtrees -> mergeMetrics() -> store() a completed run;
 * clear() after a refusal. Only completed runs are stored: a run that stopped keeps the
 * last completed run's subtrees, which its keys still describe.
 */
export class PartCache {
  /**
   * @param {function} [keyOf]  (spec, names, tree) => the subtree's key (subtreeKey; a
   *   test passes one that leaves an input out, to see the comparison fail)
   */
  constructor(keyOf = subtreeKey) {
    this.keyOf = keyOf;
    this.last = null;   // {leaderKey, t, leader, entries: Map(key -> {robots, metrics})}
  }

  /**
   * How to run `spec` with the cache: null when the run cannot be split (it runs whole,
   * splitPlan's rules), else {names, trees, keys, leaderKey, groups, cached, merge}:
   * groups, the parts to run (each [0, robots...] increasing, at most `parts`; empty when
   * every subtree is cached), cached [{tree, entry}], and merge, the plan of the merged
   * reply (the parts run, then one group per cached subtree).
   *
   * @param {object} spec  the scenario JSON
   * @param {number} parts  the most parts (workers), >= 1 (1: null, a whole run)
   * @param {string[]|undefined} signals  the signals the run returns (undefined: all)
   */
  plan(spec, parts, signals) {
    checkParts(parts);
    if (parts < 2) return null;
    const sub = subtreesOf(spec, signals);
    if (!sub) return null;
    const { names, trees } = sub;
    const keys = trees.map((tree) => this.keyOf(spec, names, tree));
    const leaderKey = this.keyOf(spec, names, [0]);
    const entries = this.last?.entries ?? new Map();
    let hit = keys.map((k) => entries.has(k));
    // nothing to run: then the leader is the last run's too, if its key is unchanged
    if (hit.every(Boolean) && this.last.leaderKey !== leaderKey) hit = hit.map(() => false);
    const cached = trees.flatMap((tree, j) => (hit[j] ? [{ tree, entry: entries.get(keys[j]) }]
      : []));
    const fresh = trees.filter((_tree, j) => !hit[j]);
    const groups = fresh.length ? packTrees(fresh, parts) : [];
    return { names, trees, keys, leaderKey, groups, cached,
             merge: { names, groups: [...groups, ...cached.map((c) => c.tree)] } };
  }

  /**
   * The whole run's reply (mergeReplies'): the replies of plan.groups (runMessage's or
   * runInTwo's messages, in order) with the cached subtrees, in the whole run's robot order;
   * a stopped part's reply stops the run, and the cached subtrees, which completed, are cut
   * to its samples. The metrics are merged when every part carries them, else null.
   */
  merge(plan, replies) {
    if (replies.length !== plan.groups.length) {
      throw new RangeError(`replies must hold one reply per part run (${plan.groups.length}), ` +
                           `got ${replies.length}`);
    }
    const cachedReplies = plan.cached.map((c) => ({
      ok: true, result: { t: this.last.t, robots: c.entry.robots, metrics: c.entry.metrics } }));
    if (plan.groups.length) return mergeReplies(plan.merge, [...replies, ...cachedReplies]);
    const robots = {};
    for (const [i, name] of plan.names.entries()) {
      robots[name] = i === 0 ? this.last.leader
        : plan.cached.find((c) => c.tree.includes(i)).entry.robots[name];
    }
    return { ok: true, result: { t: this.last.t, robots,
                                 metrics: this.mergeMetrics(plan, []) } };
  }

  /** The whole run's follower metrics: the parts' (in plan.groups' order) and the cached. */
  mergeMetrics(plan, parts) {
    return mergeMetrics(plan.merge, [...parts, ...plan.cached.map((c) => c.entry.metrics)]);
  }

  /**
   * Keep a completed run of `plan` (merge's result and its follower metrics, a panel's:
   * panelMetrics) for the next: every subtree under its key, the leader and the times.
   */
  store(plan, result, metrics) {
    const entries = new Map();
    plan.trees.forEach((tree, j) => {
      const robots = {};
      const own = {};
      for (const i of tree) {
        const name = plan.names[i];
        if (!result.robots[name] || !metrics[name]) {
          throw new RangeError(`store: the run has no signals or metrics of ${name}`);
        }
        robots[name] = result.robots[name];
        own[name] = metrics[name];
      }
      entries.set(plan.keys[j], { robots, metrics: own });
    });
    this.last = { leaderKey: plan.leaderKey, t: result.t, leader: result.robots[plan.names[0]],
                  entries };
  }

  /** Forget every run (a refusal, a failed worker, a run that could not be split). */
  clear() {
    this.last = null;
  }
}

// ---------------------------------------------------------------- runs computed ahead

/**
 * A scenario as a string that two equal scenarios share, whatever the order of their keys
 * (JSON with every object's keys sorted): the key of a run computed ahead (ResultCache).
 *
 * @param {object} spec  the scenario JSON
 */
export function scenarioKey(spec) {
  return JSON.stringify(spec, (_k, v) => (v && typeof v === "object" && !Array.isArray(v)
    ? Object.fromEntries(Object.keys(v).sort().map((k) => [k, v[k]])) : v));
}

/** The bytes of a result's signals (its typed arrays), for ResultCache's budget. */
export function resultBytes(result) {
  let n = result.t?.byteLength ?? 0;
  for (const r of Object.values(result.robots ?? {})) {
    for (const a of Object.values(r)) n += a?.byteLength ?? 0;
  }
  return n;
}

/**
 * Completed runs of one panel computed ahead (the values a reader's next keyboard move
 * gives), keyed by the whole scenario: a bounded cache, the least recently used run
 * evicted first, at most `entries` runs and `bytes` bytes of signals. A value is what the
 * panel shows, {result (signals and metrics), ran, cached}, exactly a fresh run's.
 */
export class ResultCache {
  /**
   * @param {{entries?: number, bytes?: number}} [limits]  the most runs kept (>= 1) and
   *   the most bytes of their signals (> 0)
   */
  constructor({ entries = 8, bytes = 32e6 } = {}) {
    if (!Number.isInteger(entries) || entries < 1) {
      throw new RangeError(`entries must be an integer >= 1 (runs kept), got ${entries}`);
    }
    if (!(bytes > 0)) throw new RangeError(`bytes must be > 0 (bytes of signals kept), got ${bytes}`);
    this.entries = entries;
    this.bytes = bytes;
    this.map = new Map();   // key -> {value, bytes}, least recently used first
    this.used = 0;
  }

  get size() {
    return this.map.size;
  }

  has(spec) {
    return this.map.has(scenarioKey(spec));
  }

  /** The run of `spec` (moved to the most recently used), or null. */
  get(spec) {
    const key = scenarioKey(spec);
    const hit = this.map.get(key);
    if (!hit) return null;
    this.map.delete(key);
    this.map.set(key, hit);
    return hit.value;
  }

  /**
   * Keep `value` ({result, ...}) as the run of `spec`, evicting the least recently used
   * runs beyond the limits; a run larger than the whole byte budget is not kept.
   *
   * @returns {boolean} whether it was kept
   */
  set(spec, value) {
    const key = scenarioKey(spec);
    const size = resultBytes(value.result);
    this.delete(key);
    if (size > this.bytes) return false;
    this.map.set(key, { value, bytes: size });
    this.used += size;
    for (const [k, e] of this.map) {
      if (this.map.size <= this.entries && this.used <= this.bytes) break;
      this.map.delete(k);
      this.used -= e.bytes;
    }
    return true;
  }

  /** Forget the run under `key` (scenarioKey's), if any. */
  delete(key) {
    const e = this.map.get(key);
    if (!e) return;
    this.map.delete(key);
    this.used -= e.bytes;
  }

  clear() {
    this.map.clear();
    this.used = 0;
  }
}

/**
 * How to compute `spec` ahead in one worker, against the part cache as it stands: {plan,
 * cache}, where cache is a copy of `partCache` that holds its last run (the subtrees
 * planned as cached come from it, whatever the part cache keeps meanwhile) and plan
 * PartCache.plan's with every subtree to run in one part (groups: [] or one group); or
 * {plan: null, cache: null}: the run is not split (it runs whole). Its reply, merged by
 * cache.merge(plan, [reply]), is the whole run's, bit for bit, as a real run's.
 *
 * @param {PartCache|null} partCache  the panel's (null: every run whole)
 * @param {object} spec  the scenario JSON
 * @param {string[]|undefined} signals  the signals the run returns (undefined: all)
 */
export function aheadPlan(partCache, spec, signals) {
  if (!partCache) return { plan: null, cache: null };
  const cache = new PartCache(partCache.keyOf);
  cache.last = partCache.last;
  const plan = cache.plan(spec, 2, signals);
  if (!plan) return { plan: null, cache: null };
  if (plan.groups.length > 1) {
    plan.groups = [[...new Set(plan.groups.flat())].sort((a, b) => a - b)];
    plan.merge = { names: plan.names, groups: [...plan.groups, ...plan.cached.map((c) => c.tree)] };
  }
  return { plan, cache };
}
