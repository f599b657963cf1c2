"""Kernel-free views for the static book: a gain scrub and a moving formation.

Both functions return a self-contained HTML string (matplotlib's
``FuncAnimation.to_jshtml``: every frame a base64 PNG, the player a few lines
of inline JavaScript), to be shown with ``IPython.display.HTML``. They need no
kernel, no widget state and no network:

* matplotlib's player loads its button icons from a font CDN; here the icons
  are replaced by plain Unicode characters and the stylesheet link removed, so
  the player works offline;
* its random element id is replaced by one derived from the frames, so the
  HTML is identical from run to run (and two players on one page do not share
  radio buttons).

:func:`gain_scrub`
    Frames are values of one gain (or any panel value, see
    :mod:`formation_lib.interactive.panel`); each frame is a re-simulation, all of them in
    one :func:`~formation_lib.simulate_batch` call. Scrub with the player's slider.
:func:`formation_animation`
    The robots moving: glyphs, trails and the followers' desired points.

Keep frame counts and dpi modest: a frame costs 10-40 kB.
"""

from __future__ import annotations

import base64
import hashlib
import io
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.animation import FuncAnimation
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure

from ..errors import ParameterError, check_nonnegative, check_positive
from ..metrics import _check_result, convergence_time
from ..plotting import robot_color, robot_glyph
from ..scenario import Scenario, load_scenario
from .live_figure import LiveFigure
from .params import build_scenario, panel_controls, resolve_targets, thesis_values

__all__ = ["gain_scrub", "formation_animation", "offline_jshtml", "count_frames"]

_ICONS = {"fa fa-minus": "&minus;", "fa fa-fast-backward": "&#8676;",
          "fa fa-step-backward": "&lsaquo;", "fa fa-play fa-flip-horizontal": "&#9664;",
          "fa fa-pause": "&#10074;&#10074;", "fa fa-play": "&#9654;",
          "fa fa-step-forward": "&rsaquo;", "fa fa-fast-forward": "&#8677;",
          "fa fa-plus": "+"}


_FRAME = re.compile(r'(frames\[\d+\] = "data:image/png;base64,)((?:[A-Za-z0-9+/=]|\\\n)+)"')


