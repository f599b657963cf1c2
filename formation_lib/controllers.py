"""Follower controllers: integral (terminal) sliding mode, PID, backstepping, and a law of
the reader's own (:class:`FunctionLaw`, run by :mod:`formation_lib.user_laws`).

Each controller is a small frozen dataclass holding its gains and options.
They share one interface:

* :meth:`Controller.control` evaluates the law once, for given poses and the
  leader's input, and returns the follower's input, the rate of change of the
  controller's internal state and its internals (sliding variable, errors,
  Lyapunov function);
* :attr:`Controller.n_states`, :meth:`Controller.initial_state` describe the
  internal state (integrals, filter states, reference heading);
* :meth:`Controller.from_spec` builds one from a scenario dictionary.

The numbers are computed by the same compiled code the simulator runs, so
what a notebook evaluates is what the simulator integrates.

Where the printed law in the thesis is wrong or unstable, the corrected law is
the default and the printed one is selectable (``variant="printed"``) so the
book can show it failing. The analysis lives in the book's chapter 3 and in
:mod:`formation_lib.symbolic`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar

import numpy as np

from . import _kernel as K
from . import _laws as law
from . import _rules, geometry
from ._checks import check_ratio
from .errors import ParameterError, check_finite, check_positive

__all__ = [
    "Controller",
    "ControlOutput",
    "IntegralSlidingMode",
    "PID",
    "Backstepping",
    "FunctionLaw",
    "Law",
    "controller_from_spec",
    "CONTROLLER_KINDS",
]


@dataclass(frozen=True)
class ControlOutput:
    """Result of one evaluation of a follower control law.

    Attributes
    ----------
    u : ndarray, shape (2,)
        Follower input ``(v_f, omega_f)`` in m/s and rad/s.
    state_rate : ndarray, shape (n_states,)
        Time derivative of the controller's internal state.
    internals : dict
        Named internal signals (for example ``S_sigma``, ``S_phi`` for ISM).
    sigma, phi : float
        Separation (m) and bearing (rad) at which the law was evaluated.
    """

    u: np.ndarray
    state_rate: np.ndarray
    internals: dict
    sigma: float
    phi: float


@dataclass(frozen=True)
class Controller:
    """Base class of the follower controllers (not used directly)."""

    kind_code: ClassVar[int] = -1
    spec_kind: ClassVar[str] = ""
    n_states: ClassVar[int] = 0
    internal_names: ClassVar[tuple[str, ...]] = ()
    state_names: ClassVar[tuple[str, ...]] = ()
    #: The kernel's parameter row, ``(column, value)`` pairs read by ``_rules.column_value``
    #: by scenario key; exported to the engine, which fills its rows from the same table.
    ROW: ClassVar[tuple] = ()

    def params(self) -> np.ndarray:
        """Parameter vector in the layout of the simulation kernel."""
        # by attribute, not through spec(): asdict costs ten times more, once per robot
        data = {key: getattr(self, attr) for key, attr in _SPEC_KEYS[self.spec_kind].items()}
        return _rules.fill_row(np.zeros(K.N_PARAMS), self.ROW, data)

    def spec(self) -> dict:
        """The scenario-file dictionary that rebuilds this controller."""
        out = {"kind": self.spec_kind}
        out.update(asdict(self))
        return out

    def replace(self, **changes: Any) -> Controller:
        """A copy with some parameters changed (gains, variant, options), validated again.

        Unknown names are refused with the list of allowed ones.
        """
        data = asdict(self)
        unknown = set(changes) - set(data)
        if unknown:
            raise ParameterError(
                f"{type(self).__name__} has no parameter {sorted(unknown)[0]!r}; "
                f"allowed: {', '.join(sorted(data))}")
        data.update(changes)
        return type(self)(**data)

    def initial_state(self, leader_pose, follower_pose, sigma_d: float, phi_d: float,
                      c: float) -> np.ndarray:
        """Internal state at ``t = 0`` for the given initial poses.

        Parameters
        ----------
        leader_pose, follower_pose : array_like, shape (3,)
            Poses ``(x, y, theta)`` in m, m, rad.
        sigma_d : float
            Desired separation (m), > 0.
        phi_d : float
            Desired bearing (rad).
        c : float
            Offset of the front point (m), > 0.
        """
        X, parent, kind, P, SD, PD, C = _pair(self, leader_pose, follower_pose,
                                              (0.0, 0.0), sigma_d, phi_d, c)
        flat = K.initial_state(X, parent, kind, P, SD, PD, C, K.default_ext(C))
        return flat.reshape(2, -1)[1, 3:3 + self.n_states].copy()

    def control(self, leader_pose, follower_pose, leader_input, sigma_d: float,
                phi_d: float, c: float, state=None) -> ControlOutput:
        """Evaluate the law once.

        Parameters
        ----------
        leader_pose, follower_pose : array_like, shape (3,)
            Poses ``(x, y, theta)`` in m, m, rad.
        leader_input : array_like, shape (2,)
            Leader input ``(v_l, omega_l)`` in m/s, rad/s.
        sigma_d : float
            Desired separation (m), > 0.
        phi_d : float
            Desired bearing (rad).
        c : float
            Offset of the front point (m), > 0.
        state : array_like, optional
            Internal state, named by :attr:`state_names` (integrals in m s or rad s,
            filter states in m, ``theta_d`` in rad); defaults to :meth:`initial_state`.
        """
        X, parent, kind, P, SD, PD, C = _pair(self, leader_pose, follower_pose,
                                              leader_input, sigma_d, phi_d, c)
        full = np.zeros((2, 3 + K.N_CTRL))
        full[:, :3] = X
        if state is None:
            full[1, 3:] = K.initial_state(X, parent, kind, P, SD, PD, C,
                                          K.default_ext(C)).reshape(2, -1)[1, 3:]
        else:
            st = _floats("state", state)
            if st.shape != (self.n_states,):
                raise ParameterError(
                    f"state must have {self.n_states} entries for {type(self).__name__}, "
                    f"got {st.shape[0]}")
            if not np.all(np.isfinite(st)):
                raise ParameterError(f"state must be finite, got {st.tolist()}")
            full[1, 3:3 + self.n_states] = st
        dX = np.zeros_like(full)
        U = np.zeros((2, 2))
        AUX = np.zeros((2, K.N_AUX))
        SIG = np.zeros((2, K.N_SIG))
        trig = np.zeros((2, 4))
        K._fill_phi_d_trig(PD, trig)
        K._rhs(0.0, full, parent, kind, P, SD, PD, C, K.default_ext(C), _NO_OBSTACLES, 0,
               _NO_SEGMENTS, 0, U, dX, U, AUX, SIG, np.empty((K.MAX_CONSTRAINTS, 3)),
               np.empty(K.MAX_CONSTRAINTS), trig, 1)
        internals = {name: float(AUX[1, m]) for m, name in enumerate(self.internal_names)}
        return ControlOutput(u=U[1].copy(), state_rate=dX[1, 3:3 + self.n_states].copy(),
                             internals=internals, sigma=float(SIG[1, 0]), phi=float(SIG[1, 1]))


_NO_SEGMENTS = np.zeros((1, 3))
_NO_OBSTACLES = np.zeros((1, 3))


def _floats(name: str, value) -> np.ndarray:
    """A flat float array, or a ParameterError naming ``name``."""
    if isinstance(value, (str, bytes)):
        raise ParameterError(f"{name} must be an array of numbers, got {value!r}")
    try:
        return np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be an array of numbers, got {value!r}") from None


def _pair(ctrl: Controller, leader_pose, follower_pose, leader_input, sigma_d, phi_d, c):
    lp = _floats("leader_pose", leader_pose)
    fp = _floats("follower_pose", follower_pose)
    ul = _floats("leader_input", leader_input)
    for name, arr, size in (("leader_pose", lp, 3), ("follower_pose", fp, 3),
                            ("leader_input", ul, 2)):
        if arr.shape != (size,):
            raise ParameterError(f"{name} must have {size} entries, got {arr.shape[0]}")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{name} must be finite, got {arr.tolist()}")
    check_positive("sigma_d", sigma_d, "m")
    check_finite("phi_d", phi_d)
    check_positive("c", c, "m")
    # the front point on the leader's axle centre: the bearing is undefined (the kernel
    # took it for -pi and returned a control)
    geometry.separation_bearing(lp, fp, c)
    X = np.stack([lp, fp])
    parent = np.array([-1, 0], dtype=np.int64)
    kind = np.array([K.KIND_MOTION, ctrl.kind_code], dtype=np.int64)
    P = np.zeros((2, K.N_PARAMS))
    P[0, :3] = (K.MOTION_CONSTANT, ul[0], ul[1])
    P[1] = ctrl.params()
    SD = np.array([0.0, sigma_d])
    PD = np.array([0.0, phi_d])
    C = np.array([c, c])
    return X, parent, kind, P, SD, PD, C


def _check_fields(ctrl: Controller) -> None:
    """Check a controller's fields against the scenario rules of its kind (:mod:`._rules`)."""
    table = _rules.CONTROLLERS[ctrl.spec_kind]
    attrs = table.get("attrs", {})
    for key, rule in table["fields"].items():
        attr = attrs.get(key, key)
        value = _rules.check(key, getattr(ctrl, attr), rule, ParameterError)
        # kept as Python's own number: a numpy scalar or 0-d array would reach the
        # scenario's JSON as a string (Scenario.to_json), which no loader reads back
        object.__setattr__(ctrl, attr, value.item() if isinstance(value, np.generic) else value)


