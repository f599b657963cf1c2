// Web Workers for the study widgets that run when asked (tuning, fair comparison): one per
// core (navigator.hardwareConcurrency), each given a contiguous share of a list of items.
// Protocol: in {id, ...job, items}, out {id, results} (one per item) or {id, error}.
// terminate() stops everything at once (Cancel); the next run starts new workers.
export class Pool {
  /**
   * @param {number} size  workers
   * @param {URL} url  the worker module
   * @param {function} fallback  (job, items) => results, on the page where module workers
   *   are missing
   */
  constructor(size, url, fallback) {
    this.size = size;
    this.url = url;
    this.fallback = fallback;
    this.workers = null;
    this.seq = 0;
    this.pending = new Map();
  }

  _start() {
    if (this.workers !== null) return;
    this.workers = [];
    if (typeof Worker === "undefined") return;
    try {
      for (let i = 0; i < this.size; i++) {
        const w = new Worker(this.url, { type: "module" });
        w.onmessage = (e) => {
          const p = this.pending.get(e.data.id);
          if (!p) return;
          this.pending.delete(e.data.id);
          if (e.data.error) p.reject(new Error(e.data.error));
          else p.resolve(e.data.results);
        };
        w.onerror = (e) => {
          e.preventDefault?.();
          for (const p of this.pending.values()) p.reject(new Error(e.message || "the worker failed"));
          this.pending.clear();
        };
        this.workers.push(w);
      }
    } catch {
      this.workers = [];
    }
  }

  /** The results of `job` on `items`, in order; null when cancelled meanwhile. */
  async run(job, items, onPart = () => {}) {
    this._start();
    if (!this.workers.length) {
      const out = [];
      for (const it of items) { out.push(...this.fallback(job, [it])); onPart(out.length); }
      return out;
    }
    const n = Math.min(this.workers.length, items.length);
    const chunk = Math.ceil(items.length / n);
    const parts = [];
    let done = 0;
    for (let i = 0; i < n; i++) {
      const part = items.slice(i * chunk, (i + 1) * chunk);
      if (!part.length) continue;
      const id = ++this.seq;
      parts.push(new Promise((resolve, reject) => {
        this.pending.set(id, { resolve: (r) => { if (r) { done += r.length; onPart(done); } resolve(r); }, reject });
        this.workers[i].postMessage({ id, ...job, items: part });
      }));
    }
    const out = await Promise.all(parts);
    return out.includes(null) ? null : out.flat();
  }

  terminate() {
    for (const w of this.workers ?? []) w.terminate();
    this.workers = null;
    for (const p of this.pending.values()) p.resolve(null);
    this.pending.clear();
  }
}

/**
 * Web Workers for runs computed ahead (a panel's likely next scenarios), apart from the
 * workers of real runs, so that a reader's input never waits behind one: it runs in its own
 * warm workers at once. At most `size` compute at once; `spares` more are kept warm so that
 * a real run can stop a run ahead (terminate its worker) without leaving only cold workers:
 * a cold worker's first runs take several times a warm one's, and at a reader's pace one
 * that is stopped at every move never warms up. Jobs: {key, message, done}: `message` is
 * posted with an `id`, done(reply) gets the worker's reply (null: the worker failed).
 */
export class AheadPool {
  /**
   * @param {number} size  the most workers computing at once (>= 1)
   * @param {function} spawn  () => a worker ({postMessage, terminate, onmessage, onerror}),
   *   or null where none can start
   * @param {{spares?: number, warmRuns?: number}} [options]  spares: workers kept beyond
   *   `size` (>= 0), warmed with a repeat of the last job while nothing else computes;
   *   warmRuns: the runs after which a worker counts as warm (>= 1)
   */
  constructor(size, spawn, { spares = 0, warmRuns = 3 } = {}) {
    if (!Number.isInteger(size) || size < 1) {
      throw new RangeError(`size must be an integer >= 1 (workers), got ${size}`);
    }
    if (!Number.isInteger(spares) || spares < 0) {
      throw new RangeError(`spares must be an integer >= 0 (workers), got ${spares}`);
    }
    if (!Number.isInteger(warmRuns) || warmRuns < 1) {
      throw new RangeError(`warmRuns must be an integer >= 1 (runs), got ${warmRuns}`);
    }
    this.size = size;
    this.spares = spares;
    this.warmRuns = warmRuns;
    this.spawn = spawn;
    this.slots = Array.from({ length: size + spares }, () => null);  // {worker, job, runs}
    this.queue = [];
    this.last = null;       // the message of the last job answered (a spare's warm-up)
    this.seq = 0;
    this.preempted = 0;     // runs terminated by preempt() and yieldTo(), for benchmarks
    // after drop() and yieldTo(), until the next submit(): no spare warms up either (a
    // warm-up is a run like any other, and would compute beside the move that asked)
    this.held = false;
  }

  /** How many workers are computing now. */
  get running() {
    return this.slots.filter((s) => s?.job).length;
  }

