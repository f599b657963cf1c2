"""The notebooks' ``show``: sympy LaTeX in the book's notation."""

from __future__ import annotations

import sympy as sp

from formation_lib.interactive import symbolic_display as sd


def test_phi_becomes_varphi_everywhere_and_nothing_else_changes():
    phi, phi_d, sigma = sp.symbols("phi phi_d sigma")
    text = sd.latex(sp.Matrix([sigma * sp.cos(phi), sp.sin(phi_d - phi)]))
    assert r"\phi" not in text
    assert text.count(r"\varphi") == 3
    assert sd.latex(r"\phantom{x} \phi_{d}") == r"\phantom{x} \varphi_{d}"
    assert sd.latex(r"\varphi") == r"\varphi"          # already the book's symbol


def test_equation_and_show(capsys):
    from IPython.display import Math
    phi = sp.Symbol("phi")
    assert sd.equation(r"\dot\phi", -phi) == r"\dot\varphi = - \varphi"
    shown = []
    import IPython.display as ipd
    original = ipd.display
    ipd.display = shown.append
    try:
        sd.show("x", phi)
    finally:
        ipd.display = original
    assert isinstance(shown[0], Math) and shown[0].data == r"x = \varphi"
