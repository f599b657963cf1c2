"""The figure layouts used throughout the book.

* :func:`plot_paths` -- paths of all robots with robot glyphs at intervals;
* :func:`plot_velocities` -- (a) linear and (b) angular velocities;
* :func:`plot_errors` -- (a) bearing and (b) separation errors;
* :func:`draw_robot` -- one robot glyph (body, heading, front point);
* :class:`LiveFigure` -- all three layouts in one reusable figure whose artists
  are updated in place (the control panel and the gain-scrub animation redraw
  it at every slider move or frame, without creating figures);
* :func:`decimate_envelope` -- min/max decimation of a long signal for drawing;
* :func:`formation_velocity` -- the input a follower needs to stay in formation,
  the reference its velocities settle to.

Each function draws into axes it is given (or creates them) and returns the
figure, so notebooks can redraw in place when a slider moves.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon

from ._checks import LEADER_NAME as LEADER
from .errors import ParameterError, ScenarioError, check_finite, check_nonnegative, check_positive
from .metrics import _check_result

__all__ = ["ROBOT_COLORS", "ROBOT_STYLES", "OKABE_ITO", "robot_color", "robot_style",
           "style_module_js", "write_style_module", "draw_robot", "plot_paths",
           "plot_velocities", "plot_errors", "figure_paths", "figure_velocities",
           "figure_errors", "robot_glyph", "decimate_envelope", "formation_velocity"]

#: The Okabe-Ito palette (Okabe & Ito, "Color Universal Design", 2008): distinct under the
#: common colour-vision deficiencies. Yellow is left out: on white it has too little contrast.
OKABE_ITO = {"black": "#000000", "orange": "#E69F00", "sky blue": "#56B4E9",
             "bluish green": "#009E73", "blue": "#0072B2", "vermillion": "#D55E00",
             "reddish purple": "#CC79A7"}

#: One style per robot role: the leader and the three controllers differ by line style and
#: marker as well as by colour (colour is never the only cue). The same table draws the
#: matplotlib figures and the book's live plots (``book/_static/fl-style.mjs``, written by
#: :func:`style_module_js`). ``dashes`` is the on/off pattern in line widths (matplotlib's
#: dash tuple, uPlot's ``dash`` after scaling); ``[]`` is a solid line.
ROBOT_STYLES: dict[str, dict] = {
    "leader": {"color": OKABE_ITO["black"], "linestyle": "--", "dashes": [6, 4],
               "marker": "^"},
    "ISM": {"color": OKABE_ITO["blue"], "linestyle": "-", "dashes": [], "marker": "o"},
    "PID": {"color": OKABE_ITO["vermillion"], "linestyle": "-.", "dashes": [8, 3, 2, 3],
            "marker": "s"},
    "BS": {"color": OKABE_ITO["bluish green"], "linestyle": ":", "dashes": [2, 2],
           "marker": "D"},
}
#: Followers that are not named after a controller take these in turn (colour, line, marker);
#: every colour has a contrast of at least 3:1 on white (WCAG 1.4.11, graphics).
_CYCLE: tuple[dict, ...] = (
    {"color": OKABE_ITO["blue"], "linestyle": "-", "dashes": [], "marker": "o"},
    {"color": OKABE_ITO["vermillion"], "linestyle": "-.", "dashes": [8, 3, 2, 3],
     "marker": "s"},
    {"color": OKABE_ITO["bluish green"], "linestyle": ":", "dashes": [2, 2], "marker": "D"},
    {"color": OKABE_ITO["reddish purple"], "linestyle": (0, (5, 2, 1, 2, 1, 2)),
     "dashes": [5, 2, 1, 2, 1, 2], "marker": "v"},
    {"color": "#8F6B00", "linestyle": (0, (1, 1)), "dashes": [1, 1], "marker": "P"},
    {"color": "#2D7FB0", "linestyle": (0, (4, 1)), "dashes": [4, 1], "marker": "X"},
)
ROBOT_COLORS = {name: st["color"] for name, st in ROBOT_STYLES.items()}


def robot_style(name: str, index: int = 0) -> dict:
    """Colour, line style, dash pattern and marker of a robot (a copy, safe to change).

    Parameters
    ----------
    name : str
        ``"leader"``, a controller (``"ISM"``, ``"PID"``, ``"BS"``) or any follower name.
    index : int
        The robot's position among the followers drawn (0-based); picks a style from the
        cycle for names without a fixed one.
    """
    if not isinstance(name, str):  # a list was unhashable, None took a cycle style
        raise ParameterError(f"name must be a robot's name (a str), got {name!r}")
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
        raise ParameterError(f"index must be a whole number (the robot's position), got "
                             f"{index!r}")
    if name in ROBOT_STYLES:
        return dict(ROBOT_STYLES[name])
    return dict(_CYCLE[int(index) % len(_CYCLE)])


def robot_color(name: str, index: int = 0) -> str:
    """Colour of a robot: fixed for the leader and the three controllers, else cycled.

    Parameters
    ----------
    name : str
        The robot's name (``"leader"``, ``"ISM"``, ``"PID"``, ``"BS"`` have fixed colours).
    index : int
        Position of the robot, which picks a colour of the cycle for any other name.
    """
    return robot_style(name, index)["color"]


def _line_kw(name: str, index: int, markevery: int | None = None) -> dict:
    """matplotlib keywords for a robot's line (colour, line style, sparse markers)."""
    st = robot_style(name, index)
    kw = {"color": st["color"], "linestyle": st["linestyle"]}
    if markevery:
        kw.update(marker=st["marker"], markevery=markevery, markersize=4)
    return kw


