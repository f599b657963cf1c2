"""Sphinx extension: numbers of the live panels' models that the prose quotes.

Loaded from ``_config.yml`` (``sphinx.local_extensions``). A sentence about a live panel
("the panel runs N runs") must say what the panel does; the panel runs what its model says
(``formation_lib.studies._twins_internal``), so the number comes from that model at build
time, as a MyST substitution (``{{ live_tuning_runs }}``), and is never typed: a change of
the budget changes the sentence with it.

Substitutions defined here:

``live_tuning_runs``
    The simulations of ch5-4's live optimiser: ``(maxiter + 1) * popsize * n_gains``, as
    ``book/_static/live/tuning-compute.mjs`` sizes its differential evolution.
``live_tuning_generations``
    Its generations after the first population (``maxiter``).
"""

from __future__ import annotations

from typing import Any

from sphinx.application import Sphinx
from sphinx.config import Config


def tuning_budget() -> dict[str, int]:
    """The live tuning optimiser's budget: ``{"runs": ..., "generations": ...}``.

    Raises
    ------
    ValueError
        When the controllers of the panel would run different numbers of simulations (the
        prose gives one number for all of them).
    """
    from formation_lib.studies._twins_internal import (
        _CONTROLLERS,
        TUNING_BUDGET,
        tuning_problem,
    )

    maxiter, popsize = TUNING_BUDGET["maxiter"], TUNING_BUDGET["popsize"]
    runs = {c: (maxiter + 1) * popsize * len(tuning_problem(c).space.names)
            for c in _CONTROLLERS}
    if len(set(runs.values())) != 1:
        raise ValueError(f"live_tuning_runs: the controllers' budgets differ ({runs}); "
                         "the ch5-4 sentence must then name one per controller")
    return {"runs": next(iter(runs.values())), "generations": maxiter}


def add_substitutions(app: Sphinx, config: Config) -> None:
    """Merge the model's numbers into ``myst_substitutions`` (before MyST reads it)."""
    budget = tuning_budget()
    subs: dict[str, Any] = dict(getattr(config, "myst_substitutions", None) or {})
    subs.update(live_tuning_runs=str(budget["runs"]),
                live_tuning_generations=str(budget["generations"]))
    config.myst_substitutions = subs


def setup(app: Sphinx) -> dict:
    app.connect("config-inited", add_substitutions)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
