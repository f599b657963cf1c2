"""Lockstep batch kernel (numba): every batch member advanced by the same RK4 step together.

:func:`formation_lib._kernel.run_batch` runs the single-run kernel once per batch
member. Here the members of a batch are stepped together instead: every per-member
array carries the batch index innermost (``X[robot, column, member]``), and the loops
over robots, controller kinds and feature flags sit outside the loop over members, so
that loop has no per-member branches. The arithmetic is that of
:func:`formation_lib._kernel._rhs` and ``_run_one``, through the law functions of
:mod:`formation_lib._laws` (recompiled inline from their own code, not copied), in
the same order, so a member's results equal its single run (bit for bit in the
tests' batches; they check 1e-12 relative).

Where the time goes: the loop over members is bound by the C library's ``sin``,
``cos``, ``atan2`` and ``hypot`` (about 30 calls per member and stage), which this
llvmlite cannot vectorise (no vector math library). The lockstep kernel is faster
than one kernel per member because, inlined, a heading's sine and cosine are taken
once per member and stage (LLVM merges the calls into ``sincos``) and ``wrap`` runs
without C's ``fmod`` (:func:`_wrap_exact`). Branch-free polynomial ``sin``/``atan2``
would vectorise, but change the last bits, which the boundary layer of the ISM
amplifies past 1e-12 (1.3e-11 in its inputs): not done.

Supported batches (:func:`formation_lib.simulator.simulate_batch` checks them and
falls back to the per-member kernel otherwise): the same robot tree, controller
kinds and leader motion kind in every member, continuous-time control (no
``[sampling]``, hence no delay or measurement noise), no safety filter, no
obstacles; per robot the same ISM switching form (``epsilon > 0`` or the sign
function, diagonal or printed gain matrix) and the same PID variant. Gains, poses,
formation geometry, ``c``, a model ``c``, actuator limits and disturbances may
differ between members.

The minimum distance of the signals (``SIG[..., 4]``) is not integrated: it is a
function of the recorded poses, computed after the run by :func:`min_distance`.
This module is an implementation detail.
"""

from __future__ import annotations

import types
from pathlib import Path

import numpy as np
from llvmlite import ir
from numba import njit, prange
from numba import types as nbtypes
from numba.extending import intrinsic

from . import _kernel as K
from ._jitcache import prepare_cache

# The functions below call into _laws.py and _kernel.py: their changes invalidate the cache.
prepare_cache(Path(__file__), Path(__file__).with_name("_laws.py"),
              Path(__file__).with_name("_kernel.py"))

from . import _laws as law  # noqa: E402

#: Batch members stepped together by one thread (the working set of a chunk, about
#: 60 kB for four robots, stays in the L2 cache).
CHUNK = 64

# ISM switching form (bits of ``mode``): boundary layer epsilon > 0, printed gain matrix
ISM_BOUNDARY = 1
ISM_PRINTED = 2


@intrinsic
def _fma(typingctx, a, b, c):
    """``a b + c`` rounded once (``llvm.fma``: the FMA instruction, or C's ``fma``)."""
    sig = nbtypes.float64(nbtypes.float64, nbtypes.float64, nbtypes.float64)

    def codegen(context, builder, signature, args):
        f64 = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [f64],
                                              ir.FunctionType(f64, [f64, f64, f64]))
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True, error_model="numpy", inline="always")
def _wrap_exact(angle):
    """:func:`formation_lib._laws.wrap`, bit for bit, without a call to C's ``fmod``.

    The law's ``(angle + pi) % 2 pi`` compiles to ``fmod`` plus Python's sign rule.
    ``fmod`` is exact, and so is ``x - q 2 pi`` by one FMA once ``q`` is the right
    quotient (checked and corrected below); the sign rule follows CPython's
    ``float_divmod``. Beyond ``|angle| < 2^50`` it uses ``%`` itself.
    """
    a = angle + np.pi
    x = abs(a)
    if x < 1.0e15:
        q = np.floor(x / law.TWO_PI)
        r = _fma(-q, law.TWO_PI, x)
        if r < 0.0:
            r = _fma(-(q - 1.0), law.TWO_PI, x)
        elif r >= law.TWO_PI:
            r = _fma(-(q + 1.0), law.TWO_PI, x)
        r = -r if a < 0.0 else r  # fmod(a, 2 pi), the sign of a
        if r != 0.0:
            if r < 0.0:
                r += law.TWO_PI
        else:
            r = 0.0
        w = r - np.pi
    else:
        w = a % law.TWO_PI - np.pi
    return w - law.TWO_PI * (w >= np.pi)


