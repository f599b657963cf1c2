// Runtime of the modules tools/pyjs.py translates from plain Python (checks.gen.mjs,
// rules.gen.mjs): the Python builtins and operators whose JavaScript counterparts differ
// (repr, format specs, truth, containment, indexing, sorting). tools/pyjs.py documents
// which construct maps to which helper; tests/test_jsgen.py compares each with Python.

/** Python's ValueError (and its KeyError/IndexError cousins), thrown by translated code. */
export class ValueError extends Error {}

// what Python's str.isprintable refuses: other (Cc, Cf, Cs, Co, Cn) and separators but " "
const NOT_PRINTABLE = /^[\p{C}\p{Z}]$/u;
const escape = (code) => (code < 0x100 ? "\\x" + code.toString(16).padStart(2, "0")
  : code < 0x10000 ? "\\u" + code.toString(16).padStart(4, "0")
    : "\\U" + code.toString(16).padStart(8, "0"));

/** Python repr of a string: the same quotes and escapes (a newline stays "\\n"). */
function reprStr(v) {
  const quote = v.includes("'") && !v.includes('"') ? '"' : "'";
  let out = "";
  for (const ch of v) {
    const code = ch.codePointAt(0);
    if (ch === "\\") out += "\\\\";
    else if (ch === quote) out += "\\" + ch;
    else if (ch === "\n") out += "\\n";
    else if (ch === "\r") out += "\\r";
    else if (ch === "\t") out += "\\t";
    else if (ch !== " " && NOT_PRINTABLE.test(ch)) out += escape(code);
    else out += ch;
  }
  return quote + out + quote;
}

/**
 * Python repr of a JSON value. A whole number prints as an int (JSON's "1.0" and "1" are one
 * number here); other floats as Python's repr does (shortest digits, exponent past 1e16).
 */
export function repr(v) {
  if (v === null || v === undefined) return "None";
  if (v === true) return "True";
  if (v === false) return "False";
  if (typeof v === "number") {
    if (Number.isNaN(v)) return "nan";
    if (!Number.isFinite(v)) return v > 0 ? "inf" : "-inf";
    if (Number.isInteger(v) && Math.abs(v) < 1e16) return String(v);
    const [mant, exp] = v.toExponential().split("e");
    const e = parseInt(exp, 10);
    if (e < -4 || e >= 16) return `${mant}e${e < 0 ? "-" : "+"}${String(Math.abs(e)).padStart(2, "0")}`;
    return String(v);
  }
  if (typeof v === "string") return reprStr(v);
  if (Array.isArray(v) || ArrayBuffer.isView(v)) return "[" + Array.from(v, repr).join(", ") + "]";
  if (v instanceof Set) return v.size ? "{" + [...v].map(repr).join(", ") + "}" : "set()";
  const pairs = v instanceof Map ? [...v] : Object.entries(v);
  return "{" + pairs.map(([k, x]) => `${repr(k)}: ${repr(x)}`).join(", ") + "}";
}

/** Python's str(): repr but for strings, which are themselves. */
export const str = (v) => (typeof v === "string" ? v : repr(v));

/** Python's ``format(x, 'g')`` with ``p`` significant digits. */
function formatG(x, p) {
  if (x === 0) return Object.is(x, -0) ? "-0" : "0";
  if (!Number.isFinite(x)) return Number.isNaN(x) ? "nan" : (x > 0 ? "inf" : "-inf");
  const e = x.toExponential(p - 1);
  const exp = parseInt(e.slice(e.indexOf("e") + 1), 10);
  const strip = (s) => (s.includes(".") ? s.replace(/0+$/, "").replace(/\.$/, "") : s);
  if (exp < -4 || exp >= p) {
    const mant = strip(e.slice(0, e.indexOf("e")));
    return `${mant}e${exp < 0 ? "-" : "+"}${String(Math.abs(exp)).padStart(2, "0")}`;
  }
  return strip(x.toFixed(Math.max(0, p - 1 - exp)));
}

