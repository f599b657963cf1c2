// In-browser simulation engine of formation_lib: simulate(spec) runs a scenario (the
// TOML schema as JSON) through the kernel translated from Python (kernel.gen.mjs) and
// returns the recorded signals and the metrics. See README.md for the contract.

import * as K from "./kernel.gen.mjs";
import * as law from "./laws.gen.mjs";
import { BudgetExceeded, pyround, startBudget, zeros } from "./runtime.mjs";
import { ScenarioInvalid, scenarioFromDict, formationFromScenario, INTERNAL_NAMES,
         MAX_NESTING, STATE_NAMES } from "./scenario.mjs";
import { format } from "./py.mjs";
import { followerMetrics, DEFAULT_TOLERANCE } from "./metrics.mjs";
import { DuplicateKey, TooDeep, parseJSON } from "./json.mjs";

export { scenarioFromDict, formationFromScenario, DEFAULT_TOLERANCE };

/** Refuse runs of more than this many robot-steps up front (steps x robots). */
export const MAX_ROBOT_STEPS = 2.0e6;
/** Refuse runs that would record more than this many robot-samples (memory). */
export const MAX_RECORDED = 4.0e5;
/** Cut a run off after this many milliseconds of wall-clock time. */
export const TIME_BUDGET_MS = 3000;

// simulate() calls the generated _run_one positionally: a change of its Python signature
// must be followed here, so refuse to load rather than integrate garbage.
const RUN_ONE_ARITY = 26;
if (K._run_one.length !== RUN_ONE_ARITY) {
  throw new Error(`kernel.gen.mjs: _run_one takes ${K._run_one.length} arguments, index.mjs ` +
                  `passes ${RUN_ONE_ARITY}; update simulate() to the kernel's new signature`);
}

/** Why a run stopped, worded as formation_lib.simulator words it. */
export const REASONS = {
  [K.NON_FINITE]: "its state or input became non-finite (NaN or infinity)",
  [K.SINGULAR]: "its separation fell below sigma_min, where F^-1 loses rank and the " +
    "bearing is undefined",
  [K.UNBOUNDED]: `its position left the box |x|, |y| <= ${format(K.STATE_BOUND, "g")} m (diverged)`,
  [K.TOO_FAST]: `its speed exceeded |v| <= ${format(K.SPEED_BOUND, "g")} m/s (diverged)`,
  [K.TOO_FAST_TURN]: `its turn rate exceeded |omega| <= ${format(K.TURN_RATE_BOUND, "g")} rad/s ` +
    "(diverged)",
};

/**
 * What simulate throws. kind: "diverged" (the run stopped: time, robot and reason set,
 * partial holds the valid part), "invalid" (the scenario breaks a rule of the schema;
 * robot is the follower concerned, if any) or "budget" (the run was refused or cut off
 * because it would take too long; time is the simulated time reached, if any).
 */
export class SimulationError extends Error {
  constructor(kind, message, { time = null, robot = null, reason = null, partial = null } = {}) {
    super(message);
    this.name = "SimulationError";
    this.kind = kind;
    this.time = time;
    this.robot = robot;
    this.reason = reason;
    this.partial = partial;
  }
}

// The kernel's output arrays, kept for the next runs of the same sizes (a slider drag runs
// the same scenario again and again; a worker runs a whole formation or a part of it, a
// page has panels of several sizes); the result copies out of them. The last two sizes
// are kept (a few MB each, per worker), the least recently used dropped.
const OUTPUT_SIZES = 2;
const lastOutputs = new Map();

function outputs(nRec, n) {
  const key = `${nRec} ${n}`;
  let out = lastOutputs.get(key);
  if (out) {
    lastOutputs.delete(key);
  } else {
    out = { T: new Float64Array(nRec), Xo: zeros([nRec, n, 3]), Uo: zeros([nRec, n, 2]),
            So: zeros([nRec, n, K.N_SIG]), Ao: zeros([nRec, n, K.N_AUX]),
            Co: zeros([nRec, n, K.N_CTRL]) };
    if (lastOutputs.size >= OUTPUT_SIZES) lastOutputs.delete(lastOutputs.keys().next().value);
  }
  lastOutputs.set(key, out);
  return out;
}

/**
 * The columns of a flat (record, robot, width) output as one Float64Array per (robot, column),
 * in one pass over the output in memory order; columns ``wanted(robot, column)`` rejects are
 * null.
 */
function unpack(flat, count, n, width, wanted) {
  const cols = [];
  for (let i = 0; i < n; i++) {
    for (let m = 0; m < width; m++) cols.push(wanted(i, m) ? new Float64Array(count) : null);
  }
  const stride = n * width;
  for (let q = 0; q < stride; q++) {
    const col = cols[q];
    if (col === null) continue;
    for (let k = 0, p = q; k < count; k++, p += stride) col[k] = flat[p];
  }
  return (i, m) => cols[i * width + m];
}

