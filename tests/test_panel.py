"""The control panel's pure logic and its widgets (no browser needed)."""

from __future__ import annotations

import math
import re
from html.parser import HTMLParser

import numpy as np
import pytest

import formation_lib as fl
from formation_lib import interactive as P
from formation_lib import thesis as T
from formation_lib.interactive.live_figure import LiveFigure
from formation_lib.metrics import follower_metrics
from formation_lib.plotting import decimate_envelope, formation_velocity

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def short(name: str, duration: float = 2.0) -> fl.Scenario:
    """A built-in scenario cut to ``duration`` (the panel works on any scenario)."""
    return fl.load_scenario(name).replace(duration=duration)


# --- targets and controls ---------------------------------------------------------------

def test_targets_default_to_first_followers_kind():
    assert P.resolve_targets(fl.load_scenario("line-ism")) == ("F1", "F2", "F3", "F4")
    sc = fl.load_scenario("analysis-fixed")
    assert P.resolve_targets(sc) == ("ISM",)
    assert P.resolve_targets(sc, "pid") == ("PID",)
    assert P.resolve_targets(sc, "BS") == ("BS",)


def test_targets_must_share_a_kind_and_exist():
    sc = fl.load_scenario("analysis-fixed")
    with pytest.raises(fl.ParameterError, match="share one controller kind"):
        P.resolve_targets(sc, ["ISM", "PID"])
    with pytest.raises(fl.ParameterError, match="no follower named"):
        P.resolve_targets(sc, ["nobody"])
    with pytest.raises(fl.ParameterError, match="follower .* or a controller kind"):
        P.resolve_targets(sc, "nobody")


@pytest.mark.parametrize("name, keys", [
    ("line-ism", {"lambda", "k", "epsilon", "qp", "gain_matrix", "v", "omega"}),
    ("line-pid", {"kp", "ki", "kd", "variant", "v", "omega"}),
    ("circle-bs", {"k1", "k2", "k3", "variant", "v", "omega"}),
    ("figure-eight-ism", {"lambda", "size", "period"}),
    ("analysis-variable", {"lambda", "v", "omega_scale"}),
])
def test_controls_cover_gains_formation_leader_and_pose(name, keys):
    controls = P.panel_controls(name)
    have = {c.key for c in controls}
    assert keys | {"sigma_d", "phi_d_deg", "x0", "y0", "theta0_deg"} <= have
    for c in controls:
        if c.kind == "float":
            assert c.min <= c.value <= c.max, c
            assert c.step > 0
        else:
            assert c.value in c.options, c


def test_thesis_values_are_the_scenarios_own():
    sc = fl.load_scenario("line-ism")
    v = P.thesis_values(P.panel_controls(sc))
    ctrl = sc.followers[0].controller
    assert (v["lambda"], v["k"], v["epsilon"], v["qp"]) == (ctrl.lam, ctrl.k, ctrl.epsilon,
                                                            "1/1")
    assert v["phi_d_deg"] == pytest.approx(90.0)
    assert (v["x0"], v["y0"], v["theta0_deg"]) == pytest.approx(sc.followers[0].pose)


# --- building scenarios ---------------------------------------------------------------------

@pytest.mark.parametrize("name", ["line-ism", "circle-pid", "figure-eight-bs",
                                  "analysis-fixed", "analysis-variable"])
def test_thesis_values_rebuild_the_scenario(name):
    sc = fl.load_scenario(name)
    out = P.build_scenario(sc, P.thesis_values(P.panel_controls(sc)))
    a, b = sc.to_dict(), out.to_dict()
    assert a["leader"] == b["leader"]
    for fa, fb in zip(a["followers"], b["followers"]):
        assert fa["controller"] == fb["controller"]
        assert fa["sigma_d"] == fb["sigma_d"]
        assert fa["phi_d"] == pytest.approx(fb["phi_d"], abs=1e-12)
        assert fa["pose"] == pytest.approx(fb["pose"], abs=1e-12)


def test_values_reach_every_target_and_only_targets():
    sc = fl.load_scenario("analysis-fixed")
    out = P.build_scenario(sc, {"kp": 3.0, "ki": 1.5, "kd": 0.0, "variant": "printed",
                                "sigma_d": 1.0, "phi_d_deg": 180.0}, "PID")
    pid = out.follower("PID")
    assert (pid.controller.kp, pid.controller.ki, pid.controller.kd) == (3.0, 1.5, 0.0)
    assert pid.controller.variant == "printed"
    assert pid.sigma_d == 1.0 and pid.phi_d == pytest.approx(math.pi)
    for other in ("ISM", "BS"):
        assert out.follower(other) == sc.follower(other)


