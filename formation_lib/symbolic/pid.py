"""PID (thesis (3.33)-(3.35)): the printed and the corrected laws, error dynamics,
dimensions, the linearisation on a line and its Routh conditions."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from . import models as M

__all__ = [
    "PIDSymbols", "pid_symbols", "PIDLaw", "pid_printed_law", "pid_corrected_law",
    "PIDErrorDynamics", "pid_corrected_error_dynamics", "PIDDimensions", "pid_dimensions",
    "PIDLinearisation", "pid_line_linearisation", "pid_structural_condition",
    "pid_rescaled_law", "pid_lateral_condition", "PID_VARIANTS",
]
from .common import (
    _factor_list,
    _Frozen,
    _simplify,
    _trig,
    routh_hurwitz,
)


@dataclass(frozen=True)
class PIDSymbols:
    """Symbols of the PID laws.

    ``E = (E_tau, E_v)`` (m), their integrals ``I`` (m s) and filtered derivatives
    ``D`` (m/s); gains ``kp`` (1/s), ``ki`` (1/s^2), ``kd`` (1), declared positive (a
    zero gain can still be substituted); filter ``tau`` (s).
    """

    E: sp.Matrix
    I: sp.Matrix
    D: sp.Matrix
    kp: sp.Symbol
    ki: sp.Symbol
    kd: sp.Symbol
    tau: sp.Symbol


def pid_symbols() -> PIDSymbols:
    """The PID symbols (created by name: two calls give equal symbols)."""
    E = sp.Matrix(sp.symbols("E_tau E_v", real=True))
    I = sp.Matrix(sp.symbols("I_tau I_v", real=True))
    D = sp.Matrix(sp.symbols("D_tau D_v", real=True))
    kp, ki, kd = sp.symbols("k_p k_i k_d", positive=True)
    return PIDSymbols(E, I, D, kp, ki, kd, sp.Symbol("tau", positive=True))


@dataclass(frozen=True)
class PIDLaw(_Frozen):
    """A PID formation law ``u_f = (v_f, omega_f)`` in the PID symbols.

    Attributes
    ----------
    variant : str
        ``"printed"``, ``"structural"``, ``"rescaled"`` or ``"corrected"``.
    symbols : PIDSymbols
    u : Matrix (2, 1)
        ``(v_f, omega_f)``.
    errors : Matrix (2, 1)
        (3.35) in ``sigma, phi``: ``(sigma cos phi - sigma_d cos phi_d, ...)``.
    arguments : tuple of Symbol
        Every free symbol of ``u`` except the PID symbols (for lambdify).
    """

    variant: str
    symbols: PIDSymbols
    u: sp.Matrix
    errors: sp.Matrix
    arguments: tuple


PID_VARIANTS = ("corrected", "printed", "structural", "rescaled")
"""The PID variants, in the order of :class:`formation_lib.PID`'s ``variant``."""


def _pid_errors():
    fs = M.formation_symbols()
    return sp.Matrix([fs.sigma * sp.cos(fs.phi) - fs.sigma_d * sp.cos(fs.phi_d),
                      fs.sigma * sp.sin(fs.phi) - fs.sigma_d * sp.sin(fs.phi_d)])


@cache
def pid_printed_law(sign: int = 1) -> PIDLaw:
    """(3.33)-(3.34) with ``Sigma E`` read as ``int E dt`` and ``Delta E`` as ``dE/dt``.

    Parameters
    ----------
    sign : {1, -1}
        ``1``: as printed (positive feedback); ``-1``: the "structural" variant
        with the feedback sign corrected.
    """
    if sign not in (1, -1):
        raise ValueError(f"sign must be 1 or -1, got {sign!r}")
    p = pid_symbols()
    vl = M.robot_symbols("l").v
    u = sp.Matrix([vl + sign * (p.kp * p.E[0] + p.ki * p.I[0] + p.kd * p.D[0]),
                   sign * (p.kp * p.E[1] + p.ki * p.I[1] + p.kd * p.D[1])])
    return PIDLaw("printed" if sign == 1 else "structural", p, u, _pid_errors(), (vl,))


