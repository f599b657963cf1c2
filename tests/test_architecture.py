"""The package's layers: each imports only the layers below it, and no file grows too large.

Layers, bottom to top: the simulation core (the modules directly in ``formation_lib``),
``symbolic``, ``thesis``, ``interactive``, ``studies``; ``formation_lib.__main__`` sits
above them all (it assembles the command line). Every ``import`` statement is checked,
including the ones inside functions, which a run-time check would only see if called.
Within a layer no two modules import each other, directly or around a longer loop,
counting the imports inside functions and under ``TYPE_CHECKING`` too.
"""

from __future__ import annotations

import ast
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


def _module_of(target: str, modules: set[str]) -> str | None:
    """The package module an import target names (``formation_lib.controllers.PID`` is
    ``formation_lib.controllers``), or None outside the package."""
    while target and target not in modules:
        target = target.rpartition(".")[0]
    return target or None


def _import_graph(files) -> dict[str, set[str]]:
    modules = {_module_name(f) for f in files}
    graph: dict[str, set[str]] = {}
    for f in files:
        here = _module_name(f)
        graph[here] = {m for _, t in _imports(f) if (m := _module_of(t, modules)) not in
                       (None, here)}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def test_no_import_cycles():
    graph = _import_graph(sorted(PACKAGE.rglob("*.py")))
    cycles = _cycles(graph)
    assert not cycles, "modules that import each other (move what both need below them): " + \
        "; ".join(" <-> ".join(c) for c in cycles)


def test_the_cycle_checker_sees_a_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"e"}}
    assert _cycles(graph) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []
    # an import inside a function and one under TYPE_CHECKING both count
    probe = PACKAGE / "_cycle_probe.py"
    assert not probe.exists()
    try:
        probe.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                         "    from .simulator import SimulationResult\n"
                         "def f():\n    from . import signals\n")
        graph = _import_graph([probe, PACKAGE / "simulator.py"])
        assert graph["formation_lib._cycle_probe"] == {"formation_lib.simulator"}
        graph = _import_graph([probe, PACKAGE / "signals.py"])
        assert graph["formation_lib._cycle_probe"] == {"formation_lib.signals"}
    finally:
        probe.unlink()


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
            "assert 'ipywidgets' not in sys.modules and 'sympy' not in sys.modules; "
            # scipy.optimize alone costs about half a second of every import
            "assert 'scipy.optimize' not in sys.modules, 'scipy.optimize'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=PACKAGE.parent)


@pytest.mark.parametrize("old", ["tables", "reproduce", "panel", "figures_geometry",
                                 "animation", "formations", "montecarlo", "tuning", "sliding",
                                 "_compat", "studies.sliding"])
def test_moved_modules_have_one_path(old):
    # each module is reached by one name: the shims of the old paths are gone
    import importlib

    with pytest.raises(ImportError):
        importlib.import_module(f"formation_lib.{old}")
    package, _, name = f"formation_lib.{old}".rpartition(".")
    assert not hasattr(importlib.import_module(package), name)


def _is_private(module: str) -> bool:
    return any(part.startswith("_") for part in module.split(".")[1:])


PUBLIC_MODULES = sorted(m for m in map(_module_name, FILES) if not _is_private(m))
#: entry points and a namespace without names of its own
WITHOUT_ALL = {"formation_lib.cli", "formation_lib.symbolic"}


@pytest.mark.parametrize("module", PUBLIC_MODULES)
def test_public_api_is_library_code(module):
    # __all__ is what a user of the package calls: no chapter's figure code in it
    import importlib
    import inspect

    mod = importlib.import_module(module)
    if module in WITHOUT_ALL:
        return
    assert hasattr(mod, "__all__"), f"{module} has no __all__"
    for name in mod.__all__:
        assert hasattr(mod, name), f"{module}.__all__ names {name!r}, which it does not define"
        obj = getattr(mod, name)
        home = obj.__name__ if inspect.ismodule(obj) else getattr(obj, "__module__", None)
        if isinstance(home, str) and home.startswith("formation_lib"):
            assert not _is_private(home), (f"{module}.__all__ exports {name!r} from the "
                                           f"private {home}")


def test_chapter_code_is_imported_only_by_chapters():
    # a *_internal module holds one chapter's figures: notebooks and tests import it, the
    # library never does (except another chapter module)
    bad = [f"{_module_name(f)} line {line}: {target}" for f in FILES
           if not f.stem.endswith("_internal")
           for line, target in _imports(f)
           if any(part.endswith("_internal") for part in target.split("."))]
    assert not bad, f"library modules import chapter code: {bad}"