/** Define ``names`` on ``obj`` as enumerable properties computed on first use. */
function lazy(obj, names, compute) {
  let cache = null;
  names.forEach((name, k) => {
    Object.defineProperty(obj, name, {
      enumerable: true,
      configurable: true,
      get() {
        if (cache === null) cache = compute();
        return cache[k];
      },
    });
  });
}

/** The signals of a follower that come from the kernel's SIG output, by column. */
const SIG_COLUMNS = ["sigma", "phi", "e_sigma", "e_phi", "min_distance", "filter_active"];

function collect(sc, form, t, Xo, Uo, So, Ao, Co, count, only) {
  const n = form.names.length;
  const robots = {};
  const tt = t.subarray(0, count);
  // `only` (a Set of signal names, or null for all): the columns left out are never copied
  // out of the kernel's output, which the next run overwrites, so they read as null
  const keep = (name) => only === null || only.has(name);
  const follower = (i) => i > 0;
  const X = unpack(Xo, count, n, 3, (_i, m) => keep(["x", "y", "theta"][m]));
  const U = unpack(Uo, count, n, 2, (_i, m) => keep(["v", "omega"][m]));
  const S = unpack(So, count, n, K.N_SIG, (i, m) => follower(i) && keep(SIG_COLUMNS[m]));
  const kinds = form.controllers.map((ctrl) => (ctrl ? ctrl.kind : null));
  const A = unpack(Ao, count, n, K.N_AUX, (i, m) => i > 0 && keep("internals")
                   && m < INTERNAL_NAMES[kinds[i]].length);
  const C = unpack(Co, count, n, K.N_CTRL, (i, m) => i > 0 && keep("controller_state")
                   && m < STATE_NAMES[kinds[i]].length);
  for (let i = 0; i < n; i++) {
    const r = { x: X(i, 0), y: X(i, 1), theta: X(i, 2), v: U(i, 0), omega: U(i, 1),
                sigma: null, phi: null, c: form.c[i], leader: null };
    const c = form.c[i];
    lazy(r, ["front_x", "front_y"], () => {
      if (!r.x || !r.y || !r.theta) return [null, null];
      const fx = new Float64Array(count);
      const fy = new Float64Array(count);
      for (let k = 0; k < count; k++) {
        fx[k] = r.x[k] + c * Math.cos(r.theta[k]);
        fy[k] = r.y[k] + c * Math.sin(r.theta[k]);
      }
      return [fx, fy];
    });
    if (i > 0) {
      const j = form.parent[i];
      r.leader = form.names[j];
      r.sigma_d = form.sigma_d[i];
      r.phi_d = form.phi_d[i];
      r.sigma = S(i, 0);
      r.phi = S(i, 1);
      r.e_sigma = S(i, 2);
      r.e_phi = S(i, 3);
      r.min_distance = S(i, 4);
      r.filter_active = S(i, 5);
      r.controller = kinds[i];
      r.internals = {};
      INTERNAL_NAMES[kinds[i]].forEach((nm, m) => { r.internals[nm] = A(i, m); });
      r.controller_state = {};
      STATE_NAMES[kinds[i]].forEach((nm, m) => { r.controller_state[nm] = C(i, m); });
      const sd = r.sigma_d;
      const pd = r.phi_d;
      const lx = X(j, 0);
      const ly = X(j, 1);
      const lth = X(j, 2);
      lazy(r, ["desired_x", "desired_y"], () => {
        if (!lx || !ly || !lth) return [null, null];
        const dx = new Float64Array(count);
        const dy = new Float64Array(count);
        for (let k = 0; k < count; k++) {
          dx[k] = lx[k] + sd * Math.cos(pd + lth[k]);
          dy[k] = ly[k] + sd * Math.sin(pd + lth[k]);
        }
        return [dx, dy];
      });
    }
    robots[form.names[i]] = r;
  }
  return { scenario: sc.name, dt: sc.dt, t: tt, names: form.names.slice(),
           followers: form.names.slice(1), robots };
}

/**
 * The formation ``form`` cut down to the robots ``robots`` (increasing indices, 0 first,
 * every robot's leader included): its per-robot arrays, the measurement noise's robot axis
 * included, keep those robots' rows in the same order; ``parent`` is renumbered.
 */
