// Scenario JSON -> validated scenario -> kernel arrays. Hand-written port of
// formation_lib.scenario.scenario_from_dict, controllers/motions/realism *_from_spec and
// simulator.Formation.from_scenario: same keys, same defaults, same range rules, and
// messages worded as the Python ones. The cross-check (tests/test_js_engine.py) runs the
// same JSON through both.

import * as K from "./kernel.gen.mjs";
import { zeros, pyround, row } from "./runtime.mjs";
import { isFloatLiteral } from "./json.mjs";

export const LEADER_NAME = "leader";
/** Most integration steps duration / dt in one run (scenario.MAX_STEPS). */
export const MAX_STEPS = 50000000;
/** Deepest nesting of the free-form tables notes and thesis (scenario.MAX_NESTING). */
export const MAX_NESTING = 32;

/** A scenario that breaks the schema or a range rule (kind "invalid"). */
export class ScenarioInvalid extends Error {
  constructor(message, robot = null) {
    super(message);
    this.name = "ScenarioInvalid";
    this.robot = robot;
  }
}

function bad(message, robot = null) { throw new ScenarioInvalid(message, robot); }

/** Python repr of a string: the same quotes and escapes, so a message never holds a raw
 * control character (a newline in a name stays "\\n", as Python prints it). */
function pyStr(v) {
  const quote = v.includes("'") && !v.includes('"') ? '"' : "'";
  let out = "";
  for (const ch of v) {
    const code = ch.codePointAt(0);
    if (ch === "\\") out += "\\\\";
    else if (ch === quote) out += "\\" + ch;
    else if (ch === "\n") out += "\\n";
    else if (ch === "\r") out += "\\r";
    else if (ch === "\t") out += "\\t";
    else if (code < 0x20 || code === 0x7f) out += "\\x" + code.toString(16).padStart(2, "0");
    else if (code >= 0x80 && code < 0xa0) out += "\\x" + code.toString(16).padStart(2, "0");
    else out += ch;
  }
  return quote + out + quote;
}

/** Python repr of a JSON value, for messages. */
export function pyRepr(v) {
  if (v === null || v === undefined) return "None";
  if (v === true) return "True";
  if (v === false) return "False";
  if (typeof v === "number") {
    if (Number.isNaN(v)) return "nan";
    if (!Number.isFinite(v)) return v > 0 ? "inf" : "-inf";
    return String(v);
  }
  if (typeof v === "string") return pyStr(v);
  if (Array.isArray(v)) return "[" + v.map(pyRepr).join(", ") + "]";
  return "{" + Object.entries(v).map(([k, x]) => `'${k}': ${pyRepr(x)}`).join(", ") + "}";
}

/** Python's ``format(x, 'g')`` with ``p`` significant digits. */
export function fmtG(x, p = 6) {
  if (x === 0) return Object.is(x, -0) ? "-0" : "0";
  if (!Number.isFinite(x)) return Number.isNaN(x) ? "nan" : (x > 0 ? "inf" : "-inf");
  const e = x.toExponential(p - 1);
  const exp = parseInt(e.slice(e.indexOf("e") + 1), 10);
  const strip = (s) => (s.includes(".") ? s.replace(/0+$/, "").replace(/\.$/, "") : s);
  if (exp < -4 || exp >= p) {
    const mant = strip(e.slice(0, e.indexOf("e")));
    const sign = exp < 0 ? "-" : "+";
    return `${mant}e${sign}${String(Math.abs(exp)).padStart(2, "0")}`;
  }
  return strip(x.toFixed(Math.max(0, p - 1 - exp)));
}

const isTable = (v) => v !== null && typeof v === "object" && !Array.isArray(v);
// own properties only: "toString", "constructor" or "__proto__" are not kinds or keys
const has = (obj, key) => Object.hasOwn(obj, key);
/** Python's ``int`` test of a JSON value: integral, and not written as "1.0" or "1e2". */
const isInt = (holder, key) => Number.isInteger(holder[key]) && !isFloatLiteral(holder, key);
/** 2^53: the largest integer float64 holds exactly (controllers._MAX_EXACT_INTEGER). */
const MAX_EXACT_INTEGER = 2 ** 53;
const isNumber = (v) => typeof v === "number";