@cache
def pid_rescaled_law() -> PIDLaw:
    """The structural law with the ``1/c`` of ``M^{-1}`` restored: ``c omega_f = -PID(E_v)``.

    ``v_f = v_l - PID(E_tau)``, ``omega_f = -PID(E_v) / c``. Near the formation on a
    line, ``theta_f = theta_l`` and ``M^{-1}`` maps a front-point velocity
    ``(v_l - PID(E_tau), -PID(E_v))`` in the leader frame to exactly these inputs:
    the law is the task-space PID with the leader's speed as its only
    feed-forward. The printed (3.34) drops the ``1/c``, so its ``omega`` has the
    units of a speed, and at given gains it turns ``c`` times as much as this law:
    the structural law with lateral gains ``K`` *is* this law with lateral gains
    ``c K`` (too gentle by ``1/c``, ten times at ``c = 0.1`` m; checked by
    simulation in :func:`formation_lib.thesis.ch3_claims.claim_pid_gain_scale`).
    """
    p = pid_symbols()
    vl = M.robot_symbols("l").v
    c = M.offset_symbol()
    u = sp.Matrix([vl - (p.kp * p.E[0] + p.ki * p.I[0] + p.kd * p.D[0]),
                   -(p.kp * p.E[1] + p.ki * p.I[1] + p.kd * p.D[1]) / c])
    return PIDLaw("rescaled", p, u, _pid_errors(), (vl, c))


@cache
def pid_corrected_law() -> PIDLaw:
    """The library's PID: a task-space PID on the front point.

    The commanded front-point velocity is the desired point's velocity plus
    ``R(theta_l) (-(kp E + ki I + kd D) + omega_l J E)`` with ``J`` the rotation by
    ``+90 deg``; ``u_f = M(theta_f)^{-1}`` of it (``M`` the front-point velocity map).
    """
    p = pid_symbols()
    ld, fo, c, fs = (M.robot_symbols("l"), M.robot_symbols("f"), M.offset_symbol(),
                     M.formation_symbols())
    J = sp.Matrix([[0, -1], [1, 0]])
    fp = M.front_point_velocity_map("f")
    pid = p.kp * p.E + p.ki * p.I + p.kd * p.D
    P_d = sp.Matrix([ld.x, ld.y]) + fs.sigma_d * sp.Matrix([sp.cos(fs.phi_d + ld.theta),
                                                            sp.sin(fs.phi_d + ld.theta)])
    P_d_dot = sp.expand(M.time_derivative(P_d, ld.rates))
    cmd = P_d_dot + M.rotation(ld.theta) * (-pid + ld.omega * J * p.E)
    u = sp.Matrix(fp.M_inv) * cmd
    args = (ld.theta, fo.theta, ld.v, ld.omega, fs.sigma_d, fs.phi_d, c)
    return PIDLaw("corrected", p, sp.expand(u), _pid_errors(), args)


@dataclass(frozen=True)
class PIDErrorDynamics(_Frozen):
    """The error dynamics of the corrected PID, derived from the poses.

    Attributes
    ----------
    E : Matrix (2, 1)
        (3.35) as a function of both poses: ``R(theta_l)^T (P_f - P_d)``.
    E_dot : Matrix (2, 1)
        Its derivative along both unicycles, for any follower input ``u_f``.
    structure : Matrix (2, 1)
        ``-omega_l J E + R(theta_l)^T (M(theta_f) u_f - P_d_dot)``: the rotating frame
        and the two velocities.
    structure_residual : Matrix (2, 1)
        ``E_dot - structure``: zero.
    M_M_inv : Matrix (2, 2)
        ``M M^{-1}``: the identity, so ``M u_f`` equals the commanded velocity.
    closed : Matrix (2, 1)
        ``structure`` with ``u_f`` the corrected law (after ``M M^{-1} = I``).
    target : Matrix (2, 1)
        ``-(kp E + ki I + kd D)``.
    residual : Matrix (2, 1)
        ``closed - target``: zero for every pose and leader input, not only near the
        formation. (The heading is not controlled: it follows the zero dynamics.)
    """

    E: sp.Matrix
    E_dot: sp.Matrix
    structure: sp.Matrix
    structure_residual: sp.Matrix
    M_M_inv: sp.Matrix
    closed: sp.Matrix
    target: sp.Matrix
    residual: sp.Matrix


