// Performance indices, convergence times, effort and chattering, keyed as
// `python -m formation_lib metrics --json` keys them. The per-sample core (numpy's pairwise
// sums, the band rule, the reversal count) is translated from formation_lib/_metric_core.py,
// which formation_lib.metrics calls too (metrics.gen.mjs), and the argument checks of the
// band and the bearing reference are translated from formation_lib/metrics.py
// (metric_args.gen.mjs); this file only shapes the results.

import * as core from "./metrics.gen.mjs";
import { _band_width as bandWidth, bearing_band_reference } from "./metric_args.gen.mjs";

export const DEFAULT_TOLERANCE = core.DEFAULT_TOLERANCE;

/** np.trapezoid(y, t) with y[i] = f(i). */
export function trapezoidOf(f, t) {
  const y = new Float64Array(t.length);     // a loop: Float64Array.from(t, fn) is 3-4x slower
  for (let i = 0; i < y.length; i++) y[i] = f(i);
  return core.trapezoid(y, t);
}

// kept per worker: allocating four arrays per signal was most of a panel's metrics time
const scratch = { terms: new Float64Array(0), out: new Float64Array(4) };

/** ISE, ITSE, IAE and ITAE of e(t), trapezoidal rule (metrics.performance_indices). */
export function performanceIndices(t, e) {
  if (scratch.terms.length < 4 * (t.length - 1)) scratch.terms = new Float64Array(4 * (t.length - 1));
  core.error_indices(t, e, scratch.terms, scratch.out);
  return { ISE: scratch.out[0], ITSE: scratch.out[1], IAE: scratch.out[2], ITAE: scratch.out[3] };
}

/** First time after which |e| stays in the band to the end; null if never (metrics.convergence_time). */
export function convergenceTime(t, e, tol = DEFAULT_TOLERANCE, mode = "desired", desired = null) {
  const k = core.entry_index(e, bandWidth(tol, mode, desired, e[0]));
  return k < 0 ? null : t[k];
}

/** Peak and integrated effort of v and omega (metrics.control_effort). */
export function controlEffort(t, v, w) {
  return { peak_v: core.peak_abs(v), peak_omega: core.peak_abs(w),
           int_v2: trapezoidOf((i) => v[i] * v[i], t), int_omega2: trapezoidOf((i) => w[i] * w[i], t) };
}

/** Total variation and reversals of a signal after tStart (metrics.chattering). */
export function chattering(t, w, tStart = 0.0, relThreshold = core.REL_THRESHOLD,
                           absThreshold = core.ABS_THRESHOLD) {
  const kept = t.length && t[0] >= tStart ? w : Float64Array.from(w.filter((_, i) => t[i] >= tStart));
  if (kept.length < 3) return { total_variation: 0.0, reversals: 0 };
  const threshold = Math.max(relThreshold * core.peak_abs(kept), absThreshold);
  return { total_variation: core.total_variation(kept), reversals: core.reversals(kept, threshold) };
}

/** The representative of a desired bearing in [0, 2 pi) (metrics.bearing_band_reference). */
export const bearingBandReference = bearing_band_reference;

/**
 * Metrics of every follower, keyed as `metrics --json` keys them:
 * {NAME: {separation: {ISE, ITSE, IAE, ITAE, convergence_time, final_error}, bearing: {...},
 *  effort: {peak_v, peak_omega, int_v2, int_omega2}, chattering: {total_variation, reversals}}}
 * (errorsOnly: separation and bearing only, what a live panel shows). */
export function followerMetrics(result, tol = DEFAULT_TOLERANCE, mode = "desired", errorsOnly = false) {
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
    if (!errorsOnly) entry.effort = controlEffort(t, r.v, r.omega);
    if (!errorsOnly) entry.chattering = chattering(t, r.omega);
    out[name] = entry;
  }
  return out;
}
