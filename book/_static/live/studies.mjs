// Live study widgets of the static book: chapter 3's two sliding-mode panels (scalar-smc,
// ism-sampled). Their controls come from Python (data-model: formation_lib.studies.
// sliding_demos.scalar_smc_controls / ism_sampled_controls); their numbers from
// sliding.mjs, the port of sliding_demos that tests/test_sliding_live.py checks against
// Python. The contract is that of the chapter-1/2 widgets (book/live-panels.md):
// data-values holds the values of the run shown, each number shown carries
// data-quantity=NAME and data-value (JSON, full precision, null when undefined), and each
// redraw raises fl-live-render and increments data-renders.
import uPlot from "../vendor/uplot/uPlot.esm.js";
import { formatNumber, TAB } from "./common.mjs";
import { simulateScalarSMC, ismSampledRun, layerRatio, layerRegime, signBand } from "./sliding.mjs";
import { realismRun } from "./explorers.mjs";

const AXIS = { stroke: "#222", grid: { stroke: "rgba(0,0,0,0.09)", width: 1 },
               ticks: { stroke: "rgba(0,0,0,0.25)", width: 1, size: 4 }, size: 36,
               font: "11px sans-serif", labelFont: "11px sans-serif", labelSize: 16 };

function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === null || v === undefined || v === false) continue;
    if (k === "text") node.textContent = v;
    else if (k === "class") node.className = v;
    else node.setAttribute(k, v === true ? "" : String(v));
  }
  for (const c of children) if (c) node.append(c);
  return node;
}

function decimals(step) {
  for (let d = 0; d < 7; d++) if (Math.abs(Math.round(step * 10 ** d) - step * 10 ** d) < 1e-9) return d;
  return 6;
}

/** The shown values of each kind of study: what to compute and how to draw it. */
const KINDS = {
  "scalar-smc": {
    legend: "sampled sliding-mode control of x'' = u + D sin 2t",
    charts: [["s (m/s)", "sliding variable s"], ["u (m/s²)", "control u"]],
    readout: (c, v) => (c.key === "log10_rate" ? `${formatNumber(10 ** v, 3)} Hz` : v.toFixed(decimals(c.step))),
    compute(values) {
      const rate = 10 ** values.log10_rate;
      const run = simulateScalarSMC({ k: values.k, epsilon: values.epsilon, rate,
                                      disturbance: values.disturbance });
      const q = values.epsilon > 0 ? layerRatio(values.k, values.epsilon, rate) : null;
      const regime = layerRegime(values.k, values.epsilon, rate);
      return {
        series: [[run.t, run.s], [run.t, run.u]],
        values: { ...values, rate },
        quantities: { regime, layer_ratio: q, switches_per_second: run.switches_per_second,
                      band: run.band, sign_band: signBand(values.k, values.disturbance, rate),
                      reaching_time: run.reaching_time },
        line: `predicted: ${regime}; switches per second ${run.switches_per_second.toFixed(1)}, `
              + `max |s| (2nd half) ${run.band.toFixed(4)}`,
        ok: true,
      };
    },
  },
  "ism-sampled": {
    legend: "the ISM follower of the thesis' §4.5.1 scenario, its controller sampled",
    charts: [["ω_f (rad/s)", "follower angular velocity ω_f"], ["S", "sliding variables S_σ (solid), S_φ (dashed)"]],
    readout: (c, v) => v.toFixed(decimals(c.step)),
    compute(values, model) {
      const rate = values.rate === "continuous" ? null : Number(values.rate);
      const run = ismSampledRun(model.spec, values.epsilon, rate);
      const q = values.epsilon > 0 ? layerRatio(model.spec.followers[0].controller.k, values.epsilon,
                                                rate ?? 1 / model.spec.dt) : null;
      const out = { values: { ...values, rate }, quantities: { regime: run.regime, layer_ratio: q } };
      if (!run.result) {
        return { ...out, series: null, ok: false, line: `the run stopped: ${run.message}` };
      }
      const name = run.spec.followers[0].name;
      const r = run.result.robots[name];
      Object.assign(out.quantities, { omega_reversals_per_second: run.omega_reversals_per_second,
                                      S_band: run.S_band });
      return {
        ...out, ok: true,
        series: [[run.result.t, r.omega], [run.result.t, r.internals.S_sigma, r.internals.S_phi]],
        line: `predicted: ${run.regime}; omega reversals per second `
              + `${run.omega_reversals_per_second.toFixed(1)}; max |S| after 2 s ${run.S_band.toFixed(4)}`,
      };
    },
  },
};

KINDS.realism = {
  legend: "the 4.5.1 follower with limits, a turn-rate bias, sampling and delay, a model c "
          + "(measurement noise: in Jupyter only, its draws are numpy's)",
  charts: [["|P_f − P_d| (m)", "position error |P_f − P_d| (log scale)"], ["ω (rad/s)", "angular velocity ω"]],
  log: [true, false],
  readout: (c, v) => v.toFixed(decimals(c.step)),
  compute(values, model) {
    const run = realismRun(model.bases, values, model.half_track);
    const out = { values: { ...values }, spec: run.spec, quantities: {} };
    if (run.metrics) {
      const { ITAE_position, tv_omega, energy } = run.metrics;
      out.quantities = { ITAE_position, tv_omega, energy };
    }
    const r = run.result.robots[run.name];
    const floor = run.metrics ? run.metrics.position_error.map((e) => Math.max(e, 1e-6)) : [];
    out.series = [[run.result.t, floor], [run.result.t, r.omega]];
    out.ok = !run.message;
    const m = run.metrics;
    const line = m ? `ITAE = ${m.ITAE_position.toFixed(3)} m s², TV(ω) = ${m.tv_omega.toFixed(1)} rad/s, `
                     + `energy = ${m.energy.toFixed(2)} m²/s` : "";
    out.line = run.message ? `${line}${line ? "; " : ""}the run stopped: ${run.message}` : line;
    return out;
  },
};

