// Live panels of the static book: sliders that re-simulate a formation in the reader's
// browser (no kernel, no network). The contract (DOM and engine) is documented in the
// book's page "Live panels" (book/live-panels.md); in short:
//
//   <div class="fl-live" data-scenario=NAME data-followers="F1 F2" data-spec=JSON
//        data-model=JSON data-thesis=JSON>          (written by book/_ext/live_panels.py)
//
// data-model is formation_lib.interactive.params.panel_spec(): the sliders (key, label, range, step)
// and, for each, the bindings that write its value into the scenario JSON (applyValues,
// the same mapping as Python's build_scenario). The panel keeps the scenario it shows in
// data-spec, its metric cells carry data-metric="FOLLOWER/separation/ISE" and data-value
// (JSON: full precision, null when not defined), and every finished redraw raises the
// event "fl-live-render" on the panel and increments its data-renders.
import uPlot from "../vendor/uplot/uPlot.esm.js";
import { robotStyle } from "../fl-style.mjs";
import { aheadValues, applyValues, decimationIndices, el, errorInfo, errorLine, formatNumber, pick,
         wrapAngle, packResult, SIGNALS, valueText } from "./common.mjs";
import { aheadCount, ReaderPace } from "./ahead.mjs";
import { AheadPool } from "./pool.mjs";
import { caveatOfSpec } from "./engine/resolution.mjs";
import { DEFAULT_TOLERANCE, bearingBandReference } from "./engine/metrics.mjs";

const METRIC_KEYS = ["ISE", "ITSE", "IAE", "ITAE", "convergence_time", "final_error"];
const METRIC_HEAD = { ISE: "ISE", ITSE: "ITSE", IAE: "IAE", ITAE: "ITAE",
                      convergence_time: "t_c (s)", final_error: "final" };
const ERRORS = [["separation", "σ", "m"], ["bearing", "φ", "rad"]];
const GROUPS = ["controller", "formation", "leader", "initial pose"];
/** Computing time a run may take in the worker before the engine cuts it off (with a message). */
const RUN_BUDGET_MS = 20000;
/** A worker that has not answered after this long is terminated (the last resort). */
const RUN_LIMIT_MS = RUN_BUDGET_MS + 10000;
/** Runs computed ahead per settled move, at most: a step either way, then a page step. */
const AHEAD_RUNS = 4;
/** A run computed ahead that takes longer is dropped (the reader may never ask for it). */
const AHEAD_BUDGET_MS = 3000;
/**
 * A move has settled when no run was asked for this long (ms): then the next moves are
 * computed ahead. A drag asks every frame, and a run computed ahead would only be stopped
 * (and its worker, replaced, starts cold); a reader's keyboard steps come 150-250 ms apart.
 */
const AHEAD_SETTLE_MS = 50;
/** Runs computed ahead kept per panel, and the bytes of their signals. */
const AHEAD_KEEP = { entries: 8, bytes: 32e6 };
/** The keys that move a range input (a press of one is a keyboard step). */
const STEP_KEYS = new Set(["ArrowRight", "ArrowLeft", "ArrowUp", "ArrowDown", "PageUp", "PageDown",
                           "Home", "End"]);

// ---------------------------------------------------------------- engine runner

let engineModule = null;
async function mainThreadEngine() {
  engineModule ??= await import("./engine/index.mjs");
  return engineModule;
}

/** Workers a run may be split across: one per core, at least two. */
const WORKERS = Math.max(2, Math.min(8, Math.floor(globalThis.navigator?.hardwareConcurrency || 2)));

/**
 * Runs specs in Web Workers, one run at a time; of each panel's waiting requests only the
 * newest is kept (an older one is dropped), and the panels' waiting requests run in the
 * order they came. A run whose robots are independent given the leader is split across
 * the workers (split.mjs: each runs the leader and some of its subtrees, and the replies
 * merge into the whole run's, bit for bit); any other runs whole in the first. Such a run
 * also goes through its panel's part cache (split.mjs' PartCache): the subtrees whose
 * inputs are those of the panel's last completed run are taken from it, and only the
 * others run (a follower's gain slider: its subtree). While nothing waits, the runs of the
 * next keyboard moves of the slider in use are computed ahead in workers of their own
 * (AheadPool), as many as the reader's pace leaves time for and none for a reader whose
 * moves they do not foresee (ahead.mjs), and kept per panel (split.mjs' ResultCache); a
 * move whose scenario is kept is shown from it (book/live-panels.md, "Runs computed
 * ahead"). Falls back to the main thread where module workers are missing.
 */
class Runner {
  constructor() {
    this.workers = [];
    this.busy = null;     // {id, resolve, timer, plan, replies, left, later, metrics}
    this.waiting = new Map();   // owner (a panel) -> {spec, resolve}, oldest first
    this.asked = 0;             // performance.now() of the newest request
    this.seq = 0;
    this.useWorker = typeof Worker !== "undefined";
    this.split = null;    // split.mjs, once loaded (runs wait for it; whole if it fails)
    this.parts = WORKERS; // the most parts of a run (1: every run whole; the benchmark's other mode)
    this.cacheOn = true;  // false: every subtree runs (and no cache is read or written)
    this.caches = new Map();   // owner -> its PartCache (the last completed run)
    // runs computed ahead (the next keyboard moves of the slider in use): none for a reader
    // who asked for reduced data
    this.aheadOn = !globalThis.navigator?.connection?.saveData;
    this.results = new Map();  // owner -> its ResultCache (runs computed ahead)
    this.ahead = null;         // AheadPool: workers of their own; a real run starts nothing more there
    this.hinted = null;        // the panel whose slider is in use (focus, last move, hover)
    this.aheadSoon = false;
    this.aheadStats = { runs: 0, hits: 0, preempted: 0, overlapped: 0, beside: 0 };
    this.readers = new Map();  // owner -> its ReaderPace (pace, run times, back-off)
    this.aheadPaceMs = null;   // the reader's pace, fixed (setAhead; tests), or null: measured
    globalThis.document?.addEventListener?.("visibilitychange", () => {
      if (document.visibilityState === "hidden") this.ahead?.preempt();
      else this._aheadLater();
    });
    this.loading = import("./split.mjs").then((m) => { this.split = m; }, () => {})
      .finally(() => { this.loading = null; this._pump(); });
  }

  _spawn(k) {
    if (this.workers[k]) return this.workers[k];
    try {
      const w = new Worker(new URL("./worker.mjs", import.meta.url), { type: "module" });
      w.onmessage = (e) => this._reply(k, e.data);
      w.onerror = (e) => {
        e.preventDefault?.();
        this._fail({ kind: "error", message: `the simulation worker failed: ${e.message || "load error"}` });
      };
      this.workers[k] = w;
    } catch (err) {
      if (k === 0) this.useWorker = false;
      return null;
    }
    return this.workers[k];
  }

  /**
   * Resolves with {ok, result | error, ms}; a request superseded while waiting by a newer
   * one of the same `owner` resolves null (another panel's request never supersedes it).
   */
  run(spec, owner = null) {
    this.asked = performance.now();
    if (owner) this._landed(owner, spec);
    return new Promise((resolve) => {
      this.waiting.get(owner)?.resolve(null);
      this.waiting.delete(owner);
      this.waiting.set(owner, { spec, resolve });
      this._pump();
    });
  }

  /** The parts of a run of `spec`: [null] (whole) or split.mjs' plan's robot groups. */
  _plan(spec) {
    let plan = null;
    try {
      plan = this.split?.splitPlan(spec, this.parts, SIGNALS) ?? null;
    } catch {
      plan = null;
    }
    // every part needs its own worker: with fewer, the run stays whole
    if (plan && !plan.groups.every((_g, k) => this._spawn(k))) plan = null;
    return plan;
  }

  /**
   * The run of `spec` through `owner`'s part cache: {cache, plan} (PartCache's plan; every
   * part with its own worker), or {cache, plan: null}, a run that is not split (the cache is
   * cleared: it is kept only across runs it planned), or null with the cache off or one part.
   */
  _cached(spec, owner) {
    if (!this.cacheOn || this.parts < 2 || !this.split) return null;
    if (!this.caches.has(owner)) this.caches.set(owner, new this.split.PartCache());
    const cache = this.caches.get(owner);
    let plan = null;
    try {
      plan = cache.plan(spec, this.parts, SIGNALS);
    } catch {
      plan = null;
    }
    if (plan && !plan.groups.every((_g, k) => this._spawn(k))) plan = null;
    if (!plan) cache.clear();
    return { cache, plan };
  }

