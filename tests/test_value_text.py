"""What a screen reader says for a live slider (book/_static/live/common.mjs' valueText),
under Node: "name = value unit", the unit once (issue 26, item 3)."""

from __future__ import annotations

import json

from noderun import run_module

CASES = [
    # (label, value shown, unit, spoken)
    ("k", "2.5", "1/s", "k = 2.5 1/s"),
    ("v (m/s)", "1.0", "m/s", "v = 1.0 m/s"),              # the label's own unit, once
    ("ε", "0.010", "", "ε = 0.010"),                        # no unit
    ("log₁₀ rate (Hz)", "100 Hz", "log10 Hz", "log₁₀ rate = 100 Hz"),  # the readout's unit
    ("leader ω", "-0.50", "rad/s", "leader ω = -0.50 rad/s"),
    ("σ_d (m)", "1e-3", "m", "σ_d = 1e-3 m"),
]


def test_value_text():
    script = ("import { valueText } from './book/_static/live/common.mjs';\n"
              f"const cases = {json.dumps([c[:3] for c in CASES], ensure_ascii=False)};\n"
              "console.log(JSON.stringify(cases.map(([l, v, u]) => valueText(l, v, u))));\n")
    got = json.loads(run_module(script))
    assert got == [c[3] for c in CASES]
