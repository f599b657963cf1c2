"""Tables 4.1-4.5 recomputed (formation_lib.thesis): structure, ratios, renderings, checks.

No number here is copied from a run: table entries are compared with the
metrics computed directly from the run's error signals, the printed numbers
with :data:`formation_lib.thesis.TABLES`, and the checks with analytic signals.
"""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import formation_lib as fl
from formation_lib import metrics
from formation_lib import thesis as T
from formation_lib.thesis import CONVERGENCE_TABLE_4_1, TABLE_CAPTIONS, TABLES, report


@pytest.fixture(scope="module")
def runs(builtin):
    return {"analysis-fixed": builtin("analysis-fixed"),
            "analysis-variable": builtin("analysis-variable")}


@pytest.fixture(scope="module")
def tabs(runs):
    return T.recompute_tables(runs)


def test_recompute_tables_has_every_table_in_thesis_order(tabs):
    assert list(tabs) == ["4.1", "4.2", "4.3", "4.4", "4.5"]
    for number, tab in tabs.items():
        caption, scenario, error = TABLE_CAPTIONS[number]
        assert tab.caption == caption and tab.scenario == scenario
        assert [r.controller for r in tab.rows] == ["ISM", "PID", "BS"]
        if number == "4.1":
            assert isinstance(tab, T.ConvergenceTable)
        else:
            assert isinstance(tab, T.IndexTable) and tab.error == error
            assert tab.horizon == pytest.approx(10.0)


@pytest.mark.parametrize("number", T.INDEX_TABLES)
def test_index_rows_are_the_metrics_of_the_run_and_the_printed_numbers(tabs, runs, number):
    tab = tabs[number]
    res = runs[tab.scenario]
    for row in tab.rows:
        e = res[row.controller].errors()[tab.error]
        ix = metrics.performance_indices(res.t, e)
        assert row.ours == (ix.ISE, ix.ITSE, ix.IAE, ix.ITAE)
        assert row.thesis == TABLES[number][row.controller]
        assert all(v > 0 and math.isfinite(v) for v in row.ours)


@pytest.mark.parametrize("number", T.INDEX_TABLES)
def test_ratios_are_ours_over_thesis(tabs, number):
    for row in tabs[number].rows:
        for k, name in enumerate(T.INDEX_NAMES):
            assert row.ratio[k] == pytest.approx(row.ours[k] / row.thesis[k], rel=1e-15)
            assert tabs[number].value(row.controller, name, "ratio") == row.ratio[k]


def test_ratio_of_missing_or_zero_is_none():
    assert T.ratio(None, 1.0) is None
    assert T.ratio(1.0, None) is None
    assert T.ratio(1.0, 0.0) is None
    assert T.ratio(3.0, 2.0) == 1.5


def test_convergence_table_uses_the_band_of_the_desired_value(tabs, runs):
    tab = tabs["4.1"]
    res = runs["analysis-fixed"]
    for row in tab.rows:
        f = res.scenario.follower(row.controller)
        e = res[row.controller].errors()
        assert row.separation == metrics.convergence_time(res.t, e["separation"], 0.0066,
                                                          "desired", f.sigma_d)
        assert row.bearing == metrics.convergence_time(res.t, e["bearing"], 0.0066,
                                                       "desired", f.phi_d)
        assert row.thesis_separation == CONVERGENCE_TABLE_4_1["separation"][row.controller]
        assert row.thesis_bearing == CONVERGENCE_TABLE_4_1["bearing"][row.controller]
    # the thesis prints "-" for the PID separation: no ratio
    assert tab.row("PID").ratio_separation is None


def test_csv_layouts_and_round_trip(tabs):
    for number, tab in tabs.items():
        rows = list(csv.reader(io.StringIO(tab.to_csv())))
        header = ["controller", "d_e", "h_e"] if number == "4.1" else \
            ["controller", "ISE", "ITSE", "IAE", "ITAE"]
        assert rows[0] == header
        assert [r[0] for r in rows[1:]] == ["ISM", "PID", "BS"]
        for r, row in zip(rows[1:], tab.rows):
            vals = (row.separation, row.bearing) if number == "4.1" else row.ours
            assert [None if s == "" else float(s) for s in r[1:]] == list(vals)


