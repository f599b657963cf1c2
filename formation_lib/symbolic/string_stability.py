"""String stability of a leader-follower link: the transfer from the leader's turn rate
to the follower's, derived twice.

A follower that keeps its slot exactly (no error) under a law that feeds the leader's
motion forward (backstepping, the corrected PID) turns at the rate its slot needs. Near
the straight-line formation (every heading 0, speed ``v``) that rate is the output of a
linear link ``omega_f = G(s) omega_l`` with

.. math:: G(s) = \\frac{v + \\sigma_d\\cos\\varphi_d\\, s}{v + c\\, s},

derived here in two independent ways:

1. **kinematics**: the follower's front point ``y_f = y_a + c sin theta_f`` must move
   with the slot ``y_d = y_l + sigma_d sin(theta_l + phi_d)`` (lateral coordinates, leader
   axle ``y_l``, follower axle ``y_a``); linearised and Laplace-transformed;
2. **zero dynamics**: with no error, the backstepping law (thesis (3.40)) leaves the
   heading difference ``alpha = theta_l - theta_f`` to
   ``alpha' = omega_l - (v_l sin alpha + sigma_d omega_l cos(phi_d + alpha)) / c``;
   linearised at ``alpha = 0``, ``omega_l = 0``, with ``omega_f = omega_l - alpha'``.

``G(0) = 1``: a steady turn passes unchanged. ``G(inf) = g = sigma_d cos phi_d / c``:
only transients are amplified. ``|G(j w)|^2 = (v^2 + a^2 w^2) / (v^2 + c^2 w^2)`` is
monotone between its two ends, so

.. math:: \\|G\\|_\\infty = \\max(1, |g|) \\le 1 \\iff |\\sigma_d\\cos\\varphi_d| \\le c,

the link is string stable iff its slot lies no more than ``c`` ahead of or behind its
leader's axle, along the leader's heading.

Examples
--------
>>> from formation_lib.symbolic.string_stability import link_transfer
>>> lt = link_transfer()
>>> lt.G
(a*s + v)/(c*s + v)
>>> lt.residual
0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from ..errors import ParameterError

__all__ = ["LinkTransfer", "link_transfer", "link_gain", "hinf_norm", "magnitude",
           "chain_step_response"]


@dataclass(frozen=True)
class LinkTransfer:
    """The link ``omega_l -> omega_f`` near the straight-line formation.

    Attributes
    ----------
    s, v, c, sigma_d, phi_d, a, w : Symbol
        Laplace variable, speed (m/s), front-point offset (m), slot, ``a = sigma_d cos
        phi_d`` (m), frequency (rad/s).
    G : Expr
        In ``s``, ``v``, ``c`` and ``a``, from the kinematic derivation.
    G_zero_dynamics : Expr
        The same from the backstepping law's zero dynamics.
    residual : Expr
        ``G - G_zero_dynamics``, simplified: 0.
    dc_gain, hf_gain : Expr
        ``G(0)`` (= 1) and ``lim G(s), s -> oo`` (= a / c).
    magnitude_squared : Expr
        ``|G(j w)|^2``.
    magnitude_slope : Expr
        ``d |G(j w)|^2 / d w``: its sign is that of ``a^2 - c^2`` for ``w > 0``, so the
        magnitude is monotone and its supremum is one of its ends.
    """

    s: sp.Symbol
    v: sp.Symbol
    c: sp.Symbol
    sigma_d: sp.Symbol
    phi_d: sp.Symbol
    a: sp.Symbol
    w: sp.Symbol
    G: sp.Expr
    G_zero_dynamics: sp.Expr
    residual: sp.Expr
    dc_gain: sp.Expr
    hf_gain: sp.Expr
    magnitude_squared: sp.Expr
    magnitude_slope: sp.Expr


@cache
def link_transfer() -> LinkTransfer:
    """Derive ``G(s)`` by kinematics and by the zero dynamics (see the module docstring)."""
    s = sp.Symbol("s")
    w = sp.Symbol("w", real=True)
    t = sp.Symbol("t", real=True)
    v, c = sp.symbols("v c", positive=True)
    sigma_d, phi_d, a, eps = sp.symbols("sigma_d phi_d a epsilon", real=True)
    # 1. kinematics. Headings eps * theta(t), eps -> 0; both axles move at v sin(heading).
    th_l, th_f = sp.Function("theta_l")(t), sp.Function("theta_f")(t)
    slot_rate = v * sp.sin(eps * th_l) + sp.diff(sigma_d * sp.sin(phi_d + eps * th_l), t)
    front_rate = v * sp.sin(eps * th_f) + sp.diff(c * sp.sin(eps * th_f), t)

    def first_order(e):
        return sp.diff(e, eps).subs(eps, 0)

    Th_l, Th_f = sp.symbols("Theta_l Theta_f")          # Laplace transforms (zero start)
    laplace = {sp.Derivative(th_l, t): s * Th_l, sp.Derivative(th_f, t): s * Th_f}
    tracking = (first_order(front_rate) - first_order(slot_rate)).subs(laplace)
    tracking = tracking.subs({th_l: Th_l, th_f: Th_f})
    theta_f = sp.solve(sp.Eq(tracking, 0), Th_f)[0]
    G = sp.simplify((s * theta_f / (s * Th_l)).subs(sp.cos(phi_d), a / sigma_d))
    # 2. zero dynamics of the backstepping law (thesis (3.40) with zero errors)
    alpha, omega_l = sp.symbols("alpha omega_l")
    alpha_rate = omega_l - (v * sp.sin(alpha) + sigma_d * omega_l * sp.cos(phi_d + alpha)) / c
    A = sp.diff(alpha_rate, alpha).subs({alpha: 0, omega_l: 0})
    B = sp.diff(alpha_rate, omega_l).subs({alpha: 0, omega_l: 0})
    alpha_over_omega = B / (s - A)                          # alpha = B omega_l / (s - A)
    G_zd = sp.simplify((1 - s * alpha_over_omega).subs(sp.cos(phi_d), a / sigma_d))
    residual = sp.simplify(G - G_zd)
    mag2 = sp.simplify(sp.expand(G.subs(s, sp.I * w) * G.subs(s, -sp.I * w)))
    slope = sp.factor(sp.diff(mag2, w))
    return LinkTransfer(s, v, c, sigma_d, phi_d, a, w, G, G_zd, residual,
                        sp.simplify(G.subs(s, 0)), sp.limit(G, s, sp.oo), mag2, slope)


def _check(sigma_d: float, phi_d: float, c: float, v: float | None = None) -> None:
    for name, x in (("sigma_d", sigma_d), ("phi_d", phi_d), ("c", c)):
        if not math.isfinite(x):
            raise ParameterError(f"{name} must be finite, got {x!r}")
    if c <= 0:
        raise ParameterError(f"c must be > 0 m, got {c!r}")
    if v is not None and not (math.isfinite(v) and v > 0):
        raise ParameterError(f"v must be > 0 m/s (the linearisation is about forward motion), "
                             f"got {v!r}")


def link_gain(sigma_d: float, phi_d: float, c: float) -> float:
    """``g = sigma_d cos(phi_d) / c``, the link's high-frequency gain.

    Parameters
    ----------
    sigma_d : float
        Desired separation (m) of each link, > 0.
    phi_d : float
        Desired bearing (rad).
    c : float
        Front-point offset (m), > 0.
    """
    _check(sigma_d, phi_d, c)
    return sigma_d * math.cos(phi_d) / c


def hinf_norm(sigma_d: float, phi_d: float, c: float) -> float:
    """``||G||_inf = max(1, |g|)``: at most 1 iff the link is string stable.

    Parameters
    ----------
    sigma_d : float
        Desired separation (m) of each link, > 0.
    phi_d : float
        Desired bearing (rad).
    c : float
        Front-point offset (m), > 0.
    """
    return max(1.0, abs(link_gain(sigma_d, phi_d, c)))


def magnitude(omega, sigma_d: float, phi_d: float, c: float, v: float) -> np.ndarray:
    """``|G(j omega)|`` at frequencies ``omega`` (rad/s), speed ``v`` (m/s).

    Parameters
    ----------
    omega : array_like
        Frequencies (rad/s).
    sigma_d : float
        Desired separation (m) of each link, > 0.
    phi_d : float
        Desired bearing (rad).
    c : float
        Front-point offset (m), > 0.
    v : float
        Speed (m/s) of the straight-line formation, > 0.
    """
    _check(sigma_d, phi_d, c, v)
    w = np.asarray(omega, dtype=float)
    a = sigma_d * math.cos(phi_d)
    return np.sqrt((v ** 2 + (a * w) ** 2) / (v ** 2 + (c * w) ** 2))


def chain_step_response(t, n_links: int, sigma_d: float, phi_d: float, c: float, v: float,
                        omega_step: float = 1.0) -> np.ndarray:
    """Linear prediction of ``omega`` down a chain of ``n_links`` equal links after the
    head leader's turn rate steps to ``omega_step`` at ``t = 0``: shape ``(len(t), n_links)``.

    ``G(s)^k / s`` inverted exactly: ``G = g + (1 - g) v / (v + c s)``, so every power is
    a sum of Erlang terms in ``tau = c / v``.

    Parameters
    ----------
    t : array_like
        Times (s) after the step.
    n_links : int
        Links in the chain (a count), >= 1.
    sigma_d : float
        Desired separation (m) of each link, > 0.
    phi_d : float
        Desired bearing (rad).
    c : float
        Front-point offset (m), > 0.
    v : float
        Speed (m/s) of the straight-line formation, > 0.
    omega_step : float
        Size of the head leader's turn-rate step (rad/s).
    """
    _check(sigma_d, phi_d, c, v)
    if isinstance(n_links, bool) or not isinstance(n_links, int) or n_links < 1:
        raise ParameterError(f"n_links must be an integer >= 1, got {n_links!r}")
    t = np.asarray(t, dtype=float)
    g = link_gain(sigma_d, phi_d, c)
    x = t * v / c                       # time in units of tau
    out = np.empty((len(t), n_links))
    # step response of (v/(v + c s))^m: 1 - exp(-x) sum_{j<m} x^j / j!
    partial = np.zeros((n_links + 1, len(t)))
    term = np.exp(-x)
    acc = np.zeros_like(x)
    for m in range(1, n_links + 1):
        acc = acc + term
        partial[m] = 1.0 - acc
        term = term * x / m
    partial[0] = 1.0
    for k in range(1, n_links + 1):
        total = np.zeros_like(x)
        for m in range(k + 1):
            total += math.comb(k, m) * g ** (k - m) * (1.0 - g) ** m * partial[m]
        out[:, k - 1] = omega_step * total
    return out
