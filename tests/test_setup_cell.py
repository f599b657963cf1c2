"""The notebooks' Colab set-up cell (tools/setup_cell.py) and the share of hidden code.

The cell is run in a fresh IPython shell in a subprocess, once as a local kernel sees it
(no ``google.colab``) and once in a stand-in for Colab: a ``google.colab`` module that
records the widget-manager call, a ``%pip`` magic that records its line instead of
installing, and Colab's session list served on 127.0.0.1 with the address Colab records
for a notebook opened from GitHub. That address is built from ``_config.yml``'s
repository setting the way the book's "Open in Colab" button is, so the test shows the
install line following the one setting.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import urllib.parse
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import setup_cell  # noqa: E402

NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
HIDDEN_TAGS = {"remove-cell", "remove-input"}
#: Issue 21's target for the whole book: hidden code at most 7 % of the code lines.
MAX_HIDDEN_SHARE = 0.07

HARNESS = r'''
import http.server, json, os, sys, threading, types
from IPython.core.interactiveshell import InteractiveShell

source, mode, path = sys.argv[1:4]
calls = {"pip": [], "widgets": 0}
if mode == "colab":
    class Sessions(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            body = json.dumps([{"path": path, "name": "nb.ipynb"}]).encode()
            ok = self.path == "/api/sessions"
            self.send_response(200 if ok else 404)
            self.send_header("Content-Type", "application/json")
            self.end_headers()
            self.wfile.write(body if ok else b"")

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Sessions)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    os.environ["COLAB_JUPYTER_IP"] = "127.0.0.1"
    os.environ["KMP_TARGET_PORT"] = str(server.server_address[1])
    google = types.ModuleType("google")
    colab = types.ModuleType("google.colab")
    output = types.ModuleType("google.colab.output")
    def enable():
        calls["widgets"] += 1
    output.enable_custom_widget_manager = enable
    colab.output = output
    google.colab = colab
    sys.modules.update({"google": google, "google.colab": colab, "google.colab.output": output})
shell = InteractiveShell.instance()
shell.register_magic_function(lambda line: calls["pip"].append(line), "line", "pip")
result = shell.run_cell(source)
err = result.error_in_exec
print("\n@@" + json.dumps({"ok": result.success, "calls": calls,
                           "error": f"{type(err).__name__}: {err}" if err else None}))
'''


def run_setup_cell(mode: str, path: str = "", source: str = setup_cell.SOURCE
                   ) -> tuple[dict, str]:
    """Run ``source`` in a fresh IPython shell, as a local kernel or (``mode="colab"``) in
    the stand-in for Colab whose session list records ``path``; (report, printed text)."""
    env = {k: v for k, v in os.environ.items()
           if k.lower() not in ("http_proxy", "https_proxy", "all_proxy")}
    proc = subprocess.run([sys.executable, "-c", HARNESS, source, mode, path],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    printed, _, report = proc.stdout.rpartition("\n@@")
    return json.loads(report), printed


def _repository() -> tuple[str, str]:
    repo = yaml.safe_load((ROOT / "_config.yml").read_text(encoding="utf-8"))["repository"]
    return str(repo["url"]).rstrip("/"), str(repo.get("branch", "main"))


def colab_session_path(repo_url: str, branch: str, notebook: str) -> str:
    """What Colab's session list records for a notebook opened from GitHub."""
    github = f"{repo_url}/blob/{branch}/{notebook}"
    return "fileId=" + urllib.parse.quote(github, safe="")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_notebook_starts_with_the_one_setup_cell(path):
    cell = setup_cell.setup_cell(json.loads(path.read_text(encoding="utf-8")))
    assert cell is not None, f"{path.name}: the first code cell is not the Colab set-up"
    assert setup_cell.is_current(cell), (
        f"{path.name}: the set-up cell differs from tools/setup_cell.py "
        "(python tools/setup_cell.py writes it)")
    tags = set(cell["metadata"].get("tags", []))
    assert not tags & HIDDEN_TAGS, f"{path.name}: the set-up cell is removed, not collapsed"


