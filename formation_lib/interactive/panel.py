"""The ipywidgets control panel: a :class:`PanelModel` (controls, values, one reusable
figure) and its front end :class:`ControlPanel`.

The parameter model it reads (controls, ranges, labels, how a value changes the
scenario) is :mod:`formation_lib.interactive.params`, UI-free and shared with the
static book's live panels.
"""

from __future__ import annotations

import html
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import ParameterError
from ..metrics import _check_result
from ..scenario import Scenario, load_scenario
from .display import format_number
from .params import (
    PanelOutcome,
    metrics_html,
    panel_controls,
    resolve_targets,
    run_values,
    thesis_values,
)

__all__ = [
    "PanelFrame",
    "formation_warning",
    "PanelModel",
    "ControlPanel",
    "control_panel",
    "control_tabs",
]


@dataclass
class PanelFrame:
    """One redraw of the panel: the picture, the table and the status line.

    ``warning`` is set when a run completed but a follower ends far from its
    formation (final separation error above half of sigma_d, or bearing error
    above 0.5 rad): a diverging law that stayed finite.
    """

    png: bytes
    table_html: str
    message: str
    outcome: PanelOutcome
    timings: dict = field(default_factory=dict)
    warning: str = ""


def formation_warning(result) -> str:
    """"" or a one-line warning naming the followers that end far from formation."""
    _check_result(result)
    if len(result.t) == 0:  # no final errors (e_sigma[-1] was an IndexError)
        raise ParameterError("result must hold at least one sample (a run stopped at its "
                             "first step has none)")
    bad = []
    for name in result.followers:
        s = result[name]
        es, ep = abs(float(s.e_sigma[-1])), abs(float(s.e_phi[-1]))
        if es > 0.5 * s.sigma_d or ep > 0.5:
            bad.append(f"{name} (final errors {format_number(es, 3)} m, "
                       f"{format_number(ep, 3)} rad)")
    return ("the formation is not kept: " + ", ".join(bad)) if bad else ""


class PanelModel:
    """The panel without widgets: controls, values, one reusable figure.

    Parameters
    ----------
    scenario : Scenario or str
    followers : str, list of str or None
        Targets (see :func:`resolve_targets`).
    dpi : float
        Resolution (dots per inch, 1/inch) of the rendered PNG.
    figsize : (float, float)
        Figure size (inches).
    """

    def __init__(self, scenario: Scenario | str, followers: str | Sequence[str] | None = None,
                 dpi: float = 72.0, figsize=(11.0, 5.2)):
        from .live_figure import LiveFigure

        self.scenario = load_scenario(scenario)
        self.targets = resolve_targets(self.scenario, followers)
        self.controls = panel_controls(self.scenario, self.targets)
        self.figure = LiveFigure(figsize=figsize, dpi=dpi, blit=True)

    def thesis_values(self) -> dict[str, Any]:
        """The scenario's own values."""
        return thesis_values(self.controls)

    def title(self) -> str:
        """Figure title: scenario name and targets."""
        kind = self.scenario.follower(self.targets[0]).controller.spec_kind
        return f"{self.scenario.name}: {kind} on {', '.join(self.targets)}"

    def evaluate(self, values: Mapping[str, Any]) -> PanelFrame:
        """Simulate at ``values`` and redraw: never raises for invalid values."""
        t0 = time.perf_counter()
        out = run_values(self.scenario, values, self.targets)
        t1 = time.perf_counter()
        try:
            if out.result is not None:
                self.figure.draw(out.result, title=self.title(), message=out.message)
                note = "Run stopped early: indices cover its valid part." if out.message else ""
                table = metrics_html(out.result, note=note)
            else:
                self.figure.clear(out.message)
                table = ""
        except ValueError as exc:  # metrics of a degenerate partial run
            self.figure.clear(out.message or str(exc))
            table = ""
        warning = "; ".join(w for w in ((formation_warning(out.result) if out.ok else ""),
                                        out.caveat) if w)
        t2 = time.perf_counter()
        png = self.figure.to_png()
        t3 = time.perf_counter()
        return PanelFrame(png, table, out.message, out,
                          {"simulate": t1 - t0, "draw": t2 - t1, "png": t3 - t2,
                           "total": t3 - t0}, warning)


def _digits(step: float) -> int:
    """Decimals needed to show multiples of ``step`` (0.005 -> 3, 0.5 -> 1, 5 -> 0)."""
    for d in range(6):
        if abs(round(step * 10 ** d) - step * 10 ** d) < 1e-9:
            return d
    return 6


