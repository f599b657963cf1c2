"""Reproduce chapter 4 of the thesis: every figure and every table, into one folder.

``python -m formation_lib reproduce --out DIR`` calls :func:`reproduce`, which
writes

* ``fig-4.01.png`` ... ``fig-4.33.png``: the counterpart of each thesis
  figure (:func:`formation_lib.thesis.thesis_figure`), captioned with the
  thesis' number and caption;
* ``table-4.1.csv``: ``controller,d_e,h_e``, the convergence times (s) of the
  separation and bearing errors of the 4.5.1 run into +-0.66 % of the desired
  value (empty: not settled by the end of the run);
* ``table-4.2.csv`` ... ``table-4.5.csv``: ``controller,ISE,ITSE,IAE,ITAE``
  for ``ISM``, ``PID``, ``BS``;
* ``tables.md``: the five tables with the thesis' numbers and the ratios
  ours / thesis (:func:`formation_lib.thesis.tables.tables_markdown`).

Each scenario is simulated once and its run reused for all its figures and
tables. Output is deterministic: the same inputs give the same files.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..cli import Command
from ..simulator import SimulationResult, simulate
from .data import FIGURES, TABLE_CAPTIONS
from .figures import figure_scenarios, thesis_figure
from .tables import recompute_tables, write_tables

__all__ = ["reproduce", "figure_filename", "table_filename", "OUTPUT_FILES"]


def figure_filename(number: int) -> str:
    """``fig-4.07.png`` for Figure 4.7."""
    return f"fig-4.{number:02d}.png"


def table_filename(number: str) -> str:
    """``table-4.2.csv`` for Table 4.2."""
    return f"table-{number}.csv"


#: Every file :func:`reproduce` writes, in order.
OUTPUT_FILES: tuple[str, ...] = (tuple(figure_filename(n) for n in sorted(FIGURES))
                                 + tuple(table_filename(n) for n in TABLE_CAPTIONS)
                                 + ("tables.md",))


def reproduce(out_dir: str | Path, progress: bool = True, dpi: int = 100,
              backend: str | None = "agg") -> list[Path]:
    """Write every chapter-4 figure and table into ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created if missing).
    progress : bool
        Show a progress bar on stderr (tqdm).
    dpi : int
        Resolution of the PNG files (dots per inch), >= 10.
    backend : str or None
        Matplotlib backend to switch to first (the default ``"agg"`` draws
        off-screen, as a command line should); ``None`` keeps the current one.

    Returns
    -------
    list of Path
        The files written, in the order of :data:`OUTPUT_FILES`.

    Raises
    ------
    SimulationDiverged
        If a figure's scenario diverges (the built-in ones do not).
    """
    import matplotlib

    if backend is not None and matplotlib.get_backend().lower() != backend.lower():
        matplotlib.use(backend, force=True)
    import matplotlib.pyplot as plt
    from tqdm.auto import tqdm

    from ..errors import ParameterError

    if not (isinstance(dpi, int) and dpi >= 10):
        raise ParameterError(f"dpi must be an integer >= 10, got {dpi!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    by_scenario = figure_scenarios()
    n_tasks = len(by_scenario) + len(FIGURES) + 1
    bar = tqdm(total=n_tasks, desc="reproduce chapter 4", unit="step", file=sys.stderr,
               disable=not progress, leave=True)
    runs: dict[str, SimulationResult] = {}
    written: dict[str, Path] = {}
    try:
        for scenario in sorted(by_scenario):
            bar.set_postfix_str(f"simulate {scenario}")
            runs[scenario] = simulate(scenario)
            bar.update(1)
        for number in sorted(FIGURES):
            spec = FIGURES[number]
            bar.set_postfix_str(spec.label)
            fig = thesis_figure(number, runs[spec.scenario])
            path = out / figure_filename(number)
            fig.savefig(path, dpi=dpi, metadata={"Software": None})
            plt.close(fig)
            written[path.name] = path
            bar.update(1)
        bar.set_postfix_str("tables")
        table_runs = {TABLE_CAPTIONS[n][1]: runs[TABLE_CAPTIONS[n][1]]
                      for n in TABLE_CAPTIONS if TABLE_CAPTIONS[n][1] in runs}
        for path in write_tables(recompute_tables(table_runs), out):
            written[path.name] = path
        bar.update(1)
    finally:
        bar.close()
    return [written[name] for name in OUTPUT_FILES]


def _add_arguments(parser) -> None:
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _run(args) -> int:
    reproduce(args.out, progress=not args.quiet)
    return 0


#: ``python -m formation_lib reproduce --out DIR`` (registered by :mod:`formation_lib.__main__`).
COMMAND = Command("reproduce", "write every chapter-4 figure and table", _add_arguments, _run)
