// Runs the formation engine off the page's main thread, so that no slider position can
// freeze the page: a run that takes too long is cut off by terminating this worker. A
// panel keeps several (one per core): a run whose robots are independent given the leader
// is split across them (split.mjs), each worker running some of the robots.
//
// Message in:  {id, spec, budgetMs, robots?, share?}   (spec: the scenario JSON, the TOML
//              schema; robots: the part of the formation to run, split.mjs' plan, else
//              all; share [k, m]: compute the metrics of followers k, k + m, ... only), or
//              {id, phase: "metrics", part}: the metrics of the followers of `part` (t, the
//              followers' signals and desired values of another worker's run)
// Messages out: {id, ok: true, result, ms, stages} (result.metrics: the followers'
//              metrics, or null with a share) or {id, ok: false, error: {kind, time, robot,
//              reason, message}, partial, ms, stages}; with a share, then, of a completed
//              run, {id, phase: "metrics", metrics, stages: {metrics}}, computed while the
//              page draws the signals. The result's signals travel as
//              transferred Float64Arrays (no copy; the worker keeps copies of its metrics'
//              inputs); stages:
//              the milliseconds of each stage (validate, kernel, collect, metrics, pack) and
//              `posted`, the absolute time of the reply (performance.timeOrigin + now),
//              for the transfer's share.
import { simulate } from "./engine/index.mjs";
import { errorInfo, SIGNALS } from "./common.mjs";
import { numpyNoise } from "./nprandom.mjs";
import { metricsOf, runInTwo, runWithMetrics } from "./split.mjs";

const now = () => performance.timeOrigin + performance.now();

/** Another worker's run, this worker's share of its metrics: {id, phase: "metrics", part}. */
function shareOfMetrics({ id, part }) {
  const t0 = performance.now();
  let metrics = null;
  let error = null;
  try {
    metrics = metricsOf(part, Object.keys(part.robots));
  } catch (err) {
    error = errorInfo(err);
  }
  self.postMessage({ id, phase: "metrics", metrics, error, stages: { metrics: performance.now() - t0 } });
}

self.onmessage = async (event) => {
  if (event.data.phase === "metrics") {
    shareOfMetrics(event.data);
    return;
  }
  const { id, spec, budgetMs, robots, share } = event.data;
  const t0 = performance.now();
  const stages = {};
  // only what the panel draws or tests is copied out of the kernel's output
  const options = { signals: SIGNALS, timings: stages, metrics: false };
  // Off the main thread a long run freezes nothing: the engine's own budget (meant for
  // runs on the page's thread) is raised to the panel's limit.
  if (budgetMs) options.timeBudgetMs = budgetMs;
  if (robots) options.robots = robots;
  let reply;
  let ran = t0;
  try {
    // a reader's scenario with [noise]: numpy's draws for its seed (tables loaded once)
    if (spec && spec.noise != null) options.noise = await numpyNoise();
    // a stopped run carries its valid part: the panel draws it under the message
    // share [k, m]: this worker's metrics are those of every m-th follower from the k-th;
    // the page hands the others to other workers
    const mine = share ? (_name, i) => i % share[1] === share[0] : undefined;
    const run = () => {
      try {
        return simulate(spec, options);
      } finally {
        ran = performance.now();
      }
    };
    // without a share, the metrics go with the signals (runWithMetrics sets their stage)
    reply = share ? runInTwo(run, mine) : runWithMetrics(run, stages);
    if (share) delete stages.metrics;
  } catch (err) {
    reply = { message: { ok: false, error: errorInfo(err), partial: null }, buffers: [],
              metrics: null };
  }
  stages.pack = performance.now() - ran - (stages.metrics ?? 0);
  stages.posted = now();
  self.postMessage({ id, ...reply.message, ms: performance.now() - t0, stages }, reply.buffers);
  if (reply.metrics) {
    const t1 = performance.now();
    let metrics = null;
    let error = null;
    try {
      metrics = reply.metrics();
    } catch (err) {
      error = errorInfo(err);
    }
    self.postMessage({ id, phase: "metrics", metrics, error,
                       stages: { metrics: performance.now() - t1 } });
  }
};
