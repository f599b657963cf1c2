"""Time each tier of ``make test`` and print one summary of them all at the end.

``make test`` runs several tiers (lint, unit, notebooks, book build, browser), each its
own command; pytest's own summary shows only the last. This records each tier's time (wall
and CPU, the CPU of every process the tier started, with the load average) and,
for the pytest tiers, its JUnit report, and prints one table: every tier's time, its
counts, and every distinct reason a test was skipped (so a tier that could not run, for
want of Node.js or Chromium, is visible in the last lines of the run, not only in its own).

Usage::

    python tools/tier_summary.py run NAME -- COMMAND ...   # run, time, keep the exit code
    python tools/tier_summary.py report                    # the table of the tiers run

A pytest tier writes ``_build/tiers/NAME.xml`` (``--junitxml``); the times go to
``_build/tiers/NAME.json``. ``make test`` clears the folder first.
"""

from __future__ import annotations

import json
import os
import re
import resource
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

TIERS = Path(__file__).resolve().parent.parent / "_build" / "tiers"
#: How many of a pytest tier's slowest test files the table names.
TOP_FILES = 5
#: How many kinds of process the table names with their CPU time.
TOP_KINDS = 8


#: How often the CPU time of a tier's processes is read (s): a process that lives less than
#: this between two readings is missed, and the last part of each one's life.
SAMPLE_S = 0.5


def process_kind(cmdline: list[str], comm: str = "") -> str:
    """What a process of a tier is, from its command line: Chromium's processes by their
    ``--type`` (browser, renderer, gpu-process, utility, zygote), Voilà's server and its
    kernels, the Playwright driver (Node), pytest's controller and its xdist workers, a
    Jupyter Book build; else the program's name. The summary adds the CPU up by kind, so
    a slow tier shows which kind of process spent it."""
    text = " ".join(cmdline)
    # Chromium's child processes rewrite their command line as one string
    prog = os.path.basename(text.split(" ", 1)[0]) if text else comm
    if "chrom" in prog or "chrom" in comm:
        found = re.search(r"(?:^| )--type=(\S+)", text)
        return f"chromium {found.group(1) if found else 'browser'}"
    if "ipykernel_launcher" in text or "ipykernel" in text:
        return "kernel (ipykernel)"
    if prog == "voila" or "/voila " in text + " ":
        return "voila server"
    if prog == "node" and "playwright" in text:
        return "playwright driver"
    if "jupyter-book" in text or "sphinx" in text:
        return "book build"
    if prog.startswith("python") or prog in ("pytest", "ruff"):
        if "pytest" in text:
            return "pytest"
        if "exec(eval(sys.stdin.readline()))" in text:   # an execnet (xdist) worker
            return "pytest worker"
        if "tier_summary.py" in text:
            return "tier summary"
        return "python"
    return prog or comm or "?"


