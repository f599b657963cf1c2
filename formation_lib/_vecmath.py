"""Branch-free ``sin``, ``cos``, ``arctan2``, ``hypot`` and ``wrap`` that LLVM can vectorise.

numba compiles ``np.sin`` and friends to calls of the C library, and a loop with a
call in it is not vectorised (this llvmlite has no vector math library). The
lockstep batch kernel (:mod:`formation_lib._batch_kernel`) steps many batch members
in one loop, so it takes its trigonometry from here instead: polynomials and
selects only, inlined into the loop, each within about one unit in the last place
of the C library's result (the tests measure it). The single-run kernel keeps the C
library: its numbers are those of the book's stored outputs.

Coefficients: fdlibm's ``__kernel_sin``, ``__kernel_cos`` and ``atan`` (Sun
Microsystems, freely redistributable), each on the reduced interval it was fitted
for. :data:`np` is a stand-in for ``numpy`` with these four functions in place of
numpy's, under which :mod:`formation_lib._batch_kernel` recompiles the law
functions. This module is an implementation detail.
"""

from __future__ import annotations

import types

import numpy
from llvmlite import ir
from numba import njit
from numba import types as nbtypes
from numba.extending import intrinsic

# pi/2, pi/4 and pi as sums of doubles (the leading one is the double nearest)
_PIO2_1 = 1.5707963267948966
_PIO2_2 = 6.123233995736766e-17
_PIO2_3 = -1.4973849048591698e-33
_PIO4_HI = 0.7853981633974483
_PIO4_LO = 3.061616997868383e-17
_PI_HI = 3.141592653589793
_PI_LO = 1.2246467991473532e-16
_TWO_OVER_PI = 0.6366197723675814
_ATAN_HALF_HI = 4.63647609000806093515e-01
_ATAN_HALF_LO = 2.26987774529616870924e-17
_TWO_PI = 2.0 * numpy.pi
_INV_TWO_PI = 1.0 / _TWO_PI

_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11
_AT = (3.33333333333329318027e-01, -1.99999999998764832476e-01, 1.42857142725034663711e-01,
       -1.11111104054623557880e-01, 9.09088713343650656196e-02, -7.69187620504482999495e-02,
       6.66107313738753120669e-02, -5.83357013379057348645e-02, 4.97687799461593236017e-02,
       -3.65315727442169155270e-02, 1.62858201153657823623e-02)
_AT0, _AT1, _AT2, _AT3, _AT4, _AT5, _AT6, _AT7, _AT8, _AT9, _AT10 = _AT


@intrinsic
def fma(typingctx, a, b, c):
    """``a b + c`` rounded once (``llvm.fma``: the FMA instruction, or C's ``fma``)."""
    sig = nbtypes.float64(nbtypes.float64, nbtypes.float64, nbtypes.float64)

    def codegen(context, builder, signature, args):
        f64 = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [f64],
                                              ir.FunctionType(f64, [f64, f64, f64]))
        return builder.call(fn, args)

    return sig, codegen


@njit(error_model="numpy", inline="always")
def _reduce(x):
    """``(r, q)``: ``x = r + k pi/2`` with ``|r| <= pi/4`` and ``q = k mod 4`` (float).

    The first FMA is exact (the difference needs no more bits than a double holds
    while ``|k| < 2^30``); the next two add the tail of pi/2.
    """
    k = numpy.floor(x * _TWO_OVER_PI + 0.5)
    r = fma(-k, _PIO2_1, x)
    r = fma(-k, _PIO2_2, r)
    r = fma(-k, _PIO2_3, r)
    return r, k - 4.0 * numpy.floor(0.25 * k)


@njit(error_model="numpy", inline="always")
def _kernel_sin(r):
    z = r * r
    p = _S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))
    return r + z * r * (_S1 + z * p)


@njit(error_model="numpy", inline="always")
def _kernel_cos(r):
    z = r * r
    p = z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + z * p)


@njit(error_model="numpy", inline="always")
def sin(x):
    """``sin(x)``, branch-free."""
    r, q = _reduce(x)
    s = _kernel_sin(r)
    c = _kernel_cos(r)
    odd = (q == 1.0) | (q == 3.0)
    v = c if odd else s
    return -v if q >= 2.0 else v


