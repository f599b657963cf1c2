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

No user file is lost:

* the set is rendered into a temporary folder inside ``DIR`` and moved into
  place only when complete, all or nothing: the files it replaces are kept (as
  hard links) until every new file is in place, and put back if any move fails;
  a signal that arrives during the moves takes effect after them. A failed or
  interrupted run, with or without ``--force``, leaves ``DIR`` as it was;
* ``.reproduce-manifest.json`` records what ``reproduce`` wrote, so that a file
  of the same name that it did not write (or that was edited since) is refused
  unless ``force=True`` (``--force``);
* it never writes through a symbolic link that leads out of ``DIR`` (the
  manifest or an output name), with or without ``--force``: such a link is
  refused with its path named;
* what can be checked before the run is checked before it: ``DIR`` is a folder
  (or can be created) and writable, no output name is a folder, ``dpi`` is in
  range, and the files it would overwrite are its own (or ``--force``).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

from .._io import atomic_write
from ..cli import Command
from ..simulator import SimulationResult, simulate
from .data import FIGURES, TABLE_CAPTIONS
from .figures import figure_scenarios, thesis_figure
from .tables import recompute_tables, write_tables

__all__ = ["reproduce", "figure_filename", "table_filename", "foreign_files", "OUTPUT_FILES",
           "MANIFEST_FILE"]

#: The record of the files :func:`reproduce` wrote into a folder, with their SHA-256.
MANIFEST_FILE = ".reproduce-manifest.json"


def figure_filename(number: int) -> str:
    """``fig-4.07.png`` for Figure 4.7 (``number`` an integer from 1 to 33)."""
    from ..errors import ParameterError

    if isinstance(number, bool) or not isinstance(number, (int, np.integer)) \
            or number not in FIGURES:
        raise ParameterError(f"number must be a thesis figure {min(FIGURES)}-{max(FIGURES)}, "
                             f"got {number!r}")
    return f"fig-4.{int(number):02d}.png"


def table_filename(number: str) -> str:
    """``table-4.2.csv`` for Table 4.2 (``number`` one of ``"4.1"`` ... ``"4.5"``)."""
    from ..errors import ParameterError

    if not isinstance(number, str) or number not in TABLE_CAPTIONS:
        raise ParameterError(f"number must be one of {tuple(TABLE_CAPTIONS)}, got {number!r}")
    return f"table-{number}.csv"


#: Every file :func:`reproduce` writes, in order.
OUTPUT_FILES: tuple[str, ...] = (tuple(figure_filename(n) for n in sorted(FIGURES))
                                 + tuple(table_filename(n) for n in TABLE_CAPTIONS)
                                 + ("tables.md",))


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _manifest(out: Path) -> dict[str, list[str]]:
    """``{file name: [sha256, ...]}`` of the files reproduce wrote into ``out``."""
    try:
        data = json.loads((out / MANIFEST_FILE).read_text(encoding="utf-8"))
        files = data["files"]
        return {str(k): [str(h) for h in (v if isinstance(v, list) else [v])]
                for k, v in files.items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}


def _write_manifest(out: Path, files: dict[str, list[str]]) -> None:
    text = json.dumps({"generator": "formation_lib reproduce", "files": files}, indent=1,
                      sort_keys=True) + "\n"
    atomic_write(out / MANIFEST_FILE, lambda fh: fh.write(text))


def foreign_files(out_dir: str | Path) -> list[str]:
    """Names in :data:`OUTPUT_FILES` present in ``out_dir`` that reproduce did not write.

    A file counts as reproduce's own only if the manifest lists its exact content.
    """
    out = _output_folder(out_dir)
    known = _manifest(out)
    foreign = []
    for name in OUTPUT_FILES:
        path = out / name
        if path.is_symlink() or path.exists():
            try:
                ours = path.is_file() and not path.is_symlink() \
                    and _digest(path) in known.get(name, [])
            except OSError:
                ours = False
            if not ours:
                foreign.append(name)
    return foreign


def _outside_links(out: Path) -> list[str]:
    """The manifest and output names in ``out`` that are links leading out of ``out``."""
    if not out.is_dir():
        return []
    home = os.path.realpath(out)
    found = []
    for name in (MANIFEST_FILE, *OUTPUT_FILES):
        path = out / name
        if path.is_symlink():
            target = os.path.realpath(path)
            if os.path.dirname(target) != home:
                found.append(f"{path} -> {target}")
    return found


