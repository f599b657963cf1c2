"""chatter_sensitivity: which burst counts of ch4-6-3's chattering table a nanometre moves.

The expectations come from the runs' structure, not from a stored count: a continuous law
with a boundary layer gives a smooth omega that a nanometre cannot push across a counting
threshold; followers of one leader are independent, so a follower whose law did not change
keeps its bits; a discontinuous law chatters where a smooth one does not (the chattering
claim's own tests).
"""

from __future__ import annotations

import math

import pytest

import formation_lib as fl
from formation_lib import thesis as T
from formation_lib.errors import ParameterError


@pytest.fixture(scope="module")
def scenario():
    return fl.load_scenario("analysis-fixed")


@pytest.fixture(scope="module")
def smooth(builtin):
    return builtin("analysis-fixed")


@pytest.fixture(scope="module")
def sign_law(scenario):
    ism = scenario.follower("ISM").controller
    return T.run_scenario(scenario.with_follower(
        "ISM", controller=fl.IntegralSlidingMode(ism.lam, ism.k, 0.0)))


def test_a_smooth_run_keeps_every_count(smooth):
    check = T.chatter_sensitivity({"smooth": smooth})
    entries = check.evidence["entries"]
    assert len(entries) == len(T.CONTROLLERS) * len(T.claims.CHATTER_WINDOWS)
    assert check.holds, check.evidence["moved"]
    assert check.evidence["moved"] == [] and check.evidence["flipped"] == []
    assert all(e["burst"] == e["shifted_burst"] for e in entries)


def test_another_run_in_place_of_the_shifted_one_is_reported(smooth, sign_law):
    check = T.chatter_sensitivity({"x": smooth}, shifted={"x": sign_law})
    assert not check.holds
    moved = {(e["controller"], e["window"]) for e in check.evidence["moved"]}
    flipped = {(e["controller"], e["window"]) for e in check.evidence["flipped"]}
    assert ("ISM", None) in moved and ("ISM", None) in flipped
    # the PID and the backstepping follower ran the same laws from the same starts
    assert not any(c != "ISM" for c, _ in moved | flipped)


def test_the_shifted_start_moves_only_the_followers_along_x(scenario):
    moved = T.shifted_start(scenario, 1e-9)
    assert moved.leader.pose == scenario.leader.pose
    for a, b in zip(scenario.followers, moved.followers, strict=True):
        assert b.pose[0] == a.pose[0] + 1e-9 and b.pose[0] != a.pose[0]
        assert b.pose[1:] == a.pose[1:]
        assert b.controller == a.controller and b.sigma_d == a.sigma_d


@pytest.mark.parametrize("shift", [0.0, -1e-9, math.nan, math.inf, "1e-9", None])
def test_a_bad_shift_is_named(smooth, shift):
    with pytest.raises(ParameterError, match="shift"):
        T.chatter_sensitivity({"smooth": smooth}, shift=shift)


@pytest.mark.parametrize("shift", [math.nan, -math.inf, "1e-9", True])
def test_shifted_start_names_a_bad_shift(scenario, shift):
    with pytest.raises(ParameterError, match="shift"):
        T.shifted_start(scenario, shift)


def test_a_table_refuses_a_sensitivity_of_other_windows_or_runs(smooth):
    check = T.chatter_sensitivity({"a": smooth}, shifted={"a": smooth},
                                  windows=[(0.0, 0.1)])
    # the table's own windows: two of its three columns per controller were never compared
    with pytest.raises(ParameterError, match="compared the windows"):
        T.chattering_markdown({"a": smooth}, sensitivity=check)
    with pytest.raises(ParameterError, match="compared the labels"):
        T.chattering_markdown({"b": smooth}, windows=[(0.0, 0.1)], sensitivity=check)
    # the same runs and windows: accepted
    T.chattering_markdown({"a": smooth}, windows=[(0.0, 0.1)], sensitivity=check)


def test_shifted_runs_need_the_same_labels(smooth):
    with pytest.raises(ParameterError, match="labels"):
        T.chatter_sensitivity({"a": smooth}, shifted={"b": smooth})


def _cells(markdown: str) -> dict[str, str]:
    head, _, row = markdown.splitlines()[:3]
    names = [h.strip() for h in head.strip("|").split("|")]
    return dict(zip(names, (c.strip() for c in row.strip("|").split("|")), strict=True))


def test_the_table_shows_only_what_both_runs_agree_on(scenario, smooth, sign_law):
    plain = _cells(T.chattering_markdown({"x": smooth}))
    # a smooth ISM in place of the shifted run of the sign law: the verdict itself moves
    varies = _cells(T.chattering_markdown(
        {"x": sign_law},
        sensitivity=T.chatter_sensitivity({"x": sign_law}, shifted={"x": smooth})))
    assert varies["ISM run"] == "varies†"
    # two chattering ISMs with different counts: the verdict they share, not a count
    sampled = T.run_scenario(scenario.replace(sampling={"rate": 100.0}))
    both = T.chatter_sensitivity({"x": sign_law}, shifted={"x": sampled})
    counts = {(e["controller"], e["window"]): e for e in both.evidence["entries"]}
    assert counts["ISM", None]["chatters"] and counts["ISM", None]["shifted_chatters"]
    assert counts["ISM", None]["burst"] != counts["ISM", None]["shifted_burst"]
    cells = _cells(T.chattering_markdown({"x": sign_law}, sensitivity=both))
    assert cells["ISM run"] == f"**≥ {fl.metrics.CHATTER_MIN_REVERSALS}**†"
    # an entry that did not move keeps its count, as without a sensitivity
    same = T.chatter_sensitivity({"x": smooth}, shifted={"x": smooth})
    assert same.holds and _cells(T.chattering_markdown({"x": smooth}, sensitivity=same)) == plain
