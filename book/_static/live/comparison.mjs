// Chapter 5.2's fair comparison on the static page: its controls come from Python
// (data-model: studies._twins_internal.comparison_controls and comparison_model); Run
// starts the Monte Carlo (comparison-compute.mjs), its runs shared among Web Workers, one
// per core, with a progress bar and Cancel. Contract (book/live-panels.md): data-state
// idle | busy | ok | error | cancelled; data-values the settings of the result shown;
// data-runs every run's metrics (JSON); [data-quantity="FOLLOWER/METRIC"] the medians
// (ITAE_position, tv_omega) and "FOLLOWER/stopped"; data-renders and fl-live-render after
// each finished (or cancelled) run.
import { formatNumber, el } from "./common.mjs";
import { controlForm, runOnRequest } from "./controls.mjs";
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
  const bar = runOnRequest(root, { max: model.n_runs, progressLabel: "Monte Carlo progress", pool,
                                  idleText: `Press Run for the study (${model.n_runs} runs of each controller).` });
  const { form, set } = controlForm({
    label: "controls: fair comparison", values, controls: model.controls, onChange: bar.stale,
    legend: `a Monte Carlo of ${model.n_runs} runs of the §4.5.1 followers, each alone, with drawn starts, model c, biases and measurement noise`,
  });
  form.append(bar.buttons);
  const table = el("table", { class: "fl-live-metrics" });
  root.textContent = "";
  root.append(form, bar.status, table);

  async function start() {
    const v = { ...values };
    const token = bar.begin(`running ${model.n_runs} runs on ${cores} worker${cores > 1 ? "s" : ""} ...`);
    bar.progressText.textContent = `0 of ${model.n_runs} runs`;
    const t0 = performance.now();
    let runs;
    try {
      runs = await pool.run({ model, values: v }, Array.from({ length: model.n_runs }, (_, b) => b),
                            (done) => { bar.progress.value = done; bar.progressText.textContent = `${done} of ${model.n_runs} runs`; });
    } catch (err) {
      bar.finish(token, "error", `cannot run: ${err.message}`);
      return;
    }
    if (!bar.current(token) || runs === null) return;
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
    const best = names.reduce((a, b) => (summary[b].ITAE_position < summary[a].ITAE_position ? b : a));
    bar.finish(token, "ok", `${model.n_runs} runs in ${((performance.now() - t0) / 1000).toFixed(1)} s; `
                 + `lowest median ITAE: ${best}, ${formatNumber(summary[best].ITAE_position, 4)}`);
  }

  bar.run.addEventListener("click", () => { start(); });
  root.flLive = { values, model, run: start, idle: bar.idle, set };
}
