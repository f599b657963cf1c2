"""Old import paths, kept for one release after the package was split into layers.

``formation_lib.tables``, ``formation_lib.panel`` and the other modules that moved
into :mod:`formation_lib.thesis`, :mod:`formation_lib.interactive` and
:mod:`formation_lib.studies` still import; each name is looked up in the module(s)
that now hold it, with a :class:`DeprecationWarning` that names the new place (as
QuantEcon's ``lss.py`` shim does). Only the names are forwarded: a shim module is a
view, so patching an attribute on it does not patch the real module.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types
import warnings

#: old module (under formation_lib) -> the modules that now hold its names, in lookup order
MOVED: dict[str, tuple[str, ...]] = {
    "tables": ("thesis.tables", "thesis.forensics", "thesis.variants", "thesis.claims"),
    "reproduce": ("thesis.reproduce",),
    "panel": ("interactive.params", "interactive.panel", "interactive.display",
              "thesis.claims"),
    "figures_geometry": ("interactive.widgets",),
    "animation": ("interactive.animation",),
    "formations": ("studies.formations",),
    "montecarlo": ("studies.montecarlo",),
    "tuning": ("studies.tuning",),
    "sliding": ("studies.sliding_demos",),
}

_PACKAGE = __name__.rpartition(".")[0]


class _MovedModule(types.ModuleType):
    def __init__(self, old: str, targets: tuple[str, ...]) -> None:
        super().__init__(f"{_PACKAGE}.{old}")
        self._targets = tuple(f"{_PACKAGE}.{t}" for t in targets)
        self.__doc__ = f"Moved: see {', '.join(self._targets)}."

    def __getattr__(self, name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        for target in self._targets:
            module = importlib.import_module(target)
            if hasattr(module, name):
                warnings.warn(f"{self.__name__}.{name} moved to {target}.{name}; the old "
                              "path works for one release", DeprecationWarning, stacklevel=2)
                return getattr(module, name)
        raise AttributeError(f"module {self.__name__!r} has no attribute {name!r}")

    def __dir__(self):
        names: set[str] = set()
        for target in self._targets:
            names |= set(getattr(importlib.import_module(target), "__all__", ()))
        return sorted(names)


class _MovedLoader(importlib.abc.Loader):
    def __init__(self, old: str) -> None:
        self._old = old

    def create_module(self, spec):
        return _MovedModule(self._old, MOVED[self._old])

    def exec_module(self, module) -> None:
        pass


class _MovedFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        package, _, old = fullname.rpartition(".")
        if package != _PACKAGE or old not in MOVED:
            return None
        return importlib.machinery.ModuleSpec(fullname, _MovedLoader(old))


def install() -> None:
    """Register the finder for the moved modules (idempotent).

    It goes first: it answers only for the old names, and a stale copy of an old module
    on another path entry (an editable install of an older checkout) must not win.
    """
    if not any(isinstance(f, _MovedFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _MovedFinder())


def moved_attribute(name: str):
    """``formation_lib.<old>`` as an attribute: the shim module, imported on first use."""
    if name in MOVED:
        return importlib.import_module(f"{_PACKAGE}.{name}")
    raise AttributeError(f"module {_PACKAGE!r} has no attribute {name!r}")
