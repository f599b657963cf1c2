"""How soon Ctrl-C is honoured inside a compiled kernel: prints figures, asserts nothing.

Run with ``python benchmarks/bench_interrupt.py`` (``--repeat N``, default 5).

1. In this process: a timer thread sends SIGINT to the process while
   :func:`formation_lib.simulate` (one long run, 5e7 steps) or
   :func:`formation_lib.simulate_batch` (256 members in the lockstep kernel) is
   inside the kernel; the figure is the time from the signal to the
   ``KeyboardInterrupt`` caught in the caller. Target (issue 25): under 1 s.
2. The command line: ``python -m formation_lib simulate LONG --csv out.csv``
   receives SIGINT, SIGTERM and SIGHUP inside the kernel; the figure is the time
   from the signal to the process' exit (this includes the interpreter's shutdown),
   with the exit status (130, 143, 129).
3. The cost of running the kernel in a worker thread: the median time of a short run
   (1 s of ``analysis-fixed``) through the worker and called directly.

Before issue 25 the kernel held the GIL, and the signal waited for the whole run
(14.7 s in the issue's case; here, the whole 5e7-step run).
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import formation_lib as fl

LONG = fl.load_scenario("line-pid").replace(duration=50000.0, record_every=50000)


def _in_process(call, delay: float) -> float:
    """Seconds from a SIGINT sent ``delay`` s into ``call()`` to the caught interrupt."""
    sent = []

    def fire():
        time.sleep(delay)
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=fire, daemon=True).start()
    try:
        call()
    except KeyboardInterrupt:
        return time.perf_counter() - sent[0]
    raise RuntimeError("the run ended before the signal; lengthen it")


# The command line, saying on stdout when its kernel starts (start-up on a loaded machine
# can take seconds; a signal before main() meets Python's default handlers).
_CHILD = """
import sys
import formation_lib.simulator as S
from formation_lib import __main__ as M
inner = S._run_kernel
def hooked(*args, **kwargs):
    print("ready", flush=True)
    return inner(*args, **kwargs)
S._run_kernel = hooked
M._exit(M.main(sys.argv[1:]))
"""


def _cli(sig: int, folder: Path) -> tuple[float, int]:
    (folder / "long.json").write_text(LONG.to_json())
    proc = subprocess.Popen([sys.executable, "-c", _CHILD, "simulate", "long.json",
                             "--csv", "out.csv"], cwd=folder, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(1.0)
    start = time.perf_counter()
    proc.send_signal(sig)
    proc.communicate(timeout=600)
    return time.perf_counter() - start, proc.returncode


def _thread_cost(repeat: int) -> tuple[float, float]:
    """Median seconds of a short run through the worker thread and called directly."""
    from formation_lib import _interrupt

    sc = fl.load_scenario("analysis-fixed").replace(duration=1.0)
    fl.simulate(sc)

    def median() -> float:
        times = []
        for _ in range(repeat):
            start = time.perf_counter()
            fl.simulate(sc)
            times.append(time.perf_counter() - start)
        return statistics.median(times)

    worker = median()
    main_thread = _interrupt.threading.main_thread
    _interrupt.threading.main_thread = lambda: None  # as from another thread: a direct call
    try:
        direct = median()
    finally:
        _interrupt.threading.main_thread = main_thread
    return worker, direct


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    fl.simulate(LONG.replace(duration=1.0, record_every=1))  # compile (or load) first
    members = [LONG.replace(duration=5000.0, record_every=5000).with_follower(
        LONG.followers[0].name, sigma_d=1.0 + 0.001 * b) for b in range(256)]
    fl.simulate_batch([m.replace(duration=1.0, record_every=1) for m in members[:2]])
    one = [_in_process(lambda: fl.simulate(LONG), 1.0) for _ in range(args.repeat)]
    batch = [_in_process(lambda: fl.simulate_batch(members), 1.0) for _ in range(args.repeat)]
    print(f"Ctrl-C inside simulate (5e7 steps):        median {statistics.median(one):.3f} s, "
          f"max {max(one):.3f} s over {args.repeat} (target < 1 s)")
    print(f"Ctrl-C inside simulate_batch (256 members): median {statistics.median(batch):.3f} s, "
          f"max {max(batch):.3f} s over {args.repeat} (target < 1 s)")
    worker, direct = _thread_cost(10 * args.repeat)
    print(f"a 1 s analysis-fixed run: {worker * 1e3:.2f} ms through the worker thread, "
          f"{direct * 1e3:.2f} ms called directly (median of {10 * args.repeat})")
    with tempfile.TemporaryDirectory() as tmp:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            seconds, code = _cli(sig, Path(tmp))
            left = sorted(p.name for p in Path(tmp).iterdir() if p.name != "long.json")
            print(f"command line, {signal.Signals(sig).name:7s}: exit {code} after "
                  f"{seconds:.3f} s (signal to process exit); files left: {left or 'none'}")


if __name__ == "__main__":
    main()
