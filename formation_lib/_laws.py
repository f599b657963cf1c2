"""Scalar formulas shared by the public API and the compiled simulator.

Every function here is written with ``numpy`` ufuncs and arithmetic only (no
branches on values), so the *same source* runs in three ways:

* compiled by numba inside the simulation kernel (scalars);
* as plain Python on numpy arrays through ``func.py_func`` (the public,
  vectorised functions in :mod:`formation_lib.geometry` and friends);
* compared against the sympy derivations in :mod:`formation_lib.symbolic`
  by the consistency tests.

Conventions (see the notation table of the book):

* pose ``(x, y, theta)`` in m, m, rad; inputs ``(v, omega)`` in m/s, rad/s;
* the *front point* of a robot lies ``c`` metres ahead of its axle centre;
* separation ``sigma`` and bearing ``phi`` of a follower are measured from
  the leader's axle centre to the follower's front point, ``phi`` in the
  leader's frame, so that ``P_f = P_l + sigma * (cos(phi + theta_l),
  sin(phi + theta_l))``;
* ``gamma = phi + theta_l - theta_f`` (the printed (2.14) has the signs of
  the two headings swapped).
"""

from __future__ import annotations

import numpy as np
from numba import njit

TWO_PI = 2.0 * np.pi

# ``fastmath=False`` is written out on every function: numba gives a function that is
# first compiled as the callee of another the caller's flags it does not set itself
# (``Flags.inherit_if_not_set``). A law first compiled inside the batch kernel
# (``fastmath={'contract'}``: fused multiply-adds) would keep them for every later
# call in that process, and in the cache for every later process: the single runs'
# numbers would depend on which run came first.
#
# The kernel steps (``pid_step_cs``, ``backstepping_step_cs``, ``ism_step_cs``) are
# ``inline="always"``: inlined into their callers before compilation, as the kernel's own
# steps are, rather than called (twenty arguments and a tuple returned cost a quarter of a run).


@njit(cache=True, error_model="numpy", fastmath=False)
def wrap(angle):
    """Wrap an angle to [-pi, pi)."""
    w = (angle + np.pi) % TWO_PI - np.pi
    # For angles less than an ulp of 2 pi below -pi, (angle + pi) % 2 pi rounds up
    # to 2 pi and w would be +pi, outside the interval: fold that case to -pi.
    return w - TWO_PI * (w >= np.pi)


@njit(cache=True, error_model="numpy", fastmath=False)
def wrap_scalar(angle):
    """:func:`wrap` of a scalar, bit for bit, without the C library's ``fmod`` near 0.

    The floored remainder ``x % 2 pi`` of ``x = angle + pi`` is ``x`` on [0, 2 pi),
    ``x - 2 pi`` on [2 pi, 4 pi) (exact: Sterbenz's lemma) and ``x + 2 pi`` on
    [-2 pi, 0), rounded as Python's remainder rounds it; other angles (NaN and
    infinities included) take the remainder itself. The kernel wraps a few angles per
    robot and stage, nearly all within those ranges, where the call was the largest
    single cost of a run.
    """
    x = angle + np.pi
    if x >= 0.0 and x < TWO_PI:
        r = x
    elif x >= TWO_PI and x < 2.0 * TWO_PI:
        r = x - TWO_PI
    elif x < 0.0 and x >= -TWO_PI:
        r = x + TWO_PI
    else:
        r = x % TWO_PI
    w = r - np.pi
    return w - TWO_PI * (w >= np.pi)


@njit(cache=True, error_model="numpy", fastmath=False)
def front_point(x, y, theta, c):
    """Front point ``(x + c cos theta, y + c sin theta)``."""
    return x + c * np.cos(theta), y + c * np.sin(theta)


@njit(cache=True, error_model="numpy", fastmath=False)
def front_point_velocity(theta, v, omega, c):
    """Velocity of the front point, ``M(theta, c) @ (v, omega)``."""
    ct = np.cos(theta)
    st = np.sin(theta)
    return v * ct - c * omega * st, v * st + c * omega * ct


