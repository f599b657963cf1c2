"""Where a Voilà kernel's CPU goes: each cell and each widget message, timed in the kernel.

Opt-in, for measuring the Voilà tests (never part of a verdict). With ``FL_VOILA_PROFILE``
set to a file in the environment of the test run, the test server's kernel manager
(``voila_kernels.BoundedKernelManager``) starts every kernel with an IPython start-up file
that calls :func:`install`; each kernel then appends one JSON line to that file

* per cell: its wall and CPU seconds (CPU of the whole process: numba's and BLAS's
  threads, the output thread), the main thread's CPU, the cell's digest and first line;
* per widget message from the page (``comm_msg``: a slider's change runs its callback
  here): wall and CPU seconds, the message's method and state keys;
* at the start (CPU spent before the first cell) and at the exit (the process's CPU).

Then ``python tests/browser/voila_profile.py LOG [N]`` prints each notebook's totals and
the N most expensive cells (a cell is matched to its notebook by its digest)::

    FL_VOILA_PROFILE=/tmp/voila.jsonl CI=true python -m pytest tests/browser/test_browser_voila.py
    python tests/browser/voila_profile.py /tmp/voila.jsonl 30
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

#: The environment variable naming the log (JSON lines, appended).
ENV = "FL_VOILA_PROFILE"
ROOT = Path(__file__).resolve().parents[2]


def _digest(source: str) -> str:
    return hashlib.sha1(source.encode()).hexdigest()[:10]


def startup_dir(log: str | os.PathLike) -> Path:
    """An IPython folder (for ``IPYTHONDIR``) whose start-up file installs the profile,
    next to ``log``."""
    folder = Path(log).resolve().parent / "voila-profile-ipython"
    startup = folder / "profile_default" / "startup"
    startup.mkdir(parents=True, exist_ok=True)
    (startup / "00-voila-profile.py").write_text(
        "import voila_profile\nvoila_profile.install(get_ipython())\n")
    return folder


def install(ip) -> None:
    """Time every cell and every widget message of this kernel into the log (see above)."""
    log = os.environ.get(ENV)
    if not log:
        return
    began = time.time()

    def write(record: dict) -> None:
        record.update(pid=os.getpid(), t=time.time())
        with open(log, "a") as f:
            f.write(json.dumps(record) + "\n")

    write({"ev": "start", "cpu": time.process_time()})
    running: dict[str, tuple] = {}

    def pre(info) -> None:
        running["cell"] = (time.perf_counter(), time.process_time(), time.thread_time(),
                           info.raw_cell or "")

    def post(_result) -> None:
        if "cell" not in running:
            return
        wall, cpu, main, source = running.pop("cell")
        write({"ev": "cell", "wall": time.perf_counter() - wall,
               "cpu": time.process_time() - cpu, "main": time.thread_time() - main,
               "sha": _digest(source), "head": source.strip()[:200]})

    ip.events.register("pre_run_cell", pre)
    ip.events.register("post_run_cell", post)
    kernel = getattr(ip, "kernel", None)
    handler = kernel.shell_handlers.get("comm_msg") if kernel is not None else None
    if handler is not None:
        def comm_msg(stream, idents, msg):
            wall, cpu = time.perf_counter(), time.process_time()
            try:
                return handler(stream, idents, msg)
            finally:
                data = msg.get("content", {}).get("data", {})
                write({"ev": "comm", "wall": time.perf_counter() - wall,
                       "cpu": time.process_time() - cpu, "method": data.get("method"),
                       "keys": sorted(data.get("state") or {})[:4]})

        kernel.shell_handlers["comm_msg"] = comm_msg
    atexit.register(lambda: write({"ev": "exit", "cpu": time.process_time(),
                                   "life": time.time() - began}))


def _cells_by_digest() -> dict[str, list[tuple[str, int]]]:
    out: dict[str, list[tuple[str, int]]] = defaultdict(list)
    paths = sorted((ROOT / "notebooks").glob("*.ipynb")) + sorted(
        (ROOT / "tests" / "browser" / "fixtures").glob("*.ipynb"))
    for path in paths:
        cells = json.loads(path.read_text()).get("cells", [])
        for index, cell in enumerate(cells):
            if cell.get("cell_type") == "code":
                out[_digest("".join(cell.get("source", "")))].append((path.stem, index))
    return out


def report(log: str, top: int = 25) -> str:
    """Each kernel's notebook, CPU before the first cell, in cells, in widget messages and
    in all (s); then the ``top`` cells by CPU."""
    kernels: dict[int, list[dict]] = defaultdict(list)
    for line in Path(log).read_text().splitlines():
        record = json.loads(line)
        kernels[record["pid"]].append(record)
    where = _cells_by_digest()
    rows, cells = [], []
    for records in kernels.values():
        votes = Counter(nb for r in records if r["ev"] == "cell"
                        for nb, _i in where.get(r["sha"], ()))
        name = votes.most_common(1)[0][0] if votes else "?"
        start = sum(r["cpu"] for r in records if r["ev"] == "start")
        exit_cpu = next((r["cpu"] for r in records if r["ev"] == "exit"), float("nan"))
        in_cells = sum(r["cpu"] for r in records if r["ev"] == "cell")
        comms = [r for r in records if r["ev"] == "comm"]
        rows.append((name, start, in_cells, len(comms), sum(r["cpu"] for r in comms), exit_cpu))
        for r in records:
            if r["ev"] == "cell":
                index = next((i for nb, i in where.get(r["sha"], ()) if nb == name), "?")
                first = r["head"].splitlines()[0][:70] if r["head"] else ""
                cells.append((r["cpu"], r["wall"], f"{name}[{index}]", first))
    out = [f"{'notebook':34} {'start':>6} {'cells':>7} {'msgs':>5} {'in msgs':>8} {'process':>8}"
           "   (CPU s)"]
    for name, start, in_cells, n, in_comms, total in sorted(rows, key=lambda r: -r[2] - r[4]):
        out.append(f"{name:34} {start:6.1f} {in_cells:7.1f} {n:5d} {in_comms:8.1f} {total:8.1f}")
    out.append(f"{'all ' + str(len(rows)) + ' kernels':34} {sum(r[1] for r in rows):6.1f} "
               f"{sum(r[2] for r in rows):7.1f} {sum(r[3] for r in rows):5d} "
               f"{sum(r[4] for r in rows):8.1f} {sum(r[5] for r in rows):8.1f}")
    out.append(f"\nthe {top} cells with the most CPU (s):")
    for cpu, wall, name, first in sorted(cells, reverse=True)[:top]:
        out.append(f"{cpu:6.1f} cpu {wall:6.1f} wall  {name:40} {first}")
    return "\n".join(out)


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    print(report(sys.argv[1], int(sys.argv[2]) if len(sys.argv) == 3 else 25))
