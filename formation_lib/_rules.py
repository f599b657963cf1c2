"""The scenario schema's rules as data: one table for the Python validators and the engine.

Every table of a scenario file (the top level, ``[sampling]``, a follower, a controller
of each kind, a leader motion of each kind, the realism tables) is described here by its
keys, its required keys and one rule per field. The validators of
:mod:`~formation_lib.scenario`, :mod:`~formation_lib.controllers`,
:mod:`~formation_lib.motions` and :mod:`~formation_lib.realism` check fields through
:func:`check`, and :mod:`formation_lib.schema` exports the same tables (with the
defaults of the dataclasses) to the book's in-browser engine, which validates with
them (``book/_static/live/engine/scenario.gen.mjs``, written by ``make js``). A range
or a message changed here changes in both.

A field rule is a tuple ``(check, unit)`` or ``(check, unit, allowed)``:

``"finite"``, ``"positive"``, ``"nonnegative"``
    A finite number; ``> 0``; ``>= 0`` (``unit`` is printed after the bound).
``"odd"``
    A positive odd integer, at most ``2**53`` (``q/p`` must stay exact in float64).
``"count"``
    An integer ``>= 0`` (a seed).
``"bool"``
    ``true`` or ``false``.
``"choice"``, ``"word"``
    One of ``allowed``, printed with quotes (``"choice"``) or without (``"word"``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["MESSAGES", "BOUNDS", "TOP", "SAMPLING", "LEADER", "FOLLOWER", "CONTROLLERS",
           "CONTROLLER_ALIASES", "MOTIONS", "REALISM", "MAX_EXACT_INTEGER", "check",
           "number_message", "column_value", "fill_row"]

#: Largest integer float64 holds exactly (and JavaScript's Number.MAX_SAFE_INTEGER + 1).
MAX_EXACT_INTEGER = 2 ** 53

#: Message templates; ``{where}`` is the field's path, ``{got}`` Python's repr of the value.
MESSAGES = {
    "number": "{where} must be a number, got {got}",
    "finite": "{where} must be finite, got {got}",
    "bound": "{where} must be {op} {low}{unit}, got {got}",
    "odd": "{where} must be a positive odd integer, got {got}",
    "odd_max": "{where} must be at most 2^53 = {max}, got {got}",
    "count": "{where} must be an integer >= 0, got {got}",
    "bool": "{where} must be true or false, got {got}",
    "choice": "{where} must be one of {allowed}, got {got}",
    "missing": "{where}{key} is missing",
    "unknown": "{where}{key}: unknown key{hint}; allowed: {allowed}",
    "unknown_for_kind": "{where}: unknown key {key} for kind {kind}; allowed: {allowed}",
    "not_table": "{where} must be a table, got {got}",
    "kind_missing": "{where}.kind is missing; allowed: {allowed}",
    "kind": "{where}.kind must be one of {allowed}, got {got}",
    "ratio": "{where}q/p must be <= 1 (q <= p), got q={q}, p={p}",
    "wheel": "{where}: wheel limits need wheel_radius, track and wheel_speed_max together, "
             "got only {given}",
    "center": "{where}.center must be [x, y], got {got}",
    # the scenario's own tables and cross-field rules (numbers arrive formatted as Python's
    # format(x, "g"); {got} is a repr)
    "scenario": "a scenario must be a table, got {got}",
    "name": "name must be a non-empty string, got {got}",
    "control": "{where} must not contain control characters, got {got}",
    "robot_name": "{where} must be a non-empty string without commas, got {got}",
    "pose": "{where} must be a list [x, y, theta], got {got}",
    "pose_length": "{where} must have 3 entries [x, y, theta], got {n}",
    "dt": "dt must be <= duration ({duration} s), got {got}",
    "max_steps": "duration/dt must be <= {max} steps, got {steps} (duration {duration} s, "
                 "dt {dt} s)",
    "whole_steps": "duration must be a whole number of steps dt: duration {duration} s / dt "
                   "{dt} s = {steps} steps (the run would end at {ceil} s or {floor} s)",
    "record_every": "record_every must be an integer >= 1, got {got}",
    "unresolved_layer": "the ISM boundary layer of {names} is not resolved by dt = {dt} s: "
                        "(k / epsilon) dt = {ratio} exceeds RK4's stability limit {limit}, so "
                        "the run chatters numerically and its numbers depend on dt; use dt <= "
                        "{largest_dt} s or a wider epsilon (>= k dt / {limit})",
    "unstable_sampled_layer": "the ISM boundary layer of {names} is unstable at {rate} Hz with "
                              "{delay} period(s) of delay: a = T k / epsilon = {ratio} is at "
                              "least the sampled layer's limit 2 sin(pi / (4 n + 2)) = {limit}, "
                              "so each sample throws S across the layer and the control "
                              "chatters (section 5.1); sample above {lowest_rate} Hz or widen "
                              "epsilon (> T k / {limit})",
    "sigma_d_min": "{where}sigma_d must be > sigma_min = {sigma_min} m (the separation at "
                   "which a run stops as singular), got {got}",
    "record_steps": "record_every must be <= the number of steps ({n} = duration / dt), got "
                    "{got}: a single sample would make every error index 0",
    "description": "description must be a string, got {got}",
    "sampling": "sampling must be a table like {{ rate = 50.0 }}, got {got}",
    "rate_low": "sampling.rate must be >= 1/duration = {inverse} Hz (at least one control "
                "period per run), got {got}",
    "rate_high": "sampling.rate must be <= 1/dt = {inverse} Hz, got {got}",
    "rate_steps": "sampling.rate must make 1/(rate dt) a whole number of steps (dt = {dt} s), "
                  "got {got} ({steps} steps)",
    "delay": "sampling.delay must be a whole number (<= 1000) of control periods of "
             "{period} s, got {got}",
    "noise": "noise needs sampled-data control: add [sampling] rate = ... (noise is drawn "
             "once per control sample)",
    "array": "{where} must be an array of tables ([[{where}]]), got {got}",
    "obstacles_max": "obstacles: at most {max} allowed, got {n}",
    "nested": "{where} is nested too deeply: at most {max} levels of tables or arrays",
    "leader": "leader must be a table with pose and motion, got {got}",
    "name_twice": "{where}name {name} is used twice (or is the reserved name {leader})",
    "leader_name": "{where}leader must be a robot name, got {got}",
    "no_leader": "followers[{n}].leader {name} does not exist; robots: {robots}",
    "cycle": "followers[{n}].leader: cycle of leaders {loop}; every chain must end at {leader}",
}

#: The bound of each numeric check: (lower bound, bound excluded); None: any finite number.
BOUNDS: dict[str, tuple[float, bool] | None] = {
    "finite": None, "positive": (0.0, True), "nonnegative": (0.0, False),
}

Rule = tuple  # (check, unit) or (check, unit, allowed)


def _table(keys: dict[str, Rule] | tuple, required: tuple = (), **extra: Any) -> dict:
    fields = keys if isinstance(keys, dict) else {k: None for k in keys}
    return {"keys": list(fields), "required": list(required),
            "fields": {k: v for k, v in fields.items() if v is not None}, **extra}


# Tables checked by the scenario loader (a rule of None: checked by code of its own, such
# as a nested table, a pose or a name).
TOP = _table({"name": None, "description": None, "duration": ("positive", "s"),
              "dt": ("positive", "s"), "c": ("positive", "m"), "leader": None,
              "followers": None, "sigma_min": ("positive", "m"), "record_every": None,
              "sampling": None, "notes": None, "thesis": None, "noise": None,
              "obstacles": None, "limits": None, "disturbance": None, "safety": None},
             ("name", "duration", "dt", "c", "leader", "followers"),
             defaults={"sigma_min": 1.0e-3, "record_every": 1, "description": ""})
SAMPLING = _table({"rate": ("positive", "Hz"), "delay": ("nonnegative", "s")}, ("rate",),
                  defaults={"delay": 0.0})
LEADER = _table(("pose", "motion"), ("pose", "motion"))
FOLLOWER = _table({"name": None, "leader": None, "pose": None, "sigma_d": ("positive", "m"),
                   "phi_d": ("finite", ""), "controller": None, "c": ("positive", "m"),
                   "c_model": ("positive", "m"), "limits": None, "disturbance": None,
                   "safety": None},
                  ("name", "leader", "pose", "sigma_d", "phi_d", "controller"))

#: Controller kinds: scenario key -> rule (the dataclass field of ``lambda`` is ``lam``).
CONTROLLERS = {
    "ism": _table({"lambda": ("positive", "1/s"), "k": ("positive", ""),
                   "epsilon": ("nonnegative", ""), "q": ("odd", ""), "p": ("odd", ""),
                   "gain_matrix": ("choice", "", ("diagonal", "printed")),
                   "start_on_surface": ("bool", "")},
                  attrs={"lambda": "lam"}),
    "pid": _table({"kp": ("nonnegative", "1/s"), "ki": ("nonnegative", "1/s^2"),
                   "kd": ("nonnegative", ""), "tau": ("positive", "s"),
                   "variant": ("choice", "", ("corrected", "printed", "structural",
                                              "rescaled"))}),
    "backstepping": _table({"k1": ("positive", "1/s"), "k2": ("positive", "1/s"),
                            "k3": ("positive", "m/(s rad)"),
                            "variant": ("choice", "", ("corrected", "printed"))}),
}
CONTROLLER_ALIASES = {"bs": "backstepping", "smc": "ism", "itsm": "ism"}

#: Leader motions (``segments`` of a piecewise motion is checked row by row in code).
MOTIONS = {
    "constant": _table({"v": ("finite", ""), "omega": ("finite", "")}, ("v", "omega")),
    "piecewise": _table({"segments": None}, ("segments",)),
    "s_path": _table({"v": ("finite", ""), "omega_amplitude": ("finite", ""),
                      "period": ("positive", "s")}),
    "track": _table({"path": ("word", "", ("line", "circle", "figure_eight")),
                     "size": ("positive", "m"), "period": ("positive", "s"),
                     "speed": ("positive", "m/s"), "radius": ("positive", "m"),
                     "kx": ("positive", "1/s"), "ky": ("positive", "1/m^2"),
                     "ktheta": ("positive", "1/m")}),
}

#: Realism tables (a table given in a follower overrides the top-level one).
REALISM = {
    "limits": _table({k: ("positive", "") for k in ("v_max", "omega_max", "wheel_radius",
                                                  "track", "wheel_speed_max")},
                     wheel=["wheel_radius", "track", "wheel_speed_max"]),
    "disturbance": _table({"v_bias": ("finite", ""), "v_amplitude": ("finite", ""),
                           "omega_bias": ("finite", ""), "omega_amplitude": ("finite", ""),
                           "frequency": ("nonnegative", "")}),
    "safety": _table({"d_safe": ("positive", ""), "alpha": ("positive", "")}),
    "noise": _table({"position_std": ("nonnegative", ""), "heading_std": ("nonnegative", ""),
                     "seed": ("count", "")}),
    "obstacle": _table({"center": None, "radius": ("positive", "")}, ("center", "radius")),
}


def number_message(where: str, value: Any, check_name: str, unit: str = "") -> str | None:
    """The bound message of a finite number ``value`` that breaks ``check_name``, else None.

    Parameters
    ----------
    where : str
        The field's path in the message.
    value : float
        The number given, in ``unit``.
    check_name : {"finite", "positive", "nonnegative"}
        The numeric check of the field's rule.
    unit : str
        The field's unit, printed after the bound ("s", "m", "1/s"; "" for none).
    """
    bound = BOUNDS[check_name]
    if bound is None:
        return None
    low, open_ = bound
    if (open_ and value <= low) or (not open_ and value < low):
        return MESSAGES["bound"].format(where=where, op=">" if open_ else ">=", low=f"{low:g}",
                                        unit=f" {unit}" if unit else "", got=repr(value))
    return None


def _is_int(value: Any) -> bool:
    import numpy as np  # numpy integers count (a controller built from an array)
    return not isinstance(value, bool) and isinstance(value, (int, np.integer))


def check(where: str, value: Any, rule: Rule, error: type[Exception]) -> Any:
    """Check one field against its rule; return the value (a float for numbers).

    Parameters
    ----------
    where : str
        The field's path in messages (``followers[0].controller.k``).
    value : object
        The value given.
    rule : tuple
        ``(check, unit)`` or ``(check, unit, allowed)`` (see the module docstring).
    error : type
        The exception raised (:class:`~formation_lib.ScenarioError` or
        :class:`~formation_lib.ParameterError`), with a one-line message.
    """
    from .errors import ParameterError, check_finite
    name, unit = rule[0], rule[1]
    if name in BOUNDS:
        try:
            x = check_finite(where, value)
        except ParameterError as exc:
            raise error(str(exc)) from None
        message = number_message(where, value, name, unit)
        if message:
            raise error(message)
        return x
    if name == "odd":
        if not _is_int(value) or value <= 0 or value % 2 == 0:
            raise error(MESSAGES["odd"].format(where=where, got=repr(value)))
        if value > MAX_EXACT_INTEGER:
            raise error(MESSAGES["odd_max"].format(where=where, max=MAX_EXACT_INTEGER,
                                                   got=repr(value)))
        return int(value)
    if name == "count":
        if not _is_int(value) or value < 0:
            raise error(MESSAGES["count"].format(where=where, got=repr(value)))
        return value
    if name == "bool":
        import numpy as np
        if not isinstance(value, (bool, np.bool_)):
            raise error(MESSAGES["bool"].format(where=where, got=repr(value)))
        return value
    allowed = rule[2]
    if not isinstance(value, str) or value not in allowed:
        shown = ", ".join(map(repr, allowed)) if name == "choice" else ", ".join(allowed)
        raise error(MESSAGES["choice"].format(where=where, allowed=shown, got=repr(value)))
    return value


def column_value(value: Any, data: Mapping[str, Any]) -> float:
    """One entry of a kernel parameter row, from a controller's or motion's fields.

    The rows are data (each class's ``ROW``, exported to the engine with the rules), so
    Python's ``params()`` and the engine's rows are filled by the same table.

    Parameters
    ----------
    value : str, float or list
        A field name (the field's number), a number (itself), or ``("==", name, choice)``
        (1.0 when the field equals ``choice``, else 0.0), ``("/", a, b)`` (the ratio of two
        fields), ``("index", name, allowed)`` (the choice's place in ``allowed``),
        ``("by", name, {choice: value})`` (the value the choice selects) or
        ``("len", name)`` (the number of rows of a field).
    data : mapping
        Field name -> value (the scenario's names, units as the rules state them).

    Returns
    -------
    float
        The column's value.
    """
    if isinstance(value, str):
        return float(data[value])
    if isinstance(value, (int, float)):
        return float(value)
    op, name = value[0], value[1]
    if op == "==":
        return 1.0 if data[name] == value[2] else 0.0
    if op == "/":
        return float(data[name]) / float(data[value[2]])
    if op == "index":
        return float(list(value[2]).index(data[name]))
    if op == "by":
        return column_value(value[2][data[name]], data)
    if op == "len":
        return float(len(data[name]))
    raise ValueError(f"column rule {value!r}: op must be '==', '/', 'index', 'by' or 'len'")


def fill_row(out: Any, row: tuple, data: Mapping[str, Any]) -> Any:
    """Set ``out[column] = column_value(value, data)`` for each ``(column, value)`` of ``row``."""
    for column, value in row:
        out[column] = column_value(value, data)
    return out
