// Pieces shared by the live panels, their worker and the tests: the parameter model's
// bindings, number formatting, robot colours, result packing. No DOM here.

/** Colours of formation_lib.plotting.robot_color (matplotlib's tab10). */
export const TAB = {
  "tab:blue": "#1f77b4", "tab:orange": "#ff7f0e", "tab:green": "#2ca02c",
  "tab:red": "#d62728", "tab:purple": "#9467bd", "tab:brown": "#8c564b",
  "tab:pink": "#e377c2", "tab:olive": "#bcbd22", "tab:cyan": "#17becf", gray: "#808080",
};
const FIXED = { leader: "#000000", ISM: TAB["tab:blue"], PID: TAB["tab:orange"],
                BS: TAB["tab:green"] };
const CYCLE = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
               "tab:pink", "tab:olive", "tab:cyan"].map((k) => TAB[k]);

/** Colour of robot `name`, the `index`-th robot (leader first), as in the book's figures. */
export function robotColor(name, index) {
  return FIXED[name] ?? CYCLE[index % CYCLE.length];
}

function fractionPart(key, value, index) {
  const parts = String(value).split("/");
  const n = parts.map((p) => Number.parseInt(p, 10));
  if (parts.length !== 2 || n.some((x, i) => !Number.isInteger(x) || String(x) !== parts[i].trim())) {
    throw new RangeError(`${key} must look like '3/5' (odd q <= p), got ${JSON.stringify(value)}`);
  }
  return n[index];
}

function boundValue(control, binding, value, base) {
  const op = binding.op;
  if (op === "numerator" || op === "denominator") {
    return fractionPart(control.key, value, op === "numerator" ? 0 : 1);
  }
  if (control.kind !== "float") {
    if (!control.options.includes(value)) {
      throw new RangeError(`${control.key} must be one of ${control.options.join(", ")}, got ${value}`);
    }
    return value;
  }
  const v = Number(value);
  if (typeof value === "boolean" || !Number.isFinite(v)) {
    throw new RangeError(`panel value '${control.key}' must be a number, got ${value}`);
  }
  switch (op) {
    case "set": return v;
    case "radians": return v * (Math.PI / 180);   // as math.radians: v * (pi / 180)
    case "shift": return Number(base) + (v - Number(control.value));
    // as Python's math.radians(v - v0): the difference first, then the conversion
    case "shift_radians": return Number(base) + (v - Number(control.value)) * (Math.PI / 180);
    case "scale": return Number(base) * v;
    default: throw new RangeError(`unknown binding op ${op}`);
  }
}

/**
 * The scenario JSON `base` with `values` ({key: value}) written through the controls'
 * bindings: formation_lib.interactive.params.apply_values, the same mapping build_scenario applies.
 */
export function applyValues(base, model, values) {
  const byKey = new Map(model.controls.map((c) => [c.key, c]));
  const out = structuredClone(base);
  for (const [key, value] of Object.entries(values)) {
    const control = byKey.get(key);
    if (!control) throw new RangeError(`unknown panel value '${key}'`);
    for (const b of control.bindings) {
      let src = base, dst = out;
      for (const part of b.path.slice(0, -1)) { src = src[part]; dst = dst[part]; }
      const last = b.path[b.path.length - 1];
      dst[last] = boundValue(control, b, value, src[last]);
    }
  }
  return out;
}

/**
 * Python's f"{x:.{digits}g}" (format_number of formation_lib.interactive.display): "—" for null.
 * Never prints NaN: a non-finite value is a bug upstream and shows as "—".
 */
export function formatNumber(x, digits = 4) {
  if (x === null || x === undefined || !Number.isFinite(x)) return "—";
  if (x === 0) return "0";
  const exp = Math.floor(Math.log10(Math.abs(Number(x.toPrecision(digits)))));
  let s;
  if (exp < -4 || exp >= digits) {
    s = x.toExponential(digits - 1).replace(/\.?0+e/, "e");
    s = s.replace(/e([+-])(\d)$/, "e$10$2");
  } else {
    s = x.toFixed(Math.max(0, digits - 1 - exp));
    if (s.includes(".")) s = s.replace(/\.?0+$/, "");
  }
  return s.replace(/^-/, "-");
}