  _pump() {
    if (this.busy || this.loading || !this.waiting.size) return;
    const [owner, { spec, resolve }] = this.waiting.entries().next().value;
    this.waiting.delete(owner);
    const id = ++this.seq;
    const hit = this._computedAhead(spec, owner);
    if (hit) {
      // computed ahead: the same engine run as a real one, shown at once
      this.busy = { id, resolve, timer: null, plan: null, replies: [], left: 0, later: null,
                    metrics: [] };
      this._keep(owner, hit);
      this.aheadStats.hits += 1;
      this._done({ id, ok: true, result: { ...hit.result }, ms: 0,
                   stages: { parts: 0, cached: hit.cached, ran: hit.ran, ahead: true } });
      return;
    }
    // a real run never waits for one computed ahead: it runs in its own workers at once,
    // nothing more is started ahead (but a keyboard step's next steps, below), and a run
    // ahead computing is stopped where a warm spare can take its place, else it finishes
    // beside this one (pool.mjs' yieldTo)
    const { terminated, computing: overlap } = this.ahead?.yieldTo()
      ?? { terminated: 0, computing: 0 };
    this.aheadStats.preempted += terminated;
    this.aheadStats.overlapped += overlap;
    if (this.useWorker && this._spawn(0)) {
      const cached = this._cached(spec, owner);
      if (cached?.plan && !cached.plan.groups.length) {
        // the scenario of the last completed run: nothing to compute
        this.busy = { id, resolve, timer: null, plan: null, replies: [], left: 0, later: null,
                      metrics: [] };
        this._done({ id, ...cached.cache.merge(cached.plan, []), ms: 0,
                     stages: { parts: 0, cached: cached.plan.cached.length, ran: [] } });
        return;
      }
      const plan = cached?.plan ?? (cached ? null : this._plan(spec));
      const groups = plan ? plan.groups : [null];
      // each worker replies its followers' metrics with its signals (worker.mjs: they take
      // a fraction of a millisecond); a share of them in other workers (`share`) would
      // cost a message more than it saves
      const shares = 1;
      const timer = setTimeout(() => {
        for (const w of this.workers) w?.terminate();
        this.workers = [];
        this._fail({ kind: "timeout", message: `the run took longer than ${RUN_LIMIT_MS / 1000} s and was cut off` });
      }, RUN_LIMIT_MS);
      this.busy = { id, resolve, timer, plan, shares, replies: groups.map(() => null),
                    left: groups.length, later: null, metrics: groups.map(() => null),
                    cache: cached?.cache ?? null, cached: cached?.plan ?? null, overlap,
                    owner };
      groups.forEach((robots, k) => {
        const job = { id, spec, budgetMs: RUN_BUDGET_MS };
        if (robots) job.robots = robots;
        if (shares > 1) job.share = [0, shares];
        this.workers[k].postMessage(job);
      });
      // a keyboard step's run that leaves a core idle: its next steps start there at once
      // (waiting for this run and the settling would leave a slow run's next step no time)
      if (owner?.keyed && owner === this.hinted && groups.length < WORKERS) {
        this._computeAhead({ beside: WORKERS - groups.length });
      }
      return;
    }
    this.busy = { id, resolve, timer: null, plan: null, replies: [null], left: 1, later: null,
                   metrics: [null] };
    Promise.all([mainThreadEngine(), spec?.noise != null ? import("./nprandom.mjs").then((m) => m.numpyNoise()) : null]).then(([engine, noise]) => {
      const t0 = performance.now();
      try {
        const { result } = packResult(engine.simulate(spec, noise ? { signals: SIGNALS, noise } : { signals: SIGNALS }));
        this._done({ id, ok: true, result, ms: performance.now() - t0 });
      } catch (err) {
        const partial = err?.partial?.t?.length > 1 ? packResult(err.partial).result : null;
        this._done({ id, ok: false, error: errorInfo(err), partial, ms: performance.now() - t0 });
      }
    }, (err) => this._fail({ kind: "error", message: `the engine did not load: ${err.message}` }));
  }

  /**
   * A message of worker k (part k of the busy run). Its signals first: once every part's
   * are in, the run's promise resolves with them merged, and `metrics`, a promise of the
   * merged metrics, which the parts compute while the page draws; the run ends with them.
   */
  _reply(k, msg) {
    const busy = this.busy;
    if (!busy || msg.id !== busy.id) return;
    if (msg.phase === "metrics") {
      // a part's metrics may come before another part's signals
      if (!busy.metrics[k]) {
        busy.metrics[k] = msg;
        this._metricsIn();
      }
      return;
    }
    if (busy.replies[k]) return;
    busy.replies[k] = msg;
    if (--busy.left > 0) return;
    let reply = msg;
    if (busy.plan) {
      // the run took as long as its slowest part: each stage's longest, the last reply's post
      const stages = {};
      for (const r of busy.replies) {
        for (const [key, v] of Object.entries(r.stages ?? {})) stages[key] = Math.max(stages[key] ?? v, v);
      }
      stages.parts = busy.replies.length;
      stages.overlap = busy.overlap;
      stages.cached = busy.cached?.cached.length ?? 0;
      stages.ran = busy.plan.groups.flatMap((g) => g.slice(1)).sort((a, b) => a - b)
        .map((i) => busy.plan.names[i]);
      const merged = busy.cached ? busy.cache.merge(busy.cached, busy.replies)
        : this.split.mergeReplies(busy.plan, busy.replies);
      reply = { id: busy.id, ...merged, ms: Math.max(...busy.replies.map((r) => r.ms)), stages };
    } else {
      const robots = (reply.ok ? reply.result : reply.partial)?.robots;
      reply.stages = { ...reply.stages, ran: robots ? Object.keys(robots).slice(1) : [],
                       overlap: busy.overlap };
    }
    // a refusal, not a run that stopped, empties the cache
    if (!reply.ok && reply.error.kind !== "diverged") busy.cache?.clear();
    if (reply.ok && reply.result.metrics !== null && busy.cached) {
      try {
        busy.cache.store(busy.cached, reply.result, reply.result.metrics);
      } catch {
        busy.cache.clear();    // a run it cannot keep: the next runs every subtree
      }
    }
    reply.received = performance.timeOrigin + performance.now();
    if (reply.ok && reply.result.metrics === null) {
      busy.result = reply.result;
      busy.names = Object.keys(reply.result.robots);
      if (busy.shares > 1) this._shareMetrics(reply.result);
      reply.metrics = new Promise((resolve) => { busy.later = { resolve }; });
      busy.resolve(reply);
      this._metricsIn();
      return;
    }
    this._done(reply);
  }

  /**
   * The metrics of followers j, j + m, ... (m shares) to worker j, for each j >= 1 that has
   * any: the first worker computes share 0 itself (runInTwo). The signals are copied to
   * the worker (the page draws them meanwhile).
   */
  _shareMetrics(result) {
    const busy = this.busy;
    const followers = Object.keys(result.robots).slice(1);
    busy.metrics = [null];
    for (let j = 1; j < busy.shares && j < followers.length; j++) {
      const robots = {};
      const desired = {};
      for (let i = j; i < followers.length; i += busy.shares) {
        const { e_sigma, e_phi } = result.robots[followers[i]];
        robots[followers[i]] = { e_sigma, e_phi };
        desired[followers[i]] = result.desired[followers[i]];
      }
      busy.metrics.push(null);
      this.workers[j].postMessage({ id: busy.id, phase: "metrics", part: { t: result.t, robots, desired } });
    }
  }

  /** Once the signals are out and every part's metrics are in: the metrics, merged. */
  _metricsIn() {
    const busy = this.busy;
    if (!busy.later || busy.metrics.some((m) => !m)) return;
    const failed = busy.metrics.find((m) => m.error);
    const stages = { metrics: Math.max(...busy.metrics.map((m) => m.stages.metrics)) };
    // each follower's from the share that computed it, in the run's order
    const order = { names: busy.plan?.names ?? busy.names };
    const parts = busy.metrics.map((m) => m.metrics);
    let metrics = null;
    if (failed) busy.cache?.clear();
    else if (busy.cached) {
      metrics = busy.cache.mergeMetrics(busy.cached, parts);
      try {
        busy.cache.store(busy.cached, busy.result, metrics);
      } catch {
        busy.cache.clear();    // a run it cannot keep: the next runs every subtree
      }
    } else {
      metrics = parts.length === 1 ? parts[0] : this.split.mergeMetrics(order, parts);
    }
    busy.later.resolve(failed ? { error: failed.error, stages } : { metrics, stages });
    this._finish();
  }

