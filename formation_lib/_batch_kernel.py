"""Lockstep batch kernel (numba): every batch member advanced by the same RK4 step together.

:func:`formation_lib._kernel.run_batch` runs the single-run kernel once per batch
member. Here the members of a batch are stepped together instead: every per-member
array carries the batch index innermost (``X[robot, column, member]``), and the loops
over robots, controller kinds and feature flags sit outside the loop over members, so
that loop has no branches and LLVM vectorises it (four or eight members per
instruction).

One source: a follower's step is the one of the single-run kernel's ``_rhs``
(:func:`formation_lib._kernel._measure_cs`, ``_ism_step``, ``_disturbed`` and the
cosine-and-sine forms :func:`formation_lib._laws.pid_step_cs` and
``backstepping_step_cs``), compiled a second time from its own code, inlined, with the
branch-free trigonometry of :mod:`formation_lib._vecmath` in place of the C library's
(which no loop with a call in it can vectorise) and fused multiply-adds
(``fastmath={'contract'}``, nothing else). As in ``_rhs``, every heading's cosine and
sine is taken once per stage (the table ``TR``) and shared by the measurement, the law
and the pose rates ``v cos(theta)``; those of ``phi_d`` once per chunk.
The results therefore differ from the single runs' in the last bits, amplified by the
dynamics (the boundary layer of the ISM most): the tests hold every recorded signal of
every member to its single run within 1e-9 relative (1e-9 absolute near zero), and a
repeated batch to the same bits. The root leader is stepped with the single-run
kernel's own functions, so its signals equal the single runs'.

Supported batches (:func:`formation_lib.simulator.simulate_batch` checks them and
falls back to the per-member kernel otherwise): the same robot tree, controller
kinds and leader motion kind in every member, continuous-time control (no
``[sampling]``, hence no delay or measurement noise), no safety filter, no
obstacles; per robot the same ISM switching form (``epsilon > 0`` or the sign
function, diagonal or printed gain matrix), no terminal ISM (``q < p``: a power per
member, a call in the loop) and the same PID variant. Gains, poses,
formation geometry, ``c``, a model ``c``, actuator limits and disturbances may
differ between members.

Each controller kind's member loop is compiled twice: lean, for batches without
actuator limits, disturbances or a model ``c`` (tuning and gain sweeps; a loop that
selected between the two sides of a per-member branch would pay for both), and general
for every other batch. Each robot integrates only its own columns (pose and its
controller's states); the unused ones keep their zeros.

The RK4 update is folded into the member loops (see ``ROLE_FIRST``): the loop that
computes a robot's rates in a stage also writes the next stage's state, its heading's
cosine and sine and the RK4 sum, and the first stage's loop also tests the conditions
of the divergence check, so no pass over the states runs between the stages. The
operations and their order are those of separate update passes: members in the loops'
vector body keep their bits (1,000 gain sets of section 4.5.1: bit-identical); those in
a loop's scalar remainder (a chunk's last ``nb mod 8`` members) moved in the last bits
(1e-11 relative over a run of section 4.5.1), well within the rule above.

The minimum distance of the signals (``SIG[..., 4]``) is not integrated: it is a
function of the recorded poses, computed after the run by :func:`min_distance`.
No array is allocated inside the time loop. This module is an implementation detail.
"""

from __future__ import annotations

import types
from pathlib import Path

import llvmlite.binding as _llvm
import numpy as np
from numba import njit, prange

from . import _kernel as K
from ._jitcache import prepare_cache

# A follower's loop over the members reads eight arrays and writes four: more run-time
# overlap checks than LLVM's default allows (128) before it vectorises a loop. The
# checks run once per loop and chunk (a few ns per member), and the option changes
# only that decision (never a result: without fast-math flags a vectorised loop does
# the same operations on each member), for whatever numba compiles in this process.
_llvm.set_option("", "--vectorize-memory-check-threshold=4000")

# The functions below call into _laws.py, _kernel.py and _vecmath.py: their changes
# invalidate the cache.
prepare_cache(Path(__file__), Path(__file__).with_name("_laws.py"),
              Path(__file__).with_name("_kernel.py"), Path(__file__).with_name("_vecmath.py"))

from . import _laws as law  # noqa: E402
from . import _vecmath as V  # noqa: E402

#: Batch members stepped together by one thread: enough vector iterations per loop to
#: pay for its set-up and run-time overlap checks (section 4.5.1, CPU time of one thread
#: on a 2-core AVX-512 machine, before the PID and backstepping loops dropped the bearing:
#: 64 members 207 ns per member and step, 128 123 ns, 256 105 ns, 512 101 ns), while the
#: working set of a chunk (about 3 kB per member for four robots) stays in the L2 cache,
#: and a batch of 512 still fills two threads.
CHUNK = 256

#: Row length of the member arrays inside a chunk (a chunk of fewer members leaves the rest
#: of each row unused). The member loops index a robot's rows as one flat array,
#: ``A[m * W + b]``: with the distance between rows a constant, LLVM checks each array
#: once for overlap with the others before it runs a loop vectorised, where with the
#: run-time row stride of a 2-D array it checked every pair of rows (1,350 comparisons
#: per call of the PID loop, a third of its time).
W = CHUNK

# ISM switching form (bits of ``mode``): boundary layer epsilon > 0, printed gain matrix
ISM_BOUNDARY = 1
ISM_PRINTED = 2

#: The only fast-math flag: fused multiply-add (no reassociation, no reciprocal
#: approximations, NaN and infinity kept), so the results stay within the stated rule.
FASTMATH = {"contract"}


