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

the *energy* (L2 -> L2) gain: no transient of the turn rate gains energy through the link
iff its slot lies no more than ``c`` ahead of or behind its leader's axle. That is not a
statement about *peaks*. The peak (L_inf -> L_inf) gain of a link is the L1 norm of its
impulse response ``h(t) = g delta(t) + (1 - g)(v/c) exp(-v t / c)``,

.. math:: \\|h\\|_1 = |g| + |1 - g| \\le 1 \\iff 0 \\le g \\le 1,

so the peak of no bounded input grows through the link iff its slot lies on its leader's
axle or ahead of it by at most ``c`` (:func:`impulse_response`, :func:`peak_gain`,
:func:`string_stability`). A column slot lies behind its leader (``g < 0``), so no
column is peak string stable (:func:`column_string_stability`).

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
           "chain_step_response", "ImpulseResponse", "impulse_response", "peak_gain",
           "chain_coefficients", "chain_peak_gain", "chain_worst_input", "chain_response",
           "chain_pulse_response", "StringStability", "string_stability",
           "ColumnStringStability", "column_string_stability"]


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
    g = link_gain(sigma_d, phi_d, c)
    return omega_step * _chain_step(np.asarray(t, dtype=float), [g] * n_links, c / v)


@dataclass(frozen=True)
class ImpulseResponse:
    """The link's impulse response and its L1 norm, derived in sympy.

    Attributes
    ----------
    t, g, tau : Symbol
        Time (s), the high-frequency gain ``g`` and ``tau = c / v`` (s).
    G : Expr
        ``G(s) = (1 + g tau s) / (1 + tau s)``, :attr:`LinkTransfer.G` divided by ``v``.
    delta_weight : Expr
        ``G(inf) = g``: the weight of ``delta(t)`` in the impulse response.
    smooth : Expr
        The rest, ``(1 - g) exp(-t / tau) / tau`` for ``t > 0``.
    laplace_residual : Expr
        ``L{smooth} + delta_weight - G``, simplified: 0 (the inverse checked forwards).
    l1_norm : Expr
        ``|g| + integral_0^oo |smooth| dt = |g| + |1 - g|``: the peak (L_inf -> L_inf)
        gain of the link.
    """

    t: sp.Symbol
    g: sp.Symbol
    tau: sp.Symbol
    G: sp.Expr
    delta_weight: sp.Expr
    smooth: sp.Expr
    laplace_residual: sp.Expr
    l1_norm: sp.Expr


@cache
def impulse_response() -> ImpulseResponse:
    """Invert ``G(s)`` to its impulse response and integrate its absolute value."""
    lt = link_transfer()
    t = sp.Symbol("t", positive=True)
    g = sp.Symbol("g", real=True)
    tau = sp.Symbol("tau", positive=True)
    # a = g c and v = c / tau turn G into a function of g and tau s only
    G = sp.simplify(lt.G.subs({lt.a: g * lt.c, lt.v: lt.c / tau}))
    delta_weight = sp.limit(G, lt.s, sp.oo)
    smooth = sp.simplify(sp.inverse_laplace_transform(sp.simplify(G - delta_weight), lt.s, t))
    residual = sp.simplify(sp.laplace_transform(smooth, t, lt.s, noconds=True)
                           + delta_weight - G)
    l1 = sp.simplify(sp.Abs(delta_weight) + sp.integrate(sp.Abs(smooth), (t, 0, sp.oo)))
    return ImpulseResponse(t, g, tau, G, delta_weight, smooth, residual, l1)


def peak_gain(sigma_d: float, phi_d: float, c: float) -> float:
    """``|g| + |1 - g|``, the link's peak (L_inf -> L_inf) gain: the largest ratio of the
    follower's peak turn rate to the leader's over all bounded leader turn rates.

    It is 1 iff ``0 <= g <= 1`` (the slot on the leader's axle or at most ``c`` ahead of
    it, along the leader's heading), and ``1 + 2 |g|`` for ``g < 0``.

    Parameters
    ----------
    sigma_d : float
        Desired separation (m).
    phi_d : float
        Desired bearing (rad).
    c : float
        Front-point offset (m), > 0.
    """
    g = link_gain(sigma_d, phi_d, c)
    return abs(g) + abs(1.0 - g)


def _gains(gains) -> np.ndarray:
    gs = np.atleast_1d(np.asarray(gains, dtype=float))
    if gs.ndim != 1 or len(gs) < 1 or not np.all(np.isfinite(gs)):
        raise ParameterError(f"gains must be a non-empty sequence of finite link gains g, "
                             f"got {gains!r}")
    return gs


def chain_coefficients(gains) -> np.ndarray:
    """Coefficients ``b_m`` of ``prod_k (g_k + (1 - g_k) P) = sum_m b_m P^m`` with
    ``P = 1 / (1 + tau s)``: the cascade of links with high-frequency gains ``gains``."""
    b = np.array([1.0])
    for g in _gains(gains):
        b = np.convolve(b, [g, 1.0 - g])
    return b


