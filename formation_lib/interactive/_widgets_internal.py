"""Geometry figures and the two small widgets of chapters 1 and 2.

Private: the figures of chapters 1 and 2, not library API; they may change with the book.

Drawing functions (they draw into matplotlib axes they are given):

* :func:`draw_unicycle_drive` -- a unicycle driven through constant-``(v, omega)``
  segments, each an exact arc (:func:`formation_lib.kinematics.integrate_constant`),
  with the front point's trace and the centre of each arc;
* :func:`draw_formation_geometry` -- a leader, a follower, its front point and
  the desired point, with the separation ``sigma`` and the bearing ``phi``.

Widgets (the figure is drawn on an Agg canvas never shown by pyplot, rendered to
PNG and put into an ``ipywidgets.Image``: one picture redrawn in place, no
figure pile-up; see :mod:`formation_lib.interactive.panel`):

* :class:`UnicycleDriveWidget` -- ``v``, ``omega``, duration and ``c`` sliders;
  "drive" appends the previewed arc, "undo" and "reset" edit the path;
* :class:`FormationGeometryWidget` -- ``sigma_d``, ``phi_d``, ``c`` and the
  leader's heading; optionally a follower away from its desired pose.

The logic behind each widget is a plain function (:func:`drive_frame`,
:func:`geometry_frame`) that returns PNG bytes and a message and never raises
for a slider value: invalid or singular values (``c = 0``, ``sigma_d = 0``)
produce a message instead of an exception.
"""

from __future__ import annotations

import html
import io
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Arc

from .. import geometry, kinematics
from ..errors import ParameterError
from ..plotting import draw_robot

__all__ = ["draw_unicycle_drive", "draw_formation_geometry", "arc_centre", "drive_frame",
           "geometry_frame", "drive_controls", "geometry_controls", "UnicycleDriveWidget",
           "FormationGeometryWidget", "GEOMETRY_OFFSET"]

#: How far "follower off its formation pose" moves the follower: (dx m, dy m, dtheta rad).
GEOMETRY_OFFSET = (-0.3, 0.25, 0.6)

SEGMENT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple",
                  "tab:brown", "tab:pink", "tab:olive", "tab:cyan")


def _check_segments(segments) -> np.ndarray:
    seg = np.asarray(segments, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(seg)):
        raise ParameterError("segments must be finite (v m/s, omega rad/s, duration s)")
    if np.any(seg[:, 2] < 0):
        raise ParameterError(f"segment durations must be >= 0 s, got {seg[:, 2].tolist()}")
    return seg


def arc_centre(pose, v: float, omega: float):
    """Centre and radius of the circle a unicycle drives at constant ``(v, omega)``.

    Returns ``None`` for ``omega = 0`` (a straight segment), else
    ``((x_c, y_c), r)`` with ``x_c = x - (v/omega) sin theta``,
    ``y_c = y + (v/omega) cos theta`` and ``r = |v / omega|`` (m).
    """
    x, y, th = (float(q) for q in pose)
    if omega == 0.0:
        return None
    rho = v / omega
    return (x - rho * np.sin(th), y + rho * np.cos(th)), abs(rho)


