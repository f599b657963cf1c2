"""Time each tier of ``make test`` and print one summary of them all at the end.

``make test`` runs several tiers (lint, unit, notebooks, book build, browser), each its
own command; pytest's own summary shows only the last. This records each tier's time and,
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
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

TIERS = Path(__file__).resolve().parent.parent / "_build" / "tiers"


def run(name: str, command: list[str]) -> int:
    """Run ``command``, record its wall time and exit code as tier ``name``."""
    TIERS.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    code = subprocess.call(command)
    (TIERS / f"{name}.json").write_text(json.dumps(
        {"name": name, "seconds": time.perf_counter() - start, "exit": code,
         "order": time.time()}))
    return code


def _junit(name: str) -> dict | None:
    path = TIERS / f"{name}.xml"
    if not path.is_file():
        return None
    root = ET.parse(path).getroot()
    suites = [root] if root.tag == "testsuite" else list(root.iter("testsuite"))
    counts = Counter()
    reasons: Counter[str] = Counter()
    for suite in suites:
        for key in ("tests", "failures", "errors", "skipped"):
            counts[key] += int(suite.get(key, 0))
        for case in suite.iter("testcase"):
            skip = case.find("skipped")
            if skip is not None:
                reasons[(skip.get("message") or "").strip()[:160]] += 1
    counts["passed"] = counts["tests"] - counts["failures"] - counts["errors"] - counts["skipped"]
    return {"counts": counts, "reasons": reasons}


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
        line = f"{r['name']:<12} {r['seconds'] / 60:6.1f} min  exit {r['exit']}"
        junit = _junit(r["name"])
        if junit:
            c = junit["counts"]
            line += (f"  {c['passed']} passed, {c['failures'] + c['errors']} failed, "
                     f"{c['skipped']} skipped")
            skipped_any += [(r["name"], n, why) for why, n in junit["reasons"].items()]
        print(line)
    print(f"{'total':<12} {total / 60:6.1f} min")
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
