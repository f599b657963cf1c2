"""A control panel for a formation scenario: sliders in, figures and metrics out.

Every chapter-4 notebook uses the same panel::

    import formation_lib as fl
    from formation_lib.interactive import control_panel
    control_panel("line-ism")                 # all followers with the first one's controller
    control_panel("analysis-fixed", "PID")    # one follower (by name) ...
    control_panel("analysis-fixed", "ism")    # ... or every follower of a controller kind

The panel shows sliders for the targeted followers' controller gains, their
desired separation and bearing, the leader's motion and the initial pose, plus a
"reset to thesis values" button. Each change re-simulates the whole scenario and
redraws one figure (paths, velocities, errors) and a metrics table in place.

Design
------
The logic is separate from the widgets, so it is testable without a browser:

* :func:`panel_controls` -- the :class:`Control` definitions (key, label,
  range, thesis value) for a scenario and its targets;
* :func:`thesis_values` -- ``{key: value}`` at the scenario's own values;
* :func:`build_scenario` -- the scenario for a ``{key: value}`` dictionary
  (raises :class:`ValueError` subclasses on invalid values);
* :func:`run_values` -- build and simulate, never raising for invalid values
  or a diverging run: returns a :class:`PanelOutcome` with a one-line message;
* :func:`metrics_rows` / :func:`metrics_html` -- the live metrics table
  (numbers from :func:`formation_lib.metrics.follower_metrics`);
* :class:`PanelModel` -- all of the above plus one reusable
  :class:`~formation_lib.plotting.LiveFigure`; :meth:`PanelModel.evaluate`
  turns values into a :class:`PanelFrame` (PNG bytes, table HTML, message);
* :class:`ControlPanel` -- the ipywidgets front end of a :class:`PanelModel`
  (:func:`control_panel` builds one; :func:`control_tabs` one tab per scenario).

Shared by the chapter-4 notebooks (what the panel's numbers mean, stated once):

* :func:`convergence_summary` -- per follower: convergence times of the errors
  and of the velocities to the formation velocity, peaks, residuals, chattering;
* :func:`scenario_markdown` -- a scenario's conditions and the notes on the
  choices made where the thesis is silent, as Markdown;
* :func:`claims_html` -- a table "the thesis says / we measure / verdict".

Keys of the value dictionary (angles in the panel are in degrees):

* ISM: ``lambda``, ``k``, ``epsilon``, ``qp`` (``"q/p"``, odd pairs), ``gain_matrix``;
* PID: ``kp``, ``ki``, ``kd``, ``variant``; backstepping: ``k1``, ``k2``, ``k3``,
  ``variant``;
* formation: ``sigma_d`` (m), ``phi_d_deg``;
* leader, by motion kind: constant ``v``, ``omega``; piecewise ``v`` (every
  segment) and ``omega_scale`` (multiplies every segment's omega); S path ``v``,
  ``omega_amplitude``, ``period``; tracked figure-eight ``size``, ``period``;
  tracked circle ``radius``, ``speed``; tracked line ``speed``;
* initial pose of the first target follower: ``x0``, ``y0`` (m), ``theta0_deg``;
  the other targets move by the same displacement (a chain keeps its shape).

Why a PNG in an ``ipywidgets.Image``: the figure is drawn on an Agg canvas that
is never shown by pyplot, rendered to PNG and assigned to ``Image.value``. The
browser swaps the picture in one step (no flicker, no figure pile-up, no
``clear_output``), it needs no ipympl, it works in Voila, and the last image
is part of the saved widget state. A matplotlib figure inside an
``ipywidgets.Output`` must be cleared and re-displayed at every change, which
flickers and accumulates figures when pyplot's state is involved.

Updates run on slider release (``continuous_update=False``); dropdowns and the
reset button trigger one update each.
"""

from __future__ import annotations

import html
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..controllers import PID, Backstepping, IntegralSlidingMode
from ..errors import ParameterError, SimulationDiverged, check_finite
from ..metrics import DEFAULT_TOLERANCE, follower_metrics
from ..motions import ConstantMotion, PiecewiseMotion, SPathMotion, TrackedPath
from ..scenario import Scenario, load_scenario
from .display import METRIC_COLUMNS, format_number

__all__ = [
    "Control",
    "PanelOutcome",
    "panel_controls",
    "thesis_values",
    "build_scenario",
    "run_values",
    "resolve_targets",
    "metrics_rows",
    "metrics_html",
    "QP_PAIRS",
]

#: The odd exponent pairs ``q/p <= 1`` offered for the ISM (``1/1`` is the thesis' ISM).
QP_PAIRS: tuple[str, ...] = ("1/1", "7/9", "5/7", "3/5", "1/3")


