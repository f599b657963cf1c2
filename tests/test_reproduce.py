"""``reproduce``: every chapter-4 figure and table, written once into a temporary folder."""

from __future__ import annotations

import csv
import subprocess
import sys

import pytest

from formation_lib import thesis as T
from formation_lib.thesis.reproduce import OUTPUT_FILES, figure_filename, reproduce

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("reproduce")
    written = reproduce(d, progress=False)
    return d, written


def test_writes_exactly_the_listed_files(out):
    d, written = out
    assert sorted(p.name for p in d.iterdir()) == sorted(OUTPUT_FILES)
    assert [p.name for p in written] == list(OUTPUT_FILES)


def test_33_figures_named_exactly(out):
    d, _ = out
    pngs = sorted(p.name for p in d.glob("*.png"))
    assert pngs == [f"fig-4.{n:02d}.png" for n in range(1, 34)]
    assert figure_filename(7) == "fig-4.07.png"
    for name in pngs:
        data = (d / name).read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 5000


@pytest.mark.parametrize("number", ["4.2", "4.3", "4.4", "4.5"])
def test_index_csv_layout(out, number):
    d, _ = out
    rows = list(csv.reader((d / f"table-{number}.csv").open(encoding="utf-8")))
    assert rows[0] == ["controller", "ISE", "ITSE", "IAE", "ITAE"]
    assert [r[0] for r in rows[1:]] == ["ISM", "PID", "BS"]


def test_convergence_csv_layout(out):
    d, _ = out
    rows = list(csv.reader((d / "table-4.1.csv").open(encoding="utf-8")))
    assert rows[0] == ["controller", "d_e", "h_e"]
    assert [r[0] for r in rows[1:]] == ["ISM", "PID", "BS"]


def test_csv_numbers_are_the_tables_values(out):
    d, _ = out
    tabs = T.recompute_tables()
    for number, tab in tabs.items():
        rows = list(csv.reader((d / f"table-{number}.csv").open(encoding="utf-8")))[1:]
        for r, row in zip(rows, tab.rows):
            expected = (row.separation, row.bearing) if number == "4.1" else row.ours
            got = [None if s == "" else float(s) for s in r[1:]]
            assert got == list(expected), (number, row.controller)


def test_markdown_has_every_table_with_thesis_numbers(out):
    d, _ = out
    md = (d / "tables.md").read_text(encoding="utf-8")
    assert md == T.tables_markdown(T.recompute_tables())
    for number in T.TABLE_NUMBERS:
        assert f"## Table {number}:" in md
    assert "0.3612" in md and "1.89" in md and "| ratio |" in md


def test_bad_dpi_is_refused(tmp_path):
    from formation_lib.errors import ParameterError

    with pytest.raises(ParameterError, match="dpi"):
        reproduce(tmp_path, progress=False, dpi=0)


def test_command_line_usage_error_exit_code():
    # --out is required: argparse's one-line usage error, exit code 2
    p = subprocess.run([sys.executable, "-m", "formation_lib", "reproduce"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "--out" in p.stderr