def test_markdown_and_text_show_ours_thesis_and_ratio(tabs):
    md = T.tables_markdown(tabs)
    for number in T.TABLE_NUMBERS:
        assert f"## Table {number}:" in md
    t42 = tabs["4.2"]
    text = t42.to_markdown()
    assert "| ISM | ours |" in text and "| | thesis |" in text and "| | ratio |" in text
    assert "0.0094" in text and "0.0083" in text          # printed values appear as printed
    assert format(t42.row("BS").ratio[0], ".3g") in text
    assert "ratio" in t42.to_text() and "<table>" in t42._repr_html_()


def test_rendering_is_deterministic(runs):
    a = T.tables_markdown(T.recompute_tables(runs))
    b = T.tables_markdown(T.recompute_tables(runs))
    assert a == b


def test_horizon_truncates_the_integrals(runs):
    res = runs["analysis-fixed"]
    tab = T.index_table("4.2", res, horizon=5.0)
    m = res.t <= 5.0 + 1e-9
    ix = metrics.performance_indices(res.t[m], res["PID"].errors()["separation"][m])
    assert tab.row("PID").ours == (ix.ISE, ix.ITSE, ix.IAE, ix.ITAE)
    assert tab.horizon == 5.0
    with pytest.raises(fl.ParameterError, match="horizon"):
        T.index_table("4.2", res, horizon=0.0)


def test_bad_table_numbers_and_names_are_refused(runs):
    with pytest.raises(fl.ParameterError, match="number"):
        T.index_table("4.9", runs["analysis-fixed"])
    with pytest.raises(fl.ParameterError, match="convergence_table"):
        T.index_table("4.1", runs["analysis-fixed"])
    tab = T.index_table("4.2", runs["analysis-fixed"])
    with pytest.raises(fl.ParameterError, match="controller"):
        tab.row("LQR")
    with pytest.raises(fl.ParameterError, match="index"):
        tab.value("ISM", "MSE")


# ----------------------------------------------------------------------------- geometry


def test_initial_errors_from_the_printed_poses():
    # follower front point (-1.25 + 0.1, 1.5); leader axle at the origin
    e0 = T.initial_errors("analysis-fixed")["ISM"]
    sigma0 = math.hypot(1.15, 1.5)
    phi0 = math.atan2(-1.5, 1.15) + math.pi
    assert e0["separation"] == pytest.approx(1.5 - sigma0, rel=1e-12)
    assert e0["bearing"] == pytest.approx(2 * math.pi / 3 - phi0, rel=1e-12)
    axle = T.initial_errors("analysis-fixed", point="axle")["ISM"]
    assert axle["separation"] == pytest.approx(1.5 - math.hypot(1.25, 1.5), rel=1e-12)


def test_axle_point_signals_at_t0(runs):
    res = runs["analysis-fixed"]
    sig = T.error_signals(res, "BS", point="axle")
    e0 = T.initial_errors("analysis-fixed", point="axle")["BS"]
    assert sig["separation"][0] == pytest.approx(e0["separation"], abs=1e-12)
    assert sig["bearing"][0] == pytest.approx(e0["bearing"], abs=1e-12)
    front = T.error_signals(res, "BS", point="front")
    np.testing.assert_array_equal(front["separation"], res["BS"].errors()["separation"])
    with pytest.raises(fl.ParameterError, match="point"):
        T.error_signals(res, "BS", point="nose")


# ----------------------------------------------------------------------------- consistency


def test_consistency_flags_the_table_4_2_ism_iae_entry():
    found = T.thesis_consistency()
    hits = [f for f in found if f.table == "4.2" and f.controller == "ISM"
            and f.rule == "ISE <= e_max*IAE"]
    assert len(hits) == 1
    # IAE 0.0083 < ISE 0.0094 would need |e| >= 1.13 m; the initial error is 0.39 m
    assert hits[0].lhs == pytest.approx(0.0094)
    # the same row of Table 4.4 (IAE 0.0803) passes the same rule
    assert not [f for f in found if f.table == "4.4" and f.controller == "ISM"
                and f.rule == "ISE <= e_max*IAE"]