def _recompiled(module, names, replace) -> types.ModuleType:
    """The njit functions ``names`` of ``module`` (all when ``None``), compiled again from
    their own code with ``inline="always"`` and the globals ``replace`` substituted
    (``np`` by :data:`formation_lib._vecmath.np`, ``law`` by the recompiled laws).

    Same source, hence the same formulas in the same order; only the trigonometry
    differs. The copies call each other through a globals dict that holds them.
    """
    glob = dict(vars(module))
    glob.update(replace)
    out = {}
    for name, obj in vars(module).items():
        py = getattr(obj, "py_func", None)
        if py is None or py.__module__ != module.__name__:
            continue
        if names is not None and name not in names:
            continue
        fn = types.FunctionType(py.__code__, glob, name, py.__defaults__, py.__closure__)
        out[name] = njit(error_model="numpy", inline="always")(fn)
    out.update({k: v for k, v in replace.items() if k not in ("np", "law")})
    glob.update(out)
    mod = types.ModuleType(module.__name__ + "_vectorisable")
    for name, fn in out.items():
        setattr(mod, name, fn)
    mod.TWO_PI = law.TWO_PI
    return mod


# wrap_scalar is wrap's bits with branches and a remainder call: V.wrap for both
vlaw = _recompiled(law, None, {"np": V.np, "wrap": V.wrap, "wrap_scalar": V.wrap})
vkernel = _recompiled(K, ("_measure_cs", "_ism_step", "_disturbance", "_disturbed"),
                      {"np": V.np, "law": vlaw})


@njit(error_model="numpy", inline="always")
def _applied(v, w, t, v_max, w_max, wheel_r, track, wheel_max, v_bias, v_amp, w_bias, w_amp,
             freq, lim_on, dist_on):
    """Applied input from the command, as in ``_kernel._rhs``: saturated, then disturbed.

    Scalars only, every value loaded before the call: an array argument of an inlined
    function costs a reference count per member, and a load under a branch, a branch
    that no select can replace; either keeps LLVM from vectorising the loop.
    """
    if lim_on == 1:
        v, w = vlaw.saturate_inputs(v, w, v_max, w_max, wheel_r, track, wheel_max)
    else:  # the default columns (no limit): same function, constant arguments
        v, w = vlaw.saturate_inputs(v, w, np.inf, np.inf, 0.0, 0.0, np.inf)
    if dist_on == 1:
        v, w = vkernel._disturbed(v, w, t, v_bias, v_amp, w_bias, w_amp, freq)
    return v, w


# RK4 stage roles of a member loop. Each loop that computes a robot's rates k_s also
# advances the stage in the same pass, while the rates are in registers: it writes the
# next stage's state (X + a k_s, into the other of two stage buffers, since the robot's
# children read its state of the same stage after it), the cosine and sine of that
# state's heading (the next stage's table), and the RK4 sum of the rates; the last stage
# writes the step's new state. The operations are those of the four separate update
# passes this replaces (``X + 0.5 h k1`` ... ``X + h/6 (k1 + 2 k2 + 2 k3 + k4)``, the sum
# in the same order), so a member in the loops' vector body keeps its bits.
#: Stage 1: rates at the step's state; also the signals, the internals and the
#: divergence check of that state (``_kernel._check``'s conditions, branch-free).
ROLE_FIRST = 0
#: Stages 2 and 3: rates at a stage state, ``acc += 2 k``.
ROLE_MID = 1
#: Stage 4: the new state ``X + h/6 (acc + k4)`` (a stopped member keeps its state).
ROLE_LAST = 2


@njit(error_model="numpy", inline="always")
def _advance(x0, acc, r, a, live, role):
    """``(next state, RK4 sum)`` of one column from its rate ``r``: see the roles above
    (``a`` is ``h/2``, ``h`` or ``h/6``; the last role returns ``r`` for the sum's row)."""
    if role == ROLE_FIRST:
        return x0 + a * r, r
    if role == ROLE_MID:
        return x0 + a * r, acc + 2.0 * r
    new = x0 + a * (acc + r)
    # r returned to be stored (the sum's row is free after the last stage): a product with
    # a second use is not fused into the sum, so acc + r adds the rounded rate, as the
    # separate final pass did with the stored k4 (the same bits)
    return (new if live else x0), r


@njit(error_model="numpy", inline="always")
def _pose_ok(x, y, th, v, w):
    """``_kernel._check``'s bounds on a pose and its applied input (a bound fails for a
    non-finite value too)."""
    return ((abs(x) <= K.STATE_BOUND) & (abs(y) <= K.STATE_BOUND) & np.isfinite(th)
            & (abs(v) <= K.SPEED_BOUND) & (abs(w) <= K.TURN_RATE_BOUND))


