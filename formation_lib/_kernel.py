"""Compiled closed-loop simulation kernel (numba).

The formation is flattened into arrays so that one compiled loop integrates
every robot, and a batch axis integrates many parameter sets in parallel.
Robots are stored in topological order: robot 0 is the root leader, every
other robot's parent has a smaller index. The public entry points are
:func:`formation_lib.simulate` and :func:`formation_lib.simulate_batch`; this
module is an implementation detail.
"""

from __future__ import annotations

import types
from pathlib import Path

import numpy as np
from numba import njit, prange

from ._jitcache import prepare_cache

# Before any function is compiled: drop caches built against an older _laws.py in every
# folder numba may use, and fall back to a temporary folder when none is writable.
prepare_cache(Path(__file__), Path(__file__).with_name("_laws.py"))

from . import _laws as law  # noqa: E402

# controller kinds
KIND_MOTION = 0
KIND_ISM = 1
KIND_PID = 2
KIND_BS = 3
# leader motion kinds (column P_MOTION_KIND of a KIND_MOTION robot)
MOTION_CONSTANT = 0
MOTION_PIECEWISE = 1
MOTION_S_PATH = 2
MOTION_TRACK = 3
# sizes
N_PARAMS = 8
# Parameter columns (P[i, :], N_PARAMS wide), by what robot i runs: the one layout the
# controllers' and motions' params() fill, both kernels read, and tools/jsgen.py exports
# to the browser engine (tests/test_kernel_layout.py holds the three together). Flags
# are stored as 0.0 / 1.0 and read as ``> 0.5``.
# integral sliding mode
P_ISM_LAMBDA = 0
P_ISM_K = 1
P_ISM_EPSILON = 2  # boundary layer; <= 0: the sign function
P_ISM_RATIO = 3  # q / p
P_ISM_PRINTED = 4  # flag: the printed gain matrix [[k, 0], [k, 0]]
P_ISM_ON_SURFACE = 5  # flag: start on the surface, S(0) = 0
# PID
P_PID_KP = 0
P_PID_KI = 1
P_PID_KD = 2
P_PID_TAU = 3
P_PID_VARIANT = 4  # 0 task space, 1 printed, 2 structural, 3 rescaled
# backstepping
P_BS_K1 = 0
P_BS_K2 = 1
P_BS_K3 = 2
P_BS_PRINTED = 3  # flag: the printed sin(phi_d + alpha) in omega_f
# the root leader's motion: its kind, then the kind's own columns
P_MOTION_KIND = 0
P_CONST_V = 1
P_CONST_OMEGA = 2
P_PIECE_FIRST = 1  # first row of the motion in the segment table
P_PIECE_COUNT = 2
P_SPATH_V = 1
P_SPATH_AMPLITUDE = 2
P_SPATH_PERIOD = 3
P_TRACK_PATH = 1  # reference path code (_laws.reference_state)
P_TRACK_P0 = 2  # the path's two parameters (_laws.reference_state)
P_TRACK_P1 = 3
P_TRACK_KX = 4
P_TRACK_KY = 5
P_TRACK_KTHETA = 6
N_CTRL = 4
N_AUX = 4
N_SIG = 6
# per-robot extension columns (EXT): model c, limits, disturbance, safety filter
X_CMODEL = 0
X_VMAX = 1
X_WMAX = 2
X_WHEEL_R = 3
X_TRACK = 4
X_WHEEL_MAX = 5
X_DV_BIAS = 6
X_DV_AMP = 7
X_DW_BIAS = 8
X_DW_AMP = 9
X_DIST_FREQ = 10
X_SAFE_ON = 11
X_SAFE_D = 12
X_SAFE_ALPHA = 13
N_EXT = 14
MAX_CONSTRAINTS = 64
# status codes
OK = 0
NON_FINITE = 1
SINGULAR = 2
UNBOUNDED = 3
TOO_FAST = 4
TOO_FAST_TURN = 5

# Compile flags, and why. ``_nrt=False`` on every function that takes arrays but allocates
# none: numba otherwise increments and decrements the reference count of each array
# argument at every call (an atomic operation each), and _rhs takes seventeen arrays,
# four calls a step: that was 30 % of a run. ``inline="always"`` on the per-controller
# steps (scalars in, scalars out): inlined into _rhs, their sines and cosines of the
# follower's heading merge with the ones _rhs takes for the pose rates. Neither changes a
# number: the same operations in the same order. ``fastmath=False`` everywhere, written
# out, so that no function inherits the batch kernel's flags (see ``_laws.py``).

#: Feature switches, constants to numba (it prunes a branch on them before it compiles the
#: branch's calls). The kernels below have every feature; :data:`run_serial_plain` is the
#: same code compiled with both 0, for the runs that use neither (continuous-time control,
#: no safety filter): a first run in a fresh process then compiles neither the filter
#: and its quadratic programme nor the sampled-data loop.
WITH_SAFETY = 1
WITH_SAMPLING = 1
#: 1: record each follower's minimum distance to another robot (SIG column 4). Always 1 in
#: Python (numba prunes the test); the in-browser engine turns it off for a run whose
#: caller reads no minimum distance (a live panel), where it was a twentieth of the kernel.
WITH_MIN_DISTANCE = 1

