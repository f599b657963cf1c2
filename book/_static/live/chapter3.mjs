// Chapter 3's controller-page widgets in the browser: the ISM boundary layer (ch3-2), the
// PID error loop's roots (ch3-3) and the backstepping Lyapunov function (ch3-4). The twins
// of formation_lib/studies/_ch3_internal.py (ism_layer_run, pid_error_roots,
// pid_error_response, bs_gains_run), checked against Python by tests/test_ch3_live.py.
// The two runs use the book's engine (engine/index.mjs), generated from Python. No DOM.
import { simulate } from "./engine/index.mjs";

function invalid(message) {
  const err = new RangeError(message);
  err.kind = "invalid";
  return err;
}

function check(name, v, lo, strict, unit = "") {
  if (typeof v !== "number" || !Number.isFinite(v)) throw invalid(`${name} must be a finite number, got ${v}`);
  if (strict ? !(v > lo) : !(v >= lo)) throw invalid(`${name} must be ${strict ? ">" : ">="} ${lo}${unit ? " " + unit : ""}, got ${v}`);
  return v;
}

/**
 * Roots (1/s) of the ideal corrected PID error loop (1 + kd) s² + kp s + ki = 0, as
 * [re, im] pairs sorted by real then imaginary part (numpy's lexsort in Python).
 */
export function pidErrorRoots(kp, ki, kd) {
  check("kp", kp, 0, false, "1/s");
  check("ki", ki, 0, false, "1/s²");
  check("kd", kd, 0, false);
  const a = 1 + kd, disc = kp * kp - 4 * a * ki;
  let roots;
  if (disc >= 0) {
    // the root of larger magnitude first, the other from the product ki / a (no cancellation)
    const q = -0.5 * (kp + Math.sqrt(disc));
    const r1 = q / a;
    const r2 = q !== 0 ? ki / q : 0;
    roots = [[r1, 0], [r2, 0]];
  } else {
    const re = -kp / (2 * a), im = Math.sqrt(-disc) / (2 * a);
    roots = [[re, -im], [re, im]];
  }
  return roots.sort((u, v) => u[0] - v[0] || u[1] - v[1]);
}

/** pid_roots_quantities: the slowest root, the decay rate and its damping ratio. */
export function pidRootsQuantities(kp, ki, kd) {
  const roots = pidErrorRoots(kp, ki, kd);
  const [re, im] = roots[roots.length - 1];
  const mag = Math.hypot(re, im);
  return { root_re: re, root_im: Math.abs(im), decay_rate: 0 - re, damping: mag === 0 ? null : -re / mag };
}

/**
 * E(t)/E(0) of the ideal loop from E(0) = 1, ∫E = 0: RK4 on d/dt (I, E) =
 * (E, -(ki I + kp E)/(1 + kd)), `sub` steps between the n samples on [0, duration] s.
 * (Python takes the matrix exponential: a second method, compared at 1e-6.)
 */
export function pidErrorResponse(kp, ki, kd, duration = 5.0, n = 501, sub = 40) {
  pidErrorRoots(kp, ki, kd);
  check("duration", duration, 0, true, "s");
  const a = 1 + kd, h = duration / (n - 1) / sub;
  const f = (I, E) => [E, -(ki * I + kp * E) / a];
  const t = new Float64Array(n), e = new Float64Array(n);
  let I = 0, E = 1;
  e[0] = 1;
  for (let i = 1; i < n; i++) {
    for (let j = 0; j < sub; j++) {
      const k1 = f(I, E), k2 = f(I + 0.5 * h * k1[0], E + 0.5 * h * k1[1]);
      const k3 = f(I + 0.5 * h * k2[0], E + 0.5 * h * k2[1]), k4 = f(I + h * k3[0], E + h * k3[1]);
      I += (h / 6) * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]);
      E += (h / 6) * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]);
    }
    t[i] = (i * duration) / (n - 1);
    e[i] = E;
  }
  return { t, e };
}

/** The first sample time after the last sample outside |S| <= eps (0 if never out, null if it ends out). */
export function layerEntryTime(t, series, eps) {
  check("epsilon", eps, 0, true);
  let last = -1;
  for (let i = 0; i < t.length; i++) if (series.some((S) => Math.abs(S[i]) > eps)) last = i;
  if (last < 0) return 0;
  return last === t.length - 1 ? null : t[last + 1];
}

function withController(base, fields) {
  const spec = structuredClone(base);
  Object.assign(spec.followers[0].controller, fields);
  return spec;
}

function run(spec) {
  try {
    return { result: simulate(spec, { metrics: false, timeBudgetMs: Infinity }), message: "" };
  } catch (err) {
    if (err && err.kind === "diverged") return { result: null, message: err.message };
    throw err;
  }
}

/** ism_layer_run on the engine: {result, message, spec, entry, band} (band: max |S| over the last half). */
export function ismLayerRun(base, k, lam, epsilon) {
  check("k", k, 0, true, "1/s");
  check("lambda", lam, 0, true, "1/s");
  check("epsilon", epsilon, 0, true);
  const spec = withController(base, { k, lambda: lam, epsilon });
  const { result, message } = run(spec);
  if (!result) return { result, message, spec, entry: null, band: null };
  const r = result.robots[spec.followers[0].name].internals;
  const t = result.t, half = 0.5 * t[t.length - 1];
  let band = -Infinity;
  for (let i = 0; i < t.length; i++) {
    if (t[i] >= half) band = Math.max(band, Math.abs(r.S_sigma[i]), Math.abs(r.S_phi[i]));
  }
  return { result, message, spec, entry: layerEntryTime(t, [r.S_sigma, r.S_phi], epsilon), band };
}

/**
 * bs_gains_run on the engine: {result, message, spec, V, V0, Vend, max_rise}; V is
 * recomputed from the recorded errors as bs_level_path does, with the controller's c.
 */
export function bsGainsRun(base, k1, k2, k3) {
  check("k1", k1, 0, true, "1/s");
  check("k2", k2, 0, true, "1/s");
  check("k3", k3, 0, true, "m/(s rad)");
  const spec = withController(base, { k1, k2, k3 });
  const { result, message } = run(spec);
  if (!result) return { result, message, spec, V: null, V0: null, Vend: null, max_rise: null };
  const f = spec.followers[0];
  const c = f.c_model ?? f.c ?? spec.c;
  const r = result.robots[f.name].internals;
  const w = (c * k3) / k2, n = result.t.length;
  const V = new Float64Array(n);
  for (let i = 0; i < n; i++) V[i] = 0.5 * (r.x_fe[i] * r.x_fe[i] + r.y_fe[i] * r.y_fe[i]) + 0.5 * w * r.theta_fe[i] * r.theta_fe[i];
  let rise = -Infinity;
  for (let i = 1; i < n; i++) rise = Math.max(rise, V[i] - V[i - 1]);
  return { result, message, spec, V, V0: V[0], Vend: V[n - 1], max_rise: n > 1 ? rise : 0 };
}