class ControlPanel:
    """ipywidgets front end of a :class:`PanelModel`.

    Attributes
    ----------
    model : PanelModel
    widgets : dict
        ``{key: widget}`` of the controls.
    image : ipywidgets.Image
        The figure (PNG).
    table, status : ipywidgets.HTML
        Metrics table and one-line status message.
    reset_button : ipywidgets.Button
    widget : ipywidgets.VBox
        The whole panel (displayed when the panel is the cell's value).
    last_frame : PanelFrame
        The latest redraw (its ``timings`` are what the benchmark reads).
    """

    def __init__(self, scenario: Scenario | str, followers: str | Sequence[str] | None = None,
                 dpi: float = 72.0, figsize=(11.0, 5.2)):
        import ipywidgets as W

        self.model = PanelModel(scenario, followers, dpi=dpi, figsize=figsize)
        self._hold = False
        self.widgets: dict[str, Any] = {}
        style = {"description_width": "70px"}
        lay = W.Layout(width="250px")
        groups: dict[str, list] = {}
        for c in self.model.controls:
            if c.kind == "float":
                w = W.FloatSlider(value=c.value, min=c.min, max=c.max, step=c.step,
                                  description=c.label, continuous_update=False,
                                  readout_format=f".{_digits(c.step)}f",
                                  style=style, layout=lay,
                                  tooltip=f"{c.key} ({c.unit})" if c.unit else c.key)
            else:
                w = W.Dropdown(value=c.value, options=list(c.options), description=c.label,
                               style=style, layout=lay)
            w.observe(self._on_change, names="value")
            self.widgets[c.key] = w
            groups.setdefault(c.group, []).append(w)
        self.reset_button = W.Button(description="reset to thesis values",
                                     icon="undo", layout=W.Layout(width="250px"))
        self.reset_button.on_click(lambda _b: self.reset())
        cols = []
        for name in ("controller", "formation", "leader", "initial pose"):
            if name in groups:
                cols.append(W.VBox([W.HTML(f"<b>{name}</b>")] + groups[name]))
        cols[-1].children = cols[-1].children + (self.reset_button,)
        # Merge formation and leader into one column to keep the panel compact.
        if len(cols) == 4:
            cols = [cols[0], W.VBox(list(cols[1].children) + list(cols[2].children)), cols[3]]
        self.image = W.Image(format="png", layout=W.Layout(width="100%", max_width="820px"))
        self.status = W.HTML("")
        self.table = W.HTML("", layout=W.Layout(overflow="auto"))
        self.widget = W.VBox([W.HBox(cols, layout=W.Layout(flex_flow="row wrap")),
                              self.image, self.status, self.table])
        self.last_frame: PanelFrame | None = None
        self.update()

    def values(self) -> dict[str, Any]:
        """Current widget values."""
        return {k: w.value for k, w in self.widgets.items()}

    def set_values(self, **values: Any) -> None:
        """Set several widgets, then redraw once."""
        self._hold = True
        try:
            for k, v in values.items():
                if k not in self.widgets:
                    raise ParameterError(f"unknown panel control {k!r}; controls: "
                                         f"{', '.join(self.widgets)}")
                self.widgets[k].value = v
        finally:
            self._hold = False
        self.update()

    def reset(self) -> None:
        """Back to the thesis' values (one redraw)."""
        self.set_values(**self.model.thesis_values())

    def _on_change(self, _change) -> None:
        if not self._hold:
            self.update()

    def update(self) -> PanelFrame | None:
        """Re-simulate at the current values and redraw in place.

        Never raises: invalid values and stopped runs are reported by the model,
        and anything unexpected is shown in the status line too (a slider must
        not leave a traceback in the notebook).
        """
        try:
            frame = self.model.evaluate(self.values())
        except Exception as exc:  # noqa: BLE001 -- the UI boundary
            self.status.value = (f'<span style="color:#b00">unexpected error: '
                                 f"{html.escape(type(exc).__name__)}: "
                                 f"{html.escape(str(exc))}</span>")
            return None
        self.image.value = frame.png
        if frame.message:
            self.status.value = (f'<span style="color:#b00">{html.escape(frame.message)}'
                                 "</span>")
        elif frame.warning:
            self.status.value = (f'<span style="color:#b60">run completed; '
                                 f"{html.escape(frame.warning)}</span>")
        else:
            n = len(frame.outcome.result.t)
            self.status.value = f"<span style='color:#060'>run completed ({n} samples)</span>"
        self.table.value = frame.table_html
        self.last_frame = frame
        return frame

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)

    def _ipython_display_(self):
        from IPython.display import display

        display(self.widget)


def control_panel(scenario: Scenario | str, followers: str | Sequence[str] | None = None,
                  **kwargs: Any) -> ControlPanel:
    """Build a :class:`ControlPanel` (display it by making it a cell's last value).

    Parameters
    ----------
    scenario : Scenario or str
        The scenario (or a built-in name) the panel starts from.
    followers : str, sequence of str or None
        The followers the panel acts on (see :func:`resolve_targets`).
    **kwargs
        Passed to :class:`ControlPanel` (``dpi``, ``figsize`` in inches).
    """
    return ControlPanel(scenario, followers, **kwargs)


def control_tabs(scenarios: Mapping[str, Scenario | str], followers=None, **kwargs: Any):
    """One :class:`ControlPanel` per scenario in an ``ipywidgets.Tab`` (titles: the keys).

    ``followers`` applies to every scenario. The panels are built at once; each
    keeps its own figure. Returns the ``Tab``; its ``panels`` attribute holds the
    :class:`ControlPanel` objects.

    Parameters
    ----------
    scenarios : mapping
        ``{tab title: scenario or built-in name}``.
    followers : str, sequence of str or None
        The followers every panel acts on (see :func:`resolve_targets`).
    **kwargs
        Passed to :class:`ControlPanel` (``dpi``, ``figsize`` in inches).
    """
    import ipywidgets as W

    panels = [ControlPanel(sc, followers, **kwargs) for sc in scenarios.values()]
    tab = W.Tab(children=[p.widget for p in panels])
    for i, title in enumerate(scenarios):
        tab.set_title(i, str(title))
    tab.panels = panels
    return tab


