"""Where outputs go (issue 25, classes 1, 2, 4 and 5).

1. Streams and special files are written into, never renamed over; ``-`` is stdout;
   a pipe that closes early ends the command quietly.
2. ``reproduce`` never writes through a link out of its folder, and a ``--force``
   run is all or nothing.
4. What can be checked before a run is checked before it.
5. Every name the file system accepts can be written (the temporary name is short).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import stat
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import pytest

import formation_lib as fl
from formation_lib import _io, cli
from formation_lib._io import atomic_write
from formation_lib.thesis import reproduce as R
from formation_lib.thesis.reproduce import MANIFEST_FILE, OUTPUT_FILES, reproduce

ROOT = Path(__file__).resolve().parents[1]


def _cli(*args, timeout=300, **kwargs):
    return subprocess.run([sys.executable, "-m", "formation_lib", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, **kwargs)


def _no_run(*args, **kwargs):
    raise AssertionError("the run started before the output was checked")


def _leftovers(folder: Path) -> list[str]:
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")
            or p.name.startswith(".reproduce-")]


# ------------------------------------------------------------ 1. streams and devices

def test_a_fifo_is_written_into_not_replaced(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()), daemon=True)
    reader.start()
    atomic_write(fifo, lambda fh: fh.write("through the pipe\n"))
    reader.join(timeout=60)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode), "the FIFO was replaced by a regular file"
    assert got == ["through the pipe\n"]
    assert _leftovers(tmp_path) == []


def test_dev_null_stays_a_character_device(tmp_path):
    before = os.stat("/dev/null")
    res = _cli("export", "line-pid", "--out", "/dev/null", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev


def test_a_unix_socket_is_connected_and_written(tmp_path):
    folder = Path(tempfile.mkdtemp(prefix="sock-", dir="/tmp"))  # socket paths: <= 107 bytes
    try:
        path = folder / "s"
        server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        server.bind(str(path))
        server.listen(1)
        got = []

        def serve():
            conn, _ = server.accept()
            with conn:
                chunks = []
                while data := conn.recv(65536):
                    chunks.append(data)
                got.append(b"".join(chunks))

        t = threading.Thread(target=serve, daemon=True)
        t.start()
        atomic_write(path, lambda fh: fh.write("over the socket\n"))
        t.join(timeout=60)
        server.close()
        assert stat.S_ISSOCK(os.stat(path).st_mode)
        assert got == [b"over the socket\n"]
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def test_dev_stdout_appends_to_the_redirected_file(tmp_path):
    log = tmp_path / "log.txt"
    log.write_text("earlier line\n")
    with open(log, "a") as fh:
        res = subprocess.run([sys.executable, "-m", "formation_lib", "export", "line-pid",
                              "--out", "/dev/stdout"], stdout=fh, stderr=subprocess.PIPE,
                             text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    text = log.read_text()
    assert text.startswith("earlier line\n"), text[:200]
    assert json.loads(text[len("earlier line\n"):])["name"] == "line-pid"


def test_a_link_to_dev_stdout_is_a_stream_too(tmp_path):
    log = tmp_path / "log.txt"
    log.write_text("earlier line\n")
    (tmp_path / "out.json").symlink_to("/dev/stdout")
    with open(log, "a") as fh:
        res = subprocess.run([sys.executable, "-m", "formation_lib", "export", "line-pid",
                              "--out", "out.json"], stdout=fh, stderr=subprocess.PIPE,
                             text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert log.read_text().startswith("earlier line\n{")
    assert (tmp_path / "out.json").is_symlink()


def test_dash_means_standard_output(tmp_path):
    res = _cli("export", "line-pid", "--out", "-", cwd=tmp_path)
    assert res.returncode == 0 and json.loads(res.stdout)["name"] == "line-pid"
    assert list(tmp_path.iterdir()) == []  # no file called "-"
    res = _cli("export", "line-pid", "--out", "./-", cwd=tmp_path)
    assert res.returncode == 0 and (tmp_path / "-").is_file()  # ./- is the file


@pytest.mark.parametrize("out", ["-", "/dev/stdout"])
def test_a_pipe_closed_early_ends_quietly(out, tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "formation_lib", "simulate", "circle-pid",
                             "--csv", out], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=tmp_path)
    first = proc.stdout.readline()
    proc.stdout.close()  # as `| head -1` does
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == 0, err
    assert first.startswith(b"t,robot") and "Traceback" not in err and "Error" not in err


@pytest.mark.parametrize("make", ["folder", "block"])
def test_a_folder_or_block_device_is_refused_before_the_run(make, tmp_path, monkeypatch,
                                                            capsys):
    if make == "folder":
        target = tmp_path / "out.csv"
        target.mkdir()
    else:
        blocks = [p for p in Path("/dev").iterdir() if p.is_block_device()]
        if not blocks:
            pytest.skip("no block device visible")
        target = blocks[0]
    monkeypatch.setattr(cli, "simulate", _no_run)
    assert cli.main(["simulate", "line-pid", "--csv", str(target)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(target) in err
    assert ("folder" in err) if make == "folder" else ("block device" in err)


# ------------------------------------------------------------ 4. checks before the run

def test_a_missing_output_folder_is_reported_before_the_run(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "simulate", _no_run)
    missing = tmp_path / "no" / "such" / "out.csv"
    assert cli.main(["simulate", "line-pid", "--csv", str(missing)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "does not exist" in err and str(missing.parent) in err
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    assert cli.main(["export", "line-pid", "--out", str(blocker / "x.json")]) == 2
    assert "is not a folder" in capsys.readouterr().err


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into any folder")
def test_an_unwritable_output_folder_is_reported_before_the_run(tmp_path, monkeypatch, capsys):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    monkeypatch.setattr(cli, "simulate", _no_run)
    assert cli.main(["simulate", "line-pid", "--csv", str(locked / "out.csv")]) == 2
    assert "permission denied" in capsys.readouterr().err


@pytest.mark.parametrize("tol", ["inf", "nan", "-inf", "0", "-1", "1e400"])
def test_a_bad_tolerance_is_refused_before_the_run(tol, monkeypatch, capsys):
    monkeypatch.setattr(cli, "simulate", _no_run)
    assert cli.main(["metrics", "line-pid", f"--tol={tol}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--tol" in err and "finite" in err


def test_reproduce_checks_its_folder_before_rendering(tmp_path, monkeypatch):
    monkeypatch.setattr(R, "_render", _no_run)
    blocker = tmp_path / "file"
    blocker.write_text("a file, not a folder")
    with pytest.raises(ValueError, match="not a folder"):
        reproduce(blocker / "sub", progress=False)
    out = tmp_path / "out"
    (out / "table-4.2.csv").mkdir(parents=True)
    with pytest.raises(ValueError, match="table-4.2.csv is a folder"):
        reproduce(out, progress=False, force=True)


# ------------------------------------------------------------ 5. long names

def _name(n_bytes: int, wide: bool) -> str:
    if wide:  # two bytes per character in UTF-8; pad with ASCII to the exact length
        stem = "é" * ((n_bytes - 4) // 2)
        stem += "x" * (n_bytes - 4 - len(stem.encode()))
    else:
        stem = "n" * (n_bytes - 4)
    name = stem + ".csv"
    assert len(name.encode()) == n_bytes
    return name


@pytest.mark.parametrize("n_bytes", [200, 242, 250, 254, 255])
@pytest.mark.parametrize("wide", [False, True])
def test_every_name_the_file_system_accepts_can_be_written(n_bytes, wide, tmp_path):
    path = tmp_path / _name(n_bytes, wide)
    try:
        path.write_text("probe")  # the file system's own verdict on the name
        path.unlink()
    except OSError:
        pytest.skip(f"this file system refuses {n_bytes}-byte names")
    _io.check_output_path(path)
    atomic_write(path, lambda fh: fh.write("complete\n"))
    assert path.read_text() == "complete\n"
    atomic_write(path, lambda fh: fh.write("again\n"))  # over an existing long name too
    assert path.read_text() == "again\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]


def test_a_name_past_the_limit_is_refused_with_the_limit(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "simulate", _no_run)
    path = tmp_path / ("n" * 252 + ".csv")  # 256 bytes
    assert cli.main(["simulate", "line-pid", "--csv", str(path)]) == 2
    err = capsys.readouterr().err
    assert "256 bytes" in err and "255" in err


def test_a_long_csv_name_from_the_command_line(tmp_path):
    name = _name(255, wide=True)
    res = _cli("export", "line-pid", "--out", name, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert json.loads((tmp_path / name).read_text())["name"] == "line-pid"


# ------------------------------------------------------------ 2. links and --force

def _fake_render(content):
    def render(stage, progress, dpi):
        for name in OUTPUT_FILES:
            (stage / name).write_text(f"{content} {name}\n")
    return render


@pytest.mark.parametrize("force", [False, True])
def test_reproduce_never_writes_through_a_manifest_link_out_of_its_folder(force, tmp_path,
                                                                          monkeypatch):
    victim = tmp_path / "precious.json"
    victim.write_text("my data\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / MANIFEST_FILE).symlink_to(victim)
    monkeypatch.setattr(R, "_render", _fake_render("new"))
    with pytest.raises(ValueError) as info:
        reproduce(out, progress=False, force=force)
    assert str(out / MANIFEST_FILE) in str(info.value) and "link" in str(info.value)
    assert victim.read_text() == "my data\n"
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST_FILE]


def test_reproduce_refuses_an_output_name_linked_out_of_its_folder(tmp_path, monkeypatch):
    victim = tmp_path / "mine.md"
    victim.write_text("mine\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "tables.md").symlink_to(victim)
    monkeypatch.setattr(R, "_render", _fake_render("new"))
    with pytest.raises(ValueError, match="tables.md"):
        reproduce(out, progress=False, force=True)
    assert victim.read_text() == "mine\n" and (out / "tables.md").is_symlink()


def test_a_link_inside_the_folder_is_allowed(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    monkeypatch.setattr(R, "_render", _fake_render("old"))
    reproduce(out, progress=False)
    (out / "manifest-copy.json").write_text((out / MANIFEST_FILE).read_text())
    (out / MANIFEST_FILE).unlink()
    (out / MANIFEST_FILE).symlink_to("manifest-copy.json")
    monkeypatch.setattr(R, "_render", _fake_render("new"))
    reproduce(out, progress=False)
    assert (out / "tables.md").read_text() == "new tables.md\n"


@pytest.mark.parametrize("fail_at", [0, 10, len(OUTPUT_FILES) - 1])
def test_a_forced_run_that_fails_halfway_leaves_the_old_set(fail_at, tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "tables.md").write_text("the user's own notes\n")  # foreign: needs --force
    (out / "keep.txt").write_text("unrelated\n")
    monkeypatch.setattr(R, "_render", _fake_render("old"))
    reproduce(out, progress=False, force=True)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real_replace = os.replace
    calls = []

    def failing_replace(src, dst, *args, **kwargs):
        dst = Path(dst)
        if dst.parent == out and dst.name in OUTPUT_FILES:
            calls.append(dst.name)
            if len(calls) == fail_at + 1:
                raise OSError(28, "No space left on device")
        return real_replace(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", failing_replace)
    monkeypatch.setattr(R, "_render", _fake_render("new"))
    with pytest.raises(OSError, match="No space"):
        reproduce(out, progress=False, force=True)
    monkeypatch.setattr(os, "replace", real_replace)
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    assert after == before  # every old file, the old manifest, nothing else


def test_a_signal_during_the_moves_takes_effect_after_them():
    class Stop(Exception):
        pass

    def handler(signum, frame):
        raise Stop(signum)

    old = signal.signal(signal.SIGHUP, handler)
    steps = []
    try:
        with pytest.raises(Stop):
            with R._DeferredSignals():
                os.kill(os.getpid(), signal.SIGHUP)
                steps.append("after the signal")  # not cut short
                steps.append("moves done")
        assert steps == ["after the signal", "moves done"]
        assert signal.getsignal(signal.SIGHUP) is handler  # restored
    finally:
        signal.signal(signal.SIGHUP, old)


def test_the_output_rules_are_in_the_cli_docs_and_the_readme():
    doc = cli.__doc__
    for rule in ("``-`` means standard output", "byte-order mark", "atomically",
                 "written into, never renamed over", "130", "143", "129"):
        assert rule in doc, rule
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for rule in ("atomic writes", "--force", "SIGTERM", "/dev/stdout", "byte-order mark",
                 "130, 143, 129", "`-` is standard output"):
        assert rule.lower() in readme.lower(), rule
    assert fl.load_scenario("line-pid")  # the package still loads its own scenarios