@dataclass(frozen=True)
class IntegralSlidingMode(Controller):
    """Integral (terminal) sliding-mode formation control, eqs. (3.13)-(3.20).

    Sliding variable ``S = e + lambda * integral(e^{q/p})`` with
    ``e = z_d - z = (sigma_d - sigma, wrap(phi_d - phi))`` (``beta_1 = 1``,
    ``beta_2 = lambda``), and control
    ``u_f = F^{-1}(sigma, gamma) [lambda e^{q/p} + k sat(S / epsilon)]``.
    The leader's input is not used; on the surface the residual ``-L u_l`` must
    be dominated by ``k`` (see chapter 3).

    Parameters
    ----------
    lam : float
        ``lambda = beta_2 / beta_1`` (1/s), > 0. Scenario key ``lambda``.
    k : float
        Switching gain (m/s on separation, rad/s on bearing), > 0.
    epsilon : float
        Boundary-layer width (m on separation, rad on bearing: the units of ``S``),
        >= 0; 0 gives the discontinuous ``sgn``.
    q, p : int
        Positive odd integers with ``q <= p``; ``q = p`` is the integral sliding
        mode used in the thesis' runs, ``q < p`` the terminal variant.
    gain_matrix : {"diagonal", "printed"}
        ``"diagonal"`` uses ``K = k I``; ``"printed"`` uses ``[[k, 0], [k, 0]]``
        as printed after (3.18), which leaves the bearing surface without
        switching action.
    start_on_surface : bool
        If true the integral starts at ``-e(0)/lambda`` so that ``S(0) = 0`` (no
        reaching phase), which is what the thesis' stability argument assumes.
    """

    lam: float = 1.0
    k: float = 7.0
    epsilon: float = 0.01
    q: int = 1
    p: int = 1
    gain_matrix: str = "diagonal"
    start_on_surface: bool = False

    kind_code: ClassVar[int] = K.KIND_ISM
    spec_kind: ClassVar[str] = "ism"
    n_states: ClassVar[int] = 2
    internal_names: ClassVar[tuple[str, ...]] = ("S_sigma", "S_phi")
    state_names: ClassVar[tuple[str, ...]] = ("integral_sigma", "integral_phi")
    ROW: ClassVar[tuple] = ((K.P_ISM_LAMBDA, "lambda"), (K.P_ISM_K, "k"),
                            (K.P_ISM_EPSILON, "epsilon"), (K.P_ISM_RATIO, ("/", "q", "p")),
                            (K.P_ISM_PRINTED, ("==", "gain_matrix", "printed")),
                            (K.P_ISM_ON_SURFACE, ("==", "start_on_surface", True)))

    def __post_init__(self):
        _check_fields(self)
        check_ratio("", int(self.q), int(self.p))

    @property
    def ratio(self) -> float:
        """Exponent ``q/p``."""
        return self.q / self.p

    def spec(self) -> dict:
        out = super().spec()
        out["lambda"] = out.pop("lam")
        return out

    def finite_time(self, e0: float) -> float:
        """Time (s) to reach ``e = 0`` from ``e0`` on the surface, eq. (3.28).

        ``t = |e0|^{1-q/p} / (lambda (1 - q/p))``; infinite for ``q = p``
        (exponential convergence).

        Parameters
        ----------
        e0 : float
            The error on the surface at its start (m or rad), finite.
        """
        e0 = check_finite("e0", e0)  # a NaN, a string or None gave inf, or a bare error
        r = self.ratio
        if r >= 1.0:
            return float("inf")
        return abs(float(e0)) ** (1.0 - r) / (self.lam * (1.0 - r))


