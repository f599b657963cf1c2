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
  (raises :class:`ValueError` subclasses on invalid values): each control's
  :class:`Binding` objects say where its value goes in the scenario dictionary
  (:func:`apply_values`);
* :func:`panel_spec` -- the same controls and bindings as JSON data, which the
  book's live panels (JavaScript, no kernel) read: one parameter model for both
  front ends;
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
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from ..controllers import PID, Backstepping, IntegralSlidingMode
from ..errors import ParameterError, ResolutionWarning, SimulationDiverged, check_finite
from ..metrics import DEFAULT_TOLERANCE, follower_metrics
from ..motions import ConstantMotion, PiecewiseMotion, SPathMotion, TrackedPath
from ..resolution import unstable_sampled_message
from ..scenario import Scenario, load_scenario
from .display import METRIC_COLUMNS, format_number

__all__ = [
    "CONTROL_HELP",
    "control_help",
    "Control",
    "Binding",
    "BINDING_OPS",
    "apply_values",
    "panel_spec",
    "PanelOutcome",
    "panel_controls",
    "thesis_values",
    "build_scenario",
    "run_values",
    "resolve_targets",
    "metrics_rows",
    "metrics_html",
    "QP_PAIRS",
    "ValidRange",
    "VALID_RANGES",
    "slider_bounds",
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
    bindings : tuple of Binding
        Where the control's value goes in the scenario's dictionary (the TOML/JSON
        schema of :meth:`Scenario.to_dict`), and how: the one mapping that both
        :func:`build_scenario` and the book's live panels (:func:`panel_spec`) apply.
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
    bindings: tuple[Binding, ...] = ()

    def with_bindings(self, *bindings: Binding) -> Control:
        """A copy that writes its value through ``bindings``."""
        return replace(self, bindings=tuple(bindings))


#: How a :class:`Binding` turns a control's value ``v`` into the value at its path, given
#: the value ``b`` found there in the scenario and the control's own value ``v0``.
BINDING_OPS: dict[str, str] = {
    "set": "v",
    "radians": "v * pi / 180",
    "shift": "b + (v - v0)",
    "shift_radians": "b + (v - v0) * pi / 180",
    "scale": "b * v",
    "numerator": "integer before the '/' of v ('3/5' -> 3)",
    "denominator": "integer after the '/' of v ('3/5' -> 5)",
}


@dataclass(frozen=True)
class Binding:
    """One place a control writes to: a path into the scenario dictionary and an operation.

    ``path`` holds dictionary keys (str) and list indices (int), e.g.
    ``("followers", 0, "controller", "lambda")``; ``op`` is a key of
    :data:`BINDING_OPS`.
    """

    path: tuple[str | int, ...]
    op: str = "set"

    def __post_init__(self) -> None:
        if not isinstance(self.op, str) or self.op not in BINDING_OPS:  # a list: unhashable
            raise ParameterError(f"binding op must be one of {', '.join(BINDING_OPS)}, "
                                 f"got {self.op!r}")

    def to_dict(self) -> dict:
        """``{"path": [...], "op": ...}`` (JSON)."""
        return {"path": list(self.path), "op": self.op}


@dataclass(frozen=True)
class ValidRange:
    """The values a panel key may take: what the scenario's validators accept for it.

    ``low``/``high`` are the bounds (``None``: unbounded), ``low_open``/``high_open``
    whether the bound itself is refused (``sigma_d > 0``: ``low=0, low_open=True``).
    """

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def contains(self, value: float) -> bool:
        """``value`` is inside the range (a finite number: the validators refuse NaN and
        infinities, whatever the bounds)."""
        if not math.isfinite(value):
            return False
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            return False
        return not (self.high is not None
                    and (value > self.high or (self.high_open and value == self.high)))

    def describe(self) -> str:
        """``"> 0"``, ``">= 0"``, ``"any finite number"``, ... (for messages)."""
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {self.high:g}")
        return " and ".join(parts) or "any finite number"

    def to_dict(self) -> dict:
        """JSON: ``{"low", "high", "low_open", "high_open"}`` (``null`` when unbounded)."""
        return {"low": self.low, "high": self.high, "low_open": self.low_open,
                "high_open": self.high_open}


_POSITIVE = ValidRange(0.0, None, True)
_NONNEGATIVE = ValidRange(0.0)
_FINITE = ValidRange()

#: Valid range of each panel value: the rule the scenario's validators (controllers,
#: motions, scenario) apply to the field the key writes to. Every slider's ends and step
#: come from here (:func:`slider_bounds`); tests/test_panel_ranges.py checks each entry
#: against Python's validators and the browser engine's at and beyond its bounds.
VALID_RANGES: dict[str, ValidRange] = {
    # controllers.IntegralSlidingMode / PID / Backstepping
    "lambda": _POSITIVE, "k": _POSITIVE, "epsilon": _NONNEGATIVE,
    "kp": _NONNEGATIVE, "ki": _NONNEGATIVE, "kd": _NONNEGATIVE,
    "k1": _POSITIVE, "k2": _POSITIVE, "k3": _POSITIVE,
    # the follower's formation: sigma_d > 0 (controllers._pair), phi_d any angle
    "sigma_d": _POSITIVE, "phi_d_deg": _FINITE,
    # motions: speeds and turn rates any number, periods and sizes > 0
    "v": _FINITE, "omega": _FINITE, "omega_scale": _FINITE, "omega_amplitude": _FINITE,
    "period": _POSITIVE, "size": _POSITIVE, "radius": _POSITIVE, "speed": _POSITIVE,
    # the initial pose
    "x0": _FINITE, "y0": _FINITE, "theta0_deg": _FINITE,
    # chapter 5's realism explorer: limits (> 0), sampling delay in periods, bias, c_model
    "v_max": _POSITIVE, "omega_max": _POSITIVE, "delay_periods": _NONNEGATIVE,
    "noise_mm": _NONNEGATIVE,
    "omega_bias": _FINITE, "c_model": _POSITIVE,
    # chapter 5's safety explorer: the filter's distance (> 0), its rate on a log scale
    # (alpha = 10 ** log10_alpha > 0 for any value), the run's duration
    "d_safe": _POSITIVE, "log10_alpha": _FINITE, "duration": _POSITIVE,
    # chapter 5's scale explorer: the number of followers (at least 1), the leader's turn
    "n": ValidRange(1.0), "turn": _FINITE,
    # the chapter-1 drive and chapter-2 geometry widgets: the front-point offset c > 0 (at
    # c = 0 the front point is the axle centre and det F = c / sigma = 0), a segment's
    # duration T >= 0, the leader's heading any angle
    "c": _POSITIVE, "T": _NONNEGATIVE, "heading_deg": _FINITE,
    # chapter 3's scalar sliding-mode panel: the disturbance amplitude D >= 0 and the rate
    # 10 ** log10_rate between 1 and 100000 Hz (simulate_scalar_smc)
    "disturbance": _NONNEGATIVE, "log10_rate": ValidRange(0.0, 5.0),
    # chapter 5's tuning explorer: the effort weight w = 10 ** log10_weight > 0 for any
    # value, the optimiser's seed a whole number >= 0
    "log10_weight": _FINITE, "seed": ValidRange(0.0),
    # chapter 5's fair-comparison explorer: every spread times scale >= 0
    # (precomputed.scaled_uncertainty)
    "scale": _NONNEGATIVE,
}


def slider_bounds(key: str, lo: float, hi: float, step: float, value: float
                  ) -> tuple[float, float]:
    """A slider's ends: the wished ``[lo, hi]`` cut to :data:`VALID_RANGES` ``[key]``.

    An open bound is replaced by the first step inside it (``sigma_d``: ``0`` becomes
    ``step``), so both ends of the slider are values the validators accept; the range is
    widened to hold ``value``, the scenario's own value, which is valid by construction.
    """
    rng = VALID_RANGES.get(key) if isinstance(key, str) else None
    lo, hi, step, value = (check_finite(n, x) for n, x in  # a NaN end came back as the end
                           (("lo", lo), ("hi", hi), ("step", step), ("value", value)))
    if rng is None:
        raise ParameterError(f"no valid range for panel key {key!r}; add it to VALID_RANGES")
    if rng.low is not None and lo <= rng.low:
        lo = rng.low + step if rng.low_open else rng.low
    if rng.high is not None and hi >= rng.high:
        hi = rng.high - step if rng.high_open else rng.high
    lo, hi = min(lo, value), max(hi, value)
    if not (rng.contains(lo) and rng.contains(hi)) or lo > hi:
        raise ParameterError(f"panel key {key!r}: no valid slider range in [{lo:g}, {hi:g}] "
                             f"(the value must be {rng.describe()})")
    return lo, hi


def _slider(key, label, value, lo, hi, step, unit="", group="controller") -> Control:
    value = float(value)
    lo, hi = slider_bounds(key, float(lo), float(hi), float(step), value)
    return Control(key, label, "float", value, float(lo), float(hi), float(step), (), unit, group)


def _float_value(key: str, value: Any) -> float:
    # one rule everywhere (check_finite): a bool, a string or a NaN is not a slider value
    return check_finite(key, value)


def _fraction_part(key: str, value: Any, index: int) -> int:
    try:
        parts = [int(s) for s in str(value).split("/")]
        if len(parts) != 2:
            raise ValueError
    except ValueError:
        raise ParameterError(f"{key} must look like '3/5' (odd q <= p), got {value!r}") from None
    return parts[index]


def _bound_value(control: Control, binding: Binding, value: Any, base: Any) -> Any:
    op = binding.op
    if op in ("numerator", "denominator"):
        return _fraction_part(control.key, value, 0 if op == "numerator" else 1)
    if control.kind != "float":
        if value not in control.options:
            raise ParameterError(f"{control.key} must be one of {', '.join(control.options)}, "
                                 f"got {value!r}")
        return value
    v = _float_value(control.key, value)
    if op == "set":
        return v
    if op == "radians":
        return math.radians(v)
    if op == "shift":
        return float(base) + (v - float(control.value))
    if op == "shift_radians":
        return float(base) + math.radians(v - float(control.value))
    return float(base) * v  # scale


def apply_values(data: Mapping[str, Any], controls: Sequence[Control],
                 values: Mapping[str, Any]) -> dict:
    """A copy of the scenario dictionary ``data`` with ``values`` written through the bindings.

    Controls whose key is not in ``values`` leave their paths alone; a key of ``values``
    with no control raises :class:`~formation_lib.ParameterError` naming it. Every
    binding reads its base value from ``data`` (not from an earlier binding's result).

    Parameters
    ----------
    data : mapping
        A scenario dictionary (:meth:`Scenario.to_dict`), not changed.
    controls : sequence of Control
        The panel's controls, with their bindings.
    values : mapping
        The panel's values by control key (gains, ``sigma_d`` in m, ``phi_d`` in rad, ...).
    """
    import copy

    if not isinstance(values, Mapping):  # None: "'NoneType' object is not iterable"
        raise ParameterError(f"values must be a mapping of panel values by key, got "
                             f"{values!r}"[:300])
    by_key = {c.key: c for c in controls}
    unknown = set(values) - set(by_key)
    if unknown:
        raise ParameterError(f"unknown panel value {sorted(unknown)[0]!r}; allowed: "
                             f"{', '.join(sorted(by_key))}")
    out = copy.deepcopy(dict(data))
    for key, value in values.items():
        control = by_key[key]
        for binding in control.bindings:
            *head, last = binding.path
            src, dst = data, out
            try:
                for part in head:
                    src, dst = src[part], dst[part]
                base = src[last]
            except (KeyError, IndexError, TypeError):  # a binding of another scenario
                raise ParameterError(f"binding path of {key!r} must be in the scenario "
                                     f"dictionary, got {list(binding.path)}") from None
            dst[last] = _bound_value(control, binding, value, base)
    return out


def resolve_targets(scenario: Scenario, followers: str | Sequence[str] | None = None
                    ) -> tuple[str, ...]:
    """The followers a panel acts on.

    ``None``: every follower with the same controller kind as the first one.
    A controller kind (``"ism"``, ``"pid"``, ``"backstepping"``): every follower
    of that kind. A follower name, or a list of names, sharing one kind.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    followers : str, sequence of str or None
        ``None``, a controller kind, a follower's name or a list of names.
    """
    if not isinstance(scenario, Scenario):  # a name: "'str' object has no attribute ..."
        raise ParameterError(f"scenario must be a Scenario (load_scenario(name) gives one), "
                             f"got {scenario!r}"[:300])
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
        try:
            names = list(followers)
        except TypeError:  # a number
            raise ParameterError(f"followers must be a follower's name, a controller kind or "
                                 f"a list of names, got {followers!r}") from None
        for n in names:
            if not isinstance(n, str) or n not in by_name:  # a list in the list: unhashable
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
                _slider("epsilon", "ε", ctrl.epsilon, 0.0, 0.2, 0.005, "m, rad"),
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


def _bindings(sc: Scenario, names: Sequence[str], key: str) -> tuple[Binding, ...]:
    """Where control ``key`` of a panel on followers ``names`` writes in ``sc.to_dict()``."""
    index = {f.name: i for i, f in enumerate(sc.followers)}
    targets = [("followers", index[n]) for n in names]
    motion = sc.leader.motion
    if key == "qp":
        return tuple(b for t in targets for b in (Binding((*t, "controller", "q"), "numerator"),
                                                  Binding((*t, "controller", "p"),
                                                          "denominator")))
    if key == "sigma_d":
        return tuple(Binding((*t, "sigma_d")) for t in targets)
    if key == "phi_d_deg":
        return tuple(Binding((*t, "phi_d"), "radians") for t in targets)
    if key in ("x0", "y0", "theta0_deg"):
        # the first target goes to the value, the others move with it (a chain keeps its shape)
        axis, op = {"x0": (0, "shift"), "y0": (1, "shift"),
                    "theta0_deg": (2, "shift_radians")}[key]
        return tuple(Binding((*t, "pose", axis), op) for t in targets)
    if key in ("v", "omega_scale") and isinstance(motion, PiecewiseMotion):
        col, op = (1, "set") if key == "v" else (2, "scale")
        return tuple(Binding(("leader", "motion", "segments", k, col), op)
                     for k in range(len(motion.segments_)))
    if key in ("v", "omega", "omega_amplitude", "period", "size", "radius", "speed"):
        return (Binding(("leader", "motion", key)),)
    # controller parameters
    return tuple(Binding((*t, "controller", key)) for t in targets)


def panel_controls(scenario: Scenario | str, followers: str | Sequence[str] | None = None
                   ) -> tuple[Control, ...]:
    """The controls of a panel for ``scenario`` and its target ``followers``.

    Values are the scenario's own (for the built-in chapter-4 scenarios: the
    thesis' gains and conditions). See :func:`resolve_targets` for ``followers``.
    Each control carries its :class:`Binding` objects: where its value goes in the
    scenario's dictionary.

    Parameters
    ----------
    scenario : Scenario or str
        The scenario (or a built-in name) the panel starts from.
    followers : str, sequence of str or None
        The followers the panel acts on (see :func:`resolve_targets`).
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
    return tuple(c.with_bindings(*_bindings(sc, names, c.key)) for c in out)


def panel_spec(scenario: Scenario | str, followers: str | Sequence[str] | None = None
               ) -> dict[str, Any]:
    """A panel's parameter model as plain JSON data, free of any user interface.

    The book's live panels (``book/_static/live/panel.mjs``) build their sliders
    from it and apply it exactly as :func:`build_scenario` does: for each control
    at value ``v`` and each of its bindings, the value at ``path`` in the scenario
    dictionary (base value ``b``) becomes :data:`BINDING_OPS` ``[op]``.

    Parameters
    ----------
    scenario : Scenario or str
        The scenario (or a built-in name) the panel starts from.
    followers : str, sequence of str or None
        The followers the panel acts on (see :func:`resolve_targets`).

    Returns
    -------
    dict
        ``{"scenario": name, "targets": [follower, ...], "controller": kind,
        "ops": BINDING_OPS, "controls": [{"key", "label", "kind" ("float" or
        "choice"), "value", "min", "max", "step", "valid", "options", "unit", "help" (one
        line: what the value means), "group",
        "bindings": [{"path": [...], "op": ...}]}]}``; ``valid`` is the control's
        :data:`VALID_RANGES` entry (:meth:`ValidRange.to_dict`), inside which ``min``
        and ``max`` lie.
    """
    sc = load_scenario(scenario)
    names = resolve_targets(sc, followers)
    controls = []
    kind = sc.follower(names[0]).controller.spec_kind
    for c in panel_controls(sc, names):
        d = {"key": c.key, "label": c.label, "kind": c.kind, "value": c.value, "unit": c.unit,
             "help": control_help(c.key, kind), "group": c.group,
             "bindings": [b.to_dict() for b in c.bindings]}
        if c.kind == "float":
            d.update(min=c.min, max=c.max, step=c.step, valid=VALID_RANGES[c.key].to_dict())
        else:
            d["options"] = list(c.options)
        controls.append(d)
    return {"scenario": sc.name, "targets": list(names),
            "controller": sc.follower(names[0]).controller.spec_kind,
            "ops": dict(BINDING_OPS), "controls": controls}


#: One line per control, printed beside it in the book's panels (what the value means and
#: what changing it does); a key with a table depends on the controller kind.
CONTROL_HELP: dict[str, str | dict[str, str]] = {
    "lambda": "slope of the sliding surface: how fast the error decays once on it",
    "k": "switching gain: how hard the law drives S back to the boundary layer",
    "epsilon": "boundary-layer width of sat(S/ε); 0 is the discontinuous sgn (chattering)",
    "qp": "exponent r = q/p of the surface: 1 integral sliding mode, < 1 terminal (finite time)",
    "gain_matrix": "printed: K = [[k, 0], [k, 0]] as after (3.18), no switching on the "
                   "bearing; diagonal: K = k I",
    "kp": "proportional gain on the front-point error",
    "ki": "integral gain: removes a steady offset",
    "kd": "derivative gain (dimensionless), through a filter of time constant τ",
    "variant": {
        "pid": "corrected: the stable law; printed: (3.33)-(3.34), diverges; structural: "
               "printed, signs flipped",
        "backstepping": "printed keeps sin(φ_d + α) in ω of (3.40); corrected uses cos, "
                        "which (3.41) needs",
    },
    "k1": "gain on the longitudinal error x_fe",
    "k2": "gain on the lateral error y_fe",
    "k3": "gain on the heading error θ_fe",
    "sigma_d": "desired separation from the leader's front point",
    "phi_d_deg": "desired bearing in the leader's frame (degrees; the scenario holds radians)",
    "x0": "initial x of the (first) follower; the others move with it",
    "y0": "initial y of the (first) follower; the others move with it",
    "theta0_deg": "initial heading of the (first) follower, in degrees",
    "v": "the leader's speed",
    "omega": "the leader's turn rate (0: a straight line)",
    "omega_scale": "factor on every turn rate of the leader's piecewise motion",
    "omega_amplitude": "peak turn rate of the leader's S path",
    "period": "period of the leader's path",
    "size": "size of the figure eight the leader tracks",
    "radius": "radius of the circle the leader tracks",
    "speed": "speed along the path the leader tracks",
}


def control_help(key: str, controller: str) -> str:
    """The one-line meaning of panel control ``key`` (:data:`CONTROL_HELP`), or ``""``.

    Parameters
    ----------
    key : str
        The control's key (``"lambda"``, ``"variant"``, ...).
    controller : str
        The controller kind of the panel's followers (``"ism"``, ``"pid"``, ...).
    """
    if not isinstance(key, str):  # a list: unhashable
        raise ParameterError(f"key must be a panel control's key (a str), got {key!r}")
    text = CONTROL_HELP.get(key, "")
    return text.get(controller, "") if isinstance(text, dict) else text


def thesis_values(controls: Sequence[Control]) -> dict[str, Any]:
    """``{key: value}`` at the scenario's own values."""
    return {c.key: c.value for c in controls}


def build_scenario(scenario: Scenario | str, values: Mapping[str, Any],
                   followers: str | Sequence[str] | None = None) -> Scenario:
    """The scenario with the panel's ``values`` applied to the target followers.

    Keys not given keep the scenario's values. The values go through the controls'
    bindings (:func:`apply_values`), the mapping the book's live panels apply too.
    Raises a :class:`ValueError` subclass (:class:`~formation_lib.ScenarioError`,
    :class:`~formation_lib.ParameterError`) naming the offending field.

    Parameters
    ----------
    scenario : Scenario or str
        The scenario (or a built-in name) the panel starts from.
    values : mapping
        The panel's values by control key (gains, ``sigma_d`` in m, ``phi_d`` in rad, ...).
    followers : str, sequence of str or None
        The followers the panel acts on (see :func:`resolve_targets`).
    """
    from ..scenario import scenario_from_dict

    sc = load_scenario(scenario)
    names = resolve_targets(sc, followers)
    data = apply_values(sc.to_dict(), panel_controls(sc, names), values)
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
    caveat : str
        Empty, or why the run's numbers may mislead although it completed: the
        :class:`~formation_lib.errors.ResolutionWarning` it gave (``dt`` does not resolve a
        boundary layer), or
        :func:`~formation_lib.resolution.unstable_sampled_message` (a sampled layer beyond
        its limit).
    """

    scenario: Scenario | None
    result: Any
    message: str = ""
    seconds: float = 0.0
    caveat: str = ""

    @property
    def ok(self) -> bool:
        """The run completed."""
        return self.result is not None and not self.message


def run_values(scenario: Scenario | str, values: Mapping[str, Any],
               followers: str | Sequence[str] | None = None, simulate=None) -> PanelOutcome:
    """Build and simulate; invalid values and stopped runs give a message, not an exception.

    Parameters
    ----------
    scenario : Scenario or str
        The scenario (or a built-in name) the panel starts from.
    values : mapping
        The panel's values by control key (gains, ``sigma_d`` in m, ``phi_d`` in rad, ...).
    followers : str, sequence of str or None
        The followers the panel acts on (see :func:`resolve_targets`).
    simulate : callable, optional
        The simulator (default :func:`formation_lib.simulate`).
    """
    from ..simulator import simulate as _simulate

    sim = simulate or _simulate
    t0 = time.perf_counter()
    try:
        sc = build_scenario(scenario, values, followers)
    except (ValueError, TypeError, OverflowError) as exc:  # whatever a caller passes
        return PanelOutcome(None, None, f"invalid value: {exc}", time.perf_counter() - t0)
    # the panel shows a ResolutionWarning as a caveat instead of printing it
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResolutionWarning)
        try:
            result = sim(sc)
        except SimulationDiverged as exc:
            partial = exc.partial if exc.partial is not None and len(exc.partial.t) > 1 else None
            return PanelOutcome(sc, partial, f"run stopped: {exc}", time.perf_counter() - t0)
        except ValueError as exc:
            return PanelOutcome(sc, None, f"cannot simulate: {exc}", time.perf_counter() - t0)
    for w in caught:
        if not issubclass(w.category, ResolutionWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    caveats = [str(w.message) for w in caught if issubclass(w.category, ResolutionWarning)]
    # a sampled layer beyond its limit chatters by the law's own doing: no warning, a caveat
    unstable = unstable_sampled_message(sc)
    if unstable is not None:
        caveats.append(unstable)
    return PanelOutcome(sc, result, "", time.perf_counter() - t0, "; ".join(caveats))


def metrics_rows(result, tol: float = DEFAULT_TOLERANCE) -> list[tuple[str, list[float | None]]]:
    """``[(follower, [value per METRIC_COLUMNS])]`` from :func:`follower_metrics`.

    Parameters
    ----------
    result : SimulationResult
        A run (:func:`formation_lib.simulate`).
    tol : float
        Relative band (dimensionless) of the convergence time (default 0.66 %).
    """
    m = follower_metrics(result, tol)
    return [(name, [entry[a][b] for _, (a, b) in METRIC_COLUMNS]) for name, entry in m.items()]


def metrics_html(result, tol: float = DEFAULT_TOLERANCE, note: str = "") -> str:
    """The metrics table as an HTML string.

    Indices are integrated over the whole run; ``t_c`` is the convergence time
    into ``tol`` times the desired value (Table 4.1's ±0.66 %), "—" if the
    error is still outside that band at the end of the run.

    Parameters
    ----------
    result : SimulationResult
        A run (:func:`formation_lib.simulate`).
    tol : float
        Relative band (dimensionless) of the convergence time (default 0.66 %).
    note : str
        A line of HTML under the table.
    """
    if not isinstance(note, str):  # an int: "can only concatenate str"
        raise ParameterError(f"note must be a str (a line of HTML), got {note!r}")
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


