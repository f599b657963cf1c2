// numpy's normal stream in the browser: np.random.default_rng(seed).standard_normal(n),
// draw for draw. The page carries the generator's start (PCG64's 128-bit state and
// increment after numpy's SeedSequence) and the ziggurat's tables, both read off numpy at
// build time (formation_lib/studies/_numpy_stream.py); tests/test_numpy_stream.py
// compares the streams.
const MULT = 0x2360ED051FC65DA44385DF649FCCF645n;
const MASK128 = (1n << 128n) - 1n;
const MASK64 = (1n << 64n) - 1n;
const TO_DOUBLE = 1.0 / 9007199254740992.0;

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
