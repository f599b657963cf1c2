// Performance indices, convergence times, effort and chattering: a hand-written port of
// formation_lib.metrics (same formulas, same band rules, same keys as
// `python -m formation_lib metrics --json`).

export const DEFAULT_TOLERANCE = 0.0066;

/** numpy's pairwise summation of a Float64Array (what np.add.reduce does on doubles). */
export function pairwiseSum(a, start = 0, n = a.length) {
  if (n < 8) {
    let res = 0.0;  // numpy starts from -0.0 and adds: the same for any non-empty sum
    if (n === 0) return 0.0;
    res = a[start];
    for (let i = 1; i < n; i++) res += a[start + i];
    return res;
  }
  if (n <= 128) {
    const r = new Float64Array(8);
    for (let k = 0; k < 8; k++) r[k] = a[start + k];
    let i = 8;
    for (; i < n - (n % 8); i += 8) {
      for (let k = 0; k < 8; k++) r[k] += a[start + i + k];
    }
    let res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; i++) res += a[start + i];
    return res;
  }
  let n2 = Math.floor(n / 2);
  n2 -= n2 % 8;
  return pairwiseSum(a, start, n2) + pairwiseSum(a, start + n2, n - n2);
}

/** np.trapezoid(y, t): sum of diff(t) * (y[1:] + y[:-1]) / 2, pairwise-summed. */
export function trapezoid(y, t) {
  const n = t.length;
  if (n <= 1) return 0.0;
  const terms = new Float64Array(n - 1);
  for (let i = 0; i < n - 1; i++) terms[i] = (t[i + 1] - t[i]) * (y[i + 1] + y[i]) / 2.0;
  return pairwiseSum(terms);
}

function map(e, f) {
  const out = new Float64Array(e.length);
  for (let i = 0; i < e.length; i++) out[i] = f(e[i], i);
  return out;
}

/** ISE, ITSE, IAE and ITAE of e(t), trapezoidal rule (metrics.performance_indices). */
export function performanceIndices(t, e) {
  return {
    ISE: trapezoid(map(e, (x) => x * x), t),
    ITSE: trapezoid(map(e, (x, i) => t[i] * x * x), t),
    IAE: trapezoid(map(e, (x) => Math.abs(x)), t),
    ITAE: trapezoid(map(e, (x, i) => t[i] * Math.abs(x)), t),
  };
}

/**
 * First time after which |e| <= band until the end; null if the last sample is outside
 * (metrics.convergence_time). band = tol |desired| ("desired"), tol |e(0)| ("initial") or
 * tol ("absolute").
 */
export function convergenceTime(t, e, tol = DEFAULT_TOLERANCE, mode = "desired", desired = null) {
  if (!(tol > 0)) throw new RangeError(`tol must be > 0, got ${tol}`);
  let band;
  if (mode === "desired") {
    if (desired === null) throw new RangeError("desired must be given for mode='desired'");
    band = tol * Math.abs(desired);
  } else if (mode === "initial") {
    band = tol * Math.abs(e[0]);
  } else if (mode === "absolute") {
    band = tol;
  } else {
    throw new RangeError(`mode must be 'desired', 'initial' or 'absolute', got '${mode}'`);
  }
  let last = -1;
  for (let i = e.length - 1; i >= 0; i--) {
    if (Math.abs(e[i]) > band) { last = i; break; }
  }
  if (last < 0) return t[0];
  if (last === t.length - 1) return null;
  return t[last + 1];
}

/** Peak and integrated effort of v and omega (metrics.control_effort). */
export function controlEffort(t, v, w) {
  let pv = -Infinity;
  let pw = -Infinity;
  for (let i = 0; i < v.length; i++) {
    pv = Math.max(pv, Math.abs(v[i]));
    pw = Math.max(pw, Math.abs(w[i]));
  }
  return { peak_v: pv, peak_omega: pw, int_v2: trapezoid(map(v, (x) => x * x), t),
           int_omega2: trapezoid(map(w, (x) => x * x), t) };
}

/** Total variation and reversals of a signal after tStart (metrics.chattering). */
export function chattering(t, w, tStart = 0.0, relThreshold = 1e-6, absThreshold = 1e-9) {
  const kept = [];
  for (let i = 0; i < w.length; i++) if (t[i] >= tStart) kept.push(w[i]);
  if (kept.length < 3) return { total_variation: 0.0, reversals: 0 };
  let peak = 0.0;
  for (const x of kept) peak = Math.max(peak, Math.abs(x));
  const threshold = Math.max(relThreshold * peak, absThreshold);
  const diffs = new Float64Array(kept.length - 1);
  const big = [];
  for (let i = 0; i < diffs.length; i++) {
    diffs[i] = kept[i + 1] - kept[i];
    if (Math.abs(diffs[i]) > threshold) big.push(diffs[i]);
  }
  let reversals = 0;
  for (let i = 1; i < big.length; i++) if (Math.sign(big[i]) !== Math.sign(big[i - 1])) reversals++;
  return { total_variation: pairwiseSum(map(diffs, (x) => Math.abs(x))), reversals };
}

/**
 * Metrics of every follower, keyed as `metrics --json` keys them:
 * {NAME: {separation: {ISE, ITSE, IAE, ITAE, convergence_time, final_error}, bearing: {...},
 *  effort: {peak_v, peak_omega, int_v2, int_omega2}, chattering: {total_variation, reversals}}}.
 */
export function followerMetrics(result, tol = DEFAULT_TOLERANCE, mode = "desired") {
  const out = {};
  const t = result.t;
  for (const name of result.followers) {
    const r = result.robots[name];
    const entry = {};
    for (const [key, e, desired] of [["separation", r.e_sigma, r.sigma_d],
                                     ["bearing", r.e_phi, r.phi_d]]) {
      const d = performanceIndices(t, e);
      d.convergence_time = convergenceTime(t, e, tol, mode, desired);
      d.final_error = e[e.length - 1];
      entry[key] = d;
    }
    entry.effort = controlEffort(t, r.v, r.omega);
    entry.chattering = chattering(t, r.omega);
    out[name] = entry;
  }
  return out;
}
