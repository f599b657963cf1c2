// Scenario JSON -> validated scenario -> kernel arrays: formation_lib.scenario_from_dict,
// the controllers', motions' and realism *_from_spec and simulator.Formation.from_scenario.
// The rules are generated from Python: the tables (keys, defaults, ranges, units) as data
// (scenario.gen.mjs, from formation_lib/_rules.py), the message templates, the cross-field
// rules, the leader tree and the kernel rows as code translated from the Python functions
// (rules.gen.mjs, checks.gen.mjs, by tools/pyjs.py). This file holds the walk over the
// tables. The cross-checks (tests/test_js_engine.py, tests/test_invalid_corpus.py) run the
// same JSON through both.

import * as K from "./kernel.gen.mjs";
import { zeros, row } from "./runtime.mjs";
import { isFloatLiteral } from "./json.mjs";
import { SCHEMA as S } from "./scenario.gen.mjs";
import * as C from "./checks.gen.mjs";
import * as R from "./rules.gen.mjs";
import * as $py from "./py.mjs";

export const { LEADER_NAME, MAX_STEPS, MAX_NESTING } = S.limits;

/** A scenario that breaks the schema or a range rule (kind "invalid"). */
export class ScenarioInvalid extends Error {
  constructor(message, robot = null) {
    super(message);
    this.name = "ScenarioInvalid";
    this.robot = robot;
  }
}

function bad(message, robot = null) { throw new ScenarioInvalid(message, robot); }

/** A message from its template in the rules, as Python's str.format fills it. */
const msg = (name, args = {}) => $py.formatMap(R.MESSAGES[name], args);
const pyRepr = $py.repr;

const isTable = (v) => v !== null && typeof v === "object" && !Array.isArray(v);
// own properties only: "toString", "constructor" or "__proto__" are not kinds or keys
const has = (obj, key) => Object.hasOwn(obj, key);
/** Python's ``int`` test of a JSON value: integral, and not written as "1.0" or "1e2". */
const isInt = (holder, key) => Number.isInteger(holder[key]) && !isFloatLiteral(holder, key);

/** _rules.check: one field against its rule [check, unit, allowed]. */
function check(where, value, [name, unit, allowed], holder, key) {
  const got = pyRepr(value);
  if (has(S.bounds, name)) {
    C.finite(where, value);
    const message = R.number_message(where, value, name, unit);
    if (message) bad(message);
  } else if (name === "odd") {
    if (!isInt(holder, key) || value <= 0 || value % 2 === 0) bad(msg("odd", { where, got }));
    const max = S.limits.MAX_EXACT_INTEGER;
    if (value > max) bad(msg("odd_max", { where, max, got }));
  } else if (name === "count") {
    if (!isInt(holder, key) || value < 0) bad(msg("count", { where, got }));
  } else if (name === "bool") {
    if (typeof value !== "boolean") bad(msg("bool", { where, got }));
  } else if (typeof value !== "string" || !allowed.includes(value)) {
    const shown = allowed.map(name === "choice" ? pyRepr : String).join(", ");
    bad(msg("choice", { where, allowed: shown, got }));
  }
  return value;
}

/** scenario._field: field ``key`` of ``holder`` (or its default) checked by its rule. */
function field(table, prefix, holder, key) {
  const given = has(holder, key);
  return check(prefix + key, given ? holder[key] : table.defaults[key], table.fields[key],
               given ? holder : table.defaults, key);
}

/** The table's defaults (or ``base``), overridden by the given fields, each checked. */
function fields(prefix, spec, table, base = table.defaults) {
  const out = { ...base };
  for (const key of Object.keys(table.fields)) {
    if (has(spec, key)) out[key] = field(table, prefix, spec, key);
  }
  return out;
}

function checkKeys(where, data, allowed, required) {
  for (const key of required) if (!has(data, key)) bad(msg("missing", { where, key }));
  for (const key of Object.keys(data)) {
    if (!allowed.includes(key)) {
      bad(msg("unknown", { where, key, hint: "", allowed: [...allowed].sort().join(", ") }));
    }
  }
}

