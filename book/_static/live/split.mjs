// One run split across workers where nothing couples the robots. Given its leader's
// poses and inputs, a follower's closed loop reads only its own leader's (the kernel's
// _rhs), so the subtrees of the root leader are independent: each part runs the root
// leader (whose motion reads no follower) and some of the subtrees, and the parts merged
// are the whole run, bit for bit (tests/test_live_split.py). What does couple robots
// keeps a run whole: a safety filter (it reads the other robots' poses), obstacles, and
// the minimum distance to another robot (computed from the unwrapped headings, which the
// record does not keep, so a merge could not recompute it bit for bit).
import { scenarioFromDict, formationFromScenario } from "./engine/index.mjs";
import { DEFAULT_TOLERANCE, followerMetrics } from "./engine/metrics.mjs";
import { errorInfo, packResult } from "./common.mjs";
import { X_SAFE_ON, N_EXT } from "./engine/kernel.gen.mjs";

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
  if (!Number.isInteger(parts) || parts < 1) {
    throw new RangeError(`parts must be an integer >= 1 (workers), got ${parts}`);
  }
  if (parts < 2 || signals === undefined || signals.includes("min_distance")) return null;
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
  // largest subtree first to the part with fewest robots: the parts' kernels take about as
  // long as they have robots (every part also runs the leader)
  const groups = Array.from({ length: Math.min(parts, subtrees.size) }, () => [0]);
  const bySize = [...subtrees.values()].sort((a, b) => b.length - a.length || a[0] - b[0]);
  for (const tree of bySize) {
    let g = groups[0];
    for (const h of groups) if (h.length < g.length) g = h;
    g.push(...tree);
  }
  for (const g of groups) g.sort((a, b) => a - b);
  return { names: form.names.slice(), groups };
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