/** {kind, time, robot, reason, message} of an engine error (or any thrown value). */
export function errorInfo(err) {
  const e = err ?? {};
  const out = {
    kind: e.kind ?? (e instanceof RangeError || e instanceof TypeError ? "invalid" : "error"),
    time: Number.isFinite(e.time) ? e.time : null,
    robot: e.robot ?? null,
    reason: e.reason ?? null,
    message: String(e.message ?? e),
  };
  return out;
}

/** One line for a failed run: when, which robot, why. */
export function errorLine(info) {
  const when = info.time !== null ? ` at t = ${formatNumber(info.time, 4)} s` : "";
  const who = info.robot ? `, robot ${info.robot}` : "";
  const why = info.reason ? `: ${info.reason}` : "";
  const head = info.kind === "invalid" ? "invalid value" : `run stopped (${info.kind})`;
  // a stopped run's message restates its time, robot and reason: say them once
  const tail = info.message && !info.reason ? ` — ${info.message}` : "";
  return `${head}${when}${who}${why}${tail}`;
}

/** The robots' signals a panel draws or checks (and its worker transfers). */
export const SIGNALS = ["x", "y", "theta", "v", "omega", "sigma", "phi", "e_sigma", "e_phi"];

/** The engine's result with every signal as a Float64Array, and the buffers to transfer. */
export function packResult(raw) {
  const buffers = [];
  const arr = (a) => {
    const f = a instanceof Float64Array ? a : Float64Array.from(a ?? []);
    const copy = f.buffer.byteLength === f.byteLength ? f : f.slice();
    if (!buffers.includes(copy.buffer)) buffers.push(copy.buffer);
    return copy;
  };
  const robots = {};
  for (const [name, sig] of Object.entries(raw.robots)) {
    robots[name] = {};
    for (const k of SIGNALS) if (sig[k] !== undefined && sig[k] !== null) robots[name][k] = arr(sig[k]);
  }
  return { result: { t: arr(raw.t), robots, metrics: raw.metrics }, buffers };
}

/** wrap to [-pi, pi) as formation_lib.geometry.wrap_angle. */
export function wrapAngle(a) {
  const twoPi = 2 * Math.PI;
  return ((((a + Math.PI) % twoPi) + twoPi) % twoPi) - Math.PI;
}

/**
 * What a screen reader says for a slider: "k = 2.5 1/s" (issue 26). `label` loses a unit it
 * carries in parentheses ("v (m/s)" -> "v"); `unit` is added unless `shown` has its own
 * ("100 Hz" for a log-scale slider).
 */
export function valueText(label, shown, unit = "") {
  const name = String(label).replace(/\s*\([^)]*\)\s*$/, "");
  const bare = /^[-−]?[\d.]+(e[-+]?\d+)?$/.test(String(shown).trim());
  return `${name} = ${shown}${unit && bare ? ` ${unit}` : ""}`;
}

/** A DOM element: attributes (`text` sets its text, `class` its class; null, undefined and
 * false are left out, true is an empty attribute) and children (falsy ones skipped). */