def test_consistency_flags_the_shared_ism_rows_of_tables_4_2_and_4_4():
    shared = [f for f in T.check_equal_rows() if f.controller == "ISM"]
    assert [(f.table, f.lhs) for f in shared] == [("4.2/4.4", 3.0)]
    assert "IAE differ" in shared[0].message


def _exp_indices(a: float, tau: float, T_: float):
    """Closed-form ISE, ITSE, IAE, ITAE of e = a exp(-t/tau) on [0, T_]."""
    def i0(r):      # int_0^T exp(-r t) dt
        return (1 - math.exp(-r * T_)) / r

    def i1(r):      # int_0^T t exp(-r t) dt
        return (1 - math.exp(-r * T_) * (1 + r * T_)) / r ** 2

    return (a * a * i0(2 / tau), a * a * i1(2 / tau), abs(a) * i0(1 / tau),
            abs(a) * i1(1 / tau))


def test_consistency_accepts_a_consistent_synthetic_table():
    values = {"ISM": _exp_indices(0.39, 0.3, 10.0), "PID": _exp_indices(-0.39, 1.2, 10.0),
              "BS": _exp_indices(0.2, 0.05, 10.0)}
    e_max = {"ISM": 0.39, "PID": 0.39, "BS": 0.2}
    assert T.check_index_bounds("synthetic", values, 10.0, e_max) == []


def test_consistency_flags_each_broken_rule():
    good = _exp_indices(0.39, 0.3, 10.0)
    ise, itse, iae, itae = good
    cases = {"ITSE <= T*ISE": (ise, 11 * ise, iae, itae),
             "ITAE <= T*IAE": (ise, itse, iae, 11 * iae),
             "IAE^2 <= T*ISE": (ise, itse, math.sqrt(20 * ise), itae),
             "ISE <= e_max*IAE": (ise, itse, ise, itae)}
    for rule, vals in cases.items():
        found = T.check_index_bounds("x", {"ISM": vals}, 10.0, e_max=0.39)
        assert rule in [f.rule for f in found], rule


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-2.0, 2.0, allow_nan=False), min_size=2, max_size=60),
       st.floats(0.5, 20.0))
def test_bounds_hold_for_every_sampled_signal(samples, T_):
    # the trapezoidal indices are weighted sums with the same positive weights w_k
    # (sum w_k = T, sum w_k t_k = T^2/2), so the discrete Cauchy-Schwarz and t_k <= T
    # give exactly the same inequalities as the integrals
    t = np.linspace(0.0, T_, len(samples))
    e = np.asarray(samples)
    ix = metrics.performance_indices(t, e)
    vals = {"ISM": (ix.ISE, ix.ITSE, ix.IAE, ix.ITAE)}
    assert T.check_index_bounds("h", vals, T_, e_max=float(np.max(np.abs(e))),
                                slack=1.0 + 1e-9) == []


def test_bounds_hold_for_a_sign_free_signal():
    t = np.linspace(0.0, 7.0, 701)
    e = 0.3 * np.exp(-t) * (2 + np.sin(5 * t))
    ix = metrics.performance_indices(t, e)
    assert T.check_index_bounds("s", {"BS": (ix.ISE, ix.ITSE, ix.IAE, ix.ITAE)}, 7.0,
                                e_max=float(e.max())) == []


# ----------------------------------------------------------------------------- fingerprints


def test_fingerprint_of_an_exponential():
    a, tau = 0.4, 0.5
    fp = T.fingerprint(_exp_indices(a, tau, 200.0))
    assert fp["amplitude"] == pytest.approx(a / 2, rel=1e-12)
    assert fp["t_square"] == pytest.approx(tau / 2, rel=1e-12)
    assert fp["t_abs"] == pytest.approx(tau, rel=1e-12)
    assert T.fingerprint(None) == {"amplitude": None, "t_square": None, "t_abs": None}


def test_log_error_counts_decades():
    assert T.log_error((1, 2, 3, 4), (1, 2, 3, 4)) == 0.0
    assert T.log_error((10, 0.2, 30, 40), (1, 2, 3, 4)) == pytest.approx(1.0)
    assert T.log_error(None, (1, 2, 3, 4)) is None


