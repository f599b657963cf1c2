"""Slider round trip of the control panel: value change -> new PNG + metrics table.

For each controller (the chapter-4 line, circle and figure-eight scenarios, and
the 4.5 analysis runs with one follower of each kind targeted), move one slider
through ~30 values on a headless :class:`formation_lib.interactive.panel.ControlPanel` and
time each change from ``slider.value = x`` until the panel's image and table
hold the new run (the observer runs synchronously, so this is the whole kernel
side of the round trip; the browser only swaps a PNG). Prints p50/p90/p95 and the
split into simulation, drawing (incl. metrics) and PNG encoding, then p50 and p95
over every change of every panel against the targets (issue 13: p50 <= 100 ms,
p95 <= 200 ms).

Usage: ``python benchmarks/bench_slider.py [--changes 30] [--scenarios line-ism ...]``
Targets: p50 <= 100 ms and p95 <= 200 ms over all changes.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from formation_lib.interactive import control_panel

#: (scenario, targets, slider key)
CASES = [
    ("line-ism", None, "k"), ("line-pid", None, "kp"), ("line-bs", None, "k1"),
    ("circle-ism", None, "lambda"), ("circle-pid", None, "ki"), ("circle-bs", None, "k2"),
    ("figure-eight-ism", None, "k"), ("figure-eight-pid", None, "kd"),
    ("figure-eight-bs", None, "k3"),
    ("analysis-fixed", "ism", "lambda"), ("analysis-fixed", "pid", "kp"),
    ("analysis-fixed", "backstepping", "k1"),
]


def bench(scenario: str, targets, key: str, changes: int) -> dict:
    panel = control_panel(scenario, targets)
    w = panel.widgets[key]
    lo, hi = w.min, w.max
    mid = panel.model.thesis_values()[key]
    # Values around the thesis value, within the slider's range, all different.
    values = np.clip(mid * np.linspace(0.5, 1.5, changes), lo, hi)
    values = [float(round(v / w.step) * w.step) for v in values]
    seen, uniq = {w.value}, []
    for v in values:
        if v not in seen:
            seen.add(v)
            uniq.append(v)
    total, parts = [], []
    for v in uniq:
        t0 = time.perf_counter()
        w.value = v
        total.append(time.perf_counter() - t0)
        parts.append(panel.last_frame.timings)
        assert panel.last_frame.png[:4] == b"\x89PNG"
    ms = np.array(total) * 1e3
    split = {k: float(np.median([p[k] for p in parts]) * 1e3)
             for k in ("simulate", "draw", "png")}
    return {"n": len(ms), "p50": float(np.percentile(ms, 50)),
            "p90": float(np.percentile(ms, 90)), "p95": float(np.percentile(ms, 95)),
            "all_ms": ms, **split}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--changes", type=int, default=30)
    ap.add_argument("--scenarios", nargs="*", default=None)
    args = ap.parse_args(argv)
    cases = [c for c in CASES if args.scenarios is None or c[0] in args.scenarios]
    print(f"{'scenario':<18}{'targets':<14}{'slider':<8}{'n':>4}{'p50 ms':>9}{'p90 ms':>9}"
          f"{'p95 ms':>9}{'sim':>7}{'draw':>7}{'png':>7}")
    every = []
    for sc, targets, key in cases:
        r = bench(sc, targets, key, args.changes)
        every.extend(r["all_ms"])
        print(f"{sc:<18}{str(targets or 'all'):<14}{key:<8}{r['n']:>4}{r['p50']:>9.1f}"
              f"{r['p90']:>9.1f}{r['p95']:>9.1f}{r['simulate']:>7.1f}{r['draw']:>7.1f}"
              f"{r['png']:>7.1f}")
    p50, p95 = np.percentile(every, 50), np.percentile(every, 95)
    print(f"all {len(every)} changes: p50 {p50:.1f} ms (target <= 100 ms: "
          f"{'meets' if p50 <= 100 else 'MISSES'}), p95 {p95:.1f} ms (target <= 200 ms: "
          f"{'meets' if p95 <= 200 else 'MISSES'})")


if __name__ == "__main__":
    main()
