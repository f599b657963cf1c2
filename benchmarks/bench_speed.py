"""Batch speed against one run: prints figures, asserts nothing.

Run with ``python benchmarks/bench_speed.py`` (``--members 200`` for a shorter run).

1. One warm run of the thesis' section 4.5.1 (``analysis-fixed``: leader and ISM, PID,
   backstepping followers, 10 s at dt = 1 ms) through :func:`formation_lib.simulate`,
   recording every 100 steps: the median of repeated runs after a warm-up.
2. The same scenario with ``--members`` gain sets (default 1,000) through
   :func:`formation_lib.simulate_batch`, recording every 100 steps, once through the
   per-member kernel (``_kernel.run_batch``, the path before the lockstep kernel) and
   once through the lockstep kernel (``_batch_kernel``, vectorised across members); each
   time as a ratio to one run, and the largest difference between the two paths' results
   against the equality rule of the speed issue (1e-9 relative, 1e-9 absolute near zero).
3. Both paths on one thread (``parallel=False``) for ``--serial`` members: the cost per
   member without the threads, which other processes on the machine disturb less.

The target of issue 13 is a batch of 1,000 gain sets in at most 30 times one run.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

import formation_lib as fl
from formation_lib import _batch_kernel as BK
from formation_lib import simulator as S

TARGET_RATIO = 30.0
RECORD_EVERY = 100
FIELDS = ("poses", "inputs", "sigma", "phi", "e_sigma", "e_phi", "internals_raw",
          "controller_states", "min_distance")


def gain_sets(sc: fl.Scenario, n: int, seed: int = 2023) -> list[fl.Scenario]:
    """``n`` copies of ``sc`` with the gain ranges of benchmarks/bench_core.py."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        g = (rng.uniform(0.5, 2.0), rng.uniform(4.0, 10.0), rng.uniform(1.0, 4.0),
             rng.uniform(1.0, 6.0), rng.uniform(0.0, 0.4), rng.uniform(5.0, 15.0),
             rng.uniform(1.0, 4.0), rng.uniform(0.5, 2.0))
        out.append(sc.with_follower("ISM", controller=fl.IntegralSlidingMode(lam=g[0], k=g[1]))
                   .with_follower("PID", controller=fl.PID(kp=g[2], ki=g[3], kd=g[4]))
                   .with_follower("BS", controller=fl.Backstepping(k1=g[5], k2=g[6], k3=g[7])))
    return out


KERNEL_SECONDS: list[float] = []


def _timed(kernel):
    """``kernel`` that appends its own wall-clock seconds to :data:`KERNEL_SECONDS`."""
    def run(*args):
        t0 = time.perf_counter()
        kernel(*args)
        KERNEL_SECONDS.append(time.perf_counter() - t0)
    return run


CPU_SECONDS: list[float] = []


def timed_batch(scenarios, lockstep: bool, parallel: bool = True):
    """Seconds of one ``simulate_batch`` call, the batch, and the seconds spent in the
    lockstep kernel itself (0 on the per-member path); the call's CPU seconds (all
    threads) are appended to :data:`CPU_SECONDS`."""
    S._LOCKSTEP = lockstep
    kernels = (BK.run_lockstep, BK.run_lockstep_serial)
    BK.run_lockstep, BK.run_lockstep_serial = (_timed(k) for k in kernels)
    try:
        fl.simulate_batch(scenarios[:4], record_every=RECORD_EVERY, parallel=parallel)  # warm
        KERNEL_SECONDS.clear()
        c0 = time.process_time()
        t0 = time.perf_counter()
        batch = fl.simulate_batch(scenarios, record_every=RECORD_EVERY, parallel=parallel)
        wall = time.perf_counter() - t0
        CPU_SECONDS.append(time.process_time() - c0)
        return wall, batch, sum(KERNEL_SECONDS)
    finally:
        S._LOCKSTEP = True
        BK.run_lockstep, BK.run_lockstep_serial = kernels


