// formation_lib/resolution.py on a validated scenario (scenarioFromDict): whether dt resolves
// each continuous-time ISM follower's boundary layer, and whether a sampled one is stable.
// Which controller has a layer, its rate, the limits and the messages are translated from
// formation_lib/_checks.py (checks.gen.mjs); tests/test_resolution.py holds this file's
// messages to Python's.

import {
  RK4_STABILITY_LIMIT, layer_rate, layer_resolved, sampled_layer_rate, sampled_layer_stable,
  unresolved_layer_message, unstable_sampled_layer_message,
} from "./checks.gen.mjs";
import { repr } from "./py.mjs";
import { controllerFromSpec } from "./scenario.mjs";

export { RK4_STABILITY_LIMIT };

/** [{ follower, rate (1/s), dt (s) }] for every continuous-time ISM follower with a layer. */
export function boundaryLayerResolution(sc) {
  if (sc.sampling_rate !== null) return [];
  return sc.followers
    .map((f) => {
      const c = f.controller;
      // another kind has no epsilon, k, q or p: layer_rate tests the kind first
      const rate = layer_rate(c.kind, c.epsilon, c.k, c.q, c.p);
      return { follower: f.name, rate, dt: sc.dt };
    })
    .filter((r) => r.rate > 0);
}

/** Python's unresolved_message: one line, or null when every layer is resolved. */
export function unresolvedMessage(sc) {
  const bad = boundaryLayerResolution(sc).filter((r) => !layer_resolved(r.rate, r.dt));
  if (!bad.length) return null;
  const worst = bad.reduce((a, b) => (b.rate * b.dt > a.rate * a.dt ? b : a));
  const names = bad.map((r) => repr(r.follower)).join(", ");
  return `scenario ${repr(sc.name)}: ${unresolved_layer_message(names, worst.dt, worst.rate)}`;
}

/**
 * Python's sampled_layer_stability: [{ follower, rate (1/s), period (s), delay_periods }] for
 * every ISM follower with a layer of a sampled scenario (sampling_rate, sampling_delay).
 */
export function sampledLayerStability(sc) {
  if (sc.sampling_rate === null) return [];
  const period = 1.0 / sc.sampling_rate;
  const delayPeriods = Math.round(sc.sampling_delay / period);   // whole periods (validated)
  return sc.followers
    .map((f) => {
      const c = f.controller;
      return { follower: f.name, rate: sampled_layer_rate(c.kind, c.epsilon, c.k), period,
        delay_periods: delayPeriods };
    })
    .filter((r) => r.rate > 0);
}

/** Python's unstable_sampled_message: one line, or null when every sampled layer is stable. */
export function unstableSampledMessage(sc) {
  const bad = sampledLayerStability(sc).filter((r) => !sampled_layer_stable(r.rate, r.period, r.delay_periods));
  if (!bad.length) return null;
  const worst = bad.reduce((a, b) => (b.rate > a.rate ? b : a));
  const names = bad.map((r) => repr(r.follower)).join(", ");
  return `scenario ${repr(sc.name)}: `
    + unstable_sampled_layer_message(names, sc.sampling_rate, worst.delay_periods, worst.rate);
}

/** The fields of a scenario table that has run (so is valid) that the checks read. */
function checkedFields(spec) {
  const sampling = spec.sampling ?? null;
  const followers = (spec.followers ?? []).map((f) => ({
    name: f.name, controller: controllerFromSpec(f.controller) }));
  return { name: spec.name, dt: spec.dt, followers,
    sampling_rate: sampling === null ? null : sampling.rate,
    sampling_delay: sampling === null ? 0 : (sampling.delay ?? 0) };
}

/**
 * unresolvedMessage of a scenario table that has run (so is valid), without validating the
 * whole of it again: only its followers' controllers are normalised (defaults, aliases); ``dt``
 * is required, and a ``[sampling]`` table makes it sampled.
 */
export function unresolvedMessageOfSpec(spec) {
  return unresolvedMessage(checkedFields(spec));
}

/**
 * A panel's caveat for a scenario table that has run, as formation_lib.interactive.params'
 * run_values gives it: the resolution warning, or the unstable sampled layer; null if neither.
 */
export function caveatOfSpec(spec) {
  const sc = checkedFields(spec);
  const parts = [unresolvedMessage(sc), unstableSampledMessage(sc)].filter((m) => m !== null);
  return parts.length ? parts.join("; ") : null;
}
