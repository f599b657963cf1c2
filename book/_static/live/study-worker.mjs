// A study widget's Web Worker: runs compute() of study-compute.mjs off the page's thread.
// Message in: {id, kind, values, model}; out: {id, out} (the signals transferred).
import { compute } from "./study-compute.mjs";

self.onmessage = (event) => {
  const { id, kind, values, model } = event.data;
  const t0 = performance.now();
  const out = compute(kind, values, model);
  out.ms = performance.now() - t0;
  const buffers = [];
  for (const s of out.series ?? []) {
    for (const a of s) if (a instanceof Float64Array && !buffers.includes(a.buffer)) buffers.push(a.buffer);
  }
  self.postMessage({ id, out }, buffers);
};
