"""Running the book's JavaScript under Node.js from a test, one way for every test file.

A test that needs Node calls :func:`run_cases` (a runner script reading a JSON file of cases
and writing a JSON file of results) or :func:`run_module` (a short ES-module script whose
standard output is the result). Both go through :func:`tiers.require`: locally a machine
without Node skips, under CI the test fails (``.ci/run`` installs Debian's ``nodejs``).
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

from tiers import require

ROOT = Path(__file__).resolve().parent.parent
#: The Node.js executable (Debian names it ``nodejs`` on older releases), or None.
NODE = shutil.which("node") or shutil.which("nodejs")
REASON = "node is not installed (Debian's nodejs; .ci/run installs it)"


def run_cases(runner: Path, cases: Any, tmp_path: Path, *, timeout: float = 600) -> Any:
    """Run ``node RUNNER cases.json out.json`` in the project root; return the parsed output.

    Parameters
    ----------
    runner : Path
        The ``.mjs`` script; it reads its first argument and writes its second.
    cases : Any
        JSON-serialisable input, written to ``tmp_path / "cases.json"``.
    tmp_path : Path
        A per-test directory (pytest's ``tmp_path``).
    timeout : float, optional
        Seconds before the run is abandoned (a failure, not a hang).
    """
    require(NODE, REASON)
    src, dst = tmp_path / "cases.json", tmp_path / "out.json"
    src.write_text(json.dumps(cases))
    proc = subprocess.run([NODE, str(runner), str(src), str(dst)], capture_output=True,
                          text=True, cwd=ROOT, timeout=timeout)
    assert proc.returncode == 0, f"{runner.name} exited {proc.returncode}: {proc.stderr}"
    return json.loads(dst.read_text())


def run_cases_by_id(runner: Path, cases: list[dict], tmp_path: Path, *,
                    timeout: float = 600) -> dict[str, dict]:
    """:func:`run_cases` for a runner that answers a list of records with an ``"id"`` each.

    Parameters
    ----------
    runner, cases, tmp_path, timeout
        As :func:`run_cases`.
    """
    return {r["id"]: r for r in run_cases(runner, cases, tmp_path, timeout=timeout)}


def run_module(script: str, *, timeout: float = 60) -> str:
    """Run an ES-module ``script`` with ``node --input-type=module -e``; return its stdout.

    Parameters
    ----------
    script : str
        The module's source; relative imports are from the project root.
    timeout : float, optional
        Seconds before the run is abandoned.
    """
    require(NODE, REASON)
    proc = subprocess.run([NODE, "--input-type=module", "-e", script], capture_output=True,
                          text=True, cwd=ROOT, timeout=timeout)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout
