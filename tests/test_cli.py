"""The command line, run as a user would: ``python -m formation_lib ...`` in a subprocess.

Where a test runs many refused inputs, one (or the depth-sensitive ones) runs in a subprocess
and the rest through ``__main__.main`` in this process, with file-level capture (capfd) and
every warning counted as a line of standard error: each subprocess pays an interpreter start,
the numba import and a cache load for an input that is refused before any run.
"""

from __future__ import annotations

import contextlib
import csv
import json
import subprocess
import sys
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import formation_lib as fl
from formation_lib.metrics import follower_metrics

BUILTIN_NAMES = tuple(fl.builtin_scenarios())


def _cli(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "formation_lib", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=timeout)


def _main_here(capfd, *args, cwd):
    """``python -m formation_lib ARGS`` in this process: the exit status ``main`` returns,
    and what it wrote to the file descriptors 1 and 2, a warning shown as the line of
    standard error it would be in a process of its own."""
    from formation_lib.__main__ import main

    capfd.readouterr()  # what came before is not this command's
    with warnings.catch_warnings(record=True) as caught, contextlib.chdir(cwd):
        warnings.simplefilter("always")
        status = main([str(a) for a in args])
    out, err = capfd.readouterr()
    err += "".join(f"{w.category.__name__}: {w.message}\n" for w in caught)
    return subprocess.CompletedProcess(list(args), status, out, err)


