// What each study widget computes for a set of control values (no DOM): run in the
// widget's Web Worker (study-worker.mjs) or, where module workers are missing, on the
// page. compute(kind, values, model) returns {ok, warn?, line, values, spec?, quantities,
// series: [[t, y, ...], ...] (Float64Arrays) or null}; warn: the run completed with a
// caveat, which its line gives.
import { formatNumber } from "./common.mjs";
import { simulateScalarSMC, ismSampledRun, layerRatio, layerRegime, signBand } from "./sliding.mjs";
import { realismRun, safetyRun, scaleRun } from "./explorers.mjs";
import { CHAPTER3 } from "./chapter3-compute.mjs";
import { caveatOfSpec } from "./engine/resolution.mjs";

const floor = (a) => Float64Array.from(a, (e) => Math.max(e, 1e-6));   // for a log axis

const COMPUTE = {
  "scalar-smc"(values) {
    const rate = 10 ** values.log10_rate;
    const run = simulateScalarSMC({ k: values.k, epsilon: values.epsilon, rate,
                                    disturbance: values.disturbance });
    const q = values.epsilon > 0 ? layerRatio(values.k, values.epsilon, rate) : null;
    const regime = layerRegime(values.k, values.epsilon, rate);
    return {
      ok: true, series: [[run.t, run.s], [run.t, run.u]], values: { ...values, rate },
      quantities: { regime, layer_ratio: q, switches_per_second: run.switches_per_second,
                    band: run.band, sign_band: signBand(values.k, values.disturbance, rate),
                    reaching_time: run.reaching_time },
      line: `predicted: ${regime}; switches per second ${run.switches_per_second.toFixed(1)}, `
            + `max |s| (2nd half) ${run.band.toFixed(4)}`,
    };
  },

  "ism-sampled"(values, model) {
    const rate = values.rate === "continuous" ? null : Number(values.rate);
    const run = ismSampledRun(model.spec, values.epsilon, rate);
    const q = values.epsilon > 0 ? layerRatio(model.spec.followers[0].controller.k, values.epsilon,
                                              rate ?? 1 / model.spec.dt) : null;
    const out = { values: { ...values, rate }, quantities: { regime: run.regime, layer_ratio: q } };
    if (!run.result) return { ...out, series: null, ok: false, line: `the run stopped: ${run.message}` };
    const r = run.result.robots[run.spec.followers[0].name];
    Object.assign(out.quantities, { omega_reversals_per_second: run.omega_reversals_per_second,
                                    S_band: run.S_band });
    return {
      ...out, ok: true,
      series: [[run.result.t, r.omega], [run.result.t, r.internals.S_sigma, r.internals.S_phi]],
      line: `predicted: ${run.regime}; omega reversals per second `
            + `${run.omega_reversals_per_second.toFixed(1)}; max |S| after 2 s ${run.S_band.toFixed(4)}`,
    };
  },

  realism(values, model) {
    const run = realismRun(model.bases, values, model.half_track,
                           { start: model.noise_start, tables: model.ziggurat });
    const r = run.result.robots[run.name];
    const m = run.metrics;
    const quantities = m ? { ITAE_position: m.ITAE_position, tv_omega: m.tv_omega, energy: m.energy } : {};
    const line = m ? `ITAE = ${m.ITAE_position.toFixed(3)} m s², TV(ω) = ${m.tv_omega.toFixed(1)} rad/s, `
                     + `energy = ${m.energy.toFixed(2)} m²/s` : "";
    // explore_realism's caveat: a sampled boundary layer beyond its limit
    const caveat = caveatOfSpec(run.spec);
    const parts = [line, run.message && `the run stopped: ${run.message}`, caveat && `caveat: ${caveat}`];
    return {
      ok: !run.message, warn: Boolean(caveat), values: { ...values }, spec: run.spec, quantities,
      series: [[run.result.t, m ? floor(m.position_error) : new Float64Array(0)], [run.result.t, r.omega]],
      line: parts.filter(Boolean).join("; "),
    };
  },

  safety(values, model) {
    const run = safetyRun(model.bases, model.limits, values);
    const t = run.result.t;
    const names = run.result.followers;
    const line = run.closest === null ? "" : `closest approach ${formatNumber(run.closest, 4)} m`;
    return {
      ok: !run.message, values: { ...values, alpha: 10 ** values.log10_alpha }, spec: run.spec,
      quantities: run.closest === null ? {} : { closest: run.closest },
      series: [[t, run.closestOverTime, Float64Array.from(t, () => values.filtered ? values.d_safe : NaN)],
               [t, ...names.map((n) => floor(run.positionErrors[n]))]],
      line: run.message ? `${line}${line ? "; " : ""}the run stopped: ${run.message}` : line,
    };
  },
};

COMPUTE.scale = (values, model) => {
  const run = scaleRun(model, values);
  const idx = Float64Array.from(run.peaks, (_, i) => i + 1);
  const line = run.closest === null ? "" : `closest approach ${formatNumber(run.closest, 4)} m`;
  return {
    ok: !run.message, values: { ...values }, spec: run.spec,
    quantities: run.closest === null ? {} : { closest: run.closest, peak_first: run.peaks[0],
                                             peak_last: run.peaks[run.peaks.length - 1] },
    series: [[idx, Float64Array.from(run.peaks, (e) => Math.max(e, 1e-5))],
             [run.result.t, run.closestOverTime]],
    line: run.message ? `${line}${line ? "; " : ""}the run stopped: ${run.message}` : line,
  };
};

Object.assign(COMPUTE, CHAPTER3);

export function compute(kind, values, model) {
  const f = COMPUTE[kind];
  if (!f) throw new RangeError(`unknown study widget ${kind}`);
  try {
    return f(values, model);
  } catch (err) {
    return { ok: false, series: null, values: { ...values }, quantities: {},
             line: `cannot run: ${err.message}` };
  }
}