@dataclass(frozen=True)
class PID(Controller):
    """PID formation control on the front-point error of (3.35).

    The errors are ``E = (E_tau, E_v) = (sigma cos phi - sigma_d cos phi_d,
    sigma sin phi - sigma_d sin phi_d)``: the follower's front point minus the
    desired point, in the leader's frame. The derivative is taken through a
    first-order filter of time constant ``tau``.

    Variants
    --------
    ``"corrected"`` (default)
        The commanded front-point velocity is the desired point's velocity plus
        ``R(theta_l) [-(kp E + ki int E + kd dE/dt) + omega_l J E]``, mapped to
        ``(v, omega)`` by the inverse of the front-point velocity map. The error
        obeys ``E_dot = -(kp E + ki int E + kd dE/dt)`` in each axis: stable for
        all ``kp, ki > 0``, ``kd >= 0``, and dimensionally consistent.
    ``"printed"``
        (3.33)-(3.34) as printed, sums read as integrals and differences as
        derivatives: ``v = v_l + PID(E_tau)``, ``omega = PID(E_v)``. Positive
        feedback: it diverges.
    ``"structural"``
        The printed structure with the signs flipped to negative feedback.
        Linearised on a straight line its lateral loop is stable only if
        ``(c kp + v_l kd)(c ki + v_l kp) > (1 + c kd) v_l ki``
        (Routh-Hurwitz), which the thesis' gains violate.
    ``"rescaled"``
        The structural law with the ``1/c`` of the front-point map restored:
        ``v = v_l - PID(E_tau)``, ``c omega = -PID(E_v)``. Like the thesis' law it
        feeds forward only ``v_l``. Linearised on a straight line its lateral
        loop is stable iff ``c^2 kp ki + c v_l (kp^2 - ki) + v_l^2 kp kd > 0``,
        which holds at the thesis' gains for every speed.

    The printed, structural and rescaled variants use the leader's speed
    ``v_l`` as their only feed-forward, as the thesis' law does; the corrected
    one also feeds forward the desired point's velocity and ``omega_l``.

    Parameters
    ----------
    kp : float
        Proportional gain (1/s), >= 0.
    ki : float
        Integral gain (1/s^2), >= 0.
    kd : float
        Derivative gain (dimensionless), >= 0.
    tau : float
        Derivative-filter time constant (s), > 0.
    variant : {"corrected", "printed", "structural", "rescaled"}
    """

    kp: float = 2.0
    ki: float = 4.0
    kd: float = 0.2
    tau: float = 0.01
    variant: str = "corrected"

    kind_code: ClassVar[int] = K.KIND_PID
    spec_kind: ClassVar[str] = "pid"
    n_states: ClassVar[int] = 4
    internal_names: ClassVar[tuple[str, ...]] = ("E_tau", "E_v", "dE_tau", "dE_v")
    state_names: ClassVar[tuple[str, ...]] = ("integral_tau", "integral_v", "filter_tau",
                                              "filter_v")
    _VARIANTS: ClassVar[tuple[str, ...]] = _rules.CONTROLLERS["pid"]["fields"]["variant"][2]
    ROW: ClassVar[tuple] = ((K.P_PID_KP, "kp"), (K.P_PID_KI, "ki"), (K.P_PID_KD, "kd"),
                            (K.P_PID_TAU, "tau"),
                            (K.P_PID_VARIANT, ("index", "variant", _VARIANTS)))

    def __post_init__(self):
        _check_fields(self)