@njit(cache=True, error_model="numpy", fastmath=False)
def front_point_inverse(theta, px_dot, py_dot, c):
    """Inputs ``(v, omega)`` that give the front point velocity ``(px_dot, py_dot)``."""
    return front_point_inverse_cs(np.cos(theta), np.sin(theta), px_dot, py_dot, c)


@njit(cache=True, error_model="numpy", fastmath=False)
def front_point_inverse_cs(cos_theta, sin_theta, px_dot, py_dot, c):
    """:func:`front_point_inverse` from ``cos theta`` and ``sin theta``."""
    return (cos_theta * px_dot + sin_theta * py_dot,
            (-sin_theta * px_dot + cos_theta * py_dot) / c)


@njit(cache=True, error_model="numpy", fastmath=False)
def angle_sum_cs(cos_a, sin_a, cos_b, sin_b):
    """``(cos(a + b), sin(a + b))`` from the cosines and sines of ``a`` and ``b``.

    The simulation kernel takes one cosine and sine of each heading per stage and
    builds the other angles' from them (a few ulps from a direct ``cos``, no call).
    """
    return cos_a * cos_b - sin_a * sin_b, sin_a * cos_b + cos_a * sin_b


@njit(cache=True, error_model="numpy", fastmath=False)
def angle_difference_cs(cos_a, sin_a, cos_b, sin_b):
    """``(cos(a - b), sin(a - b))`` from the cosines and sines of ``a`` and ``b``."""
    return cos_a * cos_b + sin_a * sin_b, sin_a * cos_b - cos_a * sin_b


@njit(cache=True, error_model="numpy", fastmath=False)
def exact_step(x, y, theta, v, omega, dt):
    """Exact unicycle motion under constant ``(v, omega)`` for ``dt`` seconds.

    Uses ``sin(h)/h = sinc(h/pi)`` so the straight-line limit needs no branch.
    """
    half = 0.5 * omega * dt
    chord = v * dt * np.sinc(half / np.pi)
    heading = theta + half
    return x + chord * np.cos(heading), y + chord * np.sin(heading), theta + omega * dt


@njit(cache=True, error_model="numpy", fastmath=False)
def separation_bearing(xl, yl, thl, xf, yf, thf, c):
    """Separation ``sigma`` (m) and bearing ``phi`` (rad, wrapped) of a follower."""
    sx, sy = separation_vector(xl, yl, xf, yf, np.cos(thf), np.sin(thf), c)
    return np.hypot(sx, sy), bearing(sx, sy, thl)


@njit(cache=True, error_model="numpy", fastmath=False)
def separation_vector(xl, yl, xf, yf, cos_thf, sin_thf, c):
    """``(s_x, s_y)`` (m): from the follower's front point to the leader's axle centre.

    Its length is ``sigma`` and its direction ``phi + theta_l - pi``.
    """
    return xl - xf - c * cos_thf, yl - yf - c * sin_thf


@njit(cache=True, error_model="numpy", fastmath=False)
def bearing(sx, sy, thl):
    """Bearing ``phi`` (rad, wrapped) of the separation vector ``(sx, sy)``."""
    return wrap(bearing_unwrapped(sx, sy, thl))


@njit(cache=True, error_model="numpy", fastmath=False)
def bearing_unwrapped(sx, sy, thl):
    """:func:`bearing` before it is wrapped (rad, within [-2 pi, 3 pi])."""
    return np.arctan2(sy, sx) + np.pi - thl