  /** The busy run is over: clear it, start the next (or, idle, compute ahead). */
  _finish() {
    clearTimeout(this.busy.timer);
    this.busy = null;
    this._pump();
    if (!this.busy && !this.waiting.size) this._aheadLater(this.hinted?.keyed === true);
  }

  // ------------------------------------------------------------ runs computed ahead

  /** `owner`'s reader: its pace, run times and back-off (ahead.mjs' ReaderPace). */
  _reader(owner) {
    if (!this.readers.has(owner)) this.readers.set(owner, new ReaderPace({ settleMs: AHEAD_SETTLE_MS }));
    return this.readers.get(owner);
  }

  /**
   * A request of `owner` for `spec`: its interval since the panel's last request (the
   * reader's pace), and, the first after the values of the next keyboard moves were
   * predicted, whether it landed on one (the back-off). With computing ahead off, no move
   * counts for the back-off.
   */
  _landed(owner, spec) {
    const reader = this._reader(owner);
    reader.asked(this.asked);
    if (reader.predicted === null) return;
    if (!this.aheadOn || !this.split) {
      reader.predicted = null;
      return;
    }
    let key = null;
    try {
      key = this.split.scenarioKey(spec);
    } catch {
      key = null;     // a scenario without a key lands on nothing predicted
    }
    reader.landed(key, this._computedAhead(spec, owner) !== null);
  }

  /** `owner`'s run of `spec` computed ahead ({result, ran, cached, plan}), or null. */
  _computedAhead(spec, owner) {
    if (!this.aheadOn || !this.cacheOn || !this.split) return null;
    try {
      return this.results.get(owner)?.get(spec) ?? null;
    } catch {
      return null;
    }
  }

  /** The part cache holds the run shown, as after a real run (a run not split: empty). */
  _keep(owner, hit) {
    const cache = this.caches.get(owner);
    if (!cache) return;
    try {
      if (hit.plan) cache.store(hit.plan, hit.result, hit.result.metrics);
      else cache.clear();
    } catch {
      cache.clear();
    }
  }

  /**
   * The panel whose slider a reader is using (focus, the pointer over it); with `compute`
   * false (a move), the runs ahead wait for the move's own run. Only that panel keeps its
   * runs computed ahead: another panel's are forgotten when the reader turns to this one.
   */
  hint(owner, compute = true) {
    if (this.hinted && this.hinted !== owner) this.results.get(this.hinted)?.clear();
    this.hinted = owner;
    if (compute) this._reader(owner).acted(performance.now());
    if (compute && !this.busy && !this.waiting.size) this._aheadLater();
  }

  /**
   * Compute ahead once the page has painted (after the next frame, in a task of its own, so
   * that neither the move shown nor its frame waits for the planning) and the move has
   * settled (AHEAD_SETTLE_MS without a request; with `keyed`, a single key press, not a
   * drag nor a held key: at once); a hidden page draws no frame, and computes nothing ahead.
   */
  _aheadLater(keyed = false) {
    if (this.aheadSoon || typeof requestAnimationFrame === "undefined") return;
    this.aheadSoon = true;
    const settled = () => {
      const left = keyed ? 0 : this.asked + AHEAD_SETTLE_MS - performance.now();
      if (left > 0) {
        setTimeout(settled, left);
        return;
      }
      this.aheadSoon = false;
      this._computeAhead();
    };
    requestAnimationFrame(() => setTimeout(settled, 0));
  }

  /**
   * While no real run waits: the runs of the hinted panel's next keyboard moves
   * (panel.aheadSpecs) that are not kept yet, in its own workers (AheadPool). Nothing for a
   * hidden page, a reader who asked for reduced data (navigator.connection.saveData) or a
   * panel off screen. With `beside` (a count of idle cores), beside the busy run of a
   * keyboard step: on at most that many workers, and no spare warms up after them.
   */
  _computeAhead({ beside = 0 } = {}) {
    const owner = this.hinted;
    if (!this.aheadOn || !this.cacheOn || !this.split || !this.useWorker || !owner) return;
    if ((this.busy && !beside) || this.waiting.size || this.loading) return;
    if (globalThis.document?.visibilityState === "hidden") return;
    if (globalThis.navigator?.connection?.saveData || !owner.onScreen) return;
    // one core fewer than the real runs' workers (the page's thread keeps one), and a warm
    // spare, so that a real run can stop a run ahead and leave a warm worker
    this.ahead ??= new AheadPool(Math.max(1, WORKERS - 1), () => {
      try {
        return new Worker(new URL("./worker.mjs", import.meta.url), { type: "module" });
      } catch {
        return null;
      }
    }, { spares: 1 });
    if (!this.results.has(owner)) this.results.set(owner, new this.split.ResultCache(AHEAD_KEEP));
    const kept = this.results.get(owner);
    const partCache = this.parts >= 2 ? this.caches.get(owner) ?? null : null;
    const jobs = [];
    const reader = this._reader(owner);
    let specs = [];
    try {
      specs = owner.aheadSpecs(AHEAD_RUNS).map((spec) => ({ spec, key: this.split.scenarioKey(spec) }));
    } catch {
      specs = [];
    }
    // the values the next keyboard moves give, computed or not: a move that lands on
    // none counts towards the back-off, one that lands on one ends it (none predicted, for
    // a reader's own scenario or a control without steps: no move counts)
    reader.predicted = specs.length ? new Set(specs.map((s) => s.key)) : null;
    if (reader.off) {
      this.ahead.drop();
      return;
    }
    // as many as finish well before the reader's next move is likely (ahead.mjs)
    const now = performance.now();
    const count = aheadCount({ paceMs: this.aheadPaceMs ?? reader.pace(),
                               sinceMs: Math.max(0, now - (reader.lastAct ?? now)),
                               runMs: reader.runMs(),
                               parallel: beside ? Math.min(beside, this.ahead.size) : this.ahead.size,
                               most: AHEAD_RUNS });
    if (count === 0) {
      // none would finish in time: nothing starts, not even a spare's warm-up
      this.ahead.drop();
      return;
    }
    for (const { spec, key } of specs) {
      if (jobs.length >= count) break;
      let ahead;
      try {
        if (kept.has(spec)) continue;     // kept already: it costs nothing
        ahead = this.split.aheadPlan(partCache, spec, SIGNALS);
      } catch {
        continue;
      }
      const { plan, cache } = ahead;
      if (plan && !plan.groups.length) continue;    // the last run's: the part cache has it
      const message = { spec, budgetMs: AHEAD_BUDGET_MS };
      if (plan) message.robots = plan.groups[0];
      jobs.push({ key, message,
                  done: (reply) => this._aheadDone(owner, kept, spec, plan, cache, reply) });
    }
    if (beside && jobs.length) this.aheadStats.beside += jobs.length;
    this.ahead.submit(jobs, { warm: !beside });
  }

  /** A run computed ahead is in: kept when it completed (signals and metrics), else dropped. */
  _aheadDone(owner, kept, spec, plan, cache, reply) {
    if (Number.isFinite(reply?.ms)) this._reader(owner).ran(reply.ms);
    if (!reply?.ok) return;
    try {
      const merged = plan ? cache.merge(plan, [reply]) : { ok: true, result: reply.result };
      if (!merged.ok || !merged.result.metrics) return;
      const ran = plan
        ? plan.groups.flatMap((g) => g.slice(1)).sort((a, b) => a - b).map((i) => plan.names[i])
        : Object.keys(merged.result.robots).slice(1);
      kept.set(spec, { result: merged.result, ran, cached: plan?.cached.length ?? 0, plan });
      this.aheadStats.runs += 1;
    } catch {
      // a reply it cannot merge is not kept: the move runs as any other
    }
  }

  _done(msg) {
    const busy = this.busy;
    if (!busy || msg.id !== busy.id) return;
    // when the reply arrived (absolute time, as the worker's stages.posted): the transfer's share
    msg.received ??= performance.timeOrigin + performance.now();
    if (busy.owner && msg.ms > 0) this._reader(busy.owner).ran(msg.ms);
    busy.resolve(msg);
    this._finish();
  }

  _fail(error) {
    const busy = this.busy;
    if (!busy) return;
    busy.cache?.clear();
    const info = { time: null, robot: null, reason: null, ...error };
    if (busy.later) {
      // the signals are shown already: the metrics that never came say why
      busy.later.resolve({ error: info, stages: {} });
      this._finish();
      return;
    }
    this._done({ id: busy.id, ok: false, error: info, ms: 0 });
  }
}