function number(where, value, low = null, lowOpen = true, unit = "") {
  if (!isNumber(value)) bad(`${where} must be a number, got ${pyRepr(value)}`);
  if (!Number.isFinite(value)) bad(`${where} must be finite, got ${pyRepr(value)}`);
  if (low !== null && ((lowOpen && value <= low) || (!lowOpen && value < low))) {
    const op = lowOpen ? ">" : ">=";
    bad(`${where} must be ${op} ${fmtG(low)}${unit ? " " + unit : ""}, got ${pyRepr(value)}`);
  }
  return value;
}

// errors.check_finite / check_positive / check_nonnegative
function finite(name, value) {
  if (!isNumber(value)) bad(`${name} must be a number, got ${pyRepr(value)}`);
  if (!Number.isFinite(value)) bad(`${name} must be finite, got ${pyRepr(value)}`);
  return value;
}
function positive(name, value, unit = "") {
  finite(name, value);
  if (value <= 0) bad(`${name} must be > 0${unit ? " " + unit : ""}, got ${pyRepr(value)}`);
  return value;
}
function nonnegative(name, value, unit = "") {
  finite(name, value);
  if (value < 0) bad(`${name} must be >= 0${unit ? " " + unit : ""}, got ${pyRepr(value)}`);
  return value;
}

function pose(where, value) {
  if (!Array.isArray(value)) bad(`${where} must be a list [x, y, theta], got ${pyRepr(value)}`);
  if (value.length !== 3) {
    bad(`${where} must have 3 entries [x, y, theta], got ${value.length}`);
  }
  return value.map((v, n) => number(`${where}[${n}]`, v));
}

function checkKeys(where, data, allowed, required) {
  for (const key of required) if (!has(data, key)) bad(`${where}${key} is missing`);
  for (const key of Object.keys(data)) {
    if (!allowed.includes(key)) {
      bad(`${where}${key}: unknown key; allowed: ${[...allowed].sort().join(", ")}`);
    }
  }
}

// ------------------------------------------------------------------ controllers

const CONTROLLER_DEFAULTS = {
  ism: { lambda: 1.0, k: 7.0, epsilon: 0.01, q: 1, p: 1, gain_matrix: "diagonal",
         start_on_surface: false },
  pid: { kp: 2.0, ki: 4.0, kd: 0.2, tau: 0.01, variant: "corrected" },
  backstepping: { k1: 10.0, k2: 2.0, k3: 1.0, variant: "corrected" },
};
const CONTROLLER_ALIASES = { bs: "backstepping", smc: "ism", itsm: "ism" };
const PID_VARIANTS = ["corrected", "printed", "structural", "rescaled"];
const CONTROLLER_KIND_CODE = { ism: K.KIND_ISM, pid: K.KIND_PID, backstepping: K.KIND_BS };
/** Names of the controller internals (AUX columns) and states, as controllers.py names them. */
export const INTERNAL_NAMES = {
  ism: ["S_sigma", "S_phi"], pid: ["E_tau", "E_v", "dE_tau", "dE_v"],
  backstepping: ["x_fe", "y_fe", "theta_fe", "V"],
};
export const STATE_NAMES = {
  ism: ["integral_sigma", "integral_phi"],
  pid: ["integral_tau", "integral_v", "filter_tau", "filter_v"],
  backstepping: ["theta_d"],
};

function choice(name, value, allowed) {
  if (!allowed.includes(value)) {
    bad(`${name} must be one of ${allowed.map(pyRepr).join(", ")}, got ${pyRepr(value)}`);
  }
  return value;
}

function oddPositive(name, holder, key) {
  const value = holder[key];
  if (!isInt(holder, key) || value <= 0 || value % 2 === 0) {
    bad(`${name} must be a positive odd integer, got ${pyRepr(value)}`);
  }
  if (value > MAX_EXACT_INTEGER) {
    bad(`${name} must be at most 2^53 = ${MAX_EXACT_INTEGER}, got ${pyRepr(value)}`);
  }
  return value;
}