def _inlined_laws(module) -> types.ModuleType:
    """The njit functions of ``module`` (:mod:`formation_lib._laws`), compiled again from
    their own code with ``inline="always"``.

    Same source, same numpy functions, same arithmetic, so the same results; inlined,
    the sines and cosines that several laws take of the same angle (a heading in the
    separation, in the input map and in the pose rates) are computed once per member
    (LLVM merges the identical calls). The copies call each other through a globals
    dict that holds the copies; ``wrap`` is :func:`_wrap_exact`, its bit-identical form
    without a call.
    """
    glob = dict(vars(module))
    out = {}
    for name, obj in vars(module).items():
        py = getattr(obj, "py_func", None)
        if py is None or py.__module__ != module.__name__:
            continue
        fn = types.FunctionType(py.__code__, glob, name, py.__defaults__, py.__closure__)
        out[name] = njit(error_model="numpy", inline="always")(fn)
    out["wrap"] = _wrap_exact
    glob.update(out)
    laws = types.ModuleType(module.__name__ + "_inlined")
    for name, fn in out.items():
        setattr(laws, name, fn)
    laws.TWO_PI = module.TWO_PI
    return laws


ilaw = _inlined_laws(law)


@njit(cache=True, error_model="numpy", inline="always")
def _limit(v, w, t, lim_on, dist_on, v_max, w_max, wheel_r, track, wheel_max, freq, dv_bias,
           dv_amp, dw_bias, dw_amp):
    """Applied input from the command, as in ``_kernel._rhs``: saturated, then disturbed."""
    if lim_on == 1:
        v, w = ilaw.saturate_inputs(v, w, v_max, w_max, wheel_r, track, wheel_max)
    else:  # the default columns (no limit): same function, constant arguments
        v, w = ilaw.saturate_inputs(v, w, np.inf, np.inf, 0.0, 0.0, np.inf)
    if dist_on == 1:
        phase = law.TWO_PI * freq * t
        v += dv_bias + dv_amp * np.sin(phase)
        w += dw_bias + dw_amp * np.sin(phase)
    return v, w


@njit(cache=True, error_model="numpy", inline="always")
def _signals(xl, yl, thl, x, y, th, c, c_true, sigma_d, phi_d, cm_on):
    """Separation and bearing as the controller sees them (model ``c``), and the true
    ``(sigma, phi, e_sigma, e_phi)`` of the signals, as in ``_kernel._rhs``."""
    sigma, phi = ilaw.separation_bearing(xl, yl, thl, x, y, th, c)
    if cm_on == 1:
        true_sigma, true_phi = ilaw.separation_bearing(xl, yl, thl, x, y, th, c_true)
    else:
        true_sigma = sigma
        true_phi = phi
    return sigma, phi, true_sigma, true_phi, sigma_d - true_sigma, ilaw.wrap(phi_d - true_phi)


