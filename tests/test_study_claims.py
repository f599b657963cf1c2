"""Verdict words of chapter 5 (issue 19 items 11, 12, 16): each word at its boundary."""

import numpy as np
import pytest

from formation_lib.errors import ParameterError
from formation_lib.studies import claims


def test_settling_word_flips_at_none_and_all():
    assert claims.settling_verdict([np.inf, np.nan, np.inf]).word == "never"
    one = claims.settling_verdict([np.inf, 0.4, np.inf, np.inf])
    assert one.word == "in 25 % of its runs" and one.settled == 1 and one.n == 4
    assert claims.settling_verdict([0.1, 0.4]).word == "always"
    almost = claims.settling_verdict([0.1] * 99 + [np.inf])
    assert almost.word != "always" and almost.settled == 99
    # 41 % is not "never": the sentence the page once had
    assert claims.settling_verdict([0.3] * 41 + [np.inf] * 59).word == "in 41 % of its runs"
    with pytest.raises(ParameterError, match="t_conv"):
        claims.settling_verdict([])


def test_paired_comparison_is_not_a_difference_of_medians():
    # medians equal (2 each), yet a is lower on every seed by the paired differences
    a = np.array([1.0, 2.0, 2.9, 3.9, 4.9] * 4)
    b = np.array([1.1, 2.0, 3.0, 4.0, 5.0] * 4)
    b[1::5] = 2.1
    cmp = claims.paired_comparison(a, b)
    assert np.median(a) < np.median(b) + 1e-12
    assert cmp.word == "lower" and cmp.a_lower == 20 and cmp.b_lower == 0
    assert cmp.relation == "lower than"
    assert cmp.median_difference == pytest.approx(-0.1)
    # the difference of medians points the other way from four of five paired differences
    x = np.array([0.0, 0.0, 10.0, 10.0, 10.0])
    y = np.array([1.0, 1.0, 11.0, 11.0, 9.0])
    assert np.median(x) - np.median(y) == pytest.approx(1.0)      # x "higher" by medians
    assert claims.paired_comparison(x, y).median_difference == pytest.approx(-1.0)
    # the boundary: no signal -> not distinguishable; reversed -> higher
    rng = np.random.default_rng(0)
    n = rng.standard_normal(40)
    assert claims.paired_comparison(n, n[::-1]).relation == "not distinguishable from"
    assert claims.paired_comparison(b, a).word == "higher"
    assert claims.paired_comparison(a, a).word == "not distinguishable"
    with pytest.raises(ParameterError, match="paired"):
        claims.paired_comparison([1.0, 2.0], [1.0])


def test_best_on_indices_names_each_controllers_wins():
    vals = {"ISM": {"ITAE_sigma": 0.2, "ITAE_phi": 0.000997},
            "BS": {"ITAE_sigma": 0.1, "ITAE_phi": 0.00123}}
    best = claims.best_on_indices(vals, ("ITAE_sigma", "ITAE_phi"))
    assert best == {"ISM": ("ITAE_phi",), "BS": ("ITAE_sigma",)}
    vals["BS"]["ITAE_phi"] = 0.000997                     # a tie names both
    assert claims.best_on_indices(vals, ("ITAE_phi",)) == {"ISM": ("ITAE_phi",),
                                                           "BS": ("ITAE_phi",)}
    vals["BS"]["ITAE_phi"] = 0.000996                     # just below: BS alone
    assert claims.best_on_indices(vals, ("ITAE_phi",))["ISM"] == ()


def test_claimed_best_on_one_run_flips_at_the_tie():
    assert claims.claimed_best({"ISM": 1.0, "PID": 2.0, "BS": 3.0}, "ISM").word == "holds"
    tie = claims.claimed_best({"ISM": 1.0, "PID": 1.0, "BS": 3.0}, "ISM")
    assert tie.word == "fails" and tie.best == ("ISM", "PID")
    assert claims.claimed_best({"ISM": 1.0, "PID": 0.999, "BS": 3.0}, "ISM").best == ("PID",)
    with pytest.raises(ParameterError, match="claimed"):
        claims.claimed_best({"ISM": 1.0, "PID": 2.0}, "BS")


def test_claimed_best_over_seeds_is_paired_not_by_medians():
    rng = np.random.default_rng(3)
    base = rng.uniform(1.0, 10.0, 60)
    # a is below b on every seed (by 0.05 or 0.1): best by the paired test
    a, b = base - 0.05, base.copy()
    b[:30] = base[:30] + 0.05
    out = claims.claimed_best({"a": a, "b": b, "c": base + 1.0}, "a")
    assert out.word == "holds" and out.best == ("a",)
    assert out.against["b"].a_lower == 60
    # noise only: nobody is best, the claim fails
    noise = {n: base + 0.01 * rng.standard_normal(60) for n in ("a", "b")}
    assert claims.claimed_best(noise, "a").word == "fails"
    with pytest.raises(ParameterError, match="same number"):
        claims.claimed_best({"a": a, "b": b[:10]}, "a")