def _preflight(out: Path) -> None:
    """Refuse, before the run, an output folder reproduce could not write into."""
    from ..errors import ParameterError

    links = _outside_links(out)
    if links:
        raise ParameterError(f"out_dir holds a symbolic link leading out of the folder: "
                             f"{links[0]}; reproduce never writes through it (with or without "
                             f"--force): remove the link or choose another folder")
    folder = out
    while not folder.exists():  # the nearest folder that exists must take the new one
        if folder.parent == folder:
            break
        folder = folder.parent
    if folder.exists() and not folder.is_dir():
        raise ParameterError(f"out_dir {str(out)!r}: {str(folder)!r} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ParameterError(f"out_dir {str(out)!r}: cannot write into {str(folder)!r} "
                             f"(permission denied)")
    for name in (MANIFEST_FILE, *OUTPUT_FILES):
        if (out / name).is_dir() and not (out / name).is_symlink():
            raise ParameterError(f"out_dir {str(out)!r}: {name} is a folder; reproduce writes "
                                 f"a file of that name: move the folder away")


def _output_folder(out_dir: str | Path) -> Path:
    from ..errors import ParameterError

    if not isinstance(out_dir, (str, os.PathLike)) or not str(os.fspath(out_dir)).strip():
        raise ParameterError(f"out_dir must be a folder path, got {out_dir!r} (an empty path "
                             f"would write into the current folder)")
    text = os.fsdecode(os.fspath(out_dir))
    if "\0" in text:
        raise ParameterError(f"out_dir {text!r}: a folder name cannot hold a NUL byte")
    out = Path(text)
    try:
        if out.exists() and not out.is_dir():
            raise ParameterError(f"out_dir {str(out)!r} exists and is not a folder")
    except OSError as exc:  # a name longer than the file system allows
        raise ParameterError(f"out_dir {text[:80]!r}: cannot use it as a folder name "
                             f"({exc.strerror or exc})") from None
    return out


def reproduce(out_dir: str | Path, progress: bool = True, dpi: int = 100,
              backend: str | None = "agg", force: bool = False) -> list[Path]:
    """Write every chapter-4 figure and table into ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created if missing); not empty.
    progress : bool
        Show a progress bar on stderr (tqdm).
    dpi : int
        Resolution of the PNG files (dots per inch), >= 10.
    backend : str or None
        Matplotlib backend to switch to first (the default ``"agg"`` draws
        off-screen, as a command line should); ``None`` keeps the current one.
    force : bool
        Overwrite files of the output names that reproduce did not write.

    Returns
    -------
    list of Path
        The files written, in the order of :data:`OUTPUT_FILES`.

    Raises
    ------
    ParameterError
        ``out_dir`` is empty or not a folder, ``dpi`` is out of range, or a file
        reproduce did not write would be overwritten without ``force``.
    SimulationDiverged
        If a figure's scenario diverges (the built-in ones do not).
    """
    import matplotlib

    if backend is not None and matplotlib.get_backend().lower() != backend.lower():
        matplotlib.use(backend, force=True)
    from ..errors import ParameterError

    if not (isinstance(dpi, int) and not isinstance(dpi, bool) and dpi >= 10):
        raise ParameterError(f"dpi must be an integer >= 10, got {dpi!r}")
    out = _output_folder(out_dir)
    _preflight(out)
    if out.is_dir() and not force:
        foreign = foreign_files(out)
        if foreign:
            listed = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more"
                                               if len(foreign) > 3 else "")
            raise ParameterError(f"out_dir {str(out)!r} holds {listed}, not written by "
                                 f"reproduce (or changed since); pass force=True (--force) "
                                 f"to overwrite, or choose another folder")
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".reproduce-", dir=out))
    try:
        _render(stage, progress, dpi)
        return _commit(out, stage)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _render(stage: Path, progress: bool, dpi: int) -> None:
    """Write every file of :data:`OUTPUT_FILES` into the folder ``stage``."""
    import matplotlib.pyplot as plt
    from tqdm.auto import tqdm

    by_scenario = figure_scenarios()
    n_tasks = len(by_scenario) + len(FIGURES) + 1
    bar = tqdm(total=n_tasks, desc="reproduce chapter 4", unit="step", file=sys.stderr,
               disable=not progress, leave=True)
    runs: dict[str, SimulationResult] = {}
    try:
        for scenario in sorted(by_scenario):
            bar.set_postfix_str(f"simulate {scenario}")
            runs[scenario] = simulate(scenario)
            bar.update(1)
        for number in sorted(FIGURES):
            spec = FIGURES[number]
            bar.set_postfix_str(spec.label)
            fig = thesis_figure(number, runs[spec.scenario])
            path = stage / figure_filename(number)
            fig.savefig(path, dpi=dpi, metadata={"Software": None})
            plt.close(fig)
            bar.update(1)
        bar.set_postfix_str("tables")
        table_runs = {TABLE_CAPTIONS[n][1]: runs[TABLE_CAPTIONS[n][1]]
                      for n in TABLE_CAPTIONS if TABLE_CAPTIONS[n][1] in runs}
        write_tables(recompute_tables(table_runs), stage)
        bar.update(1)
    finally:
        bar.close()