const runner = new Runner();

// ---------------------------------------------------------------- small DOM helpers

function decimals(step) {
  for (let d = 0; d < 7; d++) if (Math.abs(Math.round(step * 10 ** d) - step * 10 ** d) < 1e-9) return d;
  return 6;
}

// ---------------------------------------------------------------- figures (uPlot)

const AXIS = { stroke: "#222", grid: { stroke: "rgba(0,0,0,0.09)", width: 1 },
               ticks: { stroke: "rgba(0,0,0,0.25)", width: 1, size: 4 }, size: 36,
               font: "11px sans-serif", labelFont: "11px sans-serif", labelSize: 16 };

function timeChart(title, ylabel, zeroLine) {
  return {
    title, ylabel, zeroLine,
    // bands(): the convergence bands [{color, width}] drawn on an error chart, or null
    opts: (width, series, bands = () => null) => ({
      width, height: Math.max(150, Math.round(width * 0.55)),
      title, legend: { show: false }, cursor: { drag: { x: false, y: false }, points: { show: false } },
      scales: { x: { time: false } },
      axes: [{ ...AXIS, label: "t (s)" }, { ...AXIS, label: ylabel, size: 48 }],
      series: [{}, ...series],
      hooks: zeroLine ? { drawAxes: [(u) => { drawZero(u); drawBands(u, bands()); }] } : {},
    }),
  };
}

function drawZero(u) {
  const y = u.valToPos(0, "y", true);
  if (!Number.isFinite(y) || y < u.bbox.top || y > u.bbox.top + u.bbox.height) return;
  const ctx = u.ctx;
  ctx.save();
  ctx.strokeStyle = "#808080";
  ctx.lineWidth = 0.6 * devicePixelRatio;
  ctx.beginPath();
  ctx.moveTo(u.bbox.left, y);
  ctx.lineTo(u.bbox.left + u.bbox.width, y);
  ctx.stroke();
  ctx.restore();
}

/**
 * The convergence band of each follower (thesis Table 4.1's ±0.66 % of the desired value,
 * the band of t_c in the table): dashed lines at ±width in the follower's colour.
 */
function drawBands(u, bands) {
  if (!bands) return;
  const ctx = u.ctx;
  ctx.save();
  ctx.lineWidth = 1 * devicePixelRatio;
  ctx.setLineDash([4 * devicePixelRatio, 3 * devicePixelRatio]);
  for (const { color, width } of bands) {
    for (const y of [width, -width]) {
      const py = u.valToPos(y, "y", true);
      if (!Number.isFinite(py) || py < u.bbox.top || py > u.bbox.top + u.bbox.height) continue;
      ctx.strokeStyle = color;
      ctx.globalAlpha = 0.8;
      ctx.beginPath();
      ctx.moveTo(u.bbox.left, py);
      ctx.lineTo(u.bbox.left + u.bbox.width, py);
      ctx.stroke();
    }
  }
  ctx.restore();
}

/**
 * Path builder for x-y curves (uPlot's own builders decimate per pixel column, which
 * assumes x increases): every point that moves at least one device pixel is joined.
 * Positions as uPlot's valToPos(v, key, true) gives them on these linear scales, computed
 * here: a call per sample was most of a redraw.
 */
function xyPath(u, seriesIdx) {
  const [xs, ys] = u.data[seriesIdx];
  const stroke = new Path2D();
  const { left, top, width, height } = u.bbox;
  const x0 = u.scales.x.min, y0 = u.scales.y.min;
  const kx = width / (u.scales.x.max - x0), ky = height / (u.scales.y.max - y0);
  let lx = NaN, ly = NaN;
  for (let i = 0; i < xs.length; i++) {
    const X = left + (xs[i] - x0) * kx, Y = top + height - (ys[i] - y0) * ky;
    if (!Number.isFinite(X) || !Number.isFinite(Y)) { lx = NaN; continue; }
    if (Number.isNaN(lx)) stroke.moveTo(X, Y);
    else if (Math.abs(X - lx) + Math.abs(Y - ly) < 1 && i < xs.length - 1) continue;
    else stroke.lineTo(X, Y);
    lx = X; ly = Y;
  }
  return { stroke, fill: null, clip: null, band: null, gaps: null, flags: 0 };
}

/** Bounds of every robot's path, widened on the short side to equal scales in the box. */
function equalBounds(paths, box) {
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const [xs, ys] of paths) {
    for (let i = 0; i < xs.length; i++) {
      const x = xs[i], y = ys[i];
      if (x < x0) x0 = x; if (x > x1) x1 = x;
      if (y < y0) y0 = y; if (y > y1) y1 = y;
    }
  }
  if (!Number.isFinite(x0) || !Number.isFinite(y0)) return [[-1, 1], [-1, 1]];
  const pad = 0.05 * Math.max(x1 - x0, y1 - y0, 1e-3);
  x0 -= pad; x1 += pad; y0 -= pad; y1 += pad;
  const ratio = box.height / Math.max(box.width, 1);
  const sx = Math.max(x1 - x0, 1e-6), sy = Math.max(y1 - y0, 1e-6);
  if (sy / sx < ratio) { const e = (ratio * sx - sy) / 2; y0 -= e; y1 += e; }
  else { const e = (sy / ratio - sx) / 2; x0 -= e; x1 += e; }
  return [[x0, x1], [y0, y1]];
}

class Figures {
  constructor(root) {
    this.root = root;
    this.legend = el("div", { class: "fl-live-legend", "aria-hidden": "true" });
    this.pathBox = el("div", { class: "fl-live-fig fl-live-paths", role: "img",
                               "aria-label": "paths of the leader and the followers" });
    this.vBox = el("div", { class: "fl-live-fig", role: "img", "aria-label": "linear and angular velocities" });
    this.eBox = el("div", { class: "fl-live-fig", role: "img",
                            "aria-label": "bearing and separation errors, with each follower's "
                              + "convergence band as dashed lines" });
    const pct = formatNumber(100 * DEFAULT_TOLERANCE, 2);
    this.bandNote = el("p", { class: "fl-live-band-note",
                              text: `Dashed lines on the error plots: the convergence band, ±${pct} % `
                                + "of each follower's desired value (where t_c in the table starts)." });
    root.append(this.legend, el("div", { class: "fl-live-figs" }, this.pathBox, this.vBox, this.eBox,
                                this.bandNote));
    this.bands = null;
    this.specs = [
      [this.vBox, timeChart("(a) linear velocity", "v (m/s)", false), "v", true],
      [this.vBox, timeChart("(b) angular velocity", "omega (rad/s)", false), "omega", true],
      [this.eBox, timeChart("(a) bearing error", "bearing error (rad)", true), "e_phi", false],
      [this.eBox, timeChart("(b) separation error", "separation error (m)", true), "e_sigma", false],
    ];
    this.charts = [];
    this.full = null;
    this.decimate = true;   // false: every sample to uPlot (benchmarks/bench_live_panels.py)
    this.path = null;
    this.names = null;
    this.draws = 0;
    this.resize = new ResizeObserver(() => this._resize());
    this.resize.observe(root);
  }

  _width(box, n) {
    const w = box.clientWidth || this.root.clientWidth || 600;
    // two charts side by side when there is room, stacked on a phone
    return n === 2 && w >= 520 ? Math.floor((w - 12) / 2) : Math.floor(w);
  }

  _resize() {
    if (!this.charts.length) return;
    const pw = this._width(this.pathBox, 1);
    this.path?.setSize({ width: pw, height: Math.round(Math.min(pw * 0.75, 520)) });
    this.charts.forEach((c, i) => {
      const box = this.specs[i][0];
      const w = this._width(box, 2);
      c.setSize({ width: w, height: Math.max(150, Math.round(w * 0.55)) });
    });
    // the samples kept for drawing depend on the plot's width, which uPlot applies in a
    // microtask: choose them again after it
    queueMicrotask(() => this.charts.forEach((_c, i) => { if (this.full?.[i]) this._setChart(i); }));
  }

  /**
   * Chart i's full series (this.full[i]: [t, ...rows]), given to uPlot as the samples that
   * draw the same at its plot width (decimationIndices: every pixel column's first, last,
   * lowest and highest sample of each curve). uPlot would visit every sample on each draw.
   */
  _setChart(i) {
    const chart = this.charts[i];
    const [t, ...rows] = this.full[i];
    const columns = Math.max(1, Math.round(chart.bbox?.width || chart.width * devicePixelRatio || 600));
    const idx = this.decimate ? decimationIndices(t, rows, columns) : t;
    chart.setData(idx.length === t.length ? [t, ...rows] : [pick(t, idx), ...rows.map((r) => pick(r, idx))]);
  }

