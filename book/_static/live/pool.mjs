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
