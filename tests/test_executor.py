"""Batches on any ``concurrent.futures.Executor`` (issue 13): same numbers as in process.

A process pool (spawn start method) and a thread pool run the batch as chunks;
the joined result must be bit-for-bit the in-process one, whatever the chunk
size, including a member that stops. The sweeps pass the executor through.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

import formation_lib as fl
from formation_lib.errors import ParameterError, ScenarioError

FIELDS = ("poses", "inputs", "sigma", "phi", "e_sigma", "e_phi", "internals_raw",
          "controller_states", "status", "n_valid", "min_distance", "filter_active")


def gain_sets(n: int) -> list[fl.Scenario]:
    base = dataclasses.replace(fl.load_scenario("line-bs"), duration=1.0)
    rng = np.random.default_rng(11)
    out = []
    for _ in range(n):
        f = base.followers[0]
        ctrl = f.controller.replace(k1=float(rng.uniform(0.5, 3.0)))
        out.append(base.with_follower(f.name, controller=ctrl))
    return out


def assert_same(a: fl.BatchResult, b: fl.BatchResult) -> None:
    np.testing.assert_array_equal(a.t, b.t)
    assert a.robots == b.robots and a.messages == b.messages
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            np.testing.assert_array_equal(x, y, err_msg=name)


@pytest.mark.slow
def test_process_pool_gives_the_in_process_numbers():
    scs = gain_sets(70)
    here = fl.simulate_batch(scs, record_every=20)
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
        there = fl.simulate_batch(scs, record_every=20, executor=pool, chunk_size=10)
    assert_same(here, there)


@pytest.mark.parametrize("chunk_size", [None, 1, 64, 100])
def test_thread_pool_and_any_chunk_size_give_the_same_numbers(chunk_size):
    scs = gain_sets(70)
    bad = scs[3].followers[0]
    scs[3] = scs[3].with_follower(bad.name, controller=bad.controller.replace(k1=1e6))
    here = fl.simulate_batch(scs, record_every=20)
    with ThreadPoolExecutor(max_workers=2) as pool:
        there = fl.simulate_batch(scs, record_every=20, executor=pool, chunk_size=chunk_size)
    assert_same(here, there)


def test_bad_chunk_size_and_mixed_topologies_are_refused_before_any_task():
    class Refuse:
        def submit(self, *args, **kwargs):
            raise AssertionError("a task was submitted")

    scs = gain_sets(3)
    for bad in (0, -5, 2.5, True):
        with pytest.raises(ParameterError, match="chunk_size"):
            fl.simulate_batch(scs, executor=Refuse(), chunk_size=bad)
    with pytest.raises(ParameterError, match="chunk_size"):
        fl.simulate_batch(scs, chunk_size=4)
    other = fl.load_scenario("analysis-fixed")
    with pytest.raises(ScenarioError, match="same"):
        fl.simulate_batch([*scs, dataclasses.replace(other, duration=1.0)], executor=Refuse())


def test_monte_carlo_and_tuning_take_an_executor_and_keep_their_numbers():
    from formation_lib.studies import montecarlo as mc
    from formation_lib.studies import tuning as tu

    base = fl.load_scenario("analysis-fixed").replace(duration=2.0, dt=0.002)
    u = mc.Uncertainty(position_spread=0.05, heading_spread=0.05)
    here = mc.run_monte_carlo(base, u, 5, seed=4)
    with ThreadPoolExecutor(max_workers=2) as pool:
        there = mc.run_monte_carlo(base, u, 5, seed=4, executor=pool)
        problem = tu.TuningProblem(base, "BS", effort_weight=0.1, executor=pool)
        gains = [{"k1": 1.0, "k2": 2.0, "k3": 1.5}, {"k1": 2.0, "k2": 1.0, "k3": 3.0}]
        scored = problem.evaluate_gains(gains)
    for name in here.followers:
        for key, values in here.metrics[name].items():
            np.testing.assert_array_equal(values, there.metrics[name][key], err_msg=key)
    local = tu.TuningProblem(base, "BS", effort_weight=0.1).evaluate_gains(gains)
    np.testing.assert_array_equal(scored.cost, local.cost)