/** controllers.controller_from_spec: the controller with every default filled in. */
export function controllerFromSpec(spec, where = "controller") {
  if (!isTable(spec)) bad(`${where} must be a table like { kind = "ism", ... }, got ${pyRepr(spec)}`);
  if (!has(spec, "kind") || spec.kind === null) {
    bad(`${where}.kind is missing; allowed: ism, pid, backstepping`);
  }
  if (typeof spec.kind !== "string") {
    bad(`${where}.kind must be one of ism, pid, backstepping, got ${pyRepr(spec.kind)}`);
  }
  let kind = spec.kind.toLowerCase();
  if (has(CONTROLLER_ALIASES, kind)) kind = CONTROLLER_ALIASES[kind];
  if (!has(CONTROLLER_DEFAULTS, kind)) {
    bad(`${where}.kind must be one of ism, pid, backstepping, got ${pyRepr(spec.kind)}`);
  }
  const out = { kind, ...CONTROLLER_DEFAULTS[kind] };
  const keys = Object.keys(CONTROLLER_DEFAULTS[kind]);
  for (const [key, value] of Object.entries(spec)) {
    if (key === "kind") continue;
    if (!keys.includes(key)) {
      bad(`${where}: unknown key '${key}' for kind '${kind}'; allowed: ${keys.join(", ")}`);
    }
    out[key] = value;
  }
  const w = (name) => `${where}.${name}`;
  if (kind === "ism") {
    positive(w("lambda"), out.lambda, "1/s");
    positive(w("k"), out.k);
    nonnegative(w("epsilon"), out.epsilon);
    oddPositive(w("q"), has(spec, "q") ? spec : out, "q");
    oddPositive(w("p"), has(spec, "p") ? spec : out, "p");
    if (out.q > out.p) bad(`${where}.q/p must be <= 1 (q <= p), got q=${out.q}, p=${out.p}`);
    choice(w("gain_matrix"), out.gain_matrix, ["diagonal", "printed"]);
    if (typeof out.start_on_surface !== "boolean") {
      bad(`${where}.start_on_surface must be true or false, got ${pyRepr(out.start_on_surface)}`);
    }
  } else if (kind === "pid") {
    nonnegative(w("kp"), out.kp, "1/s");
    nonnegative(w("ki"), out.ki, "1/s^2");
    nonnegative(w("kd"), out.kd);
    positive(w("tau"), out.tau, "s");
    choice(w("variant"), out.variant, PID_VARIANTS);
  } else {
    positive(w("k1"), out.k1, "1/s");
    positive(w("k2"), out.k2, "1/s");
    positive(w("k3"), out.k3, "m/(s rad)");
    choice(w("variant"), out.variant, ["corrected", "printed"]);
  }
  return out;
}

/** Controller.params(): the kernel's parameter row. */
export function controllerParams(ctrl) {
  const out = new Float64Array(K.N_PARAMS);
  if (ctrl.kind === "ism") {
    out.set([ctrl.lambda, ctrl.k, ctrl.epsilon, ctrl.q / ctrl.p,
             ctrl.gain_matrix === "printed" ? 1.0 : 0.0, ctrl.start_on_surface ? 1.0 : 0.0]);
  } else if (ctrl.kind === "pid") {
    out.set([ctrl.kp, ctrl.ki, ctrl.kd, ctrl.tau, PID_VARIANTS.indexOf(ctrl.variant)]);
  } else {
    out.set([ctrl.k1, ctrl.k2, ctrl.k3, ctrl.variant === "printed" ? 1.0 : 0.0]);
  }
  return out;
}

// ------------------------------------------------------------------ motions

const MOTION_KEYS = {
  constant: ["v", "omega"],
  piecewise: ["segments"],
  s_path: ["v", "omega_amplitude", "period"],
  track: ["path", "size", "period", "speed", "radius", "kx", "ky", "ktheta"],
};
const MOTION_DEFAULTS = {
  constant: { v: 1.0, omega: 0.0 },
  piecewise: {},
  s_path: { v: 1.0, omega_amplitude: 1.0, period: 10.0 },
  track: { path: "figure_eight", size: 4.0, period: 20.0, speed: 1.0, radius: 2.0, kx: 3.0,
           ky: 10.0, ktheta: 4.0 },
};
const PATHS = { line: 0, circle: 1, figure_eight: 2 };

