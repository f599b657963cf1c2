"""One run against its peers, and a first run in a fresh install: prints figures, asserts nothing.

Run with ``python benchmarks/bench_peers.py`` (``--skip-control`` without python-control).

1. One warm run of the thesis' section 4.5.1 (``analysis-fixed``) through
   :func:`formation_lib.simulate`: the median of repeated runs.
2. The same closed loop (the plain-Python right-hand side of ``bench_core.py``) through
   python-control: ``nlsys`` and ``input_output_response`` with RK45 at rtol 1e-8, the
   ratio to one run and the largest difference from formation_lib's poses. python-control
   is never a dependency of the book: this script installs it (``control==0.10.2``, no
   dependencies: numpy and scipy are the book's) into ``benchmarks/.peers``, a folder of its
   own that git ignores, and imports it from there.
3. Cold start: the first ``simulate`` of ``analysis-fixed`` in a fresh process with an empty
   numba cache (a fresh install, a Colab or Binder session), against a warm run. Issue 13's
   target: at most 100 times a warm run. The first ``simulate_batch`` too.
4. The ahead-of-time route: the same first run once the cache was filled by another process
   (what ``make warm`` does for a Binder image).

The other figures of issue 13 come from ``lean_rk4.py`` (the lean limit), ``bench_core.py``
(the ``solve_ivp`` peer), ``bench_speed.py`` (batches), ``bench_scaling.py`` (cost per
robot-step) and ``bench_slider.py`` (Jupyter round trips); ``make bench-all`` runs them all.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

import formation_lib as fl

HERE = Path(__file__).resolve().parent
PEERS = HERE / ".peers"
CONTROL_PIN = "control==0.10.2"
COLD_TARGET = 100.0

# ENTRY is "simulate" (one run) or "simulate_batch" (eight members of the same run, the
# lockstep kernel); CPU seconds beside wall-clock ones, as the machine may be loaded.
_COLD_PROBE = textwrap.dedent("""
    import json, sys, time
    t0 = time.perf_counter()
    import formation_lib as fl
    t_import = time.perf_counter() - t0
    sc = fl.load_scenario("analysis-fixed")
    entry = sys.argv[1]
    run = (lambda: fl.simulate(sc)) if entry == "simulate" else \
        (lambda: fl.simulate_batch([sc] * 8, record_every=100))
    t0 = time.perf_counter()
    c0 = time.process_time()
    run()
    first, cpu = time.perf_counter() - t0, time.process_time() - c0
    warm, warm_cpu = [], []
    for _ in range(5):
        t0 = time.perf_counter()
        c0 = time.process_time()
        run()
        warm.append(time.perf_counter() - t0)
        warm_cpu.append(time.process_time() - c0)
    print(json.dumps({"import": t_import, "first": first, "cpu": cpu, "warm": sorted(warm)[2],
                      "warm_cpu": sorted(warm_cpu)[2]}))
