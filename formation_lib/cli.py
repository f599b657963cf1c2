"""Command line: ``python -m formation_lib {scenarios,simulate,metrics,export,warm,...}``.

Every command that takes a scenario accepts a built-in name, a TOML file or a
JSON file (``export`` writes one: the scenario as the book's live panels keep it).
A scenario file is UTF-8; a leading byte-order mark is accepted (and ignored),
here and in the book's in-browser engine alike. A key given twice in one table
is refused with the key named.

Exit status: 0 on success (also when the reader of the output goes away, as
``| head`` does: the command ends quietly); 2 for an error in the user's input,
printed as one line on stderr; 3 when a run diverges (when, which robot, why);
on a signal, one line on stderr, no partial or temporary file left, and the
conventional status 128 + the signal's number: 130 for Ctrl-C (SIGINT), 143 for
SIGTERM, 129 for SIGHUP. Ctrl-C is honoured at once, even while a compiled
kernel runs (it runs in a worker thread; the main thread keeps listening).

Output rules (``--csv``, ``--out``):

* ``-`` means standard output (the default); a file called ``-`` is ``./-``.
* A regular file, or a name that does not exist yet, is written atomically: to a
  temporary file in the same folder, moved over the destination only when
  complete. A failed or interrupted write leaves the old file and no temporary.
  Every name the file system accepts (up to 255 bytes) can be written.
* A stream or device is written into, never renamed over: ``/dev/stdout``,
  ``/dev/stderr`` and ``/dev/fd/N`` are the process's own descriptors (``>>``
  keeps what the file held), ``/dev/null``, a FIFO or a Unix socket are opened
  and written. A folder or a block device is refused.
* Everything that can be checked before a run is checked before it: the output's
  folder exists and is writable, the name is free (not a folder), not too long,
  and not the scenario file itself; the options (``--tol`` finite and > 0).

The core defines the simulation commands; a layer above it adds its own as a
:class:`Command` (``reproduce`` comes from :mod:`formation_lib.thesis.reproduce`),
and ``python -m formation_lib`` (:mod:`formation_lib.__main__`) assembles them, so
the core never imports the layers.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ._io import atomic_write, check_output_path, same_file, stream_fd
from ._version import __version__
from .errors import ScenarioError, SimulationDiverged
from .metrics import DEFAULT_TOLERANCE, follower_metrics
from .scenario import _builtin_dir, builtin_scenarios, load_scenario
from .simulator import simulate


def _clean(obj):
    """JSON-safe copy: non-finite floats become null (never NaN in the output)."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _cmd_scenarios(args) -> int:
    for name, desc in builtin_scenarios().items():
        print(f"{name:22s} {desc}")
    return 0


def _scenario_files(name: str) -> list[Path]:
    """The files a scenario argument may read: a path, a built-in's file."""
    out = [Path(name)]
    for suffix in (".toml", ".json"):
        builtin = _builtin_dir() / f"{name}{suffix}"
        try:
            if builtin.is_file():
                out.append(Path(os.fspath(builtin)))
        except TypeError:  # a built-in inside a zip: not a file one could overwrite
            pass
    return out


def check_output(scenario: str, out: str | None, option: str) -> None:
    """Refuse an empty output name, or one that is the scenario file itself."""
    if out in (None, "-"):
        return
    if not out:
        raise ScenarioError(f"{option} needs a file name (or - for standard output)")
    if stream_fd(out) is None and any(same_file(source, out)
                                      for source in _scenario_files(scenario)):
        raise ScenarioError(f"{option} {out} is the scenario file itself; choose another "
                            f"output file")
    check_output_path(out, option)


def _cmd_simulate(args) -> int:
    check_output(args.scenario, args.csv, "--csv")
    result = simulate(load_scenario(args.scenario))
    if args.csv in (None, "-"):
        result.write_csv(sys.stdout)
    else:
        result.to_csv(args.csv)
        print(f"wrote {len(result.t) * len(result.robots)} rows to {args.csv}", file=sys.stderr)
    return 0


def _cmd_metrics(args) -> int:
    result = simulate(load_scenario(args.scenario))
    full = follower_metrics(result, tol=args.tol, mode=args.mode)
    keys = ("ISE", "ITSE", "IAE", "ITAE", "convergence_time", "final_error")
    out = {"scenario": result.scenario.name, "tolerance": args.tol, "mode": args.mode,
           "followers": {}}
    for name, m in full.items():
        entry = {which: {k: m[which][k] for k in keys} for which in ("separation", "bearing")}
        entry["effort"] = m["effort"]
        entry["chattering"] = m["chattering"]
        out["followers"][name] = entry
    if args.json:
        print(json.dumps(_clean(out), indent=2))
    else:
        print(f"{'follower':10s} {'error':10s} " + " ".join(f"{k:>12s}" for k in keys))
        for name, m in out["followers"].items():
            for which in ("separation", "bearing"):
                vals = []
                for k in keys:
                    v = m[which][k]
                    vals.append(f"{'never':>12s}" if v is None else f"{v:12.5g}")
                print(f"{name:10s} {which:10s} " + " ".join(vals))
    return 0


def _cmd_export(args) -> int:
    check_output(args.scenario, args.out, "--out")
    text = load_scenario(args.scenario).to_json() + "\n"
    if args.out in (None, "-"):
        sys.stdout.write(text)
    else:
        atomic_write(args.out, lambda fh: fh.write(text))
        print(f"wrote {args.out}", file=sys.stderr)
    return 0