/** motions.motion_from_spec, with defaults filled in. */
export function motionFromSpec(spec, where = "leader.motion") {
  if (!isTable(spec)) {
    bad(`${where} must be a table like { kind = "constant", v = 1.0, omega = 0.0 }, got ${pyRepr(spec)}`);
  }
  const kind = spec.kind;
  if (typeof kind !== "string" || !has(MOTION_KEYS, kind)) {
    bad(`${where}.kind must be one of constant, piecewise, s_path, track, got ${pyRepr(kind)}`);
  }
  const extra = Object.keys(spec).filter((k) => k !== "kind" && !MOTION_KEYS[kind].includes(k));
  if (extra.length) {
    bad(`${where}: unknown key '${extra.sort()[0]}' for kind '${kind}'; allowed: ` +
        `${[...MOTION_KEYS[kind]].sort().join(", ")}`);
  }
  const out = { kind, ...MOTION_DEFAULTS[kind] };
  for (const [k, v] of Object.entries(spec)) if (k !== "kind") out[k] = v;
  const w = (name) => `${where}.${name}`;
  if (kind === "constant") {
    for (const key of ["v", "omega"]) if (!has(spec, key)) bad(`${where}.${key} is missing (a number)`);
    finite(w("v"), out.v);
    finite(w("omega"), out.omega);
  } else if (kind === "piecewise") {
    if (!has(spec, "segments")) bad(`${where}.segments is missing ([[t_start, v, omega], ...])`);
    const segs = spec.segments;
    if (!Array.isArray(segs)) {
      bad(`${where}.segments must be a list of [t_start, v, omega], got ${pyRepr(segs)}`);
    }
    if (segs.length === 0) bad(`${where}.segments must have at least one [t_start, v, omega]`);
    let last = -Infinity;
    segs.forEach((row, n) => {
      if (!Array.isArray(row) || row.length !== 3) {
        bad(`${where}.segments[${n}] must be [t_start, v, omega], got ${pyRepr(row)}`);
      }
      const t0 = finite(`${where}.segments[${n}].t_start`, row[0]);
      finite(`${where}.segments[${n}].v`, row[1]);
      finite(`${where}.segments[${n}].omega`, row[2]);
      if (n === 0 && t0 !== 0) bad(`${where}.segments[0].t_start must be 0, got ${pyRepr(t0)}`);
      if (t0 <= last) {
        bad(`${where}.segments[${n}].t_start must be > ${pyRepr(last)} (strictly increasing), ` +
            `got ${pyRepr(t0)}`);
      }
      last = t0;
    });
    out.segments = segs.map((r) => r.slice());
  } else if (kind === "s_path") {
    finite(w("v"), out.v);
    finite(w("omega_amplitude"), out.omega_amplitude);
    positive(w("period"), out.period, "s");
  } else {
    if (typeof out.path !== "string" || !has(PATHS, out.path)) {
      bad(`${where}.path must be one of line, circle, figure_eight, got ${pyRepr(out.path)}`);
    }
    positive(w("size"), out.size, "m");
    positive(w("period"), out.period, "s");
    positive(w("speed"), out.speed, "m/s");
    positive(w("radius"), out.radius, "m");
    positive(w("kx"), out.kx, "1/s");
    positive(w("ky"), out.ky, "1/m^2");
    positive(w("ktheta"), out.ktheta, "1/m");
  }
  return out;
}

/** Motion.params(segment_offset): the kernel's parameter row of the leader. */
export function motionParams(m, offset = 0) {
  const out = new Float64Array(K.N_PARAMS);
  if (m.kind === "constant") out.set([K.MOTION_CONSTANT, m.v, m.omega]);
  else if (m.kind === "piecewise") out.set([K.MOTION_PIECEWISE, offset, m.segments.length]);
  else if (m.kind === "s_path") out.set([K.MOTION_S_PATH, m.v, m.omega_amplitude, m.period]);
  else {
    const code = PATHS[m.path];
    const [p0, p1] = code === 0 ? [m.speed, 0.0] : code === 1 ? [m.radius, m.speed]
      : [m.size, m.period];
    out.set([K.MOTION_TRACK, code, p0, p1, m.kx, m.ky, m.ktheta]);
  }
  return out;
}

// ------------------------------------------------------------------ realism

function num(where, value, { positive: pos = false, nonneg = false } = {}) {
  if (!isNumber(value)) bad(`${where} must be a number, got ${pyRepr(value)}`);
  if (!Number.isFinite(value)) bad(`${where} must be finite, got ${pyRepr(value)}`);
  if (pos && value <= 0) bad(`${where} must be > 0, got ${pyRepr(value)}`);
  if (nonneg && value < 0) bad(`${where} must be >= 0, got ${pyRepr(value)}`);
  return value;
}

function table(where, spec, allowed) {
  if (!isTable(spec)) bad(`${where} must be a table, got ${pyRepr(spec)}`);
  for (const key of Object.keys(spec)) {
    if (!allowed.includes(key)) {
      bad(`${where}.${key}: unknown key; allowed: ${[...allowed].sort().join(", ")}`);
    }
  }
  return spec;
}

const LIMIT_KEYS = ["v_max", "omega_max", "wheel_radius", "track", "wheel_speed_max"];