export const STUDY_WIDGETS = Object.keys(KINDS);

function chart(box, ylabel, title, n, log = false) {
  const width = Math.max(240, Math.min(520, box.clientWidth || 480));
  const dash = [[], [6, 4]];
  const series = [{}, ...Array.from({ length: n }, (_, i) => ({
    stroke: i ? TAB["tab:orange"] : TAB["tab:blue"], width: 1, dash: dash[i], points: { show: false },
  }))];
  const u = new uPlot({ width, height: Math.round(width * 0.5), title, legend: { show: false },
                        cursor: { drag: { x: false, y: false }, points: { show: false } },
                        scales: { x: { time: false }, ...(log ? { y: { distr: 3 } } : {}) },
                        axes: [{ ...AXIS, label: "t (s)" }, { ...AXIS, label: ylabel, size: 52 }],
                        series },
                      [[], ...Array.from({ length: n }, () => [])], box);
  return u;
}

/** Mount a study widget (.fl-live-widget[data-widget=scalar-smc|ism-sampled]). */
export function mountStudy(root) {
  if (root.flLive) return;
  const model = JSON.parse(root.dataset.model);
  const kind = KINDS[model.widget];
  if (!kind) throw new RangeError(`unknown study widget ${model.widget}`);
  const values = Object.fromEntries(model.controls.map((c) => [c.key, c.value]));
  const form = el("form", { class: "fl-live-controls", "aria-label": `controls: ${kind.legend}` });
  form.addEventListener("submit", (e) => e.preventDefault());
  const fs = el("fieldset", {}, el("legend", { text: kind.legend }));
  const inputs = new Map();
  for (const c of model.controls) {
    const id = `fl-${Math.random().toString(36).slice(2, 9)}`;
    let input, out = null;
    if (c.kind === "float") {
      input = el("input", { type: "range", id, name: c.key, min: c.min, max: c.max, step: c.step,
                            value: c.value, "aria-valuetext": kind.readout(c, c.value) });
      out = el("output", { for: id, text: kind.readout(c, c.value) });
      input.addEventListener("input", () => {
        values[c.key] = Number(input.value);
        out.textContent = kind.readout(c, values[c.key]);
        input.setAttribute("aria-valuetext", out.textContent);
        schedule();
      });
    } else {
      input = el("select", { id, name: c.key });
      for (const o of c.options) input.append(el("option", { value: o, text: o, selected: o === c.value }));
      input.addEventListener("change", () => { values[c.key] = input.value; schedule(); });
    }
    inputs.set(c.key, input);
    fs.append(el("div", { class: "fl-live-control" }, el("label", { for: id, text: c.label }), input, out));
  }
  form.append(fs);
  const status = el("p", { class: "fl-live-status", role: "status", "aria-live": "polite" });
  const figs = el("div", { class: "fl-live-fig" });
  const readouts = el("dl", { class: "fl-live-quantities" });
  root.textContent = "";
  root.append(form, status, figs, readouts);
  const boxes = kind.charts.map(([, title]) => el("div", { role: "img", "aria-label": title }));
  figs.append(...boxes);
  let charts = null;
  let scheduled = false, renders = 0;
  function schedule() {
    if (scheduled) return;
    scheduled = true;
    root.dataset.state = "busy";
    requestAnimationFrame(() => { scheduled = false; draw(); });
  }
  function draw() {
    let out;
    try {
      out = kind.compute({ ...values }, model);
    } catch (err) {
      out = { ok: false, series: null, values: { ...values }, quantities: {},
              line: `cannot run: ${err.message}` };
    }
    charts ??= kind.charts.map(([ylabel, title], i) => chart(boxes[i], ylabel, title,
      i === 1 && model.widget === "ism-sampled" ? 2 : 1, kind.log?.[i] ?? false));
    charts.forEach((u, i) => {
      const data = out.series ? out.series[i] : [[], ...Array.from({ length: u.series.length - 1 }, () => [])];
      u.setData(data);
    });
    status.textContent = out.line;
    status.className = "fl-live-status " + (out.ok ? "fl-live-ok" : "fl-live-error");
    readouts.textContent = "";
    for (const [k, v] of Object.entries(out.quantities)) {
      const ok = typeof v === "string" || (typeof v === "number" && Number.isFinite(v));
      readouts.append(el("dt", { text: k.replaceAll("_", " ") }),
                      el("dd", { "data-quantity": k, "data-value": ok ? JSON.stringify(v) : "null",
                                 text: typeof v === "string" ? v : formatNumber(ok ? v : null, 4) }));
    }
    root.dataset.values = JSON.stringify(out.values);
    if (out.spec) root.dataset.spec = JSON.stringify(out.spec);
    root.dataset.state = out.ok ? "ok" : "error";
    renders += 1;
    root.dataset.renders = String(renders);
    root.dispatchEvent(new CustomEvent("fl-live-render", { detail: { renders, ok: out.ok } }));
  }
  root.flLive = {
    values, draw,
    idle: () => !scheduled,
    set(key, value) {
      const input = inputs.get(key);
      input.value = String(value);
      input.dispatchEvent(new Event(input.tagName === "SELECT" ? "change" : "input", { bubbles: true }));
    },
  };
  draw();
}
