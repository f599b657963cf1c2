"""Integral (terminal) sliding mode (thesis (3.13)-(3.28)): derivation, Lyapunov
function, finite time and the printed gain matrix."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from . import models as M

__all__ = [
    "ISMDerivation", "ism_derivation", "ISMLyapunov", "ism_lyapunov", "ISMFiniteTime",
    "ism_finite_time", "ISMGainMatrix", "ism_gain_matrix", "ISMGainBounds", "ism_gain_bounds",
    "ISMLayerLinearisation", "ism_layer_linearisation", "ISMLayerRegion", "ism_layer_region",
]
from .common import (
    _Frozen,
    _simplify,
    sat,
    sig,
)


@dataclass(frozen=True)
class ISMDerivation(_Frozen):
    """The integral (terminal) sliding-mode law (3.13)-(3.20), step by step.

    Attributes
    ----------
    beta1, beta2 : Symbol
        Surface weights (3.13), > 0 (the library uses ``beta1 = 1``, ``beta2 = lambda``).
    r : Symbol
        ``q / p``.
    k, epsilon : Symbol
        Switching gain and boundary-layer width.
    sigma, phi, gamma, c : Symbol
    e : Matrix (2, 1)
        ``(e_sigma, e_phi) = z_d - z`` (symbols).
    I : Matrix (2, 1)
        ``(I_sigma, I_phi)``, the integrals of ``sig(e, r)`` (symbols).
    z_d_dot : Matrix (2, 1)
        ``(sigma_d_dot, phi_d_dot)`` (symbols; zero in the thesis' runs).
    u_f, u_l : Matrix (2, 1)
        ``(v_f, omega_f)``, ``(v_l, omega_l)``.
    F, F_inv, L : Matrix (2, 2)
        The model (2.14) (from :func:`~formation_lib.symbolic.models.separation_bearing_model`).
    F_inv_printed : Matrix (2, 2)
        (3.17) as printed.
    F_inv_residual : Matrix (2, 2)
        (3.17) minus ``F^{-1}``: zero.
    S : Matrix (2, 1)
        (3.13): ``beta1 e + beta2 I``.
    S_symbols : Matrix (2, 1)
        Symbols ``(S_sigma, S_phi)`` standing for ``S`` inside ``sat``, so that the
        closed loop reads in ``S``.
    e_dot : Matrix (2, 1)
        ``z_d_dot - (F u_f + L u_l)``.
    S_dot : Matrix (2, 1)
        (3.14): ``beta1 e_dot + beta2 sig(e, r)``, for an arbitrary ``u_f``.
    u_eq_printed : Matrix (2, 1)
        (3.16): ``F^{-1} (z_d_dot + beta2/beta1 sig(e, r))``.
    S_dot_under_printed_u_eq : Matrix (2, 1)
        ``S_dot`` under (3.16): ``-beta1 L u_l``, not zero: (3.16) is the equivalent
        control only when the leader stands still.
    u_eq : Matrix (2, 1)
        The equivalent control of the model, ``F^{-1} (z_d_dot - L u_l + beta2/beta1 sig)``.
    S_dot_under_u_eq : Matrix (2, 1)
        Zero.
    switching : Matrix (2, 1)
        ``(sat(S_sigma / epsilon), sat(S_phi / epsilon))`` in ``S_symbols``.
    K : Matrix (2, 2)
        ``diag(k, k)`` (the library's gain matrix).
    u_sw : Matrix (2, 1)
        (3.18) with ``K``.
    u : Matrix (2, 1)
        (3.20): ``u_eq_printed + u_sw``.
    S_dot_closed : Matrix (2, 1)
        ``S_dot`` under (3.20): ``-beta1 (K sat(S / epsilon) + L u_l)``.
    S_layer : Matrix (2, 1)
        The equilibrium of ``S_dot_closed`` inside the boundary layer
        (``sat(x) = x``): ``-epsilon L u_l / k``. It lies inside the layer iff
        ``|(L u_l)_i| < k``.
    """

    beta1: sp.Symbol
    beta2: sp.Symbol
    r: sp.Symbol
    k: sp.Symbol
    epsilon: sp.Symbol
    sigma: sp.Symbol
    phi: sp.Symbol
    gamma: sp.Symbol
    c: sp.Symbol
    e: sp.Matrix
    I: sp.Matrix
    z_d_dot: sp.Matrix
    u_f: sp.Matrix
    u_l: sp.Matrix
    F: sp.Matrix
    F_inv: sp.Matrix
    L: sp.Matrix
    F_inv_printed: sp.Matrix
    F_inv_residual: sp.Matrix
    S: sp.Matrix
    S_symbols: sp.Matrix
    e_dot: sp.Matrix
    S_dot: sp.Matrix
    u_eq_printed: sp.Matrix
    S_dot_under_printed_u_eq: sp.Matrix
    u_eq: sp.Matrix
    S_dot_under_u_eq: sp.Matrix
    switching: sp.Matrix
    K: sp.Matrix
    u_sw: sp.Matrix
    u: sp.Matrix
    S_dot_closed: sp.Matrix
    S_layer: sp.Matrix

    @property
    def library_substitutions(self) -> dict:
        """``{beta1: 1, beta2: lambda, sigma_d_dot: 0, phi_d_dot: 0}``: the library's law."""
        lam = sp.Symbol("lambda", positive=True)
        return {self.beta1: 1, self.beta2: lam, self.z_d_dot[0]: 0, self.z_d_dot[1]: 0}


def _ism_symbols():
    beta1, beta2 = sp.symbols("beta_1 beta_2", positive=True)
    r = sp.Symbol("r", positive=True)
    k, eps = sp.symbols("k epsilon", positive=True)
    e = sp.Matrix(sp.symbols("e_sigma e_phi", real=True))
    I = sp.Matrix(sp.symbols("I_sigma I_phi", real=True))
    zdd = sp.Matrix(sp.symbols("sigmadot_d phidot_d", real=True))
    return beta1, beta2, r, k, eps, e, I, zdd


@cache
def ism_derivation() -> ISMDerivation:
    """Derive the ISM law (3.13)-(3.20) and its closed loop from the model (2.14)."""
    sb = M.separation_bearing_model()
    fs = sb.symbols
    beta1, beta2, r, k, eps, e, I, zdd = _ism_symbols()
    F, F_inv, L = sp.Matrix(sb.F), sp.Matrix(sb.F_inv), sp.Matrix(sb.L)
    u_f, u_l = sb.follower.u, sb.leader.u
    sg = e.applyfunc(lambda x: sig(x, r))
    S = beta1 * e + beta2 * I
    e_dot = zdd - (F * u_f + L * u_l)
    S_dot = beta1 * e_dot + beta2 * sg

    FFi = _simplify(F * F_inv)  # the identity

    def closed(w):
        """S_dot under u_f = F^{-1} w (F F^{-1} simplified once)."""
        return sp.ImmutableMatrix(sp.expand(beta1 * (zdd - FFi * w - L * u_l) + beta2 * sg))

    w_eq_printed = zdd + beta2 / beta1 * sg
    w_eq = zdd - L * u_l + beta2 / beta1 * sg
    u_eq_printed = F_inv * w_eq_printed
    u_eq = F_inv * w_eq
    Ssym = sp.Matrix(sp.symbols("S_sigma S_phi", real=True))
    sw = Ssym.applyfunc(lambda x: sat(x / eps))
    K = sp.diag(k, k)
    u_sw = F_inv * K * sw
    u = u_eq_printed + u_sw
    S_closed = closed(w_eq_printed + K * sw)
    # inside the layer: sat(x) = x
    lin = -beta1 * (K * Ssym / eps + L * u_l)
    sol = sp.solve(list(lin), list(Ssym), dict=True)[0]
    S_layer = sp.Matrix([sp.simplify(sol[Ssym[0]]), sp.simplify(sol[Ssym[1]])])
    F_inv_printed = sp.Matrix([[sp.cos(fs.gamma), -fs.sigma * sp.sin(fs.gamma)],
                               [sp.sin(fs.gamma) / sb.c, fs.sigma * sp.cos(fs.gamma) / sb.c]])
    return ISMDerivation(
        beta1, beta2, r, k, eps, fs.sigma, fs.phi, fs.gamma, sb.c, e, I, zdd, u_f, u_l, F, F_inv,
        L, F_inv_printed, _simplify(F_inv_printed - F_inv), S, Ssym, e_dot, S_dot, u_eq_printed,
        sp.factor(closed(w_eq_printed)), u_eq, closed(w_eq), sw, K, u_sw, u, S_closed, S_layer)


@dataclass(frozen=True)
class ISMLyapunov(_Frozen):
    """The Lyapunov argument (3.21)-(3.26) and what it needs.

    Attributes
    ----------
    S : Matrix (2, 1)
        Symbols ``(S_sigma, S_phi)``.
    V : Expr
        (3.21): ``S^T S / 2``.
    V_dot : Expr
        ``S^T S_dot`` along the closed loop (``beta1 = 1``):
        ``-k S^T sat(S / epsilon) - S^T L u_l``.
    V_dot_outside : Expr
        ``V_dot`` outside the boundary layer (``sat = sign``):
        ``-k (|S_sigma| + |S_phi|) - S^T L u_l``.
    V_dot_inside : Expr
        Inside the layer: ``-k |S|^2 / epsilon - S^T L u_l``.
    V_dot_printed : Expr
        (3.26): ``-k ||S||`` (Euclidean norm).
    V_dot_residual : Expr
        ``V_dot_outside - V_dot_printed``; with ``u_l = 0`` it is
        ``-k (|S_sigma| + |S_phi| - ||S||) <= 0``: (3.26) names the wrong norm and
        drops the leader term.
    channel_rate : Matrix (2, 1)
        ``S_i S_i_dot`` outside the layer: ``-k |S_i| - S_i (L u_l)_i``.
    channel_margin : Matrix (2, 1)
        ``k - |(L u_l)_i|``: if positive along the run, ``S_i S_i_dot <= -margin |S_i|``
        and ``|S_i|`` reaches the layer within ``|S_i(0)| / margin`` and stays in it.
    leader_term : Matrix (2, 1)
        ``L u_l``.
    """

    S: sp.Matrix
    V: sp.Expr
    V_dot: sp.Expr
    V_dot_outside: sp.Expr
    V_dot_inside: sp.Expr
    V_dot_printed: sp.Expr
    V_dot_residual: sp.Expr
    channel_rate: sp.Matrix
    channel_margin: sp.Matrix
    leader_term: sp.Matrix


@cache
def ism_lyapunov() -> ISMLyapunov:
    """Redo the stability argument (3.21)-(3.26) with the leader term kept."""
    d = ism_derivation()
    Ssym = sp.Matrix(sp.symbols("S_sigma S_phi", real=True))
    Lu = sp.Matrix(d.L * d.u_l)
    V = (Ssym.T * Ssym)[0] / 2
    sw = Ssym.applyfunc(lambda x: sat(x / d.epsilon))
    S_dot = -(d.K * sw + Lu)
    V_dot = sp.expand((Ssym.T * S_dot)[0])
    outside = sp.expand((Ssym.T * (-(d.K * Ssym.applyfunc(sp.sign) + Lu)))[0])
    outside = sp.expand(outside.subs({Ssym[0] * sp.sign(Ssym[0]): sp.Abs(Ssym[0]),
                                      Ssym[1] * sp.sign(Ssym[1]): sp.Abs(Ssym[1])}))
    inside = sp.expand((Ssym.T * (-(d.K * Ssym / d.epsilon + Lu)))[0])
    printed = -d.k * sp.sqrt(Ssym[0] ** 2 + Ssym[1] ** 2)
    chan = sp.Matrix([sp.expand(-d.k * sp.Abs(Ssym[i]) - Ssym[i] * Lu[i]) for i in range(2)])
    margin = sp.Matrix([d.k - sp.Abs(Lu[i]) for i in range(2)])
    return ISMLyapunov(Ssym, V, V_dot, outside, inside, printed, sp.expand(outside - printed),
                       chan, margin, Lu)


@dataclass(frozen=True)
class ISMFiniteTime(_Frozen):
    """Convergence on the surface: (3.27) and the finite time (3.28).

    Attributes
    ----------
    lam : Symbol
        ``beta2 / beta1`` (1/s).
    r : Symbol
        ``q / p``, here ``0 < r < 1``.
    t, e0 : Symbol
        Time and ``e(0) > 0`` (the case ``e(0) < 0`` is its mirror image).
    rate : Expr
        (3.27) on ``e > 0``: ``-lam e^r``.
    solution : Expr
        ``e(t) = (e0^{1-r} - lam (1-r) t)^{1/(1-r)}`` until it reaches 0.
    solution_residual : Expr
        ``d solution/dt - rate(solution)``: zero.
    t_fin : Expr
        The time at which ``solution`` reaches 0.
    t_fin_printed : Expr
        (3.28) read as ``|e0|^{1-q/p} / ((beta2/beta1)(1 - q/p))``.
    t_fin_residual : Expr
        Zero.

    Notes
    -----
    :meth:`quadrature` gives ``int_0^{e0} de / (lam e^r)`` for a given ``r``: finite
    for ``r < 1`` (``q < p``), infinite for ``r >= 1``. For ``q = p`` (allowed by the
    printed ``p >= q``) the error decays exponentially and never reaches 0.
    """

    lam: sp.Symbol
    r: sp.Symbol
    t: sp.Symbol
    e0: sp.Symbol
    rate: sp.Expr
    solution: sp.Expr
    solution_residual: sp.Expr
    t_fin: sp.Expr
    t_fin_printed: sp.Expr
    t_fin_residual: sp.Expr

    def quadrature(self, r_value) -> sp.Expr:
        """``int_0^{e0} de / (lam e^r)`` at ``r = r_value`` (a number or rational)."""
        x = sp.Symbol("x", positive=True)
        return sp.integrate(1 / (self.lam * x ** sp.nsimplify(r_value)), (x, 0, self.e0))


@cache
def ism_finite_time() -> ISMFiniteTime:
    """Solve ``e_dot = -lambda e^{q/p}`` (3.27) and recover (3.28)."""
    lam = sp.Symbol("lambda", positive=True)
    r = sp.Symbol("r", positive=True)
    t = sp.Symbol("t", nonnegative=True)
    e0 = sp.Symbol("e_0", positive=True)
    A = sp.Symbol("A", positive=True)  # e0^(1-r) - lam (1-r) t > 0 before reaching
    sol = (e0 ** (1 - r) - lam * (1 - r) * t) ** (1 / (1 - r))
    sol_A = A ** (1 / (1 - r))
    res = sp.simplify(sp.powdenest(sp.diff(sol_A, A) * (-lam * (1 - r)) + lam * sol_A ** r,
                                   force=True))
    t_fin = sp.solve(sp.Eq(e0 ** (1 - r) - lam * (1 - r) * t, 0), t)[0]
    printed = sp.Abs(e0) ** (1 - r) / (lam * (1 - r))
    return ISMFiniteTime(lam, r, t, e0, -lam * e0 ** r, sol, res, t_fin, printed,
                         sp.simplify(printed - t_fin))


@dataclass(frozen=True)
class ISMGainMatrix(_Frozen):
    """The switching-gain matrix printed after (3.18), ``[[k1, 0], [k2, 0]]``.

    Attributes
    ----------
    K_printed : Matrix (2, 2)
    det : Expr
        ``det K_printed = 0``.
    rank : int
        1.
    switching_printed : Matrix (2, 1)
        ``K_printed sat(S / epsilon) = (k1 sat(S_sigma/eps), k2 sat(S_sigma/eps))``:
        ``S_phi`` does not appear.
    S_dot_closed : Matrix (2, 1)
        The closed loop with ``K_printed`` (``beta1 = 1``).
    bearing_self_feedback : Expr
        ``d S_phi_dot / d S_phi = 0``: nothing drives ``S_phi`` back.
    bearing_drift : Expr
        ``S_phi_dot`` once ``S_sigma`` has settled in its layer
        (``sat(S_sigma/eps) = -(L u_l)_1 / k1``): ``(k2/k1)(L u_l)_1 - (L u_l)_2``.
    bearing_offset : Expr
        The bearing error that drift leaves (``e_phi_dot + lambda e_phi = S_phi_dot``
        for ``q = p``): ``bearing_drift / lambda``, evaluated at the current ``sigma``,
        ``phi``; a steady state solves ``e_phi = bearing_offset(phi_d - e_phi)``.
    """

    k1: sp.Symbol
    k2: sp.Symbol
    K_printed: sp.Matrix
    det: sp.Expr
    rank: int
    switching_printed: sp.Matrix
    S_dot_closed: sp.Matrix
    bearing_self_feedback: sp.Expr
    bearing_drift: sp.Expr
    bearing_offset: sp.Expr


@cache
def ism_gain_matrix() -> ISMGainMatrix:
    """What the printed gain matrix ``[[k1, 0], [k2, 0]]`` does to the closed loop."""
    d = ism_derivation()
    k1, k2 = sp.symbols("k_1 k_2", positive=True)
    lam = sp.Symbol("lambda", positive=True)
    Kp = sp.Matrix([[k1, 0], [k2, 0]])
    Ssym = sp.Matrix(sp.symbols("S_sigma S_phi", real=True))
    sw = Ssym.applyfunc(lambda x: sat(x / d.epsilon))
    Lu = d.L * d.u_l
    S_closed = -(Kp * sw + Lu)
    drift = sp.simplify(S_closed[1].subs(sat(Ssym[0] / d.epsilon), -Lu[0] / k1))
    return ISMGainMatrix(k1, k2, Kp, Kp.det(), Kp.rank(), Kp * sw, S_closed,
                         sp.diff(S_closed[1], Ssym[1]), drift, drift / lam)


# ============================================================================ PID




@dataclass(frozen=True)
class ISMGainBounds(_Frozen):
    """Switching gains that dominate the leader term, chosen before the run.

    With bounds ``|v_l| <= v_max`` and ``|omega_l| <= omega_max`` on the leader's
    inputs and a lower bound ``sigma >= sigma_min`` on the separation,

    * separation channel: ``|(L u_l)_sigma| = |v_l cos(phi)| <= v_max``;
    * bearing channel: ``|(L u_l)_phi| = |v_l sin(phi) / sigma - omega_l|
      <= v_max / sigma_min + omega_max``.

    ``sigma_min`` itself follows from the separation channel (ISM with ``q = p``
    and the integral started at zero): if ``k > v_max`` then ``|S_sigma|`` never
    exceeds ``max(|S_sigma(0)|, epsilon) = max(|e_sigma(0)|, epsilon)``; the
    integral obeys ``I_dot = S - lambda I``, so ``|lambda I| <= max |S|`` and
    ``|e_sigma| = |S_sigma - lambda I_sigma| <= 2 max(|e_sigma(0)|, epsilon)``.

    Attributes
    ----------
    v_max, omega_max, sigma_min, e0, epsilon : Symbol
    separation_term, bearing_term : Expr
        ``(L u_l)_sigma`` and ``(L u_l)_phi``.
    separation_bound, bearing_bound : Expr
        ``v_max`` and ``v_max / sigma_min + omega_max``.
    sigma_min_bound : Expr
        ``sigma_d - 2 max(|e0|, epsilon)``, a lower bound of ``sigma`` along the run
        when ``k > v_max`` (``e0 = e_sigma(0)``).
    """

    v_max: sp.Symbol
    omega_max: sp.Symbol
    sigma_min: sp.Symbol
    e0: sp.Symbol
    epsilon: sp.Symbol
    separation_term: sp.Expr
    bearing_term: sp.Expr
    separation_bound: sp.Expr
    bearing_bound: sp.Expr
    sigma_min_bound: sp.Expr


@cache
def ism_gain_bounds() -> ISMGainBounds:
    """Gain bounds in advance for the two channels of the ISM (see the class)."""
    d = ism_derivation()
    Lu = sp.Matrix(d.L * d.u_l)
    v_max, w_max, s_min = sp.symbols("v_max omega_max sigma_min", positive=True)
    e0 = sp.Symbol("e_0", real=True)
    sigma_d = M.formation_symbols().sigma_d
    return ISMGainBounds(v_max, w_max, s_min, e0, d.epsilon, Lu[0], Lu[1], v_max,
                         v_max / s_min + w_max,
                         sigma_d - 2 * sp.Max(sp.Abs(e0), d.epsilon))


@dataclass(frozen=True)
class ISMLayerLinearisation(_Frozen):
    """The ISM closed loop inside the boundary layer, linearised at the formation.

    Inside the layer ``sat(S / epsilon) = S / epsilon``; with ``q = p``,
    ``beta1 = 1``, ``beta2 = lambda`` the states ``(S_sigma, S_phi, I_sigma, I_phi)``
    obey ``S_dot = -(k / epsilon) S - L(sigma, phi) u_l`` and
    ``I_dot = e = S - lambda I``, with ``z = z_d - e``. For a leader with constant
    inputs this is an autonomous system. Its equilibrium has ``e = 0`` (from
    ``I_dot = 0``) and ``S = -epsilon L(sigma_d, phi_d) u_l / k``; if the Jacobian
    ``A`` there is Hurwitz the equilibrium is locally exponentially stable
    (Lyapunov's indirect method), so ``e -> 0`` from nearby states: a conclusion
    that does not assume ``S_dot -> 0``. It is local; :func:`ism_layer_region`
    gives the explicit region.

    Attributes
    ----------
    lam : Symbol
    states : tuple of Symbol
    rhs : Matrix (4, 1)
    equilibrium : dict
    A : Matrix (4, 4)
        ``[[-(k/epsilon) I + G, -lambda G], [I, -lambda I]]`` with
        ``G = d(L u_l)/dz`` at the formation.
    G : Matrix (2, 2)
    """

    lam: sp.Symbol
    states: tuple
    rhs: sp.Matrix
    equilibrium: dict
    A: sp.Matrix
    G: sp.Matrix


@cache
def ism_layer_linearisation() -> ISMLayerLinearisation:
    """Linearise the in-layer ISM closed loop at the formation (see the class)."""
    d = ism_derivation()
    fs = M.formation_symbols()
    lam = sp.Symbol("lambda", positive=True)
    S = sp.Matrix(sp.symbols("S_sigma S_phi", real=True))
    I = sp.Matrix(d.I)
    e = S - lam * I
    z_of_e = {d.sigma: fs.sigma_d - e[0], d.phi: fs.phi_d - e[1]}
    Lu = sp.Matrix(d.L * d.u_l)
    rhs = sp.Matrix([*(-(d.k / d.epsilon) * S - Lu.subs(z_of_e, simultaneous=True)), *e])
    states = (*S, *I)
    at_formation = {d.sigma: fs.sigma_d, d.phi: fs.phi_d}
    S_eq = -d.epsilon * Lu.subs(at_formation) / d.k
    eq = {S[0]: S_eq[0], S[1]: S_eq[1], I[0]: S_eq[0] / lam, I[1]: S_eq[1] / lam}
    residual = _simplify(rhs.subs(eq))
    if residual != sp.zeros(4, 1):  # pragma: no cover - a derivation check
        raise AssertionError("the in-layer equilibrium is not e = 0")
    A = _simplify(rhs.jacobian(list(states)).subs(eq))
    G = _simplify(Lu.jacobian([d.sigma, d.phi]).subs(at_formation))
    return ISMLayerLinearisation(lam, states, rhs, eq, A, G)


@dataclass(frozen=True)
class ISMLayerRegion(_Frozen):
    """Convergence inside the boundary layer from every state the gain bounds allow.

    Inside the layer (``q = p``, ``beta1 = 1``, a leader with constant inputs) take
    the error ``e`` and ``w = S_dot`` as states. Differentiating the in-layer loop
    of :func:`ism_layer_linearisation` along itself (``z_dot = -e_dot``) gives,
    exactly, ``e_dot = w - lambda e`` and
    ``w_dot = -(k / epsilon) w + G(z) w - lambda G(z) e`` with
    ``G(z) = d(L u_l)/dz`` at the current ``z``, not only at the formation. With
    ``||G(z)|| <= g`` along the run, ``V = |e|^2 / 2 + mu |w|^2 / 2`` has
    ``V_dot <= -[|e|, |w|] Q [|e|, |w|]^T`` with
    ``Q = [[lambda, -(1 + mu lambda g)/2], [-(1 + mu lambda g)/2, mu (k/epsilon - g)]]``.
    At ``mu = 1 / (lambda g)``, ``det Q = (k/epsilon - 2 g) / g``: ``Q`` is positive
    definite, and ``e, w -> 0`` exponentially, iff ``k / epsilon > 2 g``. Since
    ``||G||_F^2 = v_l^2 (sin^2 phi (1 + sigma^-4) + cos^2 phi / sigma^2)``, the bound
    ``g = v_max sqrt(1 + sigma_min^-4)`` holds wherever ``sigma >= sigma_min``, which
    :class:`ISMGainBounds` guarantees for the whole run.

    Attributes
    ----------
    e, w : Matrix (2, 1)
        Symbols of the error and of ``S_dot``.
    e_dot, w_dot : Matrix (2, 1)
        The in-layer dynamics in ``(e, w)``.
    chain_residual : Matrix (2, 1)
        ``w_dot`` differentiated from the ``(S, I)`` loop minus ``w_dot`` above; zero.
    G : Matrix (2, 2)
        ``d(L u_l)/dz`` at ``(sigma, phi)``.
    frobenius_squared, frobenius_residual : Expr
        ``||G||_F^2`` and its difference from the closed form above (zero).
    g, mu, v_max, sigma_min : Symbol
    g_bound : Expr
        ``v_max sqrt(1 + sigma_min^-4)``.
    V_dot : Expr
        ``V_dot`` along ``(e_dot, w_dot)`` (exact, with ``G`` kept).
    Q_det_residual : Expr
        ``det Q`` at ``mu = 1/(lambda g)`` minus ``(k/epsilon - 2 g)/g``; zero.
    condition : Relational
        ``k / epsilon > 2 g``.
    """

    e: sp.Matrix
    w: sp.Matrix
    e_dot: sp.Matrix
    w_dot: sp.Matrix
    chain_residual: sp.Matrix
    G: sp.Matrix
    frobenius_squared: sp.Expr
    frobenius_residual: sp.Expr
    g: sp.Symbol
    mu: sp.Symbol
    v_max: sp.Symbol
    sigma_min: sp.Symbol
    g_bound: sp.Expr
    V_dot: sp.Expr
    Q_det_residual: sp.Expr
    condition: sp.Expr


@cache
def ism_layer_region() -> ISMLayerRegion:
    """The in-layer ISM loop in ``(e, S_dot)`` and its Lyapunov bound (see the class)."""
    d = ism_derivation()
    lay = ism_layer_linearisation()
    lam = lay.lam
    S = sp.Matrix(lay.states[:2])
    I = sp.Matrix(lay.states[2:])
    x = list(lay.states)
    e_SI = S - lam * I
    w_SI = sp.Matrix(lay.rhs[:2])
    # derivatives along the (S, I) loop, by the chain rule
    e_dot_SI = e_SI.jacobian(x) * lay.rhs
    w_dot_SI = w_SI.jacobian(x) * lay.rhs
    Lu = sp.Matrix(d.L * d.u_l)
    G = _simplify(Lu.jacobian([d.sigma, d.phi]))
    fs = M.formation_symbols()
    z_of_e = {d.sigma: fs.sigma_d - e_SI[0], d.phi: fs.phi_d - e_SI[1]}
    G_SI = G.subs(z_of_e, simultaneous=True)
    w_dot_claimed = -(d.k / d.epsilon) * w_SI + G_SI * w_SI - lam * G_SI * e_SI
    if _simplify(e_dot_SI - (w_SI - lam * e_SI)) != sp.zeros(2, 1):  # pragma: no cover
        raise AssertionError("e_dot is not w - lambda e")
    chain_residual = _simplify(sp.expand(w_dot_SI - w_dot_claimed))
    e = sp.Matrix(sp.symbols("e_sigma e_phi", real=True))
    w = sp.Matrix(sp.symbols("w_sigma w_phi", real=True))
    e_dot = w - lam * e
    w_dot = -(d.k / d.epsilon) * w + G * w - lam * G * e
    frob = _simplify(sum(gij ** 2 for gij in G))
    vl = d.u_l[0]
    closed = vl ** 2 * (sp.sin(d.phi) ** 2 * (1 + d.sigma ** -4) + sp.cos(d.phi) ** 2
                        / d.sigma ** 2)
    frob_res = _simplify(frob - closed)
    g, mu = sp.symbols("g mu", positive=True)
    v_max, sigma_min = sp.symbols("v_max sigma_min", positive=True)
    V_dot = sp.expand((e.T * e_dot)[0] + mu * (w.T * w_dot)[0])
    b = (1 + mu * lam * g) / 2
    Q = sp.Matrix([[lam, -b], [-b, mu * (d.k / d.epsilon - g)]])
    det_res = _simplify(Q.det().subs(mu, 1 / (lam * g)) - (d.k / d.epsilon - 2 * g) / g)
    return ISMLayerRegion(e, w, e_dot, w_dot, chain_residual, G, frob, frob_res, g, mu, v_max,
                          sigma_min, v_max * sp.sqrt(1 + sigma_min ** -4), V_dot, det_res,
                          sp.StrictGreaterThan(d.k / d.epsilon, 2 * g))
