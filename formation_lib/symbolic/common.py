"""Generic symbolic tools of chapter 3: the special functions ``sig`` and ``sat``,
:func:`numeric` (lambdify with them), the Routh-Hurwitz test, small simplifiers.

They know nothing about formations; :mod:`~formation_lib.symbolic.ism`,
:mod:`~formation_lib.symbolic.pid` and :mod:`~formation_lib.symbolic.backstepping`
build on them.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from . import models as M

__all__ = ["sig", "sat", "numeric", "RouthResult", "routh_hurwitz", "free_symbols"]


class sig(sp.Function):
    """Signed power ``sig(e, r) = sign(e) |e|^r``.

    This is what the thesis' ``e^{q/p}`` must mean for a negative error: with
    ``q`` and ``p`` odd, the real ``p``-th root of ``e^q``. ``sig(e, 1) = e``.
    """

    nargs = 2

    @classmethod
    def eval(cls, e, r):
        """sympy's automatic simplification: ``sig(e, 1) = e``, ``sig(0, r) = 0``.

        Parameters
        ----------
        e : sympy expression
            The error (any unit: ``sig`` keeps it).
        r : sympy expression
            The exponent (dimensionless), ``q/p`` in the thesis.
        """
        if r == 1:
            return e
        if e.is_zero:
            return sp.Integer(0)
        return None

    def fdiff(self, argindex=1):
        e, r = self.args
        if argindex == 1:
            return r * sp.Abs(e) ** (r - 1)
        raise sp.ArgumentIndexError(self, argindex)

    def _eval_rewrite_as_Abs(self, e, r, **kwargs):
        return sp.sign(e) * sp.Abs(e) ** r

    def _latex(self, printer):
        e, r = self.args
        return r"\lceil " + printer._print(e) + r" \rfloor^{" + printer._print(r) + "}"


class sat(sp.Function):
    """Unit saturation ``sat(x) = x`` for ``|x| <= 1``, ``sign(x)`` otherwise (3.19).

    The thesis' ``sat(S)`` is ``sat(S / epsilon)`` in this notation.
    """

    nargs = 1

    @classmethod
    def eval(cls, x):
        if x.is_number:
            return sp.Max(-1, sp.Min(1, x))
        return None

    def _eval_rewrite_as_Piecewise(self, x, **kwargs):
        return sp.Piecewise((-1, x < -1), (1, x > 1), (x, True))

    def _latex(self, printer):
        return r"\operatorname{sat}\left(" + printer._print(self.args[0]) + r"\right)"


def _np_sig(e, r):
    return np.sign(e) * np.abs(e) ** r


def _np_sat(x):
    return np.clip(x, -1.0, 1.0)


def numeric(args: Sequence, expr):
    """``sympy.lambdify`` that knows :class:`sig` and :class:`sat` (numpy, vectorised).

    Parameters
    ----------
    args : sequence of Symbol
        Arguments of the returned function, in order.
    expr : Expr or Matrix
        What to evaluate.
    """
    return sp.lambdify(list(args), expr, modules=[{"sig": _np_sig, "sat": _np_sat}, "numpy"])


def _simplify(expr):
    if isinstance(expr, sp.MatrixBase):
        return sp.ImmutableMatrix(expr.applyfunc(_simplify))
    return sp.simplify(expr)


def _trig(expr):
    return M.trig_simplify(expr)


# the models' mixin: every matrix field stored as an ``ImmutableMatrix`` (results are cached)
_Frozen = M._Immutable


# ============================================================================ sliding mode


def _factor_list(poly, s) -> tuple:
    const, facs = sp.factor_list(sp.expand(poly), s)
    out = []
    for f, mult in facs:
        out.extend([sp.expand(f)] * mult)
    out.sort(key=lambda f: (sp.degree(f, s), sp.count_ops(f)))
    if const != 1 and out:
        out[0] = sp.expand(const * out[0])
    return tuple(out)


@dataclass(frozen=True)
class RouthResult:
    """Routh array of a real polynomial and the Routh-Hurwitz conditions.

    Attributes
    ----------
    polynomial : Expr
    s : Symbol
    coefficients : tuple
        ``a_n, ..., a_0``.
    array : tuple of tuple
        The Routh array, rows ``s^n`` to ``s^0``.
    first_column : tuple
        Its first column (simplified).
    conditions : tuple
        ``entry > 0`` (entry divided by the leading coefficient's sign when that is
        known), one per row: all hold iff every root has a negative real part.
    special : str
        ``""``, or a note when a zero appeared in the first column (replaced by
        ``eps -> 0+``) or a whole row vanished (roots symmetric about the origin: not
        asymptotically stable).
    """

    polynomial: sp.Expr
    s: sp.Symbol
    coefficients: tuple
    array: tuple
    first_column: tuple
    conditions: tuple
    special: str = ""

    def is_stable(self, values: dict | None = None) -> bool:
        """Evaluate the conditions at ``values`` (all symbols must be given)."""
        vals = values or {}
        out = True
        for cond in self.conditions:
            val = sp.sympify(cond).subs(vals)
            if val not in (sp.true, sp.false):
                val = bool(sp.N(val))
            out = out and bool(val)
        return out


def _obviously_positive(expr) -> bool:
    """True if ``expr`` is a polynomial with positive coefficients that cannot vanish.

    That is: nonnegative symbols, every coefficient positive, and either a positive
    constant term or only strictly positive symbols.
    """
    expr = sp.expand(expr)
    if expr.is_number:
        return bool(expr > 0)
    syms = sorted(expr.free_symbols, key=lambda x: x.name)
    if not all(x.is_nonnegative for x in syms):
        return False
    try:
        poly = sp.Poly(expr, *syms)
    except sp.PolynomialError:
        return False
    if not all(cf > 0 for cf in poly.coeffs()):
        return False
    return poly.coeff_monomial(1) > 0 or all(x.is_positive for x in syms)


def _positivity(x):
    """``x > 0`` written without positive denominators (or True/False for numbers)."""
    x = sp.factor(sp.cancel(x))
    if x.is_number:
        return sp.true if bool(x > 0) else sp.false
    num, den = sp.fraction(sp.together(x))
    if _obviously_positive(den):
        if _obviously_positive(num):
            return sp.true
        return sp.expand(num) > 0
    if _obviously_positive(num):
        return sp.expand(den) > 0
    return x > 0


def routh_hurwitz(poly, s) -> RouthResult:
    """Routh array, first column and stability conditions of ``poly`` in ``s``.

    Works with symbolic coefficients. A zero first-column entry is replaced by a
    positive ``eps`` and the limit ``eps -> 0+`` taken; a vanishing row is replaced
    by the derivative of the auxiliary polynomial (and flagged in ``special``).

    Parameters
    ----------
    poly : Expr
        A polynomial in ``s`` of degree >= 1.
    s : Symbol

    Examples
    --------
    >>> import sympy as sp
    >>> s, a = sp.symbols("s a")
    >>> routh_hurwitz(s**3 + 2*s**2 + 3*s + a, s).first_column
    (1, 2, -(a - 6)/2, a)
    """
    P = sp.Poly(sp.expand(poly), s)
    coeffs = [sp.simplify(x) for x in P.all_coeffs()]
    n = P.degree()
    if n < 1:
        raise ValueError(f"poly must have degree >= 1 in {s}, got {poly!r}")
    width = n // 2 + 1
    row0 = coeffs[0::2] + [sp.Integer(0)] * (width - len(coeffs[0::2]))
    row1 = coeffs[1::2] + [sp.Integer(0)] * (width - len(coeffs[1::2]))
    rows = [row0, row1]
    eps = sp.Symbol("eps", positive=True)
    special = []
    used_eps = False
    for i in range(2, n + 1):
        prev, prev2 = rows[-1], rows[-2]
        if all(sp.simplify(x) == 0 for x in prev):
            order = n - (i - 1)
            aux = [prev2[j] * (order + 1 - 2 * j) for j in range(width)]  # d/ds of aux poly
            rows[-1] = [sp.simplify(x) for x in aux]
            prev = rows[-1]
            special.append(f"row s^{order} vanished: roots symmetric about the origin")
        if sp.simplify(prev[0]) == 0:
            prev = [eps] + prev[1:]
            rows[-1] = prev
            used_eps = True
            special.append("zero in the first column replaced by eps -> 0+")
        new = []
        for j in range(width):
            a = prev2[j + 1] if j + 1 < width else 0
            b = prev[j + 1] if j + 1 < width else 0
            new.append(sp.cancel((prev[0] * a - prev2[0] * b) / prev[0]))
        rows.append(new)
    first = []
    for row in rows:
        x = sp.factor(sp.cancel(row[0]))
        if used_eps:
            x = sp.limit(x, eps, 0, "+")
        first.append(x)
    lead_sign = sp.sign(coeffs[0]) if coeffs[0].is_number else 1
    conditions = tuple(_positivity(lead_sign * x) for x in first)
    if any("vanished" in m for m in special):
        conditions = conditions + (sp.false,)
    return RouthResult(sp.expand(poly), s, tuple(coeffs), tuple(tuple(r) for r in rows),
                       tuple(first), conditions, "; ".join(special))


def free_symbols(exprs: Iterable) -> list:
    """Sorted free symbols of a collection of expressions (by name)."""
    out = set()
    for e in exprs:
        out |= sp.sympify(e).free_symbols
    return sorted(out, key=lambda x: x.name)


