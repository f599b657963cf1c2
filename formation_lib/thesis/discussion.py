"""What the discussion of chapter 4 concludes, as functions that can fail, and its figures.

The three discussion pages (the readings of the tables, the slip and the entries that
contradict themselves, the conclusions) state counts, verdicts and comparisons; each
takes its words from here or from :mod:`~formation_lib.thesis.claims`:

* :func:`~formation_lib.thesis.claims.claim_converges_within` -- thesis 4.5.2's "The BS
  converges in less than 1s, ISM converges within 2s", judged as stated (a bound per
  controller, not a ranking);
* :func:`convergence_entries_within` -- which printed times of thesis Table 4.1 a run
  reproduces within a factor;
* :func:`linear_modes` -- the closed loops' linear error modes (why a transient at the
  loops' own rates is not chattering);
* :data:`NOT_JUDGED` -- the conclusions' sentences that name no measure, and why;
* :func:`figure_ratio_rows`, :func:`figure_bearing_scan`, :func:`figure_claim_matrix` --
  the pages' figures, drawn from the package's numbers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .. import metrics
from ..errors import ParameterError
from ..plotting import robot_style
from ..scenario import Scenario, load_scenario
from .claims import CLAIM_LABELS, ClaimCheck, ThesisQuote
from .tables import CONTROLLERS, INDEX_NAMES, ConvergenceTable, IndexTable

__all__ = [
    "convergence_entries_within",
    "linear_modes",
    "NOT_JUDGED",
    "figure_ratio_rows",
    "figure_bearing_scan",
    "figure_claim_matrix",
]

def convergence_entries_within(table: ConvergenceTable, factor: float = 2.0
                               ) -> dict[str, Any]:
    """Which printed times of a convergence table (thesis Table 4.1) a run reproduces.

    An entry is *within* when its ratio ours / thesis lies in ``[1/factor, factor]``.
    An entry the thesis does not print ("–") is *unprinted*; one printed but never
    reached in our run (or diverged) is *outside*.

    Parameters
    ----------
    table : ConvergenceTable
        A recomputed Table 4.1 (:func:`~formation_lib.thesis.tables.convergence_table`).
    factor : float
        Largest ratio (dimensionless) of ours to the thesis' that still counts, > 1.

    Returns
    -------
    dict
        ``within``, ``outside``, ``unprinted``: lists of entries named ``"PID h_e"``
        (``d_e`` the separation, ``h_e`` the bearing); ``ratios``: ``{entry: ratio or
        None}``; ``printed``: how many entries the thesis prints.
    """
    if not (isinstance(factor, (int, float)) and factor > 1 and math.isfinite(factor)):
        raise ParameterError(f"factor must be a finite number > 1, got {factor!r}")
    out: dict[str, Any] = {"within": [], "outside": [], "unprinted": [], "ratios": {}}
    for r in table.rows:
        for short, ours, printed in (("d_e", r.separation, r.thesis_separation),
                                     ("h_e", r.bearing, r.thesis_bearing)):
            name = f"{r.controller} {short}"
            if printed is None:
                out["unprinted"].append(name)
                continue
            ratio = None if ours is None or r.diverged else ours / printed
            out["ratios"][name] = ratio
            ok = ratio is not None and 1.0 / factor <= ratio <= factor
            out["within" if ok else "outside"].append(name)
    out["printed"] = len(out["within"]) + len(out["outside"])
    return out


def linear_modes(scenario: Scenario | str = "analysis-fixed") -> dict[str, Any]:
    """The linear error modes of the corrected PID and of the ISM inside its layer.

    * PID (corrected task-space law): each leader-frame error obeys
      ``(1 + kd) E'' + kp E' + ki E = 0``; its roots (1/s) and their frequency (Hz).
    * ISM inside the boundary layer: ``S' = -(k / eps) S`` and, on ``S = 0``,
      ``e' = -lambda e``; both modes real, ``-k/eps`` and ``-lambda`` (1/s).

    Evidence for a chattering verdict: an oscillation of omega at the chattering rate
    (:data:`formation_lib.metrics.CHATTER_MAX_GAP`) cannot come from these modes.

    Parameters
    ----------
    scenario : Scenario or str
        A scenario with followers named ``"PID"`` and ``"ISM"`` (default ``analysis-fixed``).

    Returns
    -------
    dict
        ``pid_roots`` (complex, 1/s), ``pid_hz`` (the largest oscillation frequency, Hz),
        ``ism_poles`` (real, 1/s), ``chatter_hz`` (the slowest oscillation that counts
        as chattering, Hz).
    """
    sc = load_scenario(scenario)
    names = [f.name for f in sc.followers]
    if "PID" not in names or "ISM" not in names:
        raise ParameterError(f"scenario must have followers 'PID' and 'ISM', got {names}")
    pid = sc.follower("PID").controller
    ism = sc.follower("ISM").controller
    roots = np.roots([1.0 + pid.kd, pid.kp, pid.ki])
    poles = [-ism.lam] + ([-ism.k / ism.epsilon] if ism.epsilon > 0 else [])
    return {"pid_roots": [complex(x) for x in roots],
            "pid_hz": float(np.max(np.abs(roots.imag))) / (2.0 * math.pi),
            "ism_poles": [float(p) for p in poles],
            "chatter_hz": 1.0 / (2.0 * metrics.CHATTER_MAX_GAP)}


#: Sentences of the thesis' conclusions that the book does not judge, verbatim with their
#: section (a unit test finds each in the thesis text), and why: each names no measure a
#: run could fail. The pages list them, so that "every conclusion tested" stays true.
#:
#: :meta hide-value:
NOT_JUDGED: dict[str, tuple[ThesisQuote, str]] = {
    "heading_variable": (
        ThesisQuote("4.5.2", "While PID and BS performed remarkably when it came to the "
                             "heading angle."),
        "\u201cremarkably\u201d names no measure and no rival; the bearing table of the same "
        "run (thesis Table 4.5) is shown instead"),
    "accuracy": (
        ThesisQuote("4.6", "Although ISM is indistinguishably accurate while the PID is not "
                           "certain."),
        "neither \u201cindistinguishably accurate\u201d nor \u201cnot certain\u201d names a "
        "quantity"),
}


# --------------------------------------------------------------------------- figures

_INDEX_MARKERS = {"ISE": "o", "ITSE": "s", "IAE": "^", "ITAE": "D"}


def figure_ratio_rows(tables: Mapping[str, IndexTable], numbers: Sequence[str] | None = None,
                      ax=None):
    """Ratio ours / thesis of every index of every printed row, on a log axis.

    One column per row (``"4.2 ISM"``), one marker shape per index; the shaded bands are
    the page's verdicts: within a factor of two (agrees), of ten (same order).

    Parameters
    ----------
    tables : mapping
        ``{number: IndexTable}`` (:func:`~formation_lib.thesis.tables.recompute_tables`).
    numbers : sequence of str, optional
        The tables drawn, in order (default every index table in ``tables``).
    ax : matplotlib Axes, optional
        Where to draw (a new figure if omitted).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    numbers = [n for n in tables if isinstance(tables[n], IndexTable)] if numbers is None \
        else list(numbers)
    missing = [n for n in numbers if not isinstance(tables.get(n), IndexTable)]
    if missing or not numbers:
        raise ParameterError(f"numbers must name index tables of tables, got {numbers!r}")
    fig, ax = (plt.subplots(figsize=(8.0, 3.8)) if ax is None else (ax.figure, ax))
    ax.axhspan(0.1, 10.0, color="0.93", zorder=0)
    ax.axhspan(0.5, 2.0, color="0.80", zorder=0)
    ax.axhline(1.0, color="black", linewidth=0.8)
    labels: list[str] = []
    shown: list[float] = []
    for n in numbers:
        for r in tables[n].rows:
            x = len(labels)
            labels.append(f"{n} {r.controller}")
            colour = robot_style(r.controller)["color"]
            for k, name in enumerate(INDEX_NAMES):
                ratio = r.ratio[k] if r.ratio is not None else None
                if ratio is None or not ratio > 0:
                    continue
                shown.append(ratio)
                ax.plot([x + 0.12 * (k - 1.5)], [ratio], linestyle="none",
                        marker=_INDEX_MARKERS[name], color=colour, markersize=6,
                        markeredgecolor="black", markeredgewidth=0.5)
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Line2D([], [], linestyle="none", marker=_INDEX_MARKERS[name], color="0.6",
                      markeredgecolor="black", markeredgewidth=0.5, label=name)
               for name in INDEX_NAMES]
    handles += [Patch(color="0.80", label="within a factor of 2"),
                Patch(color="0.93", label="within a factor of 10")]
    ax.set_yscale("log")
    if shown:
        ax.set_ylim(min(min(shown), 0.1) / 3.0, max(max(shown), 10.0) * 3.0)
    ax.set_xticks(range(len(labels)), labels, rotation=45, ha="right")
    ax.set_xlim(-0.6, len(labels) - 0.4)
    ax.set_ylabel("ratio ours / thesis")
    ax.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=6,
              fontsize="small", frameon=False)
    fig.tight_layout()
    return fig


