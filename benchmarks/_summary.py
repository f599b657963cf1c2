"""One table of the speed targets, from the figures the benchmarks measured in one run.

``make bench-all`` runs every benchmark with ``FL_BENCH_SUMMARY`` naming a file; each
script appends its headline figures to it with :func:`record` (one JSON object a line),
and this module, run last, prints them as one table: the figure, its peer (what it is
compared with), the ratio, the target and the verdict, with the load average each was
measured at. The ``make test`` line comes from the tier times of the last ``make test``
in this checkout (``_build/tiers``), when there is one. Nothing here asserts: figures
depend on the machine.

Usage: ``python benchmarks/_summary.py FILE``
"""

from __future__ import annotations

import importlib.util
import json
import os
import sys
import time
from pathlib import Path

ENV = "FL_BENCH_SUMMARY"
TIERS = Path(__file__).resolve().parents[1] / "_build" / "tiers"
#: The tiers ``make test`` runs (the perturbed ones are ``make test-perturbed``).
TEST_TIERS = ("lint", "warm", "unit", "wheel", "notebooks", "book", "browser")
#: Issue 24: ``make test`` from a fresh clone within 15 minutes on a quiet 2-core machine.
TEST_TARGET_MINUTES = 15.0


def record(figure: str, value: float, unit: str, peer: str, peer_value: float,
           target: float, note: str = "") -> None:
    """Append one figure to the summary file named by ``$FL_BENCH_SUMMARY`` (if set).

    Parameters
    ----------
    figure : str
        What was measured, e.g. ``"one run, every step recorded"``.
    value : float
        The measurement, in ``unit``.
    unit : str
        Its unit (``"ms"``, ``"s"``).
    peer : str
        What it is compared with, e.g. ``"lean numba RK4"``.
    peer_value : float
        The peer's measurement, in ``unit``.
    target : float
        The largest ratio ``value / peer_value`` the target allows.
    note : str, optional
        Anything the reader needs to weigh the figure (CPU time, threads).
    """
    path = os.environ.get(ENV)
    if not path:
        return
    row = dict(figure=figure, value=value, unit=unit, peer=peer, peer_value=peer_value,
               target=target, note=note, load=os.getloadavg()[0])
    with open(path, "a", encoding="utf-8") as f:
        f.write(json.dumps(row) + "\n")


def _tier_summary():
    """tools/tier_summary.py, the one definition of a run's wall time."""
    path = Path(__file__).resolve().parents[1] / "tools" / "tier_summary.py"
    spec = importlib.util.spec_from_file_location("tier_summary", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _test_row() -> str | None:
    records = {}
    for name in TEST_TIERS:
        f = TIERS / f"{name}.json"
        if f.is_file():
            records[name] = json.loads(f.read_text())
    if set(records) != set(TEST_TIERS):
        return None
    times = {name: r["seconds"] for name, r in records.items()}
    # the wall time where the records say when each tier ran (some run side by side),
    # else (older records) the sum of the tiers' times
    if all("order" in r for r in records.values()):
        minutes = _tier_summary().wall_seconds(list(records.values())) / 60
    else:
        minutes = sum(times.values()) / 60
    when = time.strftime("%Y-%m-%d %H:%M", time.localtime(max(
        (TIERS / f"{n}.json").stat().st_mtime for n in TEST_TIERS)))
    verdict = "meets" if minutes <= TEST_TARGET_MINUTES else "MISSES"
    parts = ", ".join(f"{n} {s / 60:.1f}" for n, s in times.items())
    return (f"make test (last run in this checkout, {when}): {minutes:.1f} min ({parts}); "
            f"target <= {TEST_TARGET_MINUTES:.0f} min: {verdict}")


def report(path: Path) -> str:
    """The summary table of the figures in ``path`` (and of the last ``make test``)."""
    rows = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()
            if line.strip()] if path.is_file() else []
    head = ("figure", "measured", "peer", "ratio", "target", "verdict", "load")
    table = []
    for r in rows:
        ratio = r["value"] / r["peer_value"]
        table.append((r["figure"] + (f" ({r['note']})" if r["note"] else ""),
                      f"{r['value']:.4g} {r['unit']}",
                      f"{r['peer']} {r['peer_value']:.4g} {r['unit']}",
                      f"{ratio:.2f}x", f"<= {r['target']:g}x",
                      "meets" if ratio <= r["target"] else "MISSES", f"{r['load']:.1f}"))
    widths = [max(len(str(c)) for c in col) for col in zip(head, *table)]
    lines = ["== make bench-all: the speed targets =="]
    for row in (head, *table):
        lines.append("  ".join(str(c).ljust(w) for c, w in zip(row, widths)).rstrip())
    test = _test_row()
    lines.append(test or "make test: no complete tier record in _build/tiers (run make test)")
    return "\n".join(lines)


if __name__ == "__main__":
    print(report(Path(sys.argv[1])))
