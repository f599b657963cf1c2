// Chapter 5's explorers in the browser: how each builds its scenario from the slider values
// (the rules of formation_lib/studies/_twins_internal.py, checked equal under Node by
// tests/test_live_twins.py) and the per-run metrics it shows (those of
// formation_lib.studies.montecarlo.result_metrics, the same operations in the same order).
// No DOM here.
import { simulate } from "./engine/index.mjs";
import { chattering, performanceIndices, trapezoidOf } from "./engine/metrics.mjs";
import { PCG64, standardNormal } from "./nprandom.mjs";


/**
 * live_twins.realism_dict without Python: `bases` is {controller: scenario} (realism_bases,
 * written into the page at build time), values the controls' {key: value}.
 */
export function realismSpec(bases, values) {
  const base = bases[values.controller];
  if (!base) throw new RangeError(`controller must be one of ${Object.keys(bases).join(", ")}, got ${values.controller}`);
  const spec = structuredClone(base);
  const rate = Number.parseInt(values.rate_hz, 10);
  spec.limits = { v_max: values.v_max, omega_max: values.omega_max };
  delete spec.disturbance;
  if (values.omega_bias) spec.disturbance = { omega_bias: values.omega_bias };
  delete spec.sampling;
  delete spec.noise;
  if (rate) {
    spec.sampling = { rate, delay: values.delay_periods / rate };
    if (values.noise_mm) {
      spec.noise = { position_std: values.noise_mm / 1000, heading_std: values.noise_mm / 1000,
                     seed: 1 };
    }
  }
  spec.followers[0].c_model = values.c_model;
  return spec;
}

/** Noise.draw from a generator start (numpy's stream, nprandom.mjs), for simulate's noise. */
export function noiseFrom(start, tables) {
  return (nSamples, nRobots, noise) => {
    const z = standardNormal(new PCG64(start), tables, nSamples * nRobots * 3);
    for (let k = 0; k < nSamples * nRobots; k++) {
      z[3 * k] *= noise.position_std;
      z[3 * k + 1] *= noise.position_std;
      z[3 * k + 2] *= noise.heading_std;
    }
    return z;
  };
}

/** |P_f - P_d| of a follower of an engine result, as numpy's norm over axis 1. */
export function positionError(robot) {
  const fx = robot.front_x, fy = robot.front_y, dx = robot.desired_x, dy = robot.desired_y;
  const out = new Float64Array(fx.length);
  for (let i = 0; i < fx.length; i++) {
    const a = fx[i] - dx[i], b = fy[i] - dy[i];
    out[i] = Math.sqrt(a * a + b * b);
  }
  return out;
}

/** montecarlo.energy: the integral of v^2 + (b omega)^2 (m^2/s). */
export function energy(t, v, w, halfTrack) {
  if (t.length < 2) return 0.0;
  return trapezoidOf((i) => v[i] * v[i] + (halfTrack * w[i]) * (halfTrack * w[i]), t);
}

/**
 * The realism explorer's three numbers of one follower: ITAE_position, tv_omega, energy
 * (halfTrack: the energy's b, half of montecarlo.ROBOT_LIMITS' track, from the page's model).
 */
export function realismMetrics(result, name, halfTrack) {
  const r = result.robots[name];
  const pos = positionError(r);
  return { ITAE_position: performanceIndices(result.t, pos).ITAE,
           tv_omega: chattering(result.t, r.omega, 0.0).total_variation,
           energy: energy(result.t, r.v, r.omega, halfTrack), position_error: pos };
}

/**
 * Run the realism explorer: {spec, result (or the valid part of a stopped run), message,
 * metrics (null when fewer than two samples)}.
 */
export function realismRun(bases, values, halfTrack, noise = null) {
  const spec = realismSpec(bases, values);
  let result, message = "";
  try {
    // noise: {start, tables} of the noise generator (the page's model)
    result = simulate(spec, { metrics: false,
                              noise: noise && noiseFrom(noise.start, noise.tables) });
  } catch (err) {
    if (err && err.kind === "diverged" && err.partial) {
      result = err.partial;
      message = err.message;
    } else {
      throw err;
    }
  }
  const name = spec.followers[0].name;
  const metrics = result.t.length > 1 ? realismMetrics(result, name, halfTrack) : null;
  return { spec, result, message, metrics, name };
}

/**
 * live_twins.safety_dict without Python: `bases` {controller: the reversed start},
 * `limits` LIMITS' limits (both from the page's model), values the controls' values
 * (alpha = 10 ** log10_alpha).
 */