@njit(cache=True, error_model="numpy")
def _rhs_lockstep(t, t_seg, X, parent, kind, mode, P, P0, SD, PD, C, EXT, segments,
                  motion_const, lim_on, dist_on, cm_on, dX, U, AUX, SIG):
    """Closed-loop right-hand side of every member: :func:`formation_lib._kernel._rhs`
    with ``held`` = 0, no safety filter and no distance; arrays ``[robot, column, member]``.

    Columns that ``_rhs`` sets to zero (unused controller rates, internals and signals,
    everything of the leader but its pose rates) are zero from allocation and never
    written here.
    """
    n = X.shape[0]
    nb = X.shape[2]
    # root leader
    if motion_const == 1:
        for b in range(nb):
            v = P0[b, 1]
            w = P0[b, 2]
            th = X[0, 2, b]
            U[0, 0, b] = v
            U[0, 1, b] = w
            dX[0, 0, b] = v * np.cos(th)
            dX[0, 1, b] = v * np.sin(th)
            dX[0, 2, b] = w
    else:
        for b in range(nb):
            th = X[0, 2, b]
            v, w = K._motion_input(t, t_seg, X[0, 0, b], X[0, 1, b], th, P0[b], segments)
            U[0, 0, b] = v
            U[0, 1, b] = w
            dX[0, 0, b] = v * np.cos(th)
            dX[0, 1, b] = v * np.sin(th)
            dX[0, 2, b] = w
    for i in range(1, n):
        j = parent[i]
        k = kind[i]
        if k == K.KIND_ISM:
            boundary = (mode[i] & ISM_BOUNDARY) != 0
            printed = (mode[i] & ISM_PRINTED) != 0
            for b in range(nb):
                th = X[i, 2, b]
                thl = X[j, 2, b]
                c = EXT[i, K.X_CMODEL, b]
                sigma, phi, s0, s1, s2, s3 = _signals(X[j, 0, b], X[j, 1, b], thl, X[i, 0, b],
                                                      X[i, 1, b], th, c, C[i, b], SD[i, b],
                                                      PD[i, b], cm_on)
                SIG[i, 0, b] = s0
                SIG[i, 1, b] = s1
                SIG[i, 2, b] = s2
                SIG[i, 3, b] = s3
                e_s = SD[i, b] - sigma
                e_p = ilaw.wrap(PD[i, b] - phi)
                lam = P[i, 0, b]
                gain = P[i, 1, b]
                eps = P[i, 2, b]
                ratio = P[i, 3, b]
                s_s = e_s + lam * X[i, 3, b]
                s_p = e_p + lam * X[i, 4, b]
                if boundary:
                    sw_s = ilaw.saturation(s_s, eps)
                    sw_p = ilaw.saturation(s_p, eps)
                else:
                    sw_s = np.sign(s_s)
                    sw_p = np.sign(s_p)
                if printed:
                    sw_p = sw_s
                gamma = ilaw.relative_gamma(phi, thl, th)
                v, w = ilaw.ism_law(sigma, phi, gamma, e_s, e_p, s_s, s_p, lam, gain, gain,
                                    sw_s, sw_p, ratio, c)
                dX[i, 3, b] = ilaw.signed_power(e_s, ratio)
                dX[i, 4, b] = ilaw.signed_power(e_p, ratio)
                AUX[i, 0, b] = s_s
                AUX[i, 1, b] = s_p
                v, w = _limit(v, w, t, lim_on, dist_on, EXT[i, K.X_VMAX, b],
                              EXT[i, K.X_WMAX, b], EXT[i, K.X_WHEEL_R, b], EXT[i, K.X_TRACK, b],
                              EXT[i, K.X_WHEEL_MAX, b], EXT[i, K.X_DIST_FREQ, b],
                              EXT[i, K.X_DV_BIAS, b], EXT[i, K.X_DV_AMP, b],
                              EXT[i, K.X_DW_BIAS, b], EXT[i, K.X_DW_AMP, b])
                U[i, 0, b] = v
                U[i, 1, b] = w
                dX[i, 0, b] = v * np.cos(th)
                dX[i, 1, b] = v * np.sin(th)
                dX[i, 2, b] = w
        elif k == K.KIND_PID:
            variant = mode[i]
            for b in range(nb):
                th = X[i, 2, b]
                thl = X[j, 2, b]
                c = EXT[i, K.X_CMODEL, b]
                sigma, phi, s0, s1, s2, s3 = _signals(X[j, 0, b], X[j, 1, b], thl, X[i, 0, b],
                                                      X[i, 1, b], th, c, C[i, b], SD[i, b],
                                                      PD[i, b], cm_on)
                SIG[i, 0, b] = s0
                SIG[i, 1, b] = s1
                SIG[i, 2, b] = s2
                SIG[i, 3, b] = s3
                kp = P[i, 0, b]
                ki = P[i, 1, b]
                kd = P[i, 2, b]
                tau = P[i, 3, b]
                et, ev = ilaw.leader_frame_errors(sigma, phi, SD[i, b], PD[i, b])
                d_t = (et - X[i, 5, b]) / tau
                d_v = (ev - X[i, 6, b]) / tau
                vl = U[j, 0, b]
                if variant == 0:
                    wl = U[j, 1, b]
                    v, w = ilaw.pid_task_space_law(et, ev, X[i, 3, b], X[i, 4, b], d_t, d_v,
                                                   kp, ki, kd, thl, th, vl, wl, SD[i, b],
                                                   PD[i, b], c)
                elif variant == 1:
                    v, w = ilaw.pid_printed_law(et, ev, X[i, 3, b], X[i, 4, b], d_t, d_v,
                                                kp, ki, kd, vl, 1.0)
                elif variant == 2:
                    v, w = ilaw.pid_printed_law(et, ev, X[i, 3, b], X[i, 4, b], d_t, d_v,
                                                kp, ki, kd, vl, -1.0)
                else:
                    v, w = ilaw.pid_rescaled_law(et, ev, X[i, 3, b], X[i, 4, b], d_t, d_v,
                                                 kp, ki, kd, vl, c)
                dX[i, 3, b] = et
                dX[i, 4, b] = ev
                dX[i, 5, b] = d_t
                dX[i, 6, b] = d_v
                AUX[i, 0, b] = et
                AUX[i, 1, b] = ev
                AUX[i, 2, b] = d_t
                AUX[i, 3, b] = d_v
                v, w = _limit(v, w, t, lim_on, dist_on, EXT[i, K.X_VMAX, b],
                              EXT[i, K.X_WMAX, b], EXT[i, K.X_WHEEL_R, b], EXT[i, K.X_TRACK, b],
                              EXT[i, K.X_WHEEL_MAX, b], EXT[i, K.X_DIST_FREQ, b],
                              EXT[i, K.X_DV_BIAS, b], EXT[i, K.X_DV_AMP, b],
                              EXT[i, K.X_DW_BIAS, b], EXT[i, K.X_DW_AMP, b])
                U[i, 0, b] = v
                U[i, 1, b] = w
                dX[i, 0, b] = v * np.cos(th)
                dX[i, 1, b] = v * np.sin(th)
                dX[i, 2, b] = w
        else:
            for b in range(nb):
                th = X[i, 2, b]
                thl = X[j, 2, b]
                c = EXT[i, K.X_CMODEL, b]
                sigma, phi, s0, s1, s2, s3 = _signals(X[j, 0, b], X[j, 1, b], thl, X[i, 0, b],
                                                      X[i, 1, b], th, c, C[i, b], SD[i, b],
                                                      PD[i, b], cm_on)
                SIG[i, 0, b] = s0
                SIG[i, 1, b] = s1
                SIG[i, 2, b] = s2
                SIG[i, 3, b] = s3
                k1 = P[i, 0, b]
                k2 = P[i, 1, b]
                k3 = P[i, 2, b]
                x_fe, y_fe, th_fe = ilaw.follower_frame_errors(sigma, phi, SD[i, b], PD[i, b],
                                                               thl, th, X[i, 3, b])
                v, w, thd_dot = ilaw.backstepping_law(x_fe, y_fe, th_fe, thl - th, U[j, 0, b],
                                                      U[j, 1, b], SD[i, b], PD[i, b], k1, k2,
                                                      k3, c, P[i, 3, b])
                dX[i, 3, b] = thd_dot
                AUX[i, 0, b] = x_fe
                AUX[i, 1, b] = y_fe
                AUX[i, 2, b] = th_fe
                AUX[i, 3, b] = ilaw.backstepping_lyapunov(x_fe, y_fe, th_fe, k2, k3, c)
                v, w = _limit(v, w, t, lim_on, dist_on, EXT[i, K.X_VMAX, b],
                              EXT[i, K.X_WMAX, b], EXT[i, K.X_WHEEL_R, b], EXT[i, K.X_TRACK, b],
                              EXT[i, K.X_WHEEL_MAX, b], EXT[i, K.X_DIST_FREQ, b],
                              EXT[i, K.X_DV_BIAS, b], EXT[i, K.X_DV_AMP, b],
                              EXT[i, K.X_DW_BIAS, b], EXT[i, K.X_DW_AMP, b])
                U[i, 0, b] = v
                U[i, 1, b] = w
                dX[i, 0, b] = v * np.cos(th)
                dX[i, 1, b] = v * np.sin(th)
                dX[i, 2, b] = w


