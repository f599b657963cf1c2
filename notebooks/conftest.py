"""pytest configuration for running the notebooks under nbval (strict mode).

nbval compares every stored output except images (PNG bytes differ with
matplotlib's internals) and widget views. Figures glued with myst-nb carry the
same PNG bytes under the mime type ``application/papermill.record/image/png``,
which nbval does not know; we skip it for the same reason it skips
``image/png``. Text outputs, including glued numbers, are still compared, by
the numeric rule of ``tools/nbval_tolerance.py`` (the README's "Comparing
notebook outputs"): the text around the numbers exactly, integers exactly,
other numbers to 1e-9 relative with a 1e-12 floor, and no signed zeros.
"""

import importlib.util
from pathlib import Path

import nbval.plugin

_GLUED_IMAGES = ("application/papermill.record/image/png",
                 "application/papermill.record/image/jpeg")
_original_init = nbval.plugin.IPyNbFile.__init__


def _init_skipping_glued_images(self, *args, **kwargs):
    _original_init(self, *args, **kwargs)
    self.skip_compare = tuple(self.skip_compare) + _GLUED_IMAGES


nbval.plugin.IPyNbFile.__init__ = _init_skipping_glued_images


def _load_tolerance():
    path = Path(__file__).resolve().parent.parent / "tools" / "nbval_tolerance.py"
    spec = importlib.util.spec_from_file_location("nbval_tolerance", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_load_tolerance().install()
