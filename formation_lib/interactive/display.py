"""Display helpers shared by the notebooks: number formatting, scenario notes as
Markdown, claim tables, and the convergence summary the chapter-4 pages print.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from ..scenario import Scenario, load_scenario
from ..signals import convergence_summary
from ..thesis.claims import claims_html

__all__ = [
    "claims_html",
    "glue_value",
    "glue_markdown",
    "convergence_summary",
    "scenario_markdown",
    "format_number",
    "METRIC_COLUMNS",
]


def format_number(x: float | None, digits: int = 4) -> str:
    """How the metrics table prints a number: ``digits`` significant digits, "—" for None.

    Parameters
    ----------
    x : float or None
        The number (in its own unit; only its digits are formatted).
    digits : int
        Significant digits (a count).
    """
    if x is None:
        return "—"
    if not math.isfinite(x):
        return str(x)
    return f"{x:.{digits}g}"


#: Columns of the metrics table: (header, path into follower_metrics' entry).
METRIC_COLUMNS: tuple[tuple[str, tuple[str, str]], ...] = (
    ("σ ISE", ("separation", "ISE")), ("σ ITSE", ("separation", "ITSE")),
    ("σ IAE", ("separation", "IAE")), ("σ ITAE", ("separation", "ITAE")),
    ("σ t_c (s)", ("separation", "convergence_time")),
    ("φ ISE", ("bearing", "ISE")), ("φ ITSE", ("bearing", "ITSE")),
    ("φ IAE", ("bearing", "IAE")), ("φ ITAE", ("bearing", "ITAE")),
    ("φ t_c (s)", ("bearing", "convergence_time")),
    ("peak |v| (m/s)", ("effort", "peak_v")), ("peak |ω| (rad/s)", ("effort", "peak_omega")),
)


def _md_value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_md_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return ", ".join(f"{k} = {_md_value(x)}" for k, x in v.items())
    return str(v)


def scenario_markdown(scenario: Scenario | str, notes: Sequence[str] | None = None,
                      conditions: bool = True) -> str:
    """A scenario's conditions and its notes as a Markdown list.

    Parameters
    ----------
    scenario : Scenario or str
    notes : sequence of str, optional
        Which ``[notes]`` entries to include (default: all).
    conditions : bool
        Include the conditions (horizon, step, c, leader, followers).
    """
    sc = load_scenario(scenario)
    lines = []
    if conditions:
        lines.append(f"- **scenario** `{sc.name}`: horizon {sc.duration:g} s, step "
                     f"dt = {sc.dt:g} s, c = {sc.c:g} m")
        lines.append(f"- **leader**: pose {_md_value(list(sc.leader.pose))}, motion "
                     f"{_md_value(sc.leader.motion.spec())}")
        for f in sc.followers:
            lines.append(f"- **{f.name}** follows {f.leader}: start pose "
                         f"{_md_value(list(f.pose))}, sigma_d = {f.sigma_d:g} m, phi_d = "
                         f"{math.degrees(f.phi_d):.6g} deg, controller "
                         f"{_md_value(f.controller.spec())}")
    keys = list(sc.notes) if notes is None else [k for k in notes if k in sc.notes]
    for k in keys:
        lines.append(f"- *{k.replace('_', ' ')}* (chosen where the thesis is silent): "
                     f"{sc.notes[k]}")
    return "\n".join(lines) + "\n"


#: myst_nb's prefix for glued outputs (``myst_nb.ext.glue.GLUE_PREFIX``).
GLUE_PREFIX = "application/papermill.record/"


def _glue(key: str, value: Any) -> None:
    """The display message of ``myst_nb.glue(key, value, display=False)``, written here.

    Importing ``myst_nb.ext.glue`` imports nbformat and jsonschema, whose URI grammar
    takes seconds to build: in every kernel, every Voilà dashboard included. The message
    is all the book needs (a unit test compares it with myst_nb's).
    """
    from IPython.core.formatters import format_display_data
    from IPython.core.interactiveshell import InteractiveShell
    from IPython.display import display

    if not InteractiveShell.initialized():  # a plain script: nothing to glue into
        return
    bundle, metadata = format_display_data(value)
    metadata["scrapbook"] = {"name": key, "mime_prefix": GLUE_PREFIX}
    display({GLUE_PREFIX + k: v for k, v in bundle.items()}, raw=True, metadata=metadata)


def glue_value(key: str, value: Any) -> None:
    """Glue a value for the book's text (``{glue:text}`key```), without showing it.

    numpy scalars become Python numbers, so the text formats them like any float.
    Does nothing where ``myst_nb`` is not installed.

    Parameters
    ----------
    key : str
        The glue key the book's text refers to (``{glue:text}`key```).
    value : object
        The value (a number keeps its unit from the text that cites it).
    """
    if hasattr(value, "item") and getattr(value, "ndim", 0) == 0:
        value = value.item()
    _glue(key, value)


def glue_markdown(key: str, text: str) -> str:
    """Glue Markdown for the book's text and return it (print it, so nbval checks it).

    Parameters
    ----------
    key : str
        The glue key the book's text refers to.
    text : str
        Markdown.
    """
    from IPython.display import Markdown

    _glue(key, Markdown(text))
    return text