@njit(cache=True, error_model="numpy", fastmath=False)
def bearing_cos_sin(sx, sy, sigma, cos_thl, sin_thl):
    """``(cos phi, sin phi)`` of the bearing without the angle itself.

    ``(sx, sy) = sigma (cos b, sin b)`` and ``phi = b + pi - theta_l``, so
    ``cos phi = -cos(b - theta_l)``, ``sin phi = -sin(b - theta_l)``: no ``arctan2``,
    ``cos`` or ``sin``. At ``sigma = 0`` it is ``b = 0``, as ``arctan2(0, 0)`` gives.
    """
    at_zero = sigma == 0.0
    cb = (sx + at_zero) / (sigma + at_zero)
    sb = sy / (sigma + at_zero)
    return -(cb * cos_thl + sb * sin_thl), cb * sin_thl - sb * cos_thl


@njit(cache=True, error_model="numpy", fastmath=False)
def relative_gamma(phi, thl, thf):
    """Relative orientation ``gamma = phi + theta_l - theta_f`` (wrapped)."""
    return wrap(phi + thl - thf)


@njit(cache=True, error_model="numpy", fastmath=False)
def desired_point(xl, yl, thl, sigma_d, phi_d):
    """Desired position of the follower's front point, eq. (2.1) with the definitions of (2.12)."""
    return (xl + sigma_d * np.cos(phi_d + thl), yl + sigma_d * np.sin(phi_d + thl))


@njit(cache=True, error_model="numpy", fastmath=False)
def desired_point_velocity(thl, vl, wl, sigma_d, phi_d):
    """Velocity of the desired point for constant ``sigma_d``, ``phi_d``."""
    return desired_point_velocity_cs(np.cos(thl), np.sin(thl), vl, wl, sigma_d,
                                     np.cos(phi_d + thl), np.sin(phi_d + thl))


@njit(cache=True, error_model="numpy", fastmath=False)
def desired_point_velocity_cs(cos_thl, sin_thl, vl, wl, sigma_d, cos_dl, sin_dl):
    """:func:`desired_point_velocity` from the cosines and sines of ``theta_l`` and of
    ``phi_d + theta_l`` (``cos_dl``, ``sin_dl``)."""
    return (vl * cos_thl - wl * sigma_d * sin_dl, vl * sin_thl + wl * sigma_d * cos_dl)


@njit(cache=True, error_model="numpy", fastmath=False)
def follower_frame_errors(sigma, phi, sigma_d, phi_d, thl, thf, thd):
    """Backstepping errors (3.36): desired minus actual front point, in the follower frame.

    ``thd`` is the backstepping reference heading; returns ``(x_fe, y_fe, theta_fe)``.
    """
    alpha = thl - thf
    x_fe, y_fe = follower_frame_errors_cs(sigma, np.cos(phi + alpha), np.sin(phi + alpha),
                                          sigma_d, np.cos(phi_d + alpha), np.sin(phi_d + alpha))
    return x_fe, y_fe, wrap(thd - thf)


@njit(cache=True, error_model="numpy", fastmath=False)
def follower_frame_errors_cs(sigma, cos_pa, sin_pa, sigma_d, cos_da, sin_da):
    """``(x_fe, y_fe)`` of :func:`follower_frame_errors` from the cosines and sines of
    ``phi + alpha`` (``cos_pa``, ``sin_pa``) and ``phi_d + alpha`` (``cos_da``,
    ``sin_da``), with ``alpha = theta_l - theta_f``."""
    return sigma_d * cos_da - sigma * cos_pa, sigma_d * sin_da - sigma * sin_pa


@njit(cache=True, error_model="numpy", fastmath=False)
def leader_frame_errors(sigma, phi, sigma_d, phi_d):
    """PID errors (3.35): actual minus desired front point, in the leader frame."""
    return leader_frame_errors_cs(sigma, np.cos(phi), np.sin(phi), sigma_d, np.cos(phi_d),
                                  np.sin(phi_d))


@njit(cache=True, error_model="numpy", fastmath=False)
def leader_frame_errors_cs(sigma, cos_phi, sin_phi, sigma_d, cos_phi_d, sin_phi_d):
    """:func:`leader_frame_errors` from the cosines and sines of ``phi`` and ``phi_d``."""
    return sigma * cos_phi - sigma_d * cos_phi_d, sigma * sin_phi - sigma_d * sin_phi_d


