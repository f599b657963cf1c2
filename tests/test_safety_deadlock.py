"""A barrier filter's deadlocks (issue 19, ch5-3 review): who is stalled, and where a
saturated sliding variable is heading.

Independent reasons: synthetic signals with a known answer, and in closed loop the
geometric fact that a robot held on a disc's barrier sits d_safe/2 from its edge.
"""

import math

import numpy as np
import pytest

import formation_lib as fl
from formation_lib.errors import ParameterError
from formation_lib.studies import safety as sf


def test_stalled_flips_at_the_tolerance():
    t = np.linspace(0.0, 10.0, 101)
    still = np.zeros((t.size, 2))
    crawl = np.column_stack([0.002 * t, 0.0 * t])        # 2 mm/s: 10 mm in the last 5 s
    moving = np.column_stack([t, 0.0 * t])
    pts = {"still": still, "crawl": crawl, "moving": moving}
    assert sf.stalled(t, pts, 5.0, 0.011) == ("still", "crawl")
    assert sf.stalled(t, pts, 5.0, 0.009) == ("still",)
    with pytest.raises(ParameterError, match="window"):
        sf.stalled(t, pts, 20.0, 0.01)
    with pytest.raises(ParameterError, match="tol"):
        sf.stalled(t, pts, 5.0, 0.0)


def test_layer_drift_direction_and_arrival():
    t = np.linspace(0.0, 30.0, 301)
    towards = -10.0 + 0.2 * t                      # |S| falls at 0.2 per s
    d = sf.layer_drift(t, towards, 0.01, 10.0)
    assert d.word == "towards" and d.outside
    assert d.rate == pytest.approx(0.2)
    assert d.predicted == pytest.approx(30.0 + (4.0 - 0.01) / 0.2)
    away = -10.0 - 0.2 * t
    d = sf.layer_drift(t, away, 0.01, 10.0)
    assert d.word == "away from" and math.isinf(d.predicted)
    inside = 0.005 + 0.0 * t
    assert not sf.layer_drift(t, inside, 0.01, 10.0).outside
    with pytest.raises(ParameterError, match="epsilon"):
        sf.layer_drift(t, towards, 0.0, 10.0)
    with pytest.raises(ParameterError, match="t_from"):
        sf.layer_drift(t, towards, 0.01, 30.0)


def test_a_follower_held_on_a_disc_barrier_is_stalled_there():
    # ch5-3's first disc, straight on the PID follower F2's way
    d_safe = 0.3
    disc = {"center": [4.0, 0.95], "radius": 0.25}
    sc = fl.load_scenario("line-pid").replace(obstacles=[disc],
                                              safety={"d_safe": d_safe, "alpha": 5.0})
    r = fl.simulate(sc, record_every=10)
    stuck = sf.stalled(r.t, {n: r[n].front_point for n in r.followers}, 3.0, 0.02)
    assert "F2" in stuck and "F1" not in stuck
    clearance = np.linalg.norm(r["F2"].front_point[-1] - disc["center"]) - disc["radius"]
    assert clearance == pytest.approx(d_safe / 2, abs=1e-3)


def test_the_ism_deadlock_is_released_when_its_integral_unwinds_into_the_layer():
    # ch5-3's reversed start: the linear extrapolation of S_sigma over the last two thirds
    # of a 30 s run predicts when a longer run sees it enter its layer
    from formation_lib.studies._explore_internal import reversed_start

    safety = {"d_safe": 0.3, "alpha": 5.0}
    short = fl.simulate(reversed_start("ISM", safety=safety, duration=30.0), record_every=10)
    eps = {f.name: f.controller.epsilon for f in short.scenario.followers}
    k = len(short.t) - 1
    drift = sf.layer_drift(short.t, short["F3"].internals["S_sigma"], eps["F3"],
                           short.t[k // 3])
    assert drift.outside and drift.word == "towards"
    assert 40.0 < drift.predicted < 80.0          # released after the run, not never
    duration = float(round(drift.predicted + 10.0))        # a whole number of steps
    long = fl.simulate(reversed_start("ISM", safety=safety, duration=duration),
                       record_every=10)
    inside = (long.t > 30.0) & (np.abs(long["F3"].internals["S_sigma"]) <= eps["F3"])
    assert inside.any()
    assert long.t[inside][0] == pytest.approx(drift.predicted, abs=1.0)