@njit(cache=True, error_model="numpy")
def _run_chunk(b0, b1, X0, parent, kind, mode, P, SD, PD, C, EXT, segments, motion_const,
               lim_on, dist_on, cm_on, dt, n_steps, record_every, sigma_min,
               T_out, X_out, U_out, SIG_out, AUX_out, XC_out, status):
    """Members ``b0 <= b < b1`` in lockstep: ``_run_one`` of :mod:`formation_lib._kernel`
    with ``sampled`` = 0, each member stopping (and freezing) at its own divergence."""
    n = X0.shape[1]
    ns = 3 + K.N_CTRL
    nb = b1 - b0
    # batch-innermost copies of the member arrays
    Pl = np.empty((n, K.N_PARAMS, nb))
    P0 = np.empty((nb, K.N_PARAMS))
    SDl = np.empty((n, nb))
    PDl = np.empty((n, nb))
    Cl = np.empty((n, nb))
    EXTl = np.empty((n, K.N_EXT, nb))
    X = np.zeros((n, ns, nb))
    Xi = np.zeros((n, ns))
    for bb in range(nb):
        b = b0 + bb
        for i in range(n):
            for m in range(K.N_PARAMS):
                Pl[i, m, bb] = P[b, i, m]
            for m in range(K.N_EXT):
                EXTl[i, m, bb] = EXT[b, i, m]
            SDl[i, bb] = SD[b, i]
            PDl[i, bb] = PD[b, i]
            Cl[i, bb] = C[b, i]
            for m in range(ns):
                Xi[i, m] = 0.0
            for m in range(3):
                Xi[i, m] = X0[b, i, m]
        for m in range(K.N_PARAMS):
            P0[bb, m] = P[b, 0, m]
        K._init_controller(Xi, parent, kind, P[b], SD[b], PD[b], C[b], EXT[b])
        for i in range(n):
            for m in range(ns):
                X[i, m, bb] = Xi[i, m]
    Xs = np.empty_like(X)
    k1 = np.zeros_like(X)
    k2 = np.zeros_like(X)
    k3 = np.zeros_like(X)
    k4 = np.zeros_like(X)
    U = np.zeros((n, 2, nb))
    Us = np.zeros((n, 2, nb))
    AUX = np.zeros((n, K.N_AUX, nb))
    AUXs = np.zeros((n, K.N_AUX, nb))
    SIG = np.zeros((n, K.N_SIG, nb))
    SIGs = np.zeros((n, K.N_SIG, nb))
    alive = np.ones(nb, dtype=np.bool_)
    good = np.ones(nb, dtype=np.bool_)
    n_alive = nb
    for bb in range(nb):
        status[b0 + bb, 0] = K.OK
        status[b0 + bb, 1] = -1
        status[b0 + bb, 2] = -1
    rec = 0
    h = dt
    for step in range(n_steps + 1):
        t = step * dt
        t_mid = t + 0.5 * dt
        _rhs_lockstep(t, t_mid, X, parent, kind, mode, Pl, P0, SDl, PDl, Cl, EXTl, segments,
                      motion_const, lim_on, dist_on, cm_on, k1, U, AUX, SIG)
        # the conditions of _kernel._check, branch-free over the members; _check itself
        # names the reason and the robot of a member that fails
        # (a bound on |v| or |omega| fails for a non-finite input too)
        for bb in range(nb):
            good[bb] = True
        for i in range(n):
            for m in range(ns):
                for bb in range(nb):
                    good[bb] = good[bb] & np.isfinite(X[i, m, bb])
            for bb in range(nb):
                good[bb] = (good[bb] & (abs(X[i, 0, bb]) <= K.STATE_BOUND)
                            & (abs(X[i, 1, bb]) <= K.STATE_BOUND)
                            & (abs(U[i, 0, bb]) <= K.SPEED_BOUND)
                            & (abs(U[i, 1, bb]) <= K.TURN_RATE_BOUND))
            if kind[i] != K.KIND_MOTION:
                for bb in range(nb):
                    good[bb] = good[bb] & (SIG[i, 0, bb] >= sigma_min)
        for bb in range(nb):
            if alive[bb] and not good[bb]:
                code, robot = K._check(X[:, :, bb], U[:, :, bb], SIG[:, :, bb], kind,
                                       sigma_min)
                if code != K.OK:
                    b = b0 + bb
                    status[b, 0] = code
                    status[b, 1] = step
                    status[b, 2] = robot
                    status[b, 3] = rec
                    alive[bb] = False
                    n_alive -= 1
        if n_alive == 0:
            return
        if step % record_every == 0:
            for bb in range(nb):
                if not alive[bb]:
                    continue
                b = b0 + bb
                T_out[b, rec] = t
                for i in range(n):
                    X_out[b, rec, i, 0] = X[i, 0, bb]
                    X_out[b, rec, i, 1] = X[i, 1, bb]
                    X_out[b, rec, i, 2] = law.wrap(X[i, 2, bb])
                    U_out[b, rec, i, 0] = U[i, 0, bb]
                    U_out[b, rec, i, 1] = U[i, 1, bb]
                    for m in range(K.N_SIG):
                        SIG_out[b, rec, i, m] = SIG[i, m, bb]
                    for m in range(K.N_AUX):
                        AUX_out[b, rec, i, m] = AUX[i, m, bb]
                    for m in range(K.N_CTRL):
                        XC_out[b, rec, i, m] = X[i, 3 + m, bb]
            rec += 1
        if step == n_steps:
            break
        for i in range(n):
            for m in range(ns):
                for bb in range(nb):
                    Xs[i, m, bb] = X[i, m, bb] + 0.5 * h * k1[i, m, bb]
        _rhs_lockstep(t + 0.5 * h, t_mid, Xs, parent, kind, mode, Pl, P0, SDl, PDl, Cl, EXTl,
                      segments, motion_const, lim_on, dist_on, cm_on, k2, Us, AUXs, SIGs)
        for i in range(n):
            for m in range(ns):
                for bb in range(nb):
                    Xs[i, m, bb] = X[i, m, bb] + 0.5 * h * k2[i, m, bb]
        _rhs_lockstep(t + 0.5 * h, t_mid, Xs, parent, kind, mode, Pl, P0, SDl, PDl, Cl, EXTl,
                      segments, motion_const, lim_on, dist_on, cm_on, k3, Us, AUXs, SIGs)
        for i in range(n):
            for m in range(ns):
                for bb in range(nb):
                    Xs[i, m, bb] = X[i, m, bb] + h * k3[i, m, bb]
        _rhs_lockstep(t + h, t_mid, Xs, parent, kind, mode, Pl, P0, SDl, PDl, Cl, EXTl,
                      segments, motion_const, lim_on, dist_on, cm_on, k4, Us, AUXs, SIGs)
        for i in range(n):
            for m in range(ns):
                for bb in range(nb):
                    new = X[i, m, bb] + h / 6.0 * (k1[i, m, bb] + 2.0 * k2[i, m, bb]
                                                   + 2.0 * k3[i, m, bb] + k4[i, m, bb])
                    # a stopped member keeps its last state (finite work, never recorded)
                    X[i, m, bb] = new if alive[bb] else X[i, m, bb]
    for bb in range(nb):
        if alive[bb]:
            status[b0 + bb, 3] = rec