@njit(cache=True, error_model="numpy", fastmath=False)
def model_F(sigma, gamma, c):
    """Entries ``(F11, F12, F21, F22)`` of ``F(sigma, gamma)`` in (2.14)."""
    cg = np.cos(gamma)
    sg = np.sin(gamma)
    return cg, c * sg, -sg / sigma, c * cg / sigma


@njit(cache=True, error_model="numpy", fastmath=False)
def model_F_inverse(sigma, gamma, c):
    """Entries of ``F^{-1}``; ``det F = c / sigma``."""
    cg = np.cos(gamma)
    sg = np.sin(gamma)
    return cg, -sigma * sg, sg / c, sigma * cg / c


@njit(cache=True, error_model="numpy", fastmath=False)
def model_L(sigma, phi):
    """Entries of ``L(sigma, phi)``; the printed (2.13) has the sign of ``L11`` wrong."""
    return (-np.cos(phi), 0.0 * phi, np.sin(phi) / sigma, -1.0 + 0.0 * phi)


@njit(cache=True, error_model="numpy", fastmath=False)
def model_zdot(sigma, phi, gamma, vf, wf, vl, wl, c):
    """Separation-bearing model ``z_dot = F u_f + L u_l``."""
    f11, f12, f21, f22 = model_F(sigma, gamma, c)
    l11, l12, l21, l22 = model_L(sigma, phi)
    return (f11 * vf + f12 * wf + l11 * vl + l12 * wl,
            f21 * vf + f22 * wf + l21 * vl + l22 * wl)


@njit(cache=True, error_model="numpy", fastmath=False)
def signed_power(e, ratio):
    """``sign(e) |e|**ratio``: the real odd root ``e**(q/p)`` for odd ``q``, ``p``."""
    if ratio == 1.0:  # the ISM of the thesis: skip the power
        return e
    return np.sign(e) * np.abs(e) ** ratio


@njit(cache=True, error_model="numpy", fastmath=False)
def saturation(s, epsilon):
    """Boundary-layer saturation ``sat(s / epsilon)`` (3.19), for ``epsilon > 0``."""
    return np.minimum(np.maximum(s / epsilon, -1.0), 1.0)


@njit(cache=True, error_model="numpy", fastmath=False)
def ism_law(sigma, phi, gamma, e_sigma, e_phi, s_sigma, s_phi, lam, k_sigma, k_phi,
            switch_sigma, switch_phi, ratio, c):
    """Integral (terminal) sliding-mode control (3.20) with ``z_d`` constant.

    ``u_f = F^{-1} [lambda e^{q/p} + K sat(S)]`` where ``switch_*`` are the already
    saturated switching terms; with ``K = diag(k_sigma, k_phi)``.
    Returns ``(v_f, omega_f)``.
    """
    a = lam * signed_power(e_sigma, ratio) + k_sigma * switch_sigma
    b = lam * signed_power(e_phi, ratio) + k_phi * switch_phi
    g11, g12, g21, g22 = model_F_inverse(sigma, gamma, c)
    return g11 * a + g12 * b, g21 * a + g22 * b


@njit(cache=True, error_model="numpy", fastmath=False)
def backstepping_law(x_fe, y_fe, th_fe, alpha, vl, wl, sigma_d, phi_d, k1, k2, k3, c,
                     printed):
    """Backstepping control (3.40) and the reference-heading rate (3.38).

    ``printed`` = 1 uses ``sin(phi_d + alpha)`` in omega_f as printed; 0 uses the
    ``cos`` that makes (3.41) follow. Returns ``(v_f, omega_f, theta_d_dot)``.
    """
    return backstepping_law_cs(x_fe, y_fe, th_fe, np.cos(alpha), np.sin(alpha),
                               np.cos(phi_d + alpha), np.sin(phi_d + alpha), vl, wl, sigma_d,
                               k1, k2, k3, c, printed)