function pose(where, value) {
  if (!Array.isArray(value)) bad(msg("pose", { where, got: pyRepr(value) }));
  if (value.length !== 3) bad(msg("pose_length", { where, n: value.length }));
  return value.map((v, n) => check(`${where}[${n}]`, v, ["finite", ""]));
}

// ------------------------------------------------------------------ controllers

const namesOf = (what) => Object.fromEntries(Object.entries(S.controllers)
  .map(([kind, table]) => [kind, table[what]]));
/** Names of the controller internals (AUX columns) and states, as controllers.py names them. */
export const INTERNAL_NAMES = namesOf("internal_names");
export const STATE_NAMES = namesOf("state_names");

/** controllers.controller_from_spec: the controller with every default filled in. */
export function controllerFromSpec(spec, where = "controller") {
  if (!isTable(spec)) bad(`${where} must be a table like { kind = "ism", ... }, got ${pyRepr(spec)}`);
  const allowed = Object.keys(S.controllers).join(", ");
  if (!has(spec, "kind") || spec.kind === null) bad(msg("kind_missing", { where, allowed }));
  let kind = typeof spec.kind === "string" ? spec.kind.toLowerCase() : null;
  if (has(S.controller_aliases, kind)) kind = S.controller_aliases[kind];
  if (!has(S.controllers, kind)) bad(msg("kind", { where, allowed, got: pyRepr(spec.kind) }));
  const table = S.controllers[kind];
  for (const key of Object.keys(spec)) {
    if (key !== "kind" && !table.keys.includes(key)) {
      bad(msg("unknown_for_kind", { where, key: pyRepr(key), kind: pyRepr(kind),
                                    allowed: table.keys.join(", ") }));
    }
  }
  const out = { kind, ...fields(`${where}.`, spec, table) };
  if (kind === "ism") C.check_ratio(`${where}.`, out.q, out.p);
  return out;
}

/** Controller.params(): the kernel's parameter row. */
export const controllerParams = (ctrl) => R.fill_row(new Float64Array(K.N_PARAMS),
                                                    S.controllers[ctrl.kind].row, ctrl);

// ------------------------------------------------------------------ motions

/** motions.motion_from_spec, with defaults filled in. */
export function motionFromSpec(spec, where = "leader.motion") {
  if (!isTable(spec)) {
    bad(`${where} must be a table like { kind = "constant", v = 1.0, omega = 0.0 }, got ${pyRepr(spec)}`);
  }
  const kind = spec.kind;
  if (typeof kind !== "string" || !has(S.motions, kind)) {
    bad(msg("kind", { where, allowed: Object.keys(S.motions).join(", "), got: pyRepr(kind) }));
  }
  const table = S.motions[kind];
  const extra = Object.keys(spec).filter((k) => k !== "kind" && !table.keys.includes(k));
  if (extra.length) {
    bad(msg("unknown_for_kind", { where, key: pyRepr(extra.sort()[0]), kind: pyRepr(kind),
                                  allowed: [...table.keys].sort().join(", ") }));
  }
  if (kind === "constant") {
    for (const key of table.required) if (!has(spec, key)) bad(`${where}.${key} is missing (a number)`);
  }
  const out = { kind, ...fields(`${where}.`, spec, table) };
  if (kind === "piecewise") out.segments = C.piecewise_segments(where, spec);
  return out;
}

/** Motion.params(segment_offset): the kernel's parameter row of the leader. */
export const motionParams = (m, offset = 0) => R.fill_row(new Float64Array(K.N_PARAMS),
  S.motions[m.kind].row, { ...m, segment_offset: offset });

// ------------------------------------------------------------------ realism