export function safetySpec(bases, limits, values) {
  const base = bases[values.controller];
  if (!base) throw new RangeError(`controller must be one of ${Object.keys(bases).join(", ")}, got ${values.controller}`);
  const spec = structuredClone(base);
  const rate = Number.parseInt(values.rate_hz, 10);
  spec.duration = values.duration;
  delete spec.safety;
  if (values.filtered) spec.safety = { d_safe: values.d_safe, alpha: 10 ** values.log10_alpha };
  if (values.limits) spec.limits = { ...limits };
  else delete spec.limits;
  delete spec.sampling;
  if (rate) spec.sampling = { rate };
  return spec;
}

/**
 * Run the safety explorer: {spec, result (or the valid part of a stopped run), message,
 * closest (the closest approach of any two front points, m), closestOverTime,
 * positionErrors ({follower: |P_f - P_d|})}.
 */
export function safetyRun(bases, limits, values) {
  const spec = safetySpec(bases, limits, values);
  let result, message = "";
  try {
    result = simulate(spec, { metrics: false });
  } catch (err) {
    if (err && err.kind === "diverged" && err.partial) {
      result = err.partial;
      message = err.message;
    } else {
      throw err;
    }
  }
  const n = result.t.length;
  const over = new Float64Array(n).fill(Infinity);
  const errors = {};
  for (const name of result.followers) {
    const r = result.robots[name];
    for (let i = 0; i < n; i++) over[i] = Math.min(over[i], r.min_distance[i]);
    errors[name] = positionError(r);
  }
  let closest = Infinity;
  for (let i = 0; i < n; i++) closest = Math.min(closest, over[i]);
  return { spec, result, message, closest: n ? closest : null, closestOverTime: over,
           positionErrors: errors };
}

/**
 * live_twins.scale_dict without Python: model {bases: {kind: {n: scenario}}, controllers,
 * limits, max}; a formation with only the largest n stored is cut to its first n followers.
 */
export function scaleSpec(model, values) {
  const byN = model.bases[values.kind];
  if (!byN) throw new RangeError(`kind must be one of ${Object.keys(model.bases).join(", ")}, got ${values.kind}`);
  const n = values.n;
  if (!Number.isInteger(n) || n < 1 || n > model.max) throw new RangeError(`n must be a whole number of followers from 1 to ${model.max}, got ${n}`);
  const ctrl = model.controllers[values.controller];
  if (!ctrl) throw new RangeError(`controller must be one of ${Object.keys(model.controllers).join(", ")}, got ${values.controller}`);
  let spec;
  if (byN[String(n)]) {
    spec = structuredClone(byN[String(n)]);
  } else {
    spec = structuredClone(byN[String(model.max)]);
    spec.followers = spec.followers.slice(0, n);
    spec.name = spec.name.replace(/-\d+$/, `-${n}`);
  }
  spec.leader.motion = { kind: "piecewise", segments: [[0.0, 1.0, 0.0], [2.0, 1.0, values.turn], [8.0, 1.0, 0.0]] };
  for (const f of spec.followers) {
    f.controller = structuredClone(ctrl);
    if (values.limits) f.limits = { ...model.limits };
    else delete f.limits;
  }
  return spec;
}

/**
 * Run the scale explorer (recording every model.record_every-th step, as explore_scale):
 * {spec, result, message, closest, peaks (each follower's peak |P_f - P_d|, m),
 * closestOverTime}.
 */
export function scaleRun(model, values) {
  const spec = scaleSpec(model, values);
  let result, message = "";
  try {
    result = simulate(spec, { metrics: false, recordEvery: model.record_every });
  } catch (err) {
    if (err && err.kind === "diverged" && err.partial) {
      result = err.partial;
      message = err.message;
    } else {
      throw err;
    }
  }
  const n = result.t.length;
  const over = new Float64Array(n).fill(Infinity);
  const peaks = [];
  for (const name of result.followers) {
    const r = result.robots[name];
    for (let i = 0; i < n; i++) over[i] = Math.min(over[i], r.min_distance[i]);
    peaks.push(positionError(r).reduce((a, b) => Math.max(a, b), -Infinity));
  }
  let closest = Infinity;
  for (let i = 0; i < n; i++) closest = Math.min(closest, over[i]);
  return { spec, result, message, closest: n ? closest : null, closestOverTime: over, peaks };
}