@dataclass(frozen=True)
class Backstepping(Controller):
    """Backstepping formation control, eqs. (3.36)-(3.41).

    Errors ``(x_fe, y_fe, theta_fe)`` of (3.36) with ``theta_fe = theta_d -
    theta_f``, where the reference heading ``theta_d`` is an internal state
    driven by (3.38) and starts at the follower's initial heading.

    Parameters
    ----------
    k1 : float
        Gain on ``x_fe`` (1/s), > 0.
    k2 : float
        Gain on ``y_fe`` (1/s), > 0.
    k3 : float
        Gain on ``theta_fe`` (m/(s rad)), > 0.
    variant : {"corrected", "printed"}
        ``"printed"`` keeps ``sin(phi_d + alpha)`` in ``omega_f`` of (3.40);
        ``"corrected"`` uses ``cos(phi_d + alpha)``, the term that cancels the
        ``y_fe`` dynamics so that (3.41) follows. They agree when ``omega_l = 0``.
    """

    k1: float = 10.0
    k2: float = 2.0
    k3: float = 1.0
    variant: str = "corrected"

    kind_code: ClassVar[int] = K.KIND_BS
    spec_kind: ClassVar[str] = "backstepping"
    n_states: ClassVar[int] = 1
    internal_names: ClassVar[tuple[str, ...]] = ("x_fe", "y_fe", "theta_fe", "V")
    state_names: ClassVar[tuple[str, ...]] = ("theta_d",)
    ROW: ClassVar[tuple] = ((K.P_BS_K1, "k1"), (K.P_BS_K2, "k2"), (K.P_BS_K3, "k3"),
                            (K.P_BS_PRINTED, ("==", "variant", "printed")))

    def __post_init__(self):
        _check_fields(self)