def test_chain_moves_rigidly_with_the_first_targets_pose():
    sc = fl.load_scenario("line-bs")
    out = P.build_scenario(sc, {"x0": -1.0, "y0": 0.5, "theta0_deg": 30.0})
    d = np.subtract(out.followers[0].pose, sc.followers[0].pose)
    assert out.followers[0].pose == pytest.approx((-1.0, 0.5, math.radians(30.0)))
    for f_new, f_old in zip(out.followers, sc.followers):
        assert np.subtract(f_new.pose, f_old.pose) == pytest.approx(d)


def test_ism_exponent_and_leader_values():
    out = P.build_scenario("figure-eight-ism", {"qp": "3/5", "size": 3.0, "period": 30.0})
    c = out.followers[0].controller
    assert (c.q, c.p) == (3, 5)
    assert (out.leader.motion.size, out.leader.motion.period) == (3.0, 30.0)
    out = P.build_scenario("analysis-variable", {"v": 1.0, "omega_scale": -0.5},
                           "backstepping")
    base = fl.load_scenario("analysis-variable").leader.motion.segments()
    seg = out.leader.motion.segments()
    assert np.all(seg[:, 1] == 1.0)
    assert seg[:, 2] == pytest.approx(-0.5 * base[:, 2])


def test_unknown_key_is_an_error_naming_it():
    with pytest.raises(fl.ParameterError, match="unknown panel value 'kq'"):
        P.build_scenario("line-pid", {"kq": 1.0})


# --- running: messages, never exceptions ----------------------------------------------------

@pytest.mark.parametrize("values, needle", [
    ({"sigma_d": 0.0}, "sigma_d must be > 0"),
    ({"lambda": 0.0}, "lambda must be > 0"),
    ({"qp": "2/3"}, "q must be a positive odd integer"),
    ({"qp": "5/3"}, "q/p must be <= 1"),
    ({"qp": "a/b"}, "qp must look like"),
    ({"bogus": 1.0}, "unknown panel value"),
])
def test_invalid_values_give_a_message(values, needle):
    out = P.run_values(short("line-ism"), values)
    assert out.result is None and not out.ok
    assert out.message.startswith("invalid value:")
    assert needle in out.message
    assert "\n" not in out.message


def test_a_stopped_run_gives_a_message():
    # Front point of F1 on its leader's axle centre: sigma = 0 at t = 0 (singular).
    sc = short("line-bs")
    out = P.run_values(sc, {"x0": -sc.c, "y0": 0.0, "theta0_deg": 0.0})
    assert not out.ok
    assert out.message.startswith("run stopped:")
    assert "sigma_min" in out.message
    frame = P.PanelModel(sc).evaluate({"x0": -sc.c, "y0": 0.0, "theta0_deg": 0.0})
    assert frame.png.startswith(PNG_MAGIC) and frame.message == out.message


def test_completed_run_has_no_message():
    out = P.run_values(short("circle-bs"), {})
    assert out.ok and out.message == "" and len(out.result.t) == 2001


# --- the metrics table ----------------------------------------------------------------------

class _Cells(HTMLParser):
    def __init__(self):
        super().__init__()
        self.rows: list[list[str]] = []
        self._in = False

    def handle_starttag(self, tag, attrs):
        if tag == "tr":
            self.rows.append([])
        if tag in ("td", "th"):
            self._in = True
            self.rows[-1].append("")

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self._in = False

    def handle_data(self, data):
        if self._in and self.rows:
            self.rows[-1][-1] += data


@pytest.mark.parametrize("name", ["analysis-fixed", "line-pid"])
def test_metrics_table_holds_formation_lib_metrics(name):
    r = fl.simulate(short(name, 4.0))
    parser = _Cells()
    parser.feed(P.metrics_html(r))
    header, *rows = parser.rows
    assert [h for h, _ in P.METRIC_COLUMNS] == header[1:]
    m = follower_metrics(r)
    assert [row[0] for row in rows] == list(r.followers)
    for row in rows:
        entry = m[row[0]]
        for cell, (_, (a, b)) in zip(row[1:], P.METRIC_COLUMNS):
            expected = entry[a][b]
            if expected is None:
                assert cell == "—"
            else:
                assert float(cell) == pytest.approx(expected, rel=1e-3, abs=1e-12)


def test_metrics_table_marks_errors_that_never_settle():
    # kd = ki = 0 and tiny kp: the PID barely moves the follower in 2 s.
    r = fl.simulate(P.build_scenario(short("line-pid"), {"kp": 0.01, "ki": 0.0, "kd": 0.0}))
    assert follower_metrics(r)["F1"]["separation"]["convergence_time"] is None
    assert "—" in P.metrics_html(r)


def test_format_number():
    assert P.format_number(None) == "—"
    assert P.format_number(0.123456) == "0.1235"
    assert P.format_number(1234567.0) == "1.235e+06"


# --- every control at both ends of its range ------------------------------------------------

