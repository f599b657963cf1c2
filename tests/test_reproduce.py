"""``reproduce``: every chapter-4 figure and table, written once into a temporary folder."""

from __future__ import annotations

import csv
import subprocess
import sys

import pytest

from formation_lib import thesis as T
from formation_lib.thesis import reproduce as R
from formation_lib.thesis.reproduce import MANIFEST_FILE, OUTPUT_FILES, figure_filename, reproduce

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("reproduce")
    written = reproduce(d, progress=False)
    return d, written


def test_writes_exactly_the_listed_files(out):
    d, written = out
    assert sorted(p.name for p in d.iterdir()) == sorted(OUTPUT_FILES + (MANIFEST_FILE,))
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


# ------------------------------------------------ issue 12: no user file lost, ever


def _fake_render(stage, progress, dpi):
    """Stands in for the minutes of simulation and drawing: the same names, tiny files."""
    for name in OUTPUT_FILES:
        (stage / name).write_text(f"new {name}\n")


def _leftovers(d):
    return [p.name for p in d.iterdir() if p.name != MANIFEST_FILE
            and (p.name.startswith(".reproduce-") or p.name.endswith(".tmp"))]


def test_rerun_over_its_own_files_is_allowed(out, tmp_path, monkeypatch):
    import shutil

    d = tmp_path / "copy"
    shutil.copytree(out[0], d)
    assert R.foreign_files(d) == []  # the manifest lists every file reproduce wrote
    monkeypatch.setattr(R, "_render", _fake_render)
    written = reproduce(d, progress=False)
    assert [p.read_text() for p in written] == [f"new {n}\n" for n in OUTPUT_FILES]
    assert R.foreign_files(d) == [] and _leftovers(d) == []


def test_a_users_file_is_refused_unless_forced(tmp_path, monkeypatch):
    monkeypatch.setattr(R, "_render", _fake_render)
    mine = tmp_path / "tables.md"
    mine.write_text("my notes\n")
    with pytest.raises(ValueError, match="tables.md.*--force") as info:
        reproduce(tmp_path, progress=False)
    assert "\n" not in str(info.value)
    assert mine.read_text() == "my notes\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tables.md"]
    reproduce(tmp_path, progress=False, force=True)
    assert mine.read_text() == "new tables.md\n"
    # a file reproduce wrote and the user edited since is the user's again
    mine.write_text("edited\n")
    with pytest.raises(ValueError, match="tables.md"):
        reproduce(tmp_path, progress=False)
    assert mine.read_text() == "edited\n"


@pytest.mark.parametrize("bad", ["", " ", None])
def test_an_empty_output_path_is_refused(bad, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(R, "_render", _fake_render)
    with pytest.raises(ValueError, match="out_dir"):
        reproduce(bad, progress=False)
    assert list(tmp_path.iterdir()) == []


def test_interrupt_leaves_the_folder_as_it_was(tmp_path, monkeypatch):
    def interrupted(stage, progress, dpi):
        (stage / OUTPUT_FILES[0]).write_text("half")
        raise KeyboardInterrupt

    (tmp_path / "keep.txt").write_text("keep")
    monkeypatch.setattr(R, "_render", interrupted)
    with pytest.raises(KeyboardInterrupt):
        reproduce(tmp_path, progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]


def test_cli_reproduce_interrupt_and_refusal_are_one_line(tmp_path, monkeypatch, capsys):
    from formation_lib import cli

    def interrupted(stage, progress, dpi):
        raise KeyboardInterrupt

    monkeypatch.setattr(R, "_render", interrupted)
    cmds = [R.COMMAND]
    assert cli.main(["reproduce", "--out", str(tmp_path / "a"), "--quiet"], commands=cmds) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "interrupted" in err and "Traceback" not in err
    assert [p.name for p in (tmp_path / "a").iterdir()] == []
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "table-4.2.csv").write_text("mine")
    assert cli.main(["reproduce", "--out", str(tmp_path / "b"), "--quiet"], commands=cmds) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--force" in err
    assert cli.main(["reproduce", "--out", "", "--quiet"], commands=cmds) == 2
    monkeypatch.setattr(R, "_render", _fake_render)
    forced = ["reproduce", "--out", str(tmp_path / "b"), "--quiet", "--force"]
    assert cli.main(forced, commands=cmds) == 0
    assert (tmp_path / "b" / "table-4.2.csv").read_text() == "new table-4.2.csv\n"