function limitsFromSpec(spec, where, base = null) {
  table(where, spec, LIMIT_KEYS);
  const data = base ? { ...base } : { v_max: Infinity, omega_max: Infinity, wheel_radius: 0.0,
                                      track: 0.0, wheel_speed_max: Infinity };
  for (const [k, v] of Object.entries(spec)) data[k] = num(`${where}.${k}`, v, { positive: true });
  const wheel = ["wheel_radius", "track", "wheel_speed_max"].filter((k) => has(spec, k));
  if (wheel.length && wheel.length !== 3 && !(base && base.wheel_radius > 0)) {
    bad(`${where}: wheel limits need wheel_radius, track and wheel_speed_max together, ` +
        `got only ${wheel.join(", ")}`);
  }
  return data;
}

const DIST_KEYS = ["v_bias", "v_amplitude", "omega_bias", "omega_amplitude", "frequency"];

function disturbanceFromSpec(spec, where) {
  table(where, spec, DIST_KEYS);
  const data = Object.fromEntries(DIST_KEYS.map((k) => [k, 0.0]));
  for (const [k, v] of Object.entries(spec)) {
    data[k] = num(`${where}.${k}`, v, { nonneg: k === "frequency" });
  }
  return data;
}

function safetyFromSpec(spec, where) {
  table(where, spec, ["d_safe", "alpha"]);
  const data = { d_safe: 0.3, alpha: 5.0 };
  for (const [k, v] of Object.entries(spec)) data[k] = num(`${where}.${k}`, v, { positive: true });
  return data;
}

function noiseFromSpec(spec, where) {
  table(where, spec, ["position_std", "heading_std", "seed"]);
  const data = { position_std: 0.0, heading_std: 0.0, seed: 0 };
  for (const [k, v] of Object.entries(spec)) {
    if (k === "seed") {
      if (!isInt(spec, k) || v < 0) bad(`${where}.seed must be an integer >= 0, got ${pyRepr(v)}`);
      data.seed = v;
    } else {
      data[k] = num(`${where}.${k}`, v, { nonneg: true });
    }
  }
  return data;
}

function obstacleFromSpec(spec, where) {
  table(where, spec, ["center", "radius"]);
  for (const key of ["center", "radius"]) if (!has(spec, key)) bad(`${where}.${key} is missing`);
  const c = spec.center;
  if (!Array.isArray(c) || c.length !== 2) bad(`${where}.center must be [x, y], got ${pyRepr(c)}`);
  return { center: [num(`${where}.center[0]`, c[0]), num(`${where}.center[1]`, c[1])],
           radius: num(`${where}.radius`, spec.radius, { positive: true }) };
}

// ------------------------------------------------------------------ scenario

const TOP_KEYS = ["name", "description", "duration", "dt", "c", "leader", "followers",
                  "sigma_min", "record_every", "sampling", "notes", "thesis", "noise",
                  "obstacles", "limits", "disturbance", "safety"];
const REQUIRED_TOP = ["name", "duration", "dt", "c", "leader", "followers"];
const FOLLOWER_KEYS = ["name", "leader", "pose", "sigma_d", "phi_d", "controller", "c",
                       "c_model", "limits", "disturbance", "safety"];
const REQUIRED_FOLLOWER = ["name", "leader", "pose", "sigma_d", "phi_d", "controller"];

/**
 * scenario.scenario_from_dict: validate a scenario (the TOML schema as JSON) and return it
 * with every default filled in. Throws ScenarioInvalid with the Python wording.
 */