def _extremes(controls):
    for c in controls:
        if c.kind == "float":
            yield c.key, c.min
            yield c.key, c.max
        else:
            for opt in c.options:
                yield c.key, opt


@pytest.mark.parametrize("name, followers", [
    ("line-ism", None), ("circle-pid", None), ("figure-eight-bs", None),
    ("analysis-variable", "ism"), ("analysis-fixed", "pid"),
])
def test_every_control_at_both_ends_gives_a_figure_or_a_message(name, followers):
    model = P.PanelModel(short(name, 1.5), followers, dpi=30, figsize=(6, 3))
    base = model.thesis_values()
    for key, value in _extremes(model.controls):
        frame = model.evaluate({**base, key: value})
        assert frame.png.startswith(PNG_MAGIC), (key, value)
        if frame.message:
            assert frame.message.split(":")[0] in ("invalid value", "run stopped",
                                                   "cannot simulate"), frame.message
            assert "Traceback" not in frame.message and "\n" not in frame.message
        else:
            assert frame.table_html.startswith("<table"), (key, value)


def test_png_size_follows_figsize_and_dpi():
    import io

    from PIL import Image

    frame = P.PanelModel(short("line-bs"), dpi=50, figsize=(8, 4)).evaluate({})
    assert Image.open(io.BytesIO(frame.png)).size == (400, 200)


# --- the widgets ---------------------------------------------------------------------------

def test_widget_panel_updates_in_place_and_resets():
    pytest.importorskip("ipywidgets")
    panel = P.control_panel(short("line-bs"))
    image, first = panel.image, bytes(panel.image.value)
    first_table = panel.table.value
    assert first.startswith(PNG_MAGIC) and "run completed" in panel.status.value
    panel.widgets["k1"].value = 2.0
    assert panel.image is image and bytes(panel.image.value) != first
    assert panel.last_frame.outcome.scenario.followers[0].controller.k1 == 2.0
    # the slider stops at its first valid value (params.VALID_RANGES): sigma_d = 0 is refused
    panel.widgets["sigma_d"].value = 0.0
    assert panel.widgets["sigma_d"].value == panel.widgets["sigma_d"].min > 0
    assert "sigma_d must be" not in panel.status.value
    # an invalid value that reaches the model anyway (set in code) gives a message
    bad = panel.model.evaluate({"sigma_d": 0.0})
    assert "sigma_d must be > 0" in bad.message and bad.table_html == ""
    panel.reset()
    assert panel.values() == pytest.approx(panel.model.thesis_values())
    # Same run again (the picture may keep wider, sticky axis limits; the numbers not).
    assert panel.table.value == first_table
    assert bytes(panel.image.value).startswith(PNG_MAGIC)
    with pytest.raises(fl.ParameterError, match="unknown panel control"):
        panel.set_values(nope=1)


def test_sliders_update_on_release_only():
    pytest.importorskip("ipywidgets")
    panel = P.control_panel(short("line-ism"))
    sliders = [w for w in panel.widgets.values() if hasattr(w, "continuous_update")]
    assert sliders and not any(w.continuous_update for w in sliders)


# --- plotting helpers used by the panel -----------------------------------------------------

def test_envelope_decimation_keeps_extremes():
    rng = np.random.default_rng(1)
    t = np.linspace(0, 10, 10001)
    y = rng.normal(size=t.size)
    tt, yy = decimate_envelope(t, y, 1000)
    assert len(tt) <= 1004
    assert yy.max() == y.max() and yy.min() == y.min()
    assert np.all(np.diff(tt) >= 0)
    assert decimate_envelope(t[:10], y[:10], 1000)[1] is not None


def test_formation_velocity_on_a_circle_is_the_concentric_circle():
    # Leader: v = 2, omega = 1 from the origin heading +x: centre (0, 2), radius 2.
    # In formation, a follower turns at the same rate on a concentric circle, so
    # v* = omega_l * (distance of its axle centre from the centre), omega* = omega_l.
    r = fl.simulate("circle-bs")
    for f in r.followers:
        us = formation_velocity(r, f)[-1]
        x, y = r[f].pose[-1, :2]
        assert us[1] == pytest.approx(1.0, abs=1e-6)
        assert us[0] == pytest.approx(math.hypot(x - 0.0, y - 2.0), rel=1e-6)
        # and the converged backstepping follower applies exactly that input
        assert r[f].input[-1] == pytest.approx(us, abs=1e-6)


def test_live_figure_reuses_its_figure():
    lf = LiveFigure(dpi=30)
    r1 = fl.simulate(short("line-bs"))
    lf.draw(r1)
    n_axes = len(lf.figure.axes)
    lines = len(lf.ax_v.lines)
    for _ in range(3):
        lf.draw(r1, title="again")
    assert len(lf.figure.axes) == n_axes and len(lf.ax_v.lines) == lines
    assert lf.to_png().startswith(PNG_MAGIC)
    assert re.search("x \\(m\\)", lf.ax_paths.get_xlabel())