/** Python's format(value, spec) for the specs the translated code uses: "", "g", ".Ng". */
export function format(value, spec = "") {
  if (spec === "") return str(value);
  const m = /^(?:\.(\d+))?g$/.exec(spec);
  if (!m || typeof value !== "number") throw new ValueError(`format spec ${repr(spec)} is not translated`);
  return formatG(value, m[1] === undefined ? 6 : Math.max(1, parseInt(m[1], 10)));
}

/** str.format(**args) of a template: {name} fields, {{ and }} for braces. */
export const formatMap = (template, args) => template
  .replace(/\{\{|\}\}|\{(\w+)\}/g, (all, k) => (k ? str(args[k]) : all[0]));

const isMap = (v) => v !== null && typeof v === "object" && !Array.isArray(v) &&
  !ArrayBuffer.isView(v) && !(v instanceof Set);

/** Python's truth of a value: empty containers and strings, 0, None are false; NaN is true. */
export function bool(v) {
  if (v === null || v === undefined || v === false) return false;
  if (typeof v === "number") return v !== 0;
  if (typeof v === "string" || Array.isArray(v) || ArrayBuffer.isView(v)) return v.length > 0;
  if (v instanceof Set || v instanceof Map) return v.size > 0;
  return typeof v === "object" ? Object.keys(v).length > 0 : Boolean(v);
}

/** Python's ``item in container`` (own keys only for a JSON object: no "toString"). */
export function contains(container, item) {
  if (typeof container === "string") return container.includes(item);
  if (container instanceof Set || container instanceof Map) return container.has(item);
  if (Array.isArray(container) || ArrayBuffer.isView(container)) return container.includes(item);
  return typeof item === "string" && Object.hasOwn(container, item);
}

function index(n, i) {
  const k = i < 0 ? i + n : i;
  if (!Number.isInteger(k) || k < 0 || k >= n) throw new ValueError(`index ${repr(i)} out of range`);
  return k;
}

/** Python's ``obj[key]``: a list (negative indices count from the end) or a mapping. */
export function getitem(obj, key) {
  if (typeof obj === "string" || Array.isArray(obj) || ArrayBuffer.isView(obj)) return obj[index(obj.length, key)];
  if (obj instanceof Map) {
    if (!obj.has(key)) throw new ValueError(`key ${repr(key)} is missing`);
    return obj.get(key);
  }
  if (!contains(obj, key)) throw new ValueError(`key ${repr(key)} is missing`);
  return obj[key];
}

/** Python's ``obj[key] = value``. */
export function setitem(obj, key, value) {
  if (Array.isArray(obj) || ArrayBuffer.isView(obj)) obj[index(obj.length, key)] = value;
  else if (obj instanceof Map) obj.set(key, value);
  else obj[key] = value;
}

/** Python's ``obj[lo:hi]`` of a list or string (no step). */
export function slice(obj, lo = null, hi = null) {
  const n = obj.length;
  const at = (i, d) => (i === null ? d : Math.min(n, Math.max(0, i < 0 ? i + n : i)));
  return obj.slice(at(lo, 0), at(hi, n));
}

/** What ``for x in obj`` walks: a mapping's keys, a string's characters, else the items. */
export function iter(obj) {
  if (obj instanceof Map) return [...obj.keys()];
  if (isMap(obj)) return Object.keys(obj);
  return obj;
}

export const len = (obj) => (obj instanceof Set || obj instanceof Map ? obj.size
  : isMap(obj) ? Object.keys(obj).length : obj.length);
export const list = (obj) => Array.from(iter(obj));
export const enumerate = (obj) => Array.from(iter(obj), (v, n) => [n, v]);
export const reversed = (obj) => list(obj).reverse();
export const range = (a, b = null) => (b === null ? range(0, a)
  : Array.from({ length: Math.max(0, b - a) }, (_, n) => a + n));
export const join = (sep, items) => list(items).join(sep);
export const set = (items = []) => new Set(iter(items));
export const dict = (pairs) => new Map(pairs);
/** A comprehension: ``[value(x) for x in items if keep(x)]``. */
export const comp = (items, keep, value) => list(items).filter(keep).map(value);

