"""The discussion pages' verdicts (formation_lib.thesis.discussion and claims), at their boundaries.

Each verdict word the pages show ("within", "holds", "real", the counts) comes from one of
these functions; each test puts a case on either side of the word's boundary, built by
hand (a convergence table typed here, a PID whose discriminant changes sign), so nothing
is asserted because a run happened to give it.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from tiers import require

import formation_lib as fl
from formation_lib import thesis as T
from formation_lib.errors import ParameterError

matplotlib.use("Agg")


def _times(**ctrl):
    """A ConvergenceTable whose ours/thesis times are typed: ``BS=(d, h, d_th, h_th)``."""
    rows = tuple(T.ConvergenceRow(n, *ctrl.get(n, (None, None, 1.0, 1.0)))
                 for n in T.CONTROLLERS)
    return T.ConvergenceTable("4.1", "test", "analysis-variable", 0.0066, "desired", 10.0,
                              "front", rows)


# ------------------------------------------------------------ thesis 4.5.2, as stated

def test_the_stated_times_are_the_quotes_numbers():
    quote = T.THESIS_QUOTES["times_variable"].sentence
    assert "BS converges in less than 1s" in quote and "ISM converges within 2s" in quote
    assert T.STATED_TIMES_4_5_2 == {"BS": 1.0, "ISM": 2.0}


def test_converges_within_holds_below_each_bound_and_fails_at_it():
    inside = _times(BS=(0.5, 0.99, None, None), ISM=(1.99, 0.1, None, None))
    check = T.claim_converges_within(inside)
    assert check.holds
    assert check.evidence["response_time"]["BS"] == 0.99
    assert check.evidence["margin"]["ISM"] == pytest.approx(0.01)
    # "less than 1 s": a response time of exactly 1 s breaks it
    at = _times(BS=(1.0, 0.2, None, None), ISM=(0.1, 0.1, None, None))
    assert not T.claim_converges_within(at).holds
    # the later of the two times decides: a fast separation does not save a slow bearing
    slow_bearing = _times(BS=(0.1, 0.2, None, None), ISM=(0.1, 2.5, None, None))
    assert not T.claim_converges_within(slow_bearing).holds


def test_converges_within_counts_never_and_diverged_as_too_slow():
    never = _times(BS=(0.5, None, None, None), ISM=(0.1, 0.1, None, None))
    assert not T.claim_converges_within(never).holds
    rows = (T.ConvergenceRow("ISM", 0.1, 0.1, None, None),
            T.ConvergenceRow("PID", 1.0, 1.0, None, None),
            T.ConvergenceRow("BS", 0.1, 0.1, None, None, diverged=True))
    table = T.ConvergenceTable("4.1", "test", "analysis-variable", 0.0066, "desired", 10.0,
                               "front", rows)
    assert not T.claim_converges_within(table).holds


@pytest.mark.parametrize("limits", [{}, {"XYZ": 1.0}, {"BS": 0.0}, {"BS": -1.0},
                                    {"BS": math.inf}])
def test_converges_within_refuses_bad_limits(limits):
    with pytest.raises(ParameterError, match="limits"):
        T.claim_converges_within(_times(), limits)


# ------------------------------------------------------------ thesis Table 4.1 entries

def test_entries_within_a_factor_at_the_boundary():
    table = _times(ISM=(2.0, 0.5, 1.0, 1.0),       # ratios exactly 2 and 1/2: within
                   PID=(3.0, 2.01, None, 1.0),     # unprinted separation; 2.01: outside
                   BS=(None, 0.9, 1.0, 1.0))       # never reached: outside
    out = T.convergence_entries_within(table, factor=2.0)
    assert out["within"] == ["ISM d_e", "ISM h_e", "BS h_e"]
    assert out["outside"] == ["PID h_e", "BS d_e"]
    assert out["unprinted"] == ["PID d_e"]
    assert out["printed"] == 5 and out["ratios"]["BS d_e"] is None


@pytest.mark.parametrize("factor", [1.0, 0.5, math.nan, math.inf])
def test_entries_within_refuses_a_factor_not_above_one(factor):
    with pytest.raises(ParameterError, match="factor"):
        T.convergence_entries_within(_times(), factor)


# ------------------------------------------------------------ linear modes

def test_linear_modes_match_the_closed_forms():
    sc = fl.load_scenario("analysis-fixed")
    pid, ism = sc.follower("PID").controller, sc.follower("ISM").controller
    modes = T.linear_modes(sc)
    a, b, c = 1.0 + pid.kd, pid.kp, pid.ki
    for r in modes["pid_roots"]:
        assert abs(a * r * r + b * r + c) < 1e-9
    # complex pair: frequency sqrt(4ac - b^2) / (2a), in Hz
    assert modes["pid_hz"] == pytest.approx(math.sqrt(4 * a * c - b * b) / (2 * a) / (2 * math.pi))
    assert modes["ism_poles"] == [-ism.lam, -ism.k / ism.epsilon]
    assert modes["chatter_hz"] == pytest.approx(1.0 / (2.0 * fl.metrics.CHATTER_MAX_GAP))


def test_an_overdamped_pid_has_no_oscillating_mode():
    sc = fl.load_scenario("analysis-fixed")
    pid = sc.follower("PID").controller
    # kp^2 >= 4 (1 + kd) ki: real roots, no frequency
    kp = 2.0 * math.sqrt((1.0 + pid.kd) * pid.ki) * 1.01
    sc2 = sc.with_follower("PID", controller=fl.PID(kp, pid.ki, pid.kd, pid.tau))
    assert T.linear_modes(sc2)["pid_hz"] == 0.0
    assert T.linear_modes(sc)["pid_hz"] > 0.0


def test_linear_modes_need_a_pid_and_an_ism():
    data = fl.load_scenario("analysis-fixed").to_dict()
    data["followers"] = [f for f in data["followers"] if f["name"] != "PID"]
    with pytest.raises(ParameterError, match="PID"):
        T.linear_modes(fl.scenario_from_dict(data))


# ------------------------------------------------------------ figures

def _index_table(number, rows):
    return T.IndexTable(number, "test", "analysis-fixed", "separation", 10.0, "front",
                        tuple(T.IndexRow(c, ours, (1.0, 1.0, 1.0, 1.0)) for c, ours in rows))


def test_the_ratio_figure_draws_every_ratio_on_a_log_axis():
    tabs = {"4.2": _index_table("4.2", [("ISM", (1.0, 2.0, 0.5, 1e-4)), ("PID", None),
                                        ("BS", (3.0, 3.0, 3.0, 3.0))])}
    fig = T.figure_ratio_rows(tabs)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    assert [t.get_text() for t in ax.get_xticklabels()] == ["4.2 ISM", "4.2 PID", "4.2 BS"]
    points = [ln.get_ydata()[0] for ln in ax.get_lines() if ln.get_marker() not in ("None", "")]
    assert sorted(points) == sorted([1.0, 2.0, 0.5, 1e-4, 3.0, 3.0, 3.0, 3.0])
    assert ax.get_ylim()[0] < 1e-4          # the farthest ratio is on the axis
    matplotlib.pyplot.close(fig)
    with pytest.raises(ParameterError, match="numbers"):
        T.figure_ratio_rows(tabs, ["4.9"])


def test_the_scan_figure_has_one_curve_per_follower_with_its_best_at_the_minimum():
    recs = [{"controller": c, "value": v, "log_error": abs(v - best), "table": "4.2"}
            for c, best in (("ISM", 1.0), ("PID", 2.0), ("BS", 4.0))
            for v in np.linspace(0.0, 6.0, 13)]
    fig = T.figure_bearing_scan(recs, {"stated": 2.0})
    ax = fig.axes[0]
    curves = {ln.get_label(): ln for ln in ax.get_lines() if ln.get_label() in T.CONTROLLERS}
    assert set(curves) == set(T.CONTROLLERS)
    bs = curves["BS"]
    assert bs.get_xdata()[np.argmin(bs.get_ydata())] == pytest.approx(math.degrees(4.0))
    matplotlib.pyplot.close(fig)
    with pytest.raises(ParameterError):
        T.figure_bearing_scan([])


def test_the_claim_chart_writes_each_verdict_in_words():
    matrix = {cond: {"a": T.ClaimCheck("a", cond == "x", {}), "b": T.ClaimCheck("b", True, {})}
              for cond in ("x", "y")}
    fig = T.figure_claim_matrix(matrix, {"a": "claim a", "b": "claim b"})
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert texts == ["holds", "fails", "holds", "holds"]      # row a: x, y; row b: x, y
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["claim a", "claim b"]
    matplotlib.pyplot.close(fig)
    with pytest.raises(ParameterError):
        T.figure_claim_matrix({})


def test_claim_labels_name_the_stated_times():
    label = T.CLAIM_LABELS["times_variable"]
    limits = [float(x) for x in re.findall(r"within (\d+(?:\.\d+)?) s", label)]
    assert limits == [T.STATED_TIMES_4_5_2["BS"], T.STATED_TIMES_4_5_2["ISM"]]


# ------------------------------------------------------------ sentences not judged

SEED = Path(__file__).resolve().parents[2] / "shared" / "seed"


def test_the_sentences_not_judged_are_verbatim_and_not_judged_elsewhere():
    files = sorted(SEED.glob("*.txt")) if SEED.is_dir() else []
    require(files, f"the thesis text is not at {SEED.name}/ beside the project")
    text = " ".join(" ".join(f.read_text(encoding="utf-8").split()) for f in files)
    judged = {q.sentence for q in T.THESIS_QUOTES.values()}
    for key, (quote, why) in T.NOT_JUDGED.items():
        assert " ".join(quote.sentence.split()) in text, key
        assert quote.sentence not in judged, f"{key} is judged by a claim after all"
        # the sentence sits in the section it is given: the last heading before it
        before = text[:text.index(" ".join(quote.sentence.split()))]
        headings = re.findall(r"(?<![\w.(])(\d\.\d(?:\.\d)?) (?=[A-Z])", before)
        assert headings[-1] == quote.section, (key, headings[-3:])
        assert why