def test_cached_frame_leaves_no_ghost_curves():
    model = P.PanelModel(short("line-bs"), dpi=40)
    base = model.thesis_values()
    first = model.evaluate(base).png
    renders = model.figure.frame_renders
    model.evaluate({**base, "k1": 10.5})          # small change: same limits, cached frame
    again = model.evaluate(base).png
    assert model.figure.frame_renders == renders  # the frame was reused ...
    assert again == first                         # ... and no curve of the other run remains


def test_sticky_limits_always_contain_the_data():
    model = P.PanelModel(short("line-bs"), dpi=30)
    base = model.thesis_values()
    lf = model.figure
    for k1 in (10.0, 1.0, 30.0, 10.0, 2.0):
        model.evaluate({**base, "k1": k1})
        for ax in lf.figure.axes:
            x0, x1, y0, y1 = lf._data_bounds(ax)
            (a, b), (c, d) = ax.get_xlim(), ax.get_ylim()
            assert a <= x0 and x1 <= b and c <= y0 and y1 <= d


# --- summaries shared by the chapter-4 notebooks ---------------------------------------------

def test_summary_of_a_follower_started_in_formation_is_all_zero_times():
    # F1 placed exactly in its slot, heading like the leader: backstepping's errors are
    # zero, so it applies exactly the formation velocity from t = 0.
    from formation_lib.geometry import pose_from_separation_bearing

    sc = short("line-bs")
    f1 = sc.followers[0]
    pose = pose_from_separation_bearing(sc.leader.pose, f1.sigma_d, f1.phi_d, 0.0, sc.c)
    data = sc.to_dict()
    data["followers"] = [dict(data["followers"][0], pose=[float(v) for v in pose])]
    r = fl.simulate(fl.scenario_from_dict(data))
    s = P.convergence_summary(r)["F1"]
    assert s["t_sigma"] == s["t_phi"] == s["t_v"] == s["t_omega"] == 0.0
    assert s["residual_sigma"] < 1e-9 and s["residual_phi"] < 1e-9
    assert s["peak_v"] == pytest.approx(1.0) and s["reversals"] == 0


def test_summary_counts_reversals_in_its_window_only():
    r = fl.simulate("line-ism")
    early = P.convergence_summary(r, chatter_window=(0.0, 0.5))
    never = P.convergence_summary(r, chatter_window=(20.0, 30.0))  # after the run
    assert any(f["reversals"] > 0 for f in early.values())
    assert all(f["reversals"] == 0 for f in never.values())


def test_scenario_markdown_lists_conditions_and_notes():
    sc = fl.load_scenario("figure-eight-ism")
    text = P.scenario_markdown(sc)
    for f in sc.followers:
        assert f"**{f.name}** follows {f.leader}" in text
    for note in sc.notes.values():
        assert note in text
    only = P.scenario_markdown(sc, notes=["epsilon"], conditions=False)
    assert only.count("\n") == 1 and sc.notes["epsilon"] in only


def test_claims_html_verdicts():
    text = T.claims_html([("4.1", "a", "b", True), ("4.2", "c<d", "e", False),
                          ("4.3", "f", "g", None)])
    assert text.count("<tr>") == 4
    assert ">holds<" in text and ">does not hold<" in text and ">not comparable<" in text
    assert "c&lt;d" in text


def test_control_tabs_one_panel_per_scenario():
    pytest.importorskip("ipywidgets")
    tab = P.control_tabs({"BS": short("line-bs"), "PID": short("line-pid")})
    assert [tab.get_title(i) for i in range(2)] == ["BS", "PID"]
    assert len(tab.panels) == 2 and "kp" in tab.panels[1].widgets


def test_printed_pid_completes_but_is_flagged():
    # The printed PID has positive feedback: on the line the followers run away
    # without the state ever becoming non-finite within 2 s.
    model = P.PanelModel(short("line-pid", 4.0), dpi=30)
    frame = model.evaluate({**model.thesis_values(), "variant": "printed"})
    if frame.message:  # stopped by the simulator's bounds instead: also fine
        assert frame.message.startswith("run stopped")
    else:
        assert frame.warning.startswith("the formation is not kept")
    assert model.evaluate(model.thesis_values()).warning == ""


def test_widget_update_never_raises(monkeypatch):
    pytest.importorskip("ipywidgets")
    panel = P.control_panel(short("line-bs"))

    def boom(values):
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(panel.model, "evaluate", boom)
    panel.widgets["k1"].value = 3.0
    assert "unexpected error: ZeroDivisionError: boom" in panel.status.value
