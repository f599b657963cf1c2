// Chapter 3's sliding-mode demonstrations in the browser: a line-for-line port of
// formation_lib/studies/sliding_demos.py (simulate_scalar_smc, sign_band, layer_ratio,
// layer_regime, continuous_layer_regime, ism_sampled_run), the same operations in the same order, so the numbers
// are Python's to rounding (tests/test_sliding_live.py compares them under Node). The
// sampled ISM runs the book's engine (engine/index.mjs), itself generated from Python.
// No DOM here.
import { simulate } from "./engine/index.mjs";
import { chattering } from "./engine/metrics.mjs";
import { RK4_STABILITY_LIMIT } from "./engine/checks.gen.mjs";

function invalid(message) {
  const err = new RangeError(message);
  err.kind = "invalid";
  return err;
}

function finite(name, v) {
  if (typeof v !== "number" || !Number.isFinite(v)) throw invalid(`${name} must be a finite number, got ${v}`);
  return v;
}
function positive(name, v, unit = "") {
  if (finite(name, v) <= 0) throw invalid(`${name} must be > 0${unit ? " " + unit : ""}, got ${v}`);
  return v;
}
function nonnegative(name, v, unit = "") {
  if (finite(name, v) < 0) throw invalid(`${name} must be >= 0${unit ? " " + unit : ""}, got ${v}`);
  return v;
}

/** (k + D) Ts (m/s): the band a sampled sgn law keeps s in (sliding_demos.sign_band). */
export function signBand(k, disturbance, rate) {
  positive("k", k);
  nonnegative("disturbance", disturbance);
  positive("rate", rate, "Hz");
  return (k + disturbance) / rate;
}

/** k Ts / epsilon (sliding_demos.layer_ratio). */
export function layerRatio(k, epsilon, rate) {
  positive("k", k);
  positive("epsilon", epsilon);
  positive("rate", rate, "Hz");
  return k / (epsilon * rate);
}

/** "smooth", "zig-zag" or "chattering" (sliding_demos.layer_regime). */
export function layerRegime(k, epsilon, rate) {
  if (epsilon === 0) return "chattering";
  const kappa = layerRatio(k, epsilon, rate);
  return kappa <= 1 ? "smooth" : (kappa < 2 ? "zig-zag" : "chattering");
}

/** "smooth" or "numerical chattering" (sliding_demos.continuous_layer_regime). */
export function continuousLayerRegime(k, epsilon, dt) {
  positive("k", k);
  nonnegative("epsilon", epsilon);
  positive("dt", dt, "s");
  if (epsilon === 0) return "chattering";
  return k * dt / epsilon <= RK4_STABILITY_LIMIT ? "smooth" : "numerical chattering";
}

const sign = (x) => (x > 0 ? 1 : (x < 0 ? -1 : 0));   // numpy's sign on a finite float

/**
 * Sampled sliding-mode control of x'' = u + D sin(omega_d t) (sliding_demos.simulate_scalar_smc).
 * Returns {t, x, x_dot, s, u, d, k, lam, epsilon, rate, disturbance, reaching_time, band,
 * switches_per_second}; throws a RangeError (kind "invalid") naming a parameter out of range.
 */
