// Chapter 5.4's tuning explorer without the DOM: the score of a gain vector, the cost of
// formation_lib.studies.tuning.TuningProblem.evaluate_gains (J = ITAE of |P_f - P_d| + w E,
// FAIL_COST for a run that stops), and the page's own optimiser, a seeded differential
// evolution on the log10 search space (not scipy's: Python re-evaluates the gains it
// returns, tests/test_live_twins.py). The ISM guarantee's conditions are those of
// tuning.ism_guarantee, from the numbers the page carries (model.guarantee).
import { simulate } from "./engine/index.mjs";
import { performanceIndices } from "./engine/metrics.mjs";
import { pairwise_sum } from "./engine/metrics.gen.mjs";
import { energy, positionError } from "./explorers.mjs";

/** montecarlo.wheel_variation: sum of max(|dv|, b |domega|) over the increments (m/s). */
export function wheelVariation(v, w, halfTrack) {
  if (v.length < 2) return 0.0;
  const d = new Float64Array(v.length - 1);
  for (let i = 0; i < d.length; i++) {
    d[i] = Math.max(Math.abs(v[i + 1] - v[i]), halfTrack * Math.abs(w[i + 1] - w[i]));
  }
  return pairwise_sum(d, 0, d.length);
}

/** The scoring scenario of `controller` with `gains` ({name: value}): TuningProblem.scenario_for. */
export function tuningSpec(model, controller, gains) {
  const base = model.bases[controller];
  if (!base) throw new RangeError(`controller must be one of ${Object.keys(model.bases).join(", ")}, got ${controller}`);
  const spec = structuredClone(base);
  for (const g of model.gains[controller]) {
    const x = gains[g.name];
    if (!(Number.isFinite(x) && x > 0)) throw new RangeError(`gain ${g.name} must be a finite number > 0, got ${x}`);
    spec.followers[0].controller[g.key] = x;
  }
  return spec;
}

/** {itae, effort, ok, cost} of one gain vector (evaluate_gains' numbers for one member). */
export function score(model, controller, gains, effort, weight) {
  const spec = tuningSpec(model, controller, gains);
  let result;
  try {
    result = simulate(spec, { metrics: false, recordEvery: model.record_every });
  } catch (err) {
    if (err && (err.kind === "diverged" || err.kind === "budget")) {
      return { itae: null, effort: null, ok: false, cost: model.fail_cost, message: err.message };
    }
    throw err;
  }
  const r = result.robots[spec.followers[0].name];
  const itae = performanceIndices(result.t, positionError(r)).ITAE;
  const eff = effort === "energy" ? energy(result.t, r.v, r.omega, model.half_track)
    : wheelVariation(r.v, r.omega, model.half_track);
  const ok = Number.isFinite(itae) && Number.isFinite(eff);
  return { itae, effort: eff, ok, cost: ok ? itae + weight * eff : model.fail_cost };
}