def write_style_module(path=None) -> str:
    """Write :func:`style_module_js` to ``book/_static/fl-style.mjs`` (or ``path``).

    Returns the path written. Run after changing :data:`ROBOT_STYLES`; a unit test checks
    that the committed module is current.
    """
    from pathlib import Path

    target = Path(path) if path else (Path(__file__).resolve().parent.parent / "book" /
                                      "_static" / "fl-style.mjs")
    target.write_text(style_module_js(), encoding="utf-8")
    return str(target)


def style_module_js() -> str:
    """The ES module ``book/_static/fl-style.mjs``: :data:`ROBOT_STYLES` for the live plots."""
    import json

    fixed = {n: {"color": st["color"], "dash": st["dashes"], "marker": st["marker"]}
             for n, st in ROBOT_STYLES.items()}
    cycle = [{"color": st["color"], "dash": st["dashes"], "marker": st["marker"]}
             for st in _CYCLE]
    rows = ",\n".join(f"  {json.dumps(n)}: {json.dumps(st)}" for n, st in fixed.items())
    cyc = ",\n".join(f"  {json.dumps(st)}" for st in cycle)
    return ("// Generated by formation_lib.plotting.write_style_module(); do not edit.\n"
            "// The robots' colours, dash patterns and markers, as in the book's figures.\n"
            f"export const ROBOT_STYLES = {{\n{rows},\n}};\n"
            f"export const STYLE_CYCLE = [\n{cyc},\n];\n"
            "/** Style of robot `name`, the `index`-th follower drawn. */\n"
            "export function robotStyle(name, index) {\n"
            "  return ROBOT_STYLES[name] ?? STYLE_CYCLE[index % STYLE_CYCLE.length];\n"
            "}\n")


def draw_robot(ax, pose, c: float = 0.1, size: float = 0.12, color: str = "black",
               alpha: float = 1.0, front_point: bool = True):
    """Draw a unicycle glyph: a triangle pointing along the heading, and its front point.

    Parameters
    ----------
    ax : matplotlib Axes
        Where to draw.
    pose : array_like, shape (3,)
        ``(x, y, theta)`` in m, m, rad.
    c : float
        Front-point offset (m).
    size : float
        Length scale (m) of the triangle.
    color : str
        Matplotlib colour.
    alpha : float
        Opacity, 0 to 1 (dimensionless).
    front_point : bool
        Whether to mark the front point.
    """
    x, y, th = _poses("pose", pose, single=True)[0]
    c = check_finite("c", c)
    size = check_positive("size", size, "m")
    alpha = check_finite("alpha", alpha)
    if not 0.0 <= alpha <= 1.0:
        raise ParameterError(f"alpha must be from 0 to 1 (an opacity), got {alpha!r}")
    body = np.array([[1.0, 0.0], [-0.7, 0.6], [-0.7, -0.6]]) * size
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    pts = body @ rot.T + (x, y)
    patch = Polygon(pts, closed=True, facecolor=color, edgecolor=color, alpha=alpha * 0.5,
                    lw=1.0)
    ax.add_patch(patch)
    if front_point:
        ax.plot([x + c * np.cos(th)], [y + c * np.sin(th)], ".", color=color, ms=3,
                alpha=alpha)
    return patch