# ----------------------------------------------------------------------------- variants / runs


def test_variant_applies_only_what_it_names():
    v = T.Variant("x", "bs printed", {"BS": fl.Backstepping(variant="printed")},
                  followers={"ISM": {"phi_d": 1.0}}, sampling_rate=100.0,
                  scenarios=("analysis-fixed",))
    sc = v.apply("analysis-fixed")
    assert sc.follower("BS").controller.variant == "printed"
    assert sc.follower("ISM").phi_d == 1.0
    assert sc.follower("PID").phi_d == fl.load_scenario("analysis-fixed").follower("PID").phi_d
    assert sc.sampling_rate == 100.0
    other = v.apply("analysis-variable")
    assert other.to_dict() == fl.load_scenario("analysis-variable").to_dict()
    assert v.applies_to("PID", "analysis-fixed")           # sampling touches everyone
    assert not v.applies_to("PID", "analysis-variable")
    w = T.Variant("y", "bs only", {"BS": fl.Backstepping(variant="printed")})
    assert w.applies_to("BS", "analysis-fixed") and not w.applies_to("ISM", "analysis-fixed")


def test_standard_variants_change_one_thing_each():
    names = [v.name for v in T.standard_variants()]
    assert names[0] == "book" and len(set(names)) == len(names)


def test_run_scenario_removes_a_diverging_follower_without_touching_the_others(
        builtin, monkeypatch):
    full = builtin("analysis-fixed")
    real = T.tables.simulate

    def fake(sc):
        # pretend the PID's loop blows up at t = 1 s; the others run as usual
        if "PID" in [f.name for f in sc.followers]:
            raise fl.SimulationDiverged("PID diverged", time=1.0, robot="PID",
                                        reason="test", partial=None)
        return real(sc)

    monkeypatch.setattr(T.tables, "simulate", fake)
    ar = T.run_scenario("analysis-fixed")
    assert list(ar.diverged) == ["PID"] and not ar.has("PID")
    assert ar.result.followers == ("ISM", "BS")
    for name in ("ISM", "BS"):     # followers of the leader do not interact
        np.testing.assert_array_equal(ar.result[name].pose, full[name].pose)
    tab = T.index_table("4.2", ar)
    assert tab.row("PID").ours is None and tab.row("PID").ratio == (None,) * 4
    assert tab.to_csv().splitlines()[2] == "PID,,,,"
    assert "diverged" in tab.to_markdown()
    conv = T.convergence_table(ar)
    assert conv.row("PID").diverged and conv.to_csv().splitlines()[2] == "PID,,"
    assert T.claim_pid_separation_not_converging(ar).holds


# ----------------------------------------------------------------------------- velocities


def test_circle_follower_inputs_closed_form():
    # phi_d = pi/2, sigma_d = 1 behind a leader circling at radius 2: R = 1
    v, w = T.circle_follower_inputs(1.0, math.pi / 2, 2.0, 1.0, 0.1)
    assert v == pytest.approx(math.sqrt(1 - 0.01)) and w == 1.0
    # on the leader's own circle the front point is as fast as the leader (R = 2)
    v, _ = T.circle_follower_inputs(2 * math.sqrt(2), math.pi / 4, 2.0, 1.0, 0.1)
    assert v == pytest.approx(math.sqrt(4 - 0.01))
    with pytest.raises(fl.ParameterError, match="omega_l"):
        T.circle_follower_inputs(1.0, 0.0, 1.0, 0.0, 0.1)
    with pytest.raises(fl.ParameterError, match="centre"):
        T.circle_follower_inputs(2.0, math.pi / 2, 2.0, 1.0, 0.1)


def test_followers_on_the_4_5_1_circle_settle_to_the_geometric_speed(runs):
    res = runs["analysis-fixed"]
    f = res.scenario.follower("BS")
    m = res.scenario.leader.motion
    v, w = T.circle_follower_inputs(f.sigma_d, f.phi_d, m.v, m.omega, res.scenario.c)
    settle = T.input_settling(res)
    for name in T.CONTROLLERS:     # all three converge (see test_thesis_claims), so
        assert settle[name]["v_final"] == pytest.approx(v, rel=1e-3)
        assert settle[name]["omega_final"] == pytest.approx(w, rel=1e-3)
        assert settle[name]["v"] is not None and settle[name]["omega"] is not None
    assert abs(v - m.v) > 0.9       # not the leader's 2 m/s: the thesis' "match" cannot hold


