"""Show sympy results in a notebook in the book's notation.

The chapters 1-3 notebooks display each step of a derivation as ``lhs = expr``.
sympy prints the symbol ``phi`` as ``\\phi``; the book writes the bearing as
``\\varphi``, so :func:`latex` maps one to the other everywhere, and
:func:`show` displays the equation.

Examples
--------
>>> import sympy as sp
>>> phi, sigma = sp.symbols("phi sigma")
>>> latex(sigma * sp.cos(phi))
'\\\\sigma \\\\cos{\\\\left(\\\\varphi \\\\right)}'
>>> equation(r"\\dot\\sigma", -sp.cos(phi))
'\\\\dot\\\\sigma = - \\\\cos{\\\\left(\\\\varphi \\\\right)}'
"""

from __future__ import annotations

import re
from typing import Any

import sympy as sp

__all__ = ["latex", "equation", "show"]

# \phi as a whole command: not the start of a longer one, such as \phantom
_PHI = re.compile(r"\\phi(?![A-Za-z])")


def latex(expr: Any) -> str:
    """LaTeX of a sympy object (or a string, passed through) with ``\\phi`` as ``\\varphi``.

    Parameters
    ----------
    expr : sympy object or str

    Returns
    -------
    str
    """
    text = expr if isinstance(expr, str) else sp.latex(expr)
    return _PHI.sub(r"\\varphi", text)


def equation(lhs: str, expr: Any) -> str:
    """The LaTeX ``lhs = expr`` in the book's notation (see :func:`latex`).

    Parameters
    ----------
    lhs : str
        LaTeX of the left side, for example ``r"\\dot z"``.
    expr : sympy object or str
        The right side.
    """
    return latex(lhs) + " = " + latex(expr)


def show(lhs: str, expr: Any) -> None:
    """Display ``lhs = expr`` as a formula in the notebook's output.

    Parameters
    ----------
    lhs : str
        LaTeX of the left side, for example ``r"\\dot z"``.
    expr : sympy object or str
        The right side (a sympy expression, matrix, or LaTeX text).
    """
    from IPython.display import Math, display

    display(Math(equation(lhs, expr)))
