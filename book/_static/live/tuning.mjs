// Chapter 5.4's tuning explorer on the static page: its controls come from Python
// (data-model: studies._twins_internal.tuning_controls and tuning_model); Run starts the
// page's optimiser (tuning-compute.mjs), whose runs are scored in Web Workers, one per
// core (navigator.hardwareConcurrency), with a progress bar and Cancel, so the page never
// freezes. Contract (book/live-panels.md): data-state idle | busy | ok | error |
// cancelled; data-values the settings of the result shown, data-gains its best gains and
// data-spec their scoring scenario (JSON, which Python re-scores); [data-quantity] cells
// cost, itae, effort, nfev, thesis_cost and (ISM) guarantee; data-renders and the event
// fl-live-render after each finished (or cancelled) run.
import uPlot from "../vendor/uplot/uPlot.esm.js";
import { formatNumber, TAB, el } from "./common.mjs";
import { controlForm, runOnRequest } from "./controls.mjs";
import { Pool } from "./pool.mjs";
import { ismGuaranteeFailed, optimise, score, tuningSpec } from "./tuning-compute.mjs";

const fixed = (c, v) => (c.key === "log10_weight" ? `${formatNumber(10 ** v, 3)}` : String(v));

/** Mount the tuning explorer (.fl-live-widget[data-widget=tuning]). */
export function mountTuning(root) {
  if (root.flLive) return;
  const model = JSON.parse(root.dataset.model);
  const values = Object.fromEntries(model.controls.map((c) => [c.key, c.value]));
  const cores = Math.max(1, Math.min(16, (typeof navigator !== "undefined" && navigator.hardwareConcurrency) || 2));
  const pool = new Pool(cores, new URL("./tuning-worker.mjs", import.meta.url),
                        (job, gains) => gains.map((g) => (job.curves ? [new Float64Array(0), new Float64Array(0)]
                          : score(job.model, job.controller, g, job.effort, job.weight))));
  const bar = runOnRequest(root, { progressLabel: "optimiser progress", pool,
                                  idleText: "Press Run to tune the gains (one optimisation takes a few seconds)." });
  const { form, set } = controlForm({
    label: "controls: gain tuning", values, controls: model.controls, readout: fixed, onChange: bar.stale,
    legend: "tune one follower of the §4.5.1 run at 50 Hz, with the robot's limits: J = ITAE + w · effort",
  });
  form.append(bar.buttons);
  const figs = el("div", { class: "fl-live-fig" });
  const box = el("div", { role: "img", "aria-label": "position error |P_f − P_d| of the thesis' gains (solid) and the tuned gains (dashed), log scale" });
  figs.append(box);
  const readouts = el("dl", { class: "fl-live-quantities" });
  root.textContent = "";
  root.append(form, bar.status, figs, readouts);
  let chart = null;

  async function start() {
    const v = { ...values };
    const controller = v.controller;
    const weight = 10 ** v.log10_weight;
    const job = { model, controller, effort: v.effort, weight };
    const gainsModel = model.gains[controller];
    const token = bar.begin(`tuning ${controller} on ${cores} worker${cores > 1 ? "s" : ""} ...`);
    const cancelled = () => !bar.current(token);
    let res;
    try {
      res = await optimise(gainsModel, { ...model.budget, seed: v.seed },
        async (gains) => (await pool.run(job, gains)) ?? gains.map(() => ({ cost: Infinity })),
        (done, total) => {
          bar.progress.max = total;
          bar.progress.value = done;
          bar.progressText.textContent = `${done} of ${total} runs`;
        }, cancelled);
    } catch (err) {
      bar.finish(token, "error", `cannot run: ${err.message}`);
      return;
    }
    if (cancelled() || res === null) return;
    const thesisGains = Object.fromEntries(gainsModel.map((g) => [g.name, g.thesis]));
    const thesisScores = await pool.run(job, [thesisGains]);
    const curves = thesisScores && await pool.run({ ...job, curves: true }, [thesisGains, res.best.gains]);
    if (cancelled() || !curves) return;      // cancelled, or a newer run started meanwhile
    const [thesis] = thesisScores;
    const q = { cost: res.best.cost, itae: res.best.itae, effort: res.best.effort, nfev: res.nfev,
                thesis_cost: thesis.cost };
    let guarantee = "";
    if (controller === "ISM") {
      const failed = ismGuaranteeFailed(model.guarantee, res.best.gains);
      q.guarantee = failed.length ? `fails: ${failed.join(", ")}` : "every condition holds";
      root.dataset.failed = JSON.stringify(failed);
      guarantee = `; chapter 3's guarantee: ${q.guarantee}`;
    } else {
      delete root.dataset.failed;
    }
    readouts.textContent = "";
    for (const g of gainsModel) {
      readouts.append(el("dt", { text: g.name }), el("dd", { "data-gain": g.name, "data-value": JSON.stringify(res.best.gains[g.name]),
                                                             text: formatNumber(res.best.gains[g.name], 4) }));
    }
    for (const [k, x] of Object.entries(q)) {
      const num = typeof x === "number" && Number.isFinite(x);
      readouts.append(el("dt", { text: k.replaceAll("_", " ") }),
                      el("dd", { "data-quantity": k, "data-value": typeof x === "string" ? JSON.stringify(x) : (num ? JSON.stringify(x) : "null"),
                                 text: typeof x === "string" ? x : formatNumber(num ? x : null, 4) }));
    }
    root.dataset.values = JSON.stringify({ ...v, weight });
    root.dataset.gains = JSON.stringify(res.best.gains);
    root.dataset.spec = JSON.stringify(tuningSpec(model, controller, res.best.gains));
    const [[t0, e0], [t1, e1]] = curves;
    const n = Math.min(t0.length, t1.length);
    const floor = (a) => Float64Array.from(a.subarray(0, n), (x) => Math.max(x, 1e-6));
    const data = [t0.subarray(0, n), floor(e0), floor(e1)];
    if (!chart) {
      const width = Math.max(200, Math.min(520, (figs.clientWidth || root.clientWidth || 480) - 4));
      const axis = { stroke: "#222", grid: { stroke: "rgba(0,0,0,0.09)", width: 1 }, size: 36 };
      chart = new uPlot({ width, height: Math.round(width * 0.5), title: "|P_f − P_d|: thesis (solid), tuned (dashed)",
                          legend: { show: false }, cursor: { drag: { x: false, y: false } },
                          scales: { x: { time: false }, y: { distr: 3 } },
                          axes: [{ ...axis, label: "t (s)" }, { ...axis, label: "|P_f − P_d| (m)", size: 52 }],
                          series: [{}, { stroke: TAB["tab:blue"], width: 1 },
                                   { stroke: TAB["tab:orange"], width: 1.5, dash: [6, 4] }] },
                        data, box);
    } else {
      chart.setData(data);
    }
    bar.finish(token, "ok", `tuned ${controller}: J = ${formatNumber(res.best.cost, 4)} (thesis' gains `
                 + `${formatNumber(thesis.cost, 4)}) after ${res.nfev} runs${guarantee}`);
  }

  bar.run.addEventListener("click", () => { start(); });
  root.flLive = { values, model, run: start, idle: bar.idle, set };
}
