// Scenario text -> value, read as Python's loader reads it (formation_lib.scenario):
// strict JSON (RFC 8259) where JSON.parse would be lenient or forgetful.
//
// * A leading UTF-8 byte-order mark is accepted and ignored (Python: the same).
// * A key given twice in one object is refused, with its path (JSON.parse keeps the last).
// * A number written with a fraction or an exponent ("1.0", "1e2") is a float in Python,
//   and Python refuses it where an integer is due (q, p, record_every, seed). JSON.parse
//   cannot tell "1.0" from "1"; here each object and array records, in the non-enumerable
//   property FLOAT_KEYS, the keys (indices) whose value was written that way.
// * Objects are built with own properties only (a key "__proto__" is a key, not a prototype).

/** Set of the keys of an object (or indices of an array) whose number had "." or "e". */
export const FLOAT_KEYS = Symbol("float keys");
/** Deepest nesting read (Python's json stops near its recursion limit of 1000). */
const MAX_DEPTH = 900;

/** A key given twice in one object: ``path`` in the Python loader's notation. */
export class DuplicateKey extends Error {
  constructor(path) {
    super(`${path}: duplicate key; a key may appear only once in a table (JSON would keep ` +
          "the last value)");
    this.name = "DuplicateKey";
    this.path = path;
  }
}

/** Nested deeper than MAX_DEPTH. */
export class TooDeep extends Error {}

const NUMBER = /-?(?:0|[1-9]\d*)(\.\d+)?([eE][+-]?\d+)?/y;
const STRING = /"(?:[^"\\\u0000-\u001f]|\\["\\/bfnrt]|\\u[0-9a-fA-F]{4})*"/y;
const SPACE = /[ \t\n\r]*/y;

function mark(holder, key) {
  if (!holder[FLOAT_KEYS]) {
    Object.defineProperty(holder, FLOAT_KEYS, { value: new Set(), enumerable: false });
  }
  holder[FLOAT_KEYS].add(String(key));
}

/**
 * Parse scenario JSON text.
 * @throws {SyntaxError} not JSON; {DuplicateKey}; {TooDeep}
 */
export function parseJSON(text) {
  let pos = text.charCodeAt(0) === 0xfeff ? 1 : 0;
  const fail = (what) => {
    throw new SyntaxError(`${what} at position ${pos}`);
  };
  const space = () => {
    SPACE.lastIndex = pos;
    SPACE.exec(text);
    pos = SPACE.lastIndex;
  };
  const token = (re) => {
    re.lastIndex = pos;
    const m = re.exec(text);
    if (!m) return null;
    pos = re.lastIndex;
    return m;
  };
  // value(holder, key): the value at pos; marks holder[key] when it is a float literal
  const value = (path, depth, holder, key) => {
    if (depth > MAX_DEPTH) throw new TooDeep("nested too deeply");
    space();
    const c = text[pos];
    if (c === "{") {
      pos += 1;
      const out = {};
      space();
      if (text[pos] === "}") {
        pos += 1;
        return out;
      }
      for (;;) {
        space();
        const k = token(STRING);
        if (!k) fail("expected a key in double quotes");
        const name = JSON.parse(k[0]);
        space();
        if (text[pos] !== ":") fail("expected ':'");
        pos += 1;
        const where = path ? `${path}.${name}` : name;
        if (Object.hasOwn(out, name)) throw new DuplicateKey(where);
        const v = value(where, depth + 1, out, name);
        Object.defineProperty(out, name, { value: v, enumerable: true, writable: true,
                                           configurable: true });
        space();
        if (text[pos] === ",") pos += 1;
        else if (text[pos] === "}") {
          pos += 1;
          return out;
        } else fail("expected ',' or '}'");
      }
    }
    if (c === "[") {
      pos += 1;
      const out = [];
      space();
      if (text[pos] === "]") {
        pos += 1;
        return out;
      }
      for (;;) {
        out.push(value(`${path}[${out.length}]`, depth + 1, out, out.length));
        space();
        if (text[pos] === ",") pos += 1;
        else if (text[pos] === "]") {
          pos += 1;
          return out;
        } else fail("expected ',' or ']'");
      }
    }
    if (c === '"') {
      const s = token(STRING);
      if (!s) fail("unterminated or invalid string");
      return JSON.parse(s[0]);
    }
    for (const [word, v] of [["true", true], ["false", false], ["null", null]]) {
      if (text.startsWith(word, pos)) {
        pos += word.length;
        return v;
      }
    }
    const n = token(NUMBER);
    if (!n) fail("unexpected character");
    if ((n[1] || n[2]) && holder !== null) mark(holder, key);
    return Number(n[0]);
  };
  const out = value("", 0, null, null);
  space();
  if (pos !== text.length) fail("extra data");
  return out;
}

/** Whether ``holder[key]`` was written as a float literal ("1.0", "1e2"). */
export function isFloatLiteral(holder, key) {
  return Boolean(holder && holder[FLOAT_KEYS] && holder[FLOAT_KEYS].has(String(key)));
}
