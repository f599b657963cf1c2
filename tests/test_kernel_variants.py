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
    _run(tmp_path, "featured")  # run_serial, in another process
    alone = _run(tmp_path, "featured")
    after_plain = _run(tmp_path, "plain", "featured")
    assert alone["filtered"] > 0
    assert after_plain["filtered"] == alone["filtered"]
    np.testing.assert_array_equal(after_plain["poses"], alone["poses"])