#: Divergence bounds (documented in :mod:`formation_lib.simulator`): a run stops when a
#: robot's position leaves |x|, |y| <= STATE_BOUND (m), or its applied input leaves
#: |v| <= SPEED_BOUND (m/s), |omega| <= TURN_RATE_BOUND (rad/s). They are far above any
#: wheeled robot (the built-in runs stay below 2e2 m/s and 2e3 rad/s); a run beyond them
#: has diverged, whatever its numbers still look like. The turn-rate bound leaves room for
#: the book's one-step look at a backstepping column, whose commanded omega grows
#: geometrically along the column (5e5 rad/s at the eighth robot).
STATE_BOUND = 1.0e6
SPEED_BOUND = 1.0e3
TURN_RATE_BOUND = 1.0e6


@njit(cache=True, error_model="numpy", fastmath=False, _nrt=False)
def _motion_input(t, t_seg, x, y, th, p, segments):
    """Leader input at time ``t``; piecewise segments are looked up at ``t_seg``.

    The integrator passes the midpoint of the current step as ``t_seg``, so all
    four Runge-Kutta stages of a step see the same segment: a switch on a step
    boundary is then integrated exactly (left-continuous inputs).
    """
    kind = int(p[P_MOTION_KIND])
    if kind == MOTION_CONSTANT:
        return p[P_CONST_V], p[P_CONST_OMEGA]
    if kind == MOTION_PIECEWISE:
        # binary search for the last segment starting at or before t_seg (start times
        # strictly increase; before the first start the first segment holds)
        lo = int(p[P_PIECE_FIRST])
        hi = lo + int(p[P_PIECE_COUNT]) - 1
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if segments[mid, 0] <= t_seg:
                lo = mid
            else:
                hi = mid - 1
        return segments[lo, 1], segments[lo, 2]
    if kind == MOTION_S_PATH:
        return p[P_SPATH_V], p[P_SPATH_AMPLITUDE] * np.cos(law.TWO_PI * t / p[P_SPATH_PERIOD])
    xr, yr, thr, vr, wr = law.reference_state(int(p[P_TRACK_PATH]), p[P_TRACK_P0],
                                              p[P_TRACK_P1], t)
    return law.tracking_law(x, y, th, xr, yr, thr, vr, wr, p[P_TRACK_KX], p[P_TRACK_KY],
                            p[P_TRACK_KTHETA])


@njit(cache=True, error_model="numpy", fastmath=False, _nrt=False)
def _init_controller(X, parent, kind, P, SD, PD, C, EXT):
    """Initial controller states, from the initial poses (as the controller sees them)."""
    for i in range(1, X.shape[0]):
        j = parent[i]
        k = kind[i]
        sigma, phi = law.separation_bearing(X[j, 0], X[j, 1], X[j, 2],
                                            X[i, 0], X[i, 1], X[i, 2], EXT[i, X_CMODEL])
        if k == KIND_ISM:
            if P[i, P_ISM_ON_SURFACE] > 0.5:  # S(0) = 0
                X[i, 3] = -(SD[i] - sigma) / P[i, P_ISM_LAMBDA]
                X[i, 4] = -law.wrap(PD[i] - phi) / P[i, P_ISM_LAMBDA]
        elif k == KIND_PID:
            et, ev = law.leader_frame_errors(sigma, phi, SD[i], PD[i])
            X[i, 5] = et
            X[i, 6] = ev
        elif k == KIND_BS:
            X[i, 3] = X[i, 2]


@njit(cache=True, error_model="numpy", fastmath=False, _nrt=False)
def _largest_barrier(A, m):
    """Slot (of the first ``m``) whose barrier value ``A[slot, 2]`` is largest."""
    best = 0
    for s in range(1, m):
        if A[s, 2] > A[best, 2]:
            best = s
    return best


