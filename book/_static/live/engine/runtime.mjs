// Runtime of the generated modules (laws.gen.mjs, kernel.gen.mjs): the few numpy and
// Python semantics that JavaScript lacks, written by hand. tools/jsgen.py documents
// which Python construct maps to which helper.

/** Scratch array: a function returning a tuple writes it here; the caller reads it at once. */
export const $R = new Float64Array(16);

/** Python's floored modulo of floats (CPython float_rem; numba implements the same). */
export function mod(a, b) {
  // Fast exact paths (float % is a slow fmod call in V8): for |a| < b, fmod(a, b) is a;
  // for b <= |a| < 2b it is a -/+ b, which Sterbenz's lemma makes exact (a wrapped angle
  // lands there about half the time). Each path returns what the general one would.
  if (b > 0) {
    if (a > 0 && a < b) return a;
    if (a < 0 && a > -b) return a + b;
    if (a >= b && a < 2 * b) return a - b;
    if (a <= -b && a > -2 * b) {
      const m = a + b;
      return m === 0 ? 0 : m + b;
    }
  }
  let m = a % b;
  if (m !== 0) {
    if ((b < 0) !== (m < 0)) m += b;
  } else {
    m = b < 0 ? -0 : 0;
  }
  return m;
}

/** Python's floored division of floats (CPython float_floor_div). */
export function floordiv(a, b) {
  const m = a % b;
  let div = (a - m) / b;
  if (m !== 0 && ((b < 0) !== (m < 0))) div -= 1.0;
  if (div !== 0) {
    let f = Math.floor(div);
    if (div - f > 0.5) f += 1.0;
    return f;
  }
  const q = a / b;
  return (q < 0 || Object.is(q, -0)) ? -0 : 0;
}

/** ``x ** n`` for an integer literal n, by the repeated squaring numba uses. */
export function ipow(x, n) {
  let neg = n < 0;
  if (neg) n = -n;
  let r = 1.0;
  let a = x;
  while (true) {
    if (n & 1) r *= a;
    n >>= 1;
    if (!n) break;
    a *= a;
  }
  return neg ? 1.0 / r : r;
}

/** Python's builtin max(a, b): b if b > a else a (NaN propagates as in Python). */
export function pymax(a, b) { return b > a ? b : a; }
/** Python's builtin min(a, b): b if b < a else a. */
export function pymin(a, b) { return b < a ? b : a; }

/** np.maximum/np.minimum of scalars: NaN if either is NaN. */
export function maximum(a, b) { return (a !== a || b !== b) ? NaN : (a >= b ? a : b); }
export function minimum(a, b) { return (a !== a || b !== b) ? NaN : (a <= b ? a : b); }

/** np.sinc as numba implements it for scalars. */
export function sinc(x) {
  if (x === 0) x = 1e-20;
  x *= Math.PI;
  return Math.sin(x) / x;
}

export function copysign(a, b) {
  const s = b < 0 || Object.is(b, -0);
  return s ? -Math.abs(a) : Math.abs(a);
}
export function square(x) { return x * x; }
export function fmod(a, b) { return a % b; }
/** Python's round(x) of a float: to nearest, ties to even. */
export function pyround(x) {
  const r = Math.round(x);
  return (Math.abs(x % 1) === 0.5 && r % 2 !== 0) ? r - 1 : r;
}

/**
 * New zero array of the given shape: a Float64Array, in C order; arrays of 2 or more
 * dimensions carry their ``shape`` (the generated code reads its strides from it).
 */
export function zeros(shape) {
  if (shape.length === 1) return new Float64Array(shape[0]);
  let n = 1;
  for (const s of shape) n *= s;
  const flat = new Float64Array(n);
  flat.shape = shape.slice();
  return flat;
}
export const empty = zeros;

export function ones(shape) {
  const a = zeros(shape);
  fill(a, 1.0);
  return a;
}

function shapeOf(a) {
  if (a.shape) return a.shape;
  return [a.length];
}

export function zerosLike(a) { return zeros(shapeOf(a)); }
export const emptyLike = zerosLike;
export function onesLike(a) { return ones(shapeOf(a)); }

export function fill(a, value) { a.fill(value); }

/** Row ``i`` of a 2-D array, as a view (writes go through). */
export function row(a, i) {
  const w = a.shape[1];
  return a.subarray(i * w, (i + 1) * w);
}

export function copy(a) {
  const out = Float64Array.from(a);
  if (a.shape) out.shape = a.shape.slice();
  return out;
}

/** Wall-clock budget of the outermost kernel loops (see tick). */
export const budget = { deadline: Infinity, left: 0, every: 256 };

/** Thrown by tick when the budget is spent. */
export class BudgetExceeded extends Error {}

/** Called once per outermost kernel iteration; checks the clock every ``budget.every`` calls. */
export function tick() {
  if (--budget.left > 0) return;
  budget.left = budget.every;
  if (performance.now() > budget.deadline) throw new BudgetExceeded("time budget exceeded");
}

/** Start a budget of ``ms`` milliseconds from now (Infinity: none). */
export function startBudget(ms) {
  budget.deadline = performance.now() + ms;
  budget.left = budget.every;
}

/**
 * np.hypot of scalars. Math.hypot is slow in V8 (it takes any number of arguments);
 * sqrt(x^2 + y^2) is as accurate (within an ulp) where it cannot overflow or underflow,
 * and Math.hypot takes the rest.
 */
export function hypot(x, y) {
  const ax = Math.abs(x);
  const ay = Math.abs(y);
  const big = ax > ay ? ax : ay;
  if (big < 1e150 && (ax > 1e-150 || ax === 0) && (ay > 1e-150 || ay === 0)) {
    return Math.sqrt(ax * ax + ay * ay);
  }
  return Math.hypot(x, y);
}
