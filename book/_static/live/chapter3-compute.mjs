// What chapter 3's controller-page widgets compute for a set of control values (no DOM),
// in the shape study-compute.mjs' compute() returns: {ok, line, values, quantities, series}.
import { formatNumber } from "./common.mjs";
import { bsGainsRun, ismLayerRun, pidErrorResponse, pidRootsQuantities } from "./chapter3.mjs";

const floor = (a, lo) => Float64Array.from(a, (e) => Math.max(Math.abs(e), lo));   // for a log axis
const stopped = (values, message) => ({ ok: false, series: null, values: { ...values }, quantities: {},
                                        line: `the run stopped: ${message}` });

export const CHAPTER3 = {
  "ism-layer"(values, model) {
    const run = ismLayerRun(model.spec, values.k, values.lam, values.epsilon);
    if (!run.result) return stopped(values, run.message);
    const r = run.result.robots[run.spec.followers[0].name].internals;
    const lo = values.epsilon * 1e-3;
    const when = run.entry === null ? "it ends outside the layer" : `in the layer for good at t = ${formatNumber(run.entry, 4)} s`;
    return {
      ok: true, values: { ...values }, spec: run.spec,
      quantities: { entry_time: run.entry, late_band: run.band },
      series: [[run.result.t, floor(r.S_sigma, lo), floor(r.S_phi, lo),
                Float64Array.from(run.result.t, () => values.epsilon)]],
      line: `${when}; max |S| over the last second ${formatNumber(run.band, 3)}`,
    };
  },

  "pid-roots"(values) {
    const q = pidRootsQuantities(values.kp, values.ki, values.kd);
    const { t, e } = pidErrorResponse(values.kp, values.ki, values.kd);
    return {
      ok: true, values: { ...values }, quantities: q, series: [[t, e]],
      line: `slowest root ${formatNumber(q.root_re, 4)} ± ${formatNumber(q.root_im, 4)}j 1/s; `
            + `decay rate ${formatNumber(q.decay_rate, 4)} 1/s`,
    };
  },

  "bs-gains"(values, model) {
    const run = bsGainsRun(model.spec, values.k1, values.k2, values.k3);
    if (!run.result) return stopped(values, run.message);
    const r = run.result.robots[run.spec.followers[0].name].internals;
    const rise = Math.max(run.max_rise, 0);
    return {
      ok: true, values: { ...values }, spec: run.spec,
      quantities: { V0: run.V0, V_end: run.Vend, max_rise: run.max_rise },
      series: [[run.result.t, floor(run.V, run.V0 * 1e-12)], [run.result.t, r.x_fe, r.y_fe]],
      line: `V from ${formatNumber(run.V0, 3)} to ${formatNumber(run.Vend, 3)} m²; largest rise `
            + `${rise.toExponential(1)} m²`,
    };
  },
};