@dataclass(frozen=True)
class Control:
    """One control of the panel.

    Attributes
    ----------
    key : str
        Key in the value dictionary (see the module docstring).
    label : str
        Short label shown beside the widget.
    kind : {"float", "choice"}
        A slider or a dropdown.
    value : float or str
        The scenario's (thesis') value.
    min, max, step : float
        Slider range and step (``kind == "float"``).
    options : tuple of str
        Dropdown options (``kind == "choice"``).
    unit : str
        Unit shown in the tooltip.
    group : str
        ``"controller"``, ``"formation"``, ``"leader"`` or ``"initial pose"``.
    """

    key: str
    label: str
    kind: str
    value: Any
    min: float = 0.0
    max: float = 1.0
    step: float = 0.1
    options: tuple[str, ...] = ()
    unit: str = ""
    group: str = "controller"


def _slider(key, label, value, lo, hi, step, unit="", group="controller") -> Control:
    value = float(value)
    lo, hi = min(lo, value), max(hi, value)
    return Control(key, label, "float", value, float(lo), float(hi), float(step), (), unit, group)


def resolve_targets(scenario: Scenario, followers: str | Sequence[str] | None = None
                    ) -> tuple[str, ...]:
    """The followers a panel acts on.

    ``None``: every follower with the same controller kind as the first one.
    A controller kind (``"ism"``, ``"pid"``, ``"backstepping"``): every follower
    of that kind. A follower name, or a list of names, sharing one kind.
    """
    by_name = {f.name: f for f in scenario.followers}
    if followers is None:
        kind = scenario.followers[0].controller.spec_kind
        names = [f.name for f in scenario.followers if f.controller.spec_kind == kind]
    elif isinstance(followers, str):
        kinds = {f.controller.spec_kind for f in scenario.followers}
        if followers in by_name:
            names = [followers]
        elif followers in kinds:
            names = [f.name for f in scenario.followers if f.controller.spec_kind == followers]
        else:
            raise ParameterError(f"followers must be a follower ({', '.join(by_name)}) or a "
                                 f"controller kind ({', '.join(sorted(kinds))}), "
                                 f"got {followers!r}")
    else:
        names = list(followers)
        for n in names:
            if n not in by_name:
                raise ParameterError(f"followers: no follower named {n!r}; followers: "
                                     f"{', '.join(by_name)}")
        if not names:
            raise ParameterError("followers must name at least one follower")
    kinds = {by_name[n].controller.spec_kind for n in names}
    if len(kinds) != 1:
        raise ParameterError(f"followers must share one controller kind, got {sorted(kinds)}")
    return tuple(names)


def _controller_controls(ctrl) -> list[Control]:
    if isinstance(ctrl, IntegralSlidingMode):
        qp = f"{ctrl.q}/{ctrl.p}"
        return [_slider("lambda", "λ", ctrl.lam, 0.1, 10.0, 0.1, "1/s"),
                _slider("k", "k", ctrl.k, 0.5, 25.0, 0.5, "m/s, rad/s"),
                _slider("epsilon", "ε", ctrl.epsilon, 0.0, 0.2, 0.005),
                Control("qp", "q/p", "choice", qp,
                        options=QP_PAIRS if qp in QP_PAIRS else (qp,) + QP_PAIRS),
                Control("gain_matrix", "gain matrix", "choice", ctrl.gain_matrix,
                        options=("diagonal", "printed"))]
    if isinstance(ctrl, PID):
        return [_slider("kp", "kp", ctrl.kp, 0.0, 10.0, 0.1, "1/s"),
                _slider("ki", "ki", ctrl.ki, 0.0, 20.0, 0.1, "1/s²"),
                _slider("kd", "kd", ctrl.kd, 0.0, 2.0, 0.01),
                Control("variant", "variant", "choice", ctrl.variant,
                        options=("corrected", "printed", "structural"))]
    if isinstance(ctrl, Backstepping):
        return [_slider("k1", "k1", ctrl.k1, 0.5, 30.0, 0.5, "1/s"),
                _slider("k2", "k2", ctrl.k2, 0.1, 10.0, 0.1, "1/s"),
                _slider("k3", "k3", ctrl.k3, 0.1, 10.0, 0.1, "m/(s rad)"),
                Control("variant", "variant", "choice", ctrl.variant,
                        options=("corrected", "printed"))]
    raise ParameterError(f"no panel controls for controller {type(ctrl).__name__}")