@njit(cache=True, error_model="numpy", fastmath=False)
def backstepping_law_cs(x_fe, y_fe, th_fe, cos_a, sin_a, cos_da, sin_da, vl, wl, sigma_d, k1,
                        k2, k3, c, printed):
    """:func:`backstepping_law` from the cosines and sines of ``alpha`` and of
    ``phi_d + alpha`` (``cos_da``, ``sin_da``)."""
    feed = vl * sin_a + sigma_d * wl * cos_da
    printed_feed = vl * sin_a + sigma_d * wl * sin_da
    used = printed * printed_feed + (1.0 - printed) * feed
    v = k1 * x_fe + vl * cos_a - sigma_d * wl * sin_da
    w = (used + k2 * y_fe + k3 * th_fe) / c
    thd_dot = (feed + 2.0 * k2 * y_fe) / c
    return v, w, thd_dot


@njit(cache=True, error_model="numpy", fastmath=False)
def backstepping_lyapunov(x_fe, y_fe, th_fe, k2, k3, c):
    """``V = (x^2 + y^2)/2 + c k3 theta^2 / (2 k2)``: (3.42) with its ``d`` read as ``c``."""
    return 0.5 * (x_fe * x_fe + y_fe * y_fe) + c * k3 * th_fe * th_fe / (2.0 * k2)


@njit(cache=True, error_model="numpy", fastmath=False)
def pid_task_space_law(e_tau, e_v, i_tau, i_v, d_tau, d_v, kp, ki, kd, thl, thf, vl, wl,
                       sigma_d, phi_d, c):
    """Corrected PID: PID on the leader-frame front-point error, mapped through ``M^{-1}``.

    The commanded front-point velocity is the desired point's velocity plus
    ``R(theta_l) (-(kp E + ki I + kd D) + omega_l J E)``; the last term cancels
    the rotation of the leader frame so that ``E_dot = -(kp E + ki I + kd D)``.
    Returns ``(v_f, omega_f)``.
    """
    return pid_task_space_law_cs(e_tau, e_v, i_tau, i_v, d_tau, d_v, kp, ki, kd, np.cos(thl),
                                 np.sin(thl), np.cos(thf), np.sin(thf), vl, wl, sigma_d,
                                 np.cos(phi_d + thl), np.sin(phi_d + thl), c)


@njit(cache=True, error_model="numpy", fastmath=False)
def pid_task_space_law_cs(e_tau, e_v, i_tau, i_v, d_tau, d_v, kp, ki, kd, cos_thl, sin_thl,
                          cos_thf, sin_thf, vl, wl, sigma_d, cos_dl, sin_dl, c):
    """:func:`pid_task_space_law` from the cosines and sines of ``theta_l``, ``theta_f``
    and ``phi_d + theta_l`` (``cos_dl``, ``sin_dl``)."""
    wx = -(kp * e_tau + ki * i_tau + kd * d_tau) - wl * e_v
    wy = -(kp * e_v + ki * i_v + kd * d_v) + wl * e_tau
    pdx, pdy = desired_point_velocity_cs(cos_thl, sin_thl, vl, wl, sigma_d, cos_dl, sin_dl)
    cx = pdx + cos_thl * wx - sin_thl * wy
    cy = pdy + sin_thl * wx + cos_thl * wy
    return front_point_inverse_cs(cos_thf, sin_thf, cx, cy, c)


@njit(cache=True, error_model="numpy", fastmath=False)
def pid_printed_law(e_tau, e_v, i_tau, i_v, d_tau, d_v, kp, ki, kd, vl, sign):
    """PID (3.33)-(3.34) with sums read as integrals and differences as derivatives.

    ``sign`` = +1 is the law as printed; -1 flips it to negative feedback (the
    "structural" variant). Returns ``(v_f, omega_f)``.
    """
    v = vl + sign * (kp * e_tau + ki * i_tau + kd * d_tau)
    w = sign * (kp * e_v + ki * i_v + kd * d_v)
    return v, w


