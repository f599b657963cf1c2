"""The verdicts of the chapter-4 pages (formation_lib.thesis.ch4_claims), each at its boundary."""

from __future__ import annotations

import math

import numpy as np
import pytest

import formation_lib as fl
from formation_lib.errors import ParameterError
from formation_lib.thesis import ch4_claims as C
from formation_lib.thesis import circle_follower_inputs, claim_pid_separation_not_converging
from formation_lib.thesis.claims import ClaimCheck
from formation_lib.thesis.tables import IndexRow


def _row(ratios):
    thesis = (1.0, 1.0, 1.0, 1.0)
    return IndexRow("PID", tuple(ratios), thesis)


def test_index_agreement_flips_at_the_factor():
    out = C.index_agreement(_row([2.0, 0.5, 2.0001, 1 / 2.0001]))
    assert out == {"agree": ["ISE", "ITSE"], "disagree": ["IAE", "ITAE"]}
    assert C.index_agreement(_row([3.0, 1, 1, 1]), factor=3.0)["disagree"] == []
    with pytest.raises(ParameterError, match="factor"):
        C.index_agreement(_row([1, 1, 1, 1]), factor=1.0)


def test_closest_row_is_the_smallest_worst_factor():
    out = C.closest_row({"a": [1.1, 0.5], "b": [1.9, 0.6], "c": [10.0, 1.0]})
    # a's worst factor is 2.0, b's 1/0.6 = 1.67: b is closest although a has the best entry
    assert out["closest"] == "b" and out["runner_up"] == "a"
    assert out["worst"]["a"] == pytest.approx(2.0)
    with pytest.raises(ParameterError):
        C.closest_row({})


def test_claim_last_needs_strictly_the_largest_time():
    assert C.claim_last({"ISM": 0.5, "BS": 0.9, "PID": 1.4}, "PID").holds
    assert not C.claim_last({"ISM": 0.5, "BS": 1.4, "PID": 1.4}, "PID").holds
    assert C.claim_last({"ISM": 0.5, "BS": 1.4, "PID": None}, "PID").holds
    assert not C.claim_last({"ISM": None, "BS": 1.4, "PID": 2.0}, "PID").holds
    with pytest.raises(ParameterError):
        C.claim_last({"ISM": 1.0}, "PID")


def test_claim_first_needs_strictly_the_smallest_time():
    assert C.claim_first({"ISM": 2.8, "BS": 0.8, "PID": 5.8}, "BS").holds
    assert not C.claim_first({"ISM": 0.8, "BS": 0.8, "PID": 5.8}, "BS").holds
    assert not C.claim_first({"ISM": None, "BS": None, "PID": None}, "BS").holds
    assert C.claim_first({"ISM": None, "BS": 3.0}, "BS").evidence["order"] == ["BS", "ISM"]


def test_matching_bearings_give_the_leaders_speed():
    # second method: the steady-input formula of the forensics module
    for phi in C.matching_bearings(1.5, 2.0, 1.0, 0.1):
        v, w = circle_follower_inputs(1.5, phi, 2.0, 1.0, 0.1)
        assert v == pytest.approx(2.0, rel=1e-12) and w == pytest.approx(1.0)
    a, b = C.matching_bearings(1.5, 2.0, 1.0, 0.1)
    assert a + b == pytest.approx(math.pi)
    # a separation wider than the circle's diameter (plus c) reaches no matching point
    with pytest.raises(ParameterError, match="sin"):
        C.matching_bearings(4.5, 2.0, 1.0, 0.1)
    with pytest.raises(ParameterError, match="sigma_d"):
        C.matching_bearings(0.05, 2.0, 1.0, 0.1)


