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

import numpy as np

from . import _kernel as K
from . import _laws as law
from .controllers import FunctionLaw, Law, _call_law
from .errors import ParameterError

# FunctionLaw and Law live in controllers, which builds a FunctionLaw from a spec and must
# not import this module back (no import cycles); this module runs them.
__all__ = ["FunctionLaw", "Law"]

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
        params[i, K.P_MOTION_KIND] = K.MOTION_CONSTANT
    X = np.zeros((n, ns))
    X[:, :3] = form.poses
    K._init_controller(X, form.parent, kind, params, form.sigma_d, form.phi_d, form.c,
                       form.ext)
    for i in user:
        X[i, 3:3 + form.controllers[i].n_states] = form.controllers[i].initial_state()
    A = np.empty((K.MAX_CONSTRAINTS, 3))
    b = np.empty(K.MAX_CONSTRAINTS)
    held = np.zeros((n, 2))
    trig = np.zeros((n, 4))
    K._fill_phi_d_trig(form.phi_d, trig)
    ext = form.ext
    sat = law.saturate_inputs.py_func
    sep = law.separation_bearing.py_func
    wrap = law.wrap.py_func

    def rhs(t, X, t_seg, U, SIG, AUX):
        dX = np.empty_like(X)
        rates = {}
        for level in levels:
            K._rhs(t, X, form.parent, kind, params, form.sigma_d, form.phi_d, form.c, ext,
                   form.obstacles, 0, form.segments, 0, held, dX, U, AUX, SIG, A, b, trig, 1, t_seg)
            for i in level:
                j = int(form.parent[i])
                ctrl = form.controllers[i]
                u, rates[i] = _call_law(ctrl, names[i], t, X[i, :3].copy(), X[j, :3].copy(),
                                    U[j].copy(), np.array([form.sigma_d[i], form.phi_d[i]]),
                                    ext[i, K.X_CMODEL], X[i, 3:3 + ctrl.n_states].copy())
                v, w = sat(float(u[0]), float(u[1]), ext[i, K.X_VMAX], ext[i, K.X_WMAX],
                           ext[i, K.X_WHEEL_R], ext[i, K.X_TRACK], ext[i, K.X_WHEEL_MAX])
                phase = law.TWO_PI * ext[i, K.X_DIST_FREQ] * t
                params[i, K.P_CONST_V] = (v + ext[i, K.X_DV_BIAS]
                                          + ext[i, K.X_DV_AMP] * np.sin(phase))
                params[i, K.P_CONST_OMEGA] = (w + ext[i, K.X_DW_BIAS]
                                              + ext[i, K.X_DW_AMP] * np.sin(phase))
        K._rhs(t, X, form.parent, kind, params, form.sigma_d, form.phi_d, form.c, ext,
               form.obstacles, 0, form.segments, 0, held, dX, U, AUX, SIG, A, b, trig, 1, t_seg)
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
            K._min_distances(X, trig, form.c, form.kind, SIG, FX, FY, order_x, order_y)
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
