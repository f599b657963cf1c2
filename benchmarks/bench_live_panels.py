"""Live panels in headless Chromium: engine time, slider-to-redraw time, plotting library.

Builds a page of its own (no Sphinx build needed) with the live panels of §4.5.1
(``analysis-fixed``, the ISM follower targeted) and of the figure-eight (``figure-eight-ism``),
rendered by ``book/_ext/live_panels.py`` exactly as in the book, serves it on 127.0.0.1 and
measures in Debian's Chromium (``/usr/bin/chromium``, or ``$CHROMIUM``):

1. **engine alone**: ``simulate(spec)`` of §4.5.1 (leader and 3 followers, 10 s, dt 1 ms) on
   the page's main thread, after warm-up runs (target <= 10 ms), and its kernel whole and
   of each part of its split (live/split.mjs), one after the other: the largest part is a
   split run's kernel where the cores are idle;
2. **slider input to redrawn figures and metrics**: an ``input`` event on a gain slider
   until the panel has drawn the new run (its figures and its metrics table; the panel's own
   ``fl-live-render`` event), then until the next frame is painted; p50 and p95 over the
   changes (targets p50 <= 30 ms, p95 <= 60 ms) on both panels, and where the time goes:
   each stage's p50 and p95 as the panel and its worker report them (``timings.stages``:
   validation, kernel, copying the signals out, metrics, packing, the reply's transfer,
   the figures, uPlot's canvas work, the table and status; of a split run, each stage's
   longest part), and the rest; each change is measured three times, alternately: with
   the run split across the page's workers where its robots are independent given the
   leader (live/split.mjs), through the panel's part cache (only the subtrees of the
   leader whose inputs changed since the previous change run; the others come from that
   run), the same split without the cache, and whole in one worker;
3. **against a kernel**: one warm numba run of the same scenario in this process
   (``simulate`` + ``follower_metrics``, what a Jupyter slider costs before drawing) after
   each slider change, so that both see the same load of the machine; the ratios page p50 /
   numba p50 and page p95 / numba p50 (issue 22's targets: <= 0.5 and <= 1);
4. **computed ahead** (live/panel.mjs: while the workers are idle, the runs of the next
   keyboard moves of the slider in use, kept and shown at once), two figures side by side,
   each with its own verdict, against numba runs made at the same moments: (i) keyboard
   steps, ArrowRight presses (ArrowLeft back from the end) at a reader's pace, one every
   ``--pace`` ms (200), in blocks of five with computing ahead on and off alternately; (ii)
   jumps to random values (seeded) with nothing kept (``formationLive.clearAhead()`` before
   each), each made with computing ahead on and off alternately, 0-150 ms after the
   previous move's redraw, so that with computing ahead on its runs ahead of the previous
   value may be computing (with it off, none is): what computing ahead costs a move it did
   not foresee (a real run starts nothing more ahead and stops a run ahead where a warm
   spare worker is left, else that run finishes beside it). How many runs ahead a move gets
   depends on the reader's pace the panel measured (the steps' ``--pace``) against its runs'
   time (live/ahead.mjs), printed after the steps; jumps that land on no value computed
   ahead make it back off (three in a row), printed after the jumps.
   Both are input event -> metric cells updated and canvases drawn (``timings.inputToDraw``
   and uPlot's microtasks after it, as section 2 counts them); ``--only ahead`` measures
   just these;
5. **plotting library**: redrawing the panel's figures (paths, velocities, errors: five
   charts, every robot, 10^4 samples per curve) with uPlot, the vendored library, given
   every sample and given the panel's per-pixel-column selection (``decimationIndices``),
   against a plain canvas renderer written here (axes, grid, polylines joined per device
   pixel).

Usage: ``python benchmarks/bench_live_panels.py [--changes 40] [--runs 20] [--pace 200]
[--only ahead]``. Needs the
vendored assets (``make vendor``). A figure, never a test verdict. Compare with the Voilà
round trip of the ipywidgets panel (``python benchmarks/bench_slider.py`` for the kernel
side; ``make browser`` prints the Voilà round trips).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "book" / "_ext"))
sys.path.insert(0, str(ROOT / "tests" / "browser"))
sys.path.insert(0, str(ROOT / "tests"))          # browser_support imports tests/tiers.py

PANELS = (("analysis-fixed", "ISM", "k"), ("figure-eight-ism", None, "k"))

CANVAS_RENDERER_JS = r"""
// A plain canvas renderer: what the panel would need without a library.
window.plainCharts = function (host, n) {
  const charts = [];
  for (let i = 0; i < n; i++) {
    const c = document.createElement('canvas');
    c.width = 340 * devicePixelRatio; c.height = 190 * devicePixelRatio;
    c.style.width = '340px'; c.style.height = '190px';
    host.append(c); charts.push(c);
  }
  return charts;
};
window.plainDraw = function (canvas, xs, series, colors) {
  const ctx = canvas.getContext('2d'), W = canvas.width, H = canvas.height;
  const m = 30 * devicePixelRatio;
  ctx.clearRect(0, 0, W, H);
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const [k, ys] of series.entries()) {
    const xx = Array.isArray(xs[0]) || xs[0] instanceof Float64Array ? xs[k] : xs;
    for (let i = 0; i < ys.length; i++) {
      const x = xx[i], y = ys[i];
      if (x < x0) x0 = x; if (x > x1) x1 = x; if (y < y0) y0 = y; if (y > y1) y1 = y;
    }
  }
  const sx = (W - 2 * m) / (x1 - x0 || 1), sy = (H - 2 * m) / (y1 - y0 || 1);
  ctx.strokeStyle = 'rgba(0,0,0,0.1)'; ctx.lineWidth = 1;
  ctx.beginPath();
  for (let g = 0; g <= 5; g++) {
    const X = m + g * (W - 2 * m) / 5, Y = m + g * (H - 2 * m) / 5;
    ctx.moveTo(X, m); ctx.lineTo(X, H - m); ctx.moveTo(m, Y); ctx.lineTo(W - m, Y);
  }
  ctx.stroke();
  ctx.fillStyle = '#222'; ctx.font = `${10 * devicePixelRatio}px sans-serif`;
  for (let g = 0; g <= 5; g++) {
    ctx.fillText((x0 + g * (x1 - x0) / 5).toFixed(1), m + g * (W - 2 * m) / 5, H - m / 3);
    ctx.fillText((y0 + g * (y1 - y0) / 5).toFixed(2), 2, H - m - g * (H - 2 * m) / 5);
  }
  for (const [k, ys] of series.entries()) {
    const xx = Array.isArray(xs[0]) || xs[0] instanceof Float64Array ? xs[k] : xs;
    ctx.strokeStyle = colors[k]; ctx.beginPath();
    let lx = NaN, ly = NaN;
    for (let i = 0; i < ys.length; i++) {
      const X = m + (xx[i] - x0) * sx, Y = H - m - (ys[i] - y0) * sy;
      if (Number.isNaN(lx)) ctx.moveTo(X, Y);
      else if (Math.abs(X - lx) + Math.abs(Y - ly) < 1 && i < ys.length - 1) continue;
      else ctx.lineTo(X, Y);
      lx = X; ly = Y;
    }
    ctx.stroke();
  }
};
"""

# One slider change (the i-th of `changes`), timed; the measurements alternate with numba runs
MEASURE_JS = r"""async ([index, key, changes, i]) => {
  const root = document.querySelectorAll('.fl-live')[index];
  const panel = root.flLive;
  const control = panel.model.controls.find(c => c.key === key);
  const input = root.querySelector(`input[name='${key}']`);
  const frame = () => new Promise(r => requestAnimationFrame(() => r()));
  const out = {draw: [], painted: [], engine: [], roundTrip: [], stages: [], commit: []};
  // mid-range values, each unlike the one before (so that the part cache, which holds the
  // previous change's run, always has a subtree to rerun)
  const steps = Math.round((control.max - control.min) / control.step);
  const span = Math.max(2, Math.floor(0.4 * steps));
  const n = Math.round(0.3 * steps) + (i * (span % 7 ? 7 : 1)) % span;
  for (const v of [control.min + n * control.step]) {
    await frame();
    let tEvent = 0;
    const done = new Promise(r => root.addEventListener('fl-live-render', e => {
      tEvent = performance.now(); r(e.detail);
    }, {once: true}));
    const t0 = performance.now();
    input.value = String(v);
    input.dispatchEvent(new Event('input', {bubbles: true}));
    const detail = await done;
    const t1 = performance.now();
    await frame();
    const t2 = performance.now();
    out.draw.push(t1 - t0); out.painted.push(t2 - t0);
    out.engine.push(detail.timings.engine); out.roundTrip.push(detail.timings.roundTrip);
    // uPlot draws its canvases in microtasks queued by setData, which run before this one
    out.stages.push(detail.timings.stages); out.commit.push(t1 - tEvent);
  }
  return out;
}"""

ENGINE_JS = r"""async ([spec, runs]) => {
  const engine = await import('./live/engine/index.mjs');
  for (let i = 0; i < 3; i++) engine.simulate(spec);
  const ms = [];
  for (let i = 0; i < runs; i++) {
    const t0 = performance.now(); engine.simulate(spec); ms.push(performance.now() - t0);
  }
  return ms;
}"""

# The kernel of the whole run and of each part of its split (live/split.mjs, two parts), one
# after the other on the page's thread: the largest part is what a split run's kernel takes
# where the cores are idle (in the panel the parts run at once, in two workers).
PARTS_JS = r"""async ([spec, runs]) => {
  const engine = await import('./live/engine/index.mjs');
  const { splitPlan } = await import('./live/split.mjs');
  const { SIGNALS } = await import('./live/common.mjs');
  const plan = splitPlan(spec, 2, SIGNALS);
  const kernel = (robots) => {
    const timings = {};
    const options = { signals: SIGNALS, metrics: false, timings };
    engine.simulate(spec, robots ? { ...options, robots } : options);
    return timings.kernel;
  };
  const out = { whole: [], parts: plan.groups.map(() => []), groups: plan.groups };
  for (let i = 0; i < runs + 3; i++) {
    const w = kernel(null);
    const p = plan.groups.map((g) => kernel(g));
    if (i < 3) continue;
    out.whole.push(w);
    p.forEach((v, k) => out.parts[k].push(v));
  }
  return out;
}"""

PLOT_JS = r"""async ([runs]) => {
  const root = document.querySelectorAll('.fl-live')[0];
  const panel = root.flLive;
  const spec = JSON.parse(root.dataset.spec);
  const engine = await import('./live/engine/index.mjs');
  const common = await import('./live/common.mjs');
  const result = common.packResult(engine.simulate(spec, {signals: common.SIGNALS})).result;
  const names = ['leader', ...spec.followers.map(f => f.name)];
  const colors = names.map((n, k) => common.robotColor(n, k));
  const up = [], full = [], plain = [];
  for (const [decimate, out] of [[false, full], [true, up]]) {
    panel.figures.decimate = decimate;
    for (let i = 0; i < runs + 3; i++) {
      const t0 = performance.now();
      panel.figures.draw(result, spec);
      await null;   // uPlot commits its redraw in a microtask queued by setData: let it run
      const t1 = performance.now();
      if (i >= 3) out.push(t1 - t0);
    }
  }
  const host = document.createElement('div'); document.body.append(host);
  const charts = window.plainCharts(host, 5);
  const t = result.t, R = result.robots;
  for (let i = 0; i < runs + 3; i++) {
    const t0 = performance.now();
    window.plainDraw(charts[0], names.map(n => R[n].x), names.map(n => R[n].y), colors);
    window.plainDraw(charts[1], t, names.map(n => R[n].v), colors);
    window.plainDraw(charts[2], t, names.map(n => R[n].omega), colors);
    const f = spec.followers;
    const ephi = f.map(ff => R[ff.name].phi.map(p => common.wrapAngle(ff.phi_d - p)));
    const esig = f.map(ff => R[ff.name].sigma.map(s => ff.sigma_d - s));
    window.plainDraw(charts[3], t, ephi, colors.slice(1));
    window.plainDraw(charts[4], t, esig, colors.slice(1));
    const t1 = performance.now();
    if (i >= 3) plain.push(t1 - t0);
  }
  return {uplot: up, full, plain};
}"""


#: The runner's modes, measured alternately, each (parts, part cache): a run split across
#: up to 8 workers (as many as the page has: navigator.hardwareConcurrency, at least 2)
#: where its robots allow it, with the part cache (only the changed subtrees run; the cache
#: is read and written only in this mode, so it holds this mode's previous change) and
#: without it, and every run whole in one worker.
MODES = {"cached": (8, True), "split": (8, False), "whole": (1, False)}
MODE_TEXT = {"cached": "split, only the changed subtrees run (part cache)",
             "split": "runs split across the workers where the robots allow, no cache",
             "whole": "every run whole in one worker"}
# (section 2 measures the runner's modes without computing ahead: section 4 measures that)
SET_MODE_JS = ("([n, c]) => { formationLive.setRunParts(n); formationLive.setPartCache(c); "
               "formationLive.setAhead(false); }")

# A panel's slider focused and on screen, at `value`, its run drawn; computing ahead `on`.
# The slider is focused afresh (blurred first): a block of steps starts as a reader's does,
# with the act of turning to the slider. Toggling computing ahead is not a reader's act
# (setAhead), so without a fresh focus the block's first step would find nothing computed
# ahead for a reason no reader meets: a reader does not switch computing ahead on and off.
FOCUS_JS = r"""async ([index, key, value, on]) => {
  formationLive.setAhead(on);
  const root = document.querySelectorAll('.fl-live')[index];
  const input = root.querySelector(`input[name='${key}']`);
  root.scrollIntoView({block: 'start'});
  input.blur();
  input.focus();
  if (value !== null && Number(input.value) !== value) {
    const n = Number(root.dataset.renders);
    root.flLive.set(key, value);
    while (Number(root.dataset.renders) <= n || !root.flLive.idle()) {
      await new Promise(r => setTimeout(r, 5));
    }
  }
  return document.activeElement === input;
}"""

# Arm panel `index`: its next redraw is recorded with uPlot's canvas work (microtasks queued
# by setData, which run before this promise's continuation), as section 2 measures it.
ARM_JS = r"""(index) => {
  const root = document.querySelectorAll('.fl-live')[index];
  window.__next = new Promise(r => root.addEventListener('fl-live-render', (e) => {
    const tEvent = performance.now();
    r([e.detail, tEvent]);
  }, {once: true})).then(([detail, tEvent]) => ({detail, commit: performance.now() - tEvent}));
  return Number(root.dataset.renders);
}"""

# The armed redraw: input event -> metric cells updated and canvases drawn (ms).
RENDER_JS = r"""async ([index, n]) => {
  const root = document.querySelectorAll('.fl-live')[index];
  const {detail, commit} = await window.__next;
  while (!root.flLive.idle()) await new Promise(r => setTimeout(r, 2));
  const t = detail.timings;
  return {ms: t.inputToDraw + commit, ahead: t.stages.ahead, overlap: t.stages.overlap,
          value: Number(root.querySelector('input:focus')?.value ?? NaN)};
}"""

# A jump of panel `index`'s slider `key` to `value`, nothing computed ahead kept.
JUMP_JS = r"""([index, key, value]) => {
  const root = document.querySelectorAll('.fl-live')[index];
  formationLive.clearAhead();
  const input = root.querySelector(`input[name='${key}']`);
  input.value = String(value);
  input.dispatchEvent(new Event('input', {bubbles: true}));
  return Number(root.dataset.renders) - 1;
}"""


def pct(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, int(round(q * (len(v) - 1))))]


def line(name, values):
    return (f"{name:<44s} p50 {pct(values, 0.5):7.1f} ms   p95 {pct(values, 0.95):7.1f} ms   "
            f"min {min(values):7.1f} ms   (n={len(values)})")


#: The stages of one redraw, in order, as the panel reports them (timings.stages). Each
#: worker computes its followers' metrics before it replies, with the signals (worker.mjs);
#: a run whose metrics come in a second message (a share of another worker's) reports the
#: page's wait for them (metricsWait), while which they were computed in parallel.
STAGES = (("wait", "input -> run started"), ("validate", "worker: validate, build spec"),
          ("kernel", "worker: kernel"), ("collect", "worker: copy signals out"),
          ("metrics", "worker: follower metrics"),
          ("pack", "worker: pack for transfer"), ("transfer", "reply worker -> page"),
          ("figures", "figures (setData, decimation)"),
          ("metricsWait", "wait for metrics (uPlot draws meanwhile)"),
          ("commit", "uPlot canvas drawing after that"), ("dom", "metric cells, status (DOM)"))
PARALLEL = ()


def stage_lines(m: dict) -> str:
    """p50 and p95 of every stage of the redraws in ``m``, and what the stages leave out."""
    if any(st is None for st in m["stages"]):
        return "      (this panel reports no stage times)"
    rows = []
    total = [0.0] * len(m["draw"])
    for key, what in STAGES + PARALLEL:
        vals = m["commit"] if key == "commit" else [st.get(key) for st in m["stages"]]
        if any(v is None for v in vals):
            continue
        if (key, what) not in PARALLEL:
            total = [a + b for a, b in zip(total, vals)]
        rows.append(f"      {what:<40s} p50 {pct(vals, 0.5):7.2f} ms   "
                    f"p95 {pct(vals, 0.95):7.2f} ms")
    rest = [d - s for d, s in zip(m["draw"], total)]
    rows.append(f"      {'the rest (messages, event loop)':<40s} p50 {pct(rest, 0.5):7.2f} ms   "
                f"p95 {pct(rest, 0.95):7.2f} ms")
    return "\n".join(rows)


def numba_run(scenario: str):
    """A function timing one warm numba run of ``scenario`` (simulate + follower_metrics), ms."""
    import time

    import formation_lib as fl

    sc = fl.load_scenario(scenario)
    for _ in range(2):                      # compile (or load from the disk cache) first
        fl.follower_metrics(fl.simulate(sc))

    def once() -> float:
        t0 = time.perf_counter()
        fl.follower_metrics(fl.simulate(sc))
        return 1000.0 * (time.perf_counter() - t0)
    return once


def verdict(name: str, values: list, k50: float) -> str:
    """One figure's ratios to numba's p50 and its own verdict against issue 22's targets."""
    r50, r95 = pct(values, 0.5) / k50, pct(values, 0.95) / k50
    met = "met" if r50 <= 0.5 and r95 <= 1.0 else "NOT met"
    return (f"   verdict, {name}: page p50 / numba p50 = {r50:.2f} (target <= 0.5), "
            f"page p95 / numba p50 = {r95:.2f} (target <= 1): {met}")


