"""The recorded closest approach (``min_distance``): a pruned sweep equal to all pairs.

The kernel computes it only at recorded steps, with a sort-and-sweep that skips
pairs whose gap along one axis already exceeds a distance found (issue 12, item
8). The reference here is the plain all-pairs minimum over front points, written
independently with numpy broadcasting.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from formation_lib import _kernel as K
from formation_lib import load_scenario, simulate


def all_pairs(X: np.ndarray, C: np.ndarray) -> np.ndarray:
    fx = X[:, 0] + C * np.cos(X[:, 2])
    fy = X[:, 1] + C * np.sin(X[:, 2])
    d = np.hypot(fx[:, None] - fx[None, :], fy[:, None] - fy[None, :])
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


def sweep(X, C, kind, orders=None):
    n = X.shape[0]
    SIG = np.zeros((n, K.N_SIG))
    if orders is None:
        orders = (np.arange(n, dtype=float), np.arange(n, dtype=float))
    trig = np.stack([np.cos(X[:, 2]), np.sin(X[:, 2])], axis=1)  # as _rhs leaves it
    K._min_distances(X, trig, C, kind, SIG, np.zeros(n), np.zeros(n), *orders)
    return SIG[:, 4]


def layouts():
    rng = np.random.default_rng(20231)
    yield "random", rng.uniform(-50, 50, (300, 3))
    line = np.zeros((200, 3))
    line[:, 1] = rng.permutation(200) * 0.7      # a column along y: every x equal
    yield "column-along-y", line
    grid = np.array([[i, j, 0.0] for i in range(15) for j in range(15)], dtype=float)
    yield "grid", grid[rng.permutation(len(grid))]
    twins = rng.uniform(-5, 5, (40, 3))
    twins[20:] = twins[:20]                        # coincident robots: distance 0
    yield "coincident", twins


@pytest.mark.parametrize("name,X", list(layouts()), ids=lambda v: v if isinstance(v, str) else "")
def test_sweep_equals_all_pairs(name, X):
    rng = np.random.default_rng(7)
    C = rng.uniform(0.0, 0.5, X.shape[0])
    kind = np.full(X.shape[0], K.KIND_BS, dtype=np.int64)
    kind[0] = K.KIND_MOTION
    got = sweep(X, C, kind)
    want = all_pairs(X, C)
    np.testing.assert_allclose(got[1:], want[1:], rtol=1e-12, atol=1e-12)
    assert got[0] == 0.0  # the leader's entry is not the sweep's to fill


def test_kept_orders_give_the_same_answer_after_the_robots_move():
    rng = np.random.default_rng(3)
    X = rng.uniform(-20, 20, (120, 3))
    C = np.full(120, 0.2)
    kind = np.full(120, K.KIND_PID, dtype=np.int64)
    orders = (np.arange(120, dtype=float), np.arange(120, dtype=float))
    for _ in range(5):
        np.testing.assert_allclose(sweep(X, C, kind, orders), all_pairs(X, C), rtol=1e-12)
        X = X + rng.normal(0.0, 3.0, X.shape)       # overtakes included
        assert sorted(orders[0]) == list(range(120))  # still a permutation


def test_a_lone_follower_pair_and_a_single_robot():
    X = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, np.pi / 2]])
    C = np.array([0.0, 0.0])
    kind = np.array([K.KIND_MOTION, K.KIND_ISM], dtype=np.int64)
    assert sweep(X, C, kind)[1] == pytest.approx(5.0, abs=1e-15)
    one = sweep(X[1:], C[1:], kind[1:])
    assert one[0] == np.inf


def test_simulated_min_distance_equals_all_pairs_from_recorded_poses():
    s = load_scenario("analysis-fixed")
    s = dataclasses.replace(s, duration=2.0)
    r = simulate(s, record_every=50)
    C = np.asarray(r.formation.c)
    want = np.array([all_pairs(r.poses[k], C)[1:] for k in range(len(r.t))])
    np.testing.assert_allclose(r.min_distance, want, rtol=1e-12, atol=1e-12)


def filtered(X, C, kind, v, w, i=1, d=0.5, alpha=2.0):
    n = X.shape[0]
    EXT = K.default_ext(C)
    EXT[:, K.X_SAFE_D] = d
    EXT[:, K.X_SAFE_ALPHA] = alpha
    EXT[:, K.X_SAFE_ON] = 1.0
    U = np.zeros((n, 2))
    A = np.empty((K.MAX_CONSTRAINTS, 3))
    b = np.empty(K.MAX_CONSTRAINTS)
    return K._safety_filter(i, X, U, C, EXT, np.zeros((0, 3)), 0, kind, v, w, A, b)


def test_safety_filter_keeps_the_nearest_robots_when_slots_run_out():
    """With more robots than constraint slots, the near robot must still be seen.

    Robot 1 drives at robot ``n - 1``, just ahead of it; every other robot is far
    away, so their barriers are slack and the filter's answer must equal the one
    computed with the two near robots alone.
    """
    n = K.MAX_CONSTRAINTS + 40
    X = np.zeros((n, 3))
    X[2:, 0] = 1000.0 + 10.0 * np.arange(n - 2)
    X[2:, 1] = 500.0
    X[1] = (0.0, 0.0, 0.0)
    X[n - 1] = (0.8, 0.0, 0.0)
    C = np.full(n, 0.1)
    kind = np.full(n, K.KIND_BS, dtype=np.int64)
    kind[0] = K.KIND_MOTION
    X[0] = (-1000.0, -1000.0, 0.0)
    v, w, changed = filtered(X, C, kind, 2.0, 0.0)
    assert changed, "the filter ignored the only robot in the way"
    near = [0, 1, n - 1]
    v2, w2, changed2 = filtered(X[near], C[near], kind[near], 2.0, 0.0)
    assert changed2
    assert (v, w) == pytest.approx((v2, w2), rel=1e-9, abs=1e-12)
    assert v < 2.0
