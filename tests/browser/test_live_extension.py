"""The ``live_panels`` Sphinx extension (book/_ext) and the panel's parameter mapping in
JavaScript (book/_static/live/common.mjs, under Node), without a browser."""

from __future__ import annotations

import html
import json
import math
import random
import re
import shutil
import subprocess
import sys
from types import SimpleNamespace

import pytest
from browser_support import ROOT
from docutils import nodes
from docutils.utils import new_document
from tiers import require

sys.path.insert(0, str(ROOT / "book" / "_ext"))
import live_panels  # noqa: E402

sys.path.pop(0)

import formation_lib as fl  # noqa: E402
from formation_lib.interactive import params as P  # noqa: E402

CHAPTER4 = ["line-ism", "line-pid", "line-bs", "circle-ism", "circle-pid", "circle-bs",
            "figure-eight-ism", "figure-eight-pid", "figure-eight-bs"]
PANELS = [(s, None) for s in CHAPTER4] + [(s, f) for s in ("analysis-fixed",
                                                          "analysis-variable")
                                         for f in ("ISM", "PID", "BS")]


def _attrs(markup: str) -> dict[str, str]:
    return {k: html.unescape(v) for k, v in re.findall(r'(data-[a-z-]+)="([^"]*)"', markup)}


@pytest.mark.parametrize("scenario, followers", PANELS)
def test_panel_html_carries_the_scenario_and_the_model(scenario, followers):
    """data-spec is the scenario's JSON (it loads back in Python), data-model panel_spec."""
    a = _attrs(live_panels.panel_html(scenario, followers))
    spec = json.loads(a["data-spec"])
    back = fl.scenario_from_dict(spec) if hasattr(fl, "scenario_from_dict") else None
    if back is None:
        from formation_lib.scenario import scenario_from_dict

        back = scenario_from_dict(spec)
    assert back.to_dict() == fl.load_scenario(scenario).to_dict()
    model = json.loads(a["data-model"])
    controls = P.panel_controls(scenario, followers)
    assert [c["key"] for c in model["controls"]] == [c.key for c in controls]
    for c, m in zip(controls, model["controls"], strict=True):
        assert m["label"] == c.label and m["value"] == c.value
        if c.kind == "float":
            assert (m["min"], m["max"], m["step"]) == (c.min, c.max, c.step)
        assert m["bindings"] == [b.to_dict() for b in c.bindings] and m["bindings"]
    assert a["data-scenario"] == scenario
    assert a["data-followers"].split() == model["targets"]


def test_thesis_values_only_where_the_thesis_gives_them():
    from formation_lib.thesis import data as thesis

    fixed = live_panels.thesis_values("analysis-fixed", ["ISM", "PID", "BS"])
    assert fixed["tables"] == {"convergence_time": "4.1", "separation": "4.2", "bearing": "4.3"}
    assert fixed["values"]["PID"]["bearing"]["ITAE"] == thesis.TABLES["4.3"]["PID"][3]
    assert "convergence_time" not in fixed["values"]["PID"]["separation"]  # printed "-"
    assert fixed["values"]["BS"]["separation"]["convergence_time"] == 0.77
    variable = live_panels.thesis_values("analysis-variable", ["ISM"])
    assert variable["values"]["ISM"]["bearing"]["ISE"] == thesis.TABLES["4.5"]["ISM"][0]
    assert live_panels.thesis_values("line-ism", ["F1"]) == {"tables": {}, "values": {}}


def _app():
    opts = {"repository_url": "https://github.com/o/r", "repository_branch": "main",
            "path_to_docs": "", "launch_buttons": {"binderhub_url": "https://mybinder.org",
                                                   "colab_url": "https://colab.research.google.com",
                                                   "notebook_interface": "jupyterlab"}}
    return SimpleNamespace(config=SimpleNamespace(html_theme_options=opts),
                           env=SimpleNamespace(docname="notebooks/ch5-1-realism",
                                               metadata={}))


def test_unsupported_panel_says_so_and_offers_the_launch_buttons():
    out = live_panels.cell_html(_app(), "notebooks/ch5-1-realism",
                                {"unsupported": "it needs measurement noise."})
    assert "runs in Python" in out and "measurement noise" in out
    assert "https://mybinder.org/v2/gh/o/r/main?urlpath=lab/tree/notebooks/ch5-1-realism.ipynb" \
        in out
    assert "https://colab.research.google.com/github/o/r/blob/main/notebooks/" \
           "ch5-1-realism.ipynb" in out
    assert "<input" not in out