def _quantize_png(b64: str, colors: int) -> str:
    """Re-encode one base64 PNG frame with a palette of ``colors`` colours (deterministic)."""
    from PIL import Image

    raw = base64.b64decode(b64.replace("\\\n", ""))
    img = Image.open(io.BytesIO(raw)).convert("RGB")
    pal = img.quantize(colors=colors, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    buf = io.BytesIO()
    pal.save(buf, format="PNG", optimize=True)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _no_idle_draw(*_args, **_kwargs) -> None:
    return None


def offline_jshtml(anim: FuncAnimation, fps: float, default_mode: str = "once",
                   name: str | None = None, colors: int | None = 64) -> str:
    """``anim.to_jshtml`` made offline and deterministic (see the module docstring).

    ``colors`` (if not None) re-encodes every frame as a palette PNG with that
    many colours, which makes plots 2-4 times smaller at no visible cost.
    The figure's ``draw_idle`` is disabled while saving: on an Agg canvas it
    would render every frame a second time, before ``savefig`` renders it again.

    Parameters
    ----------
    anim : matplotlib.animation.FuncAnimation
        The animation to encode.
    fps : float
        Playback rate (frames per second, 1/s).
    default_mode : {"once", "loop", "reflect"}
        The player's initial mode.
    name : str, optional
        Seed of the player's element id (default: derived from the frames).
    colors : int or None
        Palette size (a count) each frame is re-encoded with; None keeps full colour.
    """
    canvas = anim._fig.canvas
    canvas.draw_idle = _no_idle_draw
    try:
        text = anim.to_jshtml(fps=fps, default_mode=default_mode)
    finally:
        del canvas.draw_idle
    # the page scales the frames so that this text is shown at least 10 px high (a phone)
    smallest = f"{min_text_px(anim._fig):.2f}"
    text = text.replace('<div class="animation"',
                        f'<div class="animation" data-min-text-px="{smallest}"', 1)
    if colors:
        text = _FRAME.sub(lambda m: m.group(1) + _quantize_png(m.group(2), colors) + '"',
                          text)
    text = re.sub(r'<link rel="stylesheet"\s*href="[^"]*font-awesome[^"]*">', "", text)
    for cls, glyph in _ICONS.items():
        text = text.replace(f'<i class="{cls}"></i>', glyph)
    ids = set(re.findall(r"_anim_img([0-9a-f]{32})", text))
    for old in ids:
        text = text.replace(old, "ANIMID")
    digest = hashlib.sha1((name or text).encode()).hexdigest()[:32]
    text = text.replace("ANIMID", digest)
    text = text.replace('name="state"', f'name="state{digest}"')
    return text


def min_text_px(fig) -> float:
    """Height of the smallest visible text of a figure, in pixels of its frames.

    A font of ``size`` points drawn at ``fig.dpi`` is ``size * dpi / 72`` px high; the
    smallest over every visible, non-empty :class:`matplotlib.text.Text` of the figure
    (titles, labels, tick labels, legends). 0.0 for a figure without text.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure, drawn at least once (tick labels exist after a draw).

    Returns
    -------
    float
        The height in px (at the frames' own resolution).
    """
    from matplotlib.text import Text

    sizes = [t.get_fontsize() for t in fig.findobj(Text)
             if t.get_visible() and t.get_text().strip()]
    return min(sizes) * fig.dpi / 72.0 if sizes else 0.0


def count_frames(html_text: str) -> int:
    """Number of frames embedded in a player made by :func:`offline_jshtml`."""
    if not isinstance(html_text, str):  # None was re's bare TypeError
        raise ParameterError(f"html_text must be the player's HTML (a str), got "
                             f"{type(html_text).__name__}")
    return len(re.findall(r"frames\[\d+\] = \"data:image/", html_text))


def _fmt(v: Any) -> str:
    return v if isinstance(v, str) else f"{float(v):.4g}"


def gain_scrub(scenario: Scenario | str, gain: str, values: Sequence[Any],
               followers: str | Sequence[str] | None = None,
               base_values: Mapping[str, Any] | None = None, dpi: float = 60.0,
               figsize=(9.5, 4.4), fps: float = 2.0, layout: str = "full",
               name: str | None = None) -> str:
    """A player whose frames are runs of ``scenario`` at successive values of ``gain``.

    Parameters
    ----------
    scenario : Scenario or str
    gain : str
        A panel value key (``"k1"``, ``"lambda"``, ``"kp"``, ``"sigma_d"``, ...;
        see :mod:`formation_lib.interactive.panel`), applied to the target followers.
    values : sequence
        The values, one frame each (a run that stops shows its valid part and why).
    followers : str, list of str or None
        Targets, as for the panel.
    base_values : mapping, optional
        Other panel values held fixed (default: the scenario's own).
    dpi, figsize, fps : frame resolution, size (in) and playback rate.
    layout : {"full", "errors", "paths"}
        What each frame shows (see :class:`~formation_lib.plotting.LiveFigure`).
    name : str, optional
        Seed of the player's element id (default: derived from the frames).

    Returns
    -------
    str
        HTML (display with ``IPython.display.HTML``).
    """
    from ..simulator import simulate_batch

    sc = load_scenario(scenario)
    targets = resolve_targets(sc, followers)
    controls = {c.key: c for c in panel_controls(sc, targets)}
    if not isinstance(gain, str) or gain not in controls:
        raise ParameterError(f"gain must be a panel value of this scenario "
                             f"({', '.join(controls)}), got {gain!r}")
    if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, Iterable):
        raise ParameterError(f"values must be a sequence of {gain} values, got {values!r}")
    values = list(values)  # a generator or an array: len() and values[b] below
    if len(values) == 0:
        raise ParameterError("values must hold at least one value")
    if base_values is not None and not isinstance(base_values, Mapping):
        raise ParameterError(f"base_values must be a mapping of panel values, got "
                             f"{base_values!r}")
    fps = check_positive("fps", fps, "frames per second")  # 0: a ZeroDivisionError
    dpi = check_positive("dpi", dpi, "dots per inch")
    base = dict(thesis_values(controls.values()))
    base.update(base_values or {})
    thesis_value = controls[gain].value
    scenarios = [build_scenario(sc, {**base, gain: v}, targets) for v in values]
    batch = simulate_batch(scenarios)
    lead = targets[0]
    j = batch.followers.index(lead)
    desired = (scenarios[0].follower(lead).sigma_d, scenarios[0].follower(lead).phi_d)

    fig = LiveFigure(figsize=figsize, dpi=dpi, layout=layout, glyph_every=2.0)

    def frame(b: int):
        run = batch.result(b)
        v = values[b]
        mark = " (thesis)" if _same(v, thesis_value) else ""
        info = ""
        if len(run.t) > 1 and np.all(np.isfinite(run.e_sigma[:, j])):
            tcs = convergence_time(run.t, run.e_sigma[:, j], desired=desired[0])
            tcp = convergence_time(run.t, run.e_phi[:, j], desired=desired[1])
            info = (f"   {lead}: t_c(σ) = {_tc(tcs)}, t_c(φ) = {_tc(tcp)}")
        fig.draw(run, title=f"{sc.name}: {gain} = {_fmt(v)}{mark}{info}",
                 message=batch.messages[b] if not batch.ok[b] else None)
        return []

    anim = FuncAnimation(fig.figure, frame, frames=len(values), blit=False, repeat=False,
                         interval=1000.0 / fps)
    return offline_jshtml(anim, fps=fps, default_mode="once",
                          name=name or f"scrub-{sc.name}-{gain}-{list(values)}")


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)