  _build(names) {
    for (const c of this.charts) c.destroy();
    this.path?.destroy();
    this.pathBox.textContent = "";
    this.vBox.textContent = "";
    this.eBox.textContent = "";
    this.charts = [];
    this.full = null;
    this.names = names;
    // one style table with the matplotlib figures (formation_lib.plotting.ROBOT_STYLES)
    const styles = names.map((n, k) => robotStyle(n, Math.max(0, k - 1)));
    const colors = styles.map((st) => st.color);
    const dashes = styles.map((st) => (st.dash.length ? st.dash : undefined));
    this.legend.textContent = "";
    names.forEach((n, k) => {
      const line = !dashes[k] ? "solid" : dashes[k][0] <= 2 ? "dotted" : "dashed";
      this.legend.append(el("span", { class: "fl-live-key" },
        el("i", { style: `border-top: 2px ${line} ${colors[k]}` }), n));
    });
    for (const [box, spec, sig, withLeader] of this.specs) {
      const series = names.map((n, k) => ({ label: n, stroke: colors[k], width: 1,
                                            dash: dashes[k],
                                            points: { show: false }, spanGaps: false }))
                          .filter((_s, k) => withLeader || k > 0);
      const data = [[0, 1], ...series.map(() => [0, 0])];
      const bands = () => this.bands?.[sig] ?? null;
      this.charts.push(new uPlot(spec.opts(this._width(box, 2), series, bands), data, box));
    }
    const pw = this._width(this.pathBox, 1);
    const self = this;
    this.pathData = null;
    this.path = new uPlot({
      mode: 2, width: pw, height: Math.round(Math.min(pw * 0.75, 520)),
      legend: { show: false }, cursor: { drag: { x: false, y: false }, points: { show: false } },
      scales: {
        x: { time: false, range: (u) => self._pathRange(u)[0] },
        y: { range: (u) => self._pathRange(u)[1] },
      },
      axes: [{ ...AXIS, label: "x (m)" }, { ...AXIS, label: "y (m)", size: 44 }],
      series: [{}, ...names.map((n, k) => ({ label: n, stroke: colors[k], width: k === 0 ? 1.4 : 1.1,
                                             dash: dashes[k],
                                             paths: xyPath,
                                             points: { show: false }, facets: [{ scale: "x", auto: true }, { scale: "y", auto: true }] }))],
      hooks: { draw: [(u) => self._glyphs(u)] },
    }, [null, ...names.map(() => [[0], [0]])], this.pathBox);
  }

  _pathRange(u) {
    const paths = this.pathData ?? [];
    const box = u.bbox.width ? u.bbox : { width: 4, height: 3 };
    // uPlot asks once per scale: one pass over the paths for both
    const key = this.rangeKey;
    if (key?.paths !== paths || key.width !== box.width || key.height !== box.height) {
      this.rangeKey = { paths, width: box.width, height: box.height, range: equalBounds(paths, box) };
    }
    return this.rangeKey.range;
  }

  _glyphs(u) {
    const g = this.glyphs;
    if (!g) return;
    const ctx = u.ctx;
    const xr = u.scales.x.max - u.scales.x.min;
    // glyph size from the extent of the paths (LiveFigure: span / 40 within [0.06, 0.5] m)
    const size = Math.min(0.5, Math.max(0.06, xr / 40));
    ctx.save();
    for (const { color, poses, last } of g) {
      for (let i = 0; i < poses.length; i++) {
        const [x, y, th] = poses[i];
        const pts = [[1, 0], [-0.7, 0.6], [-0.7, -0.6]].map(([a, b]) => [
          u.valToPos(x + size * (a * Math.cos(th) - b * Math.sin(th)), "x", true),
          u.valToPos(y + size * (a * Math.sin(th) + b * Math.cos(th)), "y", true)]);
        ctx.beginPath();
        ctx.moveTo(...pts[0]); ctx.lineTo(...pts[1]); ctx.lineTo(...pts[2]); ctx.closePath();
        ctx.globalAlpha = i === poses.length - 1 && last ? 0.7 : 0.4;
        ctx.fillStyle = color;
        ctx.fill();
        ctx.globalAlpha = 0.9;
        ctx.strokeStyle = color;
        ctx.lineWidth = 0.8 * devicePixelRatio;
        ctx.stroke();
      }
    }
    ctx.restore();
  }

  /** Draw a run: `result` (packed engine result), `spec` (for sigma_d, phi_d of the followers). */
  draw(result, spec) {
    const names = ["leader", ...spec.followers.map((f) => f.name)].filter((n) => result.robots[n]);
    if (!this.names || this.names.join("\u0000") !== names.join("\u0000")) this._build(names);
    const t = result.t;
    const sig = {};
    for (const [k, n] of names.entries()) {
      const r = result.robots[n];
      sig[n] = { v: r.v, omega: r.omega };
      if (k > 0 && r.e_sigma && r.e_phi) {
        // the engine's own errors: sigma_d - sigma, wrap(phi_d - phi), as computed below
        sig[n].e_sigma = r.e_sigma;
        sig[n].e_phi = r.e_phi;
      } else if (k > 0) {
        const f = spec.followers.find((ff) => ff.name === n);
        const es = new Float64Array(t.length), ep = new Float64Array(t.length);
        for (let i = 0; i < t.length; i++) {
          es[i] = f.sigma_d - r.sigma[i];
          ep[i] = wrapAngle(f.phi_d - r.phi[i]);
        }
        sig[n].e_sigma = es;
        sig[n].e_phi = ep;
      }
    }
    // the band of "desired" mode (metrics.convergence_time): tol |sigma_d|, tol phi_d in [0, 2 pi)
    this.bands = { e_sigma: [], e_phi: [] };
    for (const [k, n] of names.entries()) {
      const f = k > 0 ? spec.followers.find((ff) => ff.name === n) : null;
      if (!f) continue;
      const color = robotStyle(n, k - 1).color;
      this.bands.e_sigma.push({ color, width: DEFAULT_TOLERANCE * Math.abs(f.sigma_d) });
      this.bands.e_phi.push({ color, width: DEFAULT_TOLERANCE * bearingBandReference(f.phi_d) });
    }
    this.full = this.charts.map((_chart, i) => {
      const [, , key, withLeader] = this.specs[i];
      return [t, ...names.filter((_n, k) => withLeader || k > 0).map((n) => sig[n][key])];
    });
    this.charts.forEach((_chart, i) => this._setChart(i));
    // glyphs every 2 s and at the end, as LiveFigure(glyph_every=2)
    const dt = t.length > 1 ? t[1] - t[0] : 1;
    const every = Math.max(1, Math.round(2.0 / dt));
    this.glyphs = names.map((n, k) => {
      const r = result.robots[n];
      const poses = [];
      for (let i = 0; i < t.length; i += every) poses.push([r.x[i], r.y[i], r.theta[i]]);
      const j = t.length - 1;
      if (j % every) poses.push([r.x[j], r.y[j], r.theta[j]]);
      return { color: robotStyle(n, Math.max(0, k - 1)).color, poses, last: true };
    });
    this.pathData = names.map((n) => [result.robots[n].x, result.robots[n].y]);
    this.path.setData([null, ...this.pathData]);
    this.draws += 1;
  }

  clear() {
    if (!this.names) return;
    this.full = null;
    this.glyphs = null;
    this.pathData = this.names.map(() => [[], []]);
    this.path.setData([null, ...this.pathData]);
    this.charts.forEach((c, i) => {
      const n = this.names.filter((_n, k) => this.specs[i][3] || k > 0).length;
      c.setData([[], ...Array.from({ length: n }, () => [])]);
    });
  }
}

// ---------------------------------------------------------------- metrics table

