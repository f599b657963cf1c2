"""Sphinx extension: the footer of every page states the licences, the version and the citation.

Loaded from ``_config.yml`` (``sphinx.local_extensions``). The version is read from the
book's ``pyproject.toml`` (the one place it is written) at build time, and the links to
the licence files and the citation are built from the one repository setting
(``repository:`` in ``_config.yml``, which Jupyter Book passes on as the theme's
``repository_url`` and ``repository_branch``), so that neither is written twice.
"""

from __future__ import annotations

import html
import tomllib
from importlib import metadata
from pathlib import Path

from sphinx.application import Sphinx
from sphinx.config import Config


def book_version(root: Path) -> str:
    """The ``[project] version`` of ``root/pyproject.toml``, else the installed package's.

    A copy of the book built outside its repository (the browser tests' one-page book)
    has no ``pyproject.toml``; the ``formation_lib`` it is built with then carries the
    version in its metadata, which came from that same file.

    Parameters
    ----------
    root : Path
        The book's root folder (where ``_config.yml`` and ``pyproject.toml`` are).

    Returns
    -------
    str
        The version string, e.g. ``"0.2.0"``.
    """
    path = root / "pyproject.toml"
    if not path.is_file():
        try:
            return metadata.version("formation_lib")
        except metadata.PackageNotFoundError as exc:
            raise ValueError(f"publish: no {path} and no installed formation_lib to take the "
                             "book's version from") from exc
    try:
        return str(tomllib.loads(path.read_text(encoding="utf-8"))["project"]["version"])
    except (OSError, tomllib.TOMLDecodeError, KeyError) as exc:
        raise ValueError(f"publish: no [project] version in {path}: {exc}") from exc


def repository_file_url(theme_options: dict, name: str) -> str:
    """The address of file ``name`` of the configured repository, or ``""`` if none is set.

    Parameters
    ----------
    theme_options : dict
        ``html_theme_options`` (``repository_url``, ``repository_branch``).
    name : str
        A path relative to the repository's root, e.g. ``"LICENSE"``.
    """
    url = str(theme_options.get("repository_url") or "").rstrip("/")
    branch = str(theme_options.get("repository_branch") or "main")
    return f"{url}/blob/{branch}/{name}" if url else ""


def footer_html(version: str, theme_options: dict) -> str:
    """The footer's HTML: the two licences, the version, and how to cite the book."""

    def link(text: str, name: str) -> str:
        url = repository_file_url(theme_options, name)
        text = html.escape(text)
        return f'<a href="{html.escape(url)}">{text}</a>' if url else text

    return ('<p class="fl-footer">'
            f"Text and figures: {link('CC BY 4.0', 'LICENSE-CONTENT')}. "
            f"Code: {link('BSD 3-Clause', 'LICENSE')}. "
            f"Book and formation_lib version {html.escape(version)}. "
            f"How to cite: {link('CITATION.cff', 'CITATION.cff')}. "
            "The thesis it builds on is cited and quoted briefly, never copied at length."
            "</p>")


def set_footer(app: Sphinx, config: Config) -> None:
    options = dict(config.html_theme_options or {})
    extra = options.get("extra_footer") or ""
    options["extra_footer"] = footer_html(book_version(Path(app.confdir)), options) + extra
    config.html_theme_options = options


def setup(app: Sphinx) -> dict:
    app.connect("config-inited", set_footer)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
