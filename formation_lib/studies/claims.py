"""Verdict words of chapter 5 from the numbers they rest on (issue 19, items 11, 12, 16).

Each function returns the word *and* the numbers, so a page prints both from one
computation:

* :func:`settling_verdict` -- "never", "always" or "in p % of its runs" a controller's
  error enters its band for good;
* :func:`paired_comparison` -- which of two controllers is lower on a metric over runs
  paired by seed: the median of the per-seed differences, the count of seeds each wins,
  and a Wilcoxon signed-rank test;
* :func:`best_on_indices` -- on which indices each controller is best;
* :func:`claimed_best` -- whether a named controller is best on one metric, as a thesis
  sentence says: on one run by its value, over paired runs by the paired test against
  every other controller.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

__all__ = ["SettlingVerdict", "settling_verdict", "PairedComparison", "paired_comparison",
           "best_on_indices", "ClaimedBest", "claimed_best", "ERROR_INDICES",
           "CONVERGENCE_TIMES"]

#: The error indices of :func:`~formation_lib.studies.montecarlo.result_metrics`.
ERROR_INDICES = ("ISE_sigma", "IAE_sigma", "ITAE_sigma", "ISE_phi", "IAE_phi", "ITAE_phi",
                 "ITAE_position")
#: Its convergence times (``nan``: never entered the band for good, so never best).
CONVERGENCE_TIMES = ("t_conv_sigma", "t_conv_phi")


@dataclass(frozen=True)
class SettlingVerdict:
    """``word``: "never", "always" or "in p % of its runs"; ``settled`` of ``n`` runs."""

    word: str
    settled: int
    n: int
    percent: float


def settling_verdict(t_conv) -> SettlingVerdict:
    """Verdict on convergence times (s), one per run, ``inf`` or ``nan`` for a run that
    never enters its band for good."""
    t = np.asarray(t_conv, dtype=float).ravel()
    if t.size == 0:
        raise ParameterError("t_conv must hold at least one run's convergence time")
    settled = int(np.isfinite(t).sum())
    pct = 100.0 * settled / t.size
    word = ("never" if settled == 0 else "always" if settled == t.size
            else f"in {pct:.0f} % of its runs")
    return SettlingVerdict(word, settled, int(t.size), pct)


@dataclass(frozen=True)
class PairedComparison:
    """``a`` against ``b`` over paired runs (the same seed).

    Attributes
    ----------
    word : str
        "lower", "higher" or "not distinguishable" (``a`` relative to ``b``), from the
        Wilcoxon test at ``alpha``.
    median_difference : float
        Median over seeds of ``a - b`` (not the difference of the medians).
    a_lower, b_lower, n : int
        Seeds on which ``a`` is lower, on which ``b`` is, and seeds compared (both finite).
    p_value : float
        Two-sided Wilcoxon signed-rank p-value.
    """

    word: str
    median_difference: float
    a_lower: int
    b_lower: int
    n: int
    p_value: float

    @property
    def relation(self) -> str:
        """``word`` with its preposition: "lower than", "higher than", "not
        distinguishable from"."""
        return self.word + (" from" if self.word == "not distinguishable" else " than")


def paired_comparison(a, b, alpha: float = 0.05) -> PairedComparison:
    """Compare two controllers' metric over runs paired by index (seed)."""
    from scipy.stats import wilcoxon

    if not 0 < alpha < 1:
        raise ParameterError(f"alpha must be in (0, 1), got {alpha!r}")
    a = np.asarray(a, dtype=float).ravel()
    b = np.asarray(b, dtype=float).ravel()
    if a.shape != b.shape:
        raise ParameterError(f"a and b must be paired (one value per seed each), got "
                             f"{a.size} and {b.size} values")
    ok = np.isfinite(a) & np.isfinite(b)
    diff = a[ok] - b[ok]
    if diff.size < 1:
        raise ParameterError("a and b have no seed on which both are finite")
    nonzero = diff[diff != 0]
    p = float(wilcoxon(nonzero).pvalue) if nonzero.size > 0 else 1.0
    med = float(np.median(diff))
    word = "not distinguishable" if not p < alpha else ("lower" if med < 0 else "higher")
    return PairedComparison(word, med, int((diff < 0).sum()), int((diff > 0).sum()),
                            int(diff.size), p if math.isfinite(p) else 1.0)


def best_on_indices(values: Mapping[str, Mapping[str, float]],
                    keys: Sequence[str] = ERROR_INDICES) -> dict[str, tuple[str, ...]]:
    """For each controller, the indices (of ``keys``, lower is better) on which it is
    best; every controller appears, with ``()`` where it is best on none. A tie names
    every controller that reaches the minimum (to 1e-12 relative)."""
    names = tuple(values)
    if not names:
        raise ParameterError("values must hold at least one controller")
    best: dict[str, list[str]] = {n: [] for n in names}
    for k in keys:
        missing = [n for n in names if k not in values[n]]
        if missing:
            raise ParameterError(f"index {k!r} is missing for {missing}")
        row = {n: float(values[n][k]) for n in names}
        finite = [x for x in row.values() if math.isfinite(x)]
        if not finite:
            continue
        low = min(finite)
        for n in names:
            if math.isfinite(row[n]) and row[n] <= low + 1e-12 * abs(low):
                best[n].append(k)
    return {n: tuple(v) for n, v in best.items()}


@dataclass(frozen=True)
class ClaimedBest:
    """Is ``claimed`` the best (lowest) controller on a metric?

    Attributes
    ----------
    word : str
        "holds" or "fails".
    best : tuple of str
        The controllers that are best: on one run the lowest value (ties named);
        over paired runs those lower than every other by the paired test (may be empty).
    against : dict
        Over paired runs, ``claimed``'s :class:`PairedComparison` against every other
        controller; empty for one run.
    """

    word: str
    best: tuple[str, ...]
    against: dict[str, PairedComparison]


def claimed_best(values: Mapping[str, float | Sequence[float]], claimed: str,
                 alpha: float = 0.05) -> ClaimedBest:
    """Whether ``claimed`` is best on one metric (lower is better).

    With one value per controller (one run) it holds when ``claimed`` alone has the lowest
    value. With one value per seed it holds when ``claimed`` is "lower" than every other
    controller by :func:`paired_comparison` at ``alpha``: a difference of medians decides
    nothing.
    """
    names = tuple(values)
    if claimed not in names:
        raise ParameterError(f"claimed must be one of {names}, got {claimed!r}")
    if len(names) < 2:
        raise ParameterError("values must hold at least two controllers")
    arrays = {n: np.asarray(values[n], dtype=float).ravel() for n in names}
    sizes = {a.size for a in arrays.values()}
    if len(sizes) != 1:
        raise ParameterError("every controller needs the same number of values (seeds)")
    if sizes == {1}:
        row = {n: float(a[0]) for n, a in arrays.items()}
        finite = [x for x in row.values() if math.isfinite(x)]
        if not finite:
            return ClaimedBest("fails", (), {})
        low = min(finite)
        best = tuple(n for n in names if math.isfinite(row[n]) and row[n] <= low)
        return ClaimedBest("holds" if best == (claimed,) else "fails", best, {})
    def beats_all(n: str) -> dict[str, PairedComparison] | None:
        cmp = {m: paired_comparison(arrays[n], arrays[m], alpha) for m in names if m != n}
        return cmp if all(c.word == "lower" for c in cmp.values()) else None
    best = tuple(n for n in names if beats_all(n) is not None)
    against = {m: paired_comparison(arrays[claimed], arrays[m], alpha)
               for m in names if m != claimed}
    return ClaimedBest("holds" if claimed in best else "fails", best, against)