export function scenarioFromDict(data) {
  if (!isTable(data)) bad(`a scenario must be a table, got ${Array.isArray(data) ? "list" : typeof data}`);
  checkKeys("", data, TOP_KEYS, REQUIRED_TOP);
  const name = data.name;
  if (typeof name !== "string" || !name) bad(`name must be a non-empty string, got ${pyRepr(name)}`);
  if (/\p{Cc}/u.test(name)) bad(`name must not contain control characters, got ${pyRepr(name)}`);
  const duration = number("duration", data.duration, 0.0, true, "s");
  const dt = number("dt", data.dt, 0.0, true, "s");
  if (dt > duration) bad(`dt must be <= duration (${fmtG(duration)} s), got ${pyRepr(dt)}`);
  const steps = duration / dt;
  if (steps > MAX_STEPS) {
    bad(`duration/dt must be <= ${fmtG(MAX_STEPS, 3)} steps, got ${fmtG(steps, 3)} ` +
        `(duration ${fmtG(duration)} s, dt ${fmtG(dt)} s)`);
  }
  if (Math.abs(steps - pyround(steps)) > 1e-9 * steps) {
    bad(`duration must be a whole number of steps dt: duration ${fmtG(duration)} s / dt ` +
        `${fmtG(dt)} s = ${fmtG(steps)} steps (the run would end at ` +
        `${fmtG(Math.ceil(steps) * dt)} s or ${fmtG(Math.floor(steps) * dt)} s)`);
  }
  const nSteps = pyround(steps);
  const c = number("c", data.c, 0.0, true, "m");
  const sigma_min = number("sigma_min", has(data, "sigma_min") ? data.sigma_min : 1.0e-3, 0.0,
                           true, "m");
  const record_every = has(data, "record_every") ? data.record_every : 1;
  if ((has(data, "record_every") && !isInt(data, "record_every")) || !(record_every >= 1)) {
    bad(`record_every must be an integer >= 1, got ${pyRepr(record_every)}`);
  }
  if (record_every > nSteps) {
    bad(`record_every must be <= the number of steps (${nSteps} = duration / dt), got ` +
        `${pyRepr(record_every)}: a single sample would make every error index 0`);
  }
  const description = has(data, "description") ? data.description : "";
  if (typeof description !== "string") bad(`description must be a string, got ${pyRepr(description)}`);

  let sampling_rate = null;
  let sampling_delay = 0.0;
  if (has(data, "sampling")) {
    const samp = data.sampling;
    if (!isTable(samp)) bad(`sampling must be a table like {rate = 50.0}, got ${pyRepr(samp)}`);
    checkKeys("sampling.", samp, ["rate", "delay"], ["rate"]);
    sampling_rate = number("sampling.rate", samp.rate, 0.0, true, "Hz");
    if (sampling_rate * duration < 1.0) {
      bad(`sampling.rate must be >= 1/duration = ${fmtG(1 / duration)} Hz (at least one ` +
          `control period per run), got ${pyRepr(sampling_rate)}`);
    }
    if (sampling_rate * dt > 1.0 + 1e-12) {
      bad(`sampling.rate must be <= 1/dt = ${fmtG(1 / dt)} Hz, got ${pyRepr(sampling_rate)}`);
    }
    const perStep = 1.0 / (sampling_rate * dt);
    if (Math.abs(perStep - pyround(perStep)) > 1e-6) {
      bad(`sampling.rate must make 1/(rate dt) a whole number of steps (dt = ${fmtG(dt)} s), ` +
          `got ${pyRepr(sampling_rate)} (${fmtG(perStep, 4)} steps)`);
    }
    sampling_delay = number("sampling.delay", has(samp, "delay") ? samp.delay : 0.0, 0.0, false, "s");
    const period = 1.0 / sampling_rate;
    const nDelay = sampling_delay / period;
    if (Math.abs(nDelay - pyround(nDelay)) > 1e-6 || nDelay > 1000) {
      bad(`sampling.delay must be a whole number (<= 1000) of control periods of ` +
          `${fmtG(period)} s, got ${pyRepr(sampling_delay)}`);
    }
  }
  let noise = null;
  if (has(data, "noise")) {
    noise = noiseFromSpec(data.noise, "noise");
    if (sampling_rate === null) {
      bad("noise needs sampled-data control: add [sampling] rate = ... (noise is drawn once " +
          "per control sample)");
    }
  }
  const obstacles = [];
  if (has(data, "obstacles")) {
    if (!Array.isArray(data.obstacles)) {
      bad(`obstacles must be an array of tables ([[obstacles]]), got ${pyRepr(data.obstacles)}`);
    }
    data.obstacles.forEach((o, n) => obstacles.push(obstacleFromSpec(o, `obstacles[${n}]`)));
    if (obstacles.length > 32) bad(`obstacles: at most 32 allowed, got ${obstacles.length}`);
  }
  const defaultLimits = has(data, "limits") ? limitsFromSpec(data.limits, "limits") : null;
  const defaultDist = has(data, "disturbance")
    ? disturbanceFromSpec(data.disturbance, "disturbance") : null;
  const defaultSafety = has(data, "safety") ? safetyFromSpec(data.safety, "safety") : null;
  for (const free of ["notes", "thesis"]) {
    if (has(data, free) && !isTable(data[free])) bad(`${free} must be a table, got ${pyRepr(data[free])}`);
    if (has(data, free) && nesting(data[free]) > MAX_NESTING) {
      bad(`${free} is nested too deeply: at most ${MAX_NESTING} levels of tables or arrays`);
    }
  }

  const lead = data.leader;
  if (!isTable(lead)) bad(`leader must be a table with pose and motion, got ${pyRepr(lead)}`);
  checkKeys("leader.", lead, ["pose", "motion"], ["pose", "motion"]);
  const leaderPose = pose("leader.pose", lead.pose);
  const motion = motionFromSpec(lead.motion, "leader.motion");

  const raw = data.followers;
  if (!Array.isArray(raw)) bad(`followers must be an array of tables ([[followers]]), got ${pyRepr(raw)}`);
  const followers = [];
  const names = new Set([LEADER_NAME]);
  raw.forEach((f, n) => {
    const where = `followers[${n}].`;
    if (!isTable(f)) bad(`followers[${n}] must be a table, got ${pyRepr(f)}`);
    const robot = typeof f.name === "string" ? f.name : null;
    try {
      checkKeys(where, f, FOLLOWER_KEYS, REQUIRED_FOLLOWER);
      const fname = robotName(`${where}name`, f.name);
      if (names.has(fname)) {
        bad(`${where}name '${fname}' is used twice (or is the reserved name '${LEADER_NAME}')`);
      }
      names.add(fname);
      if (typeof f.leader !== "string") bad(`${where}leader must be a robot name, got ${pyRepr(f.leader)}`);
      const fleader = f.leader.normalize("NFC");
      const fpose = pose(`${where}pose`, f.pose);
      const sigma_d = number(`${where}sigma_d`, f.sigma_d, 0.0, true, "m");
      const phi_d = number(`${where}phi_d`, f.phi_d);
      const fc = has(f, "c") ? number(`${where}c`, f.c, 0.0, true, "m") : null;
      const c_model = has(f, "c_model") ? number(`${where}c_model`, f.c_model, 0.0, true, "m")
        : null;
      const controller = controllerFromSpec(f.controller, `${where}controller`);
      const limits = has(f, "limits") ? limitsFromSpec(f.limits, `${where}limits`, defaultLimits)
        : defaultLimits;
      const disturbance = has(f, "disturbance")
        ? disturbanceFromSpec(f.disturbance, `${where}disturbance`) : defaultDist;
      const safety = has(f, "safety") ? safetyFromSpec(f.safety, `${where}safety`) : defaultSafety;
      followers.push({ name: fname, leader: fleader, pose: fpose, sigma_d, phi_d, controller,
                       c: fc, c_model, limits, disturbance, safety });
    } catch (exc) {
      if (exc instanceof ScenarioInvalid && exc.robot === null) exc.robot = robot;
      throw exc;
    }
  });
  checkLeaders(followers, names);
  return { name, duration, dt, c, sigma_min, record_every, description, sampling_rate,
           sampling_delay, noise, obstacles, leader: { pose: leaderPose, motion }, followers,
           n_steps: nSteps };
}