@njit(cache=True, parallel=True, error_model="numpy", nogil=True)
def run_lockstep(X0, parent, kind, mode, P, SD, PD, C, EXT, segments, motion_const, lim_on,
                 dist_on, cm_on, dt, n_steps, record_every, sigma_min, chunk,
                 T_out, X_out, U_out, SIG_out, AUX_out, XC_out, status):
    """Integrate ``B`` members (leading axis of the per-member inputs and outputs).

    Chunks of ``chunk`` members run in lockstep, the chunks in parallel threads.
    Inputs and outputs are laid out as for :func:`formation_lib._kernel.run_batch`
    (``X0`` (B, R, 3), ``P`` (B, R, N_PARAMS), ..., ``X_out`` (B, n_rec, R, 3),
    ``status`` (B, 4)); ``mode`` (R,) holds the per-robot switching form of the ISM
    (bits ``ISM_BOUNDARY``, ``ISM_PRINTED``) or the PID variant; ``motion_const``,
    ``lim_on``, ``dist_on``, ``cm_on`` (0 or 1) say whether the leader moves with constant
    inputs and whether any member has limits, disturbances or a model ``c``.
    ``SIG_out[..., 4]`` is left to :func:`min_distance`.
    """
    B = X0.shape[0]
    n_chunks = (B + chunk - 1) // chunk
    for q in prange(n_chunks):
        b0 = q * chunk
        b1 = min(B, b0 + chunk)
        _run_chunk(b0, b1, X0, parent, kind, mode, P, SD, PD, C, EXT, segments, motion_const,
                   lim_on, dist_on, cm_on, dt, n_steps, record_every, sigma_min,
                   T_out, X_out, U_out, SIG_out, AUX_out, XC_out, status)


