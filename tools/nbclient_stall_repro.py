"""Reproduce the notebook stall of issue 14 in seconds; show that ``capture.panel`` avoids it.

    python tools/nbclient_stall_repro.py [--cells 40] [--runs 3] [--timeout 3]

Builds two throw-away notebooks of ``--cells`` identical panel cells around one function that
draws a figure and prints a line (as the chapter-5 ``explore_*`` functions do):

* ``interact``: ``ipywidgets.interact(f, x=...)``;
* ``panel``: ``formation_lib.interactive.capture.panel(f, x=...)``.

Each is executed ``--runs`` times through nbclient (as nbconvert, myst-nb and Voilà do) with a
per-cell timeout of ``--timeout`` seconds. For every cell it compares the kernel's
``execute_reply`` time stamp with the moment the client received the reply: a reply seen
late by about the timeout is one the client missed until its poll timed out. With no timeout
(nbconvert's default) such a cell hangs for good. Prints the late cells per run; exits 1 if the
``panel`` notebook had any (the ``interact`` one is expected to have some, more under load:
run it next to ``taskset -c 0 sh -c 'while :; do :; done'`` pinned to the same core).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from datetime import UTC, datetime

import nbformat
from nbclient import NotebookClient

SETUP = """\
import ipywidgets as W
import matplotlib.pyplot as plt
from formation_lib.interactive.capture import panel

def f(x=1):
    plt.plot([0, x])
    plt.show()
    print("value", x)
"""
CELLS = {"interact": "W.interact(f, x=W.IntSlider(1, 0, 5));",
         "panel": "panel(f, x=W.IntSlider(1, 0, 5));"}
#: A reply later than this (s) was missed; a healthy one takes milliseconds.
LATE_S = 1.0


def notebook(kind: str, n_cells: int):
    cells = [nbformat.v4.new_code_cell(SETUP)]
    cells += [nbformat.v4.new_code_cell(CELLS[kind]) for _ in range(n_cells)]
    return nbformat.v4.new_notebook(cells=cells, metadata={"kernelspec": {
        "name": "python3", "display_name": "Python 3", "language": "python"}})


def run(kind: str, n_cells: int, timeout: int, cwd: str) -> list[tuple[int, float]]:
    """Execute once; return ``[(cell, seconds late)]``."""
    nb = notebook(kind, n_cells)
    client = NotebookClient(nb, timeout=timeout, kernel_name="python3",
                            resources={"metadata": {"path": cwd}})
    late = []

    def reply_lag(cell, cell_index, execute_reply, **_):
        sent = execute_reply["header"]["date"]
        if isinstance(sent, str):
            sent = datetime.fromisoformat(sent.replace("Z", "+00:00"))
        lag = (datetime.now(UTC) - sent).total_seconds()
        if lag > LATE_S:
            late.append((cell_index, round(lag, 1)))

    client.on_cell_executed = reply_lag
    client.execute()
    return late


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=40)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--timeout", type=int, default=3,
                        help="per-cell timeout (s); a missed reply is seen this late")
    args = parser.parse_args(argv)
    totals = {}
    with tempfile.TemporaryDirectory() as cwd:
        for kind in CELLS:
            totals[kind] = 0
            for k in range(args.runs):
                start = time.perf_counter()
                late = run(kind, args.cells, args.timeout, cwd)
                totals[kind] += len(late)
                print(f"{kind:8s} run {k + 1}: {time.perf_counter() - start:5.1f} s, "
                      f"replies seen late (cell, s): {late}", flush=True)
    n = args.cells * args.runs
    for kind, count in totals.items():
        print(f"{kind:8s}: {count} of {n} cells had their reply seen late")
    return 1 if totals["panel"] else 0


if __name__ == "__main__":
    sys.exit(main())