def figure_bearing_scan(records: Sequence[Mapping[str, Any]],
                        marks: Mapping[str, float] | None = None, ax=None):
    """Mean decade error of each follower's printed rows against the desired bearing.

    Parameters
    ----------
    records : sequence of dict
        :func:`~formation_lib.thesis.variants.scan_followers` records over ``phi_d`` (rad).
    marks : mapping, optional
        ``{label: phi_d (rad)}`` drawn as labelled vertical lines (the stated bearing,
        the slip).
    ax : matplotlib Axes, optional
        Where to draw (a new figure if omitted).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    if not records:
        raise ParameterError("records must hold at least one scan record")
    fig, ax = (plt.subplots(figsize=(8.0, 3.6)) if ax is None else (ax.figure, ax))
    for ctrl in CONTROLLERS:
        errs: dict[float, list[float]] = {}
        for r in records:
            if r["controller"] == ctrl and r["log_error"] is not None:
                errs.setdefault(float(r["value"]), []).append(float(r["log_error"]))
        if not errs:
            continue
        xs = sorted(errs)
        st = robot_style(ctrl)
        ax.plot(np.degrees(xs), [np.mean(errs[x]) for x in xs], color=st["color"],
                linestyle=st["linestyle"], marker=st["marker"], markevery=3, markersize=5,
                label=ctrl)
    for label, value in (marks or {}).items():
        deg = math.degrees(value)
        ax.axvline(deg, color="black", linestyle=":", linewidth=1.0)
        ax.annotate(label, (deg, 1.0), xycoords=("data", "axes fraction"),
                    xytext=(3, -12), textcoords="offset points", fontsize="small")
    ax.axhline(math.log10(2.0), color="0.5", linewidth=0.8, linestyle="--")
    ax.set_xlabel(r"desired bearing $\varphi_d$ (°)")
    ax.set_ylabel("mean decade error")
    ax.set_xlim(0.0, 360.0)
    ax.set_xticks(range(0, 361, 60))
    ax.set_ylim(0.0, ax.get_ylim()[1] * 1.12)     # room for the marks' labels
    ax.legend(loc="center right", fontsize="small")
    fig.tight_layout()
    return fig


def figure_claim_matrix(matrix: Mapping[str, Mapping[str, ClaimCheck]],
                        labels: Mapping[str, str] | None = None, ax=None):
    """The claim matrix as a chart: one row per claim, one column per condition.

    Each cell says "holds" or "fails" in words; the fill (dark for holds) repeats it.

    Parameters
    ----------
    matrix : mapping
        ``{condition: {claim key: ClaimCheck}}``
        (:func:`~formation_lib.thesis.claims.claim_matrix`).
    labels : mapping, optional
        Row names by claim key (default :data:`~formation_lib.thesis.claims.CLAIM_LABELS`).
    ax : matplotlib Axes, optional
        Where to draw (a new figure if omitted).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    if not matrix:
        raise ParameterError("matrix must hold at least one condition")
    labels = CLAIM_LABELS if labels is None else labels
    conds = list(matrix)
    keys = list(next(iter(matrix.values())))
    grid = np.array([[1.0 if matrix[c][k].holds else 0.0 for c in conds] for k in keys])
    fig, ax = (plt.subplots(figsize=(9.0, 0.42 * len(keys) + 2.4)) if ax is None
               else (ax.figure, ax))
    ax.imshow(grid, cmap="Greys", vmin=-0.35, vmax=1.6, aspect="auto")
    for i in range(len(keys)):
        for j in range(len(conds)):
            holds = grid[i, j] > 0.5
            ax.text(j, i, "holds" if holds else "fails", ha="center", va="center",
                    fontsize="small", color="white" if holds else "black",
                    fontweight="bold" if holds else "normal")
    ax.set_xticks(range(len(conds)), conds, rotation=35, ha="right", fontsize="small")
    ax.set_yticks(range(len(keys)), [labels.get(k, k) for k in keys], fontsize="small")
    ax.set_xticks(np.arange(len(conds) + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(len(keys) + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="white", linewidth=1.5)
    ax.tick_params(which="minor", length=0)
    fig.tight_layout()
    return fig
