"""Control laws written by the reader, as plain Python functions, run by :func:`simulate`.

The three laws of the thesis are compiled into the simulation kernel. A new law
needs no change to the kernel: write it as a function in the book's notation and
wrap it in a :class:`FunctionLaw`. It then goes wherever a controller goes (a
follower of a scenario, ``Scenario.with_follower``), and :func:`formation_lib.simulate`
returns the usual :class:`~formation_lib.SimulationResult`.

The function's signature::

    law(t, pose_f, pose_l, u_l, z_d, c, state) -> (u_f, state_rate)

with ``t`` the time (s); ``pose_f`` and ``pose_l`` the follower's and its leader's
poses ``(x, y, theta)`` (m, m, rad); ``u_l`` the leader's input ``(v_l, omega_l)``
(m/s, rad/s); ``z_d`` the desired ``(sigma_d, phi_d)`` (m, rad); ``c`` the follower's
front-point offset (m); ``state`` the law's own state (a float array of
``n_states`` entries, empty for a static law). It returns the follower's input
``u_f = (v_f, omega_f)`` and the state's time derivative (same length as ``state``).

A proportional law on the front point, in a few lines:

>>> import numpy as np
>>> import formation_lib as fl
>>> from formation_lib import _laws
>>> def proportional(t, pose_f, pose_l, u_l, z_d, c, state, k=2.0):
...     px, py = _laws.front_point.py_func(*pose_f, c)
...     dx, dy = _laws.desired_point.py_func(*pose_l, *z_d)
...     vx, vy = _laws.desired_point_velocity.py_func(pose_l[2], *u_l, *z_d)
...     v, w = _laws.front_point_inverse.py_func(pose_f[2], vx + k * (dx - px),
...                                             vy + k * (dy - py), c)
...     return (v, w), ()
>>> scenario = fl.load_scenario("line-bs").with_follower(
...     "F1", controller=fl.FunctionLaw(proportional, name="P"))
>>> result = fl.simulate(scenario)
>>> bool(abs(result["F1"].e_sigma[-1]) < 1e-3)
True

How it runs: the closed loop is integrated by the same fixed-step fourth-order
Runge-Kutta scheme as the kernel, at the scenario's ``dt``, with the same
recording; robots are evaluated in the kernel's topological order, so a follower
of a user-written law sees that law's input as its leader's. The built-in laws in
the same scenario are evaluated by the compiled kernel, one robot at a time; the
user's function is called from Python, so a 10 s run at 1 ms takes a few seconds
instead of tens of milliseconds. Realism features that the kernel applies inside its
loop (sampled-data control, noise, the safety filter) are not available with a
user-written law and are refused up front; input limits and disturbances are.

Errors are the simulator's: a function that returns the wrong shape raises
:class:`~formation_lib.ParameterError` naming the robot and the time; NaN or
infinity in what it returns stops the run with
:class:`~formation_lib.SimulationDiverged` (when, which robot, why).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from . import _kernel as K
from . import _laws as law
from .controllers import Controller
from .errors import ParameterError

__all__ = ["FunctionLaw", "Law"]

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
        Initial state (default zeros).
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
        return np.zeros(self.n_states) if self.initial is None else np.array(self.initial)

    def control(self, leader_pose, follower_pose, leader_input, sigma_d: float,
                phi_d: float, c: float, state=None, t: float = 0.0):
        """Evaluate the law once (same arguments as the built-in laws' ``control``)."""
        from .controllers import ControlOutput

        st = self.initial_state() if state is None else np.asarray(state, dtype=float)
        u, rate = _call(self, "follower", t, np.asarray(follower_pose, float),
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


def _call(ctrl: FunctionLaw, robot: str, t: float, pose_f, pose_l, u_l, z_d, c, state):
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


def uses_function_laws(scenario) -> bool:
    """Whether any follower of ``scenario`` runs a :class:`FunctionLaw`."""
    return any(isinstance(f.controller, FunctionLaw) for f in scenario.followers)


def check_supported(scenario) -> None:
    """Refuse, up front, the kernel-only features a user-written law cannot use."""
    refused = []
    if scenario.sampling_rate is not None:
        refused.append("[sampling]")
    if scenario.noise is not None:
        refused.append("[noise]")
    if scenario.obstacles:
        refused.append("[[obstacles]]")
    if any(f.safety is not None for f in scenario.followers):
        refused.append("[safety]")
    if refused:
        raise ParameterError(f"scenario {scenario.name!r}: {', '.join(refused)} cannot be used "
                             "with a user-written law (FunctionLaw); remove them or use a "
                             "built-in controller")


def integrate(form, scenario, record_every: int, n_rec: int) -> tuple[np.ndarray, ...]:
    """RK4 of the closed loop with user-written laws; returns the recorded arrays and status.

    ``form`` is the scenario's :class:`~formation_lib.simulator.Formation`. The output
    arrays have the layout of the kernel's (one batch member).
    """
    names = form.names
    n = len(names)
    ns = 3 + K.N_CTRL
    dt = scenario.dt
    n_steps = scenario.n_steps
    user = [i for i, ctrl in enumerate(form.controllers) if isinstance(ctrl, FunctionLaw)]
    # The kernel evaluates the built-in robots; each user-law robot is handed to it as a
    # leader with a constant input, the one its law has just returned. A user robot's
    # input needs its leader's, so the robots are settled level by level: a user robot
    # at depth d (d user robots on its path to the root, itself included) is right after
    # pass d, and one last pass gets every built-in robot below them right.
    depth = {}
    for i in user:
        d, j = 0, i
        while j > 0:
            d += j in user
            j = int(form.parent[j])
        depth[i] = d
    levels = [[i for i in user if depth[i] == d] for d in range(1, max(depth.values()) + 1)]
    kind = form.kind.copy()
    params = form.params.copy()
    for i in user:
        kind[i] = K.KIND_MOTION
        params[i] = 0.0
        params[i, 0] = K.MOTION_CONSTANT
    X = np.zeros((n, ns))
    X[:, :3] = form.poses
    K._init_controller(X, form.parent, kind, params, form.sigma_d, form.phi_d, form.c,
                       form.ext)
    for i in user:
        X[i, 3:3 + form.controllers[i].n_states] = form.controllers[i].initial_state()
    A = np.empty((K.MAX_CONSTRAINTS, 3))
    b = np.empty(K.MAX_CONSTRAINTS)
    held = np.zeros((n, 2))
    ext = form.ext
    sat = law.saturate_inputs.py_func
    sep = law.separation_bearing.py_func
    wrap = law.wrap.py_func

    def rhs(t, X, t_seg, U, SIG, AUX):
        dX = np.empty_like(X)
        rates = {}
        for level in levels:
            K._rhs(t, X, form.parent, kind, params, form.sigma_d, form.phi_d, form.c, ext,
                   form.obstacles, 0, form.segments, 0, held, dX, U, AUX, SIG, A, b, t_seg)
            for i in level:
                j = int(form.parent[i])
                ctrl = form.controllers[i]
                u, rates[i] = _call(ctrl, names[i], t, X[i, :3].copy(), X[j, :3].copy(),
                                    U[j].copy(), np.array([form.sigma_d[i], form.phi_d[i]]),
                                    ext[i, K.X_CMODEL], X[i, 3:3 + ctrl.n_states].copy())
                v, w = sat(float(u[0]), float(u[1]), ext[i, K.X_VMAX], ext[i, K.X_WMAX],
                           ext[i, K.X_WHEEL_R], ext[i, K.X_TRACK], ext[i, K.X_WHEEL_MAX])
                phase = law.TWO_PI * ext[i, K.X_DIST_FREQ] * t
                params[i, 1] = v + ext[i, K.X_DV_BIAS] + ext[i, K.X_DV_AMP] * np.sin(phase)
                params[i, 2] = w + ext[i, K.X_DW_BIAS] + ext[i, K.X_DW_AMP] * np.sin(phase)
        K._rhs(t, X, form.parent, kind, params, form.sigma_d, form.phi_d, form.c, ext,
               form.obstacles, 0, form.segments, 0, held, dX, U, AUX, SIG, A, b, t_seg)
        for i in user:
            j = int(form.parent[i])
            dX[i, 3:] = 0.0
            dX[i, 3:3 + len(rates[i])] = rates[i]
            sigma, phi = sep(X[j, 0], X[j, 1], X[j, 2], X[i, 0], X[i, 1], X[i, 2], form.c[i])
            SIG[i, :4] = (sigma, phi, form.sigma_d[i] - sigma, wrap(form.phi_d[i] - phi))
            SIG[i, 5] = 0.0
        return dX

    T = np.full(n_rec, np.nan)
    Xo = np.full((n_rec, n, 3), np.nan)
    Uo = np.full((n_rec, n, 2), np.nan)
    So = np.full((n_rec, n, K.N_SIG), np.nan)
    Ao = np.full((n_rec, n, K.N_AUX), np.nan)
    Co = np.full((n_rec, n, K.N_CTRL), np.nan)
    status = np.array([K.OK, -1, -1, 0], dtype=np.int64)
    U = np.zeros((n, 2))
    SIG = np.zeros((n, K.N_SIG))
    AUX = np.zeros((n, K.N_AUX))
    trash_U, trash_S, trash_A = np.zeros((n, 2)), np.zeros((n, K.N_SIG)), np.zeros((n, K.N_AUX))
    FX, FY = np.zeros(n), np.zeros(n)
    order_x, order_y = np.arange(n, dtype=float), np.arange(n, dtype=float)
    rec = 0
    for step in range(n_steps + 1):
        t = step * dt
        k1 = rhs(t, X, t + 0.5 * dt, U, SIG, AUX)
        bad = _first_bad(X, U, SIG, scenario.sigma_min)
        if bad is not None:
            code, robot = bad
            status[:] = (code, step, robot, rec)
            break
        if step % record_every == 0:
            K._min_distances(X, form.c, form.kind, SIG, FX, FY, order_x, order_y)
            T[rec] = t
            Xo[rec] = X[:, :3]
            Xo[rec, :, 2] = law.wrap.py_func(X[:, 2])
            Uo[rec] = U
            So[rec] = SIG
            Ao[rec] = AUX
            Co[rec] = X[:, 3:]
            rec += 1
        if step == n_steps:
            status[3] = rec
            break
        h = dt
        k2 = rhs(t + 0.5 * h, X + 0.5 * h * k1, t + 0.5 * h, trash_U, trash_S, trash_A)
        k3 = rhs(t + 0.5 * h, X + 0.5 * h * k2, t + 0.5 * h, trash_U, trash_S, trash_A)
        k4 = rhs(t + h, X + h * k3, t + 0.5 * h, trash_U, trash_S, trash_A)
        X = X + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return T, Xo, Uo, So, Ao, Co, status


def _first_bad(X, U, SIG, sigma_min: float):
    """The kernel's ``_check``: the first robot (topological order) that fails, and why."""
    if (np.isfinite(X).all() and np.isfinite(U).all() and np.abs(X[:, :2]).max() <= K.STATE_BOUND
            and np.abs(U[:, 0]).max() <= K.SPEED_BOUND
            and np.abs(U[:, 1]).max() <= K.TURN_RATE_BOUND
            and (SIG[1:, 0] >= sigma_min).all()):
        return None
    for i in range(X.shape[0]):
        if not (np.all(np.isfinite(X[i])) and np.all(np.isfinite(U[i]))):
            return K.NON_FINITE, i
        if abs(X[i, 0]) > K.STATE_BOUND or abs(X[i, 1]) > K.STATE_BOUND:
            return K.UNBOUNDED, i
        if abs(U[i, 0]) > K.SPEED_BOUND:
            return K.TOO_FAST, i
        if abs(U[i, 1]) > K.TURN_RATE_BOUND:
            return K.TOO_FAST_TURN, i
        if i > 0 and not (SIG[i, 0] >= sigma_min):
            return K.SINGULAR, i
    return None