def test_scenarios_lists_every_builtin(tmp_path):
    out = _cli("scenarios", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert len(lines) == len(BUILTIN_NAMES)
    assert [ln.split()[0] for ln in lines] == list(BUILTIN_NAMES)
    for ln, desc in zip(lines, fl.builtin_scenarios().values()):
        assert desc in ln


def _rows(text: str):
    reader = csv.reader(text.splitlines())
    header = next(reader)
    return header, list(reader)


def test_simulate_writes_long_format_csv(tmp_path, builtin):
    out_csv = tmp_path / "out.csv"
    res = _cli("simulate", "analysis-fixed", "--csv", out_csv, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    header, rows = _rows(out_csv.read_text())
    assert header == ["t", "robot", "x", "y", "theta", "v", "omega", "sigma", "phi"]
    r = builtin("analysis-fixed")
    R = len(r.robots)
    assert len(rows) == len(r.t) * R  # one row per step and robot
    assert [row[1] for row in rows[:R]] == list(r.robots)
    for row in rows[::R]:  # the root leader: sigma and phi empty
        assert row[1] == "leader" and row[7] == "" and row[8] == ""
    num = np.array([[float(v) for v in (row[0], *row[2:7])] for row in rows]).reshape(
        len(r.t), R, 6)
    expected = np.concatenate([r.t[:, None, None].repeat(R, 1), r.poses, r.inputs], -1)
    # %.10g: 10 significant digits, relative rounding <= 5e-10
    assert np.allclose(num, expected, rtol=6e-10, atol=1e-300)
    sig = np.array([[float(row[7]), float(row[8])] for k, row in enumerate(rows) if k % R])
    sig = sig.reshape(len(r.t), R - 1, 2)
    assert np.allclose(sig[..., 0], r.sigma, rtol=6e-10, atol=0)
    assert np.allclose(sig[..., 1], r.phi, rtol=6e-10, atol=1e-300)


def test_simulate_to_stdout_and_from_a_path(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(_SHORT)
    res = _cli("simulate", path, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    header, rows = _rows(res.stdout)
    assert header[0] == "t" and len(rows) == 11 * 2  # 0.1 s at 10 ms, leader + 1 follower


_SHORT = """\
name = "short"
duration = 0.1
dt = 0.01
c = 0.1
[leader]
pose = [0.0, 0.0, 0.0]
motion = { kind = "constant", v = 2.0, omega = 1.0 }
[[followers]]
name = "F"
leader = "leader"
pose = [-1.25, 1.5, 0.0]
sigma_d = 1.5
phi_d = 2.0943951023931953
controller = { kind = "backstepping", k1 = 10.0, k2 = 2.0, k3 = 1.0 }
"""


@pytest.mark.parametrize("name", ["analysis-fixed"])
def test_metrics_json_matches_the_python_api(name, tmp_path, builtin):
    res = _cli("metrics", name, "--json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    r = builtin(name)
    assert set(data["followers"]) == set(r.followers)
    api = follower_metrics(r)
    keys = {"ISE", "ITSE", "IAE", "ITAE", "convergence_time", "final_error"}
    for follower, entry in data["followers"].items():
        for which in ("separation", "bearing"):
            assert keys <= set(entry[which])
            for k in keys:
                # JSON writes floats with repr: they round-trip exactly
                assert entry[which][k] == api[follower][which][k], (follower, which, k)


def test_metrics_json_null_where_never_converged(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(_SHORT)
    res = _cli("metrics", path, "--json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "NaN" not in res.stdout and "Infinity" not in res.stdout
    data = json.loads(res.stdout)
    # 0.1 s is far too short for the 0.66 % band
    assert data["followers"]["F"]["separation"]["convergence_time"] is None
    assert data["followers"]["F"]["bearing"]["convergence_time"] is None


def test_metrics_table_text(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(_SHORT)
    res = _cli("metrics", path, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.strip().splitlines()
    assert lines[0].split()[:3] == ["follower", "error", "ISE"]
    assert len(lines) == 1 + 2 * 1
    assert "never" in lines[1]  # convergence time of a run too short to converge


_BAD_FILES = {
    "nan.toml": _SHORT.replace("sigma_d = 1.5", "sigma_d = nan"),
    "controller.toml": _SHORT.replace('kind = "backstepping"', 'kind = "lqr"'),
    "dt.toml": _SHORT.replace("dt = 0.01", "dt = -0.01"),
    "leader.toml": _SHORT.replace('leader = "leader"', 'leader = "ghost"'),
    "pose.toml": _SHORT.replace("pose = [-1.25, 1.5, 0.0]", "pose = [-1.25, 1.5]"),
    "broken.toml": "this is [not toml",
}


def test_bad_input_exits_2_with_one_line(tmp_path, capfd):
    """Every bad-input case, for both commands: the broken TOML file as a process, the rest
    through ``main`` in this process."""
    jobs = []
    for case in sorted(_BAD_FILES) + ["missing.toml", "no-such-builtin"]:
        if case in _BAD_FILES:
            (tmp_path / case).write_text(_BAD_FILES[case])
        target = case if case == "no-such-builtin" else tmp_path / case
        # every case through `simulate`; the loader is shared, so `metrics` gets two
        for command in ("simulate", "metrics") if case in ("nan.toml", "missing.toml") \
                else ("simulate",):
            jobs.append((command, case, target))
    results = [_cli(c, t, cwd=tmp_path) if case == "broken.toml"
               else _main_here(capfd, c, t, cwd=tmp_path) for c, case, t in jobs]
    for (command, case, _), res in zip(jobs, results):
        assert res.returncode == 2, (command, case, res.returncode, res.stderr)
        assert "Traceback" not in res.stderr, (command, case)
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), (command, case, res.stderr)
        assert res.stdout == "", (command, case)


def test_bad_option_and_command_exit_2_without_traceback(tmp_path, capfd):
    res = _cli("metrics", "analysis-fixed", "--tol", "0", cwd=tmp_path)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.strip() == "error: --tol must be a finite number > 0, got 0.0"
    res = _main_here(capfd, "fly", cwd=tmp_path)  # argparse's refusal, in this process
    assert res.returncode == 2 and "Traceback" not in res.stderr


def test_diverging_run_is_reported_not_raised(tmp_path):
    """A run that stops is not bad input: a distinct exit code (3), one line saying when,
    which robot and why, and no traceback."""
    path = tmp_path / "ontop.toml"
    path.write_text(_SHORT.replace("pose = [-1.25, 1.5, 0.0]", "pose = [-0.1, 0.0, 0.0]"))
    res = _cli("simulate", path, "--csv", tmp_path / "x.csv", cwd=tmp_path)
    assert res.returncode == 3
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "'F'" in lines[0] and "t = 0 s" in lines[0]
    assert "sigma_min" in lines[0]


# ------------------------------------------- issue 12: no file lost, no traceback


def _one_error_line(res, code):
    assert res.returncode == code, (res.returncode, res.stderr)
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    return lines[0]


def test_output_that_is_the_input_is_refused(tmp_path, capfd):
    """``simulate in.toml --csv in.toml`` replaced the scenario with CSV; now exit 2, and
    the file is intact (also through a link to it)."""
    src = tmp_path / "in.toml"
    src.write_text(_SHORT)
    (tmp_path / "link.csv").symlink_to(src)
    for out in ("in.toml", "./in.toml", "link.csv", src):  # the first as a process
        run = _cli if out == "in.toml" else lambda *a, cwd: _main_here(capfd, *a, cwd=cwd)
        line = _one_error_line(run("simulate", "in.toml", "--csv", out, cwd=tmp_path), 2)
        assert "scenario file itself" in line
        assert src.read_text() == _SHORT


def test_a_builtin_cannot_be_overwritten(tmp_path, monkeypatch, capsys):
    """In an editable install the built-ins are plain files: `simulate line-bs --csv
    <its file>` must not destroy it (run in-process on a copy of the built-ins)."""
    import shutil

    from formation_lib import cli
    from formation_lib import scenario as S

    folder = tmp_path / "scenarios"
    shutil.copytree(S._builtin_dir(), folder)
    monkeypatch.setattr(S, "_builtin_dir", lambda: folder)
    monkeypatch.setattr(cli, "_builtin_dir", lambda: folder)
    target = folder / "line-bs.toml"
    before = target.read_bytes()
    assert cli.main(["simulate", "line-bs", "--csv", str(target)]) == 2
    assert "scenario file itself" in capsys.readouterr().err
    assert target.read_bytes() == before


def test_csv_is_written_atomically_under_a_file_size_limit(tmp_path):
    """``ulimit -f 100``: the run's CSV does not fit; the old file stays whole, no
    temporary file is left, and the error is one line."""
    import resource

    keep = tmp_path / "keep.csv"
    keep.write_text("t,robot\n0,keep\n")

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (100 * 1024, 100 * 1024))

    res = subprocess.run([sys.executable, "-m", "formation_lib", "simulate", "analysis-fixed",
                          "--csv", str(keep)], capture_output=True, text=True, cwd=tmp_path,
                         preexec_fn=limit, timeout=300)
    line = _one_error_line(res, 2)
    assert "too large" in line.lower()
    assert keep.read_text() == "t,robot\n0,keep\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.csv"]


def test_broken_pipe_exits_quietly(tmp_path):
    """``simulate ... | head -1``: no 'Broken pipe' error, exit 0."""
    proc = subprocess.Popen([sys.executable, "-m", "formation_lib", "simulate",
                             "analysis-fixed"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=tmp_path)
    first = proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read()
    proc.stderr.close()
    assert proc.wait(timeout=300) == 0
    assert first.startswith(b"t,robot") and err == b""


def test_closed_stdout_is_one_line(tmp_path):
    import os

    res = subprocess.run([sys.executable, "-m", "formation_lib", "simulate", "analysis-fixed"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         cwd=tmp_path, preexec_fn=lambda: os.close(1), timeout=300)
    assert "standard output is closed" in _one_error_line(res, 2)


_LOOSE = {
    "motion kind an array": _SHORT.replace('kind = "constant"', 'kind = ["constant"]'),
    "notes nested 1000 deep": _SHORT + "[notes." + ".".join(["n"] * 1000) + "]\nx = 1\n",
    "notes arrays nested 1000 deep": _SHORT + "[notes]\nx = " + "[" * 1000 + "]" * 1000 + "\n",
    "sampling rate 1e-300": _SHORT + "[sampling]\nrate = 1e-300\n",
    "gain a string": _SHORT.replace("k1 = 10.0", 'k1 = "10"'),
    "newline in a name": _SHORT.replace('name = "F"', 'name = "F\\nG"'),
    "record_every above the steps": _SHORT.replace("c = 0.1", "c = 0.1\nrecord_every = 11"),
    "duration off the step grid": _SHORT.replace("duration = 0.1", "duration = 0.105"),
    "5e7 steps of 2 robots": _SHORT.replace("duration = 0.1", "duration = 5e5"),
}


def test_loose_input_exits_2_with_one_line(tmp_path, capfd):
    # the nesting cases as processes (how deep a parse may go depends on the stack below
    # it, and pytest's is deeper), the rest in this process
    jobs = []
    for n, (case, text) in enumerate(sorted(_LOOSE.items())):
        path = tmp_path / f"case{n}.toml"
        path.write_text(text)
        jobs.append((case, path))
    deep = [j for j in jobs if "nested" in j[0]]
    assert len(deep) == 2
    with ThreadPoolExecutor(max_workers=2) as pool:
        alone = dict(zip((c for c, _ in deep),
                         pool.map(lambda j: _cli("simulate", j[1], cwd=tmp_path), deep)))
    results = [alone[case] if case in alone else _main_here(capfd, "simulate", path,
                                                             cwd=tmp_path)
               for case, path in jobs]
    for (case, _), res in zip(jobs, results):
        assert res.returncode == 2, (case, res.returncode, res.stderr)
        assert "Traceback" not in res.stderr, case
        assert len(res.stderr.strip().splitlines()) == 1, (case, res.stderr)


def test_memory_refusal_names_every_factor(tmp_path):
    path = tmp_path / "long.toml"
    path.write_text(_SHORT.replace("duration = 0.1", "duration = 5e5").replace(
        "dt = 0.01", "dt = 0.01\nrecord_every = 1"))
    line = _one_error_line(_cli("simulate", path, cwd=tmp_path), 2)
    for word in ("duration 500000 s", "dt 0.01 s", "record_every 1", "2 robots", "MiB",
                 "memory_limit"):
        assert word in line, (word, line)


def test_oversized_scenario_file_exits_2(tmp_path):
    path = tmp_path / "huge.toml"
    with path.open("wb") as fh:
        fh.truncate(4 * 1024 ** 3)  # sparse: 4 GiB on paper
    line = _one_error_line(_cli("simulate", path, cwd=tmp_path), 2)
    assert "exceeds the limit" in line and str(path) in line


def test_unbounded_runs_exit_3_when_who_why(tmp_path, capfd):
    """The printed PID for 30 s and a model offset of 1e-300 used to exit 0 (a follower
    km away at 1e5 m/s; omega = 2.6e301 rad/s and a RuntimeWarning); now exit 3."""
    pid = tmp_path / "pid.toml"
    pid.write_text(_SHORT.replace("duration = 0.1", "duration = 30.0").replace(
        "dt = 0.01", "dt = 0.001").replace(
        'controller = { kind = "backstepping", k1 = 10.0, k2 = 2.0, k3 = 1.0 }',
        'controller = { kind = "pid", variant = "printed" }'))
    tiny = tmp_path / "tiny.toml"
    tiny.write_text(_SHORT.replace('name = "F"', 'name = "F"\nc_model = 1e-300'))
    for path, bound in ((pid, "|v| <= 1000 m/s"), (tiny, "|omega| <= 1e+06 rad/s")):
        for command in ("simulate", "metrics"):  # simulate as a process, metrics here
            run = _cli if command == "simulate" else \
                lambda *a, cwd: _main_here(capfd, *a, cwd=cwd)
            line = _one_error_line(run(command, path, "--json" if command == "metrics"
                                        else "--csv", *(() if command == "metrics"
                                                        else (tmp_path / "o.csv",)),
                                        cwd=tmp_path), 3)
            assert "'F'" in line and "stopped at t = " in line and bound in line, line


def test_export_is_atomic_and_never_over_its_input(tmp_path, monkeypatch, capsys):
    from formation_lib import cli

    src = tmp_path / "in.json"
    assert cli.main(["export", "analysis-fixed", "--out", str(src)]) == 0
    before = src.read_bytes()
    assert cli.main(["export", str(src), "--out", str(src)]) == 2
    assert "scenario file itself" in capsys.readouterr().err
    assert src.read_bytes() == before

    def broken(path, write, binary=False):  # a disk that fills up mid-write
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(cli, "atomic_write", broken)
    assert cli.main(["export", "line-bs", "--out", str(src)]) == 2
    assert "No space left" in capsys.readouterr().err
    assert src.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == [
        "in.json"]


def test_atomic_writer_leaves_the_old_file_on_any_failure(tmp_path):
    from formation_lib._io import atomic_write

    target = tmp_path / "keep.csv"
    target.write_text("old\n")
    for exc in (OSError(27, "File too large"), KeyboardInterrupt()):
        def fail(fh, exc=exc):
            fh.write("half a line")
            raise exc

        with pytest.raises(type(exc)):
            atomic_write(target, fail)
        assert target.read_text() == "old\n"
        assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.csv"]
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    atomic_write(link, lambda fh: fh.write("new\n"))  # through a link: the target changes
    assert link.is_symlink() and target.read_text() == "new\n"


def test_warm_compiles_both_kernels_and_says_so(capsys):
    from formation_lib import cli

    assert cli.main(["warm"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [ln.split()[0] for ln in out[:2]] == ["simulate", "simulate_batch"]
    assert "cached" in out[-1]
    seconds = fl.warmup.warm_up()
    assert set(seconds) == {"simulate", "simulate_batch", "simulate_featured", "metrics"}
    assert all(s >= 0.0 for s in seconds.values())


def test_warm_in_two_processes_reports_every_entry_in_order(capsys):
    """``warm --jobs 2`` compiles the batch kernel in a second process: every entry is
    still reported, in the order of one process; other job counts are refused by name."""
    from formation_lib import cli

    seconds = fl.warmup.warm_up(jobs=2)
    assert list(seconds) == list(fl.warmup.WARM_ENTRIES)
    assert all(s >= 0.0 for s in seconds.values())
    for bad in (0, 3, True, 1.5):
        with pytest.raises(fl.ParameterError, match="jobs must be 1 or 2"):
            fl.warmup.warm_up(jobs=bad)
    assert cli.main(["warm", "--jobs", "3"]) == 2
    assert "argument --jobs: invalid choice: 3" in capsys.readouterr().err
