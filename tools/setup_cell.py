"""The notebooks' Colab set-up cell: written here once, copied into every notebook.

Every notebook's first code cell is :data:`SOURCE`. Outside Colab it does nothing (a local
kernel, Binder and Voila have ``formation_lib`` installed already, by ``make venv`` or
``binder/``). In Colab, which opens a notebook from GitHub without the rest of the
repository, it installs ``formation_lib`` from the repository and branch that notebook
was opened from and turns on Colab's widget manager.

Why the cell asks Colab rather than naming the repository: the URL is written once, in
``_config.yml`` (``repository:``), so that moving the book is one edit. The book's "Open in
Colab" buttons are built from that setting, Colab records the GitHub address it opened in
its session list (the local Jupyter server's ``/api/sessions``, at ``COLAB_JUPYTER_IP`` and
``KMP_TARGET_PORT``), and the cell reads it back. A build-time substitution could not reach
Colab (Colab fetches the committed notebook from GitHub, not the built book), and a module
of our own could not be imported before the package that would carry it is installed. A
notebook opened some other way (uploaded, from Drive) stops with a message saying how to
open it instead.

In the book the cell is collapsed (``hide-input``), not removed: a reader can see what
runs. In JupyterLab (``jupyter.source_hidden``) and Colab (``cellView: form``, whose title
is the ``# @title`` line) it is collapsed too.

Usage::

    python tools/setup_cell.py           # write SOURCE into every notebook's set-up cell
                                         # (a notebook without one gets it first)
    python tools/setup_cell.py --check   # exit 1 unless every notebook carries it
"""

from __future__ import annotations

import argparse
import json
import sys
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"

SOURCE = '''\
# @title Colab set-up (elsewhere this cell does nothing)
# In Colab: install formation_lib from the GitHub repository and branch this notebook was
# opened from (the book's "Open in Colab" button), as Colab's session list records them.
import sys

if "google.colab" in sys.modules:
    import json, os, re, urllib.parse, urllib.request
    from google.colab import output

    api = "http://{COLAB_JUPYTER_IP}:{KMP_TARGET_PORT}/api/sessions".format_map(os.environ)
    opened = urllib.parse.unquote(json.load(urllib.request.urlopen(api))[0]["path"])
    github = re.search(r"github\\.com/([^/]+/[^/]+)/blob/([^/]+)/", opened)
    if github is None:
        raise RuntimeError(f"{opened!r} is not a notebook on GitHub, so the repository to "
                           "install formation_lib from is unknown: open this notebook with "
                           "the book's 'Open in Colab' button")
    %pip install --quiet "formation_lib @ git+https://github.com/{github[1]}@{github[2]}"
    output.enable_custom_widget_manager()'''

#: Tags of the set-up cell: collapsed in the book, never removed (nbval compares its
#: output, which is empty outside Colab).
TAGS = ["hide-input"]
#: The tags the earlier, removed set-up cell carried, replaced by :data:`TAGS`.
OLD_TAGS = {"remove-cell", "remove-input"}


def is_setup_cell(cell: dict) -> bool:
    """True for a notebook's Colab set-up cell (this one, or the earlier version)."""
    text = "".join(cell.get("source", ""))
    return cell.get("cell_type") == "code" and "google.colab" in text


def setup_cell(nb: dict) -> dict | None:
    """The first code cell of ``nb`` when it is the set-up cell, else ``None``."""
    code = [c for c in nb["cells"] if c.get("cell_type") == "code"]
    return code[0] if code and is_setup_cell(code[0]) else None


def apply(cell: dict) -> None:
    """Make ``cell`` the set-up cell: :data:`SOURCE`, :data:`TAGS`, collapsed everywhere."""
    lines = SOURCE.splitlines(keepends=True)
    cell["source"] = lines
    meta = cell.setdefault("metadata", {})
    tags = [t for t in meta.get("tags", []) if t not in OLD_TAGS and t not in TAGS]
    meta["tags"] = TAGS + tags
    meta["cellView"] = "form"
    meta.setdefault("jupyter", {})["source_hidden"] = True


def is_current(cell: dict) -> bool:
    """True when ``cell`` already is what :func:`apply` makes of it."""
    meta = cell.get("metadata", {})
    return ("".join(cell.get("source", "")) == SOURCE
            and meta.get("tags", [])[:len(TAGS)] == TAGS
            and not OLD_TAGS & set(meta.get("tags", []))
            and meta.get("cellView") == "form"
            and meta.get("jupyter", {}).get("source_hidden") is True)


def notebooks(folder: Path = NOTEBOOKS) -> list[Path]:
    return sorted(folder.glob("*.ipynb"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true",
                        help="exit 1 unless every notebook carries the set-up cell")
    parser.add_argument("--notebooks", type=Path, default=NOTEBOOKS, metavar="DIR",
                        help="the folder of notebooks (default: notebooks/)")
    args = parser.parse_args(argv)
    stale = []
    for path in notebooks(args.notebooks):
        text = path.read_text(encoding="utf-8")
        nb = json.loads(text)
        cell = setup_cell(nb)
        if cell is not None and is_current(cell):
            continue
        if args.check:
            stale.append(f"{path.name}: " + ("no set-up cell first" if cell is None else
                                             "set-up cell differs from tools/setup_cell.py"))
            continue
        if cell is None:  # a new notebook: the set-up cell goes before its first code cell
            cell = {"cell_type": "code", "execution_count": None, "metadata": {},
                    "outputs": [], "source": []}
            if (nb["nbformat"], nb.get("nbformat_minor", 0)) >= (4, 5):
                cell = {"id": uuid.uuid4().hex[:8], **cell}
            first = next((i for i, c in enumerate(nb["cells"]) if c["cell_type"] == "code"),
                         len(nb["cells"]))
            nb["cells"].insert(first, cell)
        apply(cell)
        out = json.dumps(nb, indent=1, ensure_ascii=False) + ("\n" if text.endswith("\n")
                                                             else "")
        path.write_text(out, encoding="utf-8")
        print(f"setup_cell: {path.name}")
    for line in stale:
        print(f"setup_cell: {line}", file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
