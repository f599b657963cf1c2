"""The geometry figures and widget logic of chapters 1-2 (``interactive._widgets_internal``)."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from formation_lib import geometry, kinematics
from formation_lib.interactive import _widgets_internal as fg


def axes():
    return Figure().add_subplot(1, 1, 1)


def test_in_formation_follower_front_point_is_the_desired_point():
    rng = np.random.default_rng(7)
    for _ in range(20):
        lp = np.r_[rng.uniform(-3, 3, 2), rng.uniform(-np.pi, np.pi)]
        sd, pd, c = rng.uniform(0.3, 3), rng.uniform(-np.pi, np.pi), rng.uniform(0.05, 0.5)
        info = fg.draw_formation_geometry(axes(), lp, sd, pd, c)
        np.testing.assert_allclose(info["P_f"], info["P_d"], atol=1e-12)
        assert info["sigma"] == pytest.approx(sd)
        assert geometry.wrap_angle(info["phi"] - pd) == pytest.approx(0.0, abs=1e-12)
        # heading like the leader: gamma = phi
        assert geometry.wrap_angle(info["gamma"] - info["phi"]) == pytest.approx(0.0, abs=1e-12)


def test_off_formation_follower_reports_its_own_coordinates():
    lp, fp, c = np.array([0.5, -0.2, 0.4]), np.array([-1.0, 1.0, 1.1]), 0.2
    info = fg.draw_formation_geometry(axes(), lp, 1.5, 2.0, c, follower_pose=fp)
    s, p = geometry.separation_bearing(lp, fp, c)
    assert info["sigma"] == pytest.approx(float(s))
    assert info["phi"] == pytest.approx(float(p))
    np.testing.assert_allclose(info["P_f"], kinematics.front_point(fp, c))


@pytest.mark.parametrize("kw", [{"sigma_d": 0.0}, {"c": 0.0}, {"sigma_d": -1.0}])
def test_singular_geometry_is_refused_with_a_message(kw):
    args = {"sigma_d": 1.0, "phi_d": 2.0, "c": 0.2} | kw
    with pytest.raises(ValueError, match="must be > 0"):
        fg.draw_formation_geometry(axes(), (0, 0, 0), **args)
    frame = fg.geometry_frame(args["sigma_d"], args["phi_d"], args["c"], 0.3)
    assert "must be > 0" in frame.message
    assert frame.png.startswith(b"\x89PNG")


def test_drive_ends_are_exact_steps_and_arcs_are_circles():
    segs = [(1.0, 0.8, 2.0), (1.2, -1.5, 1.0), (0.5, 0.0, 1.5)]
    ends = fg.draw_unicycle_drive(axes(), segs, c=0.2)
    pose = np.zeros(3)
    for k, (v, w, T) in enumerate(segs):
        pose = kinematics.exact_step(pose, (v, w), T)
        np.testing.assert_allclose(ends[k + 1], pose, atol=1e-12)
    # every point of an arc is at distance |v/omega| from its centre
    (xc, yc), r = fg.arc_centre(ends[0], 1.0, 0.8)
    pts = kinematics.integrate_constant(ends[0], (1.0, 0.8), np.linspace(0, 2, 50))
    np.testing.assert_allclose(np.hypot(pts[:, 0] - xc, pts[:, 1] - yc), r, rtol=1e-12)
    assert fg.arc_centre(ends[0], 1.0, 0.0) is None


def test_drive_frame_never_raises():
    assert fg.drive_frame([(1, 1, 1)], (1, 1, 1), c=0.2).message == ""
    assert "c must be > 0" in fg.drive_frame([(1, 1, 1)], None, c=0.0).message
    assert "durations" in fg.drive_frame([(1, 1, -1)], None, c=0.2).message


def test_widgets_build_and_redraw():
    pytest.importorskip("ipywidgets")
    w = fg.UnicycleDriveWidget()
    w.drive()
    w.sliders["omega"].value = -1.0
    w.drive()
    assert len(w.segments) == 2
    w.undo()
    assert len(w.segments) == 1
    # the slider cannot reach the singular c = 0 (its end is one step above it, from the
    # parameter model's valid range); drive_frame itself still refuses c = 0 (above)
    assert w.sliders["c"].min > 0
    w.sliders["c"].value = 0.0
    assert w.sliders["c"].value == w.sliders["c"].min
    assert w.last_frame.message == ""
    g = fg.FormationGeometryWidget()
    g.sliders["perturb"].value = True
    assert g.last_frame.message == ""
    # the slider ends one step above the singular sigma_d = 0 (geometry_frame refuses 0, above)
    assert g.sliders["sigma_d"].min > 0
    g.sliders["sigma_d"].value = 0.0
    assert g.sliders["sigma_d"].value == g.sliders["sigma_d"].min
    assert g.last_frame.message == ""
