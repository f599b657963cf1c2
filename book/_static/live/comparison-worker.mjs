// A fair-comparison explorer's Web Worker: runs Monte Carlo runs off the page's thread.
// Message in: {id, model, values, items: [run index, ...]}; out: {id, results: [run, ...]}
// (comparisonRun's {follower: {ok, message, ITAE_position, tv_omega}}). See pool.mjs.
import { comparisonRun } from "./comparison-compute.mjs";

self.onmessage = (event) => {
  const { id, model, values, items } = event.data;
  try {
    self.postMessage({ id, results: items.map((b) => comparisonRun(model, values, b)) });
  } catch (err) {
    self.postMessage({ id, error: String(err && err.message || err) });
  }
};