def test_the_setup_cell_names_no_repository():
    url, _ = _repository()
    assert "github.com/" in setup_cell.SOURCE  # it reads a GitHub address ...
    assert url.split("github.com/", 1)[1] not in setup_cell.SOURCE  # ... but names none


def test_outside_colab_the_cell_does_nothing():
    report, printed = run_setup_cell("local")
    assert report == {"ok": True, "calls": {"pip": [], "widgets": 0}, "error": None}
    assert printed.strip() == ""  # so the stored (empty) outputs stay right


def test_in_colab_it_installs_from_the_configured_repository_and_branch():
    url, branch = _repository()
    path = colab_session_path(url, branch, "notebooks/ch1-unicycle.ipynb")
    report, _ = run_setup_cell("colab", path)
    assert report["ok"], report["error"]
    assert report["calls"] == {"pip": [f'install --quiet "formation_lib @ git+{url}@{branch}"'],
                               "widgets": 1}


def test_in_colab_a_fork_on_another_branch_installs_from_the_fork():
    path = colab_session_path("https://github.com/someone/fork", "draft",
                              "notebooks/ch3-3-pid.ipynb")
    report, _ = run_setup_cell("colab", path)
    assert report["calls"]["pip"] == [
        'install --quiet "formation_lib @ git+https://github.com/someone/fork@draft"']


def test_in_colab_a_notebook_not_from_github_stops_with_a_clear_error():
    report, _ = run_setup_cell("colab", "fileId=1AbCdEfGhIjKlMnOpQrStUvWxYz012345")
    assert not report["ok"]
    assert report["error"].startswith("RuntimeError:")
    assert "not a notebook on GitHub" in report["error"]
    assert "Open in Colab" in report["error"]
    assert report["calls"] == {"pip": [], "widgets": 0}


def test_the_tool_gives_a_new_notebook_the_setup_cell_first(tmp_path):
    nb = {"cells": [{"cell_type": "markdown", "id": "m1", "metadata": {}, "source": ["# T"]},
                    {"cell_type": "code", "id": "c1", "execution_count": None, "metadata": {},
                     "outputs": [], "source": ["x = 1"]}],
          "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    path = tmp_path / "new.ipynb"
    path.write_text(json.dumps(nb, indent=1) + "\n", encoding="utf-8")
    assert setup_cell.main(["--check", "--notebooks", str(tmp_path)]) == 1
    assert setup_cell.main(["--notebooks", str(tmp_path)]) == 0
    assert setup_cell.main(["--check", "--notebooks", str(tmp_path)]) == 0
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    assert [c["cell_type"] for c in cells] == ["markdown", "code", "code"]
    assert setup_cell.is_current(cells[1]) and cells[1]["id"] and cells[2]["source"] == ["x = 1"]


def hidden_code_share(paths=NOTEBOOKS) -> tuple[int, int]:
    """(hidden, total) non-blank code lines; hidden = in remove-cell / remove-input cells."""
    hidden = total = 0
    for path in paths:
        for cell in json.loads(path.read_text(encoding="utf-8"))["cells"]:
            if cell["cell_type"] != "code":
                continue
            lines = sum(1 for line in "".join(cell["source"]).splitlines() if line.strip())
            total += lines
            if set(cell.get("metadata", {}).get("tags", [])) & HIDDEN_TAGS:
                hidden += lines
    return hidden, total


def test_the_setup_cells_hide_no_code():
    setup = [setup_cell.setup_cell(json.loads(p.read_text(encoding="utf-8")))
             for p in NOTEBOOKS]
    assert all(setup)
    assert not any(set(c["metadata"].get("tags", [])) & HIDDEN_TAGS for c in setup)


def test_hidden_code_is_at_most_seven_percent_of_the_notebooks_code():
    hidden, total = hidden_code_share()
    assert hidden <= MAX_HIDDEN_SHARE * total, (
        f"{hidden} of {total} code lines ({100 * hidden / total:.1f} %) are in removed cells "
        f"(target {100 * MAX_HIDDEN_SHARE:.0f} %)")