# The member loops and _rhs_lockstep allocate nothing: compiled without reference counting
# (``_nrt=False``), their array arguments and the per-robot views cost no atomic increments
# (as in _kernel._rhs).
# One function per controller kind, each looping over the members: the loop body is
# the kind's step of _kernel._rhs (held = 0, no safety filter), then the stage's update
# of its role. Every load comes first, every store last, so that the body is one
# branch-free block once inlined. numba reads a global as a constant, so the functions
# as written here are the lean case of most batches (tuning, the gain sweeps) in the
# role of stage 1: with _DISTINCT False (no member has a model c) the second separation
# and bearing are not computed, and with _FEATURES False (no member has actuator limits
# or an input disturbance) neither the limits' divisions, nor the disturbance's sine,
# nor their eleven loads per member are. A branch-free loop computes both sides of a
# branch on a run-time flag, so these cost the lean case about a sixth of a member-step
# when compiled in. The copies made below (:func:`_variant`) serve the other roles and,
# with both flags True (``general``), every other batch; with equal model and robot
# ``c`` the second separation is the first one's bits, so one general copy per kind and
# role suffices.
# The PID and backstepping loops take no bearing (``_measure_cs`` with ``bearing`` false:
# their laws use its cosine and sine only), as _rhs's inner stages do: the signals (the
# bearing, and the true separation of a member with a model c) come from
# :func:`_signal_members` on the stages that need them, and so does the check of the
# true separation of a general batch (:func:`_sigma_check`).
# Arguments: ``Xi``, ``Xj``, ``TRi``, ``TRj`` the stage state and its table (robot and
# parent), ``X0i`` the step's state (written by the last role), ``XNi``, ``TRNi`` the next
# stage's state and table, ``ACCi`` the RK4 sum, ``good`` the check's verdicts.
_DISTINCT = False
_FEATURES = False
_ROLE = ROLE_FIRST