@njit(cache=True, error_model="numpy", fastmath=False)
def pid_rescaled_law(e_tau, e_v, i_tau, i_v, d_tau, d_v, kp, ki, kd, vl, c):
    """The structural PID with the ``1/c`` of ``M^{-1}`` restored.

    ``v = v_l - PID(E_tau)`` and ``c omega = -PID(E_v)``: the front-point velocity
    command ``v_l - PID(E)`` mapped through ``M^{-1}`` at ``theta_f = theta_l``, with
    the leader's speed as the only feed-forward (as in the thesis). Returns
    ``(v_f, omega_f)``.
    """
    v = vl - (kp * e_tau + ki * i_tau + kd * d_tau)
    w = -(kp * e_v + ki * i_v + kd * d_v) / c
    return v, w


@njit(cache=True, error_model="numpy", fastmath=False, inline="always")
def pid_step_cs(sigma, cphi, sphi, cthl, sthl, cth, sth, vl, wl, i_t, i_v, f_t, f_v, sigma_d,
                cpd, spd, kp, ki, kd, tau, variant, c):
    """The simulation kernel's PID step of the given variant (0 task space, 1 printed,
    2 structural, 3 rescaled), from the cosines and sines of the bearing (``cphi``,
    ``sphi``), the leader's and the follower's headings and ``phi_d`` (``cpd``, ``spd``).

    Returns ``(v, omega)`` and the leader-frame errors and their filtered derivatives
    ``(e_tau, e_v, d_tau, d_v)`` (the rates of the PID's four states). The lockstep batch
    kernel compiles this same step again (:mod:`formation_lib._batch_kernel`).
    """
    et, ev = leader_frame_errors_cs(sigma, cphi, sphi, sigma_d, cpd, spd)
    d_t = (et - f_t) / tau
    d_v = (ev - f_v) / tau
    if variant == 0:
        cdl, sdl = angle_sum_cs(cpd, spd, cthl, sthl)
        v, w = pid_task_space_law_cs(et, ev, i_t, i_v, d_t, d_v, kp, ki, kd, cthl, sthl, cth,
                                     sth, vl, wl, sigma_d, cdl, sdl, c)
    elif variant == 1:
        v, w = pid_printed_law(et, ev, i_t, i_v, d_t, d_v, kp, ki, kd, vl, 1.0)
    elif variant == 2:
        v, w = pid_printed_law(et, ev, i_t, i_v, d_t, d_v, kp, ki, kd, vl, -1.0)
    else:
        v, w = pid_rescaled_law(et, ev, i_t, i_v, d_t, d_v, kp, ki, kd, vl, c)
    return v, w, et, ev, d_t, d_v


@njit(cache=True, error_model="numpy", fastmath=False, inline="always")
def backstepping_step_cs(sigma, cphi, sphi, cthl, sthl, thf, cthf, sthf, vl, wl, thd, sigma_d,
                         cpd, spd, k1, k2, k3, printed, c):
    """The simulation kernel's backstepping step, from the cosines and sines of the
    bearing, both headings and ``phi_d`` (``alpha = theta_l - theta_f`` and the sums by
    the angle identities).

    Returns ``(v, omega)``, the reference-heading rate and ``(x_fe, y_fe, theta_fe, V)``.
    The lockstep batch kernel compiles this same step again (:mod:`formation_lib._batch_kernel`).
    """
    ca, sa = angle_difference_cs(cthl, sthl, cthf, sthf)
    cda, sda = angle_sum_cs(cpd, spd, ca, sa)
    cpa, spa = angle_sum_cs(cphi, sphi, ca, sa)
    x_fe, y_fe = follower_frame_errors_cs(sigma, cpa, spa, sigma_d, cda, sda)
    th_fe = wrap_scalar(thd - thf)
    v, w, thd_dot = backstepping_law_cs(x_fe, y_fe, th_fe, ca, sa, cda, sda, vl, wl, sigma_d,
                                        k1, k2, k3, c, printed)
    return v, w, thd_dot, x_fe, y_fe, th_fe, backstepping_lyapunov(x_fe, y_fe, th_fe, k2, k3, c)