/** Python's ``a + b``: numbers add, strings and lists concatenate. */
export function add(a, b) {
  if (Array.isArray(a) && Array.isArray(b)) return a.concat(b);
  if ((typeof a === "string") !== (typeof b === "string")) {
    throw new ValueError(`cannot add ${repr(a)} and ${repr(b)}`);
  }
  return a + b;
}

/** Python's ordering of numbers, strings and tuples (lexicographic), for sorted(). */
export function compare(a, b) {
  if (Array.isArray(a) && Array.isArray(b)) {
    for (let i = 0; i < Math.min(a.length, b.length); i++) {
      const c = compare(a[i], b[i]);
      if (c !== 0) return c;
    }
    return a.length - b.length;
  }
  if (typeof a === "string" && typeof b === "string") {
    // code points, as Python compares (JavaScript's < compares UTF-16 units)
    const x = Array.from(a, (ch) => ch.codePointAt(0));
    const y = Array.from(b, (ch) => ch.codePointAt(0));
    return compare(x, y);
  }
  return a < b ? -1 : (a > b ? 1 : 0);
}

/** Python's sorted(items, key=key): stable, as Python's. */
export const sorted = (items, key = null) => list(items)
  .map((v, n) => [key ? key(v) : v, n, v])
  .sort((p, q) => compare(p[0], q[0]) || p[1] - q[1])
  .map((p) => p[2]);

/** Python's list.index: the first place of ``item``, or a ValueError. */
export function indexOf(obj, item) {
  const k = list(obj).indexOf(item);
  if (k < 0) throw new ValueError(`${repr(item)} is not in list`);
  return k;
}

export function update(target, items) { for (const v of iter(items)) target.add(v); }
export const int = (x) => (typeof x === "boolean" ? Number(x) : Math.trunc(x));
export function float(x) {
  if (typeof x !== "number" && typeof x !== "boolean") throw new ValueError(`float() of ${repr(x)}`);
  return Number(x);
}

/** Python's round(x) of a float: to nearest, ties to even. */
export function round(x) {
  const r = Math.round(x);
  return (Math.abs(x % 1) === 0.5 && r % 2 !== 0) ? r - 1 : r;
}

const TYPES = {
  str: (v) => typeof v === "string",
  bool: (v) => typeof v === "boolean",
  // bool is an int in Python; a JSON number is an int when whole (see json.mjs for "1.0")
  int: (v) => typeof v === "boolean" || Number.isInteger(v),
  float: (v) => typeof v === "number" && !Number.isInteger(v),
  Real: (v) => typeof v === "number" || typeof v === "boolean",  // numbers.Real holds bool
  list: Array.isArray, tuple: Array.isArray,
  dict: isMap, Mapping: isMap,
  set: (v) => v instanceof Set,
};

/** Python's isinstance(value, (T, ...)) for the type names above. */
export const isinstance = (value, types) => types.some((t) => TYPES[t](value));

export const values = (obj) => (obj instanceof Map ? [...obj.values()] : Object.values(obj));
export function extend(target, items) { for (const v of iter(items)) target.push(v); }
export const max = (a, b) => (b > a ? b : a);
export const min = (a, b) => (b < a ? b : a);
export const any = (items) => list(items).some(bool);

const CATEGORIES = ["Lu", "Ll", "Lt", "Lm", "Lo", "Mn", "Mc", "Me", "Nd", "Nl", "No", "Pc", "Pd",
  "Ps", "Pe", "Pi", "Pf", "Po", "Sm", "Sc", "Sk", "So", "Zs", "Zl", "Zp", "Cc", "Cf", "Cs", "Co",
  "Cn"].map((c) => [c, new RegExp(`^\\p{${c}}$`, "u")]);
/** unicodedata.category of one character (code point), by the engine's Unicode tables. */
export const category = (ch) => CATEGORIES.find(([, re]) => re.test(ch))[0];
/** unicodedata.normalize(form, text). */
export const normalize = (form, text) => text.normalize(form);
