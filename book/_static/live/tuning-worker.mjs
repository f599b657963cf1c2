// A tuning explorer's Web Worker: scores gain vectors off the page's thread.
// Message in: {id, model, controller, effort, weight, gains: [{name: value}, ...]};
// out: {id, scores: [{itae, effort, ok, cost}, ...]}. With `curves: true` instead:
// {id, curves: [[t, |P_f - P_d|] per gain vector]} (the figure's signals).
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
  const { id, model, controller, effort, weight, gains, curves } = event.data;
  try {
    if (curves) {
      self.postMessage({ id, curves: gains.map((g) => curve(model, controller, g)) });
      return;
    }
    self.postMessage({ id, scores: gains.map((g) => score(model, controller, g, effort, weight)) });
  } catch (err) {
    self.postMessage({ id, error: String(err && err.message || err) });
  }
};