@njit(cache=True, error_model="numpy", fastmath=False)
def reference_state(path, p0, p1, t):
    """Reference ``(x, y, theta, v, omega)`` of a leader path at time ``t``.

    ``path`` 0: straight line along x at speed ``p0``;
    1: circle of radius ``p0`` at speed ``p1`` starting at the origin heading +x;
    2: figure-eight (lemniscate of Gerono) ``x = A sin(W t)``, ``y = A/2 sin(2 W t)``
    with ``A = p0`` and period ``p1``.
    """
    if path == 0:
        return p0 * t, 0.0, 0.0, p0, 0.0
    if path == 1:
        w = p1 / p0
        return p0 * np.sin(w * t), p0 * (1.0 - np.cos(w * t)), wrap(w * t), p1, w
    w = TWO_PI / p1
    xd = p0 * w * np.cos(w * t)
    yd = p0 * w * np.cos(2.0 * w * t)
    xdd = -p0 * w * w * np.sin(w * t)
    ydd = -2.0 * p0 * w * w * np.sin(2.0 * w * t)
    speed2 = xd * xd + yd * yd
    return (p0 * np.sin(w * t), 0.5 * p0 * np.sin(2.0 * w * t), np.arctan2(yd, xd),
            np.sqrt(speed2), (xd * ydd - yd * xdd) / speed2)


@njit(cache=True, error_model="numpy", fastmath=False)
def tracking_law(x, y, th, xr, yr, thr, vr, wr, kx, ky, kth):
    """Kanayama-type tracking law for the leader (a backstepping design).

    ``v = v_r cos e_th + kx e_x``, ``omega = omega_r + v_r (ky e_y + kth sin e_th)``
    with ``(e_x, e_y)`` the reference position in the robot frame.
    """
    dx = xr - x
    dy = yr - y
    ct = np.cos(th)
    st = np.sin(th)
    ex = ct * dx + st * dy
    ey = -st * dx + ct * dy
    eth = wrap(thr - th)
    return vr * np.cos(eth) + kx * ex, wr + vr * (ky * ey + kth * np.sin(eth))


@njit(cache=True, error_model="numpy", fastmath=False)
def saturate_inputs(v, w, v_max, w_max, wheel_radius, track, wheel_max):
    """Actuator limits: ``|v| <= v_max``, ``|omega| <= w_max``, then wheel-speed limits.

    Wheel speeds of a differential drive are ``(v +- track/2 omega) / wheel_radius``
    (rad/s); if one exceeds ``wheel_max`` both are scaled by the same factor, which
    keeps the path curvature ``omega / v``. A limit of ``inf`` (or a wheel radius of
    0) disables it.
    """
    v = min(max(v, -v_max), v_max)
    w = min(max(w, -w_max), w_max)
    if wheel_radius > 0.0:
        right = (v + 0.5 * track * w) / wheel_radius
        left = (v - 0.5 * track * w) / wheel_radius
        peak = max(abs(right), abs(left))
        if peak > wheel_max:
            scale = wheel_max / peak
            v *= scale
            w *= scale
    return v, w