  /** How many workers are warm (warmRuns runs answered). */
  get warm() {
    return this.slots.filter((s) => s && s.runs >= this.warmRuns).length;
  }

  /** Whether the job of `key` is computing now or waiting. */
  pending(key) {
    return this.queue.some((j) => j.key === key) || this.slots.some((s) => s?.job?.key === key);
  }

  /**
   * Compute `jobs` ahead, in order, on the idle workers: they replace the jobs still
   * waiting (not the ones computing); a job whose key is computing or waiting is skipped.
   * With `warm` false (jobs beside a real run), no spare warms up after them until the
   * next submit.
   */
  submit(jobs, { warm = true } = {}) {
    this.queue = [];
    this.held = !warm;
    for (const job of jobs) if (!this.pending(job.key)) this.queue.push(job);
    this._fill();
  }

  /** Slot k's worker, started if it has none; null where none can start. */
  _worker(k) {
    if (this.slots[k]) return this.slots[k];
    const worker = this.spawn();
    if (!worker) return null;
    this.slots[k] = { worker, job: null, runs: 0 };
    worker.onmessage = (e) => this._reply(worker, e.data);
    worker.onerror = (e) => {
      e?.preventDefault?.();
      this._lost(worker);
    };
    return this.slots[k];
  }

  /** The idle slot a job goes to: the warmest worker, else a new one (or -1). */
  _idleSlot(cold) {
    let best = -1;
    this.slots.forEach((s, k) => {
      if (!s || s.job || (cold && s.runs >= this.warmRuns)) return;
      if (best < 0 || s.runs > this.slots[best].runs) best = k;
    });
    if (best >= 0) return best;
    return this.slots.findIndex((s) => !s);     // a new worker (or -1)
  }

  _fill() {
    while (this.running < this.size) {
      let job = this.queue[0];
      let k;
      if (job) {
        k = this._idleSlot(false);
        if (k < 0) return;
        this.queue.shift();
      } else {
        // nothing to compute: warm a spare (a repeat of the last job, its reply dropped)
        if (this.held || !this.spares || !this.last || this.warm >= this.size + this.spares) return;
        k = this._idleSlot(true);
        if (k < 0) return;
        job = { key: null, message: this.last, done: () => {}, warmup: true };
      }
      const slot = this._worker(k);
      if (!slot) { this.queue = []; return; }
      job.id = ++this.seq;
      slot.job = job;
      slot.worker.postMessage({ ...job.message, id: job.id });
    }
  }

  _slotOf(worker) {
    return this.slots.findIndex((s) => s?.worker === worker);
  }

  _reply(worker, data) {
    const k = this._slotOf(worker);
    const job = k >= 0 ? this.slots[k].job : null;
    if (!job || data?.id !== job.id) return;
    this.slots[k].job = null;
    this.slots[k].runs += 1;
    if (!job.warmup) this.last = job.message;
    this._fill();
    job.done(data);
  }

  _lost(worker) {
    const k = this._slotOf(worker);
    if (k < 0) return;
    const job = this.slots[k].job;
    worker.terminate();
    this.slots[k] = null;
    job?.done(null);
  }

  /**
   * Start nothing more until the next submit (a spare's warm-up neither): the waiting jobs
   * are forgotten, the runs computing finish (at most one per worker) and are kept.
   * Returns how many are computing.
   */
  drop() {
    this.queue = [];
    this.held = true;
    return this.running;
  }

  /**
   * What a real run does: start nothing more until the next submit (a spare's warm-up
   * neither), and stop every run computing while a warm
   * worker is idle to take the next jobs (a spare's warm-up, or a run whose worker a warm
   * one replaces); with no warm worker idle, a run finishes beside the real run (stopping
   * it would leave only cold workers, and at every move). Returns {terminated, computing}:
   * the runs stopped, and those left computing.
   */
  yieldTo() {
    this.queue = [];
    this.held = true;
    let terminated = 0;
    this.slots.forEach((s, k) => {
      if (!s?.job) return;
      if (!this.slots.some((o) => o && !o.job && o.runs >= this.warmRuns)) return;
      s.worker.terminate();
      this.slots[k] = null;
      terminated += 1;
    });
    this.preempted += terminated;
    return { terminated, computing: this.running };
  }

  /**
   * Stop computing ahead now (a hidden page): every busy worker is terminated (its run
   * dropped) and the waiting jobs are forgotten. Returns how many runs were terminated.
   */
  preempt() {
    this.queue = [];
    let n = 0;
    this.slots.forEach((s, k) => {
      if (!s?.job) return;
      s.worker.terminate();
      this.slots[k] = null;
      n += 1;
    });
    this.preempted += n;
    return n;
  }

  /** Terminate every worker (the idle ones too). */
  terminate() {
    this.preempt();
    this.slots.forEach((s) => s?.worker.terminate());
    this.slots = this.slots.map(() => null);
  }
}