class _DeferredSignals:
    """Within: SIGINT, SIGTERM and SIGHUP are held, and raised by their handler on exit.

    The moves of :func:`_commit` take milliseconds; cut short, they would leave a
    mix of old and new files. Only in the main thread (where handlers run).
    """

    _SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, n))

    def __enter__(self):
        self.pending: list[int] = []
        self.previous: dict = {}
        if threading.current_thread() is threading.main_thread():
            for sig in self._SIGNALS:
                old = signal.getsignal(sig)
                if old is not signal.SIG_IGN:
                    self.previous[sig] = signal.signal(sig, self._hold)
        return self

    def _hold(self, signum, frame):
        self.pending.append(signum)

    def __exit__(self, *exc):
        for sig, old in self.previous.items():
            signal.signal(sig, old)
        for signum in self.pending[:1]:
            handler = self.previous.get(signum)
            if callable(handler):
                handler(signum, None)
            else:  # the default action (end the process), now that the moves are done
                signal.raise_signal(signum)
        return False


def _keep(path: Path, backup: Path) -> None:
    """A copy of ``path`` at ``backup`` that survives ``path`` being replaced."""
    try:
        os.link(path, backup, follow_symlinks=False)
    except OSError:  # a file system without hard links
        if path.is_symlink():
            os.symlink(os.readlink(path), backup)
        else:
            shutil.copy2(path, backup)


def _commit(out: Path, stage: Path) -> list[Path]:
    """Move the complete set from ``stage`` into ``out``, all or nothing.

    The manifest lists old and new digests while the files move, so that every
    moment's folder passes :func:`foreign_files`; the files replaced are kept in
    ``stage`` and put back if a move fails.
    """
    new = {name: _digest(stage / name) for name in OUTPUT_FILES}
    known = _manifest(out)
    old_manifest = out / MANIFEST_FILE
    backup = stage / ".previous"
    backup.mkdir()
    had_manifest = old_manifest.is_file()
    if had_manifest:
        _keep(old_manifest, backup / MANIFEST_FILE)
    kept: list[str] = []
    moved: list[str] = []
    with _DeferredSignals():
        try:
            _write_manifest(out, {**known, **{n: sorted(set(known.get(n, [])) | {h})
                                              for n, h in new.items()}})
            for name in OUTPUT_FILES:
                target = out / name
                if target.exists() or target.is_symlink():
                    _keep(target, backup / name)
                    kept.append(name)
                os.replace(stage / name, target)
                moved.append(name)
            _write_manifest(out, {**known, **{n: [h] for n, h in new.items()}})
        except BaseException:
            for name in moved:
                if name in kept:
                    os.replace(backup / name, out / name)
                else:
                    (out / name).unlink(missing_ok=True)
            if had_manifest:
                os.replace(backup / MANIFEST_FILE, old_manifest)
            else:
                old_manifest.unlink(missing_ok=True)
            raise
    return [out / name for name in OUTPUT_FILES]


def _add_arguments(parser) -> None:
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--force", action="store_true",
                        help="overwrite files of the output names that reproduce did not write")


def _run(args) -> int:
    reproduce(args.out, progress=not args.quiet, force=args.force)
    return 0


#: ``python -m formation_lib reproduce --out DIR`` (registered by :mod:`formation_lib.__main__`).
COMMAND = Command("reproduce", "write every chapter-4 figure and table", _add_arguments, _run)