def _smooth_roots(b: np.ndarray) -> np.ndarray:
    """Positive roots of ``sum_{m>=1} b_m x^(m-1) / (m-1)!``, where the smooth part of the
    cascade's impulse response (``e^-x`` times that polynomial) changes sign."""
    poly = np.array([b[m] / math.factorial(m - 1) for m in range(1, len(b))])
    nz = np.flatnonzero(np.abs(poly) > 1e-300)
    if len(nz) < 2:
        return np.empty(0)
    roots = np.roots(poly[: nz[-1] + 1][::-1])
    real = roots[np.abs(roots.imag) <= 1e-9 * (1.0 + np.abs(roots))].real
    # a root of even multiplicity touches zero without a sign change: harmless in the sum
    return np.sort(real[real > 0])


def _erlang_integral(b: np.ndarray, x0: float, x1: float) -> float:
    """``integral_x0^x1 sum_{m>=1} b_m x^(m-1) e^-x / (m-1)! dx`` in closed form."""
    from scipy.special import gammaincc
    total = 0.0
    for m in range(1, len(b)):
        upper = 0.0 if math.isinf(x1) else gammaincc(m, x1)
        total += b[m] * (gammaincc(m, x0) - upper)
    return float(total)


def chain_peak_gain(gains) -> float:
    """Peak (L_inf -> L_inf) gain of a cascade of links: the L1 norm of its impulse response
    ``b_0 delta(t) + sum_m b_m Erlang_m(t)``, computed in closed form between the sign
    changes of the smooth part. It depends on the gains only (not on ``v`` or ``c``)."""
    b = chain_coefficients(gains)
    edges = [0.0, *_smooth_roots(b), math.inf]
    return abs(b[0]) + sum(abs(_erlang_integral(b, lo, hi)) for lo, hi in zip(edges, edges[1:]))


def chain_worst_input(gains, c: float, v: float, t_end: float):
    """The input bounded by 1 whose output of the cascade just after ``t_end`` (s) reaches
    the cascade's peak gain (up to the tail ``exp(-v t_end / c)``): ``u(t_end - lag) =
    sign h(lag)``, a leader turn rate that switches sign at the right moments.

    Parameters
    ----------
    gains : sequence of float
        Each link's gain g (dimensionless), head first.
    c : float
        Front-point offset (m), > 0.
    v : float
        Speed along the column (m/s), > 0.
    t_end : float
        The instant the output peaks (s), > 0.

    Returns
    -------
    switch_times : ndarray
        Times (s) at which ``u`` changes sign, increasing, all in ``(0, t_end]``.
    u0 : float
        ``u`` at ``t = 0`` (``+1`` or ``-1``).
    """
    _check(0.0, 0.0, c, v)
    if not (math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"t_end must be > 0 s, got {t_end!r}")
    b = chain_coefficients(gains)
    tau = c / v
    roots = _smooth_roots(b) * tau                         # lags where h changes sign
    edges = [0.0, *roots[roots < t_end], t_end]
    signs = [math.copysign(1.0, _smooth_value(b, 0.5 * (lo + hi) / tau))
             for lo, hi in zip(edges, edges[1:])]
    # (lag at the interval's start, sign on it); the delta at lag 0 comes first
    pieces = [(0.0, math.copysign(1.0, b[0]) if b[0] != 0 else signs[0])]
    pieces += list(zip(edges[:-1], signs))
    times, current = [], pieces[-1][1]
    for k in range(len(pieces) - 1, 0, -1):
        # the input on lag interval k-1 precedes (in time) a switch at t_end - lag_k
        nxt = pieces[k - 1][1]
        if nxt != current:
            times.append(t_end - pieces[k][0])
            current = nxt
    return np.array(times), float(pieces[-1][1])


def _smooth_value(b: np.ndarray, x: float) -> float:
    return float(sum(b[m] * x ** (m - 1) / math.factorial(m - 1) for m in range(1, len(b)))
                 * math.exp(-x))


def _chain_step(t: np.ndarray, gains, tau: float) -> np.ndarray:
    """Unit-step response of every cascade ``G_1 ... G_k``, shape ``(len(t), n)``; zero
    for ``t < 0``."""
    gs = _gains(gains)
    n = len(gs)
    x = np.maximum(t, 0.0) / tau
    partial = np.zeros((n + 1, len(t)))
    partial[0] = 1.0
    term = np.exp(-x)
    acc = np.zeros_like(x)
    for m in range(1, n + 1):
        acc = acc + term
        partial[m] = 1.0 - acc            # step response of P^m
        term = term * x / m
    out = np.empty((len(t), n))
    for k in range(1, n + 1):
        b = chain_coefficients(gs[:k])
        out[:, k - 1] = b @ partial[: k + 1]
    out[t < 0] = 0.0
    return out