@cache
def pid_corrected_error_dynamics() -> PIDErrorDynamics:
    """Show ``E_dot = -(kp E + ki I + kd D)`` for the corrected law, exactly.

    Three small steps instead of one large simplification: (i) the derivative of
    ``E = R_l^T (P_f - P_d)`` has the structure ``-omega_l J E + R_l^T (M u_f -
    P_d_dot)``; (ii) ``M M^{-1} = I``; (iii) with the commanded front-point velocity
    ``P_d_dot + R_l (-PID + omega_l J E)`` the ``P_d_dot`` and ``omega_l J E`` terms
    cancel and ``R_l^T R_l = I`` leaves ``-PID``.
    """
    lf = M.leader_frame_errors()
    fp = M.front_point_velocity_map("f")
    law = pid_corrected_law()
    p = law.symbols
    ld, fo, fs = lf.leader, lf.follower, lf.symbols
    J = sp.Matrix([[0, -1], [1, 0]])
    E = sp.Matrix(lf.errors)
    R = M.rotation(ld.theta)
    P_d = sp.Matrix([ld.x, ld.y]) + fs.sigma_d * sp.Matrix([sp.cos(fs.phi_d + ld.theta),
                                                            sp.sin(fs.phi_d + ld.theta)])
    P_d_dot = sp.expand(M.time_derivative(P_d, ld.rates))
    Mf = sp.Matrix(fp.M)
    E_dot = M.time_derivative(E, {**ld.rates, **fo.rates})
    structure = -ld.omega * J * E + R.T * (Mf * fo.u - P_d_dot)
    structure_res = _trig(sp.expand(E_dot - structure))
    MMi = _simplify(Mf * sp.Matrix(fp.M_inv))
    # the corrected law in the PID symbols: u_f = M^{-1} cmd, so M u_f = (M M^{-1}) cmd
    pid = p.kp * p.E + p.ki * p.I + p.kd * p.D
    cmd = P_d_dot + R * (-pid + ld.omega * J * p.E)
    closed = -ld.omega * J * p.E + _simplify(R.T * (MMi * cmd - P_d_dot))
    target = -pid
    return PIDErrorDynamics(E, E_dot, structure, structure_res, MMi, sp.expand(closed), target,
                            sp.expand(closed - target))


@dataclass(frozen=True)
class PIDDimensions:
    """Units of the PID gains implied by (3.33)-(3.34) under two readings.

    Each mapping sends ``"kp" | "ki" | "kd"`` to a sympy dimension expression in
    ``length`` ``L`` and ``time`` ``T`` (angles are dimensionless).

    Attributes
    ----------
    continuous_v, continuous_omega : dict
        ``Sigma E -> int E dt`` (m s) and ``Delta E -> dE/dt`` (m/s), in (3.33) (output m/s)
        and (3.34) (output rad/s).
    samples_v, samples_omega : dict
        ``Sigma E`` a plain sum of samples (m) and ``Delta E = E_k - E_{k-1}`` (m).
    ratio_v_over_omega : dict
        ``continuous_v / continuous_omega``: ``L`` for every gain. The thesis uses one
        value per gain in both equations, so they can be consistent only with a hidden
        length scale of 1 m.
    Ts : Symbol
        Sampling period (s).
    effective_gains : dict
        The sample-sum reading as a continuous PID: ``kp``, ``ki / Ts``, ``kd Ts``.
        The same printed numbers give a different controller at every ``Ts``.
    """

    continuous_v: dict
    continuous_omega: dict
    samples_v: dict
    samples_omega: dict
    ratio_v_over_omega: dict
    Ts: sp.Symbol
    effective_gains: dict