export function el(tag, attrs = {}, ...children) {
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

/**
 * The samples a time chart needs to draw `series` (arrays over the increasing times `t`) as
 * the full series would look `columns` pixel columns wide: the chart's x range, t[0] to
 * t[last], cut into `columns` equal columns; in each column, for every series, its first and
 * last sample and the samples of its minimum and maximum (and any non-finite sample, so that
 * a gap stays a gap). Drawing only changes between samples of one column, which a 1 px
 * column does not show; every kept point is a sample itself (no averaging), and the metrics
 * never see this, they use every sample.
 *
 * @param {Float64Array} t  sample times (s), increasing
 * @param {Float64Array[]} series  one array per curve, each as long as `t`
 * @param {number} columns  pixel columns of the plot area (device pixels), >= 1
 * @returns {Int32Array} the kept sample indices, increasing (all of them when there are
 *   fewer samples than four per column)
 */
export function decimationIndices(t, series, columns) {
  const n = t.length;
  if (!Number.isInteger(columns) || columns < 1) {
    throw new RangeError(`columns must be an integer >= 1 (pixel columns), got ${columns}`);
  }
  const all = () => Int32Array.from({ length: n }, (_, i) => i);
  const span = t[n - 1] - t[0];
  if (n <= 4 * columns || !(span > 0)) return all();
  // starts[k]: the first sample of the k-th column that holds any (then n, the end)
  const scale = columns / span;
  const starts = [0];
  for (let i = 1, prev = 0; i < n; i++) {
    const c = Math.min(columns - 1, Math.floor((t[i] - t[0]) * scale));
    if (c !== prev) { starts.push(i); prev = c; }
  }
  starts.push(n);
  const keep = new Uint8Array(n);
  for (const y of series) {
    for (let c = 0; c + 1 < starts.length; c++) {
      const first = starts[c], last = starts[c + 1] - 1;
      let lo = -1, hi = -1;
      for (let i = first; i <= last; i++) {
        const v = y[i];
        if (!Number.isFinite(v)) { keep[i] = 1; continue; }
        if (lo < 0 || v < y[lo]) lo = i;
        if (hi < 0 || v > y[hi]) hi = i;
      }
      keep[first] = keep[last] = 1;
      if (lo >= 0) keep[lo] = keep[hi] = 1;
    }
  }
  let count = 0;
  for (let i = 0; i < n; i++) count += keep[i];
  const out = new Int32Array(count);
  for (let i = 0, j = 0; i < n; i++) if (keep[i]) out[j++] = i;
  return out;
}

/** `a` at the indices `idx` (a Float64Array). */
export function pick(a, idx) {
  const out = new Float64Array(idx.length);
  for (let j = 0; j < idx.length; j++) out[j] = a[idx[j]];
  return out;
}

/** The decimals of a number as written (0.25: 2), at most 9. */
function decimalsOf(x) {
  for (let d = 0; d < 9; d++) if (Math.abs(Math.round(x * 10 ** d) - x * 10 ** d) < 1e-9) return d;
  return 9;
}

/**
 * The value a key press gives a range input with `control`'s min, max and step (Chromium's
 * RangeInputType: ArrowRight/ArrowUp one step up, ArrowLeft/ArrowDown one down, PageUp and
 * PageDown a tenth of the range (at least a step), Home the minimum, End the maximum; the
 * result clamped to the range and to a whole number of steps from the minimum), as the
 * number Number(input.value) reads; null for another key.
 *
 * @param {{min: number, max: number, step: number}} control  the slider (min < max, step > 0)
 * @param {number} value  the slider's value now (Number(input.value))
 * @param {string} key  KeyboardEvent.key
 */
export function keyValue(control, value, key) {
  const { min, max, step } = control;
  if (!(step > 0) || !(max > min)) {
    throw new RangeError(`control needs min < max and step > 0, got min ${min}, max ${max}, step ${step}`);
  }
  const big = Math.max((max - min) / 10, step);
  const moves = { ArrowRight: step, ArrowUp: step, ArrowLeft: -step, ArrowDown: -step,
                  PageUp: big, PageDown: -big };
  let v;
  if (key === "Home") v = min;
  else if (key === "End") v = max;
  else if (key in moves) v = value + moves[key];
  else return null;
  v = Math.min(max, Math.max(min, v));
  // a whole number of steps, as Chromium rounds its decimals (half away from zero)
  let n = Math.round(Number(((v - min) / step).toFixed(6)));
  if (min + n * step > max + 1e-9 * step) n -= 1;
  const d = Math.max(decimalsOf(min), decimalsOf(step));
  return Number((min + n * step).toFixed(d));
}

/**
 * The values a reader's next keyboard moves give a slider at `value`, the likeliest first:
 * one step on in the direction of its last move, one step back, a page step on, a page step
 * back, then the far end and the near end; each once, none equal to `value`, at most `count`.
 *
 * @param {{min: number, max: number, step: number}} control  the slider
 * @param {number} value  its value now
 * @param {number} [direction]  its last move's sign (+1 up, -1 down)
 * @param {number} [count]  the most values (>= 0)
 */
export function aheadValues(control, value, direction = 1, count = 4) {
  if (!Number.isInteger(count) || count < 0) {
    throw new RangeError(`count must be an integer >= 0 (values), got ${count}`);
  }
  const [on, back, pageOn, pageBack, far, near] = direction < 0
    ? ["ArrowLeft", "ArrowRight", "PageDown", "PageUp", "Home", "End"]
    : ["ArrowRight", "ArrowLeft", "PageUp", "PageDown", "End", "Home"];
  const out = [];
  for (const key of [on, back, pageOn, pageBack, far, near]) {
    const v = keyValue(control, value, key);
    if (out.length < count && v !== value && !out.includes(v)) out.push(v);
  }
  return out;
}
