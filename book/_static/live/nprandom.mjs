// numpy's normal stream in the browser: np.random.default_rng(seed).standard_normal(n),
// draw for draw. The page carries the generator's start (PCG64's 128-bit state and
// increment after numpy's SeedSequence) and the ziggurat's tables, both read off numpy at
// build time (formation_lib/studies/_numpy_stream.py); tests/test_numpy_stream.py
// compares the streams.
const MULT = 0x2360ED051FC65DA44385DF649FCCF645n;
const MASK128 = (1n << 128n) - 1n;
const MASK64 = (1n << 64n) - 1n;
const TO_DOUBLE = 1.0 / 9007199254740992.0;

// numpy's SeedSequence (numpy/random/bit_generator.pyx, after M. E. O'Neill's seed_seq
// alternative) in 32-bit words: the pool of 4 words mixed from the seed's words, then
// PCG64's seeding from generate_state(4, uint64). tests/test_numpy_stream.py compares the
// start with numpy's for seeds of one, two and three words.
const INIT_A = 0x43b0d7e5, MULT_A = 0x931e8875, INIT_B = 0x8b51f9dd, MULT_B = 0x58f38ded;
const MIX_MULT_L = 0xca01f9dd, MIX_MULT_R = 0x4973f715, POOL = 4;

/**
 * np.random.default_rng(seed)'s PCG64 start, {state, inc} as hexadecimal strings (the form
 * the page carries from studies._numpy_stream.pcg64_start).
 * @param {number|bigint} seed an integer >= 0 (a Number must be a safe integer)
 */
export function pcg64Start(seed) {
  if (typeof seed === "number" && !Number.isSafeInteger(seed)) {
    throw new RangeError(`seed must be an integer >= 0 below 2**53 here, got ${seed}`);
  }
  let n = BigInt(seed);
  if (n < 0n) throw new RangeError(`seed must be an integer >= 0, got ${seed}`);
  const words = [];
  do { words.push(Number(n & 0xffffffffn)); n >>= 32n; } while (n > 0n);
  let hashA = INIT_A;
  const hashmix = (value) => {
    value = (value ^ hashA) >>> 0;
    hashA = Math.imul(hashA, MULT_A) >>> 0;
    value = Math.imul(value, hashA) >>> 0;
    return (value ^ (value >>> 16)) >>> 0;
  };
  const mix = (x, y) => {
    const r = (Math.imul(MIX_MULT_L, x) - Math.imul(MIX_MULT_R, y)) >>> 0;
    return (r ^ (r >>> 16)) >>> 0;
  };
  const pool = Array.from({ length: POOL }, (_, i) => hashmix(i < words.length ? words[i] : 0));
  for (let src = 0; src < POOL; src++) {
    for (let dst = 0; dst < POOL; dst++) if (src !== dst) pool[dst] = mix(pool[dst], hashmix(pool[src]));
  }
  for (let src = POOL; src < words.length; src++) {
    for (let dst = 0; dst < POOL; dst++) pool[dst] = mix(pool[dst], hashmix(words[src]));
  }
  let hashB = INIT_B;
  const state32 = Array.from({ length: 8 }, (_, i) => {
    let v = (pool[i % POOL] ^ hashB) >>> 0;
    hashB = Math.imul(hashB, MULT_B) >>> 0;
    v = Math.imul(v, hashB) >>> 0;
    return (v ^ (v >>> 16)) >>> 0;
  });
  const u64 = (k) => (BigInt(state32[2 * k + 1]) << 32n) | BigInt(state32[2 * k]);
  const initState = (u64(0) << 64n) | u64(1);
  const initSeq = (u64(2) << 64n) | u64(3);
  const inc = ((initSeq << 1n) | 1n) & MASK128;
  let state = (0n * MULT + inc) & MASK128;
  state = (state + initState) & MASK128;
  state = (state * MULT + inc) & MASK128;
  return { state: state.toString(16), inc: inc.toString(16) };
}

/** PCG64 (XSL-RR output of the 128-bit LCG, stepped before each output). */
export class PCG64 {
  constructor(start) {
    this.state = BigInt(`0x${start.state}`);
    this.inc = BigInt(`0x${start.inc}`);
  }

  nextUint64() {
    this.state = (this.state * MULT + this.inc) & MASK128;
    const hi = this.state >> 64n, lo = this.state & MASK64;
    const x = hi ^ lo, rot = hi >> 58n;
    return ((x >> rot) | (x << ((64n - rot) & 63n))) & MASK64;
  }

  /** A double on [0, 1): the top 53 bits of one output. */
  nextDouble() {
    return Number(this.nextUint64() >> 11n) * TO_DOUBLE;
  }
}

/**
 * `n` standard normal draws (Float64Array) from `gen`, numpy's ziggurat with `tables`
 * {ki, wi, fi, r, inv_r}.
 */
export function standardNormal(gen, tables, n) {
  const { ki, wi, fi, r: R, inv_r: invR } = tables;
  const out = new Float64Array(n);
  for (let k = 0; k < n; k++) {
    for (;;) {
      const u = gen.nextUint64();
      const idx = Number(u & 0xffn);
      const rest = u >> 8n;
      const negative = (rest & 1n) === 1n;
      const rabs = Number((rest >> 1n) & 0xfffffffffffffn);
      let x = rabs * wi[idx];
      if (negative) x = -x;
      if (rabs < ki[idx]) { out[k] = x; break; }
      if (idx === 0) {
        // the tail beyond r (Marsaglia's method); the sign is bit 8 of rabs
        let xx;
        for (;;) {
          xx = -invR * Math.log1p(-gen.nextDouble());
          const yy = -Math.log1p(-gen.nextDouble());
          if (yy + yy > xx * xx) break;
        }
        out[k] = Math.floor(rabs / 256) % 2 === 1 ? -(R + xx) : R + xx;
        break;
      }
      if ((fi[idx - 1] - fi[idx]) * gen.nextDouble() + fi[idx] < Math.exp(-0.5 * x * x)) {
        out[k] = x;
        break;
      }
    }
  }
  return out;
}

/**
 * The engine's `noise` option for any scenario (engine/index.mjs): Noise.draw's array,
 * `np.random.default_rng(noise.seed).standard_normal((nSamples, nRobots, 3))` scaled by
 * the position and heading standard deviations, flat in C order. The tables are loaded
 * on first use (live/ziggurat.gen.mjs), so a page without noise never fetches them.
 * @returns {Promise<(nSamples: number, nRobots: number, noise: object) => Float64Array>}
 */
export async function numpyNoise() {
  const { ZIGGURAT } = await import("./ziggurat.gen.mjs");
  return (nSamples, nRobots, noise) => {
    if (!Number.isSafeInteger(noise.seed) || noise.seed < 0) {
      // a JSON number above 2**53 has already lost digits: refuse rather than draw another stream
      throw new RangeError(`noise.seed must be an integer from 0 to 2**53 - 1 in the browser, got ${noise.seed}`);
    }
    const z = standardNormal(new PCG64(pcg64Start(noise.seed)), ZIGGURAT, nSamples * nRobots * 3);
    for (let k = 0; k < nSamples * nRobots; k++) {
      z[3 * k] *= noise.position_std;
      z[3 * k + 1] *= noise.position_std;
      z[3 * k + 2] *= noise.heading_std;
    }
    return z;
  };
}
