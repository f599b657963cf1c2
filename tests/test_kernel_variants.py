"""The plain kernel (no safety filter, no sampling) and the full one, loaded side by side.

``_kernel.run_serial_plain`` is the single-run kernel compiled again without the safety
filter and sampled-data control; a run with either goes through ``run_serial``. Each is
cached on disk with its callees. Compiled in different processes and then loaded into one,
their copies of ``_rhs`` must stay apart: a run with a safety filter and sampling must give
the same numbers whether or not a plain run came first.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import formation_lib as fl
from formation_lib import _kernel as K

_SCENARIOS = textwrap.dedent("""
    import json, sys
    import formation_lib as fl
    plain = fl.load_scenario("analysis-fixed").to_dict()
    plain["duration"] = 0.5
    featured = dict(plain, safety={"d_safe": 0.3, "alpha": 2.0}, sampling={"rate": 50.0})
    for which in sys.argv[1:]:
        r = fl.simulate(plain if which == "plain" else featured)
    print(json.dumps({"poses": r.poses[-1].tolist(), "filtered": int(r.filter_active.sum())}))
""")


def _run(cache, *which):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    done = subprocess.run([sys.executable, "-c", _SCENARIOS, *which], env=env,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_copies_have_names_of_their_own():
    for copy, original in ((K._rhs_plain, K._rhs), (K._run_one_plain, K._run_one)):
        assert copy.py_func.__qualname__ != original.py_func.__qualname__


@pytest.mark.slow  # two compiles into an empty cache, in fresh processes
def test_a_plain_run_first_leaves_a_featured_run_unchanged(tmp_path):
    _run(tmp_path, "plain")  # compiles and caches run_serial_plain
    # run_serial, compiled in another process: its numbers are the featured run alone (a
    # load from the cache must give a compile's bits, so a third process adds no power)
    alone = _run(tmp_path, "featured")
    after_plain = _run(tmp_path, "plain", "featured")
    assert alone["filtered"] > 0
    assert after_plain["filtered"] == alone["filtered"]
    np.testing.assert_array_equal(after_plain["poses"], alone["poses"])



def _plain_cases():
    """Runs the plain kernel takes: every built-in without sampling or a safety filter
    (all three controllers, the leader motions), shortened, and section 4.5.1 with limits,
    a disturbance and a model ``c``, and one that diverges."""
    from formation_lib.scenario import builtin_scenarios
    from formation_lib.simulator import Formation

    cases = []
    for name in builtin_scenarios():
        sc = fl.load_scenario(name)
        safety = Formation.from_scenario(sc).ext[:, K.X_SAFE_ON] > 0.5
        if sc.sampling_rate is None and not safety.any():
            cases.append(sc.replace(duration=min(sc.duration, 2.0)))
    base = fl.load_scenario("analysis-fixed").replace(duration=2.0)
    realistic = base.replace(limits={"v_max": 1.2, "omega_max": 2.0},
                             disturbance={"v_bias": 0.05, "v_amplitude": 0.04,
                                          "omega_bias": -0.1, "omega_amplitude": 0.2,
                                          "frequency": 1.5})
    d = realistic.to_dict()
    d["followers"][0]["c_model"] = 0.12
    cases.append(fl.scenario_from_dict(d))
    d = base.to_dict()
    d["followers"][0]["controller"]["k"] = 1e9  # the ISM follower diverges
    cases.append(fl.scenario_from_dict(d))
    return cases


def test_the_plain_kernel_gives_the_full_kernels_numbers(monkeypatch):
    # The full kernel (both features compiled in) is the second method: a plain run takes
    # none of its feature branches and must give its bits, a diverging run included.
    from formation_lib import simulator

    cases = _plain_cases()
    assert len(cases) >= 8
    plain = [simulator._execute([sc], None, False) for sc in cases]
    monkeypatch.setattr(K, "run_serial_plain", K.run_serial)
    full = [simulator._execute([sc], None, False) for sc in cases]
    assert any(out[7][0, 0] != K.OK for out in plain), "no case diverged"
    for sc, a, b in zip(cases, plain, full):
        # t, poses, inputs, signals, internals, controller states, status, messages
        for name, x, y in zip(("t", "poses", "inputs", "signals", "internals", "states",
                               "status", "messages"), a[1:], b[1:]):
            if name == "messages":
                assert x == y, sc.name
            else:
                np.testing.assert_array_equal(x, y, err_msg=f"{sc.name}: {name}")