@njit(cache=True, error_model="numpy", fastmath=False)
def min_norm_qp_2d(ux, uy, A, b, m):
    """Solve ``min |u - u_nom|^2`` s.t. ``A[k] . u >= b[k]`` for ``k < m``, ``u`` in R^2.

    Exact for two unknowns: the optimum is ``u_nom``, a projection onto one
    constraint, or the intersection of two. If the constraints are infeasible,
    returns the candidate with the smallest worst violation. Returns
    ``(u_x, u_y, status)`` with status 0 feasible, 1 infeasible (least violation).
    """
    tol = 1e-12
    bscale = 1.0
    for k in range(m):
        bscale = max(bscale, abs(b[k]))
    feas_tol = 1e-9 * bscale
    best_cost = np.inf
    best_x = ux
    best_y = uy
    least_viol = np.inf
    lv_x = ux
    lv_y = uy
    for pass_ in range(3):
        count = 1 if pass_ == 0 else (m if pass_ == 1 else m * m)
        for idx in range(count):
            if pass_ == 0:
                cx = ux
                cy = uy
            elif pass_ == 1:
                ax = A[idx, 0]
                ay = A[idx, 1]
                nn = ax * ax + ay * ay
                if nn < tol:
                    continue
                lam = (b[idx] - (ax * ux + ay * uy)) / nn
                cx = ux + lam * ax
                cy = uy + lam * ay
            else:
                i = idx // m
                j = idx % m
                if j <= i:
                    continue
                det = A[i, 0] * A[j, 1] - A[i, 1] * A[j, 0]
                if abs(det) < tol:
                    continue
                cx = (b[i] * A[j, 1] - A[i, 1] * b[j]) / det
                cy = (A[i, 0] * b[j] - b[i] * A[j, 0]) / det
            viol = 0.0
            for k in range(m):
                gap = b[k] - (A[k, 0] * cx + A[k, 1] * cy)
                if gap > viol:
                    viol = gap
            cost = (cx - ux) ** 2 + (cy - uy) ** 2
            if viol <= feas_tol and cost < best_cost:
                best_cost = cost
                best_x = cx
                best_y = cy
            if viol < least_viol:
                least_viol = viol
                lv_x = cx
                lv_y = cy
        if pass_ == 0 and best_cost == 0.0:
            return ux, uy, 0
    if best_cost < np.inf:
        return best_x, best_y, 0
    return lv_x, lv_y, 1


@njit(cache=True, error_model="numpy", fastmath=False, inline="always")
def ism_step_cs(sigma, cos_gamma, sin_gamma, e_sigma, e_phi, xi_sigma, xi_phi, lam, gain,
                epsilon, printed, c):
    """Integral sliding-mode step (3.20) with ``q = p`` from the cosine and sine of
    ``gamma``: ``(v_f, omega_f, S_sigma, S_phi)``.

    :func:`ism_law` with the exponent 1 (``e^{q/p} = e``, so the rates of the two
    integrals ``xi`` are the errors themselves), the gain matrix ``diag(k, k)``
    (``printed``: ``[[k, 0], [k, 0]]``), ``sat(S / epsilon)`` for ``epsilon > 0`` and
    ``sign(S)`` otherwise, and :func:`model_F_inverse`'s rows, the second divided by
    ``c`` once (``det F = c / sigma``). ``sigma``, ``e_sigma``, ``xi_sigma`` in m,
    ``e_phi`` in rad, ``xi_phi`` in rad s, ``lam`` in 1/s, ``gain`` in m/s and rad/s,
    ``c`` in m. The lockstep batch kernel's ISM (:mod:`formation_lib._batch_kernel`): no
    angle, so no ``cos``, ``sin`` or ``wrap`` of ``gamma`` per member and stage.
    """
    s_s = e_sigma + lam * xi_sigma
    s_p = e_phi + lam * xi_phi
    if epsilon > 0.0:
        sw_s = saturation(s_s, epsilon)
        sw_p = saturation(s_p, epsilon)
    else:
        sw_s = np.sign(s_s)
        sw_p = np.sign(s_p)
    if printed:
        sw_p = sw_s
    a = lam * e_sigma + gain * sw_s
    b = lam * e_phi + gain * sw_p
    v = cos_gamma * a - sigma * sin_gamma * b
    w = (sin_gamma * a + sigma * cos_gamma * b) / c
    return v, w, s_s, s_p
