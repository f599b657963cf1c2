"""The package as a user installs it (issue 23): sdist and wheel, in a fresh virtual environment.

From a copy of the repository's tracked files, the sdist is built, and the wheel is built
from the unpacked sdist (as ``python -m build`` does), so a file the sdist forgets fails
here. The wheel goes into a new virtual environment with the core dependencies only (pinned
by ``requirements.txt`` used as constraints), and, from a folder outside the checkout, the
installed package simulates a packaged scenario and computes its metrics (equal, to a
relative 1e-9, to the checkout's own run), reproduces chapter 4 (``python -m formation_lib
reproduce``) and reports its version. Then the extras install and import.

Offline: the dependencies are installed with ``--no-index`` from a wheelhouse in the user's
cache folder (``$XDG_CACHE_HOME/formation_lib/wheelhouse``); only when it lacks one does
``pip wheel`` fill it from the index, so a second run needs no network.

Slow (minutes: a fresh numba compile, 33 figures, the book's tool chain): ``make test``
runs it; ``make test-fast`` skips it.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
VERSION = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"][
    "version"]
SCENARIO = "line-ism"
PACKAGE_DATA = sorted(
    [p.relative_to(ROOT).as_posix() for p in (ROOT / "formation_lib/scenarios").glob("*.toml")]
    + [p.relative_to(ROOT).as_posix()
       for p in (ROOT / "formation_lib/studies/data").glob("*.npz")])
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
WHEELHOUSE = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / (
    "formation_lib/wheelhouse")

BUILD = r'''
import sys
from setuptools import build_meta
hook = {"sdist": build_meta.build_sdist, "wheel": build_meta.build_wheel}[sys.argv[1]]
print(hook(sys.argv[2]))
'''

RUN = r'''
import json, sys
import formation_lib as fl
result = fl.simulate(fl.load_scenario(sys.argv[1]))
print(json.dumps({"file": fl.__file__, "version": fl.__version__,
                  "metrics": fl.follower_metrics(result)}))
'''


def _run(cmd, cwd, timeout=1800, env=None):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env)
    assert proc.returncode == 0, f"{cmd}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def _pip_install(python: Path, *requirements, cwd: Path) -> None:
    """Install ``requirements`` (pinned by requirements.txt) from the wheelhouse, filling it
    from the index first only when it cannot satisfy them."""
    install = [python, "-m", "pip", "install", "--quiet", "-c", ROOT / "requirements.txt",
               "--no-index", "--find-links", WHEELHOUSE, *requirements]
    first = subprocess.run([str(c) for c in install], cwd=cwd, capture_output=True, text=True,
                           timeout=1800)
    if first.returncode == 0:
        return
    WHEELHOUSE.mkdir(parents=True, exist_ok=True)
    # the project's own wheel never stays in the wheelhouse: pip wheel would take a stale
    # copy of the same version for the new one, and with it the old extras
    _drop_own_wheels()
    try:
        _run([python, "-m", "pip", "wheel", "--quiet", "-c", ROOT / "requirements.txt",
              "--wheel-dir", WHEELHOUSE, *requirements], cwd=cwd)
    finally:
        _drop_own_wheels()
    _run(install, cwd=cwd)


def _drop_own_wheels() -> None:
    for stale in WHEELHOUSE.glob("formation_lib-*.whl"):
        stale.unlink()


def _tracked_copy(dest: Path) -> None:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                             check=True).stdout.decode()
        names = [n for n in out.split("\0") if n]
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("needs a git checkout (the sdist is built from the tracked files)")
    for name in names:
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """(sdist, wheel) built from a copy of the tracked files."""
    tmp = tmp_path_factory.mktemp("wheel")
    src, dist, unpacked = tmp / "src", tmp / "dist", tmp / "unpacked"
    for d in (src, dist, unpacked):
        d.mkdir()
    _tracked_copy(src)
    sdist = dist / _run([sys.executable, "-c", BUILD, "sdist", dist], cwd=src).split()[-1]
    with tarfile.open(sdist) as tar:
        tar.extractall(unpacked, filter="data")
    (top,) = unpacked.iterdir()
    wheel = dist / _run([sys.executable, "-c", BUILD, "wheel", dist], cwd=top).split()[-1]
    return sdist, wheel


@pytest.fixture(scope="module")
def venv_env(built, tmp_path_factory):
    """A fresh virtual environment with the wheel and its core dependencies only."""
    _, wheel = built
    where = tmp_path_factory.mktemp("venv") / "venv"
    _run([sys.executable, "-m", "venv", where], cwd=where.parent)
    python = where / "bin" / "python"
    _pip_install(python, wheel, cwd=where.parent)
    # Checked here, before any test installs the extras into the same environment.
    code = ("import importlib.util as u; print([m for m in ('sympy', 'ipywidgets', 'IPython', "
            "'myst_nb') if u.find_spec(m)])")
    extras_present = _run([python, "-c", code], cwd=where.parent, env=_env()).strip()
    return python, extras_present


@pytest.fixture(scope="module")
def outside(tmp_path_factory) -> Path:
    """A working folder outside the checkout, with a clean environment."""
    return tmp_path_factory.mktemp("outside")


def _env() -> dict:
    # Nothing of the checkout may leak in: no PYTHONPATH, no numba cache setting.
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}


def test_the_sdist_carries_the_scenarios_studies_data_and_licences(built):
    sdist, _ = built
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    assert set(PACKAGE_DATA) <= names, sorted(set(PACKAGE_DATA) - names)
    assert {"LICENSE", "LICENSE-CONTENT", "pyproject.toml", "README.md"} <= names


def test_the_wheel_carries_the_package_data_and_licences(built):
    _, wheel = built
    assert wheel.name.startswith(f"formation_lib-{VERSION}-")
    with zipfile.ZipFile(wheel) as whl:
        names = set(whl.namelist())
    assert set(PACKAGE_DATA) <= names, sorted(set(PACKAGE_DATA) - names)
    info = f"formation_lib-{VERSION}.dist-info"
    licences = {Path(n).name for n in names if n.startswith(info) and "LICENSE" in n}
    assert {"LICENSE", "LICENSE-CONTENT"} <= licences


def test_installed_with_core_dependencies_only(venv_env):
    _, extras_present = venv_env
    assert extras_present == "[]"


def test_installed_package_simulates_a_packaged_scenario_as_the_checkout_does(venv_env, outside):
    venv, _ = venv_env
    import formation_lib as fl

    report = json.loads(_run([venv, "-c", RUN, SCENARIO], cwd=outside, env=_env()))
    assert Path(report["file"]).resolve().is_relative_to(venv.parent.parent.resolve())
    assert not Path(report["file"]).resolve().is_relative_to(ROOT)
    here = fl.follower_metrics(fl.simulate(fl.load_scenario(SCENARIO)))
    assert report["metrics"].keys() == here.keys()
    for robot, kinds in here.items():
        for kind, values in kinds.items():
            for name, value in values.items():
                got = report["metrics"][robot][kind][name]
                if value is None or (isinstance(value, float) and not math.isfinite(value)):
                    assert got == value or got is None, (robot, kind, name)
                else:
                    assert got == pytest.approx(value, rel=1e-9, abs=1e-12), (robot, kind, name)


def test_installed_package_reproduces_chapter_4(venv_env, outside):
    venv, _ = venv_env
    from formation_lib.thesis.reproduce import OUTPUT_FILES

    out = outside / "reproduce-out"
    _run([venv, "-m", "formation_lib", "reproduce", "--out", out], cwd=outside, env=_env())
    written = sorted(p.name for p in out.iterdir() if p.name in OUTPUT_FILES)
    assert written == sorted(OUTPUT_FILES)
    figures = sorted(out.glob("fig-4.*.png"))
    tables = sorted(out.glob("table-4.*.csv"))
    assert len(figures) == 33 and len(tables) == 5
    assert all(p.read_bytes()[:8] == PNG_MAGIC for p in figures)
    for table in tables:
        rows = list(csv.reader(table.open(encoding="utf-8")))
        assert len(rows) > 1, table.name
        numbers = [c for row in rows[1:] for c in row[1:]]
        assert numbers and all(math.isfinite(float(c)) for c in numbers if c), table.name


def test_installed_version_is_the_metadata_and_pyproject(venv_env, outside):
    venv, _ = venv_env
    shown = _run([venv, "-m", "formation_lib", "--version"], cwd=outside, env=_env()).strip()
    meta = _run([venv, "-c", "import importlib.metadata as m; print(m.version('formation_lib'))"],
                cwd=outside, env=_env()).strip()
    assert shown == f"formation_lib {meta}" and meta == VERSION


def test_the_extras_install_and_import(venv_env, built, outside):
    venv, _ = venv_env
    _, wheel = built
    _pip_install(venv, f"formation_lib[symbolic,interactive,book] @ {wheel.as_uri()}",
                 cwd=outside)
    modules = ("formation_lib.symbolic", "formation_lib.interactive", "formation_lib.studies",
               "sympy", "ipywidgets", "PIL", "jupyter_book", "myst_nb", "nbval", "sphinx_proof",
               "sphinx_exercise", "sphinxcontrib.bibtex", "pylatexenc", "jupyterlab", "voila")
    code = f"import importlib; [importlib.import_module(m) for m in {modules!r}]; print('ok')"
    assert _run([venv, "-c", code], cwd=outside, env=_env()).strip() == "ok"
