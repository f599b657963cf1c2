"""Command line: ``python -m formation_lib {scenarios,simulate,metrics,export,...}``.

Every command that takes a scenario accepts a built-in name, a TOML file or a
JSON file (``export`` writes one: the scenario as the book's live panels keep it).

Errors in the user's input print one line to stderr and exit with status 2; a
simulation that diverges prints when, which robot and why and exits with status 3.

The core defines the simulation commands; a layer above it adds its own as a
:class:`Command` (``reproduce`` comes from :mod:`formation_lib.thesis.reproduce`),
and ``python -m formation_lib`` (:mod:`formation_lib.__main__`) assembles them, so
the core never imports the layers.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .errors import SimulationDiverged
from .metrics import DEFAULT_TOLERANCE, follower_metrics
from .scenario import builtin_scenarios, load_scenario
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


def _cmd_simulate(args) -> int:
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
    text = load_scenario(args.scenario).to_json() + "\n"
    if args.out in (None, "-"):
        sys.stdout.write(text)
    else:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text)
        print(f"wrote {args.out}", file=sys.stderr)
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
    if getattr(args, "tol", 1.0) is not None and not (getattr(args, "tol", 1.0) > 0):
        print("error: --tol must be > 0", file=sys.stderr)
        return 2
    try:
        return args.func(args)
    except SimulationDiverged as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3
    except BrokenPipeError:  # before OSError, of which it is a subclass
        return 0
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
