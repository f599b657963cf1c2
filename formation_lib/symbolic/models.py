"""Symbolic derivations of the robot and formation models (chapters 1 and 2).

Every function builds its result from the *definitions* (poses, the front
point, the separation and bearing) by differentiation along the unicycle
model, and returns sympy objects, so that a notebook can display the
derivation and a test can lambdify it and compare it with the numeric
functions the simulator runs (:mod:`formation_lib.kinematics`,
:mod:`formation_lib.geometry`, :mod:`formation_lib.model` and
:mod:`formation_lib._laws`).

Symbol factories
----------------
:func:`robot_symbols` (pose and input of one robot, e.g. ``robot_symbols("l")``
gives ``x_l, y_l, theta_l, v_l, omega_l``), :func:`offset_symbol` (``c > 0``),
:func:`formation_symbols` (``sigma > 0, phi, gamma, sigma_d > 0, phi_d``).
Symbols are created by name, so two calls return equal symbols.

Derivations
-----------
=========================================  ============================================
:func:`time_derivative`                    chain rule along given state rates
:func:`unicycle`                           the unicycle (1.2)-(1.4)
:func:`nonholonomic_constraint`            the left side minus right side of (1.6)
:func:`printed_velocity_map_1_7`           the matrix printed as (1.7)
:func:`printed_1_7_constraint_residual`    (1.6) evaluated on (1.7): ``omega (1 - c)``
:func:`front_point_velocity_map`           ``P = (x + c cos th, y + c sin th)``, ``M``, ``M^-1``
:func:`exact_arc_step`                     the exact constant-``(v, omega)`` step
:func:`separation_bearing_model`           (2.12)-(2.14): ``F``, ``L``, ``F^-1``, ``det F``
:func:`desired_point_model`                (2.1)-(2.4) and what is wrong with (2.1)-(2.3)
:func:`cartesian_error_dynamics`           (2.5)-(2.10), (3.36), (3.37)
:func:`leader_frame_errors`                (3.35)
=========================================  ============================================

The ``*_residual`` fields are "printed minus derived" (already simplified):
zero when the thesis is right, the size of the error when it is not.
Each derivation returns a frozen dataclass whose matrices are
``sympy.ImmutableMatrix``; results are cached, so calling a function twice
costs nothing.

Conventions (those of the library): the front point of a robot lies ``c``
metres ahead of its axle centre; the separation ``sigma`` and bearing ``phi``
are measured from the leader's axle centre to the follower's front point,
``P_f = P_l + sigma (cos(phi + theta_l), sin(phi + theta_l))``;
``gamma = phi + theta_l - theta_f``; ``alpha = theta_l - theta_f``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from functools import cache

import sympy as sp

__all__ = [
    "RobotSymbols", "FormationSymbols", "robot_symbols", "offset_symbol", "formation_symbols",
    "time_derivative", "rotation", "UnicycleModel", "unicycle", "nonholonomic_constraint",
    "printed_velocity_map_1_7", "printed_1_7_constraint_residual", "FrontPointModel",
    "front_point_velocity_map", "ExactStep", "exact_arc_step", "SeparationBearingModel",
    "separation_bearing_model", "DesiredPointModel", "desired_point_model",
    "CartesianErrorModel", "cartesian_error_dynamics", "LeaderFrameErrors",
    "leader_frame_errors", "trig_simplify",
]


# --------------------------------------------------------------------------- symbols

class _Immutable:
    """Mixin: store every matrix field as an ``ImmutableMatrix`` (results are cached)."""

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, sp.MatrixBase):
                object.__setattr__(self, f.name, sp.ImmutableMatrix(value))


@dataclass(frozen=True)
class RobotSymbols:
    """Pose ``(x, y, theta)`` (m, m, rad) and input ``(v, omega)`` (m/s, rad/s) of a robot."""

    x: sp.Symbol
    y: sp.Symbol
    theta: sp.Symbol
    v: sp.Symbol
    omega: sp.Symbol

    @property
    def pose(self) -> sp.Matrix:
        """Column ``(x, y, theta)``."""
        return sp.Matrix([self.x, self.y, self.theta])

    @property
    def u(self) -> sp.Matrix:
        """Column ``(v, omega)``."""
        return sp.Matrix([self.v, self.omega])

    @property
    def rates(self) -> dict:
        """Unicycle rates ``{x: v cos theta, y: v sin theta, theta: omega}`` (1.2)-(1.3)."""
        return {self.x: self.v * sp.cos(self.theta), self.y: self.v * sp.sin(self.theta),
                self.theta: self.omega}


@dataclass(frozen=True)
class FormationSymbols:
    """Separation ``sigma`` (m), bearing ``phi`` (rad), relative orientation ``gamma`` (rad),
    and the desired ``sigma_d`` (m), ``phi_d`` (rad)."""

    sigma: sp.Symbol
    phi: sp.Symbol
    gamma: sp.Symbol
    sigma_d: sp.Symbol
    phi_d: sp.Symbol


def robot_symbols(suffix: str = "") -> RobotSymbols:
    """Real symbols ``x_s, y_s, theta_s, v_s, omega_s`` for the robot with suffix ``s``.

    Parameters
    ----------
    suffix : str
        ``"l"`` for the leader, ``"f"`` for a follower, ``""`` for a lone robot.
    """
    tail = f"_{suffix}" if suffix else ""
    names = [f"{n}{tail}" for n in ("x", "y", "theta", "v", "omega")]
    return RobotSymbols(*sp.symbols(names, real=True))


def offset_symbol() -> sp.Symbol:
    """The front-point offset ``c > 0`` (m)."""
    return sp.Symbol("c", positive=True)


def formation_symbols() -> FormationSymbols:
    """``sigma > 0, phi, gamma`` (real) and the desired ``sigma_d > 0, phi_d``."""
    return FormationSymbols(sp.Symbol("sigma", positive=True), sp.Symbol("phi", real=True),
                            sp.Symbol("gamma", real=True), sp.Symbol("sigma_d", positive=True),
                            sp.Symbol("phi_d", real=True))


# --------------------------------------------------------------------------- helpers

def time_derivative(expr, rates: Mapping):
    """Time derivative of ``expr`` by the chain rule: ``sum_q d(expr)/dq * rates[q]``.

    Symbols not in ``rates`` are constants. Works on expressions and matrices.

    Parameters
    ----------
    expr : sympy expression or Matrix
        What to differentiate.
    rates : mapping
        ``{symbol: its time derivative}``; symbols not in it are constants.
    """
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(lambda e: time_derivative(e, rates))
    return sp.Add(*[sp.diff(expr, q) * r for q, r in rates.items()])


def rotation(angle) -> sp.Matrix:
    """Planar rotation ``R(angle) = [[cos, -sin], [sin, cos]]``."""
    return sp.Matrix([[sp.cos(angle), -sp.sin(angle)], [sp.sin(angle), sp.cos(angle)]])


def trig_simplify(expr):
    """Simplify a trigonometric expression (expand sums of angles, then simplify)."""
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(trig_simplify)
    e = sp.expand(sp.expand_trig(expr))
    return sp.simplify(sp.trigsimp(e))


# --------------------------------------------------------------------------- chapter 1

@dataclass(frozen=True)
class UnicycleModel(_Immutable):
    """The unicycle ``q_dot = G(theta) u`` of (1.4).

    Attributes
    ----------
    robot : RobotSymbols
    G : Matrix (3, 2)
        ``[[cos theta, 0], [sin theta, 0], [0, 1]]``.
    q_dot : Matrix (3, 1)
        ``G u = (v cos theta, v sin theta, omega)`` (m/s, m/s, rad/s).
    axle_constraint : Expr
        ``y_dot cos theta - x_dot sin theta`` on ``q_dot``: zero (no lateral slip of the axle).
    """

    robot: RobotSymbols
    G: sp.Matrix
    q_dot: sp.Matrix
    axle_constraint: sp.Expr


@cache
def unicycle(suffix: str = "") -> UnicycleModel:
    """The unicycle (1.2)-(1.4) of the robot with the given suffix."""
    r = robot_symbols(suffix)
    G = sp.Matrix([[sp.cos(r.theta), 0], [sp.sin(r.theta), 0], [0, 1]])
    q_dot = G * r.u
    return UnicycleModel(r, G, q_dot,
                         sp.simplify(nonholonomic_constraint(q_dot, r.theta, sp.Integer(0))))


def nonholonomic_constraint(q_dot, theta, c):
    """Residual of (1.6): ``y_dot cos theta - x_dot sin theta - c theta_dot``.

    Parameters
    ----------
    q_dot : Matrix (3, 1)
        ``(x_dot, y_dot, theta_dot)`` of the point being tested.
    theta : Expr
        Heading (rad).
    c : Expr
        Offset (m); ``0`` gives the no-slip constraint of the axle centre.
    """
    return q_dot[1] * sp.cos(theta) - q_dot[0] * sp.sin(theta) - c * q_dot[2]


def printed_velocity_map_1_7(theta) -> sp.Matrix:
    """The matrix of (1.7) as printed: ``[[cos, -sin], [sin, cos], [0, 1]]`` (no ``c``)."""
    return sp.Matrix([[sp.cos(theta), -sp.sin(theta)], [sp.sin(theta), sp.cos(theta)], [0, 1]])


@cache
def printed_1_7_constraint_residual(suffix: str = ""):
    """(1.6) evaluated on the velocities that the printed (1.7) gives.

    Returns
    -------
    Expr
        ``omega (1 - c)``: (1.7) as printed satisfies its own constraint only for
        ``omega = 0`` or ``c = 1 m``; it is the front-point map with ``c`` set to 1.
    """
    r = robot_symbols(suffix)
    c = offset_symbol()
    q_dot = printed_velocity_map_1_7(r.theta) * r.u
    return sp.factor(sp.simplify(nonholonomic_constraint(q_dot, r.theta, c)))


@dataclass(frozen=True)
class FrontPointModel(_Immutable):
    """The front point ``P = (x + c cos theta, y + c sin theta)`` and its velocity map.

    Attributes
    ----------
    robot : RobotSymbols
    c : Symbol
    P : Matrix (2, 1)
        Front point (m).
    P_dot : Matrix (2, 1)
        Its velocity, by differentiating ``P`` along the unicycle (m/s).
    M : Matrix (2, 2)
        ``P_dot = M u``: ``[[cos, -c sin], [sin, c cos]]`` (Jacobian of ``P_dot`` in ``u``).
    M_inv : Matrix (2, 2)
        ``[[cos, sin], [-sin / c, cos / c]]``.
    det_M : Expr
        ``c``: ``M`` is singular exactly when the point is on the axle.
    G : Matrix (3, 2)
        The corrected (1.7): ``(P_x_dot, P_y_dot, theta_dot) = G u``.
    front_constraint : Expr
        (1.6) with ``c`` on ``(P_dot, theta_dot)``: zero, (1.6) is the front point's constraint.
    axle_constraint_with_c : Expr
        (1.6) with ``c`` on the axle centre's velocity: ``-c omega``, not zero.
    printed_residual : Matrix (3, 2)
        Printed (1.7) minus ``G``.
    """

    robot: RobotSymbols
    c: sp.Symbol
    P: sp.Matrix
    P_dot: sp.Matrix
    M: sp.Matrix
    M_inv: sp.Matrix
    det_M: sp.Expr
    G: sp.Matrix
    front_constraint: sp.Expr
    axle_constraint_with_c: sp.Expr
    printed_residual: sp.Matrix


@cache
def front_point_velocity_map(suffix: str = "") -> FrontPointModel:
    """Derive the front-point velocity map ``M(theta, c)`` from the definition of ``P``."""
    uni = unicycle(suffix)
    r, c = uni.robot, offset_symbol()
    P = sp.Matrix([r.x + c * sp.cos(r.theta), r.y + c * sp.sin(r.theta)])
    P_dot = sp.expand(time_derivative(P, r.rates))
    M = P_dot.jacobian(r.u)
    M_inv = sp.simplify(M.inv())
    G = M.col_join(sp.Matrix([[0, 1]]))
    front = sp.simplify(nonholonomic_constraint(G * r.u, r.theta, c))
    axle = sp.simplify(nonholonomic_constraint(uni.q_dot, r.theta, c))
    return FrontPointModel(r, c, P, P_dot, M, M_inv, sp.simplify(M.det()), G, front, axle,
                           sp.simplify(printed_velocity_map_1_7(r.theta) - G))


@dataclass(frozen=True)
class ExactStep(_Immutable):
    """Exact solution of the unicycle under constant ``(v, omega)`` for ``dt`` seconds.

    Attributes
    ----------
    robot : RobotSymbols
        ``(x, y, theta)`` is the initial pose, ``(v, omega)`` the constant input.
    dt : Symbol
        Step length (s).
    pose : Matrix (3, 1)
        The solution as sympy integrates it (a ``Piecewise`` in ``omega``).
    pose_arc : Matrix (3, 1)
        ``omega != 0``: ``x + v/omega (sin(theta + omega dt) - sin theta)``, ...
    pose_line : Matrix (3, 1)
        ``omega = 0``: ``x + v dt cos theta``, ... (the limit of ``pose_arc``).
    pose_chord : Matrix (3, 1)
        The branch-free form the simulator uses:
        ``x + v dt sinc(omega dt / 2) cos(theta + omega dt / 2)`` with ``sinc h = sin h / h``.
    ode_residual : Matrix (3, 1)
        ``d(pose_arc)/d dt - rates(pose_arc)``: zero.
    limit_residual : Matrix (3, 1)
        ``lim_{omega -> 0} pose_arc - pose_line``: zero.
    chord_residual : Matrix (3, 1)
        ``pose_chord - pose_arc``: zero.
    """

    robot: RobotSymbols
    dt: sp.Symbol
    pose: sp.Matrix
    pose_arc: sp.Matrix
    pose_line: sp.Matrix
    pose_chord: sp.Matrix
    ode_residual: sp.Matrix
    limit_residual: sp.Matrix
    chord_residual: sp.Matrix


@cache
def exact_arc_step(suffix: str = "") -> ExactStep:
    """Integrate ``x_dot = v cos theta, y_dot = v sin theta, theta_dot = omega`` exactly.

    The heading equation is decoupled, ``theta(s) = theta + omega s``; the
    position follows by quadrature of ``v cos theta(s)``, ``v sin theta(s)``.
    """
    r = robot_symbols(suffix)
    dt = sp.Symbol("dt", nonnegative=True)
    s = sp.Symbol("s", nonnegative=True)
    th_s = r.theta + sp.integrate(r.omega, (s, 0, s))
    pose = sp.Matrix([r.x + sp.integrate(r.v * sp.cos(th_s), (s, 0, dt)),
                      r.y + sp.integrate(r.v * sp.sin(th_s), (s, 0, dt)),
                      th_s.subs(s, dt)])
    w = r.omega
    arc = sp.Matrix([r.x + r.v / w * (sp.sin(r.theta + w * dt) - sp.sin(r.theta)),
                     r.y - r.v / w * (sp.cos(r.theta + w * dt) - sp.cos(r.theta)),
                     r.theta + w * dt])
    line = sp.Matrix([r.x + r.v * dt * sp.cos(r.theta), r.y + r.v * dt * sp.sin(r.theta),
                      r.theta])
    half = w * dt / 2
    chord = sp.Matrix([r.x + r.v * dt * sp.sin(half) / half * sp.cos(r.theta + half),
                       r.y + r.v * dt * sp.sin(half) / half * sp.sin(r.theta + half),
                       r.theta + w * dt])
    rates_at = sp.Matrix([r.v * sp.cos(arc[2]), r.v * sp.sin(arc[2]), w])
    ode = sp.simplify(arc.diff(dt) - rates_at)
    lim = sp.simplify(arc.applyfunc(lambda e: sp.limit(e, w, 0)) - line)
    chord_res = trig_simplify(chord - arc)
    return ExactStep(r, dt, pose, arc, line, chord, ode, lim, chord_res)


# --------------------------------------------------------------------------- chapter 2

@dataclass(frozen=True)
class SeparationBearingModel(_Immutable):
    """The separation-bearing model ``z_dot = F(sigma, gamma) u_f + L(sigma, phi) u_l``.

    Attributes
    ----------
    leader, follower : RobotSymbols
    c : Symbol
    symbols : FormationSymbols
    s : Matrix (2, 1)
        ``(sigma^x, sigma^y) = P_l - P_f`` with ``P_f`` the follower's front point (2.12).
    s_dot : Matrix (2, 1)
        Its derivative along both unicycles.
    s_dot_printed : Matrix (2, 1)
        (2.12) as printed (``+ c omega_f cos theta_f`` in the second row).
    s_dot_residual : Matrix (2, 1)
        Printed minus derived: ``(0, 2 c omega_f cos theta_f)``.
    sigma_def, phi_def : Expr
        ``sqrt(sx^2 + sy^2)`` and ``atan2(sy, sx) + pi - theta_l`` in the poses.
    phi_def_printed : Expr
        ``atan(sy / sx) + pi - theta_l`` (the printed ``arctan``: off by ``pi`` when ``sx < 0``).
    gamma_def : Expr
        ``phi + theta_l - theta_f``.
    gamma_printed : Expr
        ``theta_f + phi - theta_l`` as printed after (2.14).
    gamma_residual : Expr
        ``gamma_printed - gamma_def = 2 (theta_f - theta_l)``.
    follower_from_sb : dict
        ``{x_f: ..., y_f: ..., theta_f: ...}`` in ``(x_l, y_l, theta_l, sigma, phi, gamma)``:
        the inverse of the definitions, used to rewrite the rates.
    sigma_dot, phi_dot : Expr
        Derivatives of ``sigma_def`` and ``phi_def`` rewritten in ``(sigma, phi, gamma)``.
    F, L : Matrix (2, 2)
        Jacobians of ``(sigma_dot, phi_dot)`` in ``u_f`` and ``u_l``.
    zdot_residual : Matrix (2, 1)
        ``(sigma_dot, phi_dot) - (F u_f + L u_l)``: zero (the model is affine in the inputs).
    F_inv : Matrix (2, 2)
    det_F : Expr
        ``c / sigma``.
    L_printed : Matrix (2, 2)
        (2.13) as printed (``L11 = +cos phi``).
    L_residual : Matrix (2, 2)
        ``L_printed - L = [[2 cos phi, 0], [0, 0]]``.
    printed_gamma_zdot_residual : Matrix (2, 1)
        ``F(sigma, gamma_printed) u_f + L u_l`` minus the true ``z_dot``, in the poses
        (``theta_l``, ``theta_f`` and ``phi`` free): not zero unless ``theta_f = theta_l``.
    """

    leader: RobotSymbols
    follower: RobotSymbols
    c: sp.Symbol
    symbols: FormationSymbols
    s: sp.Matrix
    s_dot: sp.Matrix
    s_dot_printed: sp.Matrix
    s_dot_residual: sp.Matrix
    sigma_def: sp.Expr
    phi_def: sp.Expr
    phi_def_printed: sp.Expr
    gamma_def: sp.Expr
    gamma_printed: sp.Expr
    gamma_residual: sp.Expr
    follower_from_sb: dict
    sigma_dot: sp.Expr
    phi_dot: sp.Expr
    F: sp.Matrix
    L: sp.Matrix
    zdot_residual: sp.Matrix
    F_inv: sp.Matrix
    det_F: sp.Expr
    L_printed: sp.Matrix
    L_residual: sp.Matrix
    printed_gamma_zdot_residual: sp.Matrix

    @property
    def zdot(self) -> sp.Matrix:
        """``(sigma_dot, phi_dot)``."""
        return sp.Matrix([self.sigma_dot, self.phi_dot])

    @property
    def u_f(self) -> sp.Matrix:
        """Follower input ``(v_f, omega_f)``."""
        return self.follower.u

    @property
    def u_l(self) -> sp.Matrix:
        """Leader input ``(v_l, omega_l)``."""
        return self.leader.u


@cache
def separation_bearing_model() -> SeparationBearingModel:
    """Derive (2.12)-(2.14) from the definitions of ``sigma``, ``phi`` and ``gamma``.

    ``sigma_dot`` and ``phi_dot`` are obtained by differentiating
    ``sigma = |s|`` and ``phi = atan2(s_y, s_x) + pi - theta_l`` along both
    unicycles, then substituting the follower's pose in terms of
    ``(sigma, phi, gamma)``; ``F`` and ``L`` are the Jacobians of the result in
    ``u_f`` and ``u_l``. The result is cached (the derivation takes ~1 s).
    """
    ld, fo, c, fs = robot_symbols("l"), robot_symbols("f"), offset_symbol(), formation_symbols()
    sig, phi, gam = fs.sigma, fs.phi, fs.gamma
    rates = {**ld.rates, **fo.rates}
    s = sp.Matrix([ld.x - fo.x - c * sp.cos(fo.theta), ld.y - fo.y - c * sp.sin(fo.theta)])
    s_dot = sp.expand(time_derivative(s, rates))
    s_dot_printed = sp.Matrix([
        ld.v * sp.cos(ld.theta) - fo.v * sp.cos(fo.theta) + c * fo.omega * sp.sin(fo.theta),
        ld.v * sp.sin(ld.theta) - fo.v * sp.sin(fo.theta) + c * fo.omega * sp.cos(fo.theta)])
    sigma_def = sp.sqrt(s[0] ** 2 + s[1] ** 2)
    phi_def = sp.atan2(s[1], s[0]) + sp.pi - ld.theta
    phi_def_printed = sp.atan(s[1] / s[0]) + sp.pi - ld.theta
    gamma_def = phi + ld.theta - fo.theta
    gamma_printed = fo.theta + phi - ld.theta
    # invert the definitions: P_f = P_l + sigma (cos(phi + th_l), sin(phi + th_l)),
    # theta_f = phi + theta_l - gamma
    th_f = phi + ld.theta - gam
    inv = {fo.x: ld.x + sig * sp.cos(phi + ld.theta) - c * sp.cos(th_f),
           fo.y: ld.y + sig * sp.sin(phi + ld.theta) - c * sp.sin(th_f),
           fo.theta: th_f}
    sig_dot_poses = time_derivative(sigma_def, rates)
    phi_dot_poses = time_derivative(phi_def, rates)
    sigma_dot = trig_simplify(sig_dot_poses.subs(inv))
    phi_dot = trig_simplify(phi_dot_poses.subs(inv))
    zd = sp.Matrix([sigma_dot, phi_dot])
    F = sp.simplify(zd.jacobian(fo.u))
    L = sp.simplify(zd.jacobian(ld.u))
    zres = sp.simplify(zd - F * fo.u - L * ld.u)
    F_inv = sp.simplify(F.inv())
    det_F = sp.simplify(F.det())
    L_printed = sp.Matrix([[sp.cos(phi), 0], [sp.sin(phi) / sig, -1]])
    # the printed gamma in the true model: F(sigma, gamma_printed) u_f + L u_l - z_dot, with
    # gamma (true) = phi + theta_l - theta_f so the poses' headings stay free
    true = zd.subs(gam, gamma_def)
    printed = (F.subs(gam, gamma_printed) * fo.u + L * ld.u)
    pg_res = trig_simplify(printed - true)
    return SeparationBearingModel(
        ld, fo, c, fs, s, s_dot, s_dot_printed, sp.simplify(s_dot_printed - s_dot), sigma_def,
        phi_def, phi_def_printed, gamma_def, gamma_printed,
        sp.simplify(gamma_printed - gamma_def), inv, sigma_dot, phi_dot, F, L, zres, F_inv,
        det_F, L_printed, sp.simplify(L_printed - L), pg_res)


@dataclass(frozen=True)
class DesiredPointModel(_Immutable):
    """The desired point (2.1), its velocity (2.4), and the printed (2.1)-(2.3).

    Attributes
    ----------
    leader, follower : RobotSymbols
    c : Symbol
    symbols : FormationSymbols
    x_d, y_d : Symbol
        Desired front-point position in the leader's frame (m).
    P_d : Matrix (2, 1)
        (2.1): ``P_l + R(theta_l) (x_d, y_d)``.
    P_d_sb : Matrix (2, 1)
        The same point with ``(x_d, y_d) = sigma_d (cos phi_d, sin phi_d)``:
        ``P_l + sigma_d (cos(phi_d + theta_l), sin(phi_d + theta_l))``.
    phi_d_def : Expr
        Bearing of ``P_d`` by the definition of ``phi`` in (2.12),
        ``atan2(s_y, s_x) + pi - theta_l`` with ``s = P_l - P_d`` (left unsimplified;
        it equals ``atan2(y_d, x_d)`` modulo ``2 pi``, which the tests check numerically).
    phi_d_printed : Expr
        Printed under (2.1): ``atan(y_d / x_d) - theta_l + pi``.
    phi_d_residual : Expr
        ``phi_d_printed - atan(y_d/x_d)`` (for ``x_d > 0``): ``pi - theta_l``, not zero.
    P_d_dot : Matrix (2, 1)
        Derivative of ``P_d`` along the leader (constant ``x_d, y_d``): (2.4).
    P_d_dot_printed : Matrix (2, 1)
        (2.4) as printed.
    P_d_dot_residual : Matrix (2, 1)
        Zero.
    p_d_printed_2_2 : Matrix (3, 1)
        (2.2) as printed (``x_l`` in the second row, ``- c cos theta_l``, heading ``theta_l``).
    p_d_axle : Matrix (3, 1)
        The axle-centre pose of a follower heading ``theta_l`` whose front point is ``P_d``:
        what (2.2) means once its second row reads ``y_l``.
    p_d_2_2_residual : Matrix (3, 1)
        ``p_d_printed_2_2 - p_d_axle = (0, x_l - y_l, 0)``.
    p_d_2_2_vs_2_1 : Matrix (2, 1)
        ``p_d_axle[:2] - P_d_sb = -c (cos theta_l, sin theta_l)``: (2.1) and (2.2) give the
        same symbol ``p_f^d`` to two points ``c`` apart.
    p_f_printed_2_3 : Matrix (3, 1)
        (2.3) as printed.
    p_f_true : Matrix (3, 1)
        The follower's actual pose in ``(sigma, phi, theta_f)``:
        ``(P_l + sigma (cos(phi + theta_l), ...) - c (cos theta_f, sin theta_f), theta_f)``.
    p_f_2_3_residual : Matrix (3, 1)
        ``p_f_printed_2_3 - p_f_true`` (with the ``x_l`` typo corrected): nonzero unless
        ``theta_f = theta_l``.
    """

    leader: RobotSymbols
    follower: RobotSymbols
    c: sp.Symbol
    symbols: FormationSymbols
    x_d: sp.Symbol
    y_d: sp.Symbol
    P_d: sp.Matrix
    P_d_sb: sp.Matrix
    phi_d_def: sp.Expr
    phi_d_printed: sp.Expr
    phi_d_residual: sp.Expr
    P_d_dot: sp.Matrix
    P_d_dot_printed: sp.Matrix
    P_d_dot_residual: sp.Matrix
    p_d_printed_2_2: sp.Matrix
    p_d_axle: sp.Matrix
    p_d_2_2_residual: sp.Matrix
    p_d_2_2_vs_2_1: sp.Matrix
    p_f_printed_2_3: sp.Matrix
    p_f_true: sp.Matrix
    p_f_2_3_residual: sp.Matrix


@cache
def desired_point_model() -> DesiredPointModel:
    """Derive the desired point (2.1), its velocity (2.4), and check the printed (2.1)-(2.3)."""
    ld, fo, c, fs = robot_symbols("l"), robot_symbols("f"), offset_symbol(), formation_symbols()
    x_d, y_d = sp.symbols("x_d y_d", real=True)
    P_l = sp.Matrix([ld.x, ld.y])
    P_d = P_l + rotation(ld.theta) * sp.Matrix([x_d, y_d])
    polar = {x_d: fs.sigma_d * sp.cos(fs.phi_d), y_d: fs.sigma_d * sp.sin(fs.phi_d)}
    P_d_sb = trig_simplify(P_d.subs(polar))
    # bearing of P_d by the (2.12) definition: atan2 of s = P_l - P_d, + pi - theta_l
    s = P_l - P_d
    phi_d_def = sp.atan2(s[1], s[0]) + sp.pi - ld.theta
    phi_d_printed = sp.atan(y_d / x_d) - ld.theta + sp.pi
    phi_d_residual = sp.simplify(phi_d_printed - sp.atan(y_d / x_d))
    P_d_dot = sp.expand(time_derivative(P_d, ld.rates))
    st, ct = sp.sin(ld.theta), sp.cos(ld.theta)
    P_d_dot_printed = sp.Matrix([(ld.v - y_d * ld.omega) * ct - x_d * ld.omega * st,
                                 (ld.v - y_d * ld.omega) * st + x_d * ld.omega * ct])
    p22 = sp.Matrix([ld.x - c * ct + fs.sigma_d * sp.cos(fs.phi_d + ld.theta),
                     ld.x - c * st + fs.sigma_d * sp.sin(fs.phi_d + ld.theta), ld.theta])
    axle = sp.Matrix([P_d_sb[0] - c * ct, P_d_sb[1] - c * st, ld.theta])
    p23 = sp.Matrix([ld.x - c * ct + fs.sigma * sp.cos(fs.phi + ld.theta),
                     ld.x - c * st + fs.sigma * sp.sin(fs.phi + ld.theta), ld.theta])
    p23_typo_fixed = p23.copy()
    p23_typo_fixed[1] = ld.y - c * st + fs.sigma * sp.sin(fs.phi + ld.theta)
    pf_true = sp.Matrix([ld.x + fs.sigma * sp.cos(fs.phi + ld.theta) - c * sp.cos(fo.theta),
                         ld.y + fs.sigma * sp.sin(fs.phi + ld.theta) - c * sp.sin(fo.theta),
                         fo.theta])
    return DesiredPointModel(
        ld, fo, c, fs, x_d, y_d, P_d, P_d_sb, phi_d_def, phi_d_printed, phi_d_residual,
        P_d_dot, P_d_dot_printed, sp.simplify(P_d_dot_printed - P_d_dot), p22, axle,
        sp.simplify(p22 - axle), sp.simplify(axle[:2, 0] - P_d_sb), p23, pf_true,
        sp.simplify(p23_typo_fixed - pf_true))


@dataclass(frozen=True)
class CartesianErrorModel(_Immutable):
    """Follower-frame errors (2.7)/(3.36) and their dynamics (3.37), (2.10).

    Attributes
    ----------
    leader, follower : RobotSymbols
    c : Symbol
    symbols : FormationSymbols
    theta_d, omega_d : Symbol
        Reference heading ``theta_f^d`` (rad) and its rate (rad/s).
    x_fe, y_fe, theta_fe : Symbol
        Names for the errors (used to write (3.37) in closed form).
    alpha : Expr
        ``theta_l - theta_f`` (2.8).
    P_c : Matrix (2, 1)
        Desired front point (2.1) with ``(x_d, y_d) = sigma_d (cos phi_d, sin phi_d)``.
    P_of : Matrix (2, 1)
        Follower front point (2.5).
    P_of_dot : Matrix (2, 1)
        (2.6).
    errors : Matrix (3, 1)
        (2.7): ``R(theta_f)^T (P_c - P_of)`` and ``theta_d - theta_f``, in the poses.
    errors_sb : Matrix (3, 1)
        (3.36): ``sigma_d cos(phi_d + alpha) - sigma cos(phi + alpha)``, ... in ``sigma, phi``.
    errors_sb_residual : Matrix (3, 1)
        (3.36) minus (2.7) after writing the follower's pose in ``(sigma, phi)``: zero.
    error_rates : Matrix (3, 1)
        Derivative of ``errors`` along both unicycles (``sigma_d``, ``phi_d`` constant).
    error_rates_printed_3_37 : Matrix (3, 1)
        (3.37) as printed, in ``x_fe, y_fe`` symbols.
    rates_3_37_residual : Matrix (3, 1)
        (3.37) (errors substituted) minus the derived rates: zero.
    error_rates_printed_2_10 : Matrix (3, 1)
        (2.10) as printed.
    rates_2_10_residual : Matrix (3, 1)
        (2.10) minus (3.37) (= minus the derived rates), in the error symbols:
        ``(0, omega_f (2 c + 2 x_fe - 1), 0)``.
    """

    leader: RobotSymbols
    follower: RobotSymbols
    c: sp.Symbol
    symbols: FormationSymbols
    theta_d: sp.Symbol
    omega_d: sp.Symbol
    x_fe: sp.Symbol
    y_fe: sp.Symbol
    theta_fe: sp.Symbol
    alpha: sp.Expr
    P_c: sp.Matrix
    P_of: sp.Matrix
    P_of_dot: sp.Matrix
    errors: sp.Matrix
    errors_sb: sp.Matrix
    errors_sb_residual: sp.Matrix
    error_rates: sp.Matrix
    error_rates_printed_3_37: sp.Matrix
    rates_3_37_residual: sp.Matrix
    error_rates_printed_2_10: sp.Matrix
    rates_2_10_residual: sp.Matrix

    @property
    def error_symbols(self) -> dict:
        """``{x_fe: errors[0], y_fe: errors[1], theta_fe: errors[2]}`` (pose expressions)."""
        return {self.x_fe: self.errors[0], self.y_fe: self.errors[1],
                self.theta_fe: self.errors[2]}


@cache
def cartesian_error_dynamics() -> CartesianErrorModel:
    """Derive the follower-frame errors (2.7)/(3.36) and their dynamics (3.37)."""
    ld, fo, c, fs = robot_symbols("l"), robot_symbols("f"), offset_symbol(), formation_symbols()
    theta_d, omega_d = sp.symbols("theta_d omega_d", real=True)
    x_fe, y_fe, theta_fe = sp.symbols("x_fe y_fe theta_fe", real=True)
    alpha = ld.theta - fo.theta
    P_l = sp.Matrix([ld.x, ld.y])
    P_c = P_l + fs.sigma_d * sp.Matrix([sp.cos(fs.phi_d + ld.theta),
                                        sp.sin(fs.phi_d + ld.theta)])
    P_of = sp.Matrix([fo.x + c * sp.cos(fo.theta), fo.y + c * sp.sin(fo.theta)])
    rates = {**ld.rates, **fo.rates, theta_d: omega_d}
    P_of_dot = sp.expand(time_derivative(P_of, fo.rates))
    e_xy = rotation(fo.theta).T * (P_c - P_of)
    errors = sp.Matrix([e_xy[0], e_xy[1], theta_d - fo.theta])
    sb_form = sp.Matrix([
        fs.sigma_d * sp.cos(fs.phi_d + alpha) - fs.sigma * sp.cos(fs.phi + alpha),
        fs.sigma_d * sp.sin(fs.phi_d + alpha) - fs.sigma * sp.sin(fs.phi + alpha),
        theta_d - fo.theta])
    follower_sb = {fo.x: ld.x + fs.sigma * sp.cos(fs.phi + ld.theta) - c * sp.cos(fo.theta),
                   fo.y: ld.y + fs.sigma * sp.sin(fs.phi + ld.theta) - c * sp.sin(fo.theta)}
    sb_res = trig_simplify(sb_form - errors.subs(follower_sb))
    rates_e = time_derivative(errors, rates)
    sd, pd, wl, vl, wf, vf = fs.sigma_d, fs.phi_d, ld.omega, ld.v, fo.omega, fo.v
    p337 = sp.Matrix([
        vl * sp.cos(alpha) + wf * y_fe - vf - sd * wl * sp.sin(pd + alpha),
        vl * sp.sin(alpha) - wf * x_fe - c * wf + sd * wl * sp.cos(pd + alpha),
        omega_d - wf])
    xd, yd = sd * sp.cos(pd), sd * sp.sin(pd)
    p210 = sp.Matrix([
        (vl - yd * wl) * sp.cos(alpha) - xd * wl * sp.sin(alpha) - vf + wf * y_fe,
        (vl - yd * wl) * sp.sin(alpha) + xd * wl * sp.cos(alpha) - wf + wf * (c + x_fe),
        omega_d - wf])
    sub_e = {x_fe: errors[0], y_fe: errors[1]}
    r337 = trig_simplify(p337.subs(sub_e) - rates_e)
    # (3.37) is now proven equal to the derived rates (r337 = 0), so the residual of (2.10)
    # can be written in the error symbols as (2.10) minus (3.37)
    r210 = (p210 - p337).applyfunc(lambda e: sp.factor(trig_simplify(e)))
    return CartesianErrorModel(ld, fo, c, fs, theta_d, omega_d, x_fe, y_fe, theta_fe, alpha,
                               P_c, P_of, P_of_dot, errors, sb_form, sb_res, rates_e, p337, r337,
                               p210, r210)


@dataclass(frozen=True)
class LeaderFrameErrors(_Immutable):
    """The PID errors (3.35): actual minus desired front point in the leader's frame.

    Attributes
    ----------
    errors : Matrix (2, 1)
        ``R(theta_l)^T (P_f - P_d)`` in the poses.
    errors_sb : Matrix (2, 1)
        ``(sigma cos phi - sigma_d cos phi_d, sigma sin phi - sigma_d sin phi_d)`` (3.35).
    residual : Matrix (2, 1)
        ``errors_sb`` minus ``errors`` with the follower's pose in ``(sigma, phi)``: zero.
    """

    leader: RobotSymbols
    follower: RobotSymbols
    c: sp.Symbol
    symbols: FormationSymbols
    errors: sp.Matrix
    errors_sb: sp.Matrix
    residual: sp.Matrix


@cache
def leader_frame_errors() -> LeaderFrameErrors:
    """Derive the leader-frame errors (3.35) from the front point and the desired point."""
    ld, fo, c, fs = robot_symbols("l"), robot_symbols("f"), offset_symbol(), formation_symbols()
    P_l = sp.Matrix([ld.x, ld.y])
    P_d = P_l + fs.sigma_d * sp.Matrix([sp.cos(fs.phi_d + ld.theta),
                                        sp.sin(fs.phi_d + ld.theta)])
    P_f = sp.Matrix([fo.x + c * sp.cos(fo.theta), fo.y + c * sp.sin(fo.theta)])
    errors = rotation(ld.theta).T * (P_f - P_d)
    sb = sp.Matrix([fs.sigma * sp.cos(fs.phi) - fs.sigma_d * sp.cos(fs.phi_d),
                    fs.sigma * sp.sin(fs.phi) - fs.sigma_d * sp.sin(fs.phi_d)])
    follower_sb = {fo.x: ld.x + fs.sigma * sp.cos(fs.phi + ld.theta) - c * sp.cos(fo.theta),
                   fo.y: ld.y + fs.sigma * sp.sin(fs.phi + ld.theta) - c * sp.sin(fo.theta)}
    return LeaderFrameErrors(ld, fo, c, fs, errors, sb,
                             trig_simplify(sb - errors.subs(follower_sb)))
