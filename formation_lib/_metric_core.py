"""The per-sample core of :mod:`formation_lib.metrics`, in numba-style Python.

One definition for the package and the book's in-browser engine: :mod:`.metrics`
calls these functions, and ``tools/jsgen.py`` translates them to
``book/_static/live/engine/metrics.gen.mjs``. Sums are numpy's pairwise summation
(:func:`pairwise_sum`, what ``np.add.reduce`` does on float64), so a trapezoid here
is ``np.trapezoid`` to the last bit and the engine sums in the same order.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit

from ._jitcache import prepare_cache

prepare_cache(Path(__file__))

#: Bands of :func:`band`: the tolerance relative to the desired value, to the initial
#: error, or in the error's own unit.
MODE_DESIRED = 0
MODE_INITIAL = 1
MODE_ABSOLUTE = 2
#: A desired bearing within this much (rad) of a multiple of 2 pi is straight ahead.
ANGLE_EPS = 1e-12
#: The convergence band of thesis Table 4.1, +-0.66 % (dimensionless).
DEFAULT_TOLERANCE = 0.0066
#: Smallest increment a chattering count keeps: relative to max |w|, and absolute (w's unit).
REL_THRESHOLD = 1e-6
ABS_THRESHOLD = 1e-9


@njit(cache=True, error_model="numpy", fastmath=False)
def block_sum(a, start, n):
    """numpy's sum of at most 128 values: eight running lanes, then the rest in order."""
    if n < 8:
        if n == 0:
            return 0.0
        res = a[start]  # numpy starts from -0.0: the same sum for any n > 0
        for i in range(1, n):
            res += a[start + i]
        return res
    r0 = a[start]
    r1 = a[start + 1]
    r2 = a[start + 2]
    r3 = a[start + 3]
    r4 = a[start + 4]
    r5 = a[start + 5]
    r6 = a[start + 6]
    r7 = a[start + 7]
    i = 8
    end = n - n % 8  # hoisted: the engine's translation of % is a call, not an operator
    while i < end:
        r0 += a[start + i]
        r1 += a[start + i + 1]
        r2 += a[start + i + 2]
        r3 += a[start + i + 3]
        r4 += a[start + i + 4]
        r5 += a[start + i + 5]
        r6 += a[start + i + 6]
        r7 += a[start + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[start + i]
        i += 1
    return res


@njit(cache=True, error_model="numpy", fastmath=False)
def pairwise_sum(a, start, n):
    """Sum of ``a[start:start + n]`` in numpy's pairwise order.

    numpy halves a sum of more than 128 values (the first half a multiple of 8) until
    the blocks of :func:`block_sum`; this walks the same tree with a stack, since numba
    cannot cache a recursive function.
    """
    if n <= 128:
        return block_sum(a, start, n)
    starts = np.zeros(64)  # a tree of depth log2(n / 128) < 64 for any array
    sizes = np.zeros(64)
    lefts = np.zeros(64)
    states = np.zeros(64)  # 0: go left, 1: left summed (go right), 2: both summed
    depth = 0
    starts[0] = start
    sizes[0] = n
    ret = 0.0
    while depth >= 0:
        s = int(starts[depth])
        m = int(sizes[depth])
        h = m // 2
        h -= h % 8
        if m <= 128:
            ret = block_sum(a, s, m)
            depth -= 1
        elif states[depth] == 0:
            states[depth] = 1
            depth += 1
            starts[depth] = s
            sizes[depth] = h
            states[depth] = 0
        elif states[depth] == 1:
            lefts[depth] = ret
            states[depth] = 2
            depth += 1
            starts[depth] = s + h
            sizes[depth] = m - h
            states[depth] = 0
        else:
            ret = lefts[depth] + ret
            depth -= 1
    return ret


@njit(cache=True, error_model="numpy", fastmath=False)
def trapezoid(y, t):
    """``np.trapezoid(y, t)``: the pairwise sum of ``(t[i+1] - t[i]) (y[i+1] + y[i]) / 2``."""
    n = t.shape[0]
    if n <= 1:
        return 0.0
    terms = np.empty(n - 1)
    for i in range(n - 1):
        terms[i] = (t[i + 1] - t[i]) * (y[i + 1] + y[i]) / 2.0
    return pairwise_sum(terms, 0, n - 1)


@njit(cache=True, error_model="numpy", fastmath=False)
def error_indices(t, e, terms, out):
    """ISE, ITSE, IAE and ITAE of ``e(t)`` into ``out[0:4]``, in one pass over the samples.

    Each is :func:`trapezoid` of ``e e``, ``t e e``, ``|e|`` and ``t |e|`` to the last bit
    (the same products in the same order, the same pairwise sums): the in-browser engine
    computes a panel's metrics with it, where four trapezoids and their integrands were
    eight arrays allocated per error signal. ``terms`` is scratch of at least
    ``4 (N - 1)`` values, so that a caller reuses one buffer for every signal; ``t`` (s)
    and ``e`` have ``N`` samples, the indices the units of ``e^2 s``, ``e^2 s^2``,
    ``e s`` and ``e s^2``.
    """
    n = t.shape[0]
    for k in range(4):
        out[k] = 0.0
    if n <= 1:
        return
    m = n - 1
    for i in range(m):
        h = t[i + 1] - t[i]
        a = e[i]
        b = e[i + 1]
        terms[i] = h * (b * b + a * a) / 2.0
        terms[m + i] = h * (t[i + 1] * b * b + t[i] * a * a) / 2.0
        terms[2 * m + i] = h * (abs(b) + abs(a)) / 2.0
        terms[3 * m + i] = h * (t[i + 1] * abs(b) + t[i] * abs(a)) / 2.0
    for k in range(4):
        out[k] = pairwise_sum(terms, k * m, m)


@njit(cache=True, error_model="numpy", fastmath=False)
def band(mode, tol, desired, e0):
    """Half-width of the convergence band: ``tol |desired|``, ``tol |e(0)|`` or ``tol``."""
    if mode == MODE_DESIRED:
        return tol * abs(desired)
    if mode == MODE_INITIAL:
        return tol * abs(e0)
    return tol


@njit(cache=True, error_model="numpy", fastmath=False)
def entry_index(e, width):
    """First sample after which ``|e| <= width`` to the end: -1 if the last is outside.

    An empty band (``width == 0``) holds only an error that is zero at every sample.
    """
    n = e.shape[0]
    if width == 0.0:
        for i in range(n):
            if e[i] != 0.0:
                return -1
        return 0
    for i in range(n - 1, -1, -1):
        if abs(e[i]) > width:
            return i + 1 if i < n - 1 else -1
    return 0


@njit(cache=True, error_model="numpy", fastmath=False)
def peak_abs(a):
    """``max |a|`` (``-inf`` for no samples)."""
    out = -np.inf
    for i in range(a.shape[0]):
        out = max(out, abs(a[i]))
    return out


@njit(cache=True, error_model="numpy", fastmath=False)
def total_variation(w):
    """``sum |w[k+1] - w[k]|``, pairwise-summed as ``np.sum``."""
    n = w.shape[0]
    if n < 2:
        return 0.0
    steps = np.empty(n - 1)
    for i in range(n - 1):
        steps[i] = abs(w[i + 1] - w[i])
    return pairwise_sum(steps, 0, n - 1)


@njit(cache=True, error_model="numpy", fastmath=False)
def reversals(w, threshold):
    """Sign changes between consecutive increments of ``w`` larger than ``threshold``."""
    count = 0
    last = 0.0
    for i in range(w.shape[0] - 1):
        d = w[i + 1] - w[i]
        if abs(d) > threshold:
            s = np.sign(d)
            if last != 0.0 and s != last:
                count += 1
            last = s
    return count


@njit(cache=True, error_model="numpy", fastmath=False)
def bearing_reference(phi_d):
    """The representative of a bearing in ``[0, 2 pi)``; 0 within ANGLE_EPS of 2 pi k (rad)."""
    ref = phi_d % (2.0 * np.pi)
    if ref < ANGLE_EPS or 2.0 * np.pi - ref < ANGLE_EPS:
        return 0.0
    return ref
