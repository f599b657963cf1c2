// Chapter 5.2's fair comparison on the static page: its controls come from Python
// (data-model: studies._twins_internal.comparison_controls and comparison_model); Run
// starts the Monte Carlo (comparison-compute.mjs), its runs shared among Web Workers, one
// per core, with a progress bar and Cancel. Contract (book/live-panels.md): data-state
// idle | busy | ok | error | cancelled; data-values the settings of the result shown;
// data-runs every run's metrics (JSON); [data-quantity="FOLLOWER/METRIC"] the medians
// (ITAE_position, tv_omega) and "FOLLOWER/stopped"; data-renders and fl-live-render after
// each finished (or cancelled) run.
import { formatNumber, el, valueText } from "./common.mjs";
import { COMPARISON_METRICS, comparisonRun, summarise } from "./comparison-compute.mjs";
import { Pool } from "./pool.mjs";

const LABELS = { ITAE_position: "median ITAE of |P_f − P_d| (m s²)", tv_omega: "median TV(ω) (rad/s)",
                 stopped: "stopped runs" };

/** Mount the fair-comparison explorer (.fl-live-widget[data-widget=comparison]). */
export function mountComparison(root) {
  if (root.flLive) return;
  const model = JSON.parse(root.dataset.model);
  const values = Object.fromEntries(model.controls.map((c) => [c.key, c.value]));
  const names = model.base.followers.map((f) => f.name);
  const cores = Math.max(1, Math.min(16, (typeof navigator !== "undefined" && navigator.hardwareConcurrency) || 2));
  const pool = new Pool(cores, new URL("./comparison-worker.mjs", import.meta.url),
                        (job, runs) => runs.map((b) => comparisonRun(job.model, job.values, b)));
  const form = el("form", { class: "fl-live-controls", "aria-label": "controls: fair comparison" });
  form.addEventListener("submit", (e) => e.preventDefault());
  const fs = el("fieldset", {}, el("legend", { text: `a Monte Carlo of ${model.n_runs} runs of the §4.5.1 followers, each alone, with drawn starts, model c, biases and measurement noise` }));
  const inputs = new Map();
  for (const c of model.controls) {
    const id = `fl-${Math.random().toString(36).slice(2, 9)}`;
    let input, out = null;
    if (c.kind === "float") {
      input = el("input", { type: "range", id, name: c.key, min: c.min, max: c.max, step: c.step,
                            value: c.value, "aria-valuetext": valueText(c.label, String(c.value), c.unit) });
      out = el("output", { for: id, text: String(c.value) });
      input.addEventListener("input", () => {
        values[c.key] = Number(input.value);
        out.textContent = input.value;
        input.setAttribute("aria-valuetext", valueText(c.label, input.value, c.unit));
        stale();
      });
    } else if (c.kind === "bool") {
      input = el("input", { type: "checkbox", id, name: c.key, checked: c.value });
      input.addEventListener("change", () => { values[c.key] = input.checked; stale(); });
    } else {
      input = el("select", { id, name: c.key });
      for (const o of c.options) input.append(el("option", { value: o, text: o, selected: o === c.value }));
      input.addEventListener("change", () => { values[c.key] = input.value; stale(); });
    }
    inputs.set(c.key, input);
    fs.append(el("div", { class: "fl-live-control" }, el("label", { for: id, text: c.label }), input, out));
  }
  const run = el("button", { type: "button", name: "run", text: "Run" });
  const cancel = el("button", { type: "button", name: "cancel", text: "Cancel", disabled: true });
  const progress = el("progress", { name: "progress", max: model.n_runs, value: 0, "aria-label": "Monte Carlo progress" });
  const progressText = el("span", { class: "fl-live-progress-text", text: "" });
  form.append(fs, el("div", { class: "fl-live-buttons" }, run, cancel, progress, progressText));
  const status = el("p", { class: "fl-live-status", role: "status", "aria-live": "polite",
                           text: `Press Run for the study (${model.n_runs} runs of each controller).` });
  const table = el("table", { class: "fl-live-metrics" });
  root.textContent = "";
  root.append(form, status, table);
  root.dataset.state = "idle";
  let renders = 0, current = null;

  function stale() {
    if (root.dataset.state === "ok") status.textContent = "The settings changed: press Run for their result.";
  }

  function finish(ok, line) {
    status.textContent = line;
    status.className = "fl-live-status " + (ok ? "fl-live-ok" : "fl-live-error");
    run.disabled = false;
    cancel.disabled = true;
    renders += 1;
    root.dataset.renders = String(renders);
    root.dispatchEvent(new CustomEvent("fl-live-render", { detail: { renders, ok } }));
  }

  async function start() {
    const v = { ...values };
    const token = {};
    current = token;
    run.disabled = true;
    cancel.disabled = false;
    root.dataset.state = "busy";
    progress.value = 0;
    progressText.textContent = `0 of ${model.n_runs} runs`;
    status.className = "fl-live-status";
    status.textContent = `running ${model.n_runs} runs on ${cores} worker${cores > 1 ? "s" : ""} ...`;
    const t0 = performance.now();
    let runs;
    try {
      runs = await pool.run({ model, values: v }, Array.from({ length: model.n_runs }, (_, b) => b),
                            (done) => { progress.value = done; progressText.textContent = `${done} of ${model.n_runs} runs`; });
    } catch (err) {
      if (current !== token) return;
      current = null;
      root.dataset.state = "error";
      finish(false, `cannot run: ${err.message}`);
      return;
    }
    if (current !== token || runs === null) return;
    current = null;
    const summary = summarise(names, runs);
    table.textContent = "";
    const head = el("tr", {}, el("th", { scope: "col", text: "controller" }),
                    ...[...COMPARISON_METRICS, "stopped"].map((k) => el("th", { scope: "col", text: LABELS[k] })));
    table.append(el("caption", { text: `medians over the completed runs (seed ${v.seed}, scale ${v.scale}, ${v.rate_hz === "0" ? "continuous" : `${v.rate_hz} Hz`}${v.limits ? ", ROBOT_LIMITS" : ""})` }),
                 el("thead", {}, head));
    const body = el("tbody");
    for (const n of names) {
      const row = el("tr", {}, el("th", { scope: "row", text: n }));
      for (const k of [...COMPARISON_METRICS, "stopped"]) {
        const x = summary[n][k];
        const ok = Number.isFinite(x);
        row.append(el("td", { "data-quantity": `${n}/${k}`, "data-value": ok ? JSON.stringify(x) : "null",
                              text: k === "stopped" ? String(x) : formatNumber(ok ? x : null, 4) }));
      }
      body.append(row);
    }
    table.append(body);
    root.dataset.values = JSON.stringify(v);
    root.dataset.runs = JSON.stringify(runs.map((r) => Object.fromEntries(names.map((n) =>
      [n, { ok: r[n].ok, ITAE_position: Number.isFinite(r[n].ITAE_position) ? r[n].ITAE_position : null,
            tv_omega: Number.isFinite(r[n].tv_omega) ? r[n].tv_omega : null }]))));
    root.dataset.state = "ok";
    const best = names.reduce((a, b) => (summary[b].ITAE_position < summary[a].ITAE_position ? b : a));
    finish(true, `${model.n_runs} runs in ${((performance.now() - t0) / 1000).toFixed(1)} s; `
                 + `lowest median ITAE: ${best}, ${formatNumber(summary[best].ITAE_position, 4)}`);
  }

  run.addEventListener("click", () => { start(); });
  cancel.addEventListener("click", () => {
    if (current === null) return;
    current = null;
    pool.terminate();
    root.dataset.state = "cancelled";
    finish(false, "cancelled: press Run to start again");
  });
  root.flLive = {
    values, model, run: start,
    idle: () => current === null,
    set(key, value) {
      const input = inputs.get(key);
      if (input.type === "checkbox") input.checked = Boolean(value);
      else input.value = String(value);
      input.dispatchEvent(new Event(input.tagName === "SELECT" || input.type === "checkbox" ? "change" : "input", { bubbles: true }));
    },
  };
}
