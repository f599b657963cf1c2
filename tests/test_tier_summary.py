"""tools/tier_summary.py: the wall time of tiers that ran one after another or side by side."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    "tier_summary", Path(__file__).resolve().parent.parent / "tools" / "tier_summary.py")
tier_summary = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tier_summary)


def _record(began, seconds):
    return {"name": f"t{began}", "seconds": seconds, "exit": 0, "began": began,
            "order": began + seconds}


def test_tiers_one_after_another_add_up():
    records = [_record(0.0, 10.0), _record(10.0, 5.0), _record(20.0, 1.0)]
    assert tier_summary.wall_seconds(records) == pytest.approx(16.0)


def test_tiers_side_by_side_count_once():
    # unit 0-100, then three tiers together 100-160 (the longest), then browser 160-200
    records = [_record(0.0, 100.0), _record(100.0, 60.0), _record(100.0, 30.0),
               _record(101.0, 20.0), _record(160.0, 40.0)]
    assert tier_summary.wall_seconds(records) == pytest.approx(200.0)
    assert sum(r["seconds"] for r in records) == pytest.approx(250.0)


def test_a_tier_inside_another_and_a_record_without_a_start():
    inner = _record(5.0, 2.0)
    old = {"name": "old", "seconds": 3.0, "exit": 0, "order": 30.0}  # before "began" existed
    assert tier_summary.wall_seconds([_record(0.0, 10.0), inner, old]) == pytest.approx(13.0)


@pytest.mark.parametrize("cmdline, kind", [
    (["/usr/lib/chromium/chromium", "--type=renderer", "--lang=en"], "chromium renderer"),
    (["/usr/lib/chromium/chromium", "--type=gpu-process"], "chromium gpu-process"),
    # Chromium's children show their command line as one string
    (["/usr/lib/chromium/chromium --type=utility --utility-sub-type=network.mojom.x"],
     "chromium utility"),
    (["/usr/lib/chromium/chromium", "--headless", "--no-sandbox"], "chromium browser"),
    ([".venv/bin/python", "-m", "ipykernel_launcher", "-f", "k.json"], "kernel (ipykernel)"),
    ([".venv/bin/python", ".venv/bin/voila", "--no-browser"], "voila server"),
    (["/x/playwright/driver/node", "/x/playwright/driver/package/cli.js", "run-driver"],
     "playwright driver"),
    ([".venv/bin/python", "-m", "pytest", "tests/browser"], "pytest"),
    ([".venv/bin/python", "-c", "import sys;exec(eval(sys.stdin.readline()))"],
     "pytest worker"),
    ([".venv/bin/python", ".venv/bin/jupyter-book", "build", "."], "book build"),
    (["/usr/bin/make", "browser"], "make"),
])
def test_process_kinds(cmdline, kind):
    assert tier_summary.process_kind(cmdline) == kind


def test_cpu_by_kind_adds_up_processes_of_one_kind():
    meter = tier_summary._TreeCPU(root=1)
    meter.seen = {(10, "1"): 2.0, (11, "2"): 3.5, (12, "3"): 1.0}
    meter.kinds = {(10, "1"): "chromium renderer", (11, "2"): "chromium renderer",
                   (12, "3"): "pytest"}
    assert meter.by_kind() == {"chromium renderer": 5.5, "pytest": 1.0}
    assert sum(meter.by_kind().values()) == pytest.approx(meter.total())


def test_cpu_counts_a_short_lived_grandchild(tmp_path, monkeypatch):
    """A grandchild that burns CPU and ends between two readings of the sampler is still
    counted: its parent reaps it, and the run adds what was reaped. The grandchild burns
    until its own CPU clock reads BURN_S, so the tier's CPU is at least that much."""
    burn_s = 0.3
    monkeypatch.setattr(tier_summary, "TIERS", tmp_path)
    monkeypatch.setattr(tier_summary, "SAMPLE_S", 60.0)   # the sampler sees it at most once
    grandchild = ("import time\nt = time.process_time()\n"
                  f"while time.process_time() - t < {burn_s}: pass")
    child = f"import subprocess, sys; subprocess.run([sys.executable, '-c', {grandchild!r}])"
    code = tier_summary.run("burn", [sys.executable, "-c", child])
    assert code == 0
    record = json.loads((tmp_path / "burn.json").read_text())
    # a clock tick (10 ms) of rounding in the kernel's accounting
    assert record["cpu_reaped_seconds"] >= burn_s - 0.02, record
    assert record["cpu_seconds"] >= record["cpu_reaped_seconds"]