def _poses(name: str, value, single: bool = False) -> np.ndarray:
    """``value`` as finite poses, shape (n, 3), else a ParameterError naming ``name``."""
    try:
        p = np.asarray(value)
    except ValueError:  # ragged rows
        p = np.asarray(None)
    if p.dtype.kind not in "iuf":  # strings ("1" is not 1), bools, None
        raise ParameterError(f"{name} must be an array of numbers (x, y, theta), got "
                             f"{value!r}"[:300])
    if p.shape[-1:] != (3,) or p.ndim > (1 if single else 2):
        raise ParameterError(f"{name} must have shape {'(3,)' if single else '(n, 3) or (3,)'} "
                             f"(x, y, theta), got shape {p.shape}")
    p = np.atleast_2d(p.astype(float))
    if not np.all(np.isfinite(p)):
        raise ParameterError(f"{name} must be finite (m, m, rad), got {p.tolist()!r}"[:300])
    return p


def _figsize(figsize) -> tuple[float, float]:
    try:
        w, h = figsize
    except (TypeError, ValueError):
        raise ParameterError(f"figsize must be (width, height) in inches, got {figsize!r}"
                             ) from None
    return check_positive("figsize width", w, "in"), check_positive("figsize height", h, "in")


def _axes(ax, n: int, figsize, option: str = "ax"):
    if ax is None:
        fig, axes = plt.subplots(1, n, figsize=_figsize(figsize), layout="constrained")
        return fig, np.atleast_1d(axes)
    from matplotlib.axes import Axes

    axes = np.asarray(ax, dtype=object).ravel()  # one Axes, a list or subplots' array
    if len(axes) < n or not all(isinstance(a, Axes) for a in axes):
        what = "a matplotlib Axes" if n == 1 else f"a sequence of {n} matplotlib Axes"
        raise ParameterError(f"{option} must be {what}, got {ax!r}"[:300])
    return axes[0].figure, axes


def _names(result, robots: Sequence[str] | None, option: str = "robots"):
    if robots is None:
        return list(result.robots)
    if isinstance(robots, str):  # one name, not its letters
        robots = [robots]
    try:
        robots = list(robots)
    except TypeError:
        raise ParameterError(f"{option} must be a robot's name or a list of names, got "
                             f"{robots!r}") from None
    if not robots:  # an empty figure, and matplotlib's "no artists" warning
        raise ParameterError(f"{option} must name at least one robot of "
                             f"{', '.join(result.robots)}")
    for name in robots:
        result.index(name)  # a ScenarioError naming the robots there are
    return robots


def plot_paths(result, ax=None, robots: Sequence[str] | None = None, glyph_every: float = 1.0,
               title: str | None = None, legend: bool = True, figsize=(6.0, 5.0)):
    """Paths of the robots with glyphs every ``glyph_every`` seconds.

    Parameters
    ----------
    result : SimulationResult
        A run (:func:`formation_lib.simulate`).
    ax : matplotlib Axes, optional
        Where to draw (default: a new figure).
    robots : sequence of str, optional
        Names to draw (default: all).
    glyph_every : float
        Interval (s) between robot glyphs; 0 draws only the final pose.
    title : str, optional
        Title of the axes.
    legend : bool
        Whether to draw the legend.
    figsize : (float, float)
        Size (inches) of a new figure.
    """
    _check_result(result)
    glyph_every = check_nonnegative("glyph_every", glyph_every, "s")
    names = _names(result, robots)
    fig, axes = _axes(ax, 1, figsize)
    ax = axes[0]
    t = result.t
    c = result.scenario.c
    # a run stopped at its first step has no samples: its axes stay empty (range() of a
    # step of 0 and pose[-1] were errors)
    step = max(1, int(round(glyph_every / (t[1] - t[0])))) if (glyph_every > 0 and
                                                              len(t) > 1) else max(1, len(t))
    for k, name in enumerate(names):
        i = result.index(name)
        col = robot_color(name, k)
        pose = result.poses[:, i]
        ax.plot(pose[:, 0], pose[:, 1], lw=1.4 if i == 0 else 1.1, label=name,
                **_line_kw(name, k))
        for n in range(0, len(t), step):
            draw_robot(ax, pose[n], c=c, color=col, alpha=0.6)
        if len(t):
            draw_robot(ax, pose[-1], c=c, color=col)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title)
    if legend:
        ax.legend(loc="best", fontsize="small")
    return fig