def draw_unicycle_drive(ax, segments, pose0=(0.0, 0.0, 0.0), c: float = 0.1,
                        samples: int = 80, preview=None, show_centres: bool = True,
                        size: float | None = None, colors: Sequence[str] | None = None,
                        labels: Sequence[str] | None = None) -> np.ndarray:
    """Drive a unicycle through constant-input segments and draw the exact path.

    Parameters
    ----------
    ax : matplotlib Axes
    segments : sequence of (v, omega, duration)
        Inputs in m/s and rad/s held for ``duration`` seconds each.
    pose0 : (x, y, theta)
        Initial pose (m, m, rad).
    c : float
        Front-point offset (m), > 0; its trace is drawn dashed.
    samples : int
        Points per segment.
    preview : (v, omega, duration) or None
        An extra segment drawn faintly from the last pose (the widget's slider arc).
    show_centres : bool
        Mark the centre of each arc (the instantaneous centre of rotation).
    size : float or None
        Robot glyph size (m); default from the extent of the path.
    colors, labels : sequence of str or None
        Colour and legend label of each segment (default: a colour cycle and
        ``"k: v=..., omega=..."``).

    Returns
    -------
    ndarray, shape (len(segments) + 1, 3)
        The poses at the segment boundaries.
    """
    if not c > 0:
        raise ParameterError(f"c must be > 0 m to draw the front point, got {c!r}")
    seg = _check_segments(segments)
    extra = None if preview is None else _check_segments([preview])[0]
    pose = np.asarray(pose0, dtype=float)
    ends = [pose]
    paths = []
    allseg = list(seg) + ([extra] if extra is not None else [])
    for v, w, T in allseg:
        t = np.linspace(0.0, T, samples)
        poses = kinematics.integrate_constant(pose, (v, w), t)
        paths.append(poses)
        pose = poses[-1]
        ends.append(pose)
    xy = np.concatenate([p[:, :2] for p in paths] + [np.atleast_2d(pose0)[:, :2]])
    span = float(np.max(np.ptp(xy, axis=0))) if len(xy) > 1 else 1.0
    if size is None:
        size = float(np.clip(span / 25.0, 0.05, 0.4))
    for k, (poses, (v, w, _T)) in enumerate(zip(paths, allseg, strict=True)):
        is_preview = extra is not None and k == len(paths) - 1
        palette = SEGMENT_COLORS if colors is None else colors
        col = "gray" if is_preview else palette[k % len(palette)]
        alpha = 0.6 if is_preview else 1.0
        ls = ":" if is_preview else "-"
        if is_preview:
            label = "preview"
        elif labels is not None:
            label = labels[k]
        else:
            label = f"{k + 1}: v={v:g}, ω={w:g}"
        ax.plot(poses[:, 0], poses[:, 1], color=col, lw=2, ls=ls, alpha=alpha, label=label)
        fp = kinematics.front_point(poses, c)
        ax.plot(fp[:, 0], fp[:, 1], color=col, lw=1, ls="--", alpha=0.6 * alpha)
        centre = arc_centre(poses[0], v, w)
        if show_centres and centre is not None and centre[1] < 4 * max(span, 1.0):
            ax.plot(*centre[0], marker="+", color=col, ms=8, alpha=alpha)
    for k, p in enumerate(ends):
        if extra is not None and k == len(ends) - 1:
            draw_robot(ax, p, c=c, size=size, color="gray", alpha=0.5)
        else:
            draw_robot(ax, p, c=c, size=size, color="black", alpha=0.9 if k else 0.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    return np.asarray(ends[: len(seg) + 1])


def _bearing_arc(ax, centre, radius, start, angle, color, label):
    """Draw an arc of ``angle`` rad from direction ``start`` around ``centre``."""
    a0, a1 = np.degrees(start), np.degrees(start + angle)
    lo, hi = (a0, a1) if angle >= 0 else (a1, a0)
    ax.add_patch(Arc(centre, 2 * radius, 2 * radius, theta1=lo, theta2=hi, color=color, lw=1.2))
    mid = start + angle / 2
    ax.annotate(label, (centre[0] + 1.25 * radius * np.cos(mid),
                        centre[1] + 1.25 * radius * np.sin(mid)),
                color=color, ha="center", va="center")


def draw_formation_geometry(ax, leader_pose, sigma_d: float, phi_d: float, c: float,
                            follower_pose=None, size: float | None = None,
                            annotate: bool = True) -> dict:
    """Draw a leader, a follower, its front point and the desired point.

    The desired point is ``P_d = P_l + sigma_d (cos(phi_d + theta_l),
    sin(phi_d + theta_l))`` (the thesis' (2.1) with the definitions of (2.12)):
    ``sigma_d`` is measured from the leader's **axle centre** to the follower's
    **front point**, ``phi_d`` from the leader's heading.

    Parameters
    ----------
    ax : matplotlib Axes
    leader_pose : (x, y, theta)
        m, m, rad.
    sigma_d : float
        Desired separation (m), > 0.
    phi_d : float
        Desired bearing (rad).
    c : float
        Front-point offset (m), > 0.
    follower_pose : (x, y, theta) or None
        The follower's pose. ``None`` puts it in formation, heading like the
        leader (its front point on ``P_d``); otherwise its actual separation
        and bearing and its error vector to ``P_d`` are drawn too.
    size : float or None
        Glyph size (m); default ``sigma_d / 8`` clipped to [0.05, 0.3].
    annotate : bool
        Label the points, ``sigma``, ``phi`` and ``c``.

    Returns
    -------
    dict
        ``P_l``, ``P_d``, ``follower_pose``, ``P_f`` (front point), ``sigma``,
        ``phi`` (of the drawn follower), ``gamma``.

    Raises
    ------
    ParameterError, SingularConfiguration
        ``sigma_d <= 0`` or ``c <= 0`` (no bearing / no front point), or a
        follower whose front point sits on the leader's axle centre.
    """
    lp = np.asarray(leader_pose, dtype=float)
    if not sigma_d > 0:
        raise ParameterError(f"sigma_d must be > 0 m: at sigma_d = 0 the desired point is the "
                             f"leader's axle centre and the bearing is undefined, got {sigma_d!r}")
    if not c > 0:
        raise ParameterError(f"c must be > 0 m: at c = 0 the front point is the axle centre and "
                             f"det F = c / sigma = 0, got {c!r}")
    P_l = lp[:2]
    P_d = geometry.desired_point(lp, sigma_d, phi_d)
    in_formation = follower_pose is None
    if in_formation:
        fp = geometry.pose_from_separation_bearing(lp, sigma_d, phi_d, lp[2], c)
    else:
        fp = np.asarray(follower_pose, dtype=float)
    P_f = kinematics.front_point(fp, c)
    sigma, phi = geometry.separation_bearing(lp, fp, c)
    gamma = geometry.relative_orientation(phi, lp[2], fp[2])
    if size is None:
        size = float(np.clip(sigma_d / 8.0, 0.05, 0.3))
    th = lp[2]
    # leader, its heading axis, the follower, its axle centre and offset c
    draw_robot(ax, lp, c=c, size=size, color="black", alpha=0.8, front_point=False)
    ax.plot(*P_l, "ko", ms=5)
    reach = 1.2 * max(sigma_d, float(sigma))
    ax.plot([P_l[0], P_l[0] + reach * np.cos(th)], [P_l[1], P_l[1] + reach * np.sin(th)],
            color="black", lw=0.8, ls=":")
    draw_robot(ax, fp, c=c, size=size, color="tab:blue", alpha=0.8, front_point=False)
    ax.plot(*fp[:2], "o", color="tab:blue", ms=4)
    ax.plot([fp[0], P_f[0]], [fp[1], P_f[1]], color="tab:blue", lw=2)
    ax.plot(*P_f, "o", color="tab:blue", mfc="white", ms=7, mew=2)
    # desired point, sigma_d and phi_d
    ax.plot(*P_d, "*", color="tab:red", ms=14)
    ax.plot([P_l[0], P_d[0]], [P_l[1], P_d[1]], color="tab:red", lw=1.2)
    _bearing_arc(ax, P_l, 0.3 * sigma_d, th, float(geometry.wrap_angle(phi_d)), "tab:red",
                 r"$\varphi_d$" if annotate else "")
    if not in_formation:
        ax.plot([P_l[0], P_f[0]], [P_l[1], P_f[1]], color="tab:blue", lw=1, ls="--")
        _bearing_arc(ax, P_l, 0.2 * sigma_d, th, float(phi), "tab:blue",
                     r"$\varphi$" if annotate else "")
        ax.annotate("", xy=P_d, xytext=P_f,
                    arrowprops={"arrowstyle": "->", "color": "tab:purple", "lw": 1.5})
    if annotate:
        ax.annotate(r"$P_l$ (axle)", P_l, textcoords="offset points", xytext=(-8, -14),
                    ha="right")
        ax.annotate(r"$P_d$", P_d, textcoords="offset points", xytext=(8, 6), color="tab:red")
        ax.annotate(r"$P_f$ (front point)", P_f, textcoords="offset points", xytext=(8, -12),
                    color="tab:blue")
        mid = 0.5 * (P_l + P_d)
        ax.annotate(r"$\sigma_d$", mid, textcoords="offset points", xytext=(5, 5),
                    color="tab:red")
        mc = 0.5 * (fp[:2] + P_f)
        ax.annotate(r"$c$", mc, textcoords="offset points", xytext=(-4, 8), color="tab:blue")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    return {"P_l": P_l, "P_d": P_d, "follower_pose": fp, "P_f": P_f, "sigma": float(sigma),
            "phi": float(phi), "gamma": float(gamma)}


# --------------------------------------------------------------------------- widget logic

@dataclass(frozen=True)
class Frame:
    """One redraw: PNG bytes and a message (empty if all is well)."""

    png: bytes
    message: str


def _canvas(figsize, dpi):
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot(1, 1, 1)


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.canvas.print_png(buf)
    return buf.getvalue()


def _message_figure(fig, ax, message: str) -> None:
    ax.text(0.5, 0.5, message, transform=ax.transAxes, ha="center", va="center",
            color="tab:red", wrap=True)
    ax.set_xticks([])
    ax.set_yticks([])


def drive_frame(segments: Sequence, preview=None, c: float = 0.1, figsize=(6.0, 5.0),
                dpi: float = 80.0) -> Frame:
    """Draw :func:`draw_unicycle_drive` on a fresh Agg figure; never raises for bad values."""
    fig, ax = _canvas(figsize, dpi)
    message = ""
    try:
        ends = draw_unicycle_drive(ax, segments, c=c, preview=preview)
        end = ends[-1]
        if preview is not None:
            v, w, T = preview
            end = kinematics.exact_step(end, (v, w), T)
        ax.set_title(f"end pose: x = {end[0]:.2f} m, y = {end[1]:.2f} m, "
                     f"θ = {np.degrees(geometry.wrap_angle(end[2])):.0f}°", fontsize="small")
        ax.legend(fontsize="x-small", loc="upper left")
    except ValueError as exc:
        message = str(exc)
        _message_figure(fig, ax, message)
    return Frame(_png(fig), message)


def geometry_frame(sigma_d: float, phi_d: float, c: float, leader_heading: float,
                   follower_offset=None, figsize=(6.0, 5.0), dpi: float = 80.0) -> Frame:
    """Draw :func:`draw_formation_geometry` for a leader at the origin; never raises.

    ``follower_offset`` = ``(dx, dy, dtheta)`` moves the follower away from its
    formation pose (m, m, rad) to show its actual ``sigma``, ``phi`` and error.
    """
    fig, ax = _canvas(figsize, dpi)
    message = ""
    lp = np.array([0.0, 0.0, leader_heading])
    try:
        fpose = None
        if follower_offset is not None:
            if not (sigma_d > 0 and c > 0):
                raise ParameterError("sigma_d and c must be > 0 m")
            base = geometry.pose_from_separation_bearing(lp, sigma_d, phi_d, leader_heading, c)
            fpose = base + np.asarray(follower_offset, dtype=float)
        info = draw_formation_geometry(ax, lp, sigma_d, phi_d, c, follower_pose=fpose)
        title = (f"σ = {info['sigma']:.2f} m, φ = {np.degrees(info['phi']):.0f}°, "
                 f"γ = {np.degrees(info['gamma']):.0f}°, det F = c/σ = "
                 f"{c / info['sigma']:.3f}")
        ax.set_title(title, fontsize="small")
    except ValueError as exc:
        message = str(exc)
        _message_figure(fig, ax, message)
    return Frame(_png(fig), message)


def drive_controls(v: float = 1.0, omega: float = 0.8, T: float = 2.0, c: float = 0.2):
    """The sliders of :class:`UnicycleDriveWidget` (and of the book's live drive widget).

    Returns a tuple of :class:`formation_lib.interactive.params.Control` (keys ``v`` m/s, ``omega``
    rad/s, ``T`` s, ``c`` m).
    """
    from .params import Control, slider_bounds

    def s(key, label, value, lo, hi, step, unit):
        lo, hi = slider_bounds(key, lo, hi, step, float(value))
        return Control(key, label, "float", float(value), lo, hi, step, unit=unit, group="drive")

    return (s("v", "v (m/s)", v, -2.0, 2.0, 0.1, "m/s"),
            s("omega", "ω (rad/s)", omega, -3.0, 3.0, 0.1, "rad/s"),
            s("T", "duration (s)", T, 0.0, 6.0, 0.1, "s"),
            s("c", "c (m)", c, 0.0, 0.6, 0.05, "m"))


def geometry_controls(sigma_d: float = 1.5, phi_d_deg: float = 120.0, c: float = 0.2,
                      heading_deg: float = 30.0, perturb: bool = False):
    """The controls of :class:`FormationGeometryWidget` (and of the book's live one).

    Returns a tuple of :class:`formation_lib.interactive.params.Control` (``sigma_d``
    m, ``phi_d_deg`` deg, ``c`` m, ``heading_deg`` deg, and the checkbox ``perturb``:
    kind ``"bool"``, which moves the follower by :data:`GEOMETRY_OFFSET`).
    """
    from .params import Control, slider_bounds

    def s(key, label, value, lo, hi, step, unit):
        lo, hi = slider_bounds(key, lo, hi, step, float(value))
        return Control(key, label, "float", float(value), lo, hi, step, unit=unit,
                       group="geometry")

    return (s("sigma_d", "σ_d (m)", sigma_d, 0.0, 3.0, 0.05, "m"),
            s("phi_d_deg", "φ_d (deg)", phi_d_deg, -180.0, 180.0, 5.0, "deg"),
            s("c", "c (m)", c, 0.0, 0.6, 0.05, "m"),
            s("heading_deg", "leader θ_l (deg)", heading_deg, -180.0, 180.0, 5.0, "deg"),
            Control("perturb", "follower off its formation pose", "bool", bool(perturb),
                    group="geometry"))


def _control_widgets(controls, width: str) -> dict:
    import ipywidgets as W

    opts = {"continuous_update": False, "style": {"description_width": width}}
    out = {}
    for c in controls:
        if c.kind == "bool":
            out[c.key] = W.Checkbox(value=c.value, description=c.label)
        else:
            out[c.key] = W.FloatSlider(value=c.value, min=c.min, max=c.max, step=c.step,
                                       description=c.label, **opts)
    return out


class _PngWidget:
    """Common plumbing: an ``ipywidgets.Image``, a status line, redraw on change."""

    def _build(self, controls, buttons=()):
        import ipywidgets as W

        self.image = W.Image(format="png", layout=W.Layout(width="100%", max_width="520px"))
        self.status = W.HTML("")
        for w in controls:
            w.observe(lambda _change: self.update(), names="value")
        rows = [W.VBox(list(controls) + list(buttons), layout=W.Layout(width="320px")),
                self.image]
        self.widget = W.VBox([W.HBox(rows, layout=W.Layout(flex_flow="row wrap")),
                              self.status])
        self.update()

    def _show(self, frame: Frame) -> Frame:
        self.image.value = frame.png
        self.status.value = (f'<span style="color:#b00">{html.escape(frame.message)}</span>'
                             if frame.message else "")
        self.last_frame = frame
        return frame

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)

    def _ipython_display_(self):
        from IPython.display import display

        display(self.widget)


