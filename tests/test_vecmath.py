"""The lockstep kernel's branch-free trigonometry (formation_lib._vecmath) against the C
library (numpy's sin, cos, arctan2, hypot) in units in the last place of the result."""

from __future__ import annotations

import numpy as np
from numba import njit

from formation_lib import _vecmath as V


@njit
def _evaluate(x, y, out):
    for k in range(x.shape[0]):
        out[0, k] = V.sin(x[k])
        out[1, k] = V.cos(x[k])
        out[2, k] = V.arctan2(y[k], x[k])
        out[3, k] = V.hypot(x[k], y[k])
        out[4, k] = V.wrap(x[k])


def _ulps(got, want):
    return np.abs(got - want) / np.spacing(np.maximum(np.abs(want), np.finfo(float).tiny))


def _inputs(seed):
    rng = np.random.default_rng(seed)
    x = np.concatenate([rng.uniform(-4.0, 4.0, 100_000), rng.uniform(-1e4, 1e4, 50_000),
                        np.arange(-64, 65) * (np.pi / 4), [0.0, -0.0, 1e-300, -1e-300]])
    scale = rng.choice([1e-8, 1.0, 1e8], x.size)
    y = rng.uniform(-4.0, 4.0, x.size) * scale
    return x, y


def test_within_two_ulps_of_the_c_library():
    x, y = _inputs(1)
    out = np.empty((5, x.size))
    _evaluate(x, y, out)
    assert _ulps(out[0], np.sin(x)).max() <= 1.0
    assert _ulps(out[1], np.cos(x)).max() <= 1.0
    assert _ulps(out[2], np.arctan2(y, x)).max() <= 2.0
    assert _ulps(out[3], np.hypot(x, y)).max() <= 1.0


def test_wrap_interval_and_agreement_with_the_law():
    from formation_lib import _laws as law

    x, _ = _inputs(2)
    edges = np.arange(-50, 50) * (2 * np.pi) - np.pi
    x = np.concatenate([x, edges, np.nextafter(edges, np.inf), np.nextafter(edges, -np.inf)])
    out = np.empty((5, x.size))
    _evaluate(x, x, out)
    w = out[4]
    assert np.all((w >= -np.pi) & (w < np.pi))
    want = np.array([law.wrap(v) for v in x])
    # equal up to a turn at the interval's ends and an ulp of the argument elsewhere
    diff = np.abs((w - want + np.pi) % (2 * np.pi) - np.pi)
    assert diff.max() <= 4 * np.spacing(np.abs(x).max() + np.pi)


def test_special_values():
    assert V.arctan2(0.0, 0.0) == 0.0
    assert V.arctan2(0.0, -1.0) == np.pi
    assert V.arctan2(-1.0, 0.0) == -np.pi / 2
    assert np.isnan(V.sin(np.nan)) and np.isnan(V.cos(np.inf))
