// Live study widgets of the static book: chapter 3's two sliding-mode panels (scalar-smc,
// ism-sampled) and chapter 5's explorer twins (realism, safety). Their controls come from
// Python (data-model, written at build time by book/_ext/live_panels.py); their numbers
// from study-compute.mjs (sliding.mjs, explorers.mjs and the engine), checked against
// Python by tests/test_sliding_live.py and tests/test_live_twins.py. Each widget runs its
// computation in its own Web Worker (study-worker.mjs), the newest values next, so a long
// run never freezes the page. The contract (book/live-panels.md, "The widgets"):
// data-values holds the values of the run shown, data-spec its scenario (explorers), each
// number shown carries data-quantity=NAME and data-value (JSON, full precision, null when
// undefined), and each redraw raises fl-live-render and increments data-renders.
import uPlot from "../vendor/uplot/uPlot.esm.js";
import { formatNumber, TAB, el } from "./common.mjs";
import { controlForm } from "./controls.mjs";

const AXIS = { stroke: "#222", grid: { stroke: "rgba(0,0,0,0.09)", width: 1 },
               ticks: { stroke: "rgba(0,0,0,0.25)", width: 1, size: 4 }, size: 36,
               font: "11px sans-serif", labelFont: "11px sans-serif", labelSize: 16 };
const CYCLE = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"].map((k) => TAB[k]);
const DASHES = [[], [6, 4], [2, 3], [8, 3, 2, 3], [1, 2]];

function decimals(step) {
  for (let d = 0; d < 7; d++) if (Math.abs(Math.round(step * 10 ** d) - step * 10 ** d) < 1e-9) return d;
  return 6;
}

const fixed = (c, v) => v.toFixed(decimals(c.step));
/** What each kind of widget shows: its legend, its two charts (y label, description, log). */
const KINDS = {
  "scalar-smc": {
    legend: "sampled sliding-mode control of x'' = u + D sin 2t",
    charts: [["s (m/s)", "sliding variable s"], ["u (m/s²)", "control u"]],
    readout: (c, v) => (c.key === "log10_rate" ? `${formatNumber(10 ** v, 3)} Hz` : fixed(c, v)),
  },
  "ism-sampled": {
    legend: "the ISM follower of the thesis' §4.5.1 scenario, its controller sampled",
    // S on ±0.1, as the notebook's figure
    charts: [["ω_f (rad/s)", "follower angular velocity ω_f"],
             ["S", "sliding variables S_σ (solid), S_φ (dashed), on ±0.1", false, "t (s)", [-0.1, 0.1]]],
    readout: fixed,
  },
  realism: {
    legend: "the 4.5.1 follower with limits, sampling and delay, measurement noise, a "
            + "turn-rate bias, a model c",
    charts: [["|P_f − P_d| (m)", "position error |P_f − P_d| (log scale)", true],
             ["ω (rad/s)", "angular velocity ω"]],
    readout: fixed,
  },
  safety: {
    legend: "the thesis' line formation from the reversed start (followers in the reverse "
            + "order of their slots)",
    charts: [["closest pair (m)", "closest pair of front points (solid), d_safe (dashed)"],
             ["|P_f − P_d| (m)", "position error of each follower (log scale; F1 solid, then "
              + "dashed, dotted, dash-dotted)", true]],
    readout: (c, v) => (c.key === "log10_alpha" ? `${formatNumber(10 ** v, 3)} 1/s` : fixed(c, v)),
  },
  scale: {
    legend: "a formation of up to 20 followers through a turn (the leader turns from 2 s to 8 s)",
    charts: [["peak |P_f − P_d| (m)", "peak position error of each follower, in formation order (log scale)", true, "follower"],
             ["closest pair (m)", "closest pair of front points over time"]],
    readout: fixed,
  },
};

// chapter 3's controller pages (chapter3-compute.mjs); the value is read with its unit
const withUnit = (c, v) => `${fixed(c, v)}${c.unit ? " " + c.unit : ""}`;
KINDS["ism-layer"] = {
  legend: "the ISM follower of the thesis' §4.5.1 scenario (continuous control)",
  charts: [["|S|", "|S_σ| (solid), |S_φ| (dashed) and the layer ε (dotted), log scale", true]],
  readout: withUnit,
};
KINDS["pid-roots"] = {
  legend: "the corrected PID law's error loop (1 + K_d) s² + K_p s + K_i = 0",
  charts: [["E(t) / E(0)", "the error of the loop from E(0), its integral 0"]],
  readout: withUnit,
};
KINDS["bs-gains"] = {
  legend: "the backstepping follower of the thesis' §4.5.1 scenario",
  charts: [["V (m²)", "Lyapunov function V (log scale)", true],
           ["error (m)", "errors x_fe (solid) and y_fe (dashed)"]],
  readout: withUnit,
};

export const STUDY_WIDGETS = Object.keys(KINDS);

// a log axis' ticks: below 0.01 uPlot's default prints "0"
const logTicks = (u, splits) => splits.map((v) => (v == null ? "" : v >= 0.01 && v < 1e4 ? formatNumber(v, 3) : v.toExponential(0)));

