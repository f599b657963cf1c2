"""The studies layer: chapter 5's sweeps and demonstrations beyond the thesis.

* :mod:`~formation_lib.studies.formations` -- slot geometry of large formations,
  chains and stars, string stability;
* :mod:`~formation_lib.studies.montecarlo` -- seeded Monte Carlo comparisons;
* :mod:`~formation_lib.studies.tuning` -- gain sweeps and Pareto fronts;
* :mod:`~formation_lib.studies.precomputed` -- the heavy sweeps, stored with their code digests.

Import the module you need (``from formation_lib.studies import montecarlo as mc``).

Chapter code is not API: the figures and panels of one chapter live in private modules
(``_sliding_internal``: the sliding-mode demonstrations that open chapter 3;
``_explore_internal``: chapter 5's scenarios and "Try it" panels), which the notebooks
import by their full name and which may change with the book.
"""

from . import formations, montecarlo, tuning

__all__ = ["formations", "montecarlo", "tuning"]