/** scenario._robot_name: non-empty, no commas or control characters, NFC-normalised. */
function robotName(where, value) {
  if (typeof value !== "string" || !value || value.includes(",")) {
    bad(`${where} must be a non-empty string without commas, got ${pyRepr(value)}`);
  }
  if (/[\p{Cc}\p{Cf}\p{Zl}\p{Zp}\p{Cs}]/u.test(value)) {  // Cs: a lone surrogate
    bad(`${where} must not contain control characters, got ${pyRepr(value)}`);
  }
  return value.normalize("NFC");
}

/** Depth of nested tables and arrays (scenario._nesting). */
function nesting(value) {
  let deepest = 0;
  const stack = [[value, 0]];
  while (stack.length) {
    const [item, depth] = stack.pop();
    deepest = Math.max(deepest, depth);
    if (depth > MAX_NESTING) break;
    if (Array.isArray(item)) for (const v of item) stack.push([v, depth + 1]);
    else if (isTable(item)) for (const v of Object.values(item)) stack.push([v, depth + 1]);
  }
  return deepest;
}

/** scenario._check_leaders: every leader exists, every chain ends at the root. */
function checkLeaders(followers, names) {
  const byName = new Map(followers.map((f) => [f.name, f]));
  followers.forEach((f, n) => {
    if (f.leader !== LEADER_NAME && !byName.has(f.leader)) {
      bad(`followers[${n}].leader '${f.leader}' does not exist; robots: ` +
          `${[...names].sort().join(", ")}`, f.name);
    }
  });
  const done = new Set([LEADER_NAME]);
  followers.forEach((f, n) => {
    const path = [];
    const onPath = new Set();
    let cur = f.name;
    while (!done.has(cur)) {
      if (onPath.has(cur)) {
        const loop = [...path.slice(path.indexOf(cur)), cur];
        bad(`followers[${n}].leader: cycle of leaders ${loop.join(" -> ")}; every chain must ` +
            `end at '${LEADER_NAME}'`, f.name);
      }
      path.push(cur);
      onPath.add(cur);
      cur = byName.get(cur).leader;
    }
    for (const p of path) done.add(p);
  });
}