def _leader_controls(motion) -> list[Control]:
    g = "leader"
    if isinstance(motion, ConstantMotion):
        return [_slider("v", "leader v", motion.v, 0.0, 4.0, 0.1, "m/s", g),
                _slider("omega", "leader ω", motion.omega, -2.0, 2.0, 0.05, "rad/s", g)]
    if isinstance(motion, PiecewiseMotion):
        v = float(motion.segments()[0, 1])
        return [_slider("v", "leader v", v, 0.0, 4.0, 0.1, "m/s", g),
                _slider("omega_scale", "ω ×", 1.0, -2.0, 2.0, 0.05, "", g)]
    if isinstance(motion, SPathMotion):
        return [_slider("v", "leader v", motion.v, 0.0, 4.0, 0.1, "m/s", g),
                _slider("omega_amplitude", "ω amplitude", motion.omega_amplitude, -2.0, 2.0,
                        0.05, "rad/s", g),
                _slider("period", "period", motion.period, 1.0, 30.0, 0.5, "s", g)]
    if isinstance(motion, TrackedPath):
        if motion.path == "figure_eight":
            return [_slider("size", "path size", motion.size, 0.5, 10.0, 0.25, "m", g),
                    _slider("period", "period", motion.period, 5.0, 60.0, 1.0, "s", g)]
        if motion.path == "circle":
            return [_slider("radius", "radius", motion.radius, 0.5, 10.0, 0.25, "m", g),
                    _slider("speed", "speed", motion.speed, 0.1, 4.0, 0.1, "m/s", g)]
        return [_slider("speed", "speed", motion.speed, 0.1, 4.0, 0.1, "m/s", g)]
    return []


def panel_controls(scenario: Scenario | str, followers: str | Sequence[str] | None = None
                   ) -> tuple[Control, ...]:
    """The controls of a panel for ``scenario`` and its target ``followers``.

    Values are the scenario's own (for the built-in chapter-4 scenarios: the
    thesis' gains and conditions). See :func:`resolve_targets` for ``followers``.
    """
    sc = load_scenario(scenario)
    names = resolve_targets(sc, followers)
    first = sc.follower(names[0])
    out = _controller_controls(first.controller)
    out += [_slider("sigma_d", "σ_d", first.sigma_d, 0.0, max(3.0, 2 * first.sigma_d), 0.05,
                    "m", "formation"),
            _slider("phi_d_deg", "φ_d (°)", round(math.degrees(first.phi_d), 6), 0.0, 360.0,
                    5.0, "deg", "formation")]
    out += _leader_controls(sc.leader.motion)
    x, y, th = first.pose
    out += [_slider("x0", "x₀", x, x - 3.0, x + 3.0, 0.05, "m", "initial pose"),
            _slider("y0", "y₀", y, y - 3.0, y + 3.0, 0.05, "m", "initial pose"),
            _slider("theta0_deg", "θ₀ (°)", round(math.degrees(th), 6), -180.0, 180.0, 5.0,
                    "deg", "initial pose")]
    return tuple(out)


def thesis_values(controls: Sequence[Control]) -> dict[str, Any]:
    """``{key: value}`` at the scenario's own values."""
    return {c.key: c.value for c in controls}


def _qp(value: str) -> tuple[int, int]:
    try:
        q, p = (int(s) for s in str(value).split("/"))
    except ValueError:
        raise ParameterError(f"qp must look like '3/5' (odd q <= p), got {value!r}") from None
    return q, p


def _motion_spec(motion, values: Mapping[str, Any]) -> dict:
    spec = motion.spec()
    if isinstance(motion, ConstantMotion):
        for key in ("v", "omega"):
            if key in values:
                spec[key] = check_finite(key, values[key])
    elif isinstance(motion, PiecewiseMotion):
        segs = [list(r) for r in motion.segments_]
        v = values.get("v")
        scale = check_finite("omega_scale", values.get("omega_scale", 1.0))
        v = None if v is None else check_finite("v", v)
        spec["segments"] = [[t0, v if v is not None else vv, w * scale]
                            for t0, vv, w in segs]
    else:
        for key in ("v", "omega_amplitude", "period", "size", "radius", "speed"):
            if key in values and key in spec:
                spec[key] = check_finite(key, values[key])
    return spec


def _controller_spec(ctrl, values: Mapping[str, Any]) -> dict:
    spec = ctrl.spec()
    keys = {"ism": ("lambda", "k", "epsilon", "gain_matrix"),
            "pid": ("kp", "ki", "kd", "variant"),
            "backstepping": ("k1", "k2", "k3", "variant")}[ctrl.spec_kind]
    for key in keys:
        if key in values:
            v = values[key]
            spec[key] = v if isinstance(v, str) else check_finite(key, v)
    if ctrl.spec_kind == "ism" and "qp" in values:
        spec["q"], spec["p"] = _qp(values["qp"])
    return spec