function subFormation(form, robots) {
  const n = form.names.length;
  if (!Array.isArray(robots) || robots.length < 1 || robots[0] !== 0
      || robots.some((i, k) => !Number.isInteger(i) || i >= n || (k > 0 && i <= robots[k - 1]))) {
    throw new RangeError(`options.robots must be increasing robot indices from 0 (the root ` +
                         `leader) to ${n - 1}, got ${JSON.stringify(robots)}`);
  }
  const at = new Map(robots.map((i, k) => [i, k]));
  for (const i of robots) {
    if (i > 0 && !at.has(form.parent[i])) {
      throw new RangeError(`options.robots must hold the leader of every robot it holds: ` +
                           `${form.names[i]} follows ${form.names[form.parent[i]]}, left out`);
    }
  }
  const m = robots.length;
  const rows = (a, width) => {
    const out = zeros([m, width]);
    robots.forEach((i, k) => out.set(a.subarray(i * width, (i + 1) * width), k * width));
    return out;
  };
  const pick = (a) => a.constructor.from(robots, (i) => a[i]);
  let noise = form.noise;
  if (noise.shape[0] > 0) {
    const [samples, , w] = noise.shape;
    noise = zeros([samples, m, w]);
    for (let s = 0; s < samples; s++) {
      robots.forEach((i, k) => {
        const from = (s * n + i) * w;
        noise.set(form.noise.subarray(from, from + w), (s * m + k) * w);
      });
    }
  } else {
    noise = zeros([0, m, 3]);
  }
  const parent = Int32Array.from(robots, (i) => (i === 0 ? -1 : at.get(form.parent[i])));
  return { ...form, names: robots.map((i) => form.names[i]), parent, kind: pick(form.kind),
           params: rows(form.params, K.N_PARAMS), sigma_d: pick(form.sigma_d),
           phi_d: pick(form.phi_d), c: pick(form.c), poses: rows(form.poses, 3),
           ext: rows(form.ext, K.N_EXT), noise,
           controllers: robots.map((i) => form.controllers[i]) };
}

/**
 * Simulate a scenario given as JSON (the keys of the TOML schema).
 *
 * @param {object|string} spec  the scenario (an object or its JSON text)
 * @param {object} [options]  {tol, mode} of the convergence band (default 0.0066,
 *   "desired"), recordEvery (default: the scenario's record_every), maxRobotSteps,
 *   timeBudgetMs, metrics (false: skip them), noise (a function (nSamples, nRobots,
 *   noise) giving the measurement noise of a scenario with [noise], else refused;
 *   nprandom.mjs' numpyNoise() gives numpy's for any seed),
 *   signals (the names of the robots' signals to return, e.g. ["x", "y", "v"]; the others
 *   are null; the metrics' own, e_sigma, e_phi, v and omega, are always kept unless
 *   metrics is false; default: all; without "min_distance" the kernel skips computing
 *   it), timings (an object that receives the milliseconds
 *   of each stage: validate, kernel, collect, metrics), robots (the indices, in the
 *   formation's topological order, of the robots to run: 0 and every robot's leader
 *   included; the others are left out of the run and of the result, which is then the
 *   whole run's for these robots when nothing couples them to the others: see
 *   ../split.mjs)
 * @returns {{t: Float64Array, robots: object, metrics: object, names: string[],
 *   followers: string[], scenario: string, dt: number}}
 * @throws {SimulationError} kind "invalid", "diverged" or "budget"
 */
