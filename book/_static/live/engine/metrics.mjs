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
    const s = start;
    let r0 = a[s], r1 = a[s + 1], r2 = a[s + 2], r3 = a[s + 3];
    let r4 = a[s + 4], r5 = a[s + 5], r6 = a[s + 6], r7 = a[s + 7];
    let i = 8;
    for (; i < n - (n % 8); i += 8) {
      r0 += a[s + i]; r1 += a[s + i + 1]; r2 += a[s + i + 2]; r3 += a[s + i + 3];
      r4 += a[s + i + 4]; r5 += a[s + i + 5]; r6 += a[s + i + 6]; r7 += a[s + i + 7];
    }
    let res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7));
    for (; i < n; i++) res += a[s + i];
    return res;
  }
  let n2 = Math.floor(n / 2);
  n2 -= n2 % 8;
  return pairwiseSum(a, start, n2) + pairwiseSum(a, start + n2, n - n2);
}

// One scratch array for the trapezoid terms (no allocation per index in a slider drag).
let scratch = new Float64Array(0);
function terms(n) {
  if (scratch.length < n) scratch = new Float64Array(n);
  return scratch;
}

/**
 * np.trapezoid(y, t) with y[i] = f(i): the sum of (t[i+1] - t[i]) * (y[i+1] + y[i]) / 2,
 * pairwise-summed as numpy sums.
 */
export function trapezoidOf(f, t) {
  const n = t.length;
  if (n <= 1) return 0.0;
  const out = terms(n - 1);
  let prev = f(0);
  for (let i = 0; i < n - 1; i++) {
    const next = f(i + 1);
    out[i] = (t[i + 1] - t[i]) * (next + prev) / 2.0;
    prev = next;
  }
  return pairwiseSum(out, 0, n - 1);
}

/** np.trapezoid(y, t). */
export function trapezoid(y, t) {
  return trapezoidOf((i) => y[i], t);
}

/** ISE, ITSE, IAE and ITAE of e(t), trapezoidal rule (metrics.performance_indices). */
export function performanceIndices(t, e) {
  return {
    ISE: trapezoidOf((i) => e[i] * e[i], t),
    ITSE: trapezoidOf((i) => t[i] * e[i] * e[i], t),
    IAE: trapezoidOf((i) => Math.abs(e[i]), t),
    ITAE: trapezoidOf((i) => t[i] * Math.abs(e[i]), t),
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
  if (band === 0) return e.every((x) => x === 0) ? t[0] : null;  // an empty band: see metrics.py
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
  return { peak_v: pv, peak_omega: pw, int_v2: trapezoidOf((i) => v[i] * v[i], t),
           int_omega2: trapezoidOf((i) => w[i] * w[i], t) };
}

/** Total variation and reversals of a signal after tStart (metrics.chattering). */
export function chattering(t, w, tStart = 0.0, relThreshold = 1e-6, absThreshold = 1e-9) {
  let kept = w;
  if (!(t.length && t[0] >= tStart)) {
    kept = Float64Array.from(w.filter((_, i) => t[i] >= tStart));
  }
  const n = kept.length;
  if (n < 3) return { total_variation: 0.0, reversals: 0 };
  let peak = 0.0;
  for (let i = 0; i < n; i++) peak = Math.max(peak, Math.abs(kept[i]));
  const threshold = Math.max(relThreshold * peak, absThreshold);
  const absDiff = terms(n - 1);
  let reversals = 0;
  let lastSign = 0;
  let seen = false;
  for (let i = 0; i < n - 1; i++) {
    const d = kept[i + 1] - kept[i];
    absDiff[i] = Math.abs(d);
    if (Math.abs(d) > threshold) {
      const sg = Math.sign(d);
      if (seen && sg !== lastSign) reversals++;
      lastSign = sg;
      seen = true;
    }
  }
  return { total_variation: pairwiseSum(absDiff, 0, n - 1), reversals };
}

/**
 * The representative of a desired bearing in [0, 2 pi) whose fraction is its band
 * (metrics.bearing_band_reference): Python's floored modulo, 0 for a multiple of 2 pi.
 */
export function bearingBandReference(phiD) {
  if (!Number.isFinite(phiD)) throw new RangeError(`phi_d must be a finite angle (rad), got ${phiD}`);
  const twoPi = 2.0 * Math.PI;
  let ref = phiD % twoPi;
  if (ref !== 0 && ref < 0) ref += twoPi;
  if (ref < 1e-12 || twoPi - ref < 1e-12) return 0.0;
  return ref;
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
                                     ["bearing", r.e_phi, bearingBandReference(r.phi_d)]]) {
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