def chain_response(t, gains, c: float, v: float, switch_times, u0: float = 1.0
                   ) -> np.ndarray:
    """Exact linear response of every follower's turn rate down a chain of links with gains
    ``gains`` to a leader turn rate that starts at ``u0`` and changes sign at each of
    ``switch_times`` (s): shape ``(len(t), len(gains))``."""
    _check(0.0, 0.0, c, v)
    t = np.asarray(t, dtype=float)
    out = u0 * _chain_step(t, gains, c / v)
    for ts in np.asarray(switch_times, dtype=float).ravel():
        u0 = -u0
        out += 2.0 * u0 * _chain_step(t - ts, gains, c / v)
    return out


def chain_pulse_response(t, gains, c: float, v: float, duration: float,
                         amplitude: float = 1.0) -> np.ndarray:
    """Exact linear response down a chain to a leader turn-rate pulse of ``amplitude``
    (rad/s) from ``t = 0`` to ``duration`` (s): shape ``(len(t), len(gains))``."""
    _check(0.0, 0.0, c, v)
    if not (math.isfinite(duration) and duration > 0):
        raise ParameterError(f"duration must be > 0 s, got {duration!r}")
    t = np.asarray(t, dtype=float)
    return amplitude * (_chain_step(t, gains, c / v) - _chain_step(t - duration, gains, c / v))


@dataclass(frozen=True)
class StringStability:
    """Both notions of string stability for one link, with the numbers they rest on.

    Attributes
    ----------
    g : float
        ``sigma_d cos(phi_d) / c``.
    hinf : float
        ``||G||_inf = max(1, |g|)``, the energy (L2 -> L2) gain.
    peak : float
        ``|g| + |1 - g|``, the peak (L_inf -> L_inf) gain.
    energy_stable : bool
        ``hinf <= 1``: ``|sigma_d cos phi_d| <= c``.
    peak_stable : bool
        ``peak <= 1``: ``0 <= sigma_d cos phi_d <= c``.
    """

    g: float
    hinf: float
    peak: float
    energy_stable: bool
    peak_stable: bool


def string_stability(sigma_d: float, phi_d: float, c: float, tol: float = 1e-12
                     ) -> StringStability:
    """Both verdicts for a link; ``tol`` absorbs the rounding of ``cos`` at the boundary
    (a slot exactly ``c`` ahead, or exactly on the axle).

    Parameters
    ----------
    sigma_d : float
        Desired separation (m).
    phi_d : float
        Desired bearing (rad).
    c : float
        Front-point offset (m), > 0.
    tol : float, optional
        Slack of the boundary comparisons (dimensionless, on the link gain g).
    """
    g = link_gain(sigma_d, phi_d, c)
    hinf = max(1.0, abs(g))
    peak = abs(g) + abs(1.0 - g)
    return StringStability(g, hinf, peak, bool(hinf <= 1.0 + tol), bool(peak <= 1.0 + tol))


@dataclass(frozen=True)
class ColumnStringStability:
    """The verdicts for a column, each follower behind the one ahead.

    Attributes
    ----------
    spacing, c : float
        Front-point spacing and offset (m).
    gains : ndarray
        ``g`` of every link: ``-s / c`` for the first (its slot ``s`` behind the leader's
        axle), ``-(s - c) / c`` for the others.
    energy_stable : bool
        Every link has ``||G||_inf <= 1``.
    peak_stable : bool
        Every link has peak gain 1: never for a column, since the first slot lies behind
        its leader's axle (``g_1 < 0``).
    peak_gains : ndarray
        Each link's ``|g| + |1 - g|``.
    cascade_peak_gain : float
        :func:`chain_peak_gain` of the whole column.
    """

    spacing: float
    c: float
    gains: np.ndarray
    energy_stable: bool
    peak_stable: bool
    peak_gains: np.ndarray
    cascade_peak_gain: float


def column_string_stability(n_links: int, spacing: float, c: float
                            ) -> ColumnStringStability:
    """Both verdicts for an ``n_links`` column at front-point ``spacing`` (m).

    Parameters
    ----------
    n_links : int
        Links in the column (a count), >= 1.
    spacing : float
        Front-point spacing between neighbours (m), > 0.
    c : float
        Front-point offset (m), > 0.
    """
    if isinstance(n_links, bool) or not isinstance(n_links, int) or n_links < 1:
        raise ParameterError(f"n_links must be an integer >= 1, got {n_links!r}")
    if not (math.isfinite(spacing) and spacing > 0):
        raise ParameterError(f"spacing must be > 0 m, got {spacing!r}")
    _check(0.0, 0.0, c)
    gains = np.array([-spacing / c] + [-(spacing - c) / c] * (n_links - 1))
    verdicts = [string_stability(abs(a * c), 0.0 if a >= 0 else math.pi, c) for a in gains]
    return ColumnStringStability(spacing, c, gains, all(x.energy_stable for x in verdicts),
                                 all(x.peak_stable for x in verdicts),
                                 np.array([x.peak for x in verdicts]), chain_peak_gain(gains))