CONTROLLER_KINDS: dict[str, type[Controller]] = {
    "ism": IntegralSlidingMode,
    "pid": PID,
    "backstepping": Backstepping,
}
_ALIASES = _rules.CONTROLLER_ALIASES
#: Scenario key -> dataclass field of each kind.
_SPEC_KEYS = {kind: {key: table.get("attrs", {}).get(key, key) for key in table["keys"]}
              for kind, table in _rules.CONTROLLERS.items()}


def controller_from_spec(spec: Mapping[str, Any], where: str = "controller") -> Controller:
    """Build a controller from a scenario dictionary such as ``{"kind": "pid", "kp": 2}``.

    Parameters
    ----------
    spec : mapping or Controller
        A scenario's controller table (``{"kind": "pid", "kp": 2}``); a controller is
        returned as it is.
    where : str
        Where the table sits in the scenario, for error messages.

    Raises
    ------
    ParameterError
        Unknown kind or key, or a value out of range; the message names ``where``.
    """
    if isinstance(spec, Controller):
        return spec
    if isinstance(spec, Mapping) and spec.get("kind") == "function":
        return function_law_from_spec(dict(spec), where)
    if not isinstance(spec, Mapping):
        raise ParameterError(f"{where} must be a table like {{ kind = \"ism\", ... }}, "
                             f"got {spec!r}")
    kind = spec.get("kind")
    if kind is None:
        raise ParameterError(_rules.MESSAGES["kind_missing"].format(
            where=where, allowed=", ".join(CONTROLLER_KINDS)))
    if not isinstance(kind, str):
        raise ParameterError(_rules.MESSAGES["kind"].format(
            where=where, allowed=", ".join(CONTROLLER_KINDS), got=repr(kind)))
    kind = _ALIASES.get(kind.lower(), kind.lower())
    if kind not in CONTROLLER_KINDS:
        raise ParameterError(_rules.MESSAGES["kind"].format(
            where=where, allowed=", ".join(CONTROLLER_KINDS), got=repr(spec.get("kind"))))
    keys = _SPEC_KEYS[kind]
    kwargs = {}
    for key, value in spec.items():
        if key == "kind":
            continue
        if key not in keys:
            raise ParameterError(_rules.MESSAGES["unknown_for_kind"].format(
                where=where, key=repr(key), kind=repr(kind), allowed=", ".join(keys)))
        kwargs[keys[key]] = value
    try:
        return CONTROLLER_KINDS[kind](**kwargs)
    except ParameterError as exc:
        raise ParameterError(f"{where}.{exc}") from None


