"""Signals end a run cleanly and at once (issue 25, class 3).

Each test starts the command line in a subprocess, waits until it is where the
signal should find it (inside a compiled kernel, writing a CSV, rendering
``reproduce``'s set), sends SIGINT, SIGTERM or SIGHUP and checks the exit status
(128 + the signal's number), the one line on stderr and that no temporary file
is left. The time from the signal to the exit is printed (``-s`` shows it); it
is asserted only against a hang guard of 10 s, never a tight bound, since the
machine may be loaded. ``benchmarks/bench_interrupt.py`` measures it properly.

The interruptible runs step a batch in member slices; the last tests check that
sliced and unsliced runs give the same numbers, bit for bit.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import formation_lib as fl
from formation_lib import simulator as S

HANG_GUARD = 10.0  # s: only catches a signal that is not honoured at all

# A run of 5e7 steps with five followers: minutes of kernel time on any machine.
LONG = """\
name = "long"
duration = 50000.0
dt = 0.001
c = 0.1
record_every = 50000
[leader]
pose = [0.0, 0.0, 0.0]
motion = { kind = "constant", v = 1.0, omega = 0.2 }
""" + "".join(f"""
[[followers]]
name = "F{i}"
leader = "leader"
pose = [{-1.0 - i}, 1.0, 0.0]
sigma_d = 1.5
phi_d = 2.0
controller = {{ kind = "pid" }}
""" for i in range(5))

# The child: the command line, with a hook that says on stdout when the stage the test
# aims at has begun. It starts with the three signals at their defaults, as from a
# terminal: under nohup or in a background job the test runner's own SIGHUP (or SIGINT)
# is ignored, and an ignored signal stays ignored by design (the nohup test below).
_CHILD = textwrap.dedent("""
    import signal, sys, time
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        signal.signal(getattr(signal, name), signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    import formation_lib.simulator as S
    from formation_lib import __main__ as M
    from formation_lib.thesis import reproduce as R
    stage = sys.argv[1]
    if stage == "kernel":
        inner = S._run_kernel
        def hooked(*args, **kwargs):
            print("ready", flush=True)
            return inner(*args, **kwargs)
        S._run_kernel = hooked
    elif stage == "csv":
        def slow_write(self, fh):
            fh.write("t,robot\\n" + "0,leader\\n" * 200000)
            fh.flush()
            print("ready", flush=True)
            time.sleep(600)
        S.SimulationResult.write_csv = slow_write
    elif stage == "reproduce":
        def slow_render(folder, progress, dpi):
            for name in R.OUTPUT_FILES[:5]:
                (folder / name).write_bytes(b"x" * 3_000_000)
            print("ready", flush=True)
            time.sleep(600)
        R._render = slow_render
    M._exit(M.main(sys.argv[2:]))
""")

SIGNALS = [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)]


def _interrupt(stage: str, args: list[str], sig: int, cwd: Path) -> tuple[int, str, float]:
    """Start the child, wait for "ready", signal it; (exit status, stderr, latency in s)."""
    proc = subprocess.Popen([sys.executable, "-c", _CHILD, stage, *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()  # the first compile may take a minute: no bound here
        assert line.strip() == "ready", proc.stderr.read()
        time.sleep(0.5)  # well inside the stage
        start = time.perf_counter()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        latency = time.perf_counter() - start
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err, latency


def _temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*") if p.name.endswith(".tmp")
                  or p.name.startswith((".reproduce-", ".out")))


@pytest.mark.parametrize("sig,status", SIGNALS, ids=["SIGINT", "SIGTERM", "SIGHUP"])
def test_a_signal_inside_the_kernel_ends_the_run_at_once(sig, status, tmp_path):
    (tmp_path / "long.toml").write_text(LONG)
    code, err, latency = _interrupt("kernel", ["simulate", "long.toml", "--csv", "out.csv"],
                                    sig, tmp_path)
    print(f"\n{signal.Signals(sig).name} inside the kernel honoured in {latency:.3f} s")
    assert code == status, err
    assert err.count("\n") == 1 and "interrupted" in err and "Traceback" not in err
    assert signal.Signals(sig).name in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.toml"]
    assert latency < HANG_GUARD


@pytest.mark.parametrize("sig,status", SIGNALS, ids=["SIGINT", "SIGTERM", "SIGHUP"])
def test_a_signal_while_writing_leaves_the_old_file_and_no_temporary(sig, status, tmp_path):
    (tmp_path / "out.csv").write_text("the old file\n")
    code, err, _ = _interrupt("csv", ["simulate", "line-pid", "--csv", "out.csv"], sig,
                              tmp_path)
    assert code == status, err
    assert (tmp_path / "out.csv").read_text() == "the old file\n"
    assert _temporaries(tmp_path) == []


@pytest.mark.parametrize("sig,status", SIGNALS[1:], ids=["SIGTERM", "SIGHUP"])
def test_a_signal_during_reproduce_removes_its_staging_folder(sig, status, tmp_path):
    out = tmp_path / "out"
    code, err, _ = _interrupt("reproduce", ["reproduce", "--out", str(out), "--quiet"], sig,
                              tmp_path)
    assert code == status, err
    assert list(out.iterdir()) == []  # ~15 MB were staged; nothing is left


# 256 members x 5 robots x 5e7 steps: a minute or more of lockstep kernel even on many cores.
_BATCH_CHILD = textwrap.dedent("""
    import os, sys
    import formation_lib as fl
    sc = fl.load_scenario("line-ism").replace(duration=50000.0, record_every=50000)
    members = [sc.with_follower("F1", sigma_d=1.0 + 0.001 * b) for b in range(256)]
    fl.simulate_batch([m.replace(duration=0.01, record_every=1) for m in members[:2]])
    print("ready", flush=True)  # compiled (or loaded) before the test's clock starts
    try:
        fl.simulate_batch(members)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        os._exit(130)  # the cancelled kernel need not finish its slice
    print("finished", flush=True)
    sys.exit(0)
""")


def test_ctrl_c_inside_a_batch_kernel_is_honoured_at_once(tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", _BATCH_CHILD], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
        time.sleep(1.0)
        start = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
        latency = time.perf_counter() - start
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    print(f"\nSIGINT inside the lockstep batch kernel honoured in {latency:.3f} s")
    assert proc.returncode == 130 and "interrupted" in out, err
    assert latency < HANG_GUARD


# ------------------------------------------------------------ sliced = unsliced, bit for bit

def _batch(sampled: bool) -> list[fl.Scenario]:
    """Three and a half lockstep chunks of members (the slices are whole chunks)."""
    sc = fl.load_scenario("line-ism").replace(duration=1.0)
    if sampled:  # sampled-data control: one kernel per member (not the lockstep kernel)
        sc = sc.replace(sampling_rate=100.0)
    n = 3 * S._BK.CHUNK + S._BK.CHUNK // 2
    return [sc.with_follower("F1", sigma_d=1.0 + 0.001 * b, pose=[-1.0 - 0.0003 * b, 1.2, 0.1])
            for b in range(n)]


_FIELDS = ("poses", "inputs", "sigma", "phi", "e_sigma", "e_phi", "internals_raw",
           "controller_states", "status", "n_valid", "min_distance", "filter_active")


@pytest.mark.parametrize("sampled", [False, True], ids=["lockstep", "per-member"])
def test_sliced_batches_are_bit_identical_to_one_call(sampled, monkeypatch):
    from formation_lib import _interrupt as I

    members = _batch(sampled)
    monkeypatch.setattr(I, "SLICE_MEMBERS", 10 ** 9)  # one slice: one kernel call
    whole = fl.simulate_batch(members)
    assert len(I.member_slices(len(members))) == 1
    monkeypatch.setattr(I, "SLICE_MEMBERS", S._BK.CHUNK)  # slices of one chunk each
    assert len(I.member_slices(len(members))) == 4
    sliced = fl.simulate_batch(members)
    for name in _FIELDS:
        a, b = getattr(whole, name), getattr(sliced, name)
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), name
    assert whole.messages == sliced.messages


def test_a_run_in_the_worker_thread_equals_one_in_the_callers_thread():
    """The main thread runs the kernel in a worker; another thread runs it itself."""
    sc = fl.load_scenario("circle-bs")
    main = fl.simulate(sc)
    other = []
    t = threading.Thread(target=lambda: other.append(fl.simulate(sc)))
    t.start()
    t.join()
    for name in ("poses", "inputs", "sigma", "phi", "internals_raw", "controller_states"):
        assert np.array_equal(getattr(main, name), getattr(other[0], name)), name


def test_an_error_in_the_kernel_thread_reaches_the_caller(monkeypatch):
    def broken(*args, **kwargs):
        raise ZeroDivisionError("in the worker")

    monkeypatch.setattr(S.K, "run_serial", broken)
    monkeypatch.setattr(S.K, "run_serial_plain", broken)
    with pytest.raises(ZeroDivisionError, match="in the worker"):
        fl.simulate("line-pid")


def test_an_ignored_hang_up_stays_ignored(tmp_path):
    """Under ``nohup`` SIGHUP is ignored: the run goes on and completes."""
    (tmp_path / "short.toml").write_text(LONG.replace("duration = 50000.0", "duration = 20.0")
                                         .replace("record_every = 50000", "record_every = 1000"))
    child = textwrap.dedent("""
        import os, signal, sys
        import formation_lib.simulator as S
        from formation_lib import __main__ as M
        signal.signal(signal.SIGHUP, signal.SIG_IGN)
        inner = S._run_kernel
        def hooked(*args, **kwargs):
            os.kill(os.getpid(), signal.SIGHUP)  # while the command line's handlers are set
            return inner(*args, **kwargs)
        S._run_kernel = hooked
        M._exit(M.main(sys.argv[1:]))
    """)
    res = subprocess.run([sys.executable, "-c", child, "simulate", "short.toml", "--csv",
                          "out.csv"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "out.csv").read_text().startswith("t,robot")