def _tc(t: float | None) -> str:
    return "—" if t is None else f"{t:.2f} s"


def formation_animation(result, n_frames: int = 40, trail: float | None = None,
                        dpi: float = 60.0, figsize=(6.0, 4.6), fps: float = 8.0,
                        show_desired: bool = True, title: str | None = None,
                        name: str | None = None) -> str:
    """A player of the formation moving: robot glyphs, trails, desired points.

    Parameters
    ----------
    result : SimulationResult
    n_frames : int
        Frames, evenly spaced over the run (the first at t = 0, the last at the end).
    trail : float, optional
        Trail length (s); ``None`` draws the whole path so far.
    dpi, figsize, fps : resolution, size (in) and playback rate.
    show_desired : bool
        Mark where each follower's front point should be (a cross).
    title : str, optional
        Prefix of the frame title (default: the scenario name).
    name : str, optional
        Seed of the player's element id.

    Returns
    -------
    str
        HTML (display with ``IPython.display.HTML``).
    """
    _check_result(result)
    if isinstance(n_frames, bool) or not isinstance(n_frames, (int, np.integer)) or n_frames < 1:
        raise ParameterError(f"n_frames must be a whole number >= 1, got {n_frames!r}")
    if trail is not None:
        trail = check_nonnegative("trail", trail, "s")
    fps = check_positive("fps", fps, "frames per second")
    dpi = check_positive("dpi", dpi, "dots per inch")
    t = np.asarray(result.t)
    if len(t) == 0:  # numpy's "zero-size array to reduction operation minimum"
        raise ParameterError("result must hold at least one sample (a run stopped at its "
                             "first step has none)")
    # more frames than samples show every sample once: as many frames as samples (10**12
    # frames was a MemoryError)
    idx = np.unique(np.linspace(0, len(t) - 1, min(int(n_frames), len(t))).round().astype(int))
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.1, top=0.92)
    xy = result.poses[:, :, :2].reshape(-1, 2)
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    pad = 0.08 * max(float(np.max(hi - lo)), 1.0)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)", fontsize="small")
    ax.set_ylabel("y (m)", fontsize="small")
    ax.tick_params(labelsize="x-small")
    ax.grid(True, alpha=0.3)
    size = float(np.clip(float(np.max(hi - lo)) / 35.0, 0.06, 0.5))
    names = list(result.robots)
    trails, glyphs, marks = [], [], []
    for k, rname in enumerate(names):
        col = robot_color(rname, k)
        trails.append(ax.plot([], [], color=col, lw=1.0, ls="--" if k == 0 else "-",
                              label=rname)[0])
        g = PolyCollection([], facecolors=col, edgecolors=col, alpha=0.8)
        ax.add_collection(g)
        glyphs.append(g)
        if k > 0 and show_desired:
            marks.append(ax.plot([], [], "x", color=col, ms=5, mew=1.2)[0])
    ax.legend(loc="upper left", fontsize="x-small", ncol=min(len(names), 5), framealpha=0.7)
    label = ax.set_title("", fontsize="small", y=1.0)
    desired = [result[n].desired_point for n in result.followers] if show_desired else []
    step = trail / (t[1] - t[0]) if (trail is not None and len(t) > 1) else None
    thin = max(1, len(t) // 600)  # trails drawn with at most ~600 points
    prefix = title or result.scenario.name

    def frame(m: int):
        n = int(idx[m])
        start = 0 if step is None else max(0, n - int(step))
        for k in range(len(names)):
            p = np.vstack([result.poses[start:n + 1:thin, k], result.poses[n:n + 1, k]])
            trails[k].set_data(p[:, 0], p[:, 1])
            glyphs[k].set_verts(list(robot_glyph(result.poses[n, k], size)))
        for k, d in enumerate(desired):
            marks[k].set_data([d[n, 0]], [d[n, 1]])
        label.set_text(f"{prefix}   t = {t[n]:.2f} s")
        return []

    anim = FuncAnimation(fig, frame, frames=len(idx), blit=False, repeat=True,
                         interval=1000.0 / fps)
    return offline_jshtml(anim, fps=fps, default_mode="loop",
                          name=name or f"formation-{prefix}-{len(idx)}-{t[-1]:.6g}")
