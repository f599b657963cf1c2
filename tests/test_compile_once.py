"""A fresh install compiles each kernel function once, not once more per literal argument.

numba types a call argument that is a constant (``m = 0`` before a loop, a ``0`` passed
for a flag) as ``Literal[int](0)`` first, compiles the callee for that type, and then again
for ``int64`` once the loop has widened the type: the whole right-hand side twice, about a
quarter of the first run's compile time. This test compiles the kernel into an empty cache
in a fresh process and checks that no function of the kernel or the laws was compiled for
a literal argument, and none twice for the same array layouts.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

_PROBE = textwrap.dedent("""
    import json
    from numba.core import event
    import formation_lib as fl
    from formation_lib.scenario import load_scenario

    with event.install_recorder("numba:compile") as rec:
        fl.simulate(load_scenario("analysis-fixed"))
    out = []
    for _, ev in rec.buffer:
        f = ev.data["dispatcher"].py_func
        if ev.is_start and f.__module__.startswith("formation_lib"):
            out.append([f.__module__ + "." + f.__name__, [str(a) for a in ev.data["args"]]])
    print(json.dumps(out))
""")


@pytest.mark.slow
def test_first_simulate_compiles_each_function_once(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"),
               PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-c", _PROBE], env=env, cwd=ROOT,
                          capture_output=True, text=True, check=True)
    compiles = json.loads(done.stdout.strip().splitlines()[-1])
    names = [name for name, _ in compiles]
    # section 4.5.1 has no safety filter and no sampling: the plain copy of the kernel
    assert "formation_lib._kernel._rhs_plain" in names, \
        "the probe compiled nothing: cache not empty?"
    literal = [(name, args) for name, args in compiles if any("Literal" in a for a in args)]
    assert not literal, f"compiled for a literal argument (compiled again for int64): {literal}"
    twice = sorted({name for name in names if names.count(name) > 1})
    assert not twice, f"compiled more than once in one run: {twice}"
