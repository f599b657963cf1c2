"""The package's version, read from its installed metadata (``pyproject.toml`` holds it)."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version


def package_version() -> str:
    """The installed distribution's version, or ``"0+unknown"`` when not installed.

    ``pyproject.toml`` is the one place the version is written; an installed (or
    editable) ``formation_lib`` carries it in its metadata. A bare checkout on
    ``sys.path`` has no metadata, hence the local-version fallback (PEP 440) rather than
    a copy of the number that could drift.

    Returns
    -------
    str
        A PEP 440 version string, e.g. ``"0.1.0"``.
    """
    try:
        return version("formation_lib")
    except PackageNotFoundError:
        return "0+unknown"


__version__ = package_version()
