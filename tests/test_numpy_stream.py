"""numpy's normal stream in the browser equals numpy's, draw for draw (issue 22, item 2).

``book/_static/live/nprandom.mjs`` (PCG64 and numpy's ziggurat, with the tables and
starts of ``formation_lib.studies._numpy_stream``) under Node against
``np.random.default_rng(seed).standard_normal``: bit for bit (the same integer
arithmetic, the same double operations; the tail's log1p and the rejection test's exp
could differ in a last bit only on a draw within one rounding of a threshold), on seeds
across numpy's range, enough draws for each layer's rejection test and the tail.
"""

from __future__ import annotations

import base64
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from noderun import run_cases, run_module

from formation_lib.studies import _numpy_stream as ns

ROOT = Path(__file__).resolve().parent.parent
RUNNER = ROOT / "tests" / "js_nprandom_runner.mjs"


def test_tables_are_numpy_s():
    z = ns.ziggurat_tables()
    assert len(z["ki"]) == len(z["wi"]) == len(z["fi"]) == 256
    assert all(0 <= k < 2 ** 52 and k == int(k) for k in z["ki"])
    # the layers' edges grow towards the base layer's edge r, where f(r) = fi[255]
    edges = [w * 2.0 ** 52 for w in z["wi"][1:]]
    assert edges == sorted(edges) and abs(edges[-1] - z["r"]) < 1e-12
    assert z["inv_r"] == pytest.approx(1.0 / z["r"], rel=1e-15)


def test_start_is_numpy_s():
    start = ns.pcg64_start(42)
    st = np.random.PCG64(42).state["state"]
    assert int(start["state"], 16) == st["state"] and int(start["inc"], 16) == st["inc"]
    with pytest.raises(ValueError, match="seed"):
        ns.pcg64_start(-1)


def test_browser_stream_is_numpy_s(tmp_path):
    seeds = [0, 1, 7, 12345, 2 ** 31 - 2]
    n = 200_000
    z = ns.ziggurat_tables()
    streams = run_cases(RUNNER, {"tables": z, "starts": [ns.pcg64_start(s) for s in seeds],
                                 "n": n}, tmp_path)
    tails = 0
    for seed, b64 in zip(seeds, streams, strict=True):
        got = np.frombuffer(base64.b64decode(b64), "<f8")
        want = np.random.default_rng(seed).standard_normal(n)
        bad = np.nonzero(got != want)[0]
        assert not len(bad), f"seed {seed}: draw {bad[0]} is {got[bad[0]]!r}, numpy's " \
                             f"{want[bad[0]]!r} ({len(bad)} differ)"
        tails += int(np.sum(np.abs(want) > z["r"]))
    assert tails > 100, f"only {tails} tail draws: the tail is not exercised"


#: Seeds of one to five 32-bit words: every loop of SeedSequence's mixing runs.
SEEDS = [0, 1, 42, 2 ** 32 - 1, 2 ** 32, 2 ** 53 - 1, 2 ** 64 + 5, 2 ** 96 + 3, 2 ** 160 + 1,
         123456789012345678901234567890]


def test_browser_seed_sequence_is_numpy_s():
    """live/nprandom.mjs's pcg64Start (a port of numpy's SeedSequence) gives numpy's PCG64
    start for seeds of one to five words, so a reader's own seed draws numpy's stream."""
    script = ("import { pcg64Start } from './book/_static/live/nprandom.mjs';\n"
              f"const seeds = {json.dumps([str(s) for s in SEEDS])};\n"
              "console.log(JSON.stringify(seeds.map((s) => pcg64Start(BigInt(s)))));\n")
    got = json.loads(run_module(script))
    for seed, start in zip(SEEDS, got, strict=True):
        assert start == ns.pcg64_start(seed), f"seed {seed}"


def test_browser_refuses_an_inexact_seed():
    script = ("import { pcg64Start } from './book/_static/live/nprandom.mjs';\n"
              "for (const s of [2 ** 53, -1, 1.5]) {\n"
              "  try { pcg64Start(s); console.log('accepted', s); }\n"
              "  catch (e) { console.log(e.message); } }\n")
    lines = run_module(script).splitlines()
    assert len(lines) == 3 and all("seed must be an integer >= 0" in x for x in lines), lines


def test_browser_noise_is_noise_draw():
    """The engine's noise option (numpyNoise, the tables of live/ziggurat.gen.mjs) draws
    realism.Noise.draw's array exactly, for a seed no page carries."""
    from formation_lib.realism import Noise

    noise = Noise(position_std=0.01, heading_std=0.003, seed=2 ** 40 + 7)
    shape = (301, 4)
    script = ("import { numpyNoise } from './book/_static/live/nprandom.mjs';\n"
              "const draw = await numpyNoise();\n"
              f"const z = draw({shape[0]}, {shape[1]}, {json.dumps(noise.spec())});\n"
              "console.log(Buffer.from(z.buffer).toString('base64'));\n")
    got = np.frombuffer(base64.b64decode(run_module(script).strip()), "<f8")
    want = noise.draw(*shape).ravel()
    assert np.array_equal(got, want), f"{int(np.sum(got != want))} of {want.size} draws differ"


def test_ziggurat_module_is_fresh():
    """The committed tables are numpy's (tools/ziggurat_js.py --check's rule)."""
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import ziggurat_js
    finally:
        sys.path.pop(0)
    stored = ziggurat_js.read(ziggurat_js.OUT.read_text())
    assert not ziggurat_js.differences(stored, ns.ziggurat_tables()), "run make js"