@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _ism_members(printed, t, a, sigma_min, alive, Xi, Xj, Uj, TRi, TRj, Pi, SDi, PDi, PTi, Ci,
                 EXTi, lim_on, dist_on, cm_on, X0i, XNi, TRNi, ACCi, good, Ui, AUXi, SIGi):
    """Integral sliding mode, ``q = p`` (``_kernel._ism_step`` with the exponent 1)."""
    for b in range(alive.shape[0]):
        th = Xi[2 * W + b]
        thl = Xj[2 * W + b]
        cth = TRi[b]
        sth = TRi[W + b]
        c = EXTi[K.X_CMODEL * W + b]
        sigma, phi, e_s, e_p, _, _, s0, s1, s2, s3 = vkernel._measure_cs(
            Xj[b], Xj[W + b], thl, TRj[b], TRj[W + b], Xi[b], Xi[W + b], th, cth, sth,
            c, Ci[b], SDi[b], PDi[b], _DISTINCT, True)
        v, w, r3, r4, a0, a1 = vkernel._ism_step(
            sigma, phi, e_s, e_p, thl, th, Xi[3 * W + b], Xi[4 * W + b], Pi[K.P_ISM_LAMBDA * W + b],
            Pi[K.P_ISM_K * W + b], Pi[K.P_ISM_EPSILON * W + b], 1.0, printed, c)
        if _FEATURES:
            v, w = _applied(v, w, t, EXTi[K.X_VMAX * W + b], EXTi[K.X_WMAX * W + b],
                            EXTi[K.X_WHEEL_R * W + b], EXTi[K.X_TRACK * W + b],
                            EXTi[K.X_WHEEL_MAX * W + b], EXTi[K.X_DV_BIAS * W + b],
                            EXTi[K.X_DV_AMP * W + b], EXTi[K.X_DW_BIAS * W + b],
                            EXTi[K.X_DW_AMP * W + b], EXTi[K.X_DIST_FREQ * W + b], lim_on,
                            dist_on)
        else:  # the default columns of every member: _applied's own else branch
            v, w = vlaw.saturate_inputs(v, w, np.inf, np.inf, 0.0, 0.0, np.inf)
        live = alive[b]
        # stage 1's state is the step's: one array fewer to check for overlaps
        Bi = Xi if _ROLE == ROLE_FIRST else X0i
        x0, q0 = _advance(Bi[b], ACCi[b], v * cth, a, live, _ROLE)
        x1, q1 = _advance(Bi[W + b], ACCi[W + b], v * sth, a, live, _ROLE)
        x2, q2 = _advance(Bi[2 * W + b], ACCi[2 * W + b], w, a, live, _ROLE)
        x3, q3 = _advance(Bi[3 * W + b], ACCi[3 * W + b], r3, a, live, _ROLE)
        x4, q4 = _advance(Bi[4 * W + b], ACCi[4 * W + b], r4, a, live, _ROLE)
        if _ROLE == ROLE_FIRST:
            good[b] = (good[b] & _pose_ok(Xi[b], Xi[W + b], th, v, w)
                       & np.isfinite(Xi[3 * W + b]) & np.isfinite(Xi[4 * W + b])
                       & (s0 >= sigma_min))
            SIGi[b] = s0
            SIGi[W + b] = s1
            SIGi[2 * W + b] = s2
            SIGi[3 * W + b] = s3
            AUXi[b] = a0
            AUXi[W + b] = a1
        Ui[b] = v
        Ui[W + b] = w
        if _ROLE == ROLE_LAST:
            X0i[b] = x0
            X0i[W + b] = x1
            X0i[2 * W + b] = x2
            X0i[3 * W + b] = x3
            X0i[4 * W + b] = x4
            ACCi[b] = q0
            ACCi[W + b] = q1
            ACCi[2 * W + b] = q2
            ACCi[3 * W + b] = q3
            ACCi[4 * W + b] = q4
        else:
            XNi[b] = x0
            XNi[W + b] = x1
            XNi[2 * W + b] = x2
            XNi[3 * W + b] = x3
            XNi[4 * W + b] = x4
            ACCi[b] = q0
            ACCi[W + b] = q1
            ACCi[2 * W + b] = q2
            ACCi[3 * W + b] = q3
            ACCi[4 * W + b] = q4
        TRNi[b] = V.cos(x2)
        TRNi[W + b] = V.sin(x2)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _pid_members(variant, t, a, sigma_min, alive, Xi, Xj, Uj, TRi, TRj, Pi, SDi, PDi, PTi, Ci,
                 EXTi, lim_on, dist_on, cm_on, X0i, XNi, TRNi, ACCi, good, Ui, AUXi, SIGi):
    """PID of one variant (``_laws.pid_step_cs``)."""
    for b in range(alive.shape[0]):
        th = Xi[2 * W + b]
        thl = Xj[2 * W + b]
        cth = TRi[b]
        sth = TRi[W + b]
        cthl = TRj[b]
        sthl = TRj[W + b]
        c = EXTi[K.X_CMODEL * W + b]
        sd = SDi[b]
        sigma, phi, e_s, e_p, cphi, sphi, s0, s1, s2, s3 = vkernel._measure_cs(
            Xj[b], Xj[W + b], thl, cthl, sthl, Xi[b], Xi[W + b], th, cth, sth, c, Ci[b],
            sd, PDi[b], _DISTINCT, False)
        v, w, et, ev, d_t, d_v = vlaw.pid_step_cs(
            sigma, cphi, sphi, cthl, sthl, cth, sth, Uj[b], Uj[W + b], Xi[3 * W + b], Xi[4 * W + b],
            Xi[5 * W + b], Xi[6 * W + b], sd, PTi[b], PTi[W + b], Pi[K.P_PID_KP * W + b],
            Pi[K.P_PID_KI * W + b], Pi[K.P_PID_KD * W + b], Pi[K.P_PID_TAU * W + b], variant, c)
        if _FEATURES:
            v, w = _applied(v, w, t, EXTi[K.X_VMAX * W + b], EXTi[K.X_WMAX * W + b],
                            EXTi[K.X_WHEEL_R * W + b], EXTi[K.X_TRACK * W + b],
                            EXTi[K.X_WHEEL_MAX * W + b], EXTi[K.X_DV_BIAS * W + b],
                            EXTi[K.X_DV_AMP * W + b], EXTi[K.X_DW_BIAS * W + b],
                            EXTi[K.X_DW_AMP * W + b], EXTi[K.X_DIST_FREQ * W + b], lim_on,
                            dist_on)
        else:  # the default columns of every member: _applied's own else branch
            v, w = vlaw.saturate_inputs(v, w, np.inf, np.inf, 0.0, 0.0, np.inf)
        live = alive[b]
        # stage 1's state is the step's: one array fewer to check for overlaps
        Bi = Xi if _ROLE == ROLE_FIRST else X0i
        x0, q0 = _advance(Bi[b], ACCi[b], v * cth, a, live, _ROLE)
        x1, q1 = _advance(Bi[W + b], ACCi[W + b], v * sth, a, live, _ROLE)
        x2, q2 = _advance(Bi[2 * W + b], ACCi[2 * W + b], w, a, live, _ROLE)
        x3, q3 = _advance(Bi[3 * W + b], ACCi[3 * W + b], et, a, live, _ROLE)
        x4, q4 = _advance(Bi[4 * W + b], ACCi[4 * W + b], ev, a, live, _ROLE)
        x5, q5 = _advance(Bi[5 * W + b], ACCi[5 * W + b], d_t, a, live, _ROLE)
        x6, q6 = _advance(Bi[6 * W + b], ACCi[6 * W + b], d_v, a, live, _ROLE)
        if _ROLE == ROLE_FIRST:
            ok = (good[b] & _pose_ok(Xi[b], Xi[W + b], th, v, w) & np.isfinite(Xi[3 * W + b])
                  & np.isfinite(Xi[4 * W + b]) & np.isfinite(Xi[5 * W + b])
                  & np.isfinite(Xi[6 * W + b]))
            # the true separation of a general batch: _sigma_check, after _signals
            good[b] = ok if _DISTINCT else ok & (s0 >= sigma_min)
            SIGi[b] = s0
            SIGi[W + b] = s1
            SIGi[2 * W + b] = s2
            SIGi[3 * W + b] = s3
            AUXi[b] = et
            AUXi[W + b] = ev
            AUXi[2 * W + b] = d_t
            AUXi[3 * W + b] = d_v
        Ui[b] = v
        Ui[W + b] = w
        if _ROLE == ROLE_LAST:
            X0i[b] = x0
            X0i[W + b] = x1
            X0i[2 * W + b] = x2
            X0i[3 * W + b] = x3
            X0i[4 * W + b] = x4
            X0i[5 * W + b] = x5
            X0i[6 * W + b] = x6
            ACCi[b] = q0
            ACCi[W + b] = q1
            ACCi[2 * W + b] = q2
            ACCi[3 * W + b] = q3
            ACCi[4 * W + b] = q4
            ACCi[5 * W + b] = q5
            ACCi[6 * W + b] = q6
        else:
            XNi[b] = x0
            XNi[W + b] = x1
            XNi[2 * W + b] = x2
            XNi[3 * W + b] = x3
            XNi[4 * W + b] = x4
            XNi[5 * W + b] = x5
            XNi[6 * W + b] = x6
            ACCi[b] = q0
            ACCi[W + b] = q1
            ACCi[2 * W + b] = q2
            ACCi[3 * W + b] = q3
            ACCi[4 * W + b] = q4
            ACCi[5 * W + b] = q5
            ACCi[6 * W + b] = q6
        TRNi[b] = V.cos(x2)
        TRNi[W + b] = V.sin(x2)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _bs_members(t, a, sigma_min, alive, Xi, Xj, Uj, TRi, TRj, Pi, SDi, PDi, PTi, Ci, EXTi,
                lim_on, dist_on, cm_on, X0i, XNi, TRNi, ACCi, good, Ui, AUXi, SIGi):
    """Backstepping (``_laws.backstepping_step_cs``)."""
    for b in range(alive.shape[0]):
        th = Xi[2 * W + b]
        thl = Xj[2 * W + b]
        cth = TRi[b]
        sth = TRi[W + b]
        cthl = TRj[b]
        sthl = TRj[W + b]
        c = EXTi[K.X_CMODEL * W + b]
        sd = SDi[b]
        sigma, phi, e_s, e_p, cphi, sphi, s0, s1, s2, s3 = vkernel._measure_cs(
            Xj[b], Xj[W + b], thl, cthl, sthl, Xi[b], Xi[W + b], th, cth, sth, c, Ci[b],
            sd, PDi[b], _DISTINCT, False)
        v, w, r3, a0, a1, a2, a3 = vlaw.backstepping_step_cs(
            sigma, cphi, sphi, cthl, sthl, th, cth, sth, Uj[b], Uj[W + b], Xi[3 * W + b], sd,
            PTi[b], PTi[W + b], Pi[K.P_BS_K1 * W + b], Pi[K.P_BS_K2 * W + b], Pi[K.P_BS_K3 * W + b],
            Pi[K.P_BS_PRINTED * W + b], c)
        if _FEATURES:
            v, w = _applied(v, w, t, EXTi[K.X_VMAX * W + b], EXTi[K.X_WMAX * W + b],
                            EXTi[K.X_WHEEL_R * W + b], EXTi[K.X_TRACK * W + b],
                            EXTi[K.X_WHEEL_MAX * W + b], EXTi[K.X_DV_BIAS * W + b],
                            EXTi[K.X_DV_AMP * W + b], EXTi[K.X_DW_BIAS * W + b],
                            EXTi[K.X_DW_AMP * W + b], EXTi[K.X_DIST_FREQ * W + b], lim_on,
                            dist_on)
        else:  # the default columns of every member: _applied's own else branch
            v, w = vlaw.saturate_inputs(v, w, np.inf, np.inf, 0.0, 0.0, np.inf)
        live = alive[b]
        # stage 1's state is the step's: one array fewer to check for overlaps
        Bi = Xi if _ROLE == ROLE_FIRST else X0i
        x0, q0 = _advance(Bi[b], ACCi[b], v * cth, a, live, _ROLE)
        x1, q1 = _advance(Bi[W + b], ACCi[W + b], v * sth, a, live, _ROLE)
        x2, q2 = _advance(Bi[2 * W + b], ACCi[2 * W + b], w, a, live, _ROLE)
        x3, q3 = _advance(Bi[3 * W + b], ACCi[3 * W + b], r3, a, live, _ROLE)
        if _ROLE == ROLE_FIRST:
            ok = good[b] & _pose_ok(Xi[b], Xi[W + b], th, v, w) & np.isfinite(Xi[3 * W + b])
            good[b] = ok if _DISTINCT else ok & (s0 >= sigma_min)
            SIGi[b] = s0
            SIGi[W + b] = s1
            SIGi[2 * W + b] = s2
            SIGi[3 * W + b] = s3
            AUXi[b] = a0
            AUXi[W + b] = a1
            AUXi[2 * W + b] = a2
            AUXi[3 * W + b] = a3
        Ui[b] = v
        Ui[W + b] = w
        if _ROLE == ROLE_LAST:
            X0i[b] = x0
            X0i[W + b] = x1
            X0i[2 * W + b] = x2
            X0i[3 * W + b] = x3
            ACCi[b] = q0
            ACCi[W + b] = q1
            ACCi[2 * W + b] = q2
            ACCi[3 * W + b] = q3
        else:
            XNi[b] = x0
            XNi[W + b] = x1
            XNi[2 * W + b] = x2
            XNi[3 * W + b] = x3
            ACCi[b] = q0
            ACCi[W + b] = q1
            ACCi[2 * W + b] = q2
            ACCi[3 * W + b] = q3
        TRNi[b] = V.cos(x2)
        TRNi[W + b] = V.sin(x2)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _constant_members(t, a, alive, Pi, Xi, TRi, X0i, XNi, TRNi, ACCi, good, Ui):
    """A root leader with constant inputs: every member's inputs, the stage's update of its
    pose and, in the first role, the check of its pose and inputs."""
    for b in range(alive.shape[0]):
        v = Pi[K.P_CONST_V * W + b]
        w = Pi[K.P_CONST_OMEGA * W + b]
        live = alive[b]
        # stage 1's state is the step's: one array fewer to check for overlaps
        Bi = Xi if _ROLE == ROLE_FIRST else X0i
        x0, q0 = _advance(Bi[b], ACCi[b], v * TRi[b], a, live, _ROLE)
        x1, q1 = _advance(Bi[W + b], ACCi[W + b], v * TRi[W + b], a, live, _ROLE)
        x2, q2 = _advance(Bi[2 * W + b], ACCi[2 * W + b], w, a, live, _ROLE)
        if _ROLE == ROLE_FIRST:
            good[b] = good[b] & _pose_ok(Xi[b], Xi[W + b], Xi[2 * W + b], v, w)
        Ui[b] = v
        Ui[W + b] = w
        if _ROLE == ROLE_LAST:
            X0i[b] = x0
            X0i[W + b] = x1
            X0i[2 * W + b] = x2
            ACCi[b] = q0
            ACCi[W + b] = q1
            ACCi[2 * W + b] = q2
        else:
            XNi[b] = x0
            XNi[W + b] = x1
            XNi[2 * W + b] = x2
            ACCi[b] = q0
            ACCi[W + b] = q1
            ACCi[2 * W + b] = q2
        TRNi[b] = V.cos(x2)
        TRNi[W + b] = V.sin(x2)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _motion_members(t, t_seg, a, alive, Pi0, segments, Xi, X0i, XNi, TRNi, ACCi, good, Ui):
    """A root leader on another motion: the single-run kernel's own ``_motion_input``
    per member (a call, not vectorised), then the stage's update as in the loops above."""
    for b in range(alive.shape[0]):
        th = Xi[2 * W + b]
        v, w = K._motion_input(t, t_seg, Xi[b], Xi[W + b], th, Pi0[b], segments)
        live = alive[b]
        # stage 1's state is the step's: one array fewer to check for overlaps
        Bi = Xi if _ROLE == ROLE_FIRST else X0i
        x0, q0 = _advance(Bi[b], ACCi[b], v * np.cos(th), a, live, _ROLE)
        x1, q1 = _advance(Bi[W + b], ACCi[W + b], v * np.sin(th), a, live, _ROLE)
        x2, q2 = _advance(Bi[2 * W + b], ACCi[2 * W + b], w, a, live, _ROLE)
        if _ROLE == ROLE_FIRST:
            good[b] = good[b] & _pose_ok(Xi[b], Xi[W + b], th, v, w)
        Ui[b] = v
        Ui[W + b] = w
        if _ROLE == ROLE_LAST:
            X0i[b] = x0
            X0i[W + b] = x1
            X0i[2 * W + b] = x2
            ACCi[b] = q0
            ACCi[W + b] = q1
            ACCi[2 * W + b] = q2
        else:
            XNi[b] = x0
            XNi[W + b] = x1
            XNi[2 * W + b] = x2
            ACCi[b] = q0
            ACCi[W + b] = q1
            ACCi[2 * W + b] = q2
        TRNi[b] = V.cos(x2)
        TRNi[W + b] = V.sin(x2)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _signal_members(nb, Xi, Xj, TRi, TRj, SDi, PDi, Ci, SIGi):
    """The signals ``SIGi[0:4]`` (true separation, bearing and their errors) of a PID or
    backstepping follower, whose member loop takes no bearing: ``_measure_cs``'s true
    values, from the robot's own ``c``, the same operations as with ``bearing`` true."""
    for b in range(nb):
        c = Ci[b]
        _, _, _, _, _, _, s0, s1, s2, s3 = vkernel._measure_cs(
            Xj[b], Xj[W + b], Xj[2 * W + b], TRj[b], TRj[W + b], Xi[b], Xi[W + b], Xi[2 * W + b],
            TRi[b], TRi[W + b], c, c, SDi[b], PDi[b], False, True)
        SIGi[b] = s0
        SIGi[W + b] = s1
        SIGi[2 * W + b] = s2
        SIGi[3 * W + b] = s3


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _signals(nb, X, parent, kind, SD, PD, C, TR, SIG):
    """:func:`_signal_members` of every PID and backstepping follower (``TR`` of ``X``)."""
    for i in range(1, X.shape[0]):
        if kind[i] == K.KIND_PID or kind[i] == K.KIND_BS:
            j = parent[i]
            _signal_members(nb, X[i], X[j], TR[i], TR[j], SD[i], PD[i], C[i], SIG[i])


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _sigma_check(kind, sigma_min, SIG, good):
    """The separation bound of ``_kernel._check`` on the recorded (true) separation of
    every PID and backstepping follower: their general loops leave it to this."""
    for i in range(1, SIG.shape[0]):
        if kind[i] == K.KIND_PID or kind[i] == K.KIND_BS:
            for b in range(good.shape[0]):
                good[b] = good[b] & (SIG[i, 0, b] >= sigma_min)