def test_malformed_metadata_is_an_error_naming_the_key():
    with pytest.raises(ValueError, match="fl_live"):
        live_panels.cell_html(_app(), "x", {"panel": "line-ism"})
    with pytest.raises(ValueError, match="live widget must be one of"):
        live_panels.cell_html(_app(), "x", {"widget": "nope"})


def _cell(tags, meta, with_output=True):
    cell = nodes.container(nb_element="cell_code", cell_metadata={"tags": tags, **meta},
                           classes=["cell"])
    cell += nodes.container(nb_element="cell_code_source", classes=["cell_input"])
    if with_output:
        out = nodes.container(nb_element="cell_code_output", classes=["cell_output"])
        out += nodes.raw("", '<script type="application/vnd.jupyter.widget-view+json">'
                         "{}</script>", format="html")
        cell += out
    return cell


def test_tagged_cell_output_is_replaced_and_the_page_marked():
    doc = new_document("test")
    doc += _cell(["fl-live"], {"fl_live": {"panels": [{"scenario": "line-pid", "title": "PID"},
                                                      {"scenario": "line-bs", "title": "BS"}]}})
    doc += _cell(["hide-input"], {})
    app = _app()
    live_panels.replace_live_cells(app, doc)
    cells = list(doc.findall(lambda n: isinstance(n, nodes.container)
                             and n.get("nb_element") == "cell_code"))
    raw = "".join(r.astext() for r in cells[0].findall(nodes.raw))
    assert "widget-view+json" not in raw
    assert raw.count('class="fl-live"') == 2 and 'role="tablist"' in raw
    assert cells[0].children[0].get("nb_element") == "cell_code_source"  # input kept
    other = "".join(r.astext() for r in cells[1].findall(nodes.raw))
    assert "widget-view" in other                                         # untagged: as is
    assert app.env.metadata["notebooks/ch5-1-realism"]["fl_live"] is True


# ------------------------------------------------------------------ JS mapping == Python's

NODE = shutil.which("node")


def _random_values(controls, rng: random.Random) -> dict:
    values = {}
    for c in controls:
        if rng.random() < 0.3:
            continue
        if c.kind == "float":
            n = round((c.max - c.min) / c.step)
            values[c.key] = c.min + c.step * rng.randint(0, n)
        else:
            values[c.key] = rng.choice(c.options)
    return values


def test_javascript_applies_the_same_mapping_as_python():
    """common.mjs applyValues and panel.apply_values give the same scenario JSON, bit for bit,
    on every chapter-4 panel and 40 random slider settings each."""
    require(NODE, "node not found (Debian's nodejs)")
    rng = random.Random(20261217)
    cases = []
    for scenario, followers in PANELS:
        sc = fl.load_scenario(scenario)
        controls = P.panel_controls(sc, followers)
        base = live_panels.scenario_json(sc)
        model = P.panel_spec(sc, followers)
        for _ in range(40):
            values = _random_values(controls, rng)
            cases.append({"base": base, "model": model, "values": values,
                          "python": P.apply_values(base, controls, values)})
    script = (
        "import { applyValues } from " + json.dumps((ROOT / "book/_static/live/common.mjs")
                                                    .as_uri()) + ";\n"
        "let data = ''; process.stdin.on('data', d => data += d); process.stdin.on('end', () => {"
        " const cases = JSON.parse(data); const out = cases.map(c => "
        "applyValues(c.base, c.model, c.values)); process.stdout.write(JSON.stringify(out)); });")
    proc = subprocess.run([NODE, "--input-type=module", "-e", script],
                          input=json.dumps(cases), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    js = json.loads(proc.stdout)
    for case, got in zip(cases, js, strict=True):
        assert got == case["python"], (case["model"]["scenario"], case["values"])
    # and the mapping did something: some runs moved a pose by a shift in radians
    assert any(not math.isclose(c["python"]["followers"][0]["pose"][2],
                                c["base"]["followers"][0]["pose"][2]) for c in cases)