/** realism.*_from_spec: limits, disturbance, safety, noise or an obstacle. */
function realism(kind, where, spec, base = null) {
  const table = S.realism[kind];
  if (!isTable(spec)) bad(msg("not_table", { where, got: pyRepr(spec) }));
  checkKeys(`${where}.`, spec, table.keys, []);
  for (const key of table.required) if (!has(spec, key)) bad(msg("missing", { where: `${where}.`, key }));
  if (kind === "obstacle") {
    const c = spec.center;
    if (!Array.isArray(c) || c.length !== 2) bad(msg("center", { where, got: pyRepr(c) }));
    c.forEach((x, n) => check(`${where}.center[${n}]`, x, ["finite", ""]));
    return { center: c.slice(), radius: field(table, `${where}.`, spec, "radius") };
  }
  const data = fields(`${where}.`, spec, table, base ?? table.defaults);
  C.check_wheel(where, (table.wheel ?? []).filter((k) => has(spec, k)),
                Boolean(base && base.wheel_radius > 0));
  return data;
}

// ------------------------------------------------------------------ scenario

/**
 * scenario.scenario_from_dict: validate a scenario (the TOML schema as JSON) and return it
 * with every default filled in. Throws ScenarioInvalid with the Python wording.
 */
export function scenarioFromDict(data) {
  if (!isTable(data)) bad(msg("scenario", { got: Array.isArray(data) ? "list" : typeof data }));
  checkKeys("", data, S.top.keys, S.top.required);
  const name = data.name;
  if (typeof name !== "string" || !name) bad(msg("name", { got: pyRepr(name) }));
  if (/\p{Cc}/u.test(name)) bad(msg("control", { where: "name", got: pyRepr(name) }));
  const [duration, dt] = ["duration", "dt"].map((k) => field(S.top, "", data, k));
  const nSteps = C.whole_steps(duration, dt);
  const [c, sigma_min] = ["c", "sigma_min"].map((k) => field(S.top, "", data, k));
  const [record_every, description] = ["record_every", "description"]
    .map((k) => (has(data, k) ? data[k] : S.top.defaults[k]));
  if ((has(data, "record_every") && !isInt(data, "record_every")) || !(record_every >= 1)) {
    bad(msg("record_every", { got: pyRepr(record_every) }));
  }
  if (record_every > nSteps) bad(msg("record_steps", { n: nSteps, got: pyRepr(record_every) }));
  if (typeof description !== "string") bad(msg("description", { got: pyRepr(description) }));

  let sampling_rate = null;
  let sampling_delay = 0.0;
  if (has(data, "sampling")) {
    const samp = data.sampling;
    if (!isTable(samp)) bad(msg("sampling", { got: pyRepr(samp) }));
    checkKeys("sampling.", samp, S.sampling.keys, S.sampling.required);
    sampling_rate = field(S.sampling, "sampling.", samp, "rate");
    C.check_rate(sampling_rate, duration, dt);
    sampling_delay = field(S.sampling, "sampling.", samp, "delay");
    C.check_delay(sampling_delay, sampling_rate);
  }
  const noise = has(data, "noise") ? realism("noise", "noise", data.noise) : null;
  if (noise && sampling_rate === null) bad(msg("noise"));
  const obstacles = [];
  if (has(data, "obstacles")) {
    const got = pyRepr(data.obstacles);
    if (!Array.isArray(data.obstacles)) bad(msg("array", { where: "obstacles", got }));
    data.obstacles.forEach((o, n) => obstacles.push(realism("obstacle", `obstacles[${n}]`, o)));
    const max = S.limits.MAX_OBSTACLES;
    if (obstacles.length > max) bad(msg("obstacles_max", { max, n: obstacles.length }));
  }
  const defaults = {};
  for (const kind of ["limits", "disturbance", "safety"]) {
    defaults[kind] = has(data, kind) ? realism(kind, kind, data[kind]) : null;
  }
  for (const free of ["notes", "thesis"]) {
    if (!has(data, free)) continue;
    if (!isTable(data[free])) bad(msg("not_table", { where: free, got: pyRepr(data[free]) }));
    if (C.nesting(data[free]) > MAX_NESTING) bad(msg("nested", { where: free, max: MAX_NESTING }));
  }

  const lead = data.leader;
  if (!isTable(lead)) bad(msg("leader", { got: pyRepr(lead) }));
  checkKeys("leader.", lead, S.leader.keys, S.leader.required);
  const leaderPose = pose("leader.pose", lead.pose);
  const motion = motionFromSpec(lead.motion, "leader.motion");

  const raw = data.followers;
  if (!Array.isArray(raw)) bad(msg("array", { where: "followers", got: pyRepr(raw) }));
  const followers = [];
  const names = new Set([LEADER_NAME]);
  raw.forEach((f, n) => {
    const where = `followers[${n}].`;
    if (!isTable(f)) bad(msg("not_table", { where: `followers[${n}]`, got: pyRepr(f) }));
    const robot = typeof f.name === "string" ? f.name : null;
    try {
      checkKeys(where, f, S.follower.keys, S.follower.required);
      const fname = C.robot_name(`${where}name`, f.name);
      const leader = pyRepr(LEADER_NAME);
      if (names.has(fname)) bad(msg("name_twice", { where, name: pyRepr(fname), leader }));
      names.add(fname);
      if (typeof f.leader !== "string") bad(msg("leader_name", { where, got: pyRepr(f.leader) }));
      const fleader = f.leader.normalize("NFC");
      const fpose = pose(`${where}pose`, f.pose);
      const [sigma_d, phi_d] = ["sigma_d", "phi_d"].map((k) => field(S.follower, where, f, k));
      C.check_separation(where, sigma_d, sigma_min);
      const [fc, c_model] = ["c", "c_model"].map((k) => (has(f, k) ? field(S.follower, where, f, k)
        : null));
      const controller = controllerFromSpec(f.controller, `${where}controller`);
      const limits = has(f, "limits") ? realism("limits", `${where}limits`, f.limits,
                                                defaults.limits) : defaults.limits;
      const [disturbance, safety] = ["disturbance", "safety"].map((k) => (has(f, k)
        ? realism(k, `${where}${k}`, f[k]) : defaults[k]));
      followers.push({ name: fname, leader: fleader, pose: fpose, sigma_d, phi_d, controller,
                       c: fc, c_model, limits, disturbance, safety });
    } catch (exc) {
      if (exc instanceof ScenarioInvalid && exc.robot === null) exc.robot = robot;
      throw exc;
    }
  });
  try {
    C.check_leaders(followers, names);
  } catch (exc) {  // the follower the message names, for the panel's "robot ..."
    const n = /^followers\[(\d+)\]/.exec(exc.message);
    if (exc instanceof ScenarioInvalid && n) exc.robot = followers[Number(n[1])].name;
    throw exc;
  }
  return { name, duration, dt, c, sigma_min, record_every, description, sampling_rate,
           sampling_delay, noise, obstacles, leader: { pose: leaderPose, motion }, followers,
           n_steps: nSteps };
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
  const order = C.topological(sc.followers);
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
    kind[i] = S.controllers[f.controller.kind].code;
    row(params, i).set(controllerParams(f.controller));
    sigma_d[i] = f.sigma_d;
    phi_d[i] = f.phi_d;
    if (f.c !== null) c[i] = f.c;
    row(poses, i).set(f.pose);
  });
  const ext = zeros([n, K.N_EXT]);
  for (let i = 0; i < n; i++) {  // K.default_ext: no limit (the Limits() defaults), c_model = c
    const e = R.fill_row(row(ext, i), S.realism.limits.ext, S.realism.limits.defaults);
    const f = order[i - 1];
    e[K.X_CMODEL] = f && f.c_model !== null ? f.c_model : c[i];
    for (const table of ["limits", "disturbance", "safety"]) {
      if (f && f[table] !== null) R.fill_row(e, S.realism[table].ext, f[table]);
    }
  }
  const obstacles = zeros([Math.max(1, sc.obstacles.length), 3]);
  sc.obstacles.forEach((o, k) => row(obstacles, k).set([o.center[0], o.center[1], o.radius]));
  let delay = 0;
  if (sc.sampling_rate !== null) delay = Math.trunc($py.round(sc.sampling_delay * sc.sampling_rate));
  const noise = zeros([0, n, 3]);
  return { names, parent, kind, params, sigma_d, phi_d, c, poses, segments, ext, obstacles,
           n_obstacles: sc.obstacles.length, noise, delay_samples: delay,
           controllers: [null, ...order.map((f) => f.controller)] };
}
