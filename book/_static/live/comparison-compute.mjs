// Chapter 5.2's fair comparison without the DOM: the Monte Carlo of
// formation_lib.studies._twins_internal.comparison_study run in the browser. Its scenarios
// are montecarlo.sample_scenarios' (the same operations on the uniform draws Python made,
// which the page carries per seed), each follower simulated on its own
// (montecarlo.single_follower), with the measurement noise of realism.Noise.draw drawn
// from numpy's stream (nprandom.mjs); the metrics are montecarlo.result_metrics'
// ITAE_position and tv_omega, their medians MonteCarloResult.summary's.
import { simulate } from "./engine/index.mjs";
import { noiseFrom, realismMetrics } from "./explorers.mjs";

export const COMPARISON_METRICS = ["ITAE_position", "tv_omega"];

/** The settings' {base data, uncertainty, seed's draws}: refuses values off the page's grid. */
function setup(model, values) {
  const rate = Number.parseInt(values.rate_hz, 10);
  const u = model.uncertainty[String(values.scale)] ?? model.uncertainty[values.scale.toFixed(1)]
    ?? model.uncertainty[String(Number(values.scale))];
  if (!u) throw new RangeError(`scale must be one of ${Object.keys(model.uncertainty).join(", ")}, got ${values.scale}`);
  const draws = model.draws[String(values.seed)];
  if (!draws) throw new RangeError(`seed must be one of ${Object.keys(model.draws).join(", ")}, got ${values.seed}`);
  const unc = { ...u };
  if (!rate) { unc.noise_position_std = 0.0; unc.noise_heading_std = 0.0; }
  const data = structuredClone(model.base);
  if (values.limits) data.limits = { ...model.limits };
  if (rate) data.sampling = { rate, delay: 0.0 };
  return { data, unc, draws };
}

/** montecarlo.sample_scenarios' scenario of run b (a dictionary of the TOML schema). */
export function runSpec(model, values, b) {
  const { data, unc: u, draws: raw } = setup(model, values);
  const dx = u.position_spread * raw.pos[b][0], dy = u.position_spread * raw.pos[b][1];
  const dth = u.heading_spread * raw.head[b];
  const cRel = u.c_model_spread * raw.c[b];
  const vb = u.v_bias_spread * raw.vb[b], wb = u.omega_bias_spread * raw.wb[b];
  const va = u.v_amplitude * raw.va[b], wa = u.omega_amplitude * raw.wa[b];
  const [fLo, fHi] = u.frequency;
  const freq = fLo + (fHi - fLo) * raw.f[b];
  const disturbed = [u.v_bias_spread, u.omega_bias_spread, u.v_amplitude, u.omega_amplitude].some((x) => x > 0);
  const noisy = u.noise_position_std > 0 || u.noise_heading_std > 0;
  const d = { ...data, name: `${data.name}-mc${b}` };
  d.followers = data.followers.map((f) => {
    const g = { ...f };
    const [x, y, th] = g.pose;
    g.pose = [x + dx, y + dy, th + dth];
    if (u.c_model_spread > 0) g.c_model = (g.c ?? data.c) * (1.0 + cRel);
    if (disturbed) {
      g.disturbance = { v_bias: vb, v_amplitude: va, omega_bias: wb, omega_amplitude: wa,
                        frequency: freq };
    }
    return g;
  });
  if (noisy) {
    d.noise = { position_std: u.noise_position_std, heading_std: u.noise_heading_std,
                seed: raw.noise_seed[b] };
  }
  return d;
}

/** montecarlo.single_follower of a run's scenario. */
export function singleFollower(spec, name) {
  return { ...spec, name: `${spec.name}-${name}`, followers: spec.followers.filter((f) => f.name === name) };
}

/** Noise.draw for run b: numpy's standard_normal from the run's generator start, scaled. */
function noiseDraw(model, values, b) {
  return noiseFrom(model.draws[String(values.seed)].noise[b], model.ziggurat);
}

/**
 * Run b of the study: {follower: {ok, message, ITAE_position, tv_omega}} (NaN metrics for a
 * run that stopped, as batch_metrics).
 */
export function comparisonRun(model, values, b) {
  const spec = runSpec(model, values, b);
  const draw = noiseDraw(model, values, b);
  let cached = null;
  const noise = (n, r, nz) => (cached ??= draw(n, r, nz));   // one draw, every follower's
  const out = {};
  for (const f of spec.followers) {
    const one = singleFollower(spec, f.name);
    let result;
    try {
      result = simulate(one, { metrics: false, recordEvery: model.record_every, noise });
    } catch (err) {
      if (err && (err.kind === "diverged" || err.kind === "budget")) {
        out[f.name] = { ok: false, message: err.message, ITAE_position: NaN, tv_omega: NaN };
        continue;
      }
      throw err;
    }
    const m = realismMetrics(result, f.name, model.half_track);
    out[f.name] = { ok: true, message: "", ITAE_position: m.ITAE_position, tv_omega: m.tv_omega };
  }
  return out;
}

/** np.median of the finite values (NaN when there are none). */
export function median(values) {
  const a = values.filter(Number.isFinite).sort((x, y) => x - y);
  if (!a.length) return NaN;
  const m = a.length >> 1;
  return a.length % 2 ? a[m] : (a[m - 1] + a[m]) / 2;
}

/** The study's summary from its runs: {follower: {metric: median, stopped: count}}. */
export function summarise(followers, runs) {
  const out = {};
  for (const name of followers) {
    out[name] = { stopped: runs.filter((r) => !r[name].ok).length };
    for (const k of COMPARISON_METRICS) out[name][k] = median(runs.map((r) => r[name][k]));
  }
  return out;
}
