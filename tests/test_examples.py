"""Every example a reader is shown runs: the docstring examples of every module, and every
code block of the README (Python blocks executed, ``python -m formation_lib`` lines run)."""

from __future__ import annotations

import doctest
import importlib
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "formation_lib"
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__main__":
            continue
        if parts[-1] == "__init__":
            parts.pop()
        yield ".".join(parts)


@pytest.mark.parametrize("name", list(_modules()))
def test_docstring_examples_run(name):
    import matplotlib

    matplotlib.use("Agg")
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in finder.find(module, name):
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} docstring example(s) of {name} failed"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_the_readme_has_examples():
    assert _blocks("python") and _blocks("bash")


@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_readme_python_blocks_run(index, tmp_path):
    code = "import matplotlib\nmatplotlib.use('Agg')\n" + _blocks("python")[index]
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})


def _commands():
    out = []
    for block in _blocks("bash"):
        for line in block.splitlines():
            line = line.split("#", 1)[0].strip()
            if " -m formation_lib" in line:
                out.append(line)
    return out


@pytest.mark.parametrize("line", [
    pytest.param(c, marks=pytest.mark.slow) if " reproduce" in c else c for c in _commands()])
def test_readme_command_lines_run(line, tmp_path):
    args = shlex.split(line)
    assert args[0].endswith("python"), line
    done = subprocess.run([sys.executable, *args[1:]], cwd=tmp_path, capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, f"{line}\n{done.stderr}"
    assert done.stdout or any(tmp_path.iterdir())