/** A small seeded generator (mulberry32): the optimiser's own randomness, uniform on [0, 1). */
export function rng(seed) {
  let a = (Math.trunc(seed) >>> 0) ^ 0x9e3779b9;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

const clip = (x, lo, hi) => Math.min(hi, Math.max(lo, x));

/**
 * Differential evolution (rand/1/bin, deferred updating) on the log10 bounds, as
 * tuning.optimise sizes it: popsize * n_gains members, a Latin hypercube start with the
 * thesis' gains as its first member, maxiter generations after the first.
 * `evaluate(points)` scores a list of gain dictionaries (may be async, e.g. on workers)
 * and returns their {cost, ...}; `onProgress(done, total)`; `cancelled()` stops it.
 * Returns {best: {gains, cost, itae, effort}, nfev, history: [best cost per generation]}.
 */
export async function optimise(gainsModel, { maxiter, popsize, seed }, evaluate,
                               onProgress = () => {}, cancelled = () => false) {
  const d = gainsModel.length;
  const np_ = popsize * d;
  const total = (maxiter + 1) * np_;
  const rand = rng(seed);
  const lo = gainsModel.map((g) => g.log_bounds[0]), hi = gainsModel.map((g) => g.log_bounds[1]);
  const toGains = (x) => Object.fromEntries(gainsModel.map((g, j) => [g.name, 10 ** x[j]]));
  // Latin hypercube: one member per stratum of each gain, strata shuffled per gain
  const pop = Array.from({ length: np_ }, () => new Array(d));
  for (let j = 0; j < d; j++) {
    const perm = Array.from({ length: np_ }, (_, i) => i);
    for (let i = np_ - 1; i > 0; i--) {
      const k = Math.floor(rand() * (i + 1));
      [perm[i], perm[k]] = [perm[k], perm[i]];
    }
    for (let i = 0; i < np_; i++) pop[i][j] = lo[j] + (hi[j] - lo[j]) * (perm[i] + rand()) / np_;
  }
  pop[0] = gainsModel.map((g, j) => clip(Math.log10(g.thesis), lo[j], hi[j]));
  let done = 0;
  let gains = pop.map(toGains);
  let scores = await evaluate(gains);
  done += np_;
  onProgress(done, total);
  let best = 0;
  const keep = (i) => ({ gains: gains[i], ...scores[i] });
  for (let i = 1; i < np_; i++) if (scores[i].cost < scores[best].cost) best = i;
  let bestSeen = keep(best);
  const history = [bestSeen.cost];
  for (let gen = 0; gen < maxiter; gen++) {
    if (cancelled()) return null;
    const trial = pop.map((x, i) => {
      let a, b, c;
      do { a = Math.floor(rand() * np_); } while (a === i);
      do { b = Math.floor(rand() * np_); } while (b === i || b === a);
      do { c = Math.floor(rand() * np_); } while (c === i || c === a || c === b);
      const f = 0.5 + 0.5 * rand();                 // dithered mutation, as scipy's default
      const jr = Math.floor(rand() * d);
      return x.map((xj, j) => (j === jr || rand() < 0.7
        ? clip(pop[a][j] + f * (pop[b][j] - pop[c][j]), lo[j], hi[j]) : xj));
    });
    const tGains = trial.map(toGains);
    const tScores = await evaluate(tGains);
    if (cancelled()) return null;
    done += np_;
    onProgress(done, total);
    for (let i = 0; i < np_; i++) {
      if (tScores[i].cost <= scores[i].cost) {
        pop[i] = trial[i];
        gains[i] = tGains[i];
        scores[i] = tScores[i];
        if (tScores[i].cost < bestSeen.cost) bestSeen = { gains: tGains[i], ...tScores[i] };
      }
    }
    history.push(bestSeen.cost);
  }
  return { best: bestSeen, nfev: done, history };
}

/**
 * tuning.ism_guarantee's conditions for ISM gains {lam, k, epsilon} on the page's scenario
 * (g = model.guarantee): the names of those that fail (empty: guaranteed).
 */
export function ismGuaranteeFailed(g, gains) {
  const { k, epsilon } = gains;
  const failed = [];
  if (!(k > g.v_max)) failed.push("k > v_max");
  ["sigma", "phi"].forEach((ch, j) => { if (!(k > Math.abs(g.leader_term[j]))) failed.push(`k > |(L u_l)_${ch}|`); });
  // chapter 3-2's region (thesis.ch3_claims.ism_region): sigma_min = sigma_d - 2 max(eps, |e0|)
  const sigmaMin = g.sigma_d - 2 * Math.max(epsilon, Math.abs(g.e0));
  const region = [];
  if (!(k > g.v_max)) region.push("k > v_max");
  if (!(sigmaMin > 0)) {
    region.push("sigma_min > 0", "k > v_max/sigma_min + omega_max", "k/epsilon > 2 g");
  } else {
    if (!(k > g.v_max / sigmaMin + g.omega_max)) region.push("k > v_max/sigma_min + omega_max");
    const gb = g.v_max * Math.sqrt(1 + sigmaMin ** -4);
    if (!(k / epsilon > 2 * gb)) region.push("k/epsilon > 2 g");
  }
  for (const n of region) if (!failed.includes(n)) failed.push(n);
  return failed;
}
