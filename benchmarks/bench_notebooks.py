"""Execute notebooks through nbclient (as nbconvert and myst-nb do) and print each run's time.

    python benchmarks/bench_notebooks.py [--repeat 5] [--timeout 300] [notebooks ...]

Defaults: every chapter-5 notebook, 5 runs each, in a row, each in a fresh kernel. A run that
exceeds ``--timeout`` seconds in one cell is reported as a STALL (the stall of issue 14 showed
as a kernel idle in ``epoll_wait`` while the client kept waiting); so is a run in which the
client received a cell's ``execute_reply`` more than ``LATE_REPLY_S`` after the kernel sent
it. That is the stall's signature: the client misses the reply's wake-up and finds the reply
only when its poll times out (pyzmq's poll returns what is there at its timeout), so with
``--timeout 300`` a stalled cell costs 300 s and still ends "ok". The script exits non-zero if
any run stalled or failed. Nothing is written back to the notebooks.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from datetime import UTC
from pathlib import Path

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError, CellTimeoutError, DeadKernelError

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = sorted((ROOT / "notebooks").glob("ch5-*.ipynb"))
#: Wall time beyond the kernel's cell times (kernel start and shutdown included) that counts
#: as a stall.
STALL_GAP_S = 60.0
#: Seconds between the kernel's execute_reply time stamp and the client receiving it that
#: count as a missed reply (a healthy reply arrives in milliseconds, on a loaded machine
#: well under a second).
LATE_REPLY_S = 5.0


def cell_times(nb) -> list[tuple[float, int]]:
    """``[(seconds, index)]`` of the code cells, from the kernel's own time stamps
    (nbclient's ``record_timing``): what the kernel spent, not what the client waited."""
    from datetime import datetime

    out = []
    for k, cell in enumerate(nb.cells):
        stamps = cell.get("metadata", {}).get("execution", {})
        if "iopub.execute_input" in stamps and "shell.execute_reply" in stamps:
            t0, t1 = (datetime.fromisoformat(stamps[key].replace("Z", "+00:00"))
                      for key in ("iopub.execute_input", "shell.execute_reply"))
            out.append(((t1 - t0).total_seconds(), k))
    return out


def slowest_cell(nb) -> str:
    """``"[k] 3.1 s"``: the code cell the kernel spent longest on."""
    best = max(cell_times(nb), default=(0.0, -1))
    return f"[{best[1]}] {best[0]:.1f} s"


def run_once(path: Path, timeout: float) -> tuple[float, str]:
    """Execute ``path`` once in a fresh kernel; return (seconds, "ok" or what went wrong)."""
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=timeout, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}})
    late: list[str] = []

    def reply_lag(cell, cell_index, execute_reply, **_):
        from datetime import datetime

        sent = execute_reply["header"]["date"]
        if isinstance(sent, str):
            sent = datetime.fromisoformat(sent.replace("Z", "+00:00"))
        lag = (datetime.now(UTC) - sent).total_seconds()
        if lag > LATE_REPLY_S:
            late.append(f"[{cell_index}] {lag:.0f} s")

    client.on_cell_executed = reply_lag
    start = time.perf_counter()
    try:
        client.execute()
        status = "ok; slowest cell " + slowest_cell(nb)
        if late:
            status = f"STALL (reply seen late: {', '.join(late)}); " + status
        # The stall of issue 14: the kernel replies and goes idle, the client sees the reply
        # only when its poll times out. The kernel's cell times then sum to far less than
        # the wall time.
        waited = time.perf_counter() - start - sum(t for t, _ in cell_times(nb))
        if waited > STALL_GAP_S and not late:
            status = f"STALL (client waited {waited:.0f} s beyond the kernel's cell times); " \
                     + status
    except CellTimeoutError:
        status = f"STALL (a cell exceeded {timeout:g} s)"
    except DeadKernelError as exc:
        status = f"dead kernel: {exc}"
    except CellExecutionError as exc:
        status = "error: " + str(exc).strip().splitlines()[-1]
    return time.perf_counter() - start, status


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="*", type=Path, default=DEFAULT)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--timeout", type=float, default=300.0,
                        help="seconds one cell may take before the run counts as a stall")
    args = parser.parse_args(argv)
    bad = 0
    sys.path.insert(0, str(ROOT / "tests" / "browser"))
    from browser_support import measure_calibration

    print("calibration:", measure_calibration().describe(), flush=True)
    print(f"{'notebook':34s} {'run':>3s} {'seconds':>8s}  status", flush=True)
    summary = {}
    for path in args.notebooks:
        times = []
        for k in range(args.repeat):
            seconds, status = run_once(path, args.timeout)
            times.append(seconds)
            bad += not status.startswith("ok")
            print(f"{path.name:34s} {k + 1:3d} {seconds:8.1f}  {status}", flush=True)
        summary[path.name] = times
    print("\nper notebook: median (max) seconds over", args.repeat, "runs")
    for name, times in summary.items():
        print(f"  {name:34s} {statistics.median(times):6.1f} ({max(times):.1f})")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
