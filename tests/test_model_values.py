"""The live panels' numbers that the prose quotes (``book/_ext/model_values.py``).

* The tuning panel's run count is the one its page's model makes the browser optimiser run:
  ``tuning-compute.mjs`` runs ``(maxiter + 1) * popsize * len(gains)`` simulations, with
  ``budget`` and ``gains`` read from the page's ``data-model`` (``tuning_model``).
* A budget that differs between controllers is refused with an error naming the value.
* Every ``{{ name }}`` substitution in a notebook's Markdown is one the book defines (an
  unknown one would print as an empty string or a warning in the built page).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SUBSTITUTION = re.compile(r"\{\{\s*([A-Za-z_]\w*)\s*\}\}")


@pytest.fixture(scope="module")
def model_values():
    sys.path.insert(0, str(ROOT / "book" / "_ext"))
    try:
        import model_values as mv
    finally:
        sys.path.pop(0)
    return mv


def test_tuning_runs_match_the_pages_model(model_values):
    from formation_lib.studies._twins_internal import tuning_model

    model = tuning_model()
    budget = model["budget"]
    # what the page's optimiser (tuning-compute.mjs) sizes from the same model
    per_controller = {c: (budget["maxiter"] + 1) * budget["popsize"] * len(g)
                      for c, g in model["gains"].items()}
    got = model_values.tuning_budget()
    assert set(per_controller.values()) == {got["runs"]}, (per_controller, got)
    assert got["generations"] == budget["maxiter"]


def test_differing_budgets_are_refused(model_values, monkeypatch):
    from formation_lib.studies import _twins_internal as tw

    real = tw.tuning_problem

    class Wider:
        def __init__(self, problem):
            self.space = type("Space", (), {"names": problem.space.names + ("extra",)})()

    monkeypatch.setattr(tw, "tuning_problem",
                        lambda c: Wider(real(c)) if c == "PID" else real(c))
    with pytest.raises(ValueError, match="live_tuning_runs"):
        model_values.tuning_budget()


def test_every_substitution_in_the_notebooks_is_defined(model_values):
    from sphinx.config import Config

    config = Config({"myst_substitutions": {}})
    model_values.add_substitutions(None, config)
    defined = set(config.myst_substitutions)
    used = {}
    for nb in sorted((ROOT / "notebooks").glob("*.ipynb")):
        for cell in json.loads(nb.read_text(encoding="utf-8"))["cells"]:
            if cell["cell_type"] == "markdown":
                for name in SUBSTITUTION.findall("".join(cell["source"])):
                    used.setdefault(name, nb.name)
    assert "live_tuning_runs" in used, "the ch5-4 sentence no longer takes its run count"
    unknown = {n: where for n, where in used.items() if n not in defined}
    assert not unknown, f"substitutions the book does not define: {unknown}"