def largest_difference(a, b) -> float:
    worst = 0.0
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        both = np.isfinite(x) & np.isfinite(y)
        if not np.array_equal(np.isnan(x), np.isnan(y)):
            return float("inf")
        rel = np.abs(x[both] - y[both]) / np.maximum(1.0, np.abs(y[both]))
        worst = max(worst, float(rel.max(initial=0.0)))
    return worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=1000, help="batch size (1000)")
    parser.add_argument("--repeats", type=int, default=11, help="single-run repeats (11)")
    parser.add_argument("--serial", type=int, default=100,
                        help="members of the one-thread comparison (100)")
    args = parser.parse_args()
    import numba

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"numba {numba.__version__} threads {numba.get_num_threads()}, "
          f"python {platform.python_version()}")
    sc = fl.load_scenario("analysis-fixed")
    fl.simulate(sc, record_every=RECORD_EVERY)
    times, cpu = [], []
    for _ in range(args.repeats):
        c0 = time.process_time()
        t0 = time.perf_counter()
        fl.simulate(sc, record_every=RECORD_EVERY)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    one = statistics.median(times)
    one_cpu = statistics.median(cpu)
    print(f"[1] one warm run of {sc.name} ({sc.n_steps} steps, record every {RECORD_EVERY}): "
          f"median {one * 1e3:.1f} ms over {args.repeats} (min {min(times) * 1e3:.1f})")

    scs = gain_sets(sc, args.members)
    old, b_old, _ = timed_batch(scs, lockstep=False)
    new, b_new, kernel = timed_batch(scs, lockstep=True)
    n = args.members
    scale = 1000 / n
    print(f"[2] batch of {n} gain sets, simulate_batch (record every {RECORD_EVERY}), "
          f"{numba.get_num_threads()} threads:")
    print(f"    per-member kernel: {old:.2f} s = {old / one:.0f}x one run "
          f"({old / one * scale:.0f}x per 1,000); {int(b_old.ok.sum())} completed")
    print(f"    lockstep kernel:   {new:.2f} s = {new / one:.0f}x one run "
          f"({new / one * scale:.0f}x per 1,000); {int(b_new.ok.sum())} completed")
    print(f"    of which in the lockstep kernel (with the distances): {kernel:.2f} s = "
          f"{kernel / one * scale:.0f}x one run per 1,000; the rest ({new - kernel:.2f} s) is "
          f"Python: checking and stacking the scenarios, the outputs, the messages")
    print(f"    lockstep speed-up over the per-member kernel: {old / new:.2f}x")
    # on a shared machine other processes take the cores from the two batch threads more
    # than from one single run: CPU seconds (both threads summed) are the steadier figure
    print(f"    CPU seconds (all threads): lockstep batch {CPU_SECONDS[-1]:.2f} s = "
          f"{CPU_SECONDS[-1] / one_cpu * scale:.0f}x one run's CPU per 1,000, i.e. "
          f"{CPU_SECONDS[-1] / one_cpu * scale / numba.get_num_threads():.0f}x wall on "
          f"{numba.get_num_threads()} idle cores")
    verdict = "meets" if new / one * scale <= TARGET_RATIO else "MISSES"
    print(f"    target: 1,000 gain sets <= {TARGET_RATIO:.0f}x one run: {verdict} target")
    from _summary import record  # benchmarks/ is on the path of a script run from it
    record("1,000 gain sets of 4.5.1, simulate_batch", new * scale, "s", "one run", one,
           TARGET_RATIO, note=f"record every {RECORD_EVERY}, {numba.get_num_threads()} threads")
    diff = largest_difference(b_new, b_old)
    print(f"    largest difference between the two paths (relative, all recorded signals): "
          f"{diff:.1e} (rule: <= 1e-9: {'holds' if diff <= 1e-9 else 'BROKEN'})")
    n1 = min(n, args.serial)
    old1, _, _ = timed_batch(scs[:n1], lockstep=False, parallel=False)
    new1, _, _ = timed_batch(scs[:n1], lockstep=True, parallel=False)
    print(f"[3] one thread ({n1} members, parallel=False), per member: per-member kernel "
          f"{old1 / n1 * 1e3:.1f} ms, lockstep {new1 / n1 * 1e3:.1f} ms "
          f"({old1 / new1:.2f}x); 1,000 members on one thread = "
          f"{new1 / n1 * 1000 / one:.0f}x one run (lockstep), "
          f"{old1 / n1 * 1000 / one:.0f}x (per-member)")
    try:
        print(f"    (1-minute load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs)")
    except OSError:  # pragma: no cover - not on every platform
        pass


if __name__ == "__main__":
    main()