@njit(error_model="numpy", inline="always")
def cos(x):
    """``cos(x)``, branch-free (with :func:`sin` of the same angle, LLVM shares the work)."""
    r, q = _reduce(x)
    s = _kernel_sin(r)
    c = _kernel_cos(r)
    odd = (q == 1.0) | (q == 3.0)
    v = s if odd else c
    return -v if (q == 1.0) | (q == 2.0) else v


@njit(error_model="numpy", inline="always")
def _atan_ratio(small, big):
    """``atan(small / big)`` for ``0 <= small <= big``, ``big > 0``: fdlibm's reduction of
    ``a = small / big`` to ``|t| < 7/16`` about ``atan(1/2)`` or ``pi/4``, with selects in
    place of its branches and one division.

    fdlibm takes ``t = (a - 1) / (a + 1)`` or ``(2 a - 1) / (2 + a)`` from the rounded
    quotient ``a``: two divisions in a row. Here ``t = (small - big) / (small + big)`` or
    ``(2 small - big) / (2 big + small)``, the same ratio without ``a``'s rounding, and
    the interval of ``a`` is told by ``small`` against ``7/16 big`` and ``11/16 big``
    (near either end both reductions are within fdlibm's range).
    """
    mid = small >= 0.4375 * big
    high = small >= 0.6875 * big
    # one division of selected operands, not one per branch (a select keeps both)
    num = small - big if high else (2.0 * small - big if mid else small)
    den = small + big if high else (2.0 * big + small if mid else big)
    t = num / den
    base_hi = _PIO4_HI if high else (_ATAN_HALF_HI if mid else 0.0)
    base_lo = _PIO4_LO if high else (_ATAN_HALF_LO if mid else 0.0)
    z = t * t
    w = z * z
    s1 = z * (_AT0 + w * (_AT2 + w * (_AT4 + w * (_AT6 + w * (_AT8 + w * _AT10)))))
    s2 = w * (_AT1 + w * (_AT3 + w * (_AT5 + w * (_AT7 + w * _AT9))))
    return base_hi - ((t * (s1 + s2) - base_lo) - t)


@njit(error_model="numpy", inline="always")
def arctan2(y, x):
    """``atan2(y, x)`` in ``[-pi, pi]``, branch-free; ``arctan2(0, 0)`` is 0."""
    ax = abs(x)
    ay = abs(y)
    big = max(ax, ay)
    small = min(ax, ay)
    r = _atan_ratio(small, big if big > 0.0 else 1.0)  # atan of a ratio in [0, 1]
    r = (_PIO2_1 - r) + _PIO2_2 if ay > ax else r
    r = _PI_HI - (r - _PI_LO) if x < 0.0 else r
    return -r if y < 0.0 else r


@njit(error_model="numpy", inline="always")
def hypot(x, y):
    """``sqrt(x^2 + y^2)`` (no overflow guard: the kernel's states stay far below 1e150)."""
    return numpy.sqrt(x * x + y * y)


@njit(error_model="numpy", inline="always")
def wrap(angle):
    """:func:`formation_lib._laws.wrap` (to ``[-pi, pi)``) with ``floor`` and one FMA."""
    a = angle + numpy.pi
    q = numpy.floor(a * _INV_TWO_PI)
    w = fma(-q, _TWO_PI, a) - numpy.pi
    w = w - _TWO_PI if w >= numpy.pi else w
    return w + _TWO_PI if w < -numpy.pi else w


def _numpy_standin() -> types.ModuleType:
    """``numpy`` with this module's ``sin``, ``cos``, ``arctan2`` and ``hypot``."""
    mod = types.ModuleType("numpy_vectorisable")
    mod.__getattr__ = lambda name: getattr(numpy, name)  # every other name (PEP 562)
    mod.sin = sin
    mod.cos = cos
    mod.arctan2 = arctan2
    mod.hypot = hypot
    return mod


#: ``numpy`` for the recompiled law functions (see the module docstring).
np = _numpy_standin()