export function simulateScalarSMC({ k = 2.0, lam = 1.0, epsilon = 0.0, rate = 100.0, duration = 6.0,
                                    x0 = [1.0, 0.0], disturbance = 0.5, omega_d = 2.0,
                                    substeps = 8 } = {}) {
  positive("k", k);
  positive("lam", lam, "1/s");
  nonnegative("epsilon", epsilon);
  positive("rate", rate, "Hz");
  if (!(rate >= 1.0 && rate <= 1.0e5)) throw invalid(`rate must be between 1 and 100000 Hz, got ${rate}`);
  positive("duration", duration, "s");
  nonnegative("disturbance", disturbance);
  positive("omega_d", omega_d, "rad/s");
  if (!Number.isInteger(substeps) || substeps < 1) throw invalid(`substeps must be an integer >= 1, got ${substeps}`);
  let x = finite("x0[0]", x0[0]);
  let xd = finite("x0[1]", x0[1]);
  const Ts = 1.0 / rate;
  const n = Math.ceil(duration * rate - 1e-9);
  if (n > 100000) throw invalid(`duration * rate must be <= 100000 samples, got ${n}`);
  const D = disturbance, W = omega_d, m = substeps;
  const tau = new Float64Array(m);
  for (let j = 0; j < m; j++) tau[j] = j * (Ts / m);
  const len = n * m + 1;
  const T = new Float64Array(len), X = new Float64Array(len), XD = new Float64Array(len);
  const U = new Float64Array(len), SW = new Float64Array(n);
  const DW = D / W, DW2 = D / (W * W);
  for (let i = 0; i < n; i++) {
    const t0 = i * Ts;
    const s = xd + lam * x;
    const sw = epsilon === 0 ? sign(s) : Math.min(Math.max(s / epsilon, -1.0), 1.0);
    const u = -lam * xd - k * sw;
    SW[i] = sw;
    const c0 = Math.cos(W * t0), s0 = Math.sin(W * t0);
    for (let j = 0; j < m; j++) {
      const p = i * m + j, tj = tau[j], tt = t0 + tj;
      XD[p] = xd + u * tj + DW * (c0 - Math.cos(W * tt));
      X[p] = x + xd * tj + 0.5 * u * (tj * tj) + DW * c0 * tj - DW2 * (Math.sin(W * tt) - s0);
      T[p] = tt;
      U[p] = u;
    }
    const t1 = t0 + Ts;
    const xdNext = xd + u * Ts + DW * (c0 - Math.cos(W * t1));
    x = x + xd * Ts + 0.5 * u * (Ts * Ts) + DW * c0 * Ts - DW2 * (Math.sin(W * t1) - s0);
    xd = xdNext;
  }
  T[len - 1] = n * Ts; X[len - 1] = x; XD[len - 1] = xd; U[len - 1] = n ? U[len - 2] : 0.0;
  const S = new Float64Array(len), dist = new Float64Array(len);
  for (let p = 0; p < len; p++) { S[p] = XD[p] + lam * X[p]; dist[p] = D * Math.sin(W * T[p]); }
  const target = Math.max(epsilon, signBand(k, D, rate));
  let reach = null;
  for (let p = 0; p < len; p++) if (Math.abs(S[p]) <= target) { reach = T[p]; break; }
  const tEnd = T[len - 1];
  let band = -Infinity;
  for (let p = 0; p < len; p++) if (T[p] >= 0.5 * tEnd) band = Math.max(band, Math.abs(S[p]));
  const h = Math.floor(n / 2);
  let flips = 0;
  for (let i = h + 1; i < n; i++) if (sign(SW[i]) * sign(SW[i - 1]) < 0) flips++;
  const span = Math.max(tEnd - T[h * m], Ts);
  return { t: T, x: X, x_dot: XD, s: S, u: U, d: dist, k, lam, epsilon, rate, disturbance: D,
           reaching_time: reach, band, switches_per_second: flips / span };
}

/**
 * The scenario of sliding_demos.ism_sampled_spec with another boundary layer and rate:
 * `base` is that dictionary (from Python, at build time); rate null = continuous.
 */
export function ismSampledSpec(base, epsilon, rate) {
  nonnegative("epsilon", epsilon);
  const spec = structuredClone(base);
  spec.followers[0].controller.epsilon = epsilon;
  delete spec.sampling;
  if (rate !== null) spec.sampling = { rate: positive("rate", rate, "Hz") };
  return spec;
}

/**
 * sliding_demos.ism_sampled_run on the engine: {result, message, epsilon, rate,
 * omega_reversals_per_second, S_band, regime, spec}; a run that stops gives result null,
 * the message, and NaN for the two measured numbers (as Python).
 */
export function ismSampledRun(base, epsilon = 0.01, rate = 100.0, tSettle = 2.0) {
  const spec = ismSampledSpec(base, epsilon, rate);
  const duration = spec.duration;
  if (!(tSettle >= 0 && tSettle < duration)) throw invalid(`t_settle must be in [0, duration), got ${tSettle}`);
  const k = spec.followers[0].controller.k;
  const regime = rate !== null ? layerRegime(k, epsilon, rate) : continuousLayerRegime(k, epsilon, spec.dt);
  let r;
  try {
    r = simulate(spec, { metrics: false, timeBudgetMs: Infinity });
  } catch (err) {
    if (err && err.kind === "diverged") {
      return { result: null, message: err.message, epsilon, rate, omega_reversals_per_second: NaN,
               S_band: NaN, regime, spec, partial: err.partial ?? null };
    }
    throw err;
  }
  const name = spec.followers[0].name;
  const robot = r.robots[name];
  const rev = chattering(r.t, robot.omega, tSettle).reversals;
  let band = -Infinity;
  const Ss = robot.internals.S_sigma, Sp = robot.internals.S_phi;
  let bs = -Infinity, bp = -Infinity;
  for (let i = 0; i < r.t.length; i++) {
    if (r.t[i] >= tSettle) { bs = Math.max(bs, Math.abs(Ss[i])); bp = Math.max(bp, Math.abs(Sp[i])); }
  }
  band = Math.max(bs, bp);
  return { result: r, message: "", epsilon, rate, omega_reversals_per_second: rev / (duration - tSettle),
           S_band: band, regime, spec };
}