def _variant(fn, role, general):
    """``fn`` compiled again from its own code in ``role``, and with ``_DISTINCT`` and
    ``_FEATURES`` True when ``general`` (its cached caller keeps the compiled copy, so
    this one needs no cache of its own)."""
    glob = dict(globals())
    glob["_ROLE"] = role
    glob["_DISTINCT"] = general
    glob["_FEATURES"] = general
    py = fn.py_func
    return njit(error_model="numpy", fastmath=FASTMATH, _nrt=False)(
        types.FunctionType(py.__code__, glob, py.__name__, py.__defaults__, py.__closure__))


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _trig_members(Xi, TRi):
    """``TRi[0, b], TRi[1, b]``: the cosine and sine of every member's heading ``Xi[2, b]``."""
    for b in range(Xi.shape[1]):
        th = Xi[2, b]
        TRi[0, b] = V.cos(th)
        TRi[1, b] = V.sin(th)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _rhs_lockstep(t, t_seg, a, sigma_min, alive, X, TR, parent, kind, mode, P, P0, SD, PD, PT,
                  C, EXT, segments, motion_const, lim_on, dist_on, cm_on, X0, XN, TRN, ACC,
                  good, U, AUX, SIG):
    """One RK4 stage of every member, in the role of its copy (the function as written:
    stage 1; ``_rhs_mid``, ``_rhs_last``: the others): the closed-loop right-hand side of
    :func:`formation_lib._kernel._rhs` (``held`` = 0, no safety filter, no distance) at the
    stage state ``X`` (its table of cosines and sines ``TR``), and the stage's update into
    ``XN``, ``TRN``, ``ACC`` or ``X0``; arrays ``[robot, column, member]``.

    ``PT`` holds the cosines and sines of ``PD``. Columns that ``_rhs`` sets to zero
    (unused controller states, internals and signals) are zero from allocation and never
    written here.
    """
    if motion_const == 1:
        _lead_const(t, a, alive, P[0], X[0], TR[0], X0[0], XN[0], TRN[0], ACC[0], good, U[0])
    else:
        _lead_motion(t, t_seg, a, alive, P0, segments, X[0], X0[0], XN[0], TRN[0], ACC[0], good,
                     U[0])
    general = cm_on == 1 or lim_on == 1 or dist_on == 1
    for i in range(1, X.shape[0]):
        # one robot's rows as arrays of their own: LLVM then checks at run time that
        # the leader's inputs and the follower's outputs do not overlap, where one
        # array indexed by two robots would stop it from vectorising at all
        j = parent[i]
        printed = (mode[i] & ISM_PRINTED) != 0
        if kind[i] == K.KIND_ISM and general:
            _ism_g(printed, t, a, sigma_min, alive, X[i], X[j], U[j], TR[i], TR[j], P[i], SD[i],
                   PD[i], PT[i], C[i], EXT[i], lim_on, dist_on, cm_on, X0[i], XN[i], TRN[i],
                   ACC[i], good, U[i], AUX[i], SIG[i])
        elif kind[i] == K.KIND_ISM:
            _ism(printed, t, a, sigma_min, alive, X[i], X[j], U[j], TR[i], TR[j], P[i], SD[i],
                 PD[i], PT[i], C[i], EXT[i], lim_on, dist_on, cm_on, X0[i], XN[i], TRN[i],
                 ACC[i], good, U[i], AUX[i], SIG[i])
        elif kind[i] == K.KIND_PID and general:
            _pid_g(mode[i], t, a, sigma_min, alive, X[i], X[j], U[j], TR[i], TR[j], P[i], SD[i],
                   PD[i], PT[i], C[i], EXT[i], lim_on, dist_on, cm_on, X0[i], XN[i], TRN[i],
                   ACC[i], good, U[i], AUX[i], SIG[i])
        elif kind[i] == K.KIND_PID:
            _pid(mode[i], t, a, sigma_min, alive, X[i], X[j], U[j], TR[i], TR[j], P[i], SD[i],
                 PD[i], PT[i], C[i], EXT[i], lim_on, dist_on, cm_on, X0[i], XN[i], TRN[i],
                 ACC[i], good, U[i], AUX[i], SIG[i])
        elif general:
            _bs_g(t, a, sigma_min, alive, X[i], X[j], U[j], TR[i], TR[j], P[i], SD[i], PD[i],
                  PT[i], C[i], EXT[i], lim_on, dist_on, cm_on, X0[i], XN[i], TRN[i], ACC[i],
                  good, U[i], AUX[i], SIG[i])
        else:
            _bs(t, a, sigma_min, alive, X[i], X[j], U[j], TR[i], TR[j], P[i], SD[i], PD[i], PT[i],
                C[i], EXT[i], lim_on, dist_on, cm_on, X0[i], XN[i], TRN[i], ACC[i], good, U[i],
                AUX[i], SIG[i])