def _cpu_by_process() -> tuple[dict[int, int], dict[tuple[int, str], float]]:
    """Every process's parent, and its CPU seconds so far (user and system) by (pid, start)."""
    tick = os.sysconf("SC_CLK_TCK")
    parents, cpu = {}, {}
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            with open(f"/proc/{entry.name}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:     # it ended meanwhile
            continue
        pid = int(entry.name)
        parents[pid] = int(fields[1])
        cpu[(pid, fields[19])] = (int(fields[11]) + int(fields[12])) / tick
    return parents, cpu


class _TreeCPU(threading.Thread):
    """Reads, every SAMPLE_S, the CPU time of a process and all its descendants (pytest's
    workers, Chromium, Voila and its kernels: processes that ``getrusage`` does not count
    unless each parent waits for its children), keeping each process's last reading."""

    def __init__(self, root: int):
        super().__init__(daemon=True)
        self.root, self.seen, self.stop = root, {}, threading.Event()
        #: each process's kind (``process_kind``), read once, when it is first seen
        self.kinds: dict[tuple[int, str], str] = {}

    def read(self) -> None:
        if not os.path.isdir("/proc"):
            return
        parents, cpu = _cpu_by_process()
        tree = {self.root}
        changed = True
        while changed:
            changed = False
            for pid, parent in parents.items():
                if parent in tree and pid not in tree:
                    tree.add(pid)
                    changed = True
        for (pid, start), seconds in cpu.items():
            if pid in tree:
                self.seen[(pid, start)] = seconds
                if (pid, start) not in self.kinds:
                    self.kinds[(pid, start)] = _kind_of(pid)

    def run(self) -> None:
        while not self.stop.wait(SAMPLE_S):
            self.read()

    def total(self) -> float:
        return sum(self.seen.values())

    def by_kind(self) -> dict[str, float]:
        """CPU seconds by process kind, largest first."""
        out: Counter[str] = Counter()
        for key, seconds in self.seen.items():
            out[self.kinds.get(key, "?")] += seconds
        return {k: round(v, 1) for k, v in out.most_common()}


def _kind_of(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            cmdline = [a.decode(errors="replace") for a in f.read().split(b"\0") if a]
        with open(f"/proc/{pid}/comm") as f:
            comm = f.read().strip()
    except OSError:     # it ended meanwhile
        return "?"
    return process_kind(cmdline, comm)


def _reaped_cpu() -> float:
    """CPU seconds (user + system) of every ended descendant of this process that was
    waited for, each by its parent in turn (``getrusage(RUSAGE_CHILDREN)``).

    It counts what the sampling misses (a process that lived less than ``SAMPLE_S``, the
    last part of every life) but only along a chain of parents that each waited for their
    children: a process whose parent ended first, or was not waited for, is lost. Both
    figures are lower bounds; the run keeps the larger. Measured on the browser tier (one
    file, test_a11y.py): reaped 88 CPU s, sampled 352 (the xdist workers and Playwright's
    driver do not hand Chromium's CPU up the chain), so the sampled figure decides there;
    on a tier of short-lived processes the reaped one does."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(name: str, command: list[str]) -> int:
    """Run ``command``, record its wall time, CPU time, the load average before and after,
    and its exit code as tier ``name``.

    The CPU time is that of the command and every process it started: the larger of two
    lower bounds, the CPU read every SAMPLE_S (a process's last part between two readings
    is missed) and what the ended processes' parents reaped (``_reaped_cpu``); the CPU by
    process kind is the sampled one. CPU over wall time near the number of cores means the
    tier is bound by CPU, well below it that it waits.
    """
    TIERS.mkdir(parents=True, exist_ok=True)
    began = time.time()
    load0 = os.getloadavg()[0]
    reaped0 = _reaped_cpu()
    start = time.perf_counter()
    proc = subprocess.Popen(command)
    meter = _TreeCPU(proc.pid)
    meter.start()
    try:
        code = proc.wait()
    except KeyboardInterrupt:
        proc.wait()
        raise
    finally:
        meter.stop.set()
        meter.join()
    seconds = time.perf_counter() - start
    reaped = _reaped_cpu() - reaped0
    (TIERS / f"{name}.json").write_text(json.dumps(
        {"name": name, "seconds": seconds, "cpu_seconds": max(meter.total(), reaped),
         "cpu_sampled_seconds": meter.total(), "cpu_reaped_seconds": reaped,
         "cpu_by_kind": meter.by_kind(),
         "load": [load0, os.getloadavg()[0]], "cores": len(os.sched_getaffinity(0)),
         "exit": code, "began": began, "order": time.time()}))
    return code


def wall_seconds(records: list[dict]) -> float:
    """Seconds from the first tier's start to the last one's end: the sum of the tiers'
    times when they ran one after another, less when some ran side by side (``make test``
    runs the one-core tiers together). A record without a start time counts its own time."""
    spans = [(r.get("began", r["order"] - r["seconds"]), r["order"]) for r in records]
    merged = 0.0
    end = -float("inf")
    for a, b in sorted(spans):
        if b <= end:
            continue
        merged += b - max(a, end)
        end = b
    return merged


def _module(classname: str) -> str:
    """The test file of a JUnit ``classname`` (``tests.browser.test_a11y``, or with a test
    class after it), by its last module name."""
    parts = classname.split(".")
    if len(parts) > 1 and parts[-1][:1].isupper():
        parts = parts[:-1]
    return parts[-1]


def _junit(name: str) -> dict | None:
    path = TIERS / f"{name}.xml"
    if not path.is_file():
        return None
    root = ET.parse(path).getroot()
    suites = [root] if root.tag == "testsuite" else list(root.iter("testsuite"))
    counts = Counter()
    reasons: Counter[str] = Counter()
    by_file: Counter[str] = Counter()
    for suite in suites:
        for key in ("tests", "failures", "errors", "skipped"):
            counts[key] += int(suite.get(key, 0))
        for case in suite.iter("testcase"):
            skip = case.find("skipped")
            if skip is not None:
                reasons[(skip.get("message") or "").strip()[:160]] += 1
            # a test's time in JUnit includes its fixtures' set-up and tear-down
            by_file[_module(case.get("classname") or "?")] += float(case.get("time") or 0.0)
    counts["passed"] = counts["tests"] - counts["failures"] - counts["errors"] - counts["skipped"]
    return {"counts": counts, "reasons": reasons, "by_file": by_file}


def report() -> int:
    """Print the table of every tier recorded; 0 (the tiers' own exit codes decide)."""
    records = sorted((json.loads(p.read_text()) for p in TIERS.glob("*.json")),
                     key=lambda r: r["order"])
    if not records:
        print("tier summary: no tier recorded")
        return 0
    print("\n== make test: tiers ==")
    total = 0.0
    skipped_any = []
    for r in records:
        total += r["seconds"]
        sec = r["seconds"]
        line = f"{r['name']:<12} {sec / 60:6.1f} min {sec:5.0f} s  exit {r['exit']}"
        if "cpu_seconds" in r:   # records of an older run lack it
            line += (f"  cpu {r['cpu_seconds']:5.0f} s ({r['cpu_seconds'] / max(sec, 1e-9):.1f}"
                     f" of {r['cores']} cores), load {r['load'][0]:.1f}->{r['load'][1]:.1f}")
            if "cpu_sampled_seconds" in r:
                line += f" (sampled {r['cpu_sampled_seconds']:.0f} s)"
        junit = _junit(r["name"])
        if junit:
            c = junit["counts"]
            line += (f"  {c['passed']} passed, {c['failures'] + c['errors']} failed, "
                     f"{c['skipped']} skipped")
            skipped_any += [(r["name"], n, why) for why, n in junit["reasons"].items()]
        print(line)
        kinds = [(k, v) for k, v in r.get("cpu_by_kind", {}).items() if v >= 1.0]
        if kinds:
            print(" " * 13 + "cpu by process: " +
                  ", ".join(f"{k} {v:.0f} s" for k, v in kinds[:TOP_KINDS]))
        if junit and junit["by_file"]:
            # summed over the workers: more than the tier's time under pytest-xdist
            top = junit["by_file"].most_common(TOP_FILES)
            print(" " * 13 + "slowest files (test time summed over workers): " +
                  ", ".join(f"{name} {sec:.0f} s" for name, sec in top))
    wall = wall_seconds(records)
    line = f"{'total':<12} {wall / 60:6.1f} min {wall:5.0f} s"
    if total - wall > 1.0:
        line += (f"  (wall time; the tiers' own times add up to {total:.0f} s: some ran "
                 f"side by side)")
    print(line)
    if skipped_any:
        print("skipped (tier, count, reason):")
        for tier, n, why in skipped_any:
            print(f"  {tier}: {n} x {why or '(no reason given)'}")
    return 0


def main(argv: list[str]) -> int:
    if argv[:1] == ["run"] and len(argv) >= 4 and argv[2] == "--":
        return run(argv[1], argv[3:])
    if argv == ["report"]:
        return report()
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
