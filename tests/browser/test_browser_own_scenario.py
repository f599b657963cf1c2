"""A reader's own scenario on a live panel (issue 22, item 6), on the built book in Chromium.

On the §4.5.1 ISM panel:

* **export, then the command line**: after a slider move, the panel's "export" button
  downloads the scenario shown as JSON; ``python -m formation_lib metrics FILE --json``
  runs that file, and the metric cells equal its numbers (at the tolerance of the
  chapter-4 panels' test: 1e-9 relative, or the run's own sensitivity);
* **load it back**: the exported file, loaded through the panel's file input, runs to the
  same cells, bit for bit (the same engine on the same scenario);
* **paste TOML**: a built-in scenario's TOML file pasted and run shows Python's metrics;
* **drop a file**: a JSON file dropped on the panel runs likewise, also one with measurement
  noise under a seed no page carries (the browser draws numpy's stream for it);
* **an invalid scenario** (``sigma_d = 0``) is refused with a message that names the field
  and its range, as Python's ``load_scenario`` refuses it;
* **back**: the panel's own scenario and controls come back.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from browser_support import ROOT
from test_browser_live import compare_with_python, open_panel

PAGE = "notebooks/ch4-5-1-fixed.html"


def _cells(panel) -> dict[str, str]:
    return panel.metrics()


def _wait(panel, n: int, what: str) -> None:
    panel.wait_render(n, what)


def _drop(page, panel, filename: str, text: str) -> None:
    """Drop a JSON file named ``filename`` holding ``text`` on the panel, as a reader does."""
    page.evaluate("""([el, name, text]) => {
        const dt = new DataTransfer();
        dt.items.add(new File([text], name, {type: "application/json"}));
        el.dispatchEvent(new DragEvent("drop", {dataTransfer: dt, bubbles: true,
                                                cancelable: true}));
    }""", [panel.handle, filename, text])


def test_export_load_paste_drop_and_refuse(book_server, new_page, tmp_path):
    import formation_lib as fl

    page, probe = new_page()
    page.goto(book_server + PAGE, wait_until="load")
    panel = open_panel(page, 0, f"{PAGE} panel 0")
    n = panel.renders()
    page.evaluate("([el]) => el.flLive.set('k', 5.5)", [panel.handle])
    _wait(panel, n, "k = 5.5")
    moved = _cells(panel)
    panel.loc.locator("details.fl-live-own > summary").click()

    # export -> the command line runs the file to the numbers shown
    with page.expect_download() as dl:
        panel.loc.locator("button[name=scenario-export]").click()
    path = tmp_path / dl.value.suggested_filename
    dl.value.save_as(path)
    assert path.suffix == ".json"
    spec_shown = panel.state()["spec"]
    assert json.loads(path.read_text()) == json.loads(spec_shown)
    cli = subprocess.run([sys.executable, "-m", "formation_lib", "metrics", str(path), "--json"],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert cli.returncode == 0, cli.stderr
    printed = json.loads(cli.stdout)["followers"]
    in_process = fl.metrics.follower_metrics(fl.simulate(fl.load_scenario(str(path))))
    for name, entry in printed.items():
        for err in ("separation", "bearing"):
            assert entry[err] == in_process[name][err]        # the CLI is formation_lib
    compare_with_python(moved, spec_shown, "ok", f"{PAGE} exported")

    # load the exported file back: the same run, bit for bit
    n = panel.renders()
    panel.loc.locator("input[name=scenario-file]").set_input_files(str(path))
    _wait(panel, n, "loading the exported file")
    assert panel.loc.get_attribute("data-source") == path.name
    assert _cells(panel) == moved
    assert panel.loc.locator("fieldset[disabled]").count() >= 1

    # paste a TOML scenario file
    toml_text = (ROOT / "formation_lib/scenarios/line-pid.toml").read_text()
    n = panel.renders()
    panel.loc.locator("textarea[name=scenario-text]").fill(toml_text)
    panel.loc.locator("button[name=scenario-run]").click()
    _wait(panel, n, "pasting line-pid.toml")
    st = panel.state()
    assert st["state"] == "ok", st["status"]
    assert json.loads(st["spec"])["name"] == "line-pid"
    shown = _cells(panel)
    assert {k.split("/")[0] for k in shown} == {"F1", "F2", "F3", "F4"}
    compare_with_python(shown, st["spec"], "ok", f"{PAGE} pasted TOML")

    # drop a JSON file on the panel
    circle = fl.load_scenario("circle-bs").to_json()
    n = panel.renders()
    _drop(page, panel, "circle-bs.json", circle)
    _wait(panel, n, "dropping circle-bs.json")
    st = panel.state()
    assert st["state"] == "ok" and json.loads(st["spec"])["name"] == "circle-bs"
    compare_with_python(_cells(panel), st["spec"], "ok", f"{PAGE} dropped JSON")

    # a scenario with measurement noise (numpy's stream for a seed no page carries). Its ISM
    # layer is widened so that the sampled layer is stable: a = T k / epsilon below 2
    # (ch5-1, "Sampled-data control and the sliding mode's limit"). Beyond it the layer
    # chatters, the formation is lost, and the run's numbers hang on the last bits of the
    # libm (the engine's and Python's differed by 2 % in ITSE on one machine): a test of
    # the chattering, not of the noise stream this part checks.
    noisy = fl.load_scenario("analysis-fixed").to_dict()
    noisy.update(name="noisy-own", duration=6.0, sampling={"rate": 50.0},
                 noise={"position_std": 0.005, "heading_std": 0.002, "seed": 2 ** 40 + 7})
    ism = next(f for f in noisy["followers"] if f["controller"]["kind"] == "ism")
    ism["controller"]["epsilon"] = 0.2
    assert ism["controller"]["k"] / ism["controller"]["epsilon"] / noisy["sampling"]["rate"] < 2
    n = panel.renders()
    _drop(page, panel, "noisy-own.json", fl.scenario_from_dict(noisy).to_json())
    _wait(panel, n, "dropping a scenario with noise")
    st = panel.state()
    assert st["state"] == "ok", st["status"]
    assert json.loads(st["spec"])["noise"]["seed"] == 2 ** 40 + 7
    compare_with_python(_cells(panel), st["spec"], "ok", f"{PAGE} dropped noisy JSON")

    # an invalid scenario: refused, the field and its range named, as Python refuses it
    bad = toml_text.replace("sigma_d = 0.5", "sigma_d = 0.0", 1)
    assert bad != toml_text
    with pytest.raises(ValueError, match=r"sigma_d must be > 0") as py_err:
        fl.scenario_from_dict(__import__("tomllib").loads(bad))
    n = panel.renders()
    panel.loc.locator("textarea[name=scenario-text]").fill(bad)
    panel.loc.locator("button[name=scenario-run]").click()
    _wait(panel, n, "pasting an invalid scenario")
    st = panel.state()
    assert st["state"] == "error"
    assert "sigma_d must be > 0" in st["status"], st["status"]
    assert str(py_err.value).split(" must be")[0] in st["status"], (str(py_err.value), st["status"])
    assert all(v == "null" for v in _cells(panel).values())

    # back to the panel
    n = panel.renders()
    panel.loc.locator("button[name=scenario-back]").click()
    _wait(panel, n, "back to the panel's scenario")
    assert panel.loc.get_attribute("data-source") == "panel"
    assert panel.loc.locator("fieldset[disabled]").count() == 0
    assert _cells(panel) == moved
    assert not probe.problems(), probe.problems()