export function simulate(spec, options = {}) {
  const tol = options.tol ?? DEFAULT_TOLERANCE;
  const mode = options.mode ?? "desired";
  const timings = options.timings ?? {};
  let mark = performance.now();
  const lap = (stage) => {
    const now = performance.now();
    timings[stage] = now - mark;
    mark = now;
  };
  let only = null;
  if (options.signals !== undefined) {
    if (!Array.isArray(options.signals)) {
      throw new TypeError("options.signals must be an array of signal names, e.g. ['x', 'y']");
    }
    only = new Set(options.signals);
    if (options.metrics !== false) for (const k of ["e_sigma", "e_phi", "v", "omega"]) only.add(k);
  }
  let sc;
  let form;
  try {
    if (typeof spec === "string") {
      try {
        spec = parseJSON(spec);
      } catch (exc) {
        if (exc instanceof DuplicateKey) throw new ScenarioInvalid(exc.message);
        if (exc instanceof TooDeep) {
          throw new ScenarioInvalid(`nested too deeply (tables or arrays; at most ${MAX_NESTING} ` +
                                    "levels)");
        }
        throw new ScenarioInvalid(`not valid JSON (${exc.message})`);
      }
    }
    sc = scenarioFromDict(spec);
    form = formationFromScenario(sc);
  } catch (exc) {
    if (exc instanceof ScenarioInvalid) {
      throw new SimulationError("invalid", exc.message, { robot: exc.robot, reason: exc.message });
    }
    throw exc;
  }
  if (sc.noise !== null && !options.noise) {
    const msg = "noise: measurement noise is drawn from numpy's random generator, which the " +
      "browser engine cannot reproduce; run this scenario in Python (python -m formation_lib)";
    throw new SimulationError("invalid", msg, { reason: msg });
  }
  if (sc.noise !== null) {
    // options.noise(nSamples, nRobots, noise) gives Noise.draw's array, flat in C order
    // (live/nprandom.mjs draws numpy's stream); the count is formation_lib.simulator's
    const nSamples = Math.trunc(sc.duration * sc.sampling_rate) + 2;
    const draws = options.noise(nSamples, form.names.length, sc.noise);
    draws.shape = [nSamples, form.names.length, 3];
    form.noise = draws;
  }
  const recEvery = options.recordEvery ?? sc.record_every;
  const nSteps = sc.n_steps;
  const n = form.names.length;
  const maxWork = options.maxRobotSteps ?? MAX_ROBOT_STEPS;
  if (nSteps * n > maxWork) {
    const msg = `the run has ${nSteps} steps x ${n} robots = ${format(nSteps * n, ".3g")} ` +
      `robot-steps, more than the ${format(maxWork, ".3g")} the browser engine runs; shorten the ` +
      `duration or enlarge dt`;
    throw new SimulationError("budget", msg, { reason: msg });
  }
  const nRec = Math.floor(nSteps / recEvery) + 1;
  const maxRec = options.maxRecorded ?? MAX_RECORDED;
  if (nRec * n > maxRec) {
    const msg = `the run would record ${nRec} samples x ${n} robots, more than the ` +
      `${format(maxRec, ".3g")} the browser engine keeps; shorten the duration, enlarge dt or ` +
      "record_every";
    throw new SimulationError("budget", msg, { reason: msg });
  }
  // a part of the formation (split.mjs): the limits above are the whole run's, so that a
  // split run is refused exactly when the whole run is
  if (options.robots !== undefined) form = subFormation(form, options.robots);
  let ctrlEvery = 1;
  let sampled = 0;
  if (sc.sampling_rate !== null) {
    ctrlEvery = Math.max(1, Math.trunc(pyround(1.0 / (sc.sampling_rate * sc.dt))));
    sampled = 1;
  }
  const { T, Xo, Uo, So, Ao, Co } = outputs(nRec, form.names.length);
  const status = new Float64Array(4);
  lap("validate");
  startBudget(options.timeBudgetMs ?? TIME_BUDGET_MS);
  // the minimum distances only for a caller that reads them (they are all-pairs work)
  K.SWITCHES.WITH_MIN_DISTANCE = only === null || only.has("min_distance") ? 1 : 0;
  try {
    K._run_one(form.poses, form.parent, form.kind, form.params, form.sigma_d, form.phi_d,
               form.c, form.ext, form.obstacles, form.n_obstacles, form.noise,
               form.delay_samples, form.segments, sc.dt, nSteps, ctrlEvery, sampled, recEvery,
               sc.sigma_min, T, Xo, Uo, So, Ao, Co, status);
  } catch (exc) {
    if (exc instanceof BudgetExceeded) {
      const ms = options.timeBudgetMs ?? TIME_BUDGET_MS;
      const msg = `the run was cut off after ${format(ms, ".3g")} ms of computing time; shorten ` +
        "the duration or enlarge dt";
      throw new SimulationError("budget", msg, { reason: msg });
    }
    throw exc;
  } finally {
    startBudget(Infinity);
    K.SWITCHES.WITH_MIN_DISTANCE = 1;
  }
  lap("kernel");
  const t = new Float64Array(nRec);
  for (let k = 0; k < nRec; k++) t[k] = k * (recEvery * sc.dt);
  const code = status[0];
  const count = code === K.OK ? nRec : status[3];
  const result = collect(sc, form, t, Xo, Uo, So, Ao, Co, count, only);
  lap("collect");
  if (code !== K.OK) {
    const robot = form.names[status[2]];
    const when = status[1] * sc.dt;
    const reason = REASONS[code] ?? `status code ${code} of the kernel (not known to the engine)`;
    const msg = `scenario '${sc.name}': robot '${robot}' stopped at t = ${format(when, ".4g")} s: ` +
      reason;
    throw new SimulationError("diverged", msg, { time: when, robot, reason, partial: result });
  }
  result.metrics = options.metrics === false ? null : followerMetrics(result, tol, mode);
  lap("metrics");
  return result;
}

/** The laws and the kernel, for pages that evaluate one formula (e.g. geometry widgets). */
export { K as kernel, law as laws };

globalThis.formationLive = Object.assign(globalThis.formationLive || {}, {
  simulate, SimulationError, laws: law, kernel: K,
});
