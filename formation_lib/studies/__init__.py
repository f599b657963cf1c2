"""The studies layer: chapter 5's sweeps and demonstrations beyond the thesis.

* :mod:`~formation_lib.studies.formations` -- slot geometry of large formations,
  chains and stars, string stability;
* :mod:`~formation_lib.studies.montecarlo` -- seeded Monte Carlo comparisons;
* :mod:`~formation_lib.studies.tuning` -- gain sweeps and Pareto fronts;
* :mod:`~formation_lib.studies.sliding` -- the chapter-3 sliding-mode demonstrations.

Import the module you need (``from formation_lib.studies import montecarlo as mc``).
"""

from . import formations, montecarlo, sliding, tuning

__all__ = ["formations", "montecarlo", "sliding", "tuning"]