def test_agreement_classes():
    row = T.IndexRow("X", (1.0, 1.5, 0.6, 1.9), (1.0, 1.0, 1.0, 1.0))
    assert T.agreement(row) == "agrees"
    assert T.agreement(T.IndexRow("X", (5.0, 1, 1, 1), (1.0, 1, 1, 1))) == "same order"
    assert T.agreement(T.IndexRow("X", (0.01, 1, 1, 1), (1.0, 1, 1, 1))) == "disagrees"
    assert T.agreement(T.IndexRow("X", None, (1.0, 1, 1, 1))) == "diverged"


def test_scan_followers_records_and_the_stated_value(tabs):
    phi = fl.load_scenario("analysis-fixed").follower("ISM").phi_d
    recs = T.scan_followers("analysis-fixed", "phi_d", [phi, 1.0])
    assert len(recs) == 2 * 2 * 3
    for r in recs[:6]:       # at the stated phi_d the scan is the book's own table
        row = tabs[r["table"]].row(r["controller"])
        assert r["log_error"] == pytest.approx(T.log_error(row.ours, row.thesis), rel=1e-12)
    with pytest.raises(fl.ParameterError, match="numbers"):
        T.scan_followers("line-ism", "phi_d", [1.0])


def test_chattering_markdown_layout(runs):
    md = T.chattering_markdown({"a": runs["analysis-fixed"], "b": runs["analysis-variable"]})
    lines = md.strip().splitlines()
    assert len(lines) == 4 and lines[0].count("|") == 11   # 3 controllers x 3 windows
    assert lines[2].startswith("| a |") and lines[3].startswith("| b |")


# --------------------------------------------------------------- bands on angles (issue 11.7)


def test_band_reference_is_the_bearing_in_zero_to_two_pi():
    assert T.band_reference(-2 * math.pi / 3) == pytest.approx(4 * math.pi / 3)
    assert T.band_reference(4 * math.pi / 3) == pytest.approx(4 * math.pi / 3)
    assert T.band_reference(math.pi / 2 + 4 * math.pi) == pytest.approx(math.pi / 2)
    for bad in (0.0, 2 * math.pi, float("nan")):
        with pytest.raises(fl.ParameterError, match="phi_d"):
            T.band_reference(bad)


def test_equivalent_desired_bearings_give_equal_convergence_times():
    # 4 pi/3 and -2 pi/3 are the same slot: the same run, and the same band on the
    # bearing, whichever representative the scenario stores
    sc = fl.load_scenario("analysis-fixed")
    tabs = []
    for phi in (4 * math.pi / 3, -2 * math.pi / 3):
        s2 = sc
        for n in T.CONTROLLERS:
            s2 = s2.with_follower(n, phi_d=phi)
        tabs.append(T.convergence_table(T.run_scenario(s2)))
    for ctrl in T.CONTROLLERS:
        for err in ("separation", "bearing"):
            a, b = (t.value(ctrl, err) for t in tabs)
            assert (a is None and b is None) or a == pytest.approx(b, abs=2e-3), (ctrl, err)


# --------------------------------------------------------------- claims of 4.2-4.4 as data


def _summary(**per_follower):
    keys = ("t_sigma", "t_phi", "t_v", "t_omega", "peak_v", "peak_omega", "residual_sigma",
            "residual_phi", "reversals", "chatter_burst", "chatter_burst_path")
    return {n: {k: d.get(k, 0.0) for k in keys} for n, d in per_follower.items()}


