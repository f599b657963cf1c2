// In-browser simulation engine of formation_lib: simulate(spec) runs a scenario (the
// TOML schema as JSON) through the kernel translated from Python (kernel.gen.mjs) and
// returns the recorded signals and the metrics. See README.md for the contract.

import * as K from "./kernel.gen.mjs";
import * as law from "./laws.gen.mjs";
import { BudgetExceeded, pyround, startBudget, zeros } from "./runtime.mjs";
import { ScenarioInvalid, scenarioFromDict, formationFromScenario, fmtG, INTERNAL_NAMES,
         STATE_NAMES } from "./scenario.mjs";
import { followerMetrics, DEFAULT_TOLERANCE } from "./metrics.mjs";

export { scenarioFromDict, formationFromScenario, DEFAULT_TOLERANCE };

/** Refuse runs of more than this many robot-steps up front (steps x robots). */
export const MAX_ROBOT_STEPS = 2.0e6;
/** Refuse runs that would record more than this many robot-samples (memory). */
export const MAX_RECORDED = 4.0e5;
/** Cut a run off after this many milliseconds of wall-clock time. */
export const TIME_BUDGET_MS = 3000;

/** Why a run stopped, worded as formation_lib.simulator words it. */
export const REASONS = {
  [K.NON_FINITE]: "its state or input became non-finite (NaN or infinity)",
  [K.SINGULAR]: "its separation fell below sigma_min, where F^-1 loses rank and the " +
    "bearing is undefined",
  [K.UNBOUNDED]: `its position left the box |x|, |y| <= ${fmtG(K.STATE_BOUND)} m (diverged)`,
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

function pick(flat, nRec, n, width, robot, col, count) {
  const out = new Float64Array(count);
  for (let k = 0; k < count; k++) out[k] = flat[(k * n + robot) * width + col];
  return out;
}

function collect(sc, form, t, Xo, Uo, So, Ao, Co, count) {
  const n = form.names.length;
  const nRec = t.length;
  const robots = {};
  const tt = t.subarray(0, count);
  for (let i = 0; i < n; i++) {
    const name = form.names[i];
    const r = {
      x: pick(Xo, nRec, n, 3, i, 0, count), y: pick(Xo, nRec, n, 3, i, 1, count),
      theta: pick(Xo, nRec, n, 3, i, 2, count),
      v: pick(Uo, nRec, n, 2, i, 0, count), omega: pick(Uo, nRec, n, 2, i, 1, count),
      sigma: null, phi: null, c: form.c[i], leader: null,
    };
    const fx = new Float64Array(count);
    const fy = new Float64Array(count);
    for (let k = 0; k < count; k++) {
      fx[k] = r.x[k] + form.c[i] * Math.cos(r.theta[k]);
      fy[k] = r.y[k] + form.c[i] * Math.sin(r.theta[k]);
    }
    r.front_x = fx;
    r.front_y = fy;
    if (i > 0) {
      const N = K.N_SIG;
      r.leader = form.names[form.parent[i]];
      r.sigma_d = form.sigma_d[i];
      r.phi_d = form.phi_d[i];
      r.sigma = pick(So, nRec, n, N, i, 0, count);
      r.phi = pick(So, nRec, n, N, i, 1, count);
      r.e_sigma = pick(So, nRec, n, N, i, 2, count);
      r.e_phi = pick(So, nRec, n, N, i, 3, count);
      r.min_distance = pick(So, nRec, n, N, i, 4, count);
      r.filter_active = pick(So, nRec, n, N, i, 5, count);
      const kind = form.controllers[i].kind;
      r.controller = kind;
      r.internals = {};
      INTERNAL_NAMES[kind].forEach((nm, m) => {
        r.internals[nm] = pick(Ao, nRec, n, K.N_AUX, i, m, count);
      });
      r.states = {};
      STATE_NAMES[kind].forEach((nm, m) => {
        r.states[nm] = pick(Co, nRec, n, K.N_CTRL, i, m, count);
      });
      const j = form.parent[i];
      const dx = new Float64Array(count);
      const dy = new Float64Array(count);
      for (let k = 0; k < count; k++) {
        const lx = Xo[(k * n + j) * 3];
        const ly = Xo[(k * n + j) * 3 + 1];
        const lth = Xo[(k * n + j) * 3 + 2];
        dx[k] = lx + r.sigma_d * Math.cos(r.phi_d + lth);
        dy[k] = ly + r.sigma_d * Math.sin(r.phi_d + lth);
      }
      r.desired_x = dx;
      r.desired_y = dy;
    }
    robots[name] = r;
  }
  return { scenario: sc.name, dt: sc.dt, t: tt, names: form.names.slice(),
           followers: form.names.slice(1), robots };
}

/**
 * Simulate a scenario given as JSON (the keys of the TOML schema).
 *
 * @param {object|string} spec  the scenario (an object or its JSON text)
 * @param {object} [options]  {tol, mode} of the convergence band (default 0.0066,
 *   "desired"), recordEvery (default: the scenario's record_every), maxRobotSteps,
 *   timeBudgetMs, metrics (false: skip them)
 * @returns {{t: Float64Array, robots: object, metrics: object, names: string[],
 *   followers: string[], scenario: string, dt: number}}
 * @throws {SimulationError} kind "invalid", "diverged" or "budget"
 */
export function simulate(spec, options = {}) {
  const tol = options.tol ?? DEFAULT_TOLERANCE;
  const mode = options.mode ?? "desired";
  let sc;
  let form;
  try {
    if (typeof spec === "string") {
      try {
        spec = JSON.parse(spec);
      } catch (exc) {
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
  if (sc.noise !== null) {
    const msg = "noise: measurement noise is drawn from numpy's random generator, which the " +
      "browser engine cannot reproduce; run this scenario in Python (python -m formation_lib)";
    throw new SimulationError("invalid", msg, { reason: msg });
  }
  const recEvery = options.recordEvery ?? sc.record_every;
  const nSteps = sc.n_steps;
  const n = form.names.length;
  const maxWork = options.maxRobotSteps ?? MAX_ROBOT_STEPS;
  if (nSteps * n > maxWork) {
    const msg = `the run has ${nSteps} steps x ${n} robots = ${fmtG(nSteps * n, 3)} ` +
      `robot-steps, more than the ${fmtG(maxWork, 3)} the browser engine runs; shorten the ` +
      `duration or enlarge dt`;
    throw new SimulationError("budget", msg, { reason: msg });
  }
  const nRec = Math.floor(nSteps / recEvery) + 1;
  const maxRec = options.maxRecorded ?? MAX_RECORDED;
  if (nRec * n > maxRec) {
    const msg = `the run would record ${nRec} samples x ${n} robots, more than the ` +
      `${fmtG(maxRec, 3)} the browser engine keeps; shorten the duration, enlarge dt or ` +
      "record_every";
    throw new SimulationError("budget", msg, { reason: msg });
  }
  let ctrlEvery = 1;
  let sampled = 0;
  if (sc.sampling_rate !== null) {
    ctrlEvery = Math.max(1, Math.trunc(pyround(1.0 / (sc.sampling_rate * sc.dt))));
    sampled = 1;
  }
  const T = new Float64Array(nRec);
  const Xo = zeros([nRec, n, 3]);
  const Uo = zeros([nRec, n, 2]);
  const So = zeros([nRec, n, K.N_SIG]);
  const Ao = zeros([nRec, n, K.N_AUX]);
  const Co = zeros([nRec, n, K.N_CTRL]);
  const status = new Float64Array(4);
  startBudget(options.timeBudgetMs ?? TIME_BUDGET_MS);
  try {
    K._run_one(form.poses, form.parent, form.kind, form.params, form.sigma_d, form.phi_d,
               form.c, form.ext, form.obstacles, form.n_obstacles, form.noise,
               form.delay_samples, form.segments, sc.dt, nSteps, ctrlEvery, sampled, recEvery,
               sc.sigma_min, T, Xo, Uo, So, Ao, Co, status);
  } catch (exc) {
    if (exc instanceof BudgetExceeded) {
      const ms = options.timeBudgetMs ?? TIME_BUDGET_MS;
      const msg = `the run was cut off after ${fmtG(ms, 3)} ms of computing time; shorten ` +
        "the duration or enlarge dt";
      throw new SimulationError("budget", msg, { reason: msg });
    }
    throw exc;
  } finally {
    startBudget(Infinity);
  }
  const t = new Float64Array(nRec);
  for (let k = 0; k < nRec; k++) t[k] = k * (recEvery * sc.dt);
  const code = status[0];
  const count = code === K.OK ? nRec : status[3];
  const result = collect(sc, form, t, Xo, Uo, So, Ao, Co, count);
  if (code !== K.OK) {
    const robot = form.names[status[2]];
    const when = status[1] * sc.dt;
    const reason = REASONS[code];
    const msg = `scenario '${sc.name}': robot '${robot}' stopped at t = ${fmtG(when, 4)} s: ` +
      reason;
    throw new SimulationError("diverged", msg, { time: when, robot, reason, partial: result });
  }
  result.metrics = options.metrics === false ? null : followerMetrics(result, tol, mode);
  return result;
}

/** The laws and the kernel, for pages that evaluate one formula (e.g. geometry widgets). */
export { K as kernel, law as laws };

globalThis.formationLive = Object.assign(globalThis.formationLive || {}, {
  simulate, SimulationError, laws: law, kernel: K,
});
