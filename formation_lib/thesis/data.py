"""The thesis' chapter 4 as data: its figures, their captions and scenarios, its tables.

The numbers in :data:`TABLES` are typed from the thesis (they are the values
we compare against, never values we produce). :func:`thesis_figure` draws the
counterpart of a thesis figure from a simulation of its scenario.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["FigureSpec", "FIGURES", "TABLES", "TABLE_CAPTIONS", "CONVERGENCE_TABLE_4_1"]


@dataclass(frozen=True)
class FigureSpec:
    """One thesis figure: its number, caption, scenario and layout.

    ``layout`` is ``"paths"``, ``"velocities"`` or ``"errors"``.
    """

    number: int
    caption: str
    scenario: str
    layout: str

    @property
    def label(self) -> str:
        """``"Figure 4.7"``."""
        return f"Figure 4.{self.number}"

    @property
    def title(self) -> str:
        """``"Figure 4.7: Leader and followers paths using Backstepping"``."""
        return f"{self.label}: {self.caption}"


def _section_figures(first: int, scenario_prefix: str) -> dict[int, FigureSpec]:
    out = {}
    for n, (ctrl, long) in enumerate((("ism", "ISM"), ("pid", "PID"), ("bs", "Backstepping"))):
        base = first + 3 * n
        sc = f"{scenario_prefix}-{ctrl}"
        out[base] = FigureSpec(base, f"Leader and followers paths using {long}", sc, "paths")
        out[base + 1] = FigureSpec(base + 1, f"Followers velocities using {long}: (a) Linear "
                                   "(b) Angular", sc, "velocities")
        out[base + 2] = FigureSpec(base + 2, f"Followers tracking errors using {long}: (a) "
                                   "bearing error (b) Separation error", sc, "errors")
    return out


FIGURES: dict[int, FigureSpec] = {
    **_section_figures(1, "line"),
    **_section_figures(10, "circle"),
    **_section_figures(19, "figure-eight"),
    28: FigureSpec(28, "Leader and followers: circular trajectory", "analysis-fixed", "paths"),
    29: FigureSpec(29, "Followers velocities: (a) Linear (b) Angular", "analysis-fixed",
                   "velocities"),
    30: FigureSpec(30, "Followers tracking errors: (a) bearing error (b) Separation error",
                   "analysis-fixed", "errors"),
    31: FigureSpec(31, "Leader and followers: S trajectory", "analysis-variable", "paths"),
    32: FigureSpec(32, "Followers velocities: (a) Linear (b) Angular", "analysis-variable",
                   "velocities"),
    33: FigureSpec(33, "Followers tracking errors: (a) bearing error (b) Separation error",
                   "analysis-variable", "errors"),
}

#: Table 4.1 (convergence time, s, into +-0.66 %); None where the thesis prints "-".
CONVERGENCE_TABLE_4_1 = {
    "separation": {"ISM": 1.89, "PID": None, "BS": 0.77},
    "bearing": {"ISM": 4.0, "PID": 2.53, "BS": 0.65},
}

#: Tables 4.2-4.5 as printed: {table: {controller: (ISE, ITSE, IAE, ITAE)}}.
TABLES: dict[str, dict[str, tuple[float, float, float, float]]] = {
    "4.2": {"ISM": (0.0094, 0.0012, 0.0083, 0.0619), "PID": (0.0337, 0.0356, 0.3498, 0.6733),
            "BS": (0.1488, 0.0226, 0.2499, 0.0818)},
    "4.3": {"ISM": (0.3612, 0.0582, 0.5494, 0.4377), "PID": (0.0549, 0.0202, 0.1198, 0.1214),
            "BS": (0.3179, 0.0145, 0.2224, 0.0212)},
    "4.4": {"ISM": (0.0094, 0.0012, 0.0803, 0.0619), "PID": (0.0630, 0.2257, 0.5276, 1.8237),
            "BS": (0.0102, 0.0013, 0.0839, 0.0786)},
    "4.5": {"ISM": (0.001, 0.0001, 0.0266, 0.0205), "PID": (0.0013, 0.0026, 0.0651, 0.1840),
            "BS": (0.0035, 0.0004, 0.0392, 0.0128)},
}

#: Which run and which error each table reports.
TABLE_CAPTIONS = {
    "4.1": ("Error convergence time", "analysis-fixed", None),
    "4.2": ("Performance indices: Separation", "analysis-fixed", "separation"),
    "4.3": ("Performance indices: Bearing", "analysis-fixed", "bearing"),
    "4.4": ("Performance indices: Separation", "analysis-variable", "separation"),
    "4.5": ("Heading errors", "analysis-variable", "bearing"),
}