def build_scenario(scenario: Scenario | str, values: Mapping[str, Any],
                   followers: str | Sequence[str] | None = None) -> Scenario:
    """The scenario with the panel's ``values`` applied to the target followers.

    Keys not given keep the scenario's values. Raises a :class:`ValueError`
    subclass (:class:`~formation_lib.ScenarioError`,
    :class:`~formation_lib.ParameterError`) naming the offending field.
    """
    sc = load_scenario(scenario)
    names = resolve_targets(sc, followers)
    known = {c.key for c in panel_controls(sc, names)}
    unknown = set(values) - known
    if unknown:
        raise ParameterError(f"unknown panel value {sorted(unknown)[0]!r}; allowed: "
                             f"{', '.join(sorted(known))}")
    data = sc.to_dict()
    data["leader"]["motion"] = _motion_spec(sc.leader.motion, values)
    first = sc.follower(names[0])
    x0, y0, th0 = first.pose
    dx = check_finite("x0", values.get("x0", x0)) - x0
    dy = check_finite("y0", values.get("y0", y0)) - y0
    dth = (math.radians(check_finite("theta0_deg", values["theta0_deg"])) - th0
           if "theta0_deg" in values else 0.0)
    for f in data["followers"]:
        if f["name"] not in names:
            continue
        src = sc.follower(f["name"])
        f["controller"] = _controller_spec(src.controller, values)
        if "sigma_d" in values:
            f["sigma_d"] = check_finite("sigma_d", values["sigma_d"])
        if "phi_d_deg" in values:
            f["phi_d"] = math.radians(check_finite("phi_d_deg", values["phi_d_deg"]))
        x, y, th = src.pose
        f["pose"] = [x + dx, y + dy, th + dth]
    from ..scenario import scenario_from_dict

    return scenario_from_dict(data, source=sc.source)


@dataclass
class PanelOutcome:
    """What a panel shows for one set of values.

    Attributes
    ----------
    scenario : Scenario or None
        The scenario built from the values (``None`` if they were invalid).
    result : SimulationResult or None
        The run, or the valid part of a stopped run, or ``None``.
    message : str
        Empty if the run completed, else one line saying what went wrong.
    seconds : float
        Wall time of build plus simulation (s).
    """

    scenario: Scenario | None
    result: Any
    message: str = ""
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        """The run completed."""
        return self.result is not None and not self.message


def run_values(scenario: Scenario | str, values: Mapping[str, Any],
               followers: str | Sequence[str] | None = None, simulate=None) -> PanelOutcome:
    """Build and simulate; invalid values and stopped runs give a message, not an exception."""
    from ..simulator import simulate as _simulate

    sim = simulate or _simulate
    t0 = time.perf_counter()
    try:
        sc = build_scenario(scenario, values, followers)
    except (ValueError, TypeError, OverflowError) as exc:  # whatever a caller passes
        return PanelOutcome(None, None, f"invalid value: {exc}", time.perf_counter() - t0)
    try:
        result = sim(sc)
    except SimulationDiverged as exc:
        partial = exc.partial if exc.partial is not None and len(exc.partial.t) > 1 else None
        return PanelOutcome(sc, partial, f"run stopped: {exc}", time.perf_counter() - t0)
    except ValueError as exc:
        return PanelOutcome(sc, None, f"cannot simulate: {exc}", time.perf_counter() - t0)
    return PanelOutcome(sc, result, "", time.perf_counter() - t0)


def metrics_rows(result, tol: float = DEFAULT_TOLERANCE) -> list[tuple[str, list[float | None]]]:
    """``[(follower, [value per METRIC_COLUMNS])]`` from :func:`follower_metrics`."""
    m = follower_metrics(result, tol)
    return [(name, [entry[a][b] for _, (a, b) in METRIC_COLUMNS]) for name, entry in m.items()]


def metrics_html(result, tol: float = DEFAULT_TOLERANCE, note: str = "") -> str:
    """The metrics table as an HTML string.

    Indices are integrated over the whole run; ``t_c`` is the convergence time
    into ``tol`` times the desired value (Table 4.1's ±0.66 %), "—" if the
    error is still outside that band at the end of the run.
    """
    head = "".join(f"<th>{html.escape(h)}</th>" for h, _ in METRIC_COLUMNS)
    body = []
    for name, vals in metrics_rows(result, tol):
        cells = "".join(f"<td>{format_number(v)}</td>" for v in vals)
        body.append(f"<tr><th>{html.escape(name)}</th>{cells}</tr>")
    cap = (f"Errors over 0–{result.t[-1]:.4g} s; t_c: time after which |e| stays within "
           f"{100 * tol:.3g} % of the desired value (— : not within the run).")
    if note:
        cap += " " + note
    style = ("border-collapse:collapse;font-size:11px;font-family:monospace;"
             "text-align:right")
    return (f'<table class="fl-metrics" style="{style}"><caption style="caption-side:bottom;'
            f'text-align:left;font-size:11px">{html.escape(cap)}</caption>'
            f"<thead><tr><th>follower</th>{head}</tr></thead><tbody>{''.join(body)}</tbody>"
            "</table>")


