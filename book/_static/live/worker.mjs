// Runs the formation engine off the page's main thread, so that no slider position can
// freeze the page: a run that takes too long is cut off by terminating this worker.
//
// Message in:  {id, spec}               (spec: the scenario JSON, the TOML schema)
// Message out: {id, ok: true, result, ms} or {id, ok: false, error: {kind, time, robot,
//              reason, message}, ms}.  The result's signals travel as transferred
//              Float64Arrays (no copy).
import { simulate } from "./engine/index.mjs";
import { packResult, errorInfo } from "./common.mjs";
import { numpyNoise } from "./nprandom.mjs";

self.onmessage = async (event) => {
  const { id, spec, budgetMs } = event.data;
  const t0 = performance.now();
  try {
    // Off the main thread a long run freezes nothing: the engine's own budget (meant for
    // runs on the page's thread) is raised to the panel's limit.
    const options = budgetMs ? { timeBudgetMs: budgetMs } : {};
    // a reader's scenario with [noise]: numpy's draws for its seed (tables loaded once)
    if (spec && spec.noise != null) options.noise = await numpyNoise();
    const raw = simulate(spec, options);
    const ms = performance.now() - t0;
    const { result, buffers } = packResult(raw);
    self.postMessage({ id, ok: true, result, ms }, buffers);
  } catch (err) {
    const ms = performance.now() - t0;
    // a stopped run carries its valid part: the panel draws it under the message
    if (err && err.partial && err.partial.t && err.partial.t.length > 1) {
      const { result, buffers } = packResult(err.partial);
      self.postMessage({ id, ok: false, error: errorInfo(err), partial: result, ms }, buffers);
    } else {
      self.postMessage({ id, ok: false, error: errorInfo(err), ms });
    }
  }
};