function metricsTable(targets, followers, thesis) {
  const table = el("table", { class: "fl-live-metrics" });
  const head1 = el("tr", {}, el("th", { rowspan: 2, scope: "col", text: "follower" }));
  const head2 = el("tr");
  for (const [err, sym, unit] of ERRORS) {
    head1.append(el("th", { colspan: METRIC_KEYS.length, scope: "colgroup",
                            text: `${err} error e_${sym} (${unit})` }));
    for (const k of METRIC_KEYS) head2.append(el("th", { scope: "col", text: METRIC_HEAD[k] }));
  }
  const body = el("tbody");
  const tables = thesis?.tables ?? {};
  for (const name of followers) {
    const row = el("tr", { class: targets.includes(name) ? "fl-live-target" : null },
                   el("th", { scope: "row", text: name }));
    for (const [err] of ERRORS) {
      for (const k of METRIC_KEYS) {
        row.append(el("td", { "data-metric": `${name}/${err}/${k}`, "data-value": "null", text: "…" }));
      }
    }
    body.append(row);
    const ref = thesis?.values?.[name];
    if (ref) {
      const nums = [...new Set(Object.values(tables))].join(", ");
      const trow = el("tr", { class: "fl-live-thesis" },
                      el("th", { scope: "row", text: `thesis (Table ${nums})` }));
      for (const [err] of ERRORS) {
        for (const k of METRIC_KEYS) {
          const v = ref[err]?.[k];
          trow.append(el("td", { "data-thesis": `${name}/${err}/${k}`,
                                 text: v === undefined ? "" : formatNumber(v) }));
        }
      }
      body.append(trow);
    }
  }
  table.append(el("thead", {}, head1, head2), body);
  table.append(el("caption", { text: "Indices over the whole run; t_c: time after which the error "
    + "stays within ±0.66 % of the desired value (—: not within the run); final: error at the end." }));
  return table;
}

// ---------------------------------------------------------------- the panel

class LivePanel {
  constructor(root) {
    this.root = root;
    this.base = JSON.parse(root.dataset.spec);
    this.model = JSON.parse(root.dataset.model);
    this.thesis = root.dataset.thesis ? JSON.parse(root.dataset.thesis) : null;
    this.values = {};
    this.inputs = new Map();
    this.renders = 0;
    this.scheduled = false;
    this.inFlight = 0;
    this.pendingSince = null;
    root.dataset.renders = "0";
    root.dataset.state = "idle";
    root.textContent = "";
    this.custom = null;   // a reader's own scenario (dropped, pasted or loaded), or null
    this.keyed = false;   // the last move was a single key press (runs ahead start at once)
    // the slider whose next moves are computed ahead: the focused one, else the one moved
    // last, else the one under the pointer; and each slider's last direction (+1, -1)
    this.focusKey = null;
    this.lastKey = null;
    this.hoverKey = null;
    this.direction = {};
    this.onScreen = typeof IntersectionObserver === "undefined";
    this._buildControls();
    this.status = el("p", { class: "fl-live-status", role: "status", "aria-live": "polite" });
    this.figures = new Figures(el("div", { class: "fl-live-figures" }));
    const followers = this.base.followers.map((f) => f.name);
    this.table = metricsTable(this.model.targets, followers, this.thesis);
    this.tableBox = el("div", { class: "fl-live-table" }, this.table);
    root.append(this.controls, this._buildScenarioBox(), this.status, this.figures.root,
                this.tableBox);
    this.root.flLive = this;
    if (!this.onScreen) {
      // nothing is computed ahead for a panel off screen
      this.seen = new IntersectionObserver((entries) => {
        this.onScreen = entries[entries.length - 1].isIntersecting;
        if (this.onScreen && runner.hinted === this) runner.hint(this);
        else if (!this.onScreen && runner.hinted === this) runner.ahead?.drop();
      });
      this.seen.observe(root);
    }
    this._queue(null);
  }

  /**
   * The scenarios of the next keyboard moves of the slider in use (common.mjs'
   * aheadValues: a step either way, then a page step), the likeliest first, at most `count`;
   * none for a reader's own scenario.
   */
  aheadSpecs(count) {
    const key = this.focusKey ?? this.lastKey ?? this.hoverKey;
    const control = key && this.model.controls.find((c) => c.key === key);
    if (this.custom || !control || control.kind !== "float") return [];
    const value = Number(this.inputs.get(key).value);
    const out = [];
    for (const v of aheadValues(control, value, this.direction[key] ?? 1, count)) {
      try {
        out.push(applyValues(this.base, this.model, { ...this.values, [key]: v }));
      } catch {
        // a value the bindings refuse is not computed ahead (its move says why)
      }
    }
    return out;
  }

  _buildControls() {
    const title = this.root.dataset.title;
    const form = el("form", { class: "fl-live-controls", "aria-label": `controls of ${title}` });
    form.addEventListener("submit", (e) => e.preventDefault());
    const fieldsets = {};
    for (const g of GROUPS) {
      fieldsets[g] = el("fieldset", { class: "fl-live-group-" + g.replace(" ", "-"),
                                      "data-group": g,
                                      "data-followers": g === "leader" ? null : this.model.targets.join(" ") },
                        el("legend", { text: g === "leader" ? "leader" : `${g} (${this.model.targets.join(", ")})` }));
    }
    for (const c of this.model.controls) {
      const id = `fl-${Math.random().toString(36).slice(2, 9)}`;
      let input, readout = null;
      if (c.kind === "float") {
        input = el("input", { type: "range", id, name: c.key, min: c.min, max: c.max, step: c.step,
                              value: c.value, "data-key": c.key,
                              "aria-valuetext": valueText(c.label, c.value.toFixed(decimals(c.step)), c.unit) });
        readout = el("output", { for: id, text: c.value.toFixed(decimals(c.step)) });
        input.addEventListener("input", () => this._changed(c, Number(input.value), input, readout));
        input.addEventListener("focus", () => { this.focusKey = c.key; runner.hint(this); });
        input.addEventListener("blur", () => { if (this.focusKey === c.key) this.focusKey = null; });
        input.addEventListener("pointerenter", () => { this.hoverKey = c.key; runner.hint(this); });
        // a single press of a key that steps the slider (a held key repeats like a drag)
        input.addEventListener("keydown", (e) => { this.keyed = STEP_KEYS.has(e.key) && !e.repeat; });
        input.addEventListener("pointerdown", () => { this.keyed = false; });
      } else {
        input = el("select", { id, name: c.key, "data-key": c.key });
        for (const o of c.options) input.append(el("option", { value: o, text: o, selected: o === c.value }));
        input.addEventListener("change", () => this._changed(c, input.value, input, null));
      }
      // the unit and a one-line meaning are printed, not hidden in a tooltip (phones have none)
      const unitShown = c.unit && !/\(.*\)$/.test(c.label);  // "φ_d (°)" already says it
      const label = el("label", { for: id, text: c.label },
                       unitShown ? el("span", { class: "fl-live-unit", text: ` (${c.unit})` }) : "");
      const help = c.help ? el("span", { class: "fl-live-help", id: `${id}-help`, text: c.help }) : null;
      if (help) input.setAttribute("aria-describedby", help.id);
      fieldsets[c.group]?.append(el("div", { class: "fl-live-control" }, label, input, readout, help));
      this.inputs.set(c.key, input);
    }
    const reset = el("button", { type: "button", class: "fl-live-reset", text: "reset to the thesis' values" });
    reset.addEventListener("click", () => this.reset());
    form.append(...GROUPS.map((g) => fieldsets[g]).filter((f) => f.children.length > 1), reset);
    this.controls = form;
  }

  /**
   * "Your own scenario": load a TOML or JSON file (or drop it on the panel), paste one, or
   * export the scenario shown as a JSON file that python -m formation_lib runs.
   */
  _buildScenarioBox() {
    const id = `fl-${Math.random().toString(36).slice(2, 9)}`;
    const file = el("input", { type: "file", id, name: "scenario-file", accept: ".toml,.json,application/json,text/plain" });
    file.addEventListener("change", async () => {
      if (file.files?.[0]) this.loadScenarioText(await file.files[0].text(), file.files[0].name);
      file.value = "";
    });
    const text = el("textarea", { name: "scenario-text", rows: 3, id: `${id}-t`,
                                  placeholder: "paste a scenario (TOML or JSON)" });
    const run = el("button", { type: "button", name: "scenario-run", class: "fl-live-reset", text: "run the pasted scenario" });
    run.addEventListener("click", () => this.loadScenarioText(text.value, "pasted"));
    const exp = el("button", { type: "button", name: "scenario-export", class: "fl-live-reset", text: "export this scenario (JSON)" });
    exp.addEventListener("click", () => this.exportScenario());
    this.backButton = el("button", { type: "button", name: "scenario-back", class: "fl-live-reset", hidden: true,
                                     text: "back to the panel's scenario" });
    this.backButton.addEventListener("click", () => this.useScenario(null));
    const box = el("details", { class: "fl-live-own" },
                   el("summary", { text: "your own scenario: load, drop, paste or export a TOML/JSON file" }),
                   el("div", { class: "fl-live-control" }, el("label", { for: id, text: "file" }), file),
                   el("div", { class: "fl-live-control" }, el("label", { for: `${id}-t`, text: "text" }), text),
                   el("div", { class: "fl-live-buttons" }, run, exp, this.backButton));
    // a file dropped anywhere on the panel
    this.root.addEventListener("dragover", (e) => { e.preventDefault(); });
    this.root.addEventListener("drop", async (e) => {
      const f = e.dataTransfer?.files?.[0];
      if (!f) return;
      e.preventDefault();
      this.loadScenarioText(await f.text(), f.name);
    });
    return box;
  }