""")


def warm_run(sc: fl.Scenario, repeats: int = 7) -> tuple[float, fl.SimulationResult]:
    """Median seconds of ``repeats`` warm runs, and the result."""
    result = fl.simulate(sc)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fl.simulate(sc)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def import_control():
    """python-control from ``benchmarks/.peers`` (installed there on first use), or None."""
    if not (PEERS / "control").is_dir():
        done = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                               "--target", str(PEERS), CONTROL_PIN],
                              capture_output=True, text=True)
        if done.returncode != 0:
            print(f"    could not install {CONTROL_PIN}: {done.stderr.strip()[-300:]}")
            return None
    sys.path.insert(0, str(PEERS))
    try:
        import control
    finally:
        sys.path.pop(0)
    return control


def control_peer(sc: fl.Scenario, one: float, result: fl.SimulationResult) -> None:
    sys.path.insert(0, str(HERE))
    try:
        from bench_core import PlainClosedLoop
    finally:
        sys.path.pop(0)
    ct = import_control()
    if ct is None:
        return
    loop = PlainClosedLoop(sc)
    y0 = loop.initial_state()
    system = ct.nlsys(lambda t, x, u, params: loop.rhs(t, x), None, states=len(y0),
                      inputs=0, outputs=len(y0), name="formation")
    t_eval = result.t[::100]
    t0 = time.perf_counter()
    resp = ct.input_output_response(system, T=t_eval, X0=y0, solve_ivp_method="RK45",
                                    solve_ivp_kwargs={"rtol": 1e-8, "atol": 1e-10})
    seconds = time.perf_counter() - t0
    got = PlainClosedLoop.poses(np.asarray(resp.states))
    diff = got - result.poses[::100]
    diff[..., 2] = (diff[..., 2] + np.pi) % (2 * np.pi) - np.pi
    print(f"[2] python-control {ct.__version__} nlsys + input_output_response, RK45 rtol 1e-8: "
          f"{seconds:.2f} s = {seconds / one:.0f}x one fl.simulate run")
    print(f"    largest pose difference from fl.simulate: {np.max(np.abs(diff)):.2e} "
          "(m or rad; the peer's own tolerance)")


def cold_probe(entry: str, filled: bool = False) -> dict:
    """Figures of ``_COLD_PROBE`` for ``entry`` in a fresh process with an empty numba cache,
    or (``filled``) in a second fresh process once the first has filled the cache: the
    ahead-of-time route, as ``make warm`` fills a Binder image's cache on the same CPU."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for _ in range(2 if filled else 1):
            done = subprocess.run([sys.executable, "-c", _COLD_PROBE, entry], env=env,
                                  capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def cold_start() -> None:
    from _summary import record  # benchmarks/ is on the path of a script run from it

    for entry, label in (("simulate", "first simulate"),
                         ("simulate_batch", "first simulate_batch (8 members)")):
        f = cold_probe(entry)
        ratio = f["first"] / f["warm"]
        cpu_ratio = f["cpu"] / f["warm_cpu"]
        verdict = "meets" if ratio <= COLD_TARGET else "MISSES"
        print(f"[3] cold start (fresh process, empty numba cache, load average "
              f"{os.getloadavg()[0]:.2f}): import {f['import']:.2f} s, {label} "
              f"{f['first']:.2f} s ({f['cpu']:.2f} s CPU), warm {f['warm'] * 1e3:.1f} ms "
              f"({f['warm_cpu'] * 1e3:.1f} ms CPU)")
        by = f" (by {ratio / COLD_TARGET:.1f}x)" if ratio > COLD_TARGET else ""
        print(f"    first / warm = {ratio:.0f}x ({cpu_ratio:.0f}x in CPU time); target <= "
              f"{COLD_TARGET:.0f}x: {verdict} target{by}")
        record(f"{label}, empty numba cache", f["first"], "s", "warm run", f["warm"],
               COLD_TARGET)
    for entry, label in (("simulate", "first simulate"),
                         ("simulate_batch", "first simulate_batch (8 members)")):
        f = cold_probe(entry, filled=True)
        print(f"[4] {label} in a fresh process with the cache filled ahead of time (make "
              f"warm, the Binder image; numba compiles again on another CPU): "
              f"{f['first']:.2f} s ({f['cpu']:.2f} s CPU) = {f['first'] / f['warm']:.0f}x a "
              f"warm run ({f['cpu'] / f['warm_cpu']:.0f}x in CPU time)")
        record(f"{label}, cache filled ahead of time", f["first"], "s", "warm run",
               f["warm"], COLD_TARGET)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-control", action="store_true", help="no python-control peer")
    args = parser.parse_args(argv)
    sc = fl.load_scenario("analysis-fixed")
    one, result = warm_run(sc)
    print(f"[1] one warm run of {sc.name}, fl.simulate: median {one * 1e3:.1f} ms "
          f"(load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs)", flush=True)
    if not args.skip_control:
        control_peer(sc, one, result)
    cold_start()
    return 0


if __name__ == "__main__":
    sys.exit(main())
