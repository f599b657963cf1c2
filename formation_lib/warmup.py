"""Compile the simulation kernels ahead of a reader: ``python -m formation_lib warm``.

numba compiles each kernel on its first call and caches the machine code on disk
(:mod:`formation_lib._jitcache`); :func:`warm_up` makes those first calls on a short
scenario, so that a notebook's first cell, a dashboard or a test worker loads the
kernels instead of compiling them.
"""

from __future__ import annotations

import time
from dataclasses import replace

from .errors import ParameterError

__all__ = ["WARM_ENTRIES", "warm_up"]


#: The entry points :func:`warm_up` compiles, in its order.
WARM_ENTRIES = ("simulate", "simulate_batch", "simulate_featured", "metrics")


def _warm_entry(entry: str) -> float:
    """Compile (or load) one of :data:`WARM_ENTRIES`; its seconds."""
    from .scenario import load_scenario
    from .simulator import simulate, simulate_batch

    short = replace(load_scenario("analysis-fixed"), duration=0.01)
    start = time.perf_counter()
    if entry == "simulate":
        simulate(short)
    elif entry == "simulate_batch":
        simulate_batch([short, short])
    elif entry == "simulate_featured":
        # the single-run kernel with every feature (a plain run compiles less)
        simulate(dict(short.to_dict(), sampling={"rate": 100.0},
                      safety={"d_safe": 0.2, "alpha": 1}))
    elif entry == "metrics":
        from .metrics import follower_metrics
        follower_metrics(simulate(short))
    else:
        raise ParameterError(f"entry must be one of {', '.join(WARM_ENTRIES)}, got {entry!r}")
    return time.perf_counter() - start


def warm_up(jobs: int = 1) -> dict[str, float]:
    """Compile the kernels now (or load them from numba's cache), so no reader waits later.

    A fresh environment compiles the closed loop the first time it runs: tens of
    seconds, paid once, after which the compiled code is cached on disk (see
    :mod:`formation_lib._jitcache` for where). ``make book``, ``make lab`` and
    ``make app`` call this (``python -m formation_lib warm``) before they start.

    Parameters
    ----------
    jobs : int
        Processes that compile at the same time, 1 or 2. With 2 the batch kernel, the
        longest compile by far, is compiled in a second process (into the same cache)
        while this one compiles the rest: on two cores the wall time is about the batch's
        alone. Its kernels are then in the cache, not in this process.

    Returns
    -------
    dict
        Seconds spent per entry point: ``"simulate"`` (one run), ``"simulate_batch"``
        (the threaded batch kernel), ``"simulate_featured"`` (sampled, safety-filtered run),
        ``"metrics"`` (the compiled metric core). Near zero when the cache was warm.

    Raises
    ------
    ParameterError
        If ``jobs`` is not 1 or 2.
    """
    if isinstance(jobs, bool) or jobs not in (1, 2):
        raise ParameterError(f"jobs must be 1 or 2, got {jobs!r}")
    if jobs == 1:
        return {entry: _warm_entry(entry) for entry in WARM_ENTRIES}
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    # spawn: a fresh interpreter, not a fork of this one's numba and thread state
    with ProcessPoolExecutor(max_workers=1,
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        batch = pool.submit(_warm_entry, "simulate_batch")
        seconds = {entry: _warm_entry(entry) for entry in WARM_ENTRIES
                   if entry != "simulate_batch"}
        seconds["simulate_batch"] = batch.result()
    return {entry: seconds[entry] for entry in WARM_ENTRIES}