def _stage(role):
    """:func:`_rhs_lockstep` calling the member loops of ``role`` (for ROLE_FIRST the
    function itself, whose globals are the loops as written and their general copies)."""
    glob = dict(globals())
    glob.update(_ism=_variant(_ism_members, role, False), _ism_g=_variant(_ism_members, role, True),
                _pid=_variant(_pid_members, role, False), _pid_g=_variant(_pid_members, role, True),
                _bs=_variant(_bs_members, role, False), _bs_g=_variant(_bs_members, role, True),
                _lead_const=_variant(_constant_members, role, False),
                _lead_motion=_variant(_motion_members, role, False))
    py = _rhs_lockstep.py_func
    return njit(error_model="numpy", fastmath=FASTMATH, _nrt=False)(
        types.FunctionType(py.__code__, glob, py.__name__, py.__defaults__, py.__closure__))


# stage 1 as written (the loops themselves; the general ones compiled again)
_ism, _pid, _bs = _ism_members, _pid_members, _bs_members
_lead_const, _lead_motion = _constant_members, _motion_members
_ism_g = _variant(_ism_members, ROLE_FIRST, True)
_pid_g = _variant(_pid_members, ROLE_FIRST, True)
_bs_g = _variant(_bs_members, ROLE_FIRST, True)
_rhs_mid = _stage(ROLE_MID)
_rhs_last = _stage(ROLE_LAST)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _run_chunk(b0, b1, X0, parent, kind, mode, P, SD, PD, C, EXT, segments, motion_const,
               lim_on, dist_on, cm_on, dt, n_steps, record_every, sigma_min,
               T_out, X_out, U_out, SIG_out, AUX_out, XC_out, status):
    """Members ``b0 <= b < b1`` in lockstep: ``_run_one`` of :mod:`formation_lib._kernel`
    with ``sampled`` = 0, each member stopping (and freezing) at its own divergence."""
    n = X0.shape[1]
    ns = 3 + K.N_CTRL
    nb = b1 - b0
    # batch-innermost copies of the member arrays
    Pl = np.zeros((n, K.N_PARAMS, W))
    P0 = np.empty((nb, K.N_PARAMS))
    SDl = np.zeros((n, W))
    PDl = np.zeros((n, W))
    Cl = np.zeros((n, W))
    PTl = np.zeros((n, 2, W))  # cos, sin of phi_d: _kernel._fill_phi_d_trig, per member
    EXTl = np.zeros((n, K.N_EXT, W))
    X = np.zeros((n, ns, W))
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
            PTl[i, 0, bb] = np.cos(PD[b, i])
            PTl[i, 1, bb] = np.sin(PD[b, i])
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
    # two stage buffers: a robot writes the next stage's state into one while its children
    # read its state of this stage from the other. A robot integrates only its pose and
    # its controller's states; the other columns keep their initial zeros.
    XA = X.copy()
    XB = X.copy()
    ACC = np.zeros_like(X)
    TR = np.zeros((n, 2, W))  # the table of X, then of each stage state
    TA = np.zeros((n, 2, W))
    TB = np.zeros((n, 2, W))
    for i in range(n):
        _trig_members(X[i], TR[i])
    U = np.zeros((n, 2, W))
    Us = np.zeros((n, 2, W))
    AUX = np.zeros((n, K.N_AUX, W))
    AUXs = np.zeros((n, K.N_AUX, W))
    SIG = np.zeros((n, K.N_SIG, W))
    SIGs = np.zeros((n, K.N_SIG, W))
    # the member loops' views: a robot's rows as one flat array (see W)
    Xf = X.reshape((n, ns * W))
    XAf = XA.reshape((n, ns * W))
    XBf = XB.reshape((n, ns * W))
    ACCf = ACC.reshape((n, ns * W))
    TRf = TR.reshape((n, 2 * W))
    TAf = TA.reshape((n, 2 * W))
    TBf = TB.reshape((n, 2 * W))
    Uf = U.reshape((n, 2 * W))
    Usf = Us.reshape((n, 2 * W))
    AUXf = AUX.reshape((n, K.N_AUX * W))
    AUXsf = AUXs.reshape((n, K.N_AUX * W))
    SIGf = SIG.reshape((n, K.N_SIG * W))
    SIGsf = SIGs.reshape((n, K.N_SIG * W))
    Pf = Pl.reshape((n, K.N_PARAMS * W))
    PTf = PTl.reshape((n, 2 * W))
    EXTf = EXTl.reshape((n, K.N_EXT * W))
    alive = np.ones(nb, dtype=np.bool_)
    good = np.ones(nb, dtype=np.bool_)
    n_alive = nb
    general = cm_on == 1 or lim_on == 1 or dist_on == 1
    for bb in range(nb):
        status[b0 + bb, 0] = K.OK
        status[b0 + bb, 1] = -1
        status[b0 + bb, 2] = -1
    rec = 0
    h = dt
    for step in range(n_steps + 1):
        t = step * dt
        t_mid = t + 0.5 * dt
        for bb in range(nb):
            good[bb] = True
        # stage 1 at X (table TR): rates, inputs, signals, the check; next stage into XA
        _rhs_lockstep(t, t_mid, 0.5 * h, sigma_min, alive, Xf, TRf, parent, kind, mode, Pf, P0,
                      SDl, PDl, PTf, Cl, EXTf, segments, motion_const, lim_on, dist_on, cm_on,
                      Xf, XAf, TAf, ACCf, good, Uf, AUXf, SIGf)
        # the signals of PID and backstepping followers where they are read: a recorded
        # step, and the true separation of the check below when a member has a model c
        if cm_on == 1 or step % record_every == 0:
            _signals(nb, Xf, parent, kind, SDl, PDl, Cl, TRf, SIGf)
        if general:
            _sigma_check(kind, sigma_min, SIG, good)
        # _check itself names the reason and the robot of a member that fails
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
        # stage 2 at XA into XB, stage 3 at XB into XA, stage 4 at XA into X (and TR)
        _rhs_mid(t + 0.5 * h, t_mid, 0.5 * h, sigma_min, alive, XAf, TAf, parent, kind, mode,
                 Pf, P0, SDl, PDl, PTf, Cl, EXTf, segments, motion_const, lim_on, dist_on, cm_on,
                 Xf, XBf, TBf, ACCf, good, Usf, AUXsf, SIGsf)
        _rhs_mid(t + 0.5 * h, t_mid, h, sigma_min, alive, XBf, TBf, parent, kind, mode, Pf, P0,
                 SDl, PDl, PTf, Cl, EXTf, segments, motion_const, lim_on, dist_on, cm_on,
                 Xf, XAf, TAf, ACCf, good, Usf, AUXsf, SIGsf)
        _rhs_last(t + h, t_mid, h / 6.0, sigma_min, alive, XAf, TAf, parent, kind, mode, Pf, P0,
                  SDl, PDl, PTf, Cl, EXTf, segments, motion_const, lim_on, dist_on, cm_on,
                  Xf, Xf, TRf, ACCf, good, Usf, AUXsf, SIGsf)
    for bb in range(nb):
        if alive[bb]:
            status[b0 + bb, 3] = rec


@njit(cache=True, parallel=True, error_model="numpy", fastmath=False, nogil=True)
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


@njit(cache=True, error_model="numpy", fastmath=False, nogil=True)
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


@njit(cache=True, error_model="numpy", fastmath=False, nogil=True)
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