def plot_velocities(result, axes=None, robots: Sequence[str] | None = None,
                    include_leader: bool = True, figsize=(10.0, 3.6)):
    """(a) Linear and (b) angular velocities of the followers (and the leader, dashed).

    Parameters
    ----------
    result : SimulationResult
        A run (:func:`formation_lib.simulate`).
    axes : sequence of two matplotlib Axes, optional
        Where to draw (default: a new figure).
    robots : sequence of str, optional
        Names to draw (default: all).
    include_leader : bool
        Whether to draw the leader (dashed).
    figsize : (float, float)
        Size (inches) of a new figure.
    """
    _check_result(result)
    names = [n for n in _names(result, robots) if include_leader or n != LEADER]
    if not names:  # only the leader, left out: an empty figure
        raise ParameterError("robots must name a follower when include_leader is False")
    fig, axes = _axes(axes, 2, figsize, "axes")
    for k, name in enumerate(names):
        i = result.index(name)
        kw = _line_kw(name, k, markevery=max(1, len(result.t) // 8))
        axes[0].plot(result.t, result.inputs[:, i, 0], lw=1.1, label=name, **kw)
        axes[1].plot(result.t, result.inputs[:, i, 1], lw=1.1, label=name, **kw)
    axes[0].set_ylabel("v (m/s)")
    axes[1].set_ylabel("omega (rad/s)")
    for a, lab in zip(axes, ("(a) linear", "(b) angular")):
        a.set_xlabel("t (s)")
        a.set_title(lab, fontsize="medium")
        a.grid(True, alpha=0.3)
    axes[1].legend(loc="best", fontsize="small")
    return fig


def plot_errors(result, axes=None, followers: Sequence[str] | None = None,
                figsize=(10.0, 3.6)):
    """(a) Bearing error ``phi_d - phi`` and (b) separation error ``sigma_d - sigma``.

    Parameters
    ----------
    result : SimulationResult
        A run (:func:`formation_lib.simulate`).
    axes : sequence of two matplotlib Axes, optional
        Where to draw (default: a new figure).
    followers : sequence of str, optional
        Followers to draw (default: all).
    figsize : (float, float)
        Size (inches) of a new figure.
    """
    _check_result(result)
    names = (list(result.followers) if followers is None else
             _names(result, followers, "followers"))
    if LEADER in names:  # its index - 1 is -1: the last follower's errors, labelled leader
        raise ScenarioError(f"followers must name followers ({', '.join(result.followers)}): "
                            f"{LEADER!r} is the root leader, it has no formation errors")
    fig, axes = _axes(axes, 2, figsize, "axes")
    for k, name in enumerate(names):
        j = result.index(name) - 1
        kw = _line_kw(name, k, markevery=max(1, len(result.t) // 8))
        axes[0].plot(result.t, result.e_phi[:, j], lw=1.1, label=name, **kw)
        axes[1].plot(result.t, result.e_sigma[:, j], lw=1.1, label=name, **kw)
    axes[0].set_ylabel("bearing error (rad)")
    axes[1].set_ylabel("separation error (m)")
    for a, lab in zip(axes, ("(a) bearing error", "(b) separation error")):
        a.set_xlabel("t (s)")
        a.set_title(lab, fontsize="medium")
        a.axhline(0.0, color="gray", lw=0.6)
        a.grid(True, alpha=0.3)
    axes[1].legend(loc="best", fontsize="small")
    return fig


def figure_paths(result, caption: str | None = None, **kw):
    """A new figure with :func:`plot_paths` (``caption`` becomes the title).

    Parameters
    ----------
    result : SimulationResult
        A run (:func:`formation_lib.simulate`).
    caption : str, optional
        Title of the figure.
    **kw
        Passed to :func:`plot_paths`.
    """
    return plot_paths(result, title=caption, **kw)


def figure_velocities(result, caption: str | None = None, **kw):
    """A new figure with :func:`plot_velocities`.

    Parameters
    ----------
    result : SimulationResult
        A run (:func:`formation_lib.simulate`).
    caption : str, optional
        Title of the figure.
    **kw
        Passed to :func:`plot_velocities`.
    """
    fig = plot_velocities(result, **kw)
    if caption:
        fig.suptitle(caption)
    return fig


def figure_errors(result, caption: str | None = None, **kw):
    """A new figure with :func:`plot_errors`.

    Parameters
    ----------
    result : SimulationResult
        A run (:func:`formation_lib.simulate`).
    caption : str, optional
        Title of the figure.
    **kw
        Passed to :func:`plot_errors`.
    """
    fig = plot_errors(result, **kw)
    if caption:
        fig.suptitle(caption)
    return fig


_GLYPH = np.array([[1.0, 0.0], [-0.7, 0.6], [-0.7, -0.6]])


def robot_glyph(poses, size: float = 0.12) -> np.ndarray:
    """Triangles (one per pose) pointing along the heading, shape (n, 3, 2) in m.

    Parameters
    ----------
    poses : array_like, shape (n, 3) or (3,)
        Poses ``(x, y, theta)`` (m, m, rad).
    size : float
        Length scale of the triangle (m).
    """
    p = _poses("poses", poses)
    size = check_positive("size", size, "m")
    c, s = np.cos(p[:, 2])[:, None], np.sin(p[:, 2])[:, None]
    gx, gy = _GLYPH[:, 0] * size, _GLYPH[:, 1] * size
    x = p[:, 0:1] + c * gx - s * gy
    y = p[:, 1:2] + s * gx + c * gy
    return np.stack([x, y], axis=-1)


def decimate_envelope(t, y, max_points: int = 1500):
    """Reduce a signal to about ``max_points`` samples keeping each bucket's min and max.

    Unlike taking every n-th sample, this keeps the envelope of a chattering
    signal visible. Returns ``(t, y)`` unchanged if it is short enough. NaNs
    (a stopped run) are ignored within a bucket.

    Parameters
    ----------
    t : array_like, shape (N,)
        Times (s).
    y : array_like, shape (N,)
        The signal, in its own unit.
    max_points : int
        About how many samples to keep (a count).
    """
    t, y = _signal("t", t), _signal("y", y)
    if t.shape != y.shape:  # a reshape error, or a t and y of other lengths returned
        raise ParameterError(f"t and y must have the same length, got {len(t)} and {len(y)}")
    if isinstance(max_points, bool) or not isinstance(max_points, (int, np.integer)):
        raise ParameterError(f"max_points must be a whole number, got {max_points!r}")
    n = len(t)
    if n <= max_points or max_points < 4:
        return t, y
    b = int(math.ceil(n / (max_points // 2)))
    m = n // b
    tb = t[: m * b].reshape(m, b)
    yb = y[: m * b].reshape(m, b)
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(yb)
        lo = np.where(finite, yb, np.inf).argmin(axis=1)
        hi = np.where(finite, yb, -np.inf).argmax(axis=1)
    first = np.minimum(lo, hi)
    second = np.maximum(lo, hi)
    rows = np.arange(m)
    tt = np.stack([tb[rows, first], tb[rows, second]], axis=1).reshape(-1)
    yy = np.stack([yb[rows, first], yb[rows, second]], axis=1).reshape(-1)
    if m * b < n:
        tt = np.concatenate([tt, t[m * b:][[0, -1]]])
        yy = np.concatenate([yy, y[m * b:][[0, -1]]])
    return tt, yy


def _signal(name: str, value) -> np.ndarray:
    """``value`` as a 1-D float array (NaN allowed: a stopped run), else ParameterError."""
    try:
        arr = np.asarray(value)
    except ValueError:
        arr = np.asarray(None)
    if arr.dtype.kind not in "iuf" or arr.ndim != 1:
        raise ParameterError(f"{name} must be a 1-D array of numbers, got "
                             f"{value!r}"[:300])
    return arr.astype(float)


def formation_velocity(result, follower: str) -> np.ndarray:
    """The input that keeps ``follower`` exactly in formation, shape (N, 2).

    Same as ``result[follower].formation_velocity``
    (:attr:`formation_lib.signals.RobotSignals.formation_velocity`).

    Parameters
    ----------
    result : SimulationResult
        A run (:func:`formation_lib.simulate`).
    follower : str
        A follower's name.
    """
    _check_result(result)
    if not isinstance(follower, str):  # result[1] is a TypeError
        raise ParameterError(f"follower must be a follower's name ({', '.join(result.followers)})"
                             f", got {follower!r}")
    return result[follower].formation_velocity

