"""The package's layers: each imports only the layers below it, and no file grows too large.

Layers, bottom to top: the simulation core (the modules directly in ``formation_lib``),
``symbolic``, ``thesis``, ``interactive``, ``studies``; ``formation_lib.__main__`` sits
above them all (it assembles the command line). Every ``import`` statement is checked,
including the ones inside functions, which a run-time check would only see if called.
"""

from __future__ import annotations

import ast
import warnings
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "formation_lib"
LAYERS = ("core", "symbolic", "thesis", "interactive", "studies")
MAX_LINES = 900


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _rank(module: str) -> int:
    parts = module.split(".")
    if parts[0] != "formation_lib":
        return -1
    if len(parts) > 1 and parts[1] == "__main__":
        return len(LAYERS)
    if len(parts) > 1 and parts[1] in LAYERS[1:]:
        return LAYERS.index(parts[1])
    return 0


def _imports(path: Path):
    """(line, absolute module) for every import in a file of the package."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    here = _module_name(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if node.module is None or target in ("formation_lib",) + tuple(
                    f"formation_lib.{layer}" for layer in LAYERS[1:]):
                # "from . import x": each name is a module
                for alias in node.names:
                    yield node.lineno, f"{target}.{alias.name}"
            else:
                yield node.lineno, target


def _layer(rank: int) -> str:
    return LAYERS[rank] if rank < len(LAYERS) else "__main__"


FILES = sorted(PACKAGE.rglob("*.py"))


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_only_go_down(path):
    source = _rank(_module_name(path))
    upward = [f"line {line}: {target} ({_layer(_rank(target))})"
              for line, target in _imports(path) if _rank(target) > source]
    assert not upward, (f"{path.relative_to(PACKAGE)} ({_layer(source)}) "
                        f"imports a layer above it: {upward}")


def test_the_checker_sees_an_upward_import(tmp_path):
    # a core module importing the thesis layer must be caught, relative or absolute
    bad = PACKAGE / "_upward_probe.py"
    assert not bad.exists()
    try:
        bad.write_text("from .thesis import tables\nimport formation_lib.studies.tuning\n")
        targets = [t for _, t in _imports(bad)]
        assert "formation_lib.thesis.tables" in targets
        assert "formation_lib.studies.tuning" in targets
        assert all(_rank(t) > 0 for t in targets)
    finally:
        bad.unlink()


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_file_over_the_line_limit(path):
    n = len(path.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_LINES, f"{path.relative_to(PACKAGE)} has {n} lines (limit {MAX_LINES})"


def test_core_imports_without_the_layers():
    # the core must not pull a layer in at import time (a lazy import would hide from AST
    # checks only if written as a string; this catches it at run time too)
    import subprocess
    import sys

    code = ("import sys, formation_lib as fl; fl.simulate; "
            "bad = [m for m in sys.modules if m.split('.')[1:2] and m.split('.')[1] in "
            "('thesis', 'interactive', 'studies', 'symbolic') and m.startswith('formation_lib.')]; "
            "assert not bad, bad; "
            "assert 'ipywidgets' not in sys.modules and 'sympy' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=PACKAGE.parent)


@pytest.mark.parametrize("old, name, new", [
    ("tables", "claim_bs_fastest", "formation_lib.thesis.claims"),
    ("tables", "recompute_tables", "formation_lib.thesis.tables"),
    ("panel", "control_panel", "formation_lib.interactive.panel"),
    ("panel", "build_scenario", "formation_lib.interactive.params"),
    ("montecarlo", "single_follower", "formation_lib.studies.montecarlo"),
    ("figures_geometry", "UnicycleDriveWidget", "formation_lib.interactive.widgets"),
])
def test_old_import_paths_still_work_with_a_warning(old, name, new):
    import importlib

    shim = importlib.import_module(f"formation_lib.{old}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        obj = getattr(shim, name)
    assert obj is getattr(importlib.import_module(new), name)
    assert any(issubclass(w.category, DeprecationWarning) and new in str(w.message)
               for w in caught)
