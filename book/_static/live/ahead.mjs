// When a live panel computes runs ahead, and how many (panel.mjs' Runner): the reader's
// pace, the gate that compares a run's time with it, and the back-off for a reader whose
// moves computing ahead does not foresee. Pure functions and one small record per panel,
// so that the rule is tested under Node (tests/test_live_ahead.py); book/live-panels.md,
// "Runs computed ahead", says it in words.

/** The reader's pace (ms between settled moves) before any interval is seen. */
export const PACE_PRIOR_MS = 200;
/** The intervals the pace is the median of: the last few, so that it follows the reader. */
export const PACE_LAST = 5;
/**
 * Intervals longer than this (ms) are a pause (reading, a figure), not a pace: they are
 * not recorded. The estimate stays within [the settling time, this].
 */
export const PACE_MAX_MS = 2000;
/**
 * The runs ahead of a move must be done by this fraction of the reader's pace after the
 * reader's last act (a move, a focus): well before the next move is likely, so that a move
 * computing ahead did not foresee rarely finds one still computing beside it.
 */
export const AHEAD_FRACTION = 0.75;
/** The run times (ms) the estimate of the next one is the median of: one outlier is not a rule. */
export const RUNS_LAST = 3;
/** Settled moves in a row that land on no value computed ahead, after which it stops. */
export const BACKOFF_MOVES = 3;

function check(name, value, ok, range) {
  if (!ok) throw new RangeError(`${name} must be ${range}, got ${value}`);
}

/** The median of `values` (finite numbers; the mean of the middle two for an even count). */
export function median(values) {
  if (!values.length) throw new RangeError("median of no values");
  const v = [...values].sort((a, b) => a - b);
  const m = v.length >> 1;
  return v.length % 2 ? v[m] : (v[m - 1] + v[m]) / 2;
}

/**
 * The reader's pace: the median of the last `last` intervals between settled moves (ms),
 * `prior` before any, bounded to [min, max].
 *
 * @param {number[]} intervals  the recorded intervals (ms), oldest first
 * @param {{prior?: number, last?: number, min?: number, max?: number}} [options]
 * @returns {number} ms
 */
export function paceEstimate(intervals, { prior = PACE_PRIOR_MS, last = PACE_LAST, min = 0,
                                          max = PACE_MAX_MS } = {}) {
  check("last", last, Number.isInteger(last) && last >= 1, "an integer >= 1 (intervals)");
  check("min", min, min >= 0 && min <= max, `>= 0 and <= max ${max} (ms)`);
  const recent = intervals.slice(-last);
  const pace = recent.length ? median(recent) : prior;
  return Math.min(max, Math.max(min, pace));
}

/**
 * How many runs ahead of a move to compute (the likeliest first): as many as finish, one
 * after the other on each of `parallel` workers, by `fraction` of the reader's pace after
 * the reader's last act; `most` at most. A run time not yet known: one run (it measures
 * it), or `most` when the pace has no end.
 *
 * @param {object} o
 * @param {number} o.paceMs  the reader's pace (ms between settled moves, >= 0; Infinity: no limit)
 * @param {number} o.sinceMs  the time since the reader's last act (ms, >= 0)
 * @param {?number} o.runMs  the estimate of a run ahead's time (ms, >= 0), or null
 * @param {number} [o.parallel]  workers computing ahead at once (integer >= 1)
 * @param {number} [o.most]  the most runs (integer >= 0)
 * @param {number} [o.fraction]  the share of the pace the runs must be done by (0, 1]
 * @returns {number} runs
 */
export function aheadCount({ paceMs, sinceMs, runMs, parallel = 1, most = 4,
                             fraction = AHEAD_FRACTION }) {
  check("paceMs", paceMs, paceMs >= 0, ">= 0 (ms)");
  check("sinceMs", sinceMs, sinceMs >= 0, ">= 0 (ms)");
  check("runMs", runMs, runMs === null || runMs >= 0, "null or >= 0 (ms)");
  check("parallel", parallel, Number.isInteger(parallel) && parallel >= 1, "an integer >= 1 (workers)");
  check("most", most, Number.isInteger(most) && most >= 0, "an integer >= 0 (runs)");
  check("fraction", fraction, fraction > 0 && fraction <= 1, "in (0, 1]");
  const left = fraction * paceMs - sinceMs;
  if (!(left > 0)) return 0;
  if (runMs === null) return left === Infinity ? most : Math.min(1, most);
  if (runMs === 0) return most;
  return Math.min(most, Math.floor(left / runMs) * parallel);
}

