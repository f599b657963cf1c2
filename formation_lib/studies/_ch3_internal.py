"""The idea figures that open chapter 3's controller pages, and their numbers.

Private: the figures of chapter 3's pages, not library API; they may change with the book.

Each controller page starts from its idea as a picture computed by the package:

* :func:`draw_smc_phase_portrait` -- the scalar sliding-mode loop of
  :func:`~formation_lib.studies._sliding_internal.simulate_scalar_smc` in the phase
  plane ``(x, x_dot)``: the sliding line ``s = x_dot + lambda x = 0`` and trajectories
  that reach it, then slide along it to the origin;
* :func:`draw_ism_layer` -- the formation's integral sliding variables ``S_sigma``,
  ``S_phi`` of a run, on a log scale, entering the boundary layer ``|S| <= epsilon``
  (:func:`layer_entry_time`);
* :func:`draw_pid_loop` -- the block diagram of the corrected PID law, with the gains
  of the controller it is given, and :func:`draw_pid_roots` -- the closed-loop roots
  of its error loop (:func:`pid_error_roots`) as ``K_d`` varies;
* :func:`draw_bs_levels` -- the backstepping Lyapunov function
  ``V = (x_fe^2 + y_fe^2)/2 + c k3 theta_fe^2 / (2 k2)`` (the library's
  :func:`formation_lib.symbolic.backstepping.bs_lyapunov`) along a run
  (:func:`bs_level_path`): its level sets in the error plane ``(x_fe, y_fe)``, which
  the run crosses inwards, and ``V(t)``.

The live twins of the pages' sliders (:func:`pid_roots_controls`,
:func:`bs_gains_controls`, :func:`pid_error_response`, :func:`bs_gains_run`) give the
numbers the book's browser widgets are compared with.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

from ..errors import ParameterError, check_nonnegative, check_positive

__all__ = ["draw_smc_phase_portrait", "layer_entry_time", "draw_ism_layer", "pid_error_roots",
           "pid_error_response", "draw_pid_loop", "draw_pid_roots", "BSLevelPath",
           "bs_level_path", "draw_bs_levels", "pid_roots_controls", "bs_gains_controls",
           "bs_gains_spec", "bs_gains_run", "ism_layer_controls", "ism_layer_spec",
           "ism_layer_run", "twin_panel", "pid_roots_quantities", "draw_pid_twin",
           "draw_ism_twin", "draw_bs_twin", "PHASE_STARTS"]

#: Starting points ``(x m, x_dot m/s)`` of the phase-portrait trajectories.
PHASE_STARTS = ((1.0, 0.0), (-1.0, 1.2), (0.2, -1.5), (-0.8, -0.6))


# ------------------------------------------------------------------ sliding mode (ch3-1)

def draw_smc_phase_portrait(ax, runs, lam: float = 1.0) -> list[float | None]:
    """Draw scalar sliding-mode runs in the phase plane with the sliding line.

    Parameters
    ----------
    ax : matplotlib Axes
    runs : sequence of ScalarSMCRun
        Runs of :func:`~formation_lib.studies._sliding_internal.simulate_scalar_smc`.
    lam : float
        The surface slope ``lambda`` (1/s), > 0: the line is ``x_dot = -lambda x``.

    Returns
    -------
    list of float or None
        Each run's reaching time (s), ``None`` where it never reaches the surface.
    """
    check_positive("lam", lam, "1/s")
    xs = np.concatenate([r.x for r in runs])
    span = max(1.0, float(np.max(np.abs(xs))) * 1.15)
    line = np.array([-span, span])
    ax.plot(line, -lam * line, color="black", lw=2.2, ls="--",
            label=rf"sliding line $s = \dot x + {lam:g}\,x = 0$")
    markers = ("o", "s", "^", "D", "v")
    styles = ("-", "-.", ":", (0, (5, 1.5)), "-")
    reach = []
    for i, r in enumerate(runs):
        ax.plot(r.x, r.x_dot, lw=1.4, ls=styles[i % len(styles)],
                label=f"start ({r.x[0]:g}, {r.x_dot[0]:g})")
        ax.plot(r.x[0], r.x_dot[0], marker=markers[i % len(markers)], color="black", ms=6)
        reach.append(r.reaching_time)
        if r.reaching_time is not None:
            j = int(np.searchsorted(r.t, r.reaching_time))
            ax.plot(r.x[j], r.x_dot[j], marker="x", color="black", ms=9, mew=2)
    ax.plot([], [], marker="x", color="black", ls="none", ms=9, mew=2,
            label="reaches the line")
    ax.plot(0, 0, marker="*", color="black", ms=12, ls="none", label="origin (goal)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel(r"$\dot x$ (m/s)")
    ax.axhline(0, color="0.8", lw=0.6, zorder=0)
    ax.axvline(0, color="0.8", lw=0.6, zorder=0)
    ax.legend(fontsize=8, loc="upper right")
    return reach


# ------------------------------------------------------------------ integral sliding mode (ch3-2)

def layer_entry_time(t, S, epsilon: float) -> float | None:
    """The time from which every sliding variable stays in the layer ``|S| <= epsilon``.

    Parameters
    ----------
    t : array, shape (n,)
        Times (s).
    S : array, shape (n,) or (n, m)
        The sliding variables (one column each).
    epsilon : float
        Layer half-width, > 0 (the units of ``S``).

    Returns
    -------
    float or None
        The first sample time after the last sample outside the layer; 0 if it never
        leaves; ``None`` if it ends outside.
    """
    check_positive("epsilon", epsilon)
    t = np.asarray(t, dtype=float)
    S = np.asarray(S, dtype=float).reshape(len(t), -1)
    outside = np.flatnonzero(np.any(np.abs(S) > epsilon, axis=1))
    if outside.size == 0:
        return 0.0
    last = int(outside[-1])
    return None if last == len(t) - 1 else float(t[last + 1])


def draw_ism_layer(ax, result, follower: str, epsilon: float,
                   t_max: float | None = None) -> float | None:
    """Draw a run's ``|S_sigma|``, ``|S_phi|`` (log scale) and the layer ``|S| <= epsilon``.

    Parameters
    ----------
    ax : matplotlib Axes
    result : SimulationResult
        A run with an ISM follower.
    follower : str
        Its name.
    epsilon : float
        The boundary layer of its controller, > 0.
    t_max : float or None
        The end of the time axis (s), > 0 (default: the run's end).

    Returns
    -------
    float or None
        :func:`layer_entry_time` of the two variables (s), over the whole run.
    """
    ints = result[follower].internals
    S = np.column_stack([ints["S_sigma"], ints["S_phi"]])
    t_in = layer_entry_time(result.t, S, epsilon)
    floor = epsilon * 1e-3
    ax.axhspan(floor, epsilon, color="0.85", zorder=0,
               label=rf"boundary layer $|S| \leq \epsilon = {epsilon:g}$")
    ax.axhline(epsilon, color="black", lw=1.0)
    ax.semilogy(result.t, np.maximum(np.abs(S[:, 0]), floor), lw=1.4, ls="-",
                label=r"$|S_\sigma|$")
    ax.semilogy(result.t, np.maximum(np.abs(S[:, 1]), floor), lw=1.4, ls="--",
                label=r"$|S_\varphi|$")
    if t_in is not None:
        ax.axvline(t_in, color="black", lw=1.0, ls=":",
                   label=f"in the layer for good: t = {t_in:.2f} s")
    ax.set_ylim(floor, None)
    if t_max is not None:
        check_positive("t_max", t_max, "s")
        ax.set_xlim(0.0, t_max)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|S|")
    ax.legend(fontsize=8, loc="upper right")
    return t_in


# ------------------------------------------------------------------ PID (ch3-3)

def pid_error_roots(kp: float, ki: float, kd: float, tau: float | None = None) -> np.ndarray:
    """Closed-loop roots (1/s) of the corrected PID law's error loop, in each axis.

    The corrected law gives ``E_dot = -(kp E + ki int E + kd D)`` with ``D`` the
    derivative of ``E``, ideal (``tau = None``: ``(1 + kd) s^2 + kp s + ki = 0``) or
    through the filter ``1 / (tau s + 1)`` (``tau s^3 + (1 + kd + kp tau) s^2 +
    (kp + ki tau) s + ki = 0``).

    Parameters
    ----------
    kp : float
        Proportional gain (1/s), >= 0.
    ki : float
        Integral gain (1/s^2), >= 0.
    kd : float
        Derivative gain (dimensionless), >= 0.
    tau : float or None
        Derivative-filter time constant (s), > 0, or None (ideal derivative).

    Returns
    -------
    ndarray of complex
        The roots, sorted by real part then imaginary part.
    """
    check_nonnegative("kp", kp, "1/s")
    check_nonnegative("ki", ki, "1/s^2")
    check_nonnegative("kd", kd)
    if tau is None:
        coeffs = [1.0 + kd, kp, ki]
    else:
        check_positive("tau", tau, "s")
        coeffs = [tau, 1.0 + kd + kp * tau, kp + ki * tau, ki]
    r = np.roots(coeffs).astype(complex)
    return r[np.lexsort((r.imag, r.real))]


def pid_error_response(kp: float, ki: float, kd: float, duration: float = 5.0,
                       n: int = 501) -> tuple[np.ndarray, np.ndarray]:
    """``E(t) / E(0)`` of the ideal corrected PID error loop from ``E(0)``, ``int E = 0``.

    The state ``(int E, E)`` obeys ``d/dt (I, E) = (E, -(ki I + kp E) / (1 + kd))``;
    the response is its matrix exponential (scipy), sampled at ``n`` times on
    ``[0, duration]`` s. Gains as :func:`pid_error_roots`.
    """
    from scipy.linalg import expm

    pid_error_roots(kp, ki, kd)
    check_positive("duration", duration, "s")
    if n < 2:
        raise ParameterError(f"n must be >= 2 samples, got {n!r}")
    A = np.array([[0.0, 1.0], [-ki / (1.0 + kd), -kp / (1.0 + kd)]])
    t = np.linspace(0.0, duration, n)
    step = expm(A * (t[1] - t[0]))
    x = np.empty((n, 2))
    x[0] = (0.0, 1.0)
    for i in range(1, n):
        x[i] = step @ x[i - 1]
    return t, x[:, 1]


def _box(ax, xy, text, w=1.5, h=0.8, fc="white"):
    x, y = xy
    ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.05",
                                fc=fc, ec="black", lw=1.2))
    ax.text(x, y, text, ha="center", va="center", fontsize=9)


def _arrow(ax, a, b, text=None, dy=0.18, style="-|>"):
    ax.add_patch(FancyArrowPatch(a, b, arrowstyle=style, mutation_scale=12, lw=1.2,
                                 color="black", shrinkA=0, shrinkB=0))
    if text:
        ax.text((a[0] + b[0]) / 2, (a[1] + b[1]) / 2 + dy, text, ha="center", va="bottom",
                fontsize=9)


def draw_pid_loop(ax, controller) -> None:
    """Draw the block diagram of the corrected PID loop with ``controller``'s gains.

    Parameters
    ----------
    ax : matplotlib Axes
    controller : formation_lib.PID
        Its ``kp``, ``ki``, ``kd`` and ``tau`` label the PID block.
    """
    for name in ("kp", "ki", "kd", "tau"):
        if not hasattr(controller, name):
            raise ParameterError(f"controller must be a PID controller (no {name!r})")
    ax.set_xlim(-0.3, 13.3)
    ax.set_ylim(-1.9, 2.0)
    ax.set_axis_off()
    ax.add_patch(_circle((1.5, 0.6)))
    ax.text(1.5, 0.6, "Σ", ha="center", va="center", fontsize=10)
    ax.text(0.95, 0.72, "−", fontsize=12)
    ax.text(1.62, 0.05, "+", fontsize=10)
    _arrow(ax, (-0.2, 0.6), (1.2, 0.6), r"$P_d$ (desired point)", dy=0.22)
    _box(ax, (3.7, 0.6), f"PID\n$K_p$={controller.kp:g}, $K_i$={controller.ki:g}\n"
         f"$K_d$={controller.kd:g}, τ={controller.tau:g} s", w=2.4, h=1.2, fc="#e8f0fb")
    _arrow(ax, (1.8, 0.6), (2.5, 0.6), r"$E$")
    _box(ax, (6.6, 0.6), "feed-forward\n" r"$\dot P_d + \omega_l J E$ added", w=2.3, h=1.0,
         fc="#fbf0e0")
    _arrow(ax, (4.9, 0.6), (5.45, 0.6))
    _box(ax, (9.3, 0.6), "inverse of the\nfront-point map", w=2.1, h=1.0)
    _arrow(ax, (7.75, 0.6), (8.25, 0.6), r"$\dot P_f$")
    _box(ax, (12.1, 0.6), "unicycle,\nfront point", w=1.8, h=1.0, fc="#e6f4ea")
    _arrow(ax, (10.35, 0.6), (11.2, 0.6), r"$(v_f,\omega_f)$", dy=0.55)
    ax.plot([13.0, 13.2, 13.2, 1.5], [0.6, 0.6, -1.3, -1.3], color="black", lw=1.2)
    _arrow(ax, (1.5, -1.3), (1.5, 0.3))
    ax.text(7.0, -1.2, r"measured front point $P_f$:  $E = P_f - P_d$ (in the leader's frame)",
            ha="center", va="bottom", fontsize=8)
    ax.text(7.5, 1.7, r"error loop: $\dot E = -(K_p E + K_i \int E + K_d \dot E)$ in each axis",
            ha="center", fontsize=9)


def _circle(xy, r=0.3):
    """A summing junction's circle (a matplotlib patch)."""
    from matplotlib.patches import Circle

    return Circle(xy, r, fc="white", ec="black", lw=1.2)


def draw_pid_roots(ax, kp: float, ki: float, kd: float, tau: float | None = None,
                   kd_range=(0.0, 2.0), n: int = 41) -> np.ndarray:
    """Draw the error loop's roots at ``(kp, ki, kd)`` and their path as ``K_d`` varies.

    Parameters
    ----------
    ax : matplotlib Axes
    kp, ki, kd, tau : float
        As :func:`pid_error_roots`.
    kd_range : (float, float)
        The ``K_d`` interval of the path, both >= 0.
    n : int
        Points on the path.

    Returns
    -------
    ndarray of complex
        The roots at ``kd``.
    """
    lo, hi = (float(v) for v in kd_range)
    check_nonnegative("kd_range[0]", lo)
    if not hi > lo:
        raise ParameterError(f"kd_range must be increasing, got {kd_range!r}")
    path = np.array([pid_error_roots(kp, ki, k, tau)[-2:] for k in np.linspace(lo, hi, n)])
    for j, ls in enumerate(("-", "--")):
        ax.plot(path[:, j].real, path[:, j].imag, color="0.45", lw=1.2, ls=ls)
    ax.plot([], [], color="0.45", lw=1.2, label=rf"roots for $K_d$ from {lo:g} to {hi:g}")
    roots = pid_error_roots(kp, ki, kd, tau)
    shown = roots[np.abs(roots) < 50]
    ax.plot(shown.real, shown.imag, "x", ms=10, mew=2.5, color="black",
            label=rf"$K_d$ = {kd:g}: " + ", ".join(f"{z.real:.2f}{z.imag:+.2f}j"
                                                    for z in shown))
    ax.axvline(0, color="black", lw=0.8)
    ax.axvspan(0, max(1.0, float(np.max(path.real)) + 1), color="0.9", zorder=0,
               label="unstable half-plane (Re s > 0)")
    ax.axhline(0, color="0.8", lw=0.6, zorder=0)
    ax.set_xlabel("Re s (1/s)")
    ax.set_ylabel("Im s (1/s)")
    lim = 1.25 * float(np.max(np.abs(path.imag))) or 1.0
    ax.set_ylim(-lim, 2.2 * lim)
    ax.legend(fontsize=8, loc="upper left")
    return roots


# ------------------------------------------------------------------ backstepping (ch3-4)

@dataclass(frozen=True)
class BSLevelPath:
    """A backstepping run seen through its Lyapunov function.

    Attributes
    ----------
    t : ndarray
        Times (s).
    x, y : ndarray
        ``x_fe``, ``y_fe`` (m).
    rho : ndarray
        ``|(x_fe, y_fe)|`` (m).
    theta : ndarray
        ``theta_fe`` (rad).
    V : ndarray
        ``(x_fe^2 + y_fe^2)/2 + c k3 theta_fe^2 / (2 k2)`` recomputed from the errors (m^2).
    weight : float
        ``c k3 / k2`` (m^2/rad^2), the weight of ``theta_fe^2 / 2`` in ``V``.
    max_rise : float
        The largest increase of ``V`` between two samples (m^2; <= 0 when it never rises).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    rho: np.ndarray
    theta: np.ndarray
    V: np.ndarray
    weight: float
    max_rise: float


def bs_level_path(result, follower: str, c: float, k2: float, k3: float) -> BSLevelPath:
    """The run's ``(rho, theta_fe)`` and ``V`` from its recorded errors.

    Parameters
    ----------
    result : SimulationResult
        A run with a backstepping follower (internals ``x_fe``, ``y_fe``, ``theta_fe``).
    follower : str
        Its name.
    c : float
        The front-point offset (m), > 0.
    k2, k3 : float
        Its gains (1/s, m/(s rad)), > 0.
    """
    check_positive("c", c, "m")
    check_positive("k2", k2, "1/s")
    check_positive("k3", k3, "m/(s rad)")
    ints = result[follower].internals
    x, y, th = (np.asarray(ints[k], dtype=float) for k in ("x_fe", "y_fe", "theta_fe"))
    weight = c * k3 / k2
    V = 0.5 * (x * x + y * y) + 0.5 * weight * th * th
    rise = float(np.max(np.diff(V))) if len(V) > 1 else 0.0
    return BSLevelPath(np.asarray(result.t, dtype=float), x, y, np.hypot(x, y), th, V, weight,
                       rise)


def draw_bs_levels(ax, path: BSLevelPath, levels: int = 6, ax_time=None) -> np.ndarray:
    """Draw the run in the error plane ``(x_fe, y_fe)`` over level sets of ``V``.

    ``V`` depends on ``x_fe`` and ``y_fe`` only through ``rho = |(x_fe, y_fe)|``: the
    level set ``V = V(t_k)`` cut at the heading error ``theta_fe(t_k)`` is the circle of
    radius ``rho(t_k)``. The run crosses each circle inwards when ``V`` decreases.

    Parameters
    ----------
    ax : matplotlib Axes
        The error plane.
    path : BSLevelPath
        From :func:`bs_level_path`.
    levels : int
        Number of level sets, >= 1: the first instants at which ``V`` has fallen to
        ``V(0)``, ``V(0)/10``, ``V(0)/100``, ...
    ax_time : matplotlib Axes or None
        Where to draw ``V(t)`` (log scale) and its two parts, if given.

    Returns
    -------
    ndarray
        The instants (s) whose level sets are drawn.
    """
    if levels < 1:
        raise ParameterError(f"levels must be >= 1, got {levels!r}")
    if not np.all(np.isfinite(path.V)):
        raise ParameterError("path.V must be finite (the run diverged?)")
    below = [np.flatnonzero(path.V <= path.V[0] * 10.0 ** -k) for k in range(levels)]
    idx = np.array([int(b[0]) for b in below if b.size])
    x, y = path.x, path.y
    a = np.linspace(0.0, 2.0 * np.pi, 241)
    for k, i in enumerate(idx):
        ax.plot(path.rho[i] * np.cos(a), path.rho[i] * np.sin(a), color="0.4", lw=0.9,
                ls="--", label="level sets V = V(t) through the run" if k == 0 else None)
        if path.rho[i] >= 0.2 * path.rho[0]:  # the inner circles' labels would overlap
            ax.annotate(f"t={path.t[i]:.2f} s", (x[i], y[i]), textcoords="offset points",
                        xytext=(6, 4), fontsize=7)
    ax.plot(x, y, color="tab:blue", lw=1.8, label="the run's (x_fe, y_fe)")
    ax.plot(x[idx], y[idx], "o", color="black", ms=4)
    ax.plot(x[0], y[0], marker="s", color="black", ms=7, ls="none",
            label=f"start, V = {path.V[0]:.3g} m²")
    ax.plot(0, 0, marker="*", color="black", ms=12, ls="none", label="V = 0 (in formation)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(r"$x_{fe}$ (m)")
    ax.set_ylabel(r"$y_{fe}$ (m)")
    ax.legend(fontsize=8, loc="best")
    if ax_time is not None:
        floor = max(float(path.V[0]) * 1e-12, 1e-300)
        ax_time.semilogy(path.t, np.maximum(path.V, floor), color="black", lw=1.8, label="V")
        ax_time.semilogy(path.t, np.maximum(0.5 * path.rho ** 2, floor), lw=1.2, ls="--",
                         label=r"$(x_{fe}^2 + y_{fe}^2)/2$")
        ax_time.semilogy(path.t, np.maximum(0.5 * path.weight * path.theta ** 2, floor),
                         lw=1.2, ls=":", label=r"$c k_3 \theta_{fe}^2 / (2 k_2)$")
        ax_time.plot(path.t[idx], path.V[idx], "o", color="black", ms=4,
                     label="the level sets drawn")
        ax_time.set_ylim(floor, None)
        ax_time.set_xlabel("t (s)")
        ax_time.set_ylabel("V (m²)")
        ax_time.legend(fontsize=8, loc="upper right")
    return path.t[idx]


# ------------------------------------------------------------------ live twins' controls

def pid_roots_controls(kp: float = 2.0, ki: float = 4.0, kd: float = 0.2):
    """The sliders of chapter 3's PID-roots widget (Jupyter's and the book's).

    Keys ``kp`` (1/s), ``ki`` (1/s^2), ``kd`` (dimensionless); every end is a value
    :class:`formation_lib.PID` accepts.
    """
    from ..interactive.params import Control

    def s(key, label, value, lo, hi, step, unit):
        return Control(key, label, "float", float(value), lo, hi, step, unit=unit, group="PID")

    return (s("kp", "K_p (1/s)", kp, 0.0, 10.0, 0.1, "1/s"),
            s("ki", "K_i (1/s²)", ki, 0.0, 20.0, 0.1, "1/s²"),
            s("kd", "K_d", kd, 0.0, 3.0, 0.05, ""))


def bs_gains_controls(k1: float = 10.0, k2: float = 2.0, k3: float = 1.0):
    """The sliders of chapter 3's backstepping-gains widget: ``k1``, ``k2`` (1/s), ``k3``
    (m/(s rad)), each > 0 as :class:`formation_lib.Backstepping` requires."""
    from ..interactive.params import Control

    def s(key, label, value, lo, hi, step, unit):
        return Control(key, label, "float", float(value), lo, hi, step, unit=unit,
                       group="backstepping")

    return (s("k1", "k₁ (1/s)", k1, 0.5, 20.0, 0.5, "1/s"),
            s("k2", "k₂ (1/s)", k2, 0.2, 10.0, 0.1, "1/s"),
            s("k3", "k₃ (m/(s rad))", k3, 0.1, 5.0, 0.1, "m/(s rad)"))


def _follower_alone(scenario: str, follower: str, duration: float,
                    is_kind: Callable[[object], bool], kind: str, **gains: float) -> dict:
    """The ``follower`` of ``scenario`` alone behind the leader, continuous, for
    ``duration`` s, its controller's ``gains`` replaced; ``kind`` names the controller
    ``is_kind`` accepts (for the error)."""
    from ..scenario import load_scenario

    check_positive("duration", duration, "s")
    sc = load_scenario(scenario)
    ctrl = sc.follower(follower).controller
    if not is_kind(ctrl):
        raise ParameterError(f"follower {follower!r} of {scenario!r} is not {kind} follower")
    data = sc.to_dict()
    data["followers"] = [f for f in data["followers"] if f["name"] == follower]
    data["followers"][0]["leader"] = "leader"
    data["followers"][0]["controller"] = ctrl.replace(**gains).spec()
    data["duration"] = float(duration)
    data.pop("sampling", None)
    return data


def bs_gains_spec(k1: float = 10.0, k2: float = 2.0, k3: float = 1.0,
                  scenario: str = "analysis-fixed", follower: str = "BS",
                  duration: float = 4.0) -> dict:
    """The scenario (JSON dictionary of the TOML schema) :func:`bs_gains_run` runs.

    The ``follower`` of ``scenario`` alone behind the leader, with gains ``k1``, ``k2``,
    ``k3``, the run cut to ``duration`` s. The book's live twin changes only
    ``followers[0].controller.k1``, ``k2`` and ``k3``.
    """
    from ..controllers import Backstepping

    return _follower_alone(scenario, follower, duration,
                           lambda ctrl: isinstance(ctrl, Backstepping), "a backstepping",
                           k1=float(k1), k2=float(k2), k3=float(k3))


def bs_gains_run(k1: float = 10.0, k2: float = 2.0, k3: float = 1.0,
                 scenario: str = "analysis-fixed", follower: str = "BS",
                 duration: float = 4.0):
    """Run :func:`bs_gains_spec` and return ``(result, BSLevelPath)``."""
    from ..scenario import scenario_from_dict
    from ..simulator import simulate

    data = bs_gains_spec(k1, k2, k3, scenario, follower, duration)
    run = scenario_from_dict(data)
    r = simulate(run)
    spec = run.follower(follower)
    # V is the controller's: it uses the offset the controller believes (c_model)
    c = next(v for v in (spec.c_model, spec.c, run.c) if v is not None)
    return r, bs_level_path(r, follower, c, k2, k3)


def ism_layer_controls(k: float = 7.0, lam: float = 1.0, epsilon: float = 0.01):
    """The sliders of chapter 3's ISM-layer widget: ``k`` (switching gain, 1/s; > 0),
    ``lam`` (the surface's ``lambda``, 1/s; > 0) and ``epsilon`` (the layer, > 0).

    ``epsilon`` starts at 0.01 so that ``k dt / epsilon <= 1.5 < 2`` at every ``k`` with
    the scenarios' ``dt = 1 ms``: the layer never chatters (chapter 3's first page shows
    that regime), and the browser's run is Python's sample by sample.
    """
    from ..interactive.params import Control

    def s(key, label, value, lo, hi, step, unit):
        return Control(key, label, "float", float(value), lo, hi, step, unit=unit,
                       group="integral sliding mode")

    return (s("k", "k (1/s)", k, 0.5, 15.0, 0.5, "1/s"),
            s("lam", "λ (1/s)", lam, 0.1, 5.0, 0.1, "1/s"),
            s("epsilon", "ε", epsilon, 0.01, 0.1, 0.002, ""))


def ism_layer_spec(k: float = 7.0, lam: float = 1.0, epsilon: float = 0.01,
                   scenario: str = "analysis-fixed", follower: str = "ISM",
                   duration: float = 2.0) -> dict:
    """The scenario :func:`ism_layer_run` runs: the ISM ``follower`` of ``scenario`` alone,
    continuous, with ``k``, ``lam`` and ``epsilon``; the book's twin changes only
    ``followers[0].controller.k``, ``lambda`` and ``epsilon``."""
    return _follower_alone(scenario, follower, duration,
                           lambda ctrl: getattr(ctrl, "spec_kind", "") == "ism", "an ISM",
                           k=float(k), lam=float(lam), epsilon=float(epsilon))


def ism_layer_run(k: float = 7.0, lam: float = 1.0, epsilon: float = 0.01,
                  scenario: str = "analysis-fixed", follower: str = "ISM",
                  duration: float = 2.0):
    """Run :func:`ism_layer_spec`: ``(result, entry time (s) or None, max |S| over the
    last half (the units of S))``."""
    from ..scenario import scenario_from_dict
    from ..simulator import simulate

    r = simulate(scenario_from_dict(ism_layer_spec(k, lam, epsilon, scenario, follower,
                                                   duration)))
    ints = r[follower].internals
    S = np.column_stack([ints["S_sigma"], ints["S_phi"]])
    late = r.t >= 0.5 * r.t[-1]
    return r, layer_entry_time(r.t, S, epsilon), float(np.max(np.abs(S[late])))


def twin_panel(controls, draw):
    """A Jupyter twin of a book widget: one ipywidgets slider per control (the page's
    ranges), redrawing ``draw(values)`` into an output below them.

    Parameters
    ----------
    controls : sequence of Control
        From :func:`pid_roots_controls`, :func:`bs_gains_controls` or
        :func:`ism_layer_controls`.
    draw : callable
        ``draw(values: dict)``: draws with pyplot and prints a line.
    """
    import ipywidgets as widgets

    from ..interactive.capture import capture_outputs

    out = widgets.Output()
    sliders = {c.key: widgets.FloatSlider(value=c.value, min=c.min, max=c.max, step=c.step,
                                          description=c.label, continuous_update=False,
                                          style={"description_width": "initial"})
               for c in controls}

    def redraw(*_):
        # drawn in the kernel and set as the widget's state (see interactive.capture)
        values = {k: s.value for k, s in sliders.items()}
        out.outputs = tuple(capture_outputs(lambda: draw(values)))

    for s in sliders.values():
        s.observe(redraw, names="value")
    redraw()
    return widgets.VBox([widgets.HBox(list(sliders.values())), out])


# ------------------------------------------------------------------ the twins' figures

def pid_roots_quantities(kp: float, ki: float, kd: float) -> dict:
    """What the PID-roots widget shows: the slowest root's real and imaginary parts
    (1/s), the decay rate ``-max Re s`` (1/s) and the damping ratio of the slowest root
    (``-Re s / |s|``; 1 for real roots, None when the slowest root is 0)."""
    roots = pid_error_roots(kp, ki, kd)
    slow = roots[-1]
    mag = abs(slow)
    return {"root_re": float(slow.real), "root_im": float(abs(slow.imag)),
            "decay_rate": 0.0 - float(slow.real),
            "damping": None if mag == 0 else float(-slow.real / mag)}


def draw_pid_twin(values: dict) -> dict:
    """The Jupyter twin of the PID-roots widget: roots and ``E(t)/E(0)``; returns
    :func:`pid_roots_quantities`."""
    import matplotlib.pyplot as plt

    kp, ki, kd = (float(values[k]) for k in ("kp", "ki", "kd"))
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
    draw_pid_roots(axes[0], kp, ki, kd, kd_range=(0.0, max(2.0, 1.5 * kd)))
    t, e = pid_error_response(kp, ki, kd)
    axes[1].plot(t, e, lw=1.4)
    axes[1].axhline(0.0, color="0.7", lw=0.8)
    axes[1].set_xlabel("t (s)")
    axes[1].set_ylabel("E(t) / E(0)")
    plt.show()
    q = pid_roots_quantities(kp, ki, kd)
    print(f"slowest root {q['root_re']:.3f} ± {q['root_im']:.3f}j 1/s; decay rate "
          f"{q['decay_rate']:.3f} 1/s")
    return q


def draw_ism_twin(values: dict) -> tuple:
    """The Jupyter twin of the ISM-layer widget; returns ``(entry time, late max |S|)``."""
    import matplotlib.pyplot as plt

    r, t_in, band = ism_layer_run(values["k"], values["lam"], values["epsilon"])
    fig, ax = plt.subplots(figsize=(8, 3.4))
    draw_ism_layer(ax, r, "ISM", float(values["epsilon"]))
    plt.show()
    when = "never (ends outside)" if t_in is None else f"at {t_in:.3f} s"
    print(f"in the layer for good {when}; max |S| over the last second {band:.2e}")
    return t_in, band


def draw_bs_twin(values: dict) -> BSLevelPath:
    """The Jupyter twin of the backstepping-gains widget; returns the run's path."""
    import matplotlib.pyplot as plt

    _r, path = bs_gains_run(values["k1"], values["k2"], values["k3"])
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    draw_bs_levels(axes[0], path, ax_time=axes[1])
    plt.show()
    print(f"V from {path.V[0]:.3g} to {path.V[-1]:.3g} m²; largest rise "
          f"{max(path.max_rise, 0.0):.1e} m²")
    return path
