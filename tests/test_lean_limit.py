"""The speed limit's loop (``benchmarks/lean_rk4.py``) and ``simulate`` compute the same run.

The lean loop calls the same law functions in the same order as the kernel, with
nothing else around them; its timing is the limit the kernel's speed is measured
against. The comparison is fair only if both compute the same numbers: the poses of
section 4.5.1 must be the same bits (one process, one machine), so that a speed-up of
the kernel that changed a number shows here.
"""

from __future__ import annotations

import importlib.util
import types
from pathlib import Path

import numpy as np
from numba import njit

import formation_lib as fl
from formation_lib import _kernel as K
from formation_lib.simulator import Formation

LEAN = Path(__file__).resolve().parents[1] / "benchmarks" / "lean_rk4.py"


def _lean_run():
    """The script's ``lean_run``, compiled here without numba's disk cache: a cache entry
    written from a module loaded by path (not importable by name) would break the script's
    own later loads of it."""
    spec = importlib.util.spec_from_file_location("lean_rk4", LEAN)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    glob = dict(vars(module))
    for name in ("_rates", "lean_run"):
        py = getattr(module, name).py_func
        glob[name] = njit(error_model="numpy")(types.FunctionType(py.__code__, glob, name))
    return glob["lean_run"]


def test_the_lean_loop_and_simulate_give_the_same_poses():
    lean_run = _lean_run()
    sc = fl.load_scenario("analysis-fixed").replace(duration=2.0)
    form = Formation.from_scenario(sc)
    X0 = K.initial_state(form.poses, form.parent, form.kind, form.params, form.sigma_d,
                         form.phi_d, form.c, form.ext).reshape(len(form.names), -1)
    poses = lean_run(X0, form.kind, form.params, form.sigma_d, form.phi_d, form.c, sc.dt,
                     sc.n_steps)
    ref = fl.simulate(sc).poses
    assert poses.shape == ref.shape
    assert np.array_equal(poses, ref), float(np.max(np.abs(poses - ref)))