@njit(cache=True, error_model="numpy", nogil=True)
def min_distance(X_out, C, n_valid, SIG_out):
    """Fill ``SIG_out[b, k, i, 4]`` for every follower ``i`` and valid sample ``k``.

    The distance (m) from the follower's front point ``(x + c cos theta, y + c sin
    theta)`` to the nearest other robot's front point, from the recorded poses
    ``X_out`` (B, n_rec, R, 3) and front-point offsets ``C`` (B, R) (m): the formula of
    ``_kernel._rhs``. The root leader's column is 0; samples from ``n_valid[b]`` on
    are left as they are.
    """
    B = X_out.shape[0]
    n = X_out.shape[2]
    for b in range(B):
        for k in range(n_valid[b]):
            SIG_out[b, k, 0, 4] = 0.0
            for i in range(1, n):
                px, py = law.front_point(X_out[b, k, i, 0], X_out[b, k, i, 1],
                                         X_out[b, k, i, 2], C[b, i])
                d2min = np.inf
                for q in range(n):
                    if q != i:
                        dqx = px - X_out[b, k, q, 0] - C[b, q] * np.cos(X_out[b, k, q, 2])
                        dqy = py - X_out[b, k, q, 1] - C[b, q] * np.sin(X_out[b, k, q, 2])
                        d2 = dqx * dqx + dqy * dqy
                        if d2 < d2min:
                            d2min = d2
                SIG_out[b, k, i, 4] = np.sqrt(d2min)


@njit(cache=True, error_model="numpy", nogil=True)
def run_lockstep_serial(X0, parent, kind, mode, P, SD, PD, C, EXT, segments, motion_const,
                        lim_on, dist_on, cm_on, dt, n_steps, record_every, sigma_min, chunk,
                        T_out, X_out, U_out, SIG_out, AUX_out, XC_out, status):
    """Same as :func:`run_lockstep` in the calling thread."""
    B = X0.shape[0]
    for b0 in range(0, B, chunk):
        _run_chunk(b0, min(B, b0 + chunk), X0, parent, kind, mode, P, SD, PD, C, EXT,
                   segments, motion_const, lim_on, dist_on, cm_on, dt, n_steps,
                   record_every, sigma_min, T_out, X_out, U_out, SIG_out, AUX_out, XC_out,
                   status)