/**
 * The back-off after one settled move: `covered`, the move landed on a value computed ahead
 * (or that would have been): computing ahead is on again; else one more miss, and off once
 * `moves` misses come in a row (it stays off until a move is covered).
 *
 * @param {{misses: number, off: boolean}} state
 * @param {boolean} covered
 * @param {number} [moves]  misses in a row that stop it (integer >= 1, or Infinity: never)
 * @returns {{misses: number, off: boolean}}
 */
export function backOff(state, covered, moves = BACKOFF_MOVES) {
  check("moves", moves, moves === Infinity || (Number.isInteger(moves) && moves >= 1),
        "an integer >= 1 or Infinity (moves)");
  if (covered) return { misses: 0, off: false };
  const misses = state.misses + 1;
  return { misses, off: state.off || misses >= moves };
}

/**
 * One panel's reader, as computing ahead sees it: the intervals between its settled moves,
 * its last act, its recent run times, the values its next keyboard moves give (the keys of
 * the scenarios computed ahead, or that would have been) and the back-off.
 */
export class ReaderPace {
  /**
   * @param {{settleMs: number, moves?: number}} options  settleMs: a request this long
   *   after the previous one starts a settled move (ms, >= 0); moves: BACKOFF_MOVES
   */
  constructor({ settleMs, moves = BACKOFF_MOVES }) {
    check("settleMs", settleMs, settleMs >= 0 && settleMs < PACE_MAX_MS, `in [0, ${PACE_MAX_MS}) (ms)`);
    this.settleMs = settleMs;
    this.moves = moves;
    this.intervals = [];
    this.runs = [];
    this.lastAsked = null;   // the time (ms) of the panel's last request
    this.lastAct = null;     // ... of its last request, focus or hover
    this.predicted = null;   // Set of the scenario keys of the next keyboard moves, or null
    this.state = { misses: 0, off: false };
    this.backOffs = 0;       // times computing ahead stopped, for benchmarks
  }

  /** A request at `now` (ms): a settled move's interval is recorded (a pause is not). */
  asked(now) {
    const gap = this.lastAsked === null ? Infinity : now - this.lastAsked;
    if (gap > this.settleMs && gap <= PACE_MAX_MS) {
      this.intervals.push(gap);
      if (this.intervals.length > PACE_LAST) this.intervals.shift();
    }
    this.lastAsked = now;
    this.acted(now);
  }

  /** The reader acted at `now` (ms): a focus, the pointer over a slider, a request. */
  acted(now) {
    this.lastAct = this.lastAct === null ? now : Math.max(this.lastAct, now);
  }

  /** The reader's pace (ms): paceEstimate of the recorded intervals. */
  pace() {
    return paceEstimate(this.intervals, { min: this.settleMs });
  }

  /** A run of the panel took `ms` (a real one or one ahead). */
  ran(ms) {
    if (!(ms > 0) || !Number.isFinite(ms)) return;
    this.runs.push(ms);
    if (this.runs.length > RUNS_LAST) this.runs.shift();
  }

  /** The estimate of a run's time (ms): the median of the recent ones, or null. */
  runMs() {
    return this.runs.length ? median(this.runs) : null;
  }

  /**
   * The first move after a prediction: `key` its scenario's key (or `covered` true for a
   * move served from a run computed ahead); the prediction is used up.
   */
  landed(key, covered = false) {
    if (this.predicted === null) return;
    const was = this.state.off;
    this.state = backOff(this.state, covered || this.predicted.has(key), this.moves);
    if (this.state.off && !was) this.backOffs += 1;
    this.predicted = null;
  }

  /** Whether computing ahead is off for this panel (the back-off). */
  get off() {
    return this.state.off;
  }
}
