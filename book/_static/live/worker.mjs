// Runs the formation engine off the page's main thread, so that no slider position can
// freeze the page: a run that takes too long is cut off by terminating this worker.
//
// Message in:  {id, spec, budgetMs}     (spec: the scenario JSON, the TOML schema)
// Message out: {id, ok: true, result, ms, stages} or {id, ok: false, error: {kind, time,
//              robot, reason, message}, partial?, ms, stages}.  The result's signals travel
//              as transferred Float64Arrays (no copy); stages: the milliseconds of each
//              stage (validate, kernel, collect, metrics, pack) and `posted`, the absolute
//              time of the reply (performance.timeOrigin + now), for the transfer's share.
import { simulate } from "./engine/index.mjs";
import { packResult, errorInfo, SIGNALS } from "./common.mjs";
import { numpyNoise } from "./nprandom.mjs";

const now = () => performance.timeOrigin + performance.now();

self.onmessage = async (event) => {
  const { id, spec, budgetMs } = event.data;
  const t0 = performance.now();
  const stages = {};
  // only what the panel draws or tests is copied out of the kernel's output
  const options = { signals: SIGNALS, timings: stages };
  // Off the main thread a long run freezes nothing: the engine's own budget (meant for
  // runs on the page's thread) is raised to the panel's limit.
  if (budgetMs) options.timeBudgetMs = budgetMs;
  try {
    // a reader's scenario with [noise]: numpy's draws for its seed (tables loaded once)
    if (spec && spec.noise != null) options.noise = await numpyNoise();
    const raw = simulate(spec, options);
    const t1 = performance.now();
    const { result, buffers } = packResult(raw);
    const ms = performance.now() - t0;
    stages.pack = performance.now() - t1;
    stages.posted = now();
    self.postMessage({ id, ok: true, result, ms, stages }, buffers);
  } catch (err) {
    const ms = performance.now() - t0;
    // a stopped run carries its valid part: the panel draws it under the message
    if (err && err.partial && err.partial.t && err.partial.t.length > 1) {
      const { result, buffers } = packResult(err.partial);
      stages.posted = now();
      self.postMessage({ id, ok: false, error: errorInfo(err), partial: result, ms, stages },
                       buffers);
    } else {
      stages.posted = now();
      self.postMessage({ id, ok: false, error: errorInfo(err), ms, stages });
    }
  }
};
