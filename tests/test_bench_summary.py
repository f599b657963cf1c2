"""The table ``make bench-all`` ends with (benchmarks/_summary.py): ratios and verdicts."""

from __future__ import annotations

import importlib.util
from pathlib import Path

SUMMARY = Path(__file__).resolve().parents[1] / "benchmarks" / "_summary.py"


def _module():
    spec = importlib.util.spec_from_file_location("bench_summary", SUMMARY)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_each_recorded_figure_gets_its_ratio_and_verdict(tmp_path, monkeypatch):
    summary = _module()
    out = tmp_path / "figures.jsonl"
    monkeypatch.setenv(summary.ENV, str(out))
    summary.record("cold start", 3.0, "s", "warm run", 0.02, 100.0)  # 150x: misses
    summary.record("one run", 14.0, "ms", "lean loop", 10.0, 1.5, note="CPU time")  # 1.40x
    monkeypatch.setattr(summary, "TIERS", tmp_path / "no-tiers")
    lines = summary.report(out).splitlines()
    cold = next(line for line in lines if line.startswith("cold start"))
    one = next(line for line in lines if line.startswith("one run (CPU time)"))
    assert "150.00x" in cold and "MISSES" in cold and "<= 100x" in cold
    assert "1.40x" in one and "meets" in one and "MISSES" not in one
    assert lines[-1].startswith("make test: no complete tier record")


def test_nothing_is_written_without_the_variable(tmp_path, monkeypatch):
    summary = _module()
    monkeypatch.delenv(summary.ENV, raising=False)
    monkeypatch.chdir(tmp_path)
    summary.record("x", 1.0, "s", "y", 1.0, 1.0)
    assert list(tmp_path.iterdir()) == []


def test_the_make_test_line_sums_the_tiers(tmp_path, monkeypatch):
    summary = _module()
    assert summary.TEST_TIERS == ("lint", "warm", "unit", "wheel", "notebooks", "book",
                                  "browser")
    for name, seconds in zip(summary.TEST_TIERS, (1, 60, 60, 40, 100, 30, 609)):
        (tmp_path / f"{name}.json").write_text(f'{{"name": "{name}", "seconds": {seconds}}}')
    monkeypatch.setattr(summary, "TIERS", tmp_path)
    line = summary.report(tmp_path / "none.jsonl").splitlines()[-1]
    assert "15.0 min" in line and "meets" in line  # 900 s: the target itself
    (tmp_path / "browser.json").write_text('{"name": "browser", "seconds": 700}')
    assert "MISSES" in summary.report(tmp_path / "none.jsonl").splitlines()[-1]


def test_the_make_test_line_is_the_wall_time_of_tiers_side_by_side(tmp_path, monkeypatch):
    summary = _module()
    # lint, warm, unit one after the other; wheel, notebooks, book together; then the browser
    spans = {"lint": (0, 1), "warm": (1, 41), "unit": (41, 141), "wheel": (141, 221),
             "notebooks": (141, 261),
             "book": (141, 201), "browser": (261, 870)}
    for name, (a, b) in spans.items():
        (tmp_path / f"{name}.json").write_text(
            f'{{"name": "{name}", "seconds": {b - a}, "began": {a}, "order": {b}}}')
    monkeypatch.setattr(summary, "TIERS", tmp_path)
    line = summary.report(tmp_path / "none.jsonl").splitlines()[-1]
    # 870 s of wall time (the tiers' own times add up to 1010 s: 16.8 min, a miss)
    assert "14.5 min" in line and "meets" in line