#: The signature of a user-written law (see the module docstring).
Law = Callable[..., Any]


@dataclass(frozen=True)
class FunctionLaw(Controller):
    """A follower control law written as a Python function.

    Parameters
    ----------
    law : callable
        ``law(t, pose_f, pose_l, u_l, z_d, c, state) -> (u_f, state_rate)``
        (see :mod:`formation_lib.user_laws`).
    name : str
        A label for the law (shown in messages and ``spec()``).
    states : sequence of str
        Names of the law's own states (at most 4, recorded like the built-in
        laws' states); their number is the state's length.
    initial : sequence of float, optional
        Initial state, in the law's own units (default zeros).
    """

    law: Law = field(compare=False)
    name: str = "user law"
    states: tuple[str, ...] = ()
    initial: tuple[float, ...] | None = None

    kind_code: ClassVar[int] = -2
    spec_kind: ClassVar[str] = "function"
    internal_names: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self):
        if not callable(self.law):
            raise ParameterError(f"law must be a function, got {self.law!r}")
        names = tuple(str(n) for n in self.states)
        if len(names) > K.N_CTRL:
            raise ParameterError(f"states: a user law has at most {K.N_CTRL} states, "
                                 f"got {len(names)}")
        object.__setattr__(self, "states", names)
        if self.initial is not None:
            init = tuple(float(x) for x in self.initial)
            if len(init) != len(names) or not all(np.isfinite(init)):
                raise ParameterError(f"initial must have {len(names)} finite entries (one per "
                                     f"state name), got {self.initial!r}")
            object.__setattr__(self, "initial", init)

    @property
    def n_states(self) -> int:  # type: ignore[override]
        return len(self.states)

    @property
    def state_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return self.states

    def params(self) -> np.ndarray:
        return np.zeros(K.N_PARAMS)

    def spec(self) -> dict:
        """A dictionary that rebuilds this law in Python (not in a TOML or JSON file)."""
        return {"kind": "function", "law": self.law, "name": self.name,
                "states": list(self.states),
                "initial": None if self.initial is None else list(self.initial)}

    def replace(self, **changes: Any) -> FunctionLaw:
        data = {"law": self.law, "name": self.name, "states": self.states,
                "initial": self.initial}
        unknown = set(changes) - set(data)
        if unknown:
            raise ParameterError(f"FunctionLaw has no parameter {sorted(unknown)[0]!r}; "
                                 f"allowed: {', '.join(sorted(data))}")
        data.update(changes)
        return FunctionLaw(**data)

    def initial_state(self, *args, **kwargs) -> np.ndarray:
        """The law's state at ``t = 0``: ``initial``, or zeros.

        Parameters
        ----------
        *args, **kwargs
            Ignored: the built-in laws' arguments (poses, ``sigma_d``, ``phi_d``, ``c``),
            accepted so that every controller is called the same way.
        """
        return np.zeros(self.n_states) if self.initial is None else np.array(self.initial)

    def control(self, leader_pose, follower_pose, leader_input, sigma_d: float,
                phi_d: float, c: float, state=None, t: float = 0.0):
        """Evaluate the law once (same arguments as the built-in laws' ``control``).

        Parameters
        ----------
        leader_pose, follower_pose : array_like, shape (3,)
            Poses ``(x, y, theta)`` in m, m, rad.
        leader_input : array_like, shape (2,)
            Leader input ``(v_l, omega_l)`` in m/s, rad/s.
        sigma_d : float
            Desired separation (m), > 0.
        phi_d : float
            Desired bearing (rad).
        c : float
            Offset of the front point (m), > 0.
        state : array_like, optional
            The law's state, in the law's own units (the simulator treats them as
            dimensionless numbers); default :meth:`initial_state`.
        t : float
            Time (s) passed to the law.
        """
        st = self.initial_state() if state is None else np.asarray(state, dtype=float)
        u, rate = _call_law(self, "follower", t, np.asarray(follower_pose, float),
                        np.asarray(leader_pose, float), np.asarray(leader_input, float),
                        np.array([sigma_d, phi_d]), c, st)
        sigma, phi = law.separation_bearing.py_func(*leader_pose, *follower_pose, c)
        return ControlOutput(u=u, state_rate=rate, internals={}, sigma=float(sigma),
                             phi=float(phi))


