"""Compile flags of the numba functions: no single-run function takes the batch kernel's.

numba compiles a function that is first called from another compiled function with
the caller's flags wherever the callee does not set its own (``fastmath`` among them).
The batch kernel is compiled with fused multiply-adds; a law first compiled inside it
kept them, in that process and in the numba cache, and a later single run (in any
process using that cache) differed from a fresh one in the last bits. These tests
hold the fix: every function states its flag, and the order of first compiles changes
no number.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from numba import float64, njit
from numba.core.registry import CPUDispatcher

import formation_lib
from formation_lib import _laws

ROOT = Path(__file__).resolve().parents[1]


def _dispatchers():
    """Every numba function the package defines: (module name, name, dispatcher)."""
    out = []
    for info in pkgutil.walk_packages(formation_lib.__path__, "formation_lib."):
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == info.name:
                out.append((info.name, name, obj))
    return out


def test_the_package_has_the_compiled_functions_this_file_checks():
    found = {(m, n) for m, n, _ in _dispatchers()}
    assert ("formation_lib._laws", "separation_bearing") in found
    assert ("formation_lib._kernel", "_rhs") in found
    assert ("formation_lib._batch_kernel", "run_lockstep") in found
    assert len(found) > 50


@pytest.mark.parametrize("module,name,dispatcher",
                         [pytest.param(*d, id=f"{d[0]}.{d[1]}") for d in _dispatchers()])
def test_every_compiled_function_states_its_fastmath_flag(module, name, dispatcher):
    if dispatcher.targetoptions.get("inline") == "always":
        pytest.skip("inlined into its caller's code before compilation: the caller's flags")
    assert "fastmath" in dispatcher.targetoptions, f"{module}.{name} inherits fastmath"
    if module != "formation_lib._batch_kernel":
        assert dispatcher.targetoptions["fastmath"] is False


def _fma_count_when_first_compiled_under_fastmath(options) -> int:
    """Fused-multiply-add flags in ``separation_bearing`` compiled (uncached, with
    ``options``) as the callee of a ``fastmath={'contract'}`` function."""
    callee = njit(**{k: v for k, v in options.items() if k not in ("cache", "nopython")})(
        _laws.separation_bearing.py_func)

    @njit(fastmath={"contract"})
    def caller(a, b):
        return callee(a, b, a, b, a, b, a)

    caller(1.0, 2.0)
    return callee.overloads[(float64,) * 7].library.get_llvm_str().count(" contract ")


def test_a_law_compiled_first_inside_a_fused_multiply_add_caller_keeps_its_own_flags():
    assert _fma_count_when_first_compiled_under_fastmath(
        _laws.separation_bearing.targetoptions) == 0
    # without the stated flag, the same law inherits the caller's: what the fix prevents
    inherited = dict(_laws.separation_bearing.targetoptions)
    del inherited["fastmath"]
    assert _fma_count_when_first_compiled_under_fastmath(inherited) > 0


_ORDER_SCRIPT = textwrap.dedent("""
    import hashlib, sys
    import numpy as np
    from numba import njit
    from formation_lib import _laws as L

    if sys.argv[1] == "fastmath-caller-first":
        @njit(fastmath={"contract"})
        def caller(a):
            s = L.separation_bearing(a, a, a, a, a, a, a)
            t = L.leader_frame_errors(a, a, a, a)
            return s, t
        caller(0.5)
    A = np.random.default_rng(7).uniform(0.1, 3.0, (500, 7))
    vals = [L.separation_bearing(*a) + L.leader_frame_errors(*a[:4]) for a in A]
    print(hashlib.sha256(np.array(vals).tobytes()).hexdigest())
""")


def test_the_order_of_first_compiles_changes_no_number(tmp_path):
    digests = []
    for order in ("plain", "fastmath-caller-first"):
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / order))
        run = subprocess.run([sys.executable, "-c", _ORDER_SCRIPT, order], cwd=ROOT, env=env,
                             capture_output=True, text=True, check=True)
        digests.append(run.stdout.strip())
    assert digests[0] == digests[1]
