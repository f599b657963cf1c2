// The parts every live widget of the static page builds the same way: the form of its
// controls (from Python's Control records in data-model) and, for a study that runs on
// request, its Run / Cancel / progress bar and the contract of its data-state and
// data-renders (book/live-panels.md). One copy here, so a fix to the keyboard or the
// spoken values reaches every widget.
import { el, valueText } from "./common.mjs";

/**
 * A widget's control form: a range input per "float" control, a checkbox per "bool" and a
 * select per "choice", each labelled, each range with its readout and its spoken value.
 *
 * @param {object} o
 * @param {string} o.legend the fieldset's legend
 * @param {string} [o.label] the form's accessible name
 * @param {object[]} o.controls the model's controls ({key, label, kind, value, min, max, step, unit, options})
 * @param {object} o.values the widget's values by key, updated in place on every change
 * @param {(c: object, v: number) => string} [o.readout] the text shown (and spoken) for a slider value
 * @param {(key: string) => void} o.onChange called after each change
 * @returns {{form: HTMLFormElement, fieldset: HTMLFieldSetElement, inputs: Map<string, HTMLElement>,
 *            set: (key: string, value: unknown) => void}}
 */
export function controlForm({ legend, label = null, controls, values, readout = (c, v) => String(v), onChange }) {
  const form = el("form", { class: "fl-live-controls", "aria-label": label });
  form.addEventListener("submit", (e) => e.preventDefault());
  const fieldset = el("fieldset", {}, el("legend", { text: legend }));
  const inputs = new Map();
  for (const c of controls) {
    const id = `fl-${Math.random().toString(36).slice(2, 9)}`;
    let input, out = null;
    if (c.kind === "float") {
      const shown = readout(c, c.value);
      input = el("input", { type: "range", id, name: c.key, min: c.min, max: c.max, step: c.step,
                            value: c.value, "aria-valuetext": valueText(c.label, shown, c.unit) });
      out = el("output", { for: id, text: shown });
      input.addEventListener("input", () => {
        values[c.key] = Number(input.value);
        out.textContent = readout(c, values[c.key]);
        input.setAttribute("aria-valuetext", valueText(c.label, out.textContent, c.unit));
        onChange(c.key);
      });
    } else if (c.kind === "bool") {
      input = el("input", { type: "checkbox", id, name: c.key, checked: c.value });
      input.addEventListener("change", () => { values[c.key] = input.checked; onChange(c.key); });
    } else {
      input = el("select", { id, name: c.key });
      for (const o of c.options) input.append(el("option", { value: o, text: o, selected: o === c.value }));
      input.addEventListener("change", () => { values[c.key] = input.value; onChange(c.key); });
    }
    inputs.set(c.key, input);
    fieldset.append(el("div", { class: "fl-live-control" }, el("label", { for: id, text: c.label }), input, out));
  }
  form.append(fieldset);
  /** Set a control as a reader would (its input or change event fires). */
  function set(key, value) {
    const input = inputs.get(key);
    if (input.type === "checkbox") input.checked = Boolean(value);
    else input.value = String(value);
    input.dispatchEvent(new Event(input.tagName === "SELECT" || input.type === "checkbox"
      ? "change" : "input", { bubbles: true }));
  }
  return { form, fieldset, inputs, set };
}

/**
 * Run on request: the Run and Cancel buttons, a progress bar, the status line and the
 * widget's data-state (idle | busy | ok | error | cancelled) and data-renders.
 *
 * @param {HTMLElement} root the widget
 * @param {object} o
 * @param {string} o.progressLabel the progress bar's accessible name
 * @param {string} o.idleText the status line before the first run
 * @param {number} [o.max] the progress bar's maximum
 * @param {{terminate: () => void}} o.pool the workers Cancel stops
 */
export function runOnRequest(root, { progressLabel, idleText, max = 1, pool }) {
  const run = el("button", { type: "button", name: "run", text: "Run" });
  const cancel = el("button", { type: "button", name: "cancel", text: "Cancel", disabled: true });
  const progress = el("progress", { name: "progress", max, value: 0, "aria-label": progressLabel });
  const progressText = el("span", { class: "fl-live-progress-text", text: "" });
  const buttons = el("div", { class: "fl-live-buttons" }, run, cancel, progress, progressText);
  const status = el("p", { class: "fl-live-status", role: "status", "aria-live": "polite", text: idleText });
  root.dataset.state = "idle";
  let renders = 0, current = null;

  const self = {
    run, cancel, progress, progressText, buttons, status,
    /** No run in flight. */
    idle: () => current === null,
    /** After a control moved: a shown result no longer matches the controls. */
    stale() {
      if (root.dataset.state === "ok") status.textContent = "The settings changed: press Run for their result.";
    },
    /** Start a run: returns its token (see current). */
    begin(line) {
      const token = {};
      current = token;
      run.disabled = true;
      cancel.disabled = false;
      root.dataset.state = "busy";
      progress.value = 0;
      status.className = "fl-live-status";
      status.textContent = line;
      return token;
    },
    /** Whether the run of `token` is still the one wanted (not cancelled, not superseded). */
    current: (token) => current === token,
    /** End the run of `token` with state (ok | error), announcing line. */
    finish(token, state, line) {
      if (current !== token) return;
      current = null;
      root.dataset.state = state;
      self.announce(state === "ok", line);
    },
    announce(ok, line) {
      status.textContent = line;
      status.className = "fl-live-status " + (ok ? "fl-live-ok" : "fl-live-error");
      run.disabled = false;
      cancel.disabled = true;
      renders += 1;
      root.dataset.renders = String(renders);
      root.dispatchEvent(new CustomEvent("fl-live-render", { detail: { renders, ok } }));
    },
  };
  cancel.addEventListener("click", () => {
    if (current === null) return;
    current = null;
    pool.terminate();
    root.dataset.state = "cancelled";
    self.announce(false, "cancelled: press Run to start again");
  });
  return self;
}