def pid_dimensions() -> PIDDimensions:
    """Dimensional analysis of (3.33)-(3.35)."""
    Ld, Td = sp.symbols("L T", positive=True)   # length, time
    E = Ld
    outputs = {"v": Ld / Td, "omega": 1 / Td}
    readings = {"continuous": {"kp": E, "ki": E * Td, "kd": E / Td},
                "samples": {"kp": E, "ki": E, "kd": E}}
    res = {}
    for rname, terms in readings.items():
        for oname, out in outputs.items():
            res[(rname, oname)] = {g: sp.simplify(out / term) for g, term in terms.items()}
    ratio = {g: sp.simplify(res[("continuous", "v")][g] / res[("continuous", "omega")][g])
             for g in ("kp", "ki", "kd")}
    p = pid_symbols()
    Ts = sp.Symbol("T_s", positive=True)
    eff = {"kp": p.kp, "ki": p.ki / Ts, "kd": p.kd * Ts}
    return PIDDimensions(res[("continuous", "v")], res[("continuous", "omega")],
                         res[("samples", "v")], res[("samples", "omega")], ratio, Ts, eff)


@dataclass(frozen=True)
class PIDLinearisation(_Frozen):
    """A PID law linearised about the formation on a straight line.

    The leader drives along the x axis at speed ``v > 0`` (``omega_l = 0``); the
    follower's state is its pose relative to the leader ``(X, Y) = (x_f - x_l, y_f)``,
    its heading ``theta``, the integrals ``I`` and the derivative-filter states ``G``
    (``D = (E - G) / tau``, ``G_dot = D``: the library's filter ``s / (tau s + 1)``).

    Attributes
    ----------
    variant : str
    states : tuple of Symbol
        ``(X, Y, theta, I_tau, I_v, G_tau, G_v)``.
    rhs : Matrix (7, 1)
        The nonlinear closed loop in these states.
    equilibrium : dict
        The formation: ``E = 0``, ``theta = 0``, ``I = 0``, ``G = 0``.
    A : Matrix (7, 7)
        Jacobian of ``rhs`` at the equilibrium.
    s : Symbol
    charpoly_filtered : Expr
        ``tau^2 det(s I - A)``, a polynomial in ``s`` and ``tau``.
    charpoly_ideal : Expr
        Its value at ``tau = 0``: the ideal-derivative loop (the filter's pole at
        ``-1/tau`` goes to infinity).
    factors_filtered, factors_ideal : tuple of Expr
        The polynomials factored (longitudinal, lateral, heading, ... loops).
    """

    variant: str
    v: sp.Symbol
    states: tuple
    rhs: sp.Matrix
    equilibrium: dict
    A: sp.Matrix
    s: sp.Symbol
    charpoly_filtered: sp.Expr
    charpoly_ideal: sp.Expr
    factors_filtered: tuple
    factors_ideal: tuple