def measure_ahead(page, index: int, scenario: str, key: str, changes: int, pace_ms: float,
                  seed: int = 22) -> None:
    """Section 4: keyboard steps and jumps with computing ahead on and off, and numba."""
    import random
    import time

    rng = random.Random(seed)
    numba = numba_run(scenario)
    control = page.evaluate("([i, k]) => document.querySelectorAll('.fl-live')[i].flLive.model"
                            ".controls.find(c => c.key === k)", [index, key])
    steps = round((control["max"] - control["min"]) / control["step"])
    start = control["min"] + round(0.3 * steps) * control["step"]
    keys = {True: [], False: []}
    served = {True: 0, False: 0}
    kernel = []
    arrow = "ArrowRight"
    on = True
    page.evaluate(FOCUS_JS, [index, key, start, on])
    begun = page.evaluate("() => formationLive.aheadState()")
    # warm-up (not measured): the workers computing ahead start cold, as on a reader's page
    for _j in range(10):
        page.keyboard.press("ArrowRight" if _j % 2 == 0 else "ArrowLeft")
        time.sleep(pace_ms / 1000)
    for j in range(changes):
        if j % 5 == 0:
            on = (j // 5) % 2 == 0
            page.evaluate(FOCUS_JS, [index, key, start if j == 0 else None, on])
            time.sleep(pace_ms / 1000)
        t0 = time.perf_counter()
        n = page.evaluate(ARM_JS, index)
        page.keyboard.press(arrow)
        got = page.evaluate(RENDER_JS, [index, n])
        keys[on].append(got["ms"])
        served[on] += bool(got["ahead"])
        if got["value"] >= control["max"] - 1.5 * control["step"]:
            arrow = "ArrowLeft"
        elif got["value"] <= control["min"] + 1.5 * control["step"]:
            arrow = "ArrowRight"
        kernel.append(numba())
        time.sleep(max(0.0, pace_ms / 1000 - (time.perf_counter() - t0)))
    paced = page.evaluate("() => formationLive.aheadState()")
    jumps = {True: [], False: []}
    overlap = 0
    stopped = page.evaluate("() => formationLive.aheadState().preempted")
    for _j in range(changes):
        for on in (True, False):
            page.evaluate("(on) => formationLive.setAhead(on)", on)
            if not on:
                # as before computing ahead: no run ahead still computing beside the jump
                page.wait_for_function("() => formationLive.aheadState().running === 0")
            # the jump comes 0-150 ms after the previous move settled: with computing ahead
            # on, its runs ahead (of the previous value) may be computing
            time.sleep(rng.uniform(0.0, 0.15))
            v = control["min"] + rng.randint(round(0.2 * steps), round(0.8 * steps)) \
                * control["step"]
            v = round(v, 9)
            page.evaluate(ARM_JS, index)
            n = page.evaluate(JUMP_JS, [index, key, v])
            got = page.evaluate(RENDER_JS, [index, n])
            jumps[on].append(got["ms"])
            overlap += bool(got["overlap"]) if on else 0
        kernel.append(numba())
    page.evaluate("() => formationLive.setAhead(true)")
    after = page.evaluate("() => formationLive.aheadState()")
    stopped = after["preempted"] - stopped
    k50 = pct(kernel, 0.5)
    print(f"{scenario}, computed ahead (slider {key}; load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())})")
    for on in (True, False):
        print(line(f"(i) keyboard step, one per {pace_ms:.0f} ms, ahead {'on' if on else 'off'}",
                   keys[on]) + f"   served ahead {served[on]}/{len(keys[on])}")
    if paced.get("paceMs") is not None:
        # the panel's own estimates after the steps (panel.mjs, ahead.mjs), which its rule
        # compares: the reader's pace and a run's time
        print(f"   after the steps: the reader's pace {paced['paceMs']:.0f} ms, a run "
              f"{paced['runMs'] or 0:.1f} ms, backed off {paced['backOffs']} times; runs "
              f"ahead kept {paced['runs'] - begun['runs']}, stopped "
              f"{paced['preempted'] - begun['preempted']} (warm-up included)")
    for on in (True, False):
        print(line(f"(ii) jump, nothing kept, ahead {'on' if on else 'off'}", jumps[on])
              + (f"   runs ahead stopped {stopped}, left computing beside {overlap}"
                 if on else ""))
    if "backOffs" in after:
        print(f"   after the jumps: backed off {after['backOffs'] - paced['backOffs']} times "
              f"during them, off at the end: {after['backedOff']}")
    print(line(f"   warm numba run, simulate + follower_metrics ({scenario})", kernel))
    print(verdict("(i) keyboard steps, ahead on", keys[True], k50))
    print(verdict("(i) keyboard steps, ahead off", keys[False], k50))
    print(verdict("(ii) jumps, ahead on", jumps[True], k50))
    print(verdict("(ii) jumps, ahead off", jumps[False], k50))
    print("   (the issue's target counts only when both (i) and (ii) meet it; (i) alone is "
          "the reader who steps with the keyboard)")


def build_page(out: Path) -> None:
    import live_panels

    static = out / "_static"
    static.mkdir(parents=True)
    for name in ("live", "vendor", "fl-style.mjs"):
        os.symlink(ROOT / "book" / "_static" / name, static / name)
    body = "".join(live_panels.panel_html(sc, fol) for sc, fol, _k in PANELS)
    (static / "bench.html").write_text(
        "<!doctype html><html><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width'>"
        "<link rel='stylesheet' href='vendor/uplot/uPlot.min.css'>"
        "<link rel='stylesheet' href='live/panel.css'>"
        f"<script>{CANVAS_RENDERER_JS}</script>"
        "<script type='module' src='live/panel.mjs'></script></head>"
        f"<body style='max-width:820px;margin:auto'>{body}</body></html>")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--changes", type=int, default=40, help="slider changes per panel")
    parser.add_argument("--runs", type=int, default=20, help="engine / plot repetitions")
    parser.add_argument("--pace", type=float, default=200.0,
                        help="ms between keyboard steps (a reader's pace)")
    parser.add_argument("--only", choices=["ahead"], default=None,
                        help="measure only the runs computed ahead (section 4)")
    args = parser.parse_args(argv)
    import live_panels
    from browser_support import CHROMIUM_ARGS, chromium_path, static_server
    from playwright.sync_api import sync_playwright

    import formation_lib as fl

    chromium = chromium_path()
    if chromium is None:
        print("Chromium not found (apt-get install chromium)")
        return 1
    tmp = Path(tempfile.mkdtemp(prefix="bench-live-"))
    try:
        build_page(tmp)
        spec = live_panels.scenario_json(fl.load_scenario("analysis-fixed"))
        with static_server(tmp / "_static") as base, sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            errors = []
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.goto(base + "bench.html", wait_until="load")
            try:
                page.wait_for_function("() => globalThis.formationLive?.startAll",
                                       timeout=60_000)
            except Exception:
                print("the panels' module did not load:", *errors, sep="\n  ")
                raise
            page.evaluate("() => formationLive.startAll()")
            page.wait_for_function("() => [...document.querySelectorAll('.fl-live')]"
                                   ".every(e => Number(e.dataset.renders) >= 1)", timeout=120_000)
            version = browser.version
            if args.only == "ahead":
                print(f"Chromium {version}; navigator.hardwareConcurrency "
                      f"{page.evaluate('() => navigator.hardwareConcurrency')}\n")
                for i, (sc, _fol, key) in enumerate(PANELS):
                    measure_ahead(page, i, sc, key, args.changes, args.pace)
                browser.close()
                return 0
            engine = page.evaluate(ENGINE_JS, [spec, args.runs])
            print(f"Chromium {version}; live panels (book/_static/live), engine "
                  "book/_static/live/engine\n")
            print(line("engine alone: §4.5.1 (3 followers, 10 s, 1 ms)", engine)
                  + "   target <= 10 ms")
            parts = page.evaluate(PARTS_JS, [spec, max(args.runs, 10)])
            print(line("   its kernel, whole run (4 robots)", parts["whole"]))
            for g, vals in zip(parts["groups"], parts["parts"]):
                print(line(f"   its kernel, split part of robots {g}", vals))
            cores = page.evaluate("() => navigator.hardwareConcurrency")
            print(f"navigator.hardwareConcurrency {cores}; load average "
                  f"{' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min)")
            for i, (sc, fol, key) in enumerate(PANELS):
                # side by side: each slider change is made with the run split across the
                # workers (where its robots allow it) and whole, then one numba run, so
                # that all three see the same load of the machine (other processes come
                # and go)
                numba = numba_run(sc)
                modes = {mode: {} for mode in MODES}
                kernel = []
                for j in range(args.changes):
                    for mode, setting in MODES.items():
                        page.evaluate(SET_MODE_JS, list(setting))
                        for k, v in page.evaluate(MEASURE_JS, [i, key, args.changes, j]).items():
                            modes[mode].setdefault(k, []).extend(v)
                    kernel.append(numba())
                page.evaluate(SET_MODE_JS, list(MODES["cached"]))
                name = f"{sc}{':' + fol if fol else ''}"
                k50 = pct(kernel, 0.5)
                for mode, m in modes.items():
                    parts = [st.get("parts", 1) if st else 1 for st in m["stages"]]
                    cached = [st.get("cached", 0) if st else 0 for st in m["stages"]]
                    print(f"{name}, {MODE_TEXT[mode]} (parts run: {min(parts)}-{max(parts)}, "
                          f"subtrees cached: {min(cached)}-{max(cached)})")
                    print(line(f"slider {key} -> figures+metrics drawn", m["draw"])
                          + "   targets p50 <= 30, p95 <= 60")
                    print(line("   ... -> next frame painted", m["painted"]))
                    print(line("   of which engine (in the workers)", m["engine"]))
                    print(stage_lines(m))
                    print(f"   ratio page p50 / numba p50 = {pct(m['draw'], 0.5) / k50:.2f} "
                          f"(target <= 0.5), page p95 / numba p50 = "
                          f"{pct(m['draw'], 0.95) / k50:.2f} (target <= 1)")
                print(line(f"   warm numba run, simulate + follower_metrics ({sc})", kernel))
                print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
            print()
            for i, (sc, _fol, key) in enumerate(PANELS):
                measure_ahead(page, i, sc, key, args.changes, args.pace)
            plots = page.evaluate(PLOT_JS, [args.runs])
            print()
            print(line("redraw 5 charts, uPlot, every sample (§4.5.1 run)", plots["full"]))
            print(line("redraw 5 charts, uPlot, per-column decimated (the panel)",
                       plots["uplot"]))
            print(line("redraw 5 charts, plain canvas renderer", plots["plain"]))
            if errors:
                print("\nconsole errors:", *errors, sep="\n  ")
            browser.close()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