class UnicycleDriveWidget(_PngWidget):
    """Drive a unicycle with ``v`` and ``omega`` sliders and see the exact arcs.

    The sliders set the *next* segment, drawn as a gray preview from the
    current end pose; "drive" appends it to the path, "undo" removes the last
    segment, "reset" empties the path.

    Attributes
    ----------
    segments : list of (v, omega, duration)
        The committed path.
    sliders : dict
        ``v`` (m/s), ``omega`` (rad/s), ``T`` (s), ``c`` (m).
    """

    def __init__(self, v: float = 1.0, omega: float = 0.8, T: float = 2.0, c: float = 0.2):
        import ipywidgets as W

        self.segments: list[tuple[float, float, float]] = []
        self.sliders = _control_widgets(drive_controls(v, omega, T, c), "90px")
        drive = W.Button(description="drive", icon="play")
        undo = W.Button(description="undo", icon="undo")
        reset = W.Button(description="reset", icon="trash")
        drive.on_click(lambda _b: self.drive())
        undo.on_click(lambda _b: self.undo())
        reset.on_click(lambda _b: self.reset())
        self._build(list(self.sliders.values()), [W.HBox([drive, undo, reset])])

    def preview(self) -> tuple[float, float, float]:
        """The slider segment ``(v, omega, T)``."""
        s = self.sliders
        return (s["v"].value, s["omega"].value, s["T"].value)

    def drive(self) -> None:
        """Append the previewed segment to the path."""
        self.segments.append(self.preview())
        self.update()

    def undo(self) -> None:
        """Remove the last segment."""
        if self.segments:
            self.segments.pop()
        self.update()

    def reset(self) -> None:
        """Empty the path."""
        self.segments.clear()
        self.update()

    def update(self) -> Frame:
        """Redraw in place."""
        return self._show(drive_frame(self.segments, self.preview(), self.sliders["c"].value))


class FormationGeometryWidget(_PngWidget):
    """Sliders ``sigma_d``, ``phi_d``, ``c``, leader heading: draw the formation geometry.

    A checkbox moves the follower away from its formation pose (by
    ``(-0.3 m, 0.25 m, 0.6 rad)``) to show its actual separation, bearing and
    the error vector from its front point to the desired point.
    """

    def __init__(self, sigma_d: float = 1.5, phi_d_deg: float = 120.0, c: float = 0.2,
                 heading_deg: float = 30.0):

        self.sliders = _control_widgets(geometry_controls(sigma_d, phi_d_deg, c, heading_deg),
                                        "110px")
        self._build(list(self.sliders.values()))

    def update(self) -> Frame:
        """Redraw in place."""
        s = {k: w.value for k, w in self.sliders.items()}
        offset = GEOMETRY_OFFSET if s["perturb"] else None
        return self._show(geometry_frame(s["sigma_d"], np.radians(s["phi_d_deg"]), s["c"],
                                         np.radians(s["heading_deg"]), offset))
