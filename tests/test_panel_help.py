"""Every control of every live panel carries its one-line meaning (issue 27, item 8).

The book's panels print each control's unit and meaning beside it (a tooltip never shows
on a phone); both come from ``panel_spec``. A control added without a line fails here.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest
from tiers import IN_CI

import formation_lib as fl
from formation_lib.interactive.params import CONTROL_HELP, control_help, panel_spec

KINDS = ("ism", "pid", "backstepping")


@pytest.mark.parametrize("name", sorted(fl.builtin_scenarios()))
def test_every_control_has_a_one_line_meaning(name):
    sc = fl.load_scenario(name)
    for kind in {f.controller.spec_kind for f in sc.followers}:
        for c in panel_spec(sc, kind)["controls"]:
            assert c["help"], f"{name}/{kind}: control {c['key']} has no meaning"
            assert "\n" not in c["help"] and len(c["help"]) <= 110, c["help"]


def test_a_kind_dependent_meaning_is_the_kind_s_own():
    assert control_help("variant", "pid") != control_help("variant", "backstepping")
    assert "(3.40)" in control_help("variant", "backstepping")
    assert control_help("no such control", "ism") == ""
    assert all(isinstance(v, str) or set(v) <= set(KINDS) for v in CONTROL_HELP.values())


NODE = shutil.which("node") or shutil.which("nodejs")
COMMON = Path(__file__).resolve().parent.parent / "book" / "_static" / "live" / "common.mjs"


@pytest.mark.skipif(NODE is None and not IN_CI, reason="node is not installed")
def test_a_stopped_run_is_said_once_with_when_and_why():
    """The status line of a diverged run names its time, robot and reason, each once."""
    reason = "its separation fell below sigma_min"
    info = {"kind": "diverged", "time": 3.2, "robot": "F", "reason": reason,
            "message": f"scenario 'x': robot 'F' stopped at t = 3.2 s: {reason}"}
    script = (f"import({json.dumps(COMMON.as_uri())}).then((m) => "
              f"console.log(m.errorLine({json.dumps(info)})));")
    line = subprocess.run([NODE, "--input-type=module", "-e", script], capture_output=True,
                          text=True, check=True).stdout.strip()
    assert line.count(reason) == 1 and line.count("3.2") == 1, line
    assert "t = 3.2 s" in line and "robot F" in line, line


NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"


@pytest.mark.parametrize("path", sorted(NOTEBOOKS.glob("ch4-*.ipynb")), ids=lambda p: p.stem)
def test_a_chapter_4_page_with_a_panel_links_to_it_at_its_top(path):
    """The cell after the title jumps to the panel (the page's first, #live-panel); a page
    without a panel promises none."""
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    has_panel = any("fl-live" in c.get("metadata", {}).get("tags", []) for c in cells)
    links = [i for i, c in enumerate(cells) if 'href="#live-panel"' in "".join(c["source"])]
    if has_panel:
        assert links == [1] and cells[1]["cell_type"] == "markdown", links
        assert cells[0]["cell_type"] == "markdown" and "\n# " in "\n" + "".join(cells[0]["source"])
    else:
        assert not links, f"{path.name} links to a panel it does not have"
