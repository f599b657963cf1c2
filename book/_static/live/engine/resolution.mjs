// formation_lib/resolution.py on a validated scenario (scenarioFromDict): whether dt resolves
// each continuous-time ISM follower's boundary layer. Which controller has a layer, its rate,
// the limit and the message are translated from formation_lib/_checks.py (checks.gen.mjs);
// tests/test_resolution.py holds this file's messages to Python's.

import { RK4_STABILITY_LIMIT, layer_rate, layer_resolved, unresolved_layer_message }
  from "./checks.gen.mjs";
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
 * unresolvedMessage of a scenario table that has run (so is valid), without validating the
 * whole of it again: only its followers' controllers are normalised (defaults, aliases); ``dt`` is required, and a ``[sampling]`` table makes it sampled.
 */
export function unresolvedMessageOfSpec(spec) {
  const sampled = spec.sampling !== undefined && spec.sampling !== null;
  const followers = (spec.followers ?? []).map((f) => ({
    name: f.name, controller: controllerFromSpec(f.controller) }));
  return unresolvedMessage({ name: spec.name, dt: spec.dt, sampling_rate: sampled ? 1 : null, followers });
}
