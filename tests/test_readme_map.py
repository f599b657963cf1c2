"""The README's map ("What is where") names every top-level folder and every top-level
module and subpackage of ``formation_lib``, each on one line, and nothing that is gone."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "formation_lib"


def _map_rows(text: str | None = None) -> dict[str, str]:
    """``{first cell: description}`` of every table row in the README's map section."""
    if text is None:
        text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = re.search(r"^## What is where\n(.*?)(?=^## )", text, re.M | re.S)
    assert section, "README.md has no '## What is where' section"
    rows = {}
    for line in section.group(1).splitlines():
        m = re.match(r"\|\s*`([^`]+)`\s*\|(.*)\|\s*$", line)
        if m:
            assert m.group(1) not in rows, f"README map names {m.group(1)!r} twice"
            rows[m.group(1)] = m.group(2).strip()
    return rows


def _tracked_top_level_folders() -> set[str]:
    """Top-level folders of the checkout that git tracks (untracked build output excluded)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                             check=True).stdout.decode()
        return {p.split("/")[0] for p in out.split("\0") if "/" in p}
    except (OSError, subprocess.CalledProcessError):
        # no git (an exported tree): every folder except the ignored ones
        ignored = {line.strip().strip("/") for line in
                   (ROOT / ".gitignore").read_text(encoding="utf-8").splitlines()}
        return {p.name for p in ROOT.iterdir() if p.is_dir() and p.name != ".git"
                and p.name not in ignored and not p.name.endswith(".egg-info")}


def _package_entries() -> set[str]:
    modules = {p.stem for p in PACKAGE.glob("*.py") if p.name != "__init__.py"}
    folders = {f"{p.name}/" for p in PACKAGE.iterdir()
               if p.is_dir() and p.name != "__pycache__" and any(p.iterdir())}
    return modules | folders


def test_every_top_level_folder_has_a_line():
    rows = _map_rows()
    missing = sorted(f"{d}/" for d in _tracked_top_level_folders() if f"{d}/" not in rows)
    assert not missing, f"README map has no line for the folders {missing}"


def test_every_module_and_subpackage_of_the_package_has_a_line():
    rows = _map_rows()
    missing = sorted(e for e in _package_entries() if e not in rows)
    assert not missing, f"README map has no line for formation_lib's {missing}"


def test_the_map_names_nothing_that_is_gone_and_says_what_each_is():
    rows = _map_rows()
    known = _package_entries() | {f"{d}/" for d in _tracked_top_level_folders()}
    stale = sorted(name for name in rows if name not in known)
    assert not stale, f"README map names what does not exist: {stale}"
    empty = sorted(name for name, what in rows.items() if len(what) < 5)
    assert not empty, f"README map lines without a description: {empty}"


def test_the_map_reader_sees_rows_and_their_descriptions():
    text = ("# X\n## What is where\n\n| folder | what |\n|---|---|\n| `tools/` | scripts |\n"
            "| `errors` | the exceptions |\n\nprose with `binder/` in it\n"
            "## Next\n| `.ci/` | x |\n")
    assert _map_rows(text) == {"tools/": "scripts", "errors": "the exceptions"}
