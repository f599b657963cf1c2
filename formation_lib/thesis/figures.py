"""The thesis' chapter-4 figures drawn from simulations of their scenarios."""

from __future__ import annotations

from ..errors import ParameterError
from .data import (
    FIGURES,
)

__all__ = [
    "figure_scenarios",
    "thesis_figure",
]


def figure_scenarios() -> dict[str, list[int]]:
    """Scenario name -> the thesis figure numbers drawn from it."""
    out: dict[str, list[int]] = {}
    for n, spec in FIGURES.items():
        out.setdefault(spec.scenario, []).append(n)
    return out


def thesis_figure(number: int, result=None, title: bool = True):
    """Draw the counterpart of thesis Figure 4.``number`` (1-33).

    Parameters
    ----------
    number : int
        Figure number within chapter 4.
    result : SimulationResult, optional
        A run of the figure's scenario (simulated if omitted).
    title : bool
        Put the thesis caption on the figure.
    """
    from .. import plotting
    from ..simulator import simulate

    if number not in FIGURES:
        raise ParameterError(f"number must be a thesis figure 1-33, got {number!r}")
    spec = FIGURES[number]
    if result is None:
        result = simulate(spec.scenario)
    caption = spec.title if title else None
    if spec.layout == "paths":
        return plotting.figure_paths(result, caption=caption)
    if spec.layout == "velocities":
        return plotting.figure_velocities(result, caption=caption)
    return plotting.figure_errors(result, caption=caption)
