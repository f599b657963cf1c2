// Comparison of engine replies for the Node test runners (js_split_runner.mjs,
// js_partcache_runner.mjs): bit for bit, Object.is on every sample, signal and metric.

/**
 * The first differences (at most five, as "path: a and b") between two replies.
 *
 * @param {*} a  a reply, or any part of one
 * @param {*} b  the reply compared with
 * @param {string} path  where a and b sit in the reply (for the messages)
 * @param {string[]} [out]  the differences found so far
 * @returns {string[]} out
 */
export function differences(a, b, path, out = []) {
  if (out.length >= 5) return out;
  if (ArrayBuffer.isView(a) || ArrayBuffer.isView(b)) {
    if (!ArrayBuffer.isView(a) || !ArrayBuffer.isView(b) || a.length !== b.length) {
      out.push(`${path}: lengths ${a?.length} and ${b?.length}`);
      return out;
    }
    for (let i = 0; i < a.length; i++) {
      if (!Object.is(a[i], b[i])) { out.push(`${path}[${i}]: ${a[i]} and ${b[i]}`); break; }
    }
    return out;
  }
  if (a && b && typeof a === "object" && typeof b === "object") {
    const ka = Object.keys(a), kb = Object.keys(b);
    if (ka.join(",") !== kb.join(",")) {
      out.push(`${path}: keys ${ka.join(",")} and ${kb.join(",")}`);
      return out;
    }
    for (const k of ka) differences(a[k], b[k], `${path}.${k}`, out);
    return out;
  }
  if (!Object.is(a, b)) out.push(`${path}: ${JSON.stringify(a)} and ${JSON.stringify(b)}`);
  return out;
}