@njit(cache=True, error_model="numpy", fastmath=False, _nrt=False)
def _safety_filter(i, X, U, C, EXT, OBS, n_obs, kind, v, w, A, b):
    """Control-barrier-function filter on the front point of follower ``i``.

    Barrier ``h = |p_i - p_j|^2 - d^2`` for every other robot ``j`` (front points)
    and ``h = |p_i - o|^2 - (r + d/2)^2`` for every obstacle. Constraint
    ``dh/dt >= -alpha h``; a follower takes half of it for another filtered
    follower (relative to the root leader's front-point velocity ``w``, which both
    see: ``2 d.u_i >= -alpha h / 2 + 2 d.w``, the halves summing to the pair's
    constraint) and all of it (with the leader's known velocity) for the root leader.
    At most ``MAX_CONSTRAINTS`` constraints: with more robots than that, the
    nearest ones are kept (``A`` has a third column holding each slot's ``h``).
    Returns the filtered ``(v, omega)`` and whether the filter changed them.
    """
    cm = EXT[i, X_CMODEL]
    d = EXT[i, X_SAFE_D]
    alpha = EXT[i, X_SAFE_ALPHA]
    th = X[i, 2]
    px, py = law.front_point(X[i, 0], X[i, 1], th, C[i])
    ux, uy = law.front_point_velocity(th, v, w, cm)
    wx, wy = law.front_point_velocity(X[0, 2], U[0, 0], U[0, 1], C[0])
    # Far robots' barriers are slack; when there are more robots than slots, the
    # slots hold the nearest ones (smallest h), and obstacles keep up to half of them.
    m = np.int64(0)  # not a literal 0, which numba would compile the callees for too
    cap = MAX_CONSTRAINTS - min(n_obs, MAX_CONSTRAINTS // 2)
    farthest = -1
    for j in range(X.shape[0]):
        if j == i:
            continue
        qx, qy = law.front_point(X[j, 0], X[j, 1], X[j, 2], C[j])
        dx = px - qx
        dy = py - qy
        h = dx * dx + dy * dy - d * d
        if m < cap:
            slot = m
            m += 1
        else:
            if farthest < 0:
                farthest = _largest_barrier(A, m)
            if h >= A[farthest, 2]:
                continue
            slot = farthest
        A[slot, 0] = 2.0 * dx
        A[slot, 1] = 2.0 * dy
        A[slot, 2] = h
        if kind[j] == KIND_MOTION:
            lx, ly = law.front_point_velocity(X[j, 2], U[j, 0], U[j, 1], C[j])
            b[slot] = -alpha * h + 2.0 * (dx * lx + dy * ly)
        elif EXT[j, X_SAFE_ON] > 0.5:
            # The pair's constraint is on the relative velocity, 2 d.(u_i - u_j) >= -alpha h.
            # Each of two filtered robots keeps its half relative to one velocity both see
            # alike, the root leader's (robot 0) front-point velocity w: the halves sum to
            # the pair's constraint for any common w, and w = 0 would bound each robot's
            # absolute velocity, filtering robots that move in parallel.
            b[slot] = -0.5 * alpha * h + 2.0 * (dx * wx + dy * wy)
        else:
            b[slot] = -alpha * h
        if slot == farthest:
            farthest = _largest_barrier(A, m)
    for o in range(n_obs):
        if m >= MAX_CONSTRAINTS:
            break
        dx = px - OBS[o, 0]
        dy = py - OBS[o, 1]
        r = OBS[o, 2] + 0.5 * d
        A[m, 0] = 2.0 * dx
        A[m, 1] = 2.0 * dy
        A[m, 2] = 0.0
        b[m] = -alpha * (dx * dx + dy * dy - r * r)
        m += 1
    fx, fy, _ = law.min_norm_qp_2d(ux, uy, A, b, m)
    changed = abs(fx - ux) + abs(fy - uy) > 1e-12 * (1.0 + abs(ux) + abs(uy))
    vf, wf = law.front_point_inverse(th, fx, fy, cm)
    return vf, wf, changed


@njit(cache=True, error_model="numpy", fastmath=False, inline="always")
def _ism_step(sigma, phi, e_s, e_p, thl, th, xi_s, xi_p, lam, gain, eps, ratio, printed, c):
    """Integral sliding mode: ``(v, omega)``, the rates of its two integrals, and the
    sliding variables ``(S_sigma, S_phi)`` (its internals). ``printed``: the printed
    gain matrix ``[[k, 0], [k, 0]]``; ``eps`` <= 0: the sign function."""
    s_s = e_s + lam * xi_s
    s_p = e_p + lam * xi_p
    if eps > 0.0:
        sw_s = law.saturation(s_s, eps)
        sw_p = law.saturation(s_p, eps)
    else:
        sw_s = np.sign(s_s)
        sw_p = np.sign(s_p)
    if printed:
        sw_p = sw_s
    gamma = law.relative_gamma(phi, thl, th)
    v, w = law.ism_law(sigma, phi, gamma, e_s, e_p, s_s, s_p, lam, gain, gain, sw_s, sw_p,
                       ratio, c)
    return v, w, law.signed_power(e_s, ratio), law.signed_power(e_p, ratio), s_s, s_p


# _rhs's steps (_measure_cs, _laws.pid_step_cs, backstepping_step_cs): every cosine and
# sine from _rhs's table TRIG (one pair per heading and stage, phi_d's once per run) and the
# angle identities of _laws; a PID or backstepping follower costs one hypot and one arctan2
# (the angle-taking laws of _laws, which tests/test_kernel_trig.py compares them with, take
# ten or twelve calls). The ISM keeps _ism_step above (its gamma from the angles): its sign
# form is chaotic. The batch kernel compiles these same steps a second time.

@njit(cache=True, error_model="numpy", fastmath=False, inline="always")
def _measure_cs(xl, yl, thl, cthl, sthl, x, y, th, cth, sth, c, c_true, sigma_d, phi_d,
                distinct, bearing):
    """What a follower's controller measures and what its signals record, from the cosines
    and sines of the headings.

    Returns ``(sigma, phi, e_sigma, e_phi)`` as the controller sees them (model ``c``),
    ``cos phi, sin phi`` of that bearing, and the true ``(sigma, phi, e_sigma, e_phi)``
    (robot ``c_true``); ``distinct`` says whether the two offsets differ (when not, the
    true values are the same ones). With ``bearing`` false, ``phi`` and ``e_phi`` (an
    arctan2) are 0 and the true values not taken.
    """
    sx, sy = law.separation_vector(xl, yl, x, y, cth, sth, c)
    sigma = np.hypot(sx, sy)
    cphi, sphi = law.bearing_cos_sin(sx, sy, sigma, cthl, sthl)
    e_s = sigma_d - sigma
    phi = 0.0
    e_p = 0.0
    if bearing:
        phi = law.wrap_scalar(law.bearing_unwrapped(sx, sy, thl))
        e_p = law.wrap_scalar(phi_d - phi)
    if distinct and bearing:
        tx, ty = law.separation_vector(xl, yl, x, y, cth, sth, c_true)
        true_sigma = np.hypot(tx, ty)
        true_phi = law.wrap_scalar(law.bearing_unwrapped(tx, ty, thl))
        return (sigma, phi, e_s, e_p, cphi, sphi, true_sigma, true_phi, sigma_d - true_sigma,
                law.wrap_scalar(phi_d - true_phi))
    return sigma, phi, e_s, e_p, cphi, sphi, sigma, phi, e_s, e_p


@njit(cache=True, error_model="numpy", fastmath=False, inline="always")
def _disturbance(t, v_bias, v_amp, w_bias, w_amp, freq):
    """The input disturbance at time t: bias + amplitude sin(2 pi f t), on v and on omega."""
    if v_amp != 0.0 or w_amp != 0.0:
        phase = law.TWO_PI * freq * t
        return v_bias + v_amp * np.sin(phase), w_bias + w_amp * np.sin(phase)
    # the same terms without a sine per stage: 0 * sin(phase) adds nothing
    return v_bias, w_bias


@njit(cache=True, error_model="numpy", fastmath=False, inline="always")
def _disturbed(v, w, t, v_bias, v_amp, w_bias, w_amp, freq):
    """Applied input = input + bias + amplitude sin(2 pi f t)."""
    dv, dw = _disturbance(t, v_bias, v_amp, w_bias, w_amp, freq)
    return v + dv, w + dw


@njit(cache=True, error_model="numpy", fastmath=False, _nrt=False)
def _fill_phi_d_trig(PD, TRIG):
    """``TRIG[:, 2:4]`` = the cosine and sine of each desired bearing ``PD`` (once per run)."""
    for i in range(PD.shape[0]):
        TRIG[i, 2] = np.cos(PD[i])
        TRIG[i, 3] = np.sin(PD[i])


@njit(cache=True, error_model="numpy", fastmath=False, _nrt=False)
def _rhs(t, X, parent, kind, P, SD, PD, C, EXT, OBS, n_obs, segments, held, U_hold,
         dX, U, AUX, SIG, A, b, TRIG, signals, t_seg=-1.0):
    """Closed-loop right-hand side; fills dX, U (applied inputs), AUX and SIG.

    SIG holds (sigma, phi, e_sigma, e_phi, min distance to another robot,
    safety filter active); the distance column is left alone here: only the
    recorded steps need it, and :func:`_min_distances` fills it there. ``held`` = 1 (sampled-data
    mode): followers apply ``U_hold`` and their controller states do not evolve
    between samples.
    Applied input = saturate(command) + disturbance(t). ``TRIG`` (n, 4): columns 0 and 1
    receive the cosine and sine of every heading, taken once here for every use; columns
    2 and 3 hold those of ``PD`` (:func:`_fill_phi_d_trig`). ``signals`` = 0 (the inner
    RK4 stages, whose signals nobody reads) leaves SIG's bearing columns unwritten and skips
    the arctan2 of every follower whose controller needs no bearing (PID, backstepping).
    """
    n = X.shape[0]
    for i in range(n):
        TRIG[i, 0] = np.cos(X[i, 2])
        TRIG[i, 1] = np.sin(X[i, 2])
    for i in range(n):
        x = X[i, 0]
        y = X[i, 1]
        th = X[i, 2]
        for m in range(3, 3 + N_CTRL):
            dX[i, m] = 0.0
        for m in range(N_AUX):
            AUX[i, m] = 0.0
        k = kind[i]
        if k == KIND_MOTION:
            v, w = _motion_input(t, t if t_seg < 0.0 else t_seg, x, y, th, P[i], segments)
            for m in range(N_SIG):
                SIG[i, m] = 0.0
        else:
            j = parent[i]
            c = EXT[i, X_CMODEL]
            thl = X[j, 2]
            vl = U[j, 0]
            wl = U[j, 1]
            cthl = TRIG[j, 0]
            sthl = TRIG[j, 1]
            cth = TRIG[i, 0]
            sth = TRIG[i, 1]
            sigma, phi, e_s, e_p, cphi, sphi, s0, s1, s2, s3 = _measure_cs(
                X[j, 0], X[j, 1], thl, cthl, sthl, x, y, th, cth, sth, c, C[i], SD[i], PD[i],
                c != C[i], signals == 1 or k == KIND_ISM)
            if signals == 1:
                SIG[i, 0] = s0
                SIG[i, 1] = s1
                SIG[i, 2] = s2
                SIG[i, 3] = s3
                SIG[i, 5] = 0.0
            if k == KIND_ISM:
                v, w, r3, r4, a0, a1 = _ism_step(sigma, phi, e_s, e_p, thl, th, X[i, 3],
                                                 X[i, 4], P[i, P_ISM_LAMBDA], P[i, P_ISM_K],
                                                 P[i, P_ISM_EPSILON], P[i, P_ISM_RATIO],
                                                 P[i, P_ISM_PRINTED] > 0.5, c)
                dX[i, 3] = r3
                dX[i, 4] = r4
                AUX[i, 0] = a0
                AUX[i, 1] = a1
            elif k == KIND_PID:
                v, w, et, ev, d_t, d_v = law.pid_step_cs(
                    sigma, cphi, sphi, cthl, sthl, cth, sth, vl, wl, X[i, 3], X[i, 4], X[i, 5],
                    X[i, 6], SD[i], TRIG[i, 2], TRIG[i, 3], P[i, P_PID_KP], P[i, P_PID_KI],
                    P[i, P_PID_KD], P[i, P_PID_TAU], int(P[i, P_PID_VARIANT]), c)
                dX[i, 3] = et
                dX[i, 4] = ev
                dX[i, 5] = d_t
                dX[i, 6] = d_v
                AUX[i, 0] = et
                AUX[i, 1] = ev
                AUX[i, 2] = d_t
                AUX[i, 3] = d_v
            else:
                v, w, r3, a0, a1, a2, a3 = law.backstepping_step_cs(
                    sigma, cphi, sphi, cthl, sthl, th, cth, sth, vl, wl, X[i, 3], SD[i],
                    TRIG[i, 2], TRIG[i, 3], P[i, P_BS_K1], P[i, P_BS_K2], P[i, P_BS_K3],
                    P[i, P_BS_PRINTED], c)
                dX[i, 3] = r3
                AUX[i, 0] = a0
                AUX[i, 1] = a1
                AUX[i, 2] = a2
                AUX[i, 3] = a3
            if WITH_SAFETY == 1 and EXT[i, X_SAFE_ON] > 0.5 and held == 0:
                v, w, changed = _safety_filter(i, X, U, C, EXT, OBS, n_obs, kind, v, w, A, b)
                SIG[i, 5] = 1.0 if changed else 0.0
            if held == 1:
                v = U_hold[i, 0]
                w = U_hold[i, 1]
                for m in range(3, 3 + N_CTRL):
                    dX[i, m] = 0.0
            else:
                v, w = law.saturate_inputs(v, w, EXT[i, X_VMAX], EXT[i, X_WMAX],
                                           EXT[i, X_WHEEL_R], EXT[i, X_TRACK],
                                           EXT[i, X_WHEEL_MAX])
            v, w = _disturbed(v, w, t, EXT[i, X_DV_BIAS], EXT[i, X_DV_AMP], EXT[i, X_DW_BIAS],
                              EXT[i, X_DW_AMP], EXT[i, X_DIST_FREQ])
        U[i, 0] = v
        U[i, 1] = w
        dX[i, 0] = v * TRIG[i, 0]
        dX[i, 1] = v * TRIG[i, 1]
        dX[i, 2] = w


@njit(cache=True, error_model="numpy", fastmath=False, _nrt=False)
def _sort_by_key(order, key):
    """Insertion sort of the index array ``order`` by ``key[order]``, in place.

    The order kept from the previous recorded step is nearly right (robots rarely
    overtake each other between two samples), and insertion sort on a nearly
    sorted array costs O(n): this is why the sweep below keeps its orders.
    """
    for r in range(1, order.shape[0]):
        q = order[r]
        kq = key[int(q)]
        s = r - 1
        while s >= 0 and key[int(order[s])] > kq:
            order[s + 1] = order[s]
            s -= 1
        order[s + 1] = q


@njit(cache=True, error_model="numpy", fastmath=False, _nrt=False)
def _distance2(FX, FY, i, q):
    """Squared distance between the front points of robots ``i`` and ``q``."""
    dx = FX[i] - FX[q]
    dy = FY[i] - FY[q]
    return dx * dx + dy * dy


@njit(cache=True, error_model="numpy", fastmath=False, _nrt=False)
def _min_distances(X, TRIG, C, kind, SIG, FX, FY, order_x, order_y):
    """Closest approach of each follower's front point to any other robot's -> ``SIG[:, 4]``.

    Front points ``p = (x + c cos theta, y + c sin theta)``. A sort-and-sweep
    along the axis on which the front points spread wider: from follower ``i``
    the scan walks outwards in that order and stops once the gap along the axis
    alone exceeds the best distance found, so far-away robots are never visited.
    The result equals the all-pairs minimum (a pair is skipped only when its
    axis gap already exceeds a distance found). ``order_x``/``order_y`` keep
    their sorted orders between calls; fill them with ``0 .. n-1`` before the
    first one. A lone robot has no neighbour: its distance is ``inf``. ``TRIG`` holds the
    cosine and sine of each heading of ``X``, as :func:`_rhs` left them for ``X``.
    """
    n = X.shape[0]
    lo_x = np.inf
    hi_x = -np.inf
    lo_y = np.inf
    hi_y = -np.inf
    for q in range(n):
        FX[q] = X[q, 0] + C[q] * TRIG[q, 0]
        FY[q] = X[q, 1] + C[q] * TRIG[q, 1]
        lo_x = min(lo_x, FX[q])
        hi_x = max(hi_x, FX[q])
        lo_y = min(lo_y, FY[q])
        hi_y = max(hi_y, FY[q])
    _sort_by_key(order_x, FX)
    _sort_by_key(order_y, FY)
    along_x = hi_x - lo_x >= hi_y - lo_y
    for r in range(n):
        if along_x:
            i = int(order_x[r])
        else:
            i = int(order_y[r])
        if kind[i] == KIND_MOTION:
            continue
        d2min = np.inf
        s = r + 1
        while s < n:
            q = int(order_x[s]) if along_x else int(order_y[s])
            gap = FX[q] - FX[i] if along_x else FY[q] - FY[i]
            if gap * gap > d2min:
                break
            d2min = min(d2min, _distance2(FX, FY, i, q))
            s += 1
        s = r - 1
        while s >= 0:
            q = int(order_x[s]) if along_x else int(order_y[s])
            gap = FX[q] - FX[i] if along_x else FY[q] - FY[i]
            if gap * gap > d2min:
                break
            d2min = min(d2min, _distance2(FX, FY, i, q))
            s -= 1
        SIG[i, 4] = np.sqrt(d2min)


@njit(cache=True, error_model="numpy", fastmath=False, _nrt=False)
def _check(X, U, SIG, kind, sigma_min):
    """Return (status, robot) for the state and inputs at the start of a step.

    Robots are checked in topological order and the first one that fails is
    named: a leader that diverges drags its followers with it, and is the cause.
    """
    for i in range(X.shape[0]):
        for m in range(X.shape[1]):
            if not np.isfinite(X[i, m]):
                return NON_FINITE, i
        if not (np.isfinite(U[i, 0]) and np.isfinite(U[i, 1])):
            return NON_FINITE, i
        if abs(X[i, 0]) > STATE_BOUND or abs(X[i, 1]) > STATE_BOUND:
            return UNBOUNDED, i
        if abs(U[i, 0]) > SPEED_BOUND:
            return TOO_FAST, i
        if abs(U[i, 1]) > TURN_RATE_BOUND:
            return TOO_FAST_TURN, i
        if kind[i] != KIND_MOTION:
            if not (SIG[i, 0] >= sigma_min):
                return SINGULAR, i
    return OK, -1


@njit(cache=True, error_model="numpy", fastmath=False, nogil=True)
def _run_one(X0, parent, kind, P, SD, PD, C, EXT, OBS, n_obs, NOISE, delay, segments, dt,
             n_steps, ctrl_every, sampled, record_every, sigma_min,
             T_out, X_out, U_out, SIG_out, AUX_out, XC_out, status):
    n = X0.shape[0]
    ns = 3 + N_CTRL
    X = np.zeros((n, ns))
    for i in range(n):  # a loop rather than X[:, :3] = X0: tools/jsgen.py translates it
        for m in range(3):
            X[i, m] = X0[i, m]
    _init_controller(X, parent, kind, P, SD, PD, C, EXT)
    # Every array is allocated by np.zeros of a 1- or 2-tuple shape: numba compiles an
    # allocator per function and shape type (empty, empty_like and a 3-D zeros were five
    # more of them in a first run), and zeroing a few hundred numbers once costs nothing.
    Xm = np.zeros((n, ns))
    A = np.zeros((MAX_CONSTRAINTS, 3))
    b = np.zeros(MAX_CONSTRAINTS)
    U_cmd = np.zeros((n, 2))
    filter_flag = np.zeros(n)
    queue = np.zeros(((delay + 1) * n, 2))  # row slot * n + i: robot i's command of a slot
    sample = 0
    Xs = np.zeros((n, ns))
    k1 = np.zeros((n, ns))
    k2 = np.zeros((n, ns))
    k3 = np.zeros((n, ns))
    k4 = np.zeros((n, ns))
    U = np.zeros((n, 2))
    Us = np.zeros((n, 2))
    U_hold = np.zeros((n, 2))
    AUX = np.zeros((n, N_AUX))
    AUXs = np.zeros((n, N_AUX))
    SIG = np.zeros((n, N_SIG))
    SIGs = np.zeros((n, N_SIG))
    dXc = np.zeros((n, ns))
    TRIG = np.zeros((n, 4))
    _fill_phi_d_trig(PD, TRIG)
    FX = np.zeros(n)
    FY = np.zeros(n)
    order_x = np.zeros(n)
    order_y = np.zeros(n)
    for i in range(n):
        order_x[i] = i
        order_y[i] = i
    t_s = dt * ctrl_every
    # typed int64, not literals, so that numba compiles _rhs once, not once per type
    no_hold = np.int64(0)
    signals = np.int64(1)
    inner = np.int64(0)  # the inner RK4 stages: their signals are not read
    status[0] = OK
    status[1] = -1
    status[2] = -1
    rec = 0
    for step in range(n_steps + 1):
        t = step * dt
        held = no_hold
        if WITH_SAMPLING == 1 and sampled == 1:
            if step % ctrl_every == 0:
                for i in range(n):
                    for m in range(ns):
                        Xm[i, m] = X[i, m]
                    if sample < NOISE.shape[0]:
                        for m in range(3):
                            Xm[i, m] += NOISE[sample, i, m]
                _rhs(t, Xm, parent, kind, P, SD, PD, C, EXT, OBS, n_obs, segments, no_hold, U_hold,
                     dXc, U_cmd, AUX, SIG, A, b, TRIG, signals, t + 0.5 * dt)
                for i in range(n):
                    filter_flag[i] = SIG[i, 5]
                    if kind[i] != KIND_MOTION:
                        for m in range(3, ns):
                            X[i, m] += t_s * dXc[i, m]
                    if kind[i] == KIND_PID:
                        # exact discretisation of the derivative filter (Euler is unstable
                        # once the period exceeds 2 tau)
                        tau = P[i, P_PID_TAU]
                        gain = (1.0 - np.exp(-t_s / tau)) * tau
                        for m in range(5, 7):
                            X[i, m] += (gain - t_s) * dXc[i, m]
                slot = sample % (delay + 1)
                for i in range(n):
                    # the held command is the controller's, without the disturbance that
                    # _rhs added to it: every stage adds the disturbance of its own time to
                    # the held input (left in U_cmd, it was applied twice)
                    dv = 0.0
                    dw = 0.0
                    if kind[i] != KIND_MOTION:
                        dv, dw = _disturbance(t, EXT[i, X_DV_BIAS], EXT[i, X_DV_AMP],
                                              EXT[i, X_DW_BIAS], EXT[i, X_DW_AMP],
                                              EXT[i, X_DIST_FREQ])
                    queue[slot * n + i, 0] = U_cmd[i, 0] - dv
                    queue[slot * n + i, 1] = U_cmd[i, 1] - dw
                if sample >= delay:
                    old = (sample - delay) % (delay + 1)
                    for i in range(n):
                        v_h, w_h = law.saturate_inputs(
                            queue[old * n + i, 0], queue[old * n + i, 1], EXT[i, X_VMAX],
                            EXT[i, X_WMAX], EXT[i, X_WHEEL_R], EXT[i, X_TRACK],
                            EXT[i, X_WHEEL_MAX])
                        U_hold[i, 0] = v_h
                        U_hold[i, 1] = w_h
                sample += 1
            held = 1
        _rhs(t, X, parent, kind, P, SD, PD, C, EXT, OBS, n_obs, segments, held, U_hold, k1, U,
             AUX, SIG, A, b, TRIG, signals, t + 0.5 * dt)
        # the filter ran at the last sample; its flag holds with the input
        if WITH_SAMPLING == 1 and sampled == 1:
            for i in range(n):
                SIG[i, 5] = filter_flag[i]
        code, robot = _check(X, U, SIG, kind, sigma_min)
        if code != OK:
            status[0] = code
            status[1] = step
            status[2] = robot
            status[3] = rec
            return
        if step % record_every == 0:
            if WITH_MIN_DISTANCE == 1:
                _min_distances(X, TRIG, C, kind, SIG, FX, FY, order_x, order_y)
            T_out[rec] = t
            for i in range(n):
                X_out[rec, i, 0] = X[i, 0]
                X_out[rec, i, 1] = X[i, 1]
                X_out[rec, i, 2] = law.wrap_scalar(X[i, 2])
                U_out[rec, i, 0] = U[i, 0]
                U_out[rec, i, 1] = U[i, 1]
                for m in range(N_SIG):
                    SIG_out[rec, i, m] = SIG[i, m]
                for m in range(N_AUX):
                    AUX_out[rec, i, m] = AUX[i, m]
                for m in range(N_CTRL):
                    XC_out[rec, i, m] = X[i, 3 + m]
            rec += 1
        if step == n_steps:
            break
        h = dt
        for i in range(n):
            for m in range(ns):
                Xs[i, m] = X[i, m] + 0.5 * h * k1[i, m]
        _rhs(t + 0.5 * h, Xs, parent, kind, P, SD, PD, C, EXT, OBS, n_obs, segments, held,
             U_hold, k2, Us, AUXs, SIGs, A, b, TRIG, inner, t + 0.5 * h)
        for i in range(n):
            for m in range(ns):
                Xs[i, m] = X[i, m] + 0.5 * h * k2[i, m]
        _rhs(t + 0.5 * h, Xs, parent, kind, P, SD, PD, C, EXT, OBS, n_obs, segments, held,
             U_hold, k3, Us, AUXs, SIGs, A, b, TRIG, inner, t + 0.5 * h)
        for i in range(n):
            for m in range(ns):
                Xs[i, m] = X[i, m] + h * k3[i, m]
        _rhs(t + h, Xs, parent, kind, P, SD, PD, C, EXT, OBS, n_obs, segments, held, U_hold,
             k4, Us, AUXs, SIGs, A, b, TRIG, inner, t + 0.5 * h)
        for i in range(n):
            for m in range(ns):
                X[i, m] += h / 6.0 * (k1[i, m] + 2.0 * k2[i, m] + 2.0 * k3[i, m] + k4[i, m])
    status[3] = rec


@njit(cache=True, parallel=True, error_model="numpy", fastmath=False, nogil=True)
def run_batch(X0, parent, kind, P, SD, PD, C, EXT, OBS, n_obs, NOISE, delay, segments, dt,
              n_steps, ctrl_every, sampled, record_every, sigma_min, T_out, X_out, U_out,
              SIG_out, AUX_out, XC_out, status):
    """Integrate ``B`` formations (leading axis of every per-run array) in parallel."""
    for b in prange(X0.shape[0]):
        _run_one(X0[b], parent, kind, P[b], SD[b], PD[b], C[b], EXT[b], OBS, n_obs, NOISE[b],
                 delay, segments, dt, n_steps,
                 ctrl_every, sampled, record_every, sigma_min, T_out[b], X_out[b], U_out[b],
                 SIG_out[b], AUX_out[b], XC_out[b], status[b])


def run_serial(X0, parent, kind, P, SD, PD, C, EXT, OBS, n_obs, NOISE, delay, segments, dt,
               n_steps, ctrl_every, sampled, record_every, sigma_min, T_out, X_out, U_out,
               SIG_out, AUX_out, XC_out, status):
    """Same as :func:`run_batch` without threads (lower latency for one run).

    The loop over the members is Python's: compiled, it would be one more level whose
    compile optimises and emits the machine code of everything below it again.
    """
    for b in range(X0.shape[0]):
        _run_one(X0[b], parent, kind, P[b], SD[b], PD[b], C[b], EXT[b], OBS, n_obs, NOISE[b],
                 delay, segments, dt, n_steps,
                 ctrl_every, sampled, record_every, sigma_min, T_out[b], X_out[b], U_out[b],
                 SIG_out[b], AUX_out[b], XC_out[b], status[b])


def _copies(functions, glob: dict, names) -> dict:
    """The njit functions ``names`` of ``functions`` compiled again from their own code,
    with the globals ``glob`` (which receives them under their own names) and the
    same options, for compiled callers only.

    Each copy's name has ``_plain`` appended (``_rhs_plain``): its machine-code symbol is
    then never the original's. With the same name, two cached kernels compiled in
    different processes can carry the same symbol for the two versions, and a process
    that loads both links the one it loaded first into the other (a run with a safety
    filter that ran without it). A copy is neither cached on its own (the entry point's
    cache holds it) nor given the two wrappers a call from Python needs: a tenth of a
    small function's compile time.
    """
    out = {}
    for name in names:
        original = functions[name]
        py = original.py_func
        copy = types.FunctionType(py.__code__, glob, py.__name__ + "_plain", py.__defaults__,
                                  py.__closure__)
        copy.__qualname__ = copy.__name__
        options = {k: v for k, v in original.targetoptions.items() if k != "nopython"}
        out[name] = njit(no_cpython_wrapper=True, no_cfunc_wrapper=True, **options)(copy)
    glob.update(out)
    return out


def _plain_kernel():
    """:func:`_run_one` and everything it calls compiled again with :data:`WITH_SAFETY`
    and :data:`WITH_SAMPLING` 0; returns the entry point, cached on disk, GIL released.

    The entry point is ``_run_one``'s copy itself: a compiled loop over the members
    around it would be one more level whose compile optimises and emits the machine code
    of everything below it again (a third of a first run).
    """
    laws = {name: obj for name, obj in vars(law).items() if hasattr(obj, "py_func")}
    law_glob = dict(vars(law))
    plain_law = types.ModuleType(law.__name__ + "_plain")  # numba types a module's attributes
    vars(plain_law).update(_copies(laws, law_glob, laws), TWO_PI=law.TWO_PI)
    glob = dict(globals())
    glob.update(WITH_SAFETY=0, WITH_SAMPLING=0, law=plain_law)
    _copies(globals(), glob, ("_motion_input", "_init_controller", "_ism_step", "_measure_cs",
                              "_disturbance", "_disturbed", "_fill_phi_d_trig", "_rhs",
                              "_sort_by_key", "_distance2", "_min_distances", "_check"))
    py = _run_one.py_func
    entry = types.FunctionType(py.__code__, glob, py.__name__ + "_plain", py.__defaults__,
                               py.__closure__)
    entry.__qualname__ = entry.__name__
    return glob["_rhs"], njit(cache=True, error_model="numpy", fastmath=False, nogil=True)(entry)


_rhs_plain, _run_one_plain = _plain_kernel()


def run_serial_plain(X0, parent, kind, P, SD, PD, C, EXT, OBS, n_obs, NOISE, delay, segments,
                     dt, n_steps, ctrl_every, sampled, record_every, sigma_min, T_out, X_out,
                     U_out, SIG_out, AUX_out, XC_out, status):
    """:func:`run_serial` without the safety filter and sampled-data control: for runs
    with neither (``sampled`` = 0, no ``EXT[:, X_SAFE_ON]``), the same numbers."""
    for b in range(X0.shape[0]):
        _run_one_plain(X0[b], parent, kind, P[b], SD[b], PD[b], C[b], EXT[b], OBS, n_obs,
                       NOISE[b], delay, segments, dt, n_steps, ctrl_every, sampled,
                       record_every, sigma_min, T_out[b], X_out[b], U_out[b], SIG_out[b],
                       AUX_out[b], XC_out[b], status[b])


@njit(cache=True, error_model="numpy", fastmath=False)
def closed_loop_rhs(t, state, parent, kind, P, SD, PD, C, EXT, OBS, n_obs, segments):
    """Flat closed-loop derivative, for cross-checking with ``scipy.integrate.solve_ivp``."""
    n = parent.shape[0]
    X = state.reshape((n, 3 + N_CTRL)).copy()
    dX = np.zeros_like(X)
    U = np.zeros((n, 2))
    AUX = np.zeros((n, N_AUX))
    SIG = np.zeros((n, N_SIG))
    A = np.empty((MAX_CONSTRAINTS, 3))
    b = np.empty(MAX_CONSTRAINTS)
    TRIG = np.zeros((n, 4))
    _fill_phi_d_trig(PD, TRIG)
    _rhs(t, X, parent, kind, P, SD, PD, C, EXT, OBS, n_obs, segments, 0, U, dX, U, AUX, SIG, A, b,
         TRIG, np.int64(1))
    return dX.reshape(-1)


@njit(cache=True, error_model="numpy", fastmath=False)
def initial_state(X0, parent, kind, P, SD, PD, C, EXT):
    """Flat initial closed-loop state (poses and controller states)."""
    n = X0.shape[0]
    X = np.zeros((n, 3 + N_CTRL))
    X[:, :3] = X0
    _init_controller(X, parent, kind, P, SD, PD, C, EXT)
    return X.reshape(-1)


def default_ext(C):
    """Extension columns with every realism feature off (model c = robot c)."""
    n = C.shape[0]
    ext = np.zeros((n, N_EXT))
    ext[:, X_CMODEL] = C
    ext[:, X_VMAX] = np.inf
    ext[:, X_WMAX] = np.inf
    ext[:, X_WHEEL_MAX] = np.inf
    return ext
