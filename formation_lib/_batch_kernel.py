"""Lockstep batch kernel (numba): every batch member advanced by the same RK4 step together.

:func:`formation_lib._kernel.run_batch` runs the single-run kernel once per batch
member. Here the members of a batch are stepped together instead: every per-member
array carries the batch index innermost (``X[robot, column, member]``), and the loops
over robots, controller kinds and feature flags sit outside the loop over members, so
that loop has no branches and LLVM vectorises it (four or eight members per
instruction).

One source: a follower's step is the one of the single-run kernel's ``_rhs``
(:func:`formation_lib._kernel._measure_cs`, ``_disturbed`` and the cosine-and-sine
forms :func:`formation_lib._laws.pid_step_cs` and ``backstepping_step_cs``; for the ISM,
whose single-run step ``_ism_step`` takes ``gamma`` as an angle, the cosine-and-sine form
:func:`formation_lib._laws.ism_step_cs` of the same law, which the tests hold to
``_ism_step`` and to its sympy derivation), compiled a second time from its own code,
inlined, with the branch-free trigonometry of :mod:`formation_lib._vecmath` in place of
the C library's (which no loop with a call in it can vectorise) and fused multiply-adds
(``fastmath={'contract'}``, nothing else). As in ``_rhs``, every heading's cosine and
sine is taken once per stage (the table ``TR``) and shared by the measurement, the law
and the pose rates ``v cos(theta)``; those of ``phi_d`` once per chunk. On RK4's stages 2
to 4 a follower's come from stage 1's by a rotation through the small change of heading
(:func:`_rotated_members`), half the work of taking them anew.
The results therefore differ from the single runs' in the last bits, amplified by the
dynamics (the boundary layer of the ISM most): the tests hold every recorded signal of
every member to its single run within 1e-9 relative (1e-9 absolute near zero), and a
repeated batch to the same bits. The root leader is stepped with the single-run
kernel's own functions, so its signals equal the single runs'. When every member has
the same root leader (a gain sweep: the same pose and motion parameters, bit for bit),
each chunk steps it in its first lane alone and broadcasts its pose, the cosine and
sine of its heading and its inputs to the other lanes: the same operations on the same
values, so the same bits as stepping it in every lane.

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

The minimum distance of the signals (``SIG[..., 4]``) is not integrated: it is a
function of the recorded poses, computed by :func:`min_distance` at the end of each chunk.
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
_llvm.set_option("", "--vectorize-memory-check-threshold=1000")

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


# The member loops and _rhs_lockstep allocate nothing: compiled without reference counting
# (``_nrt=False``), their array arguments and the per-robot views cost no atomic increments
# (as in _kernel._rhs).
# One function per controller kind, each looping over the members: the loop body is
# the kind's step of _kernel._rhs (held = 0, no safety filter). Every load comes first,
# every store last, so that the body is one branch-free block once inlined. numba
# reads a global as a constant, so the functions as written here are the lean case of
# most batches (tuning, the gain sweeps): with _FEATURES False (no member has actuator
# limits or an input disturbance) neither the limits' divisions, nor the disturbance's
# sine, nor their eleven loads per member are computed. A branch-free loop computes both
# sides of a branch on a run-time flag, so these cost the lean case about a sixth of a
# member-step when compiled in. The copies made below with it True (``*_general``)
# serve every other batch.
# No member loop takes the bearing itself, nor the true separation of a member with a
# model c: the PID and backstepping loops measure with :func:`_lean_measure` (their laws
# use the bearing's cosine and sine only, as in _rhs's inner stages), the ISM loop with
# :func:`_ism_measure`. The signals (the bearing, and the true separation) come from
# :func:`_signal_members` on the stages that need them.
# Besides the rates and inputs every stage stores the separation ``SIGi[0]`` and the
# internals ``AUXi``, though only stage 1's are read (the separation by the divergence
# check, the internals when the step is recorded), before stage 2 writes over them:
# under a run-time flag the loop stays vectorised, but each such store becomes a masked
# store, dearer than a plain one on AVX2 (section 4.5.1 on a Zen 3 machine: the kernel
# 3 % faster without the flags). The other signals are :func:`_signals`'s wherever they
# are read, and a PID's internals are its four rates, taken from ``k1`` when recorded.
_FEATURES = False

@njit(error_model="numpy", inline="always")
def _lean_measure(xl, yl, cthl, sthl, x, y, cth, sth, c, sigma_d):
    """What a PID or backstepping follower's law needs: ``(sigma, e_sigma, sigma cos phi,
    sigma sin phi)``, model ``c``; no division.

    ``_kernel._measure_cs`` with ``bearing`` false gives ``cos phi`` and ``sin phi`` (two
    divisions by ``sigma``), and ``pid_step_cs`` and ``backstepping_step_cs`` use them only
    multiplied by ``sigma`` (``leader_frame_errors_cs``, ``follower_frame_errors_cs`` of
    their angle sums, linear in the two). The loops therefore pass these products, and 1
    for ``sigma`` (a product by 1 is exact): the same formulas to a few ulps, and at
    ``sigma = 0`` the same zero products.
    """
    sx, sy = vlaw.separation_vector(xl, yl, x, y, cth, sth, c)
    sigma = V.hypot(sx, sy)
    return sigma, sigma_d - sigma, -(sx * cthl + sy * sthl), sx * sthl - sy * cthl


@njit(error_model="numpy", inline="always")
def _ism_measure_cs(xl, yl, cthl, sthl, x, y, cth, sth, c, sigma_d, cpd, spd):
    """:func:`_ism_measure` but for its arctan2: ``(sigma, e_sigma, sigma cos e_phi,
    sigma sin e_phi, cos gamma, sin gamma)``, model ``c``.

    With the separation vector ``(sx, sy) = sigma (cos b, sin b)``, ``phi = b + pi -
    theta_l`` and ``gamma = b + pi - theta_f`` (as in ``_laws.bearing_cos_sin``), the
    cosine and sine of ``phi_d - phi`` are those of ``sigma`` times them (arctan2 takes no
    scale, so no division by ``sigma``), and ``gamma``'s take one reciprocal of
    ``sigma``; at ``sigma = 0`` the bearing ``b = 0`` of ``arctan2(0, 0)``.
    """
    sx, sy = vlaw.separation_vector(xl, yl, x, y, cth, sth, c)
    sigma = V.hypot(sx, sy)
    at_zero = sigma == 0.0
    ux = sx + at_zero  # (1, 0) at sigma = 0: b = 0
    inv = 1.0 / (sigma + at_zero)
    # sigma (cos phi, sin phi), then sigma (cos, sin) of phi_d - phi
    cphi, sphi = -(ux * cthl + sy * sthl), ux * sthl - sy * cthl
    cep, sep = vlaw.angle_difference_cs(cpd, spd, cphi, sphi)
    cgam = -(ux * cth + sy * sth) * inv
    sgam = (ux * sth - sy * cth) * inv
    return sigma, sigma_d - sigma, cep, sep, cgam, sgam


@njit(error_model="numpy", inline="always")
def _ism_measure(xl, yl, cthl, sthl, x, y, cth, sth, c, sigma_d, cpd, spd):
    """What an ISM follower's law needs, from the cosines and sines of the headings and
    of ``phi_d``: ``(sigma, e_sigma, e_phi, cos gamma, sin gamma)``, model ``c``.

    ``_kernel._measure_cs`` and ``_ism_step`` take the bearing ``phi`` (an arctan2 and a
    wrap), ``e_phi = wrap(phi_d - phi)`` (a wrap) and ``gamma = wrap(phi + theta_l -
    theta_f)`` (a wrap, a cosine and a sine). Here (:func:`_ism_measure_cs`) ``e_phi`` is
    the angle of ``sigma`` times the cosine and sine of ``phi_d - phi``, and ``gamma``'s
    cosine and sine take one reciprocal of ``sigma``: one arctan2, two divisions, no
    wrap, cosine or sine. The same values to a few ulps (``e_phi`` in ``(-pi, pi]``
    rather than ``[-pi, pi)``, the two ends being the same bearing). The signals that
    record ``phi`` come from :func:`_signal_members`. :func:`_ism_members` takes the
    same two steps in two of its loops.
    """
    sigma, e_s, cep, sep, cgam, sgam = _ism_measure_cs(xl, yl, cthl, sthl, x, y, cth, sth, c,
                                                       sigma_d, cpd, spd)
    return sigma, e_s, V.arctan2(sep, cep), cgam, sgam


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _ism_members(printed, t, Xi, Xj, Uj, TRi, TRj, Pi, SDi, PDi, PTi, Ci, EXTi, lim_on, dist_on,
                 cm_on, dXi, Ui, AUXi, SIGi):
    """Integral sliding mode, ``q = p`` (``_laws.ism_step_cs``: ``_kernel._ism_step`` with
    the exponent 1 and ``gamma``'s cosine and sine from :func:`_ism_measure`).

    Three loops over the members, each value parked between them in a row the last
    one writes over (a store and a load of a double change no bit): the measurement
    (:func:`_ism_measure_cs`; ``sigma cos e_phi``, ``sigma sin e_phi`` in ``AUXi[0:2]``,
    ``cos gamma``, ``sin gamma`` in ``Ui``), the arctan2 of ``e_phi``, then the law. One
    loop doing all three is one long chain of dependent operations per member (the
    arctan2's division and polynomial between two others) whose instructions fill the
    processor's scheduler before the next members' can start; three shorter loops
    overlap their members better (section 4.5.1 on a Zen 3 machine: the ISM's right-hand
    side about a sixth faster, the same bits).

    Its signal is the controller's separation: with a model ``c``, and on recorded
    steps, :func:`_signals` writes the true signals over it, as for the PID and
    backstepping followers.
    """
    nb = Xi.shape[1]
    for b in range(nb):
        sigma, e_s, cep, sep, cgam, sgam = _ism_measure_cs(
            Xj[0, b], Xj[1, b], TRj[0, b], TRj[1, b], Xi[0, b], Xi[1, b], TRi[0, b], TRi[1, b],
            EXTi[K.X_CMODEL, b], SDi[b], PTi[0, b], PTi[1, b])
        SIGi[0, b] = sigma
        dXi[3, b] = e_s
        AUXi[0, b] = cep
        AUXi[1, b] = sep
        Ui[0, b] = cgam
        Ui[1, b] = sgam
    for b in range(nb):
        dXi[4, b] = V.arctan2(AUXi[1, b], AUXi[0, b])
    for b in range(nb):
        cth = TRi[0, b]
        sth = TRi[1, b]
        c = EXTi[K.X_CMODEL, b]
        v, w, a0, a1 = vlaw.ism_step_cs(
            SIGi[0, b], Ui[0, b], Ui[1, b], dXi[3, b], dXi[4, b], Xi[3, b], Xi[4, b],
            Pi[K.P_ISM_LAMBDA, b], Pi[K.P_ISM_K, b], Pi[K.P_ISM_EPSILON, b], printed, c)
        if _FEATURES:
            v, w = _applied(v, w, t, EXTi[K.X_VMAX, b], EXTi[K.X_WMAX, b],
                            EXTi[K.X_WHEEL_R, b], EXTi[K.X_TRACK, b], EXTi[K.X_WHEEL_MAX, b],
                            EXTi[K.X_DV_BIAS, b], EXTi[K.X_DV_AMP, b], EXTi[K.X_DW_BIAS, b],
                            EXTi[K.X_DW_AMP, b], EXTi[K.X_DIST_FREQ, b], lim_on, dist_on)
        else:  # the default columns of every member: _applied's own else branch
            v, w = vlaw.saturate_inputs(v, w, np.inf, np.inf, 0.0, 0.0, np.inf)
        AUXi[0, b] = a0
        AUXi[1, b] = a1
        Ui[0, b] = v
        Ui[1, b] = w
        dXi[0, b] = v * cth
        dXi[1, b] = v * sth
        dXi[2, b] = w


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _pid_members(variant, t, Xi, Xj, Uj, TRi, TRj, Pi, SDi, PDi, PTi, Ci, EXTi, lim_on, dist_on,
                 cm_on, dXi, Ui, AUXi, SIGi):
    """PID of one variant (``_laws.pid_step_cs``)."""
    for b in range(Xi.shape[1]):
        cth = TRi[0, b]
        sth = TRi[1, b]
        cthl = TRj[0, b]
        sthl = TRj[1, b]
        c = EXTi[K.X_CMODEL, b]
        sd = SDi[b]
        sigma, e_s, scphi, ssphi = _lean_measure(Xj[0, b], Xj[1, b], cthl, sthl, Xi[0, b],
                                                 Xi[1, b], cth, sth, c, sd)
        v, w, et, ev, d_t, d_v = vlaw.pid_step_cs(  # sigma 1: see _lean_measure
            1.0, scphi, ssphi, cthl, sthl, cth, sth, Uj[0, b], Uj[1, b], Xi[3, b], Xi[4, b],
            Xi[5, b], Xi[6, b], sd, PTi[0, b], PTi[1, b], Pi[K.P_PID_KP, b],
            Pi[K.P_PID_KI, b], Pi[K.P_PID_KD, b], Pi[K.P_PID_TAU, b], variant, c)
        if _FEATURES:
            v, w = _applied(v, w, t, EXTi[K.X_VMAX, b], EXTi[K.X_WMAX, b],
                            EXTi[K.X_WHEEL_R, b], EXTi[K.X_TRACK, b], EXTi[K.X_WHEEL_MAX, b],
                            EXTi[K.X_DV_BIAS, b], EXTi[K.X_DV_AMP, b], EXTi[K.X_DW_BIAS, b],
                            EXTi[K.X_DW_AMP, b], EXTi[K.X_DIST_FREQ, b], lim_on, dist_on)
        else:  # the default columns of every member: _applied's own else branch
            v, w = vlaw.saturate_inputs(v, w, np.inf, np.inf, 0.0, 0.0, np.inf)
        SIGi[0, b] = sigma
        dXi[3, b] = et
        dXi[4, b] = ev
        dXi[5, b] = d_t
        dXi[6, b] = d_v
        Ui[0, b] = v
        Ui[1, b] = w
        dXi[0, b] = v * cth
        dXi[1, b] = v * sth
        dXi[2, b] = w


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _bs_members(t, Xi, Xj, Uj, TRi, TRj, Pi, SDi, PDi, PTi, Ci, EXTi, lim_on, dist_on, cm_on,
                dXi, Ui, AUXi, SIGi):
    """Backstepping (``_laws.backstepping_step_cs``)."""
    for b in range(Xi.shape[1]):
        th = Xi[2, b]
        cth = TRi[0, b]
        sth = TRi[1, b]
        cthl = TRj[0, b]
        sthl = TRj[1, b]
        c = EXTi[K.X_CMODEL, b]
        sd = SDi[b]
        sigma, e_s, scphi, ssphi = _lean_measure(Xj[0, b], Xj[1, b], cthl, sthl, Xi[0, b],
                                                 Xi[1, b], cth, sth, c, sd)
        v, w, r3, a0, a1, a2, a3 = vlaw.backstepping_step_cs(  # sigma 1: see _lean_measure
            1.0, scphi, ssphi, cthl, sthl, th, cth, sth, Uj[0, b], Uj[1, b], Xi[3, b], sd,
            PTi[0, b], PTi[1, b], Pi[K.P_BS_K1, b], Pi[K.P_BS_K2, b], Pi[K.P_BS_K3, b],
            Pi[K.P_BS_PRINTED, b], c)
        if _FEATURES:
            v, w = _applied(v, w, t, EXTi[K.X_VMAX, b], EXTi[K.X_WMAX, b],
                            EXTi[K.X_WHEEL_R, b], EXTi[K.X_TRACK, b], EXTi[K.X_WHEEL_MAX, b],
                            EXTi[K.X_DV_BIAS, b], EXTi[K.X_DV_AMP, b], EXTi[K.X_DW_BIAS, b],
                            EXTi[K.X_DW_AMP, b], EXTi[K.X_DIST_FREQ, b], lim_on, dist_on)
        else:  # the default columns of every member: _applied's own else branch
            v, w = vlaw.saturate_inputs(v, w, np.inf, np.inf, 0.0, 0.0, np.inf)
        SIGi[0, b] = sigma
        AUXi[0, b] = a0
        AUXi[1, b] = a1
        AUXi[2, b] = a2
        AUXi[3, b] = a3
        dXi[3, b] = r3
        Ui[0, b] = v
        Ui[1, b] = w
        dXi[0, b] = v * cth
        dXi[1, b] = v * sth
        dXi[2, b] = w


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _signal_members(Xi, Xj, TRi, TRj, SDi, PDi, Ci, SIGi):
    """The signals ``SIGi[0:4]`` (true separation, bearing and their errors) of a
    follower, whose member loop takes no bearing: ``_measure_cs``'s true
    values, from the robot's own ``c``, the same operations as with ``bearing`` true."""
    for b in range(Xi.shape[1]):
        c = Ci[b]
        _, _, _, _, _, _, s0, s1, s2, s3 = vkernel._measure_cs(
            Xj[0, b], Xj[1, b], Xj[2, b], TRj[0, b], TRj[1, b], Xi[0, b], Xi[1, b], Xi[2, b],
            TRi[0, b], TRi[1, b], c, c, SDi[b], PDi[b], False, True)
        SIGi[0, b] = s0
        SIGi[1, b] = s1
        SIGi[2, b] = s2
        SIGi[3, b] = s3


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _signals(X, parent, kind, SD, PD, C, TR, SIG):
    """:func:`_signal_members` of every follower (``TR`` of ``X``)."""
    for i in range(1, X.shape[0]):
        if kind[i] == K.KIND_PID or kind[i] == K.KIND_BS or kind[i] == K.KIND_ISM:
            j = parent[i]
            _signal_members(X[i], X[j], TR[i], TR[j], SD[i], PD[i], C[i], SIG[i])


def _general(fn):
    """``fn`` compiled again from its own code with ``_FEATURES`` True
    (its cached caller keeps the compiled copy, so this one needs no cache of its own)."""
    glob = dict(globals())
    glob["_FEATURES"] = True
    py = fn.py_func
    return njit(error_model="numpy", fastmath=FASTMATH, _nrt=False)(
        types.FunctionType(py.__code__, glob, py.__name__, py.__defaults__, py.__closure__))


_ism_members_general = _general(_ism_members)
_pid_members_general = _general(_pid_members)
_bs_members_general = _general(_bs_members)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _trig_members(Xi, TRi, nb):
    """``TRi[0, b], TRi[1, b]``: the cosine and sine of the heading ``Xi[2, b]`` of the
    members ``b < nb``."""
    for b in range(nb):
        th = Xi[2, b]
        TRi[0, b] = V.cos(th)
        TRi[1, b] = V.sin(th)


#: Largest heading change (rad) between a step's state and an RK4 stage's for which
#: :func:`_rotated_members` takes the stage's cosine and sine by rotation: the Taylor
#: polynomials below are exact to below half an ulp there (their first omitted terms are
#: ``0.1^11 / 11!`` and ``0.1^12 / 12!``, under 3e-19). At dt = 1 ms a stage turns by
#: ``dt omega / 2`` or ``dt omega``: 0.1 rad takes ``|omega| >= 100`` rad/s.
ROTATE_MAX = 0.1


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _rotated_members(Xi, Xbi, TRbi, TRi, nb):
    """``TRi[0, b], TRi[1, b]``: the cosine and sine of a stage's heading ``Xi[2, b]``
    from those of the step's heading ``Xbi[2, b]`` (``TRbi``, stage 1's), rotated by the
    difference ``d`` of the two: ``cos(a + d) = cos a cos d - sin a sin d`` and ``sin(a +
    d) = sin a cos d + cos a sin d``, with ``cos d`` and ``sin d`` from their Taylor
    polynomials (no range reduction: about half the operations of :func:`_trig_members`).

    ``d`` is the difference of the two stored headings, not the stage's ``coef * h *
    omega``: it is exact to an ulp of the heading, so the rotated values are within a
    few ulps of the direct ones, and no error is carried from step to step (stage 1 takes
    its cosine and sine directly). A member whose ``|d|`` exceeds :data:`ROTATE_MAX` gets
    :func:`_trig_members`' values: its own, whatever the other members' headings, so a
    member's bits do not depend on its chunk.
    """
    far = False
    for b in range(nb):
        d = Xi[2, b] - Xbi[2, b]
        z = d * d
        sd = d + d * z * (-1.0 / 6.0 + z * (1.0 / 120.0 + z * (-1.0 / 5040.0
                                                                + z * (1.0 / 362880.0))))
        cd = 1.0 + z * (-0.5 + z * (1.0 / 24.0 + z * (-1.0 / 720.0 + z * (
            1.0 / 40320.0 + z * (-1.0 / 3628800.0)))))
        c0 = TRbi[0, b]
        s0 = TRbi[1, b]
        TRi[0, b] = c0 * cd - s0 * sd
        TRi[1, b] = s0 * cd + c0 * sd
        far |= abs(d) > ROTATE_MAX
    if far:  # rare (a member turning at 100 rad/s, or diverging): those members only
        for b in range(nb):
            if abs(Xi[2, b] - Xbi[2, b]) > ROTATE_MAX:
                th = Xi[2, b]
                TRi[0, b] = V.cos(th)
                TRi[1, b] = V.sin(th)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _constant_members(Pi, TRi, dXi, Ui, nb):
    """A root leader with constant inputs: the inputs and pose rates of the members
    ``b < nb``."""
    for b in range(nb):
        v = Pi[K.P_CONST_V, b]
        w = Pi[K.P_CONST_OMEGA, b]
        Ui[0, b] = v
        Ui[1, b] = w
        dXi[0, b] = v * TRi[0, b]
        dXi[1, b] = v * TRi[1, b]
        dXi[2, b] = w


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _broadcast_leader(TRi, Ui):
    """A shared root leader's heading cosine and sine and its inputs, from lane 0 into
    every other member's lane (the rows the followers and the divergence check read)."""
    c = TRi[0, 0]
    s = TRi[1, 0]
    v = Ui[0, 0]
    w = Ui[1, 0]
    for b in range(1, TRi.shape[1]):
        TRi[0, b] = c
        TRi[1, b] = s
        Ui[0, b] = v
        Ui[1, b] = w


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _broadcast_pose(x, y, th, Xi):
    """A shared root leader's pose into every member's lane of its rows ``Xi[0:3]``."""
    for b in range(Xi.shape[1]):
        Xi[0, b] = x
        Xi[1, b] = y
        Xi[2, b] = th


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _stage_state(coef, h, X, k, ncol, leader_shared, Xs):
    """The state of an RK4 stage, ``Xs = X + coef * h * k`` (``coef`` 0.5 for stages 2
    and 3, 1 for stage 4: ``1.0 * h`` is ``h``, so the bits of ``X + h * k``).

    ``X``, ``k`` and ``Xs`` are ``[robot, column, member]``. Each robot from
    ``leader_shared`` on sums its integrated columns (``ncol[i]``) as one run of
    ``ncol[i] * nb`` values of its rows flattened: one vectorised loop per robot instead
    of one per column (a quarter faster), the same expression per value. A shared root
    leader (``leader_shared`` 1) is summed in lane 0 and its pose broadcast to every
    lane (:func:`_broadcast_pose`).
    """
    n = X.shape[0]
    nb = X.shape[2]
    Xf = X.reshape(n, X.shape[1] * nb)
    kf = k.reshape(n, X.shape[1] * nb)
    Xsf = Xs.reshape(n, X.shape[1] * nb)
    for i in range(leader_shared, n):
        for e in range(ncol[i] * nb):
            Xsf[i, e] = Xf[i, e] + coef * h * kf[i, e]
    if leader_shared == 1:
        _broadcast_pose(X[0, 0, 0] + coef * h * k[0, 0, 0],
                        X[0, 1, 0] + coef * h * k[0, 1, 0],
                        X[0, 2, 0] + coef * h * k[0, 2, 0], Xs[0])


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _rk4_update(h, k1, k2, k3, k4, ncol, leader_shared, h6, all_alive, X):
    """RK4's step of every live member in place, ``X + h / 6 (k1 + 2 k2 + 2 k3 + k4)``.

    ``h6[b]`` is ``h / 6`` for a live member and 0 for a stopped one, whose state is
    never read for it again (neither recorded nor checked): ``X + 0 (...)`` leaves it as
    it is while its rates are finite. A plain store where selecting the old state
    would be a masked one (``vmaskmovpd``, dear on AVX2), with no branch in the loop
    over the members. While no member has stopped (``all_alive``, the usual case) each
    robot's integrated columns are summed as one run of ``ncol[i] * nb`` values of its
    rows flattened (one loop per robot instead of one per column, no load of ``h6``).
    Either way a live member gets the same expression, hence the same bits. A shared
    root leader (``leader_shared`` 1) is stepped in lane 0 with the same expression
    (whichever member lane 0 is) and its pose broadcast to every lane.
    """
    n = X.shape[0]
    nb = X.shape[2]
    if all_alive:
        w = X.shape[1] * nb
        Xf = X.reshape(n, w)
        k1f = k1.reshape(n, w)
        k2f = k2.reshape(n, w)
        k3f = k3.reshape(n, w)
        k4f = k4.reshape(n, w)
        for i in range(leader_shared, n):
            for e in range(ncol[i] * nb):
                Xf[i, e] = Xf[i, e] + h / 6.0 * (k1f[i, e] + 2.0 * k2f[i, e] + 2.0 * k3f[i, e]
                                                 + k4f[i, e])
    else:
        for i in range(leader_shared, n):
            for m in range(ncol[i]):
                for bb in range(nb):
                    X[i, m, bb] = X[i, m, bb] + h6[bb] * (k1[i, m, bb] + 2.0 * k2[i, m, bb]
                                                          + 2.0 * k3[i, m, bb] + k4[i, m, bb])
    if leader_shared == 1:
        _broadcast_pose(
            X[0, 0, 0] + h / 6.0 * (k1[0, 0, 0] + 2.0 * k2[0, 0, 0] + 2.0 * k3[0, 0, 0]
                                    + k4[0, 0, 0]),
            X[0, 1, 0] + h / 6.0 * (k1[0, 1, 0] + 2.0 * k2[0, 1, 0] + 2.0 * k3[0, 1, 0]
                                    + k4[0, 1, 0]),
            X[0, 2, 0] + h / 6.0 * (k1[0, 2, 0] + 2.0 * k2[0, 2, 0] + 2.0 * k3[0, 2, 0]
                                    + k4[0, 2, 0]), X[0])


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _check_robot(Xi, Ui, SIGi, nc, sigma_lo, good):
    """``good[b] &=`` the conditions of ``_kernel._check`` on one robot's rows: its
    ``nc`` integrated columns finite, its position and inputs within their bounds, its
    separation ``SIGi[0]`` at least ``sigma_lo`` (``-inf`` for the root leader, whose row
    is zero).

    A position column's bound fails for NaN and infinity too, so its finiteness is not
    tested again: one loop for the pose, inputs and separation, one per controller
    state, instead of one per column and condition. The same flags, hence the same
    stops.
    """
    for b in range(Xi.shape[1]):
        good[b] = (good[b] & (abs(Xi[0, b]) <= K.STATE_BOUND) & (abs(Xi[1, b]) <= K.STATE_BOUND)
                   & np.isfinite(Xi[2, b]) & (abs(Ui[0, b]) <= K.SPEED_BOUND)
                   & (abs(Ui[1, b]) <= K.TURN_RATE_BOUND) & (SIGi[0, b] >= sigma_lo))
    for m in range(3, nc):
        for b in range(Xi.shape[1]):
            good[b] = good[b] & np.isfinite(Xi[m, b])


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
def _rhs_lockstep(t, t_seg, X, parent, kind, mode, P, P0, SD, PD, PT, C, EXT, segments,
                  motion_const, leader_shared, lim_on, dist_on, cm_on, Xb, TRb, rotate, TR, dX,
                  U, AUX, SIG):
    """Closed-loop right-hand side of every member: :func:`formation_lib._kernel._rhs`
    with ``held`` = 0, no safety filter and no distance; arrays ``[robot, column, member]``.

    ``TR`` receives the cosine and sine of every heading (``_rhs``'s ``TRIG[:, :2]``),
    ``PT`` holds those of ``PD``. With ``rotate`` 1 (RK4's stages 2 to 4) a follower's
    are stage 1's (``TRb``, of the step's state ``Xb``) rotated to its stage heading
    (:func:`_rotated_members`); the root leader's are always taken directly. Every call
    writes the followers' separations ``SIG[i, 0]`` and the ISM and backstepping internals
    ``AUX``; only those of RK4's stage 1 are read (by the divergence check, and recorded),
    before stage 2 writes over them. Columns that ``_rhs`` sets to zero (unused controller
    rates, internals and signals, everything of the leader but its pose rates) are zero
    from allocation and never written here.

    ``leader_shared`` 1: every member's root leader is the same (its pose rows hold the
    same values in every lane): the same loops step it in lane 0 alone, and its ``TR``
    and ``U`` rows are broadcast to the other lanes; only lane 0 of its rates ``dX[0]``
    is written.
    """
    nb = X.shape[2]
    nl = 1 if leader_shared == 1 else nb  # the leader's lanes
    # per robot, through its rows as arrays of their own (see below): the same loop over
    # X[i, 2, b] and TR[i, :, b] is not vectorised (ten times slower)
    _trig_members(X[0], TR[0], nl)
    for i in range(1, X.shape[0]):
        if rotate == 1:
            _rotated_members(X[i], Xb[i], TRb[i], TR[i], nb)
        else:
            _trig_members(X[i], TR[i], nb)
    # root leader; a motion other than constant inputs through the single-run kernel's
    # own function (a call per member)
    if motion_const == 1:
        _constant_members(P[0], TR[0], dX[0], U[0], nl)
    else:
        for b in range(nl):
            th = X[0, 2, b]
            v, w = K._motion_input(t, t_seg, X[0, 0, b], X[0, 1, b], th, P0[b], segments)
            U[0, 0, b] = v
            U[0, 1, b] = w
            dX[0, 0, b] = v * np.cos(th)
            dX[0, 1, b] = v * np.sin(th)
            dX[0, 2, b] = w
    if leader_shared == 1:
        _broadcast_leader(TR[0], U[0])
    general = cm_on == 1 or lim_on == 1 or dist_on == 1
    for i in range(1, X.shape[0]):
        # one robot's rows as arrays of their own: LLVM then checks at run time that
        # the leader's inputs and the follower's outputs do not overlap, where one
        # array indexed by two robots would stop it from vectorising at all
        j = parent[i]
        printed = (mode[i] & ISM_PRINTED) != 0
        args = (t, X[i], X[j], U[j], TR[i], TR[j], P[i], SD[i], PD[i], PT[i], C[i], EXT[i],
                lim_on, dist_on, cm_on, dX[i], U[i], AUX[i], SIG[i])
        if kind[i] == K.KIND_ISM and general:
            _ism_members_general(printed, *args)
        elif kind[i] == K.KIND_ISM:
            _ism_members(printed, *args)
        elif kind[i] == K.KIND_PID and general:
            _pid_members_general(mode[i], *args)
        elif kind[i] == K.KIND_PID:
            _pid_members(mode[i], *args)
        elif general:
            _bs_members_general(*args)
        else:
            _bs_members(*args)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _run_chunk(b0, b1, X0, parent, kind, mode, P, SD, PD, C, EXT, segments, motion_const,
               leader_shared, lim_on, dist_on, cm_on, dt, n_steps, record_every, sigma_min,
               T_out, X_out, U_out, SIG_out, AUX_out, XC_out, status):
    """Members ``b0 <= b < b1`` in lockstep: ``_run_one`` of :mod:`formation_lib._kernel`
    with ``sampled`` = 0, each member stopping (and freezing) at its own divergence;
    then :func:`min_distance` of the chunk's members.

    With ``leader_shared`` 1 (every member has the same root leader) the leader is
    integrated once, in lane 0, and its pose broadcast to every lane after each stage:
    the same operations on the same values, hence the same bits in every live member. A
    stopped member's leader rows then move on with the others' (its own are frozen); they
    are never read for it again (neither recorded nor checked).
    """
    n = X0.shape[1]
    ns = 3 + K.N_CTRL
    nb = b1 - b0
    # batch-innermost copies of the member arrays
    Pl = np.empty((n, K.N_PARAMS, nb))
    P0 = np.empty((nb, K.N_PARAMS))
    SDl = np.empty((n, nb))
    PDl = np.empty((n, nb))
    Cl = np.empty((n, nb))
    PTl = np.empty((n, 2, nb))  # cos, sin of phi_d: _kernel._fill_phi_d_trig, per member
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
    # columns a robot integrates: its pose and its controller's states (ISM two, PID
    # four, backstepping one); the rest keep their initial zeros, so the stage states
    # start as copies of X and those columns are never touched again
    ncol = np.empty(n, dtype=np.int64)
    for i in range(n):
        ncol[i] = 3 + (2 if kind[i] == K.KIND_ISM else 4 if kind[i] == K.KIND_PID
                       else 1 if kind[i] == K.KIND_BS else 0)
    Xs = X.copy()
    k1 = np.zeros_like(X)
    k2 = np.zeros_like(X)
    k3 = np.zeros_like(X)
    k4 = np.zeros_like(X)
    U = np.zeros((n, 2, nb))
    Us = np.zeros((n, 2, nb))
    AUX = np.zeros((n, K.N_AUX, nb))
    SIG = np.zeros((n, K.N_SIG, nb))
    TR1 = np.zeros((n, 2, nb))  # stage 1's cosines and sines, rotated on stages 2-4
    TR = np.zeros((n, 2, nb))
    alive = np.ones(nb, dtype=np.bool_)
    h6 = np.full(nb, dt / 6.0)  # a member's RK4 weight, 0 once it has stopped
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
        recorded = step % record_every == 0
        _rhs_lockstep(t, t_mid, X, parent, kind, mode, Pl, P0, SDl, PDl, PTl, Cl, EXTl,
                      segments, motion_const, leader_shared, lim_on, dist_on, cm_on, X, TR1, 0,
                      TR1, k1, U, AUX, SIG)
        # the followers' signals where they are read: a recorded
        # step, and the true separation of the check below when a member has a model c
        if cm_on == 1 or recorded:
            _signals(X, parent, kind, SDl, PDl, Cl, TR1, SIG)
        # the conditions of _kernel._check, branch-free over the members; _check itself
        # names the reason and the robot of a member that fails
        # (a bound on |v| or |omega| fails for a non-finite input too)
        # a shared leader: its conditions once, on lane 0 (ncol[0] = 3)
        g0 = True
        if leader_shared == 1:
            g0 = (np.isfinite(X[0, 0, 0]) & np.isfinite(X[0, 1, 0]) & np.isfinite(X[0, 2, 0])
                  & (abs(X[0, 0, 0]) <= K.STATE_BOUND) & (abs(X[0, 1, 0]) <= K.STATE_BOUND)
                  & (abs(U[0, 0, 0]) <= K.SPEED_BOUND) & (abs(U[0, 1, 0]) <= K.TURN_RATE_BOUND))
        for bb in range(nb):
            good[bb] = g0
        for i in range(leader_shared, n):
            _check_robot(X[i], U[i], SIG[i], ncol[i],
                         -np.inf if kind[i] == K.KIND_MOTION else sigma_min, good)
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
                    h6[bb] = 0.0
                    n_alive -= 1
        if n_alive == 0:
            break
        if recorded:
            # a PID's internals are its states' rates (pid_step_cs), stored once in k1
            for i in range(n):
                if kind[i] == K.KIND_PID:
                    for m in range(4):
                        for bb in range(nb):
                            AUX[i, m, bb] = k1[i, 3 + m, bb]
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
        _stage_state(0.5, h, X, k1, ncol, leader_shared, Xs)
        _rhs_lockstep(t + 0.5 * h, t_mid, Xs, parent, kind, mode, Pl, P0, SDl, PDl, PTl, Cl, EXTl,
                      segments, motion_const, leader_shared, lim_on, dist_on, cm_on, X, TR1, 1,
                      TR, k2, Us, AUX, SIG)
        _stage_state(0.5, h, X, k2, ncol, leader_shared, Xs)
        _rhs_lockstep(t + 0.5 * h, t_mid, Xs, parent, kind, mode, Pl, P0, SDl, PDl, PTl, Cl, EXTl,
                      segments, motion_const, leader_shared, lim_on, dist_on, cm_on, X, TR1, 1,
                      TR, k3, Us, AUX, SIG)
        _stage_state(1.0, h, X, k3, ncol, leader_shared, Xs)
        _rhs_lockstep(t + h, t_mid, Xs, parent, kind, mode, Pl, P0, SDl, PDl, PTl, Cl, EXTl,
                      segments, motion_const, leader_shared, lim_on, dist_on, cm_on, X, TR1, 1,
                      TR, k4, Us, AUX, SIG)
        _rk4_update(h, k1, k2, k3, k4, ncol, leader_shared, h6, n_alive == nb, X)
    for bb in range(nb):
        if alive[bb]:
            status[b0 + bb, 3] = rec
    # the distances of the chunk's recorded poses, in the chunk's thread
    min_distance(X_out[b0:b1], C[b0:b1], status[b0:b1, 3].copy(), SIG_out[b0:b1])


@njit(cache=True, parallel=True, error_model="numpy", fastmath=False, nogil=True)
def run_lockstep(X0, parent, kind, mode, P, SD, PD, C, EXT, segments, motion_const,
                 leader_shared, lim_on, dist_on, cm_on, dt, n_steps, record_every, sigma_min,
                 chunk,
                 T_out, X_out, U_out, SIG_out, AUX_out, XC_out, status):
    """Integrate ``B`` members (leading axis of the per-member inputs and outputs).

    Chunks of ``chunk`` members run in lockstep, the chunks in parallel threads.
    Inputs and outputs are laid out as for :func:`formation_lib._kernel.run_batch`
    (``X0`` (B, R, 3), ``P`` (B, R, N_PARAMS), ..., ``X_out`` (B, n_rec, R, 3),
    ``status`` (B, 4)); ``mode`` (R,) holds the per-robot switching form of the ISM
    (bits ``ISM_BOUNDARY``, ``ISM_PRINTED``) or the PID variant; ``motion_const``,
    ``leader_shared``, ``lim_on``, ``dist_on``, ``cm_on`` (0 or 1) say whether the leader
    moves with constant inputs, whether every member's root leader is the same (pose and
    motion parameters, bit for bit: each chunk then steps it in one lane, see
    :func:`_run_chunk`) and whether any member has limits, disturbances or a model ``c``.
    ``SIG_out[..., 4]`` is :func:`min_distance`'s, computed by each chunk's thread.
    """
    B = X0.shape[0]
    n_chunks = (B + chunk - 1) // chunk
    for q in prange(n_chunks):
        b0 = q * chunk
        b1 = min(B, b0 + chunk)
        _run_chunk(b0, b1, X0, parent, kind, mode, P, SD, PD, C, EXT, segments, motion_const,
                   leader_shared, lim_on, dist_on, cm_on, dt, n_steps, record_every, sigma_min,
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
                        leader_shared, lim_on, dist_on, cm_on, dt, n_steps, record_every,
                        sigma_min, chunk,
                        T_out, X_out, U_out, SIG_out, AUX_out, XC_out, status):
    """Same as :func:`run_lockstep` in the calling thread."""
    B = X0.shape[0]
    for b0 in range(0, B, chunk):
        _run_chunk(b0, min(B, b0 + chunk), X0, parent, kind, mode, P, SD, PD, C, EXT,
                   segments, motion_const, leader_shared, lim_on, dist_on, cm_on, dt, n_steps,
                   record_every, sigma_min, T_out, X_out, U_out, SIG_out, AUX_out, XC_out,
                   status)