def function_law_from_spec(spec: dict, where: str) -> FunctionLaw:
    """Rebuild a :class:`FunctionLaw` from its ``spec()`` (inside a Python dictionary)."""
    allowed = {"kind", "law", "name", "states", "initial"}
    unknown = set(spec) - allowed
    if unknown:
        raise ParameterError(f"{where}: unknown key {sorted(unknown)[0]!r} for kind "
                             f"'function'; allowed: {', '.join(sorted(allowed - {'kind'}))}")
    if "law" not in spec:
        raise ParameterError(f"{where}.law is missing: a 'function' controller needs a Python "
                             "function (it cannot come from a TOML or JSON file)")
    return FunctionLaw(spec["law"], name=spec.get("name", "user law"),
                       states=tuple(spec.get("states") or ()),
                       initial=spec.get("initial"))


def _call_law(ctrl: FunctionLaw, robot: str, t: float, pose_f, pose_l, u_l, z_d, c, state):
    out = ctrl.law(t, pose_f, pose_l, u_l, z_d, c, state)
    try:
        u, rate = out
        u = np.asarray(u, dtype=float).reshape(-1)
        rate = np.asarray(rate, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError(f"the law {ctrl.name!r} of {robot!r} must return (u_f, state_rate) "
                             f"with u_f = (v, omega); at t = {t:.4g} s it returned {out!r}"
                             ) from None
    if u.shape != (2,):
        raise ParameterError(f"the law {ctrl.name!r} of {robot!r} returned u_f with "
                             f"{u.size} entries at t = {t:.4g} s; it must be (v, omega)")
    if rate.shape != (ctrl.n_states,):
        raise ParameterError(f"the law {ctrl.name!r} of {robot!r} returned a state rate with "
                             f"{rate.size} entries at t = {t:.4g} s; its state has "
                             f"{ctrl.n_states} ({', '.join(ctrl.state_names) or 'none'})")
    return u, rate