function chart(box, avail, ylabel, title, n, log = false, xlabel = "t (s)", yRange = null) {
  // the width the page gives the widget (an empty chart box has none yet), at most 520 px
  const width = Math.max(200, Math.min(520, (avail || 480) - 4));
  const series = [{}, ...Array.from({ length: n }, (_, i) => ({
    stroke: CYCLE[i % CYCLE.length], width: 1, dash: DASHES[i % DASHES.length], points: { show: false },
  }))];
  return new uPlot({ width, height: Math.round(width * 0.5), title, legend: { show: false },
                     cursor: { drag: { x: false, y: false }, points: { show: false } },
                     scales: { x: { time: false },
                               ...(log ? { y: { distr: 3 } } : {}),
                               ...(yRange ? { y: { auto: false, range: yRange } } : {}) },
                     axes: [{ ...AXIS, label: xlabel },
                          { ...AXIS, label: ylabel, size: 52, ...(log ? { values: logTicks } : {}) }],
                     series },
                   [[], ...Array.from({ length: n }, () => [])], box);
}

/** Runs compute() for one widget in its own worker, the newest values next. */
class StudyRunner {
  constructor(kind, model) {
    this.kind = kind;
    this.model = model;
    this.worker = null;
    this.busy = false;
    this.next = null;
    this.seq = 0;
  }

  run(values) {
    return new Promise((resolve) => {
      if (this.next) this.next.resolve(null);      // superseded before it started
      this.next = { values, resolve };
      this._pump();
    });
  }

  async _pump() {
    if (this.busy || !this.next) return;
    const { values, resolve } = this.next;
    this.next = null;
    this.busy = true;
    let out;
    try {
      out = await this._compute(values);
    } finally {
      this.busy = false;
    }
    resolve(out);
    this._pump();
  }

  _compute(values) {
    if (this.worker === null && typeof Worker !== "undefined") {
      try {
        this.worker = new Worker(new URL("./study-worker.mjs", import.meta.url), { type: "module" });
      } catch {
        this.worker = false;
      }
    }
    if (!this.worker) {
      return import("./study-compute.mjs").then((m) => m.compute(this.kind, values, this.model));
    }
    const id = ++this.seq;
    return new Promise((resolve) => {
      this.worker.onmessage = (e) => { if (e.data.id === id) resolve(e.data.out); };
      this.worker.onerror = (e) => {
        e.preventDefault?.();
        resolve({ ok: false, series: null, values, quantities: {},
                  line: `the worker failed: ${e.message || "load error"}` });
      };
      this.worker.postMessage({ id, kind: this.kind, values, model: this.model });
    });
  }
}

/** Mount a study widget (.fl-live-widget[data-widget=KIND], KIND in STUDY_WIDGETS). */
export function mountStudy(root) {
  if (root.flLive) return;
  const model = JSON.parse(root.dataset.model);
  const kind = KINDS[model.widget];
  if (!kind) throw new RangeError(`unknown study widget ${model.widget}`);
  const runner = new StudyRunner(model.widget, model);
  const values = Object.fromEntries(model.controls.map((c) => [c.key, c.value]));
  const { form, set } = controlForm({ legend: kind.legend, label: `controls: ${kind.legend}`, values,
                                     controls: model.controls, readout: kind.readout, onChange: () => schedule() });
  const status = el("p", { class: "fl-live-status", role: "status", "aria-live": "polite" });
  const figs = el("div", { class: "fl-live-fig" });
  const readouts = el("dl", { class: "fl-live-quantities" });
  root.textContent = "";
  root.append(form, status, figs, readouts);
  const boxes = kind.charts.map(([, title]) => el("div", { role: "img", "aria-label": title }));
  figs.append(...boxes);
  let charts = null;
  let scheduled = false, inFlight = 0, renders = 0;
  function schedule() {
    if (scheduled) return;
    scheduled = true;
    root.dataset.state = "busy";
    requestAnimationFrame(() => { scheduled = false; draw(); });
  }
  async function draw() {
    inFlight += 1;
    let out;
    try {
      out = await runner.run({ ...values });
    } finally {
      inFlight -= 1;
    }
    if (out === null) return;                 // superseded by newer values
    if (!charts && out.series) {
      charts = kind.charts.map(([ylabel, title, log, xlabel, yRange], i) =>
        chart(boxes[i], figs.clientWidth || root.clientWidth, ylabel, title,
              out.series[i].length - 1, log ?? false, xlabel ?? "t (s)", yRange ?? null));
    }
    charts?.forEach((u, i) => {
      u.setData(out.series ? out.series[i] : [[], ...Array.from({ length: u.series.length - 1 }, () => [])]);
    });
    status.textContent = out.line;
    status.className = "fl-live-status "
      + (!out.ok ? "fl-live-error" : out.warn ? "fl-live-warn" : "fl-live-ok");
    readouts.textContent = "";
    for (const [k, v] of Object.entries(out.quantities)) {
      const ok = typeof v === "string" || (typeof v === "number" && Number.isFinite(v));
      readouts.append(el("dt", { text: k.replaceAll("_", " ") }),
                      el("dd", { "data-quantity": k, "data-value": ok ? JSON.stringify(v) : "null",
                                 text: typeof v === "string" ? v : formatNumber(ok ? v : null, 4) }));
    }
    root.dataset.values = JSON.stringify(out.values);
    if (out.spec) root.dataset.spec = JSON.stringify(out.spec);
    root.dataset.samples = out.series ? out.series.map((s) => s[0].length).join(" ") : "";
    if (!scheduled && inFlight === 0) root.dataset.state = out.ok ? "ok" : "error";
    renders += 1;
    root.dataset.renders = String(renders);
    root.dispatchEvent(new CustomEvent("fl-live-render", { detail: { renders, ok: out.ok, ms: out.ms } }));
  }
  root.flLive = {
    values, draw,
    idle: () => !scheduled && inFlight === 0,
    set,
  };
  draw();
}
