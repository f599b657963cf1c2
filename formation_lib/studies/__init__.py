"""The studies layer: chapter 5's sweeps and demonstrations beyond the thesis.

* :mod:`~formation_lib.studies.formations` -- slot geometry of large formations,
  chains and stars, string stability;
* :mod:`~formation_lib.studies.montecarlo` -- seeded Monte Carlo comparisons;
* :mod:`~formation_lib.studies.tuning` -- gain sweeps and Pareto fronts;
* :mod:`~formation_lib.studies.sliding_demos` -- the chapter-3 sliding-mode demonstrations
  (chattering, the boundary layer; ``studies.sliding`` is its older name).

Import the module you need (``from formation_lib.studies import montecarlo as mc``).
"""

from . import formations, montecarlo, sliding_demos, tuning

# older name (the controller is not here: see formation_lib.controllers)
sliding = sliding_demos

__all__ = ["formations", "montecarlo", "sliding_demos", "tuning"]