def test_ism_needed_gain_on_the_circle_is_the_analytic_k_star():
    r = fl.simulate(fl.load_scenario("circle-ism").replace(duration=2.0))
    out = C.ism_needed_gain(r)
    f1 = r.scenario.followers[0]
    leader = r.scenario.leader.motion
    k_star = abs(leader.v * math.sin(f1.phi_d) / f1.sigma_d - leader.omega)
    assert out["F1"]["k_star_max"] == pytest.approx(k_star, rel=1e-12)
    assert out["F1"]["share_above_k"] == 0.0              # k = 7 > k* = 4.46
    low = fl.simulate(fl.load_scenario("circle-ism").replace(duration=0.5))
    assert C.ism_needed_gain(low)["F1"]["k_star_max"] == pytest.approx(k_star, rel=1e-12)
    with pytest.raises(ParameterError, match="since"):
        C.ism_needed_gain(r, since=5.0)


def test_horizon_dependence_and_accrued_share_of_a_finished_error():
    run = fl.simulate("analysis-variable")
    dep = C.horizon_dependence(run, "4.4", [2.0], rtol=1e-3)
    # values at the whole run equal the table's, and growth is their ratio
    assert dep["growth"]["PID"]["ITAE"] == pytest.approx(
        dep["values"]["PID"]["ITAE"][-1] / dep["values"]["PID"]["ITAE"][0])
    # the word flips with the tolerance: an index counts as changed only beyond rtol
    g = max(abs(x - 1.0) for x in dep["growth"]["BS"].values())
    assert C.horizon_dependence(run, "4.4", [2.0], rtol=g + 1e-12)["changes"]["BS"] == []
    share = C.accrued_share(run, "4.4", 2.0)
    for c, per in share.items():
        for n, s in per.items():
            assert s == pytest.approx(1.0 / dep["growth"][c][n], rel=1e-12)
            assert 0.0 < s <= 1.0 + 1e-12
    with pytest.raises(ParameterError):
        C.accrued_share(run, "4.4", 0.0)


def test_pid_outcome_markdown_says_what_was_measured():
    settled = ClaimCheck("x", False, {"convergence_time": 4.071, "diverged": False,
                                      "final_error": 0.001, "max_abs_error": 0.39})
    assert C.pid_outcome_markdown(settled) == "settles at 4.07 s"
    loose = ClaimCheck("x", True, {"convergence_time": None, "diverged": True,
                                   "final_error": -257.9, "max_abs_error": 257.9})
    assert C.pid_outcome_markdown(loose) == ("does not settle (|e| up to 258 m, 258 m at the "
                                             "end, the run stopped)")
    with pytest.raises(ParameterError):
        C.pid_outcome_markdown(ClaimCheck("x", True, {}))


def test_pid_outcome_on_a_real_run_matches_the_claim():
    run = fl.simulate("analysis-fixed")
    check = claim_pid_separation_not_converging(run)
    text = C.pid_outcome_markdown(check)
    assert text.startswith("settles at") == (not check.holds)
    e = run["PID"].errors()["separation"]
    assert np.isfinite(e).all()


class _V:
    def __init__(self, holds):
        self.holds = holds


@pytest.mark.parametrize("holds, text", [
    ([True], "The claim holds."), ([False], "The claim does not hold."),
    ([True, True], "Both claims hold."), ([True, False], "One of the two claims holds."),
    ([False, None], "Neither claim holds."), ([False, False, False], "None of the three holds."),
    ([True, True, True], "All three claims hold."),
    ([True, True, False], "Two of the three claims hold."),
    ([True] * 7 + [False], "7 of 8 claims hold."),
])
def test_verdict_count_flips_with_each_verdict(holds, text):
    assert C.verdict_count_markdown([_V(h) for h in holds]) == text


def test_the_figure_4_29_reading_times_are_the_thesis_sentence():
    # the numbers of the thesis' 4.5.1 sentence, in its order ISM, BS, PID
    from test_thesis_claims import _thesis_text
    text = _thesis_text()
    t = C.VELOCITY_MATCH_4_29
    sentence = ("the follower with: ISM, BS, PID will match the leader's linear velocity "
                "respectively at ${:g}s, {:g}s, {:g}s$ and its (the leader's) angular velocity "
                "at ${:g}s, {:g}s, {:g}s$").format(
                    *(t["v"][n] for n in ("ISM", "BS", "PID")),
                    *(t["omega"][n] for n in ("ISM", "BS", "PID")))
    assert sentence in text