  /**
   * Parse a scenario (TOML, or JSON when it starts with "{") and run it in place of the
   * panel's: the engine validates it by the rules of Python's load_scenario, and a refusal
   * names the field and its range. Returns a promise resolved after the redraw.
   */
  async loadScenarioText(text, source = "pasted") {
    let spec;
    try {
      if (/^\s*\{/.test(text)) spec = JSON.parse(text);
      else spec = (await import("../vendor/smol-toml/index.js")).parse(text);
    } catch (err) {
      this._show({ ok: false, error: { kind: "invalid", time: null, robot: null, reason: null,
                                       message: `${source}: not a scenario file (${err.message})` }, ms: 0 },
                 null, null, 0);
      return;
    }
    this.useScenario(spec, source);
  }

  /** Run `spec` (a scenario JSON) instead of the panel's own; null goes back to the panel's. */
  useScenario(spec, source = "") {
    this.custom = spec;
    this.root.dataset.source = spec ? source : "panel";
    this.backButton.hidden = !spec;
    for (const fs of this.controls.querySelectorAll("fieldset")) fs.disabled = Boolean(spec);
    const followers = (spec && Array.isArray(spec.followers) ? spec.followers : this.base.followers)
      .map((f) => String(f?.name ?? "?"));
    this.table = metricsTable(spec ? followers : this.model.targets, followers, spec ? null : this.thesis);
    this.tableBox.replaceChildren(this.table);
    this._queue(performance.now());       // the figures rebuild themselves for new robots
  }

  /** Download the scenario shown as JSON (python -m formation_lib metrics FILE runs it). */
  exportScenario() {
    const spec = JSON.parse(this.root.dataset.spec);
    const blob = new Blob([JSON.stringify(spec, null, 2) + "\n"], { type: "application/json" });
    const a = el("a", { href: URL.createObjectURL(blob), download: `${spec.name || "scenario"}.json` });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
  }

  _changed(control, value, input, readout) {
    const before = this.values[control.key] ?? control.value;
    if (control.kind === "float" && value !== before) this.direction[control.key] = Math.sign(value - before);
    this.lastKey = control.key;
    if (control.kind !== "float") this.keyed = false;   // a dropdown's change is no step
    runner.hint(this, false);
    this.values[control.key] = value;
    if (readout) readout.textContent = Number(value).toFixed(decimals(control.step));
    if (input.type === "range") {
      input.setAttribute("aria-valuetext",
                         valueText(control.label, Number(value).toFixed(decimals(control.step)), control.unit));
    }
    this._queue(performance.now());
  }

  /** Back to the scenario's own values (one redraw). */
  reset() {
    this.values = {};
    this.keyed = false;
    for (const c of this.model.controls) {
      const input = this.inputs.get(c.key);
      input.value = String(c.value);
      const out = input.parentElement.querySelector("output");
      if (out) out.textContent = Number(c.value).toFixed(decimals(c.step));
      if (input.type === "range") input.setAttribute("aria-valuetext", valueText(c.label, Number(c.value).toFixed(decimals(c.step)), c.unit));
    }
    this._queue(performance.now());
  }

  /** Set one control programmatically (as a reader would), then redraw. */
  set(key, value) {
    const c = this.model.controls.find((cc) => cc.key === key);
    if (!c) throw new RangeError(`no control ${key}`);
    const input = this.inputs.get(key);
    input.value = String(value);
    input.dispatchEvent(new Event(c.kind === "float" ? "input" : "change", { bubbles: true }));
  }

  // A move starts its run at once (a microtask: after the input's own handlers), not at the
  // next frame; moves that come while a run is computing are coalesced by the runner, which
  // keeps only the newest waiting request.
  _queue(since) {
    if (since !== null && this.pendingSince === null) this.pendingSince = since;
    if (this.scheduled) return;
    this.scheduled = true;
    queueMicrotask(() => {
      this.scheduled = false;
      this._run();
    });
  }

  /** True when nothing is scheduled or running: what is shown is the current values'. */
  idle() {
    return !this.scheduled && this.inFlight === 0;
  }

  async _run() {
    const since = this.pendingSince;
    this.pendingSince = null;
    let spec;
    try {
      spec = this.custom ?? applyValues(this.base, this.model, this.values);
    } catch (err) {
      this._show({ ok: false, error: errorInfo(err), ms: 0 }, null, since, 0);
      return;
    }
    this.root.dataset.state = "busy";
    this.inFlight += 1;
    const t0 = performance.now();
    const waited = since === null ? null : t0 - since;
    try {
      const msg = await runner.run(spec, this);
      if (msg === null) return;          // superseded by a newer request
      msg.waited = waited;
      await this._show(msg, spec, since, performance.now() - t0);
    } finally {
      this.inFlight -= 1;
    }
  }

  async _show(msg, spec, since, roundTrip) {
    const t0 = performance.now();
    if (spec) this.root.dataset.spec = JSON.stringify(spec);
    let line;
    let tFig = t0;
    let metricsWait = null;
    let metricsMs = null;
    if (msg.ok) {
      this.figures.draw(msg.result, spec);
      tFig = performance.now();
      // the workers compute the metrics while uPlot draws (its microtasks run in this wait)
      if (msg.metrics) {
        const later = await msg.metrics;
        metricsWait = performance.now() - tFig;
        metricsMs = later.stages?.metrics ?? null;
        if (later.error) msg = { ...msg, ok: false, error: later.error, partial: null };
        else msg.result.metrics = later.metrics;
      }
    }
    const tDom = performance.now();
    if (msg.ok) {
      this._metrics(msg.result.metrics);
      const warn = [this._formationWarning(msg.result, spec), this._resolutionWarning(spec)]
        .filter(Boolean).join("; ");
      const n = msg.result.t.length;
      line = warn ? `run completed; ${warn}` : `run completed: ${this._summary(msg.result.metrics)} (${n} samples)`;
      this.status.className = "fl-live-status " + (warn ? "fl-live-warn" : "fl-live-ok");
      this.root.dataset.state = "ok";
    } else if (metricsWait !== null) {
      // the run's figures stand; its metrics failed
      this._metrics(null);
      line = errorLine(msg.error);
      this.status.className = "fl-live-status fl-live-error";
      this.root.dataset.state = "error";
      this.root.dataset.error = JSON.stringify(msg.error);
    } else {
      if (msg.partial && spec) this.figures.draw(msg.partial, spec);
      else this.figures.clear();
      this._metrics(null);
      line = errorLine(msg.error);
      this.status.className = "fl-live-status fl-live-error";
      this.root.dataset.state = "error";
      this.root.dataset.error = JSON.stringify(msg.error);
    }
    if (msg.ok) delete this.root.dataset.error;
    this.status.textContent = line;
    const now = performance.now();
    this.renders += 1;
    // stages of this redraw (ms), for benchmarks/bench_live_panels.py: the workers' own
    // (validate, kernel, collect, pack; of a split run, each stage's longest part), the
    // reply's transfer, the figures, the wait for the metrics (computed by the workers
    // meanwhile, while uPlot's canvas work runs in microtasks) and the table and status
    const st = msg.stages ?? {};
    const stages = { validate: st.validate ?? null, kernel: st.kernel ?? null,
                     collect: st.collect ?? null, metrics: metricsMs ?? st.metrics ?? null,
                     metricsWait, pack: st.pack ?? null, parts: st.parts ?? 1,
                     cached: st.cached ?? 0, ran: st.ran ?? null, ahead: st.ahead ?? false,
                     overlap: st.overlap ?? 0,
                     transfer: st.posted && msg.received ? msg.received - st.posted : null,
                     figures: tFig - t0, dom: now - tDom };
    stages.wait = msg.waited ?? null;
    const timings = { engine: msg.ms, roundTrip, draw: now - t0,
                      inputToDraw: since === null ? null : now - since, stages };
    this.lastTimings = timings;
    this.root.dataset.renders = String(this.renders);
    // the followers this run computed (the others came from the part cache)
    if (stages.ran) this.root.dataset.ran = stages.ran.join(" ");
    else delete this.root.dataset.ran;
    this.root.dispatchEvent(new CustomEvent("fl-live-render", { detail: { renders: this.renders, ok: msg.ok, timings } }));
  }

  _metrics(metrics) {
    for (const td of this.table.querySelectorAll("td[data-metric]")) {
      const [name, err, key] = td.dataset.metric.split("/");
      const v = metrics?.[name]?.[err]?.[key];
      const ok = typeof v === "number" && Number.isFinite(v);
      td.dataset.value = ok ? JSON.stringify(v) : "null";
      td.textContent = ok ? formatNumber(v) : "—";
    }
  }

  /**
   * The metrics in one short phrase for the polite live region: the slowest target follower's
   * settling times and final errors (the whole table is a Tab away).
   */
  _summary(metrics) {
    const names = this.custom ? Object.keys(metrics ?? {}) : this.model.targets;
    let worst = null;
    for (const name of names) {
      const m = metrics?.[name];
      if (!m) continue;
      const t = Math.max(m.separation?.convergence_time ?? Infinity, m.bearing?.convergence_time ?? Infinity);
      if (worst === null || t > worst.t) worst = { name, t, m };
    }
    if (!worst) return "no follower metrics";
    const tc = (e) => (Number.isFinite(e?.convergence_time) ? `${formatNumber(e.convergence_time, 3)} s` : "not within the run");
    const { name, m } = worst;
    return `${name} settles in ${tc(m.separation)} (separation) and ${tc(m.bearing)} (bearing), `
      + `ITAE ${formatNumber(m.separation?.ITAE, 3)} and ${formatNumber(m.bearing?.ITAE, 3)}`;
  }

  /** formation_lib.resolution's caveat for a scenario that ran (run_values'); "" if none. */
  _resolutionWarning(spec) {
    try {
      return caveatOfSpec(spec) ?? "";
    } catch (exc) {   // the run was valid, so this is a bug: say so, and keep the panel
      console.error("resolution check failed", exc);
      return "";
    }
  }

  _formationWarning(result, spec) {
    const bad = [];
    const last = result.t.length - 1;
    for (const f of spec.followers) {
      const r = result.robots[f.name];
      if (!r) continue;
      const es = Math.abs(f.sigma_d - r.sigma[last]);
      const ep = Math.abs(wrapAngle(f.phi_d - r.phi[last]));
      if (es > 0.5 * f.sigma_d || ep > 0.5) {
        bad.push(`${f.name} (final errors ${formatNumber(es, 3)} m, ${formatNumber(ep, 3)} rad)`);
      }
    }
    return bad.length ? `the formation is not kept: ${bad.join(", ")}` : "";
  }
}

// ---------------------------------------------------------------- tabs, start-up

function setupTabs(group) {
  const tabs = [...group.querySelectorAll(":scope > .fl-live-tabs > [role=tab]")];
  const panes = [...group.querySelectorAll(":scope > [role=tabpanel]")];
  const select = (i, focus) => {
    tabs.forEach((t, j) => {
      t.setAttribute("aria-selected", String(i === j));
      t.tabIndex = i === j ? 0 : -1;
      panes[j].hidden = i !== j;
    });
    if (focus) tabs[i].focus();
    panes[i].querySelectorAll(".fl-live").forEach(start);
  };
  tabs.forEach((t, i) => {
    t.tabIndex = i === 0 ? 0 : -1;
    t.addEventListener("click", () => select(i, false));
    t.addEventListener("keydown", (e) => {
      const k = { ArrowRight: 1, ArrowLeft: -1 }[e.key];
      if (k) { e.preventDefault(); select((i + k + tabs.length) % tabs.length, true); }
      if (e.key === "Home") { e.preventDefault(); select(0, true); }
      if (e.key === "End") { e.preventDefault(); select(tabs.length - 1, true); }
    });
  });
}

function start(root) {
  if (root.flLive || root.closest("[hidden]")) return;
  try {
    new LivePanel(root);
  } catch (err) {
    root.textContent = `This live panel could not start: ${err.message}`;
    root.dataset.state = "error";
  }
}

function startAll() {
  document.querySelectorAll(".fl-live-group").forEach(setupTabs);
  // the target of a page's "jump to the panel" link: its first panel
  const first = document.querySelector(".fl-live-group, .fl-live");
  if (first && !document.getElementById("live-panel")) first.id = "live-panel";
  // panels start when they come near the viewport (a page with many costs nothing up front)
  const io = typeof IntersectionObserver !== "undefined" ? new IntersectionObserver((entries) => {
    for (const e of entries) if (e.isIntersecting) { io.unobserve(e.target); start(e.target); }
  }, { rootMargin: "400px" }) : null;
  document.querySelectorAll(".fl-live").forEach((p) => (io ? io.observe(p) : start(p)));
  const widgets = document.querySelectorAll(".fl-live-widget");
  if (widgets.length) {
    import("./widgets.mjs").then((m) => widgets.forEach((w) => m.mountWidget(w)), (err) => {
      widgets.forEach((w) => { w.textContent = `This live widget could not start: ${err.message}`; });
    });
  }
}

globalThis.formationLive = Object.assign(globalThis.formationLive ?? {}, {
  applyValues,
  /** Start every panel now (tests and embedding pages that do not scroll). */
  startAll: () => document.querySelectorAll(".fl-live").forEach(start),
  start,
  /** At most `n` workers per run from now on (1: whole runs only); for benchmarks. */
  setRunParts: (n) => {
    if (!Number.isInteger(n) || n < 1) throw new RangeError(`n must be an integer >= 1 (workers), got ${n}`);
    runner.parts = Math.min(n, WORKERS);
  },
  /**
   * The part cache on (the default) or off: off, every subtree of every run is computed
   * and no cache is read or written (the caches are kept for when it is on again); for
   * benchmarks.
   */
  setPartCache: (on) => {
    if (typeof on !== "boolean") throw new TypeError(`on must be true or false, got ${on}`);
    runner.cacheOn = on;
  },
  /**
   * Computing ahead on (the default, unless navigator.connection.saveData) or off: off,
   * nothing more is computed ahead, nothing is served from what was and no move counts for
   * the back-off; for benchmarks. With the part cache off nothing is computed ahead either.
   * `paceMs`: the reader's pace taken as this (ms between settled moves; Infinity: every
   * run ahead fits, 0: none does) instead of measured (null, the default); tests set it so
   * that their verdict does not depend on the machine's speed.
   */
  setAhead: (on, { paceMs = null } = {}) => {
    if (typeof on !== "boolean") throw new TypeError(`on must be true or false, got ${on}`);
    if (paceMs !== null && !(paceMs >= 0)) {
      throw new RangeError(`paceMs must be null (measured) or >= 0 (ms), got ${paceMs}`);
    }
    runner.aheadOn = on;
    runner.aheadPaceMs = paceMs;
    if (!on) runner.ahead?.drop();
    // not a reader's act: the time since the last one still counts against the pace
    else if (runner.hinted && !runner.busy && !runner.waiting.size) runner._aheadLater();
  },
  /** Whether the panel `el` keeps a run computed ahead of the scenario `spec`; for tests. */
  aheadHas: (el, spec) => runner.results.get(el.flLive)?.has(spec) ?? false,
  /** Forget every run computed ahead (runs computing go on); for benchmarks and tests. */
  clearAhead: () => runner.results.forEach((c) => c.clear()),
  /**
   * {runs, hits, preempted, overlapped, beside, running, idle, backedOff, backOffs, paceMs,
   * runMs}: runs computed ahead and kept, moves served from them, runs ahead stopped by a
   * real run, runs ahead left computing beside a real run, runs ahead a key press started
   * beside its own run, runs computing now, whether nothing is
   * computing or about to be (a spare's warm-up counts), and of the panel in use: whether
   * it has backed off, how often it did, its reader's pace and its run time estimate (ms);
   * for tests and benchmarks.
   */
  aheadState: () => {
    const reader = runner.hinted ? runner.readers.get(runner.hinted) : null;
    return { ...runner.aheadStats, running: runner.ahead?.running ?? 0,
             idle: !runner.aheadSoon && !(runner.ahead?.running) && !runner.busy
               && !runner.waiting.size,
             backedOff: reader?.off ?? false, backOffs: reader?.backOffs ?? 0,
             paceMs: reader ? reader.pace() : null, runMs: reader?.runMs() ?? null };
  },
});
mainThreadEngine().then((engine) => {
  globalThis.formationLive.simulate ??= engine.simulate;
}, () => {});

if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", startAll);
else startAll();