def _cmd_warm(args) -> int:
    from .warmup import warm_up

    seconds = warm_up(jobs=args.jobs)
    for entry, sec in seconds.items():
        print(f"{entry:15s} ready in {sec:6.2f} s")
    print("the compiled kernels are cached; later runs start at once")
    return 0


@dataclass(frozen=True)
class Command:
    """A sub-command contributed by a layer above the core.

    Attributes
    ----------
    name : str
        The sub-command (``python -m formation_lib NAME``).
    help : str
        One line for ``--help``.
    add_arguments : callable
        ``add_arguments(parser)`` declares its options on an ``argparse`` sub-parser.
    run : callable
        ``run(args) -> int``: the exit status; it raises ``ValueError`` or ``OSError``
        for bad input (exit 2) and :class:`~formation_lib.SimulationDiverged` (exit 3).
    """

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


def build_parser(commands: Sequence[Command] = ()) -> argparse.ArgumentParser:
    """The argument parser of the core commands plus ``commands``."""
    p = argparse.ArgumentParser(prog="python -m formation_lib",
                                description="Leader-follower formation control: simulate the "
                                            "thesis' scenarios, compute metrics, reproduce "
                                            "chapter 4.")
    p.add_argument("--version", action="version", version=f"formation_lib {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("scenarios", help="list the built-in scenarios")
    s.set_defaults(func=_cmd_scenarios)
    s = sub.add_parser("simulate", help="simulate a scenario, write long-format CSV")
    s.add_argument("scenario", help="built-in name or path to a TOML or JSON file")
    s.add_argument("--csv", metavar="OUT.csv", help="output file (default: stdout)")
    s.set_defaults(func=_cmd_simulate)
    s = sub.add_parser("metrics", help="ISE, ITSE, IAE, ITAE and convergence times")
    s.add_argument("scenario", help="built-in name or path to a TOML or JSON file")
    s.add_argument("--json", action="store_true", help="print JSON")
    s.add_argument("--tol", type=float, default=DEFAULT_TOLERANCE,
                   help="convergence band (relative, default 0.0066 = 0.66 %%)")
    s.add_argument("--mode", choices=("desired", "initial", "absolute"), default="desired",
                   help="band relative to the desired value, the initial error, or absolute")
    s.set_defaults(func=_cmd_metrics)
    s = sub.add_parser("export", help="print a scenario as JSON (the keys of the TOML schema)")
    s.add_argument("scenario", help="built-in name or path to a TOML or JSON file")
    s.add_argument("--out", metavar="FILE.json", help="output file (default: stdout)")
    s.set_defaults(func=_cmd_export)
    s = sub.add_parser("warm", help="compile the simulation kernels now (cached on disk), "
                                    "so the first notebook cell does not wait")
    s.add_argument("--jobs", type=int, choices=(1, 2), default=1,
                   help="processes compiling at once: 2 compiles the batch kernel in a "
                        "second process (default: 1)")
    s.set_defaults(func=_cmd_warm)
    for command in commands:
        s = sub.add_parser(command.name, help=command.help)
        command.add_arguments(s)
        s.set_defaults(func=command.run)
    return p


def main(argv: Sequence[str] | None = None, commands: Sequence[Command] = ()) -> int:
    """Run the command line on ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    parser = build_parser(commands)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse already printed its one-line usage error
        return int(exc.code or 0)
    tol = getattr(args, "tol", None)
    if tol is not None and not (math.isfinite(tol) and tol > 0):
        _error(f"--tol must be a finite number > 0, got {tol!r}")
        return 2
    if sys.stdout is None:  # started with standard output closed (>&-)
        _error("standard output is closed; reopen it (or use --csv FILE with simulate)")
        return 2
    try:
        with _signals_raise():
            status = args.func(args)
            sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's last flush
        return status
    except SimulationDiverged as exc:
        _error(str(exc))
        return 3
    except BrokenPipeError:  # before OSError, of which it is a subclass
        _quiet_stdout()
        return 0
    except Interrupted as exc:
        _error(f"interrupted by {exc.name}; no partial or temporary file was left")
        return 128 + exc.signum
    except KeyboardInterrupt:
        _error("interrupted; no partial or temporary file was left")
        return 128 + signal.SIGINT
    except (ValueError, OSError, RecursionError, OverflowError, MemoryError) as exc:
        _error(_one_line(exc))
        return 2


class Interrupted(KeyboardInterrupt):
    """A signal that ends the run (SIGINT, SIGTERM, SIGHUP), raised in the main thread.

    A ``KeyboardInterrupt``, so that every clean-up that handles Ctrl-C (the
    temporary files of :mod:`formation_lib._io`, ``reproduce``'s staging folder)
    handles the others alike.
    """

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = int(signum)
        self.name = signal.Signals(signum).name


#: The signals that end a run, each with its exit status 128 + number.
_ENDING = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))


@contextlib.contextmanager
def _signals_raise():
    """Within: SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted` (then restored)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        for sig in previous:  # a second signal must not cut the clean-up short
            signal.signal(sig, signal.SIG_IGN)
        raise Interrupted(signum)

    previous = {}
    for sig in _ENDING:
        if signal.getsignal(sig) is signal.SIG_IGN:
            continue  # nohup, or a background job: an ignored signal stays ignored
        previous[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, RecursionError):
        return "the input is nested too deeply"
    if isinstance(exc, MemoryError):
        return "out of memory; shorten the run or raise record_every"
    return " ".join(str(exc).split()) or type(exc).__name__


def _error(message: str) -> None:
    if sys.stderr is not None:
        try:
            print(f"error: {message}", file=sys.stderr)
        except (OSError, ValueError):
            pass


def _quiet_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so the final flush stays quiet."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass
