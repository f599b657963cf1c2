"""When the safety filter's barrier QP is feasible under input limits (issue 19 item 10).

Independent reasons: a single row's margin against the closed form ``|(aM)_v| v_max +
|(aM)_omega| omega_max - b`` (a linear function's maximum over a box is at a corner);
stopping meets rows with ``b <= 0``; and in closed loop, the barrier is kept exactly when
every sample is feasible and lost when the leader outruns a follower's top speed.
"""

import math

import numpy as np
import pytest

import formation_lib as fl
from formation_lib.errors import ParameterError
from formation_lib.studies import safety as sf

LIM = {"v_max": 1.5, "omega_max": 4.0}


@pytest.mark.parametrize("theta", [0.0, 0.7, -2.5])
def test_one_row_margin_is_the_corner_maximum_and_the_verdict_flips_there(theta):
    c = 0.1
    a = np.array([0.3, -0.4])
    M = np.array([[math.cos(theta), -c * math.sin(theta)], [math.sin(theta), c * math.cos(theta)]])
    aM = a @ M
    best = abs(aM[0]) * LIM["v_max"] + abs(aM[1]) * LIM["omega_max"]
    qp = sf.barrier_feasibility([a], [0.2], theta, c, LIM)
    assert qp.margin == pytest.approx(best - 0.2, abs=1e-9)
    assert sf.barrier_feasibility([a], [best - 1e-6], theta, c, LIM).feasible
    assert not sf.barrier_feasibility([a], [best + 1e-6], theta, c, LIM).feasible


def test_stopping_is_admissible_when_every_b_is_non_positive():
    rng = np.random.default_rng(4)
    for _ in range(50):
        A = rng.normal(size=(5, 2))
        b = -np.abs(rng.normal(size=5))
        qp = sf.barrier_feasibility(A, b, float(rng.uniform(-3, 3)), 0.1, LIM)
        assert qp.stop_feasible and qp.feasible
    # two opposite rows that no input can meet: infeasible although each alone is
    qp = sf.barrier_feasibility([[1.0, 0.0], [-1.0, 0.0]], [0.5, 0.5], 0.0, 0.1, LIM)
    assert not qp.feasible and not qp.stop_feasible


def test_wheel_limits_shrink_the_admissible_set():
    a = [[1.0, 0.0]]                          # asks for forward speed
    free = sf.barrier_feasibility(a, [1.4], 0.0, 0.1, LIM)
    wheels = {**LIM, "wheel_radius": 0.03, "track": 0.16, "wheel_speed_max": 40.0}  # 1.2 m/s
    assert free.feasible
    assert not sf.barrier_feasibility(a, [1.4], 0.0, 0.1, wheels).feasible


def _catch_up(v_max):
    """A leader at 2 m/s catching up with a follower 0.6 m ahead whose slot lies behind."""
    d = {"name": "catch-up", "duration": 3.0, "dt": 0.001, "c": 0.1,
         "leader": {"pose": [0.0, 0.0, 0.0], "motion": {"kind": "constant", "v": 2.0,
                                                      "omega": 0.0}},
         "followers": [{"name": "F", "leader": "leader", "pose": [0.6, 0.0, 0.0],
                        "sigma_d": 0.6, "phi_d": math.pi,
                        "controller": {"kind": "backstepping", "k1": 10.0, "k2": 2.0,
                                       "k3": 1.0}}],
         "safety": {"d_safe": 0.3, "alpha": 5.0},
         "limits": {"v_max": v_max, "omega_max": 4.0}}
    return fl.simulate(fl.scenario_from_dict(d), record_every=10)


def test_the_barrier_holds_iff_the_qp_stays_feasible_in_closed_loop():
    fast = _catch_up(3.0)              # can outrun the leader: every sample feasible
    ff = sf.filter_feasibility(fast, 0.3, 5.0, {"v_max": 3.0, "omega_max": 4.0})
    assert ff.infeasible_samples == 0
    assert fast.min_distance.min() >= 0.3 - 1e-3
    slow = _catch_up(1.5)              # cannot: infeasible samples, and the barrier is lost
    ff = sf.filter_feasibility(slow, 0.3, 5.0, {"v_max": 1.5, "omega_max": 4.0})
    assert ff.infeasible_samples > 0
    assert slow.min_distance.min() < 0.3 - 1e-2
    first_bad = int(np.argmax(~ff.feasible[:, 0]))
    first_breach = int(np.argmax(slow.min_distance[:, 0] < 0.3 - 1e-3))
    assert first_bad <= first_breach       # infeasibility comes first, then the breach


def test_bad_input_is_refused():
    with pytest.raises(ParameterError, match="one row each"):
        sf.barrier_feasibility([[1.0, 0.0]], [0.1, 0.2], 0.0, 0.1, LIM)
    with pytest.raises(ParameterError, match="c must be"):
        sf.barrier_feasibility([[1.0, 0.0]], [0.1], 0.0, 0.0, LIM)
    with pytest.raises(ParameterError, match="v_max"):
        sf.barrier_feasibility([[1.0, 0.0]], [0.1], 0.0, 0.1, {"v_max": 0.0})


def test_a_perfect_moving_formation_meets_every_half_constraint_with_room():
    """The relative split: robots moving with the root leader have slack alpha h / 2 on
    each follower-follower row (nothing binds); the former absolute split did bind."""
    d = {"name": "line", "duration": 0.5, "dt": 0.001, "c": 0.1,
         "leader": {"pose": [0.0, 0.0, 0.0], "motion": {"kind": "constant", "v": 3.0,
                                                      "omega": 0.0}},
         "followers": [{"name": "F1", "leader": "leader", "pose": [-0.1, 0.5, 0.0],
                        "sigma_d": 0.5, "phi_d": math.pi / 2,
                        "controller": {"kind": "backstepping", "k1": 10.0, "k2": 2.0,
                                       "k3": 1.0}},
                       {"name": "F2", "leader": "F1", "pose": [-0.2, 1.0, 0.0],
                        "sigma_d": 0.5, "phi_d": math.pi / 2,
                        "controller": {"kind": "backstepping", "k1": 10.0, "k2": 2.0,
                                       "k3": 1.0}}],
         "safety": {"d_safe": 0.3, "alpha": 5.0}}
    r = fl.simulate(fl.scenario_from_dict(d), record_every=50)
    for k in range(len(r.t)):
        for n in r.followers:
            assert sf.binding_neighbours(r, n, k, 0.3, 5.0) == ()
    A, b, names = sf.barrier_rows(r, "F2", 0, 0.3, 5.0, labels=True)
    row = names.index("F1")
    h = float(A[row] @ A[row]) / 4 - 0.09
    u = np.array([3.0, 0.0])
    assert A[row] @ u - b[row] == pytest.approx(2.5 * h, rel=1e-9)     # alpha h / 2
    assert A[row] @ u < -2.5 * h            # the absolute split, b = -alpha h / 2, fails
