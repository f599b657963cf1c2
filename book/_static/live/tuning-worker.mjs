// A tuning explorer's Web Worker: scores gain vectors off the page's thread.
// Message in: {id, model, controller, effort, weight, items: [{name: value}, ...] (gains)};
// out: {id, results: [{itae, effort, ok, cost}, ...]}; with `curves: true`, results
// [[t, |P_f - P_d|] per gain vector] (the figure's signals). See pool.mjs.
import { simulate } from "./engine/index.mjs";
import { positionError } from "./explorers.mjs";
import { score, tuningSpec } from "./tuning-compute.mjs";

function curve(model, controller, gains) {
  const spec = tuningSpec(model, controller, gains);
  let result;
  try {
    result = simulate(spec, { metrics: false, recordEvery: model.record_every });
  } catch (err) {
    if (!(err && err.partial)) return [new Float64Array(0), new Float64Array(0)];
    result = err.partial;
  }
  return [result.t, positionError(result.robots[spec.followers[0].name])];
}

self.onmessage = (event) => {
  const { id, model, controller, effort, weight, items: gains, curves } = event.data;
  try {
    if (curves) {
      self.postMessage({ id, results: gains.map((g) => curve(model, controller, g)) });
      return;
    }
    self.postMessage({ id, results: gains.map((g) => score(model, controller, g, effort, weight)) });
  } catch (err) {
    self.postMessage({ id, error: String(err && err.message || err) });
  }
};