def test_rules_judge_plot_readings_with_their_stated_slack():
    assert report.by(3.0)(3.3) and not report.by(3.0)(3.31) and not report.by(3.0)(None)
    assert report.about(1.0)(0.75) and report.about(1.0)(1.25) and not report.about(1.0)(1.26)
    assert report.above(5)(6) and not report.above(5)(5)
    assert report.below(6)(5) and not report.below(6)(6)
    assert report.between(0.05, 0.1)(0.05) and not report.between(0.05, 0.1)(0.11)
    with pytest.raises(fl.ParameterError, match="kind"):
        report.Rule("near", 1.0)
    with pytest.raises(fl.ParameterError, match="upper"):
        report.Rule("between", 1.0, 0.5)


def test_slowest_takes_the_chains_tail_and_never_wins():
    s = _summary(F1={"t_sigma": 1.0, "t_phi": 2.0}, F2={"t_sigma": 3.0, "t_phi": 0.5})
    assert T.slowest(s, "t_sigma", "t_phi") == 3.0
    assert T.slowest(s, "t_phi", followers=["F2"]) == 0.5
    s["F2"]["t_phi"] = None
    assert T.slowest(s, "t_sigma", "t_phi") is None
    with pytest.raises(fl.ParameterError, match="key"):
        T.slowest(s, "t_x")
    with pytest.raises(fl.ParameterError, match="followers"):
        T.slowest(s, "t_sigma", followers=["F9"])


def test_figure_claims_are_judged_on_the_slowest_follower():
    good = _summary(F1={"t_sigma": 0.5, "t_phi": 0.6}, F2={"t_sigma": 2.9, "t_phi": 1.0})
    late = _summary(F1={"t_sigma": 0.5, "t_phi": 0.6}, F2={"t_sigma": 3.5, "t_phi": 1.0})
    claim = next(c for c in T.FIGURE_CLAIMS["4.2"] if c.figure == "4.3")
    assert claim.controller == "ISM" and claim.rule == report.by(3.0)
    (v,) = T.check_claims([claim], {"ISM": good})
    assert v.holds and v.value == 2.9 and v.measured == "all errors in the band from 2.90 s"
    (v,) = T.check_claims([claim], {"ISM": late})
    assert not v.holds
    late["F2"]["t_sigma"] = None
    (v,) = T.check_claims([claim], {"ISM": late})
    assert v.holds is False and "never" in v.measured
    with pytest.raises(fl.ParameterError, match="summary"):
        T.check_claims([claim], {"BS": good})


def test_figure_claims_cover_every_section_and_render_once():
    for section, claims in T.FIGURE_CLAIMS.items():
        assert {c.controller for c in claims} == {"ISM", "PID", "BS"}, section
        for c in claims:
            assert c.figure.startswith("4.") and c.says
    s = _summary(F1={"t_sigma": 0.5, "chatter_burst_path": 7, "residual_sigma": 0.1},
                 F2={"t_sigma": 0.7, "chatter_burst_path": 2, "residual_sigma": 0.02},
                 F3={"t_sigma": 0.6, "chatter_burst_path": 0, "residual_sigma": 0.01})
    sums = {"ISM": s, "PID": s, "BS": s}
    verdicts = T.check_claims(T.FIGURE_CLAIMS["4.4"], sums)
    by_says = {v.claim.says: v for v in verdicts}
    pct = by_says["the distance errors converge with a +-20 % error"]
    assert pct.holds and pct.measured == "largest late separation error: 20 % of sigma_d"
    assert not by_says["no chattering through the path"].holds        # a burst of 7
    assert by_says["some chattering in the angular velocity"].holds
    html = T.claims_html(verdicts)
    assert html.count("<tr>") == 1 + len(verdicts) and "+-20 %" in html
    assert T.claims_html([("4.1", "a<b", "c", None)]).count("not comparable") == 1


def test_summary_html_has_a_row_per_follower_and_marks_never():
    s = _summary(F1={"t_sigma": 1.23456}, F2={"t_sigma": None})
    out = T.summary_html({"ISM": s, "BS": s}, columns=("t_sigma", "peak_v"))
    assert out.count("<tr>") == 1 + 4
    assert "<td>1.23</td>" in out and "<td>—</td>" in out and "<th>t_σ (s)</th>" in out
    with pytest.raises(fl.ParameterError, match="columns"):
        T.summary_html({"ISM": s}, columns=("t_x",))