function rows2(list, width) {
  const out = zeros([list.length, width]);
  list.forEach((r, i) => row(out, i).set(r));
  return out;
}

/**
 * simulator.Formation.from_scenario: the kernel arrays of a validated scenario, robots in
 * topological order (stable in file order), the root leader first.
 */
export function formationFromScenario(sc) {
  const order = [];
  const placed = new Set([LEADER_NAME]);
  let pending = sc.followers.slice();
  while (pending.length) {
    const rest = [];
    for (const f of pending) {
      if (placed.has(f.leader)) {
        order.push(f);
        placed.add(f.name);
      } else {
        rest.push(f);
      }
    }
    if (rest.length === pending.length) bad("followers: cycle of leaders");
    pending = rest;
  }
  const names = [LEADER_NAME, ...order.map((f) => f.name)];
  const index = new Map(names.map((n, i) => [n, i]));
  const n = names.length;
  const parent = new Int32Array(n).fill(-1);  // int64 arrays in Python
  const kind = new Int32Array(n);
  const params = zeros([n, K.N_PARAMS]);
  const sigma_d = new Float64Array(n);
  const phi_d = new Float64Array(n);
  const c = new Float64Array(n).fill(sc.c);
  const poses = zeros([n, 3]);
  const m = sc.leader.motion;
  const segments = m.kind === "piecewise" ? rows2(m.segments, 3) : zeros([1, 3]);
  row(params, 0).set(motionParams(m, 0));
  row(poses, 0).set(sc.leader.pose);
  order.forEach((f, k) => {
    const i = k + 1;
    parent[i] = index.get(f.leader);
    kind[i] = CONTROLLER_KIND_CODE[f.controller.kind];
    row(params, i).set(controllerParams(f.controller));
    sigma_d[i] = f.sigma_d;
    phi_d[i] = f.phi_d;
    if (f.c !== null) c[i] = f.c;
    row(poses, i).set(f.pose);
  });
  const ext = zeros([n, K.N_EXT]);
  for (let i = 0; i < n; i++) {
    const e = row(ext, i);
    e[K.X_CMODEL] = c[i];
    e[K.X_VMAX] = Infinity;
    e[K.X_WMAX] = Infinity;
    e[K.X_WHEEL_MAX] = Infinity;
  }
  order.forEach((f, k) => {
    const e = row(ext, k + 1);
    if (f.c_model !== null) e[K.X_CMODEL] = f.c_model;
    if (f.limits !== null) {
      const L = f.limits;
      e.set([L.v_max, L.omega_max, L.wheel_radius, L.track, L.wheel_speed_max], K.X_VMAX);
    }
    if (f.disturbance !== null) {
      const D = f.disturbance;
      e.set([D.v_bias, D.v_amplitude, D.omega_bias, D.omega_amplitude, D.frequency], K.X_DV_BIAS);
    }
    if (f.safety !== null) {
      e[K.X_SAFE_ON] = 1.0;
      e[K.X_SAFE_D] = f.safety.d_safe;
      e[K.X_SAFE_ALPHA] = f.safety.alpha;
    }
  });
  const obstacles = zeros([Math.max(1, sc.obstacles.length), 3]);
  sc.obstacles.forEach((o, k) => row(obstacles, k).set([o.center[0], o.center[1], o.radius]));
  let delay = 0;
  if (sc.sampling_rate !== null) delay = Math.trunc(pyround(sc.sampling_delay * sc.sampling_rate));
  const noise = zeros([0, n, 3]);
  return { names, parent, kind, params, sigma_d, phi_d, c, poses, segments, ext, obstacles,
           n_obstacles: sc.obstacles.length, noise, delay_samples: delay,
           controllers: [null, ...order.map((f) => f.controller)] };
}
