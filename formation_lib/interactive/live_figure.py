"""A figure redrawn in place: one Agg canvas reused for every slider change.

:class:`LiveFigure` draws the book's three layouts (paths, velocities, errors)
for a :class:`~formation_lib.SimulationResult` and renders PNG bytes; the
ipywidgets panel and the animations reuse it so a slider never piles up figures.
"""

from __future__ import annotations

import io
import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..errors import ParameterError, check_finite, check_nonnegative, check_positive
from ..metrics import _check_result
from ..plotting import (
    _figsize,
    decimate_envelope,
    robot_color,
    robot_glyph,
)

__all__ = [
    "LiveFigure",
]


class LiveFigure:
    """Paths, velocities and errors in one figure whose artists are updated in place.

    The figure is a :class:`matplotlib.figure.Figure` on an Agg canvas, not
    registered with pyplot: drawing it never displays anything or piles up
    figures. :meth:`draw` puts a run into it (re-using the line artists when the
    robots are the same as last time), :meth:`to_png` renders it.

    Layout (``layout="full"``): the paths on the left; on the right (a) linear
    and (b) angular velocities, then (a) bearing and (b) separation errors.
    ``layout="errors"`` has only the two error panels, ``layout="paths"`` only
    the paths.

    Parameters
    ----------
    figsize : (float, float)
        Size (inches).
    dpi : float
        Resolution (dots per inch, 1/inch) of :meth:`to_png`.
    glyph_every : float
        Interval (s) between robot glyphs on the paths (0: start and end only).
    max_points : int
        Points drawn per curve (see :func:`decimate_envelope`).
    layout : {"full", "errors", "paths"}
    blit : bool
        Fast redraws for the control panel: the axis limits are sticky (kept while
        the new data fit and fill at least ``1 - shrink`` of them), the frame (axes,
        ticks, labels, legend) is rendered once per set of limits and cached, and
        only the curves are drawn on top of it. Off for animations, whose frames
        are rendered by ``savefig``.
    shrink : float
        With ``blit``: the fraction of an axis the data may leave empty before its
        limits are recomputed.
    """

    def __init__(self, figsize=(11.0, 5.4), dpi: float = 72.0, glyph_every: float = 2.0,
                 max_points: int = 1200, layout: str = "full", blit: bool = False,
                 shrink: float = 0.6):
        if not isinstance(layout, str) or layout not in ("full", "errors", "paths"):
            raise ParameterError(f"layout must be 'full', 'errors' or 'paths', got {layout!r}")
        self.blit = bool(blit)
        self.shrink = check_finite("shrink", shrink)
        if not 0.0 <= self.shrink <= 1.0:  # a fraction of an axis
            raise ParameterError(f"shrink must be from 0 to 1, got {shrink!r}")
        if (isinstance(max_points, bool) or check_finite("max_points", max_points) < 1
                or max_points != int(max_points)):  # 0: a division by zero in draw
            raise ParameterError(f"max_points must be a whole number >= 1, got {max_points!r}")
        self._limits: dict = {}
        self._bg = None
        self._bg_key = None
        #: how many times the frame (axes, ticks, labels) was rendered (``blit`` only)
        self.frame_renders = 0
        self.layout = layout
        self.dpi = check_positive("dpi", dpi, "dots per inch")
        # inf: an OverflowError at the first draw (int(inf)); NaN drew no glyphs
        self.glyph_every = check_nonnegative("glyph_every", glyph_every, "s")
        self.max_points = int(max_points)
        self.figure = Figure(figsize=_figsize(figsize), dpi=self.dpi)
        self.canvas = FigureCanvasAgg(self.figure)
        fig = self.figure
        self.ax_paths = self.ax_v = self.ax_w = self.ax_ephi = self.ax_esig = None
        if layout == "full":
            gs = fig.add_gridspec(2, 3, width_ratios=(1.25, 1.0, 1.0), left=0.06, right=0.99,
                                  bottom=0.09, top=0.90, wspace=0.32, hspace=0.42)
            self.ax_paths = fig.add_subplot(gs[:, 0])
            self.ax_v = fig.add_subplot(gs[0, 1])
            self.ax_w = fig.add_subplot(gs[0, 2])
            self.ax_ephi = fig.add_subplot(gs[1, 1])
            self.ax_esig = fig.add_subplot(gs[1, 2])
        elif layout == "errors":
            gs = fig.add_gridspec(1, 2, left=0.08, right=0.98, bottom=0.14, top=0.84,
                                  wspace=0.28)
            self.ax_ephi = fig.add_subplot(gs[0, 0])
            self.ax_esig = fig.add_subplot(gs[0, 1])
        else:
            self.ax_paths = fig.add_subplot(1, 1, 1)
            fig.subplots_adjust(left=0.12, right=0.97, bottom=0.1, top=0.9)
        self._style()
        self.title = fig.text(0.01, 0.985, "", ha="left", va="top", fontsize="medium")
        self.note = fig.text(0.5, 0.5, "", ha="center", va="center", color="tab:red",
                             fontsize="large", wrap=True,
                             bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "tab:red"})
        self.note.set_visible(False)
        self._names: tuple[str, ...] | None = None
        self._lines: dict = {}
        self._legend = None

    def _style(self) -> None:
        # Fixed label and title positions and few ticks: matplotlib otherwise measures
        # every tick label at every draw to place them, which dominates a redraw.
        labels = {"ax_paths": ("x (m)", "y (m)", None),
                  "ax_v": ("t (s)", "v (m/s)", "(a) linear velocity"),
                  "ax_w": ("t (s)", "omega (rad/s)", "(b) angular velocity"),
                  "ax_ephi": ("t (s)", "bearing error (rad)", "(a) bearing error"),
                  "ax_esig": ("t (s)", "separation error (m)", "(b) separation error")}
        for attr, (xl, yl, title) in labels.items():
            ax = getattr(self, attr)
            if ax is None:
                continue
            wide = attr == "ax_paths"
            ax.set_xlabel(xl, fontsize="small")
            ax.set_ylabel(yl, fontsize="small")
            ax.xaxis.set_label_coords(0.5, -0.075 if wide and self.layout == "full" else -0.15)
            ax.yaxis.set_label_coords(-0.11 if wide else -0.2, 0.5)
            ax.xaxis.set_major_locator(MaxNLocator(5))
            ax.yaxis.set_major_locator(MaxNLocator(5))
            ax.tick_params(labelsize="x-small", pad=1.5)
            ax.grid(True, alpha=0.3)
            if title:
                ax.set_title(title, fontsize="small", y=1.0, pad=3)
        if self.ax_paths is not None and not self.blit:
            self.ax_paths.set_aspect("equal", adjustable="datalim")
        for ax in (self.ax_ephi, self.ax_esig):
            if ax is not None:
                ax.axhline(0.0, color="gray", lw=0.6)

    def _build(self, result) -> None:
        """Create the artists for the robots of ``result``."""
        for artists in self._lines.values():
            for a in artists:
                a.remove()
        self._lines = {}
        for k, name in enumerate(result.robots):
            col = robot_color(name, k)
            ls = "--" if k == 0 else "-"
            arts = []
            if self.ax_paths is not None:
                (path,) = self.ax_paths.plot([], [], color=col, ls=ls, lw=1.2, label=name)
                glyphs = PolyCollection([], facecolors=col, edgecolors=col, alpha=0.45,
                                        lw=0.8)
                self.ax_paths.add_collection(glyphs)
                arts += [path, glyphs]
            if self.ax_v is not None:
                arts.append(self.ax_v.plot([], [], color=col, ls=ls, lw=1.0, label=name)[0])
                arts.append(self.ax_w.plot([], [], color=col, ls=ls, lw=1.0, label=name)[0])
            if k > 0 and self.ax_ephi is not None:
                arts.append(self.ax_ephi.plot([], [], color=col, lw=1.0, label=name)[0])
                arts.append(self.ax_esig.plot([], [], color=col, lw=1.0, label=name)[0])
            if self.blit:
                for a in arts:
                    a.set_animated(True)
            self._lines[name] = arts
        # One figure legend in the title row: a fixed place costs nothing to find,
        # unlike loc="best", which tests every data point at every draw.
        if self._legend is not None:
            self._legend.remove()
        # robots without artists in this layout (the leader has no errors) get no entry
        named = [(name, arts[0]) for name, arts in self._lines.items() if arts]
        handles = [a for _, a in named]
        self._legend = self.figure.legend(handles, [n for n, _ in named], loc="upper right",
                                          ncol=max(1, min(len(handles), 8)), fontsize="x-small",
                                          frameon=False, bbox_to_anchor=(0.995, 1.0))
        self._names = tuple(result.robots)

    def draw(self, result, title: str | None = None, message: str | None = None) -> None:
        """Show ``result`` (a :class:`~formation_lib.SimulationResult`, maybe partial).

        ``message`` is written across the figure (for example why a run stopped).

        Parameters
        ----------
        result : SimulationResult
            The run to show, possibly the valid part of a stopped one.
        title : str, optional
            Title of the figure.
        message : str, optional
            Text written across the figure (for example why a run stopped).
        """
        _check_result(result)
        if self._names != tuple(result.robots):
            self._build(result)
        t = np.asarray(result.t)
        if len(t) == 0:
            self.clear(message or "no samples")
            self.title.set_text(title or "")
            return
        step = len(t)
        if self.glyph_every > 0 and len(t) > 1:
            step = max(1, int(round(self.glyph_every / (t[1] - t[0]))))
        idx = np.unique(np.r_[np.arange(0, len(t), step), len(t) - 1]) if len(t) else []
        size = self._glyph_size(result)
        mp = self.max_points
        for k, name in enumerate(result.robots):
            arts = iter(self._lines[name])
            if self.ax_paths is not None:
                path, glyphs = next(arts), next(arts)
                xy = result.poses[:, k, :2]
                if len(xy) > 2 * mp:
                    xy = xy[:: int(math.ceil(len(xy) / (2 * mp)))]
                    xy = np.vstack([xy, result.poses[-1:, k, :2]])
                path.set_data(xy[:, 0], xy[:, 1])
                glyphs.set_verts(list(robot_glyph(result.poses[idx, k], size)) if len(t) else [])
            if self.ax_v is not None:
                next(arts).set_data(*decimate_envelope(t, result.inputs[:, k, 0], mp))
                next(arts).set_data(*decimate_envelope(t, result.inputs[:, k, 1], mp))
            if k > 0 and self.ax_ephi is not None:
                next(arts).set_data(*decimate_envelope(t, result.e_phi[:, k - 1], mp))
                next(arts).set_data(*decimate_envelope(t, result.e_sigma[:, k - 1], mp))
        if self.blit:
            self._sticky_limits()
        else:
            for ax in self.figure.axes:
                ax.relim()
                ax.autoscale_view()
        self.title.set_text(title or "")
        self.note.set_text(message or "")
        self.note.set_visible(bool(message))

    def _data_bounds(self, ax):
        """Finite data bounds ``(x0, x1, y0, y1)`` of this figure's curves in ``ax``."""
        xs, ys = [], []
        for arts in self._lines.values():
            for a in arts:
                if a.axes is not ax:
                    continue
                if isinstance(a, PolyCollection):
                    for path in a.get_paths():
                        xs.append(path.vertices[:, 0])
                        ys.append(path.vertices[:, 1])
                else:
                    xs.append(np.asarray(a.get_xdata(), dtype=float))
                    ys.append(np.asarray(a.get_ydata(), dtype=float))
        x = np.concatenate(xs) if xs else np.zeros(0)
        y = np.concatenate(ys) if ys else np.zeros(0)
        x, y = x[np.isfinite(x)], y[np.isfinite(y)]
        if len(x) == 0 or len(y) == 0:
            return None
        return float(x.min()), float(x.max()), float(y.min()), float(y.max())

    def _sticky_limits(self) -> None:
        for ax in self.figure.axes:
            b = self._data_bounds(ax)
            if b is None:
                continue
            if ax is self.ax_paths:
                b = self._equal_scale(ax, b)
            old = self._limits.get(id(ax))
            new = []
            for lo, hi, prev in ((b[0], b[1], old[0] if old else None),
                                 (b[2], b[3], old[1] if old else None)):
                span = hi - lo
                # First limits: a 5 % margin; recomputed ones get 15 % headroom, so that
                # a slider moving on in the same direction usually stays inside them.
                margin = 0.05 if prev is None else 0.15
                pad = margin * span if span > 0 else max(abs(hi), 1.0) * 0.05
                want = (lo - pad, hi + pad)
                if prev is not None and prev[0] <= lo and prev[1] >= hi and \
                        span >= (1.0 - self.shrink) * (prev[1] - prev[0]):
                    want = prev
                new.append(want)
            self._limits[id(ax)] = tuple(new)
            if tuple(ax.get_xlim()) != new[0]:
                ax.set_xlim(*new[0])
            if tuple(ax.get_ylim()) != new[1]:
                ax.set_ylim(*new[1])

    def _equal_scale(self, ax, b):
        """Widen the shorter side of bounds ``b`` so that x and y have equal scales in ``ax``."""
        x0, x1, y0, y1 = b
        pos = ax.get_position()
        w_in, h_in = self.figure.get_size_inches()
        box = (pos.height * h_in) / max(pos.width * w_in, 1e-9)  # height / width
        sx, sy = max(x1 - x0, 1e-6), max(y1 - y0, 1e-6)
        if sy / sx < box:
            extra = (box * sx - sy) / 2
            y0, y1 = y0 - extra, y1 + extra
        else:
            extra = (sy / box - sx) / 2
            x0, x1 = x0 - extra, x1 + extra
        return x0, x1, y0, y1

    @staticmethod
    def _glyph_size(result) -> float:
        xy = result.poses[:, :, :2]
        with np.errstate(invalid="ignore"):
            lo = np.nanmin(xy, axis=(0, 1)) if xy.size else np.zeros(2)
            hi = np.nanmax(xy, axis=(0, 1)) if xy.size else np.zeros(2)
        span = float(np.max(hi - lo))
        if not math.isfinite(span):
            return 0.12
        return float(np.clip(span / 40.0, 0.06, 0.5))

    def clear(self, message: str | None = None) -> None:
        """Empty every curve (nothing to show) and write ``message``."""
        for arts in self._lines.values():
            for a in arts:
                if isinstance(a, PolyCollection):
                    a.set_verts([])
                else:
                    a.set_data([], [])
        self.note.set_text(message or "")
        self.note.set_visible(bool(message))

    def to_png(self, compress_level: int = 1) -> bytes:
        """Render to PNG bytes (fast, lightly compressed)."""
        if (isinstance(compress_level, bool) or not isinstance(compress_level, (int, np.integer))
                or not 0 <= compress_level <= 9):  # PIL's "codec configuration error"
            raise ParameterError(f"compress_level must be a whole number from 0 to 9, got "
                                 f"{compress_level!r}")
        buf = io.BytesIO()
        if not self.blit:
            self.canvas.print_png(buf, pil_kwargs={"compress_level": int(compress_level)})
            return buf.getvalue()
        from PIL import Image

        key = (tuple(self._limits.get(id(ax)) for ax in self.figure.axes),
               self.title.get_text(), self.note.get_text(), self.note.get_visible(),
               self._names)
        if key != self._bg_key or self._bg is None:
            self.canvas.draw()  # the frame only: the curves are animated artists
            self._bg = self.canvas.copy_from_bbox(self.figure.bbox)
            self._bg_key = key
            self.frame_renders += 1
        else:
            self.canvas.restore_region(self._bg)
        for arts in self._lines.values():
            for a in arts:
                a.axes.draw_artist(a)
        if self.note.get_visible():
            self.figure.draw_artist(self.note)
        img = Image.fromarray(np.asarray(self.canvas.buffer_rgba())[..., :3])
        img.save(buf, format="PNG", compress_level=int(compress_level))
        return buf.getvalue()