@cache
def pid_line_linearisation(variant: str = "structural") -> PIDLinearisation:
    """Linearise a PID law about the formation on a straight line.

    Parameters
    ----------
    variant : {"printed", "structural", "rescaled", "corrected"}
        The law: (3.33)-(3.34) as printed, with the sign flipped, with the sign
        flipped and ``omega`` divided by ``c``, or the library's task-space law.
    """
    if variant not in PID_VARIANTS:
        raise ValueError(f"variant must be one of {', '.join(map(repr, PID_VARIANTS))}, "
                         f"got {variant!r}")
    p = pid_symbols()
    c, fs = M.offset_symbol(), M.formation_symbols()
    v = sp.Symbol("v", positive=True)
    X, Y, th = sp.symbols("X Y theta", real=True)
    Gt, Gv = sp.symbols("G_tau G_v", real=True)
    states = (X, Y, th, p.I[0], p.I[1], Gt, Gv)
    E = sp.Matrix([X + c * sp.cos(th) - fs.sigma_d * sp.cos(fs.phi_d),
                   Y + c * sp.sin(th) - fs.sigma_d * sp.sin(fs.phi_d)])
    D = sp.Matrix([(E[0] - Gt) / p.tau, (E[1] - Gv) / p.tau])
    sub = {p.E[0]: E[0], p.E[1]: E[1], p.D[0]: D[0], p.D[1]: D[1]}
    ld, fo = M.robot_symbols("l"), M.robot_symbols("f")
    if variant == "corrected":
        law = pid_corrected_law()
        u = law.u.subs({ld.theta: 0, ld.omega: 0, ld.v: v, fo.theta: th}).subs(sub)
    elif variant == "rescaled":
        u = pid_rescaled_law().u.subs({ld.v: v}).subs(sub)
    else:
        law = pid_printed_law(1 if variant == "printed" else -1)
        u = law.u.subs({ld.v: v}).subs(sub)
    vf, wf = u[0], u[1]
    rhs = sp.Matrix([vf * sp.cos(th) - v, vf * sp.sin(th), wf, E[0], E[1], D[0], D[1]])
    eq = {X: fs.sigma_d * sp.cos(fs.phi_d) - c, Y: fs.sigma_d * sp.sin(fs.phi_d), th: 0,
          p.I[0]: 0, p.I[1]: 0, Gt: 0, Gv: 0}
    A = _simplify(rhs.jacobian(list(states)).subs(eq))
    s = sp.Symbol("s")
    cp = sp.expand(sp.cancel(p.tau ** 2 * (s * sp.eye(7) - A).det()))
    ideal = sp.expand(cp.subs(p.tau, 0))
    return PIDLinearisation(variant, v, states, sp.Matrix(rhs), eq, A, s, cp, ideal,
                            _factor_list(cp, s), _factor_list(ideal, s))


def pid_structural_condition(filtered: bool = False) -> sp.Expr:
    """Routh-Hurwitz condition of the structural PID's lateral loop on a line.

    Parameters
    ----------
    filtered : bool
        ``False``: the ideal derivative, giving
        ``(c kp + v kd)(c ki + v kp) - (1 + c kd) v ki > 0``. ``True``: with the
        library's derivative filter; returns the conjunction of the lateral quartic's
        first-column conditions.

    Returns
    -------
    Expr
        A sympy relational (or ``And``) in ``c, v, kp, ki, kd`` (and ``tau``).
    """
    return pid_lateral_condition("structural", filtered)


def pid_lateral_condition(variant: str = "structural", filtered: bool = False) -> sp.Expr:
    """Routh-Hurwitz condition of a PID variant's lateral loop on a line.

    The lateral loop is the factor of highest degree in ``s`` of the
    characteristic polynomial of :func:`pid_line_linearisation`. With the ideal
    derivative it is a cubic ``a3 s^3 + a2 s^2 + a1 s + a0``; all its ``a_i`` are
    positive for positive gains, so the loop is stable iff ``a2 a1 - a3 a0 > 0``:

    * ``"structural"``: ``(c kp + v kd)(c ki + v kp) - (1 + c kd) v ki > 0``;
    * ``"rescaled"``: ``c^2 kp ki + c v (kp^2 - ki) + v^2 kp kd > 0``, which at the
      thesis' gains (``kp = 2, ki = 4, kd = 0.2``, ``c = 0.1`` m) is
      ``0.4 v^2 + 0.08 > 0``: true at every speed.

    Parameters
    ----------
    variant : {"printed", "structural", "rescaled"}
    filtered : bool
        ``True``: with the library's derivative filter (a quartic); returns the
        conjunction of its first-column conditions.

    Returns
    -------
    Expr
        A sympy relational (or ``And``) in ``c, v, kp, ki, kd`` (and ``tau``).
    """
    if variant == "corrected":
        raise ValueError("the corrected PID has no lateral loop of its own: its error "
                         "obeys E_dot = -PID(E) in each axis (pid_corrected_error_dynamics)")
    lin = pid_line_linearisation(variant)
    factors = lin.factors_filtered if filtered else lin.factors_ideal
    lateral = max(factors, key=lambda f: sp.degree(f, lin.s))
    rh = routh_hurwitz(lateral, lin.s)
    conds = [cnd for cnd in rh.conditions if cnd is not sp.true]
    return sp.And(*conds) if len(conds) > 1 else conds[0]


# ============================================================================ backstepping


