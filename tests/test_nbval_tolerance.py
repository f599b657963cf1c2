"""The numeric rule nbval compares notebook outputs by (tools/nbval_tolerance.py)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _load():
    spec = importlib.util.spec_from_file_location(
        "nbval_tolerance", ROOT / "tools" / "nbval_tolerance.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


tol = _load()


@pytest.mark.parametrize("stored, fresh", [
    ("0.1234567890123456", "0.1234567890123457"),          # last-bit change
    ("slope 2.000000000000001 m/s", "slope 1.9999999999999998 m/s"),
    ("np.float64(1.5e-17)", "np.float64(3.2e-16)"),         # both below the floor
    ("[1.0, 2.0, nan]", "[1.0, 2.0, nan]"),
    ("ISE 1.23e+04", "ISE 12300.000000001"),
    ("section 4.5.1: 0.5.", "section 4.5.1: 0.5000000000001."),
])
def test_close_texts_agree(stored, fresh):
    assert tol.texts_close(stored, fresh)


@pytest.mark.parametrize("stored, fresh", [
    ("0.123", "0.124"),                     # a displayed digit changed
    ("0.1234567890", "0.1234567900"),       # 8e-9 relative: above RTOL
    ("41 runs", "42 runs"),                 # integers are exact
    ("ISM best", "BS best"),                # the words are exact
    ("[1.0, 2.0]", "[1.0, 2.0, 3.0]"),      # as many numbers
    ("inf", "1e308"),
    ("nan", "0.0"),
    ("error 0.0 m", "error -0.0 m"),        # signed zero, fresh
    ("S = [-0.  1.]", "S = [-0.  1.]"),     # signed zero, even stored identically
    ("section 4.5.1", "section 4.5.2"),     # a label is text
])
def test_different_texts_disagree(stored, fresh):
    assert not tol.texts_close(stored, fresh)


def test_the_rule_is_relative_with_a_floor():
    a = 1234.5678
    assert tol.numbers_close(repr(a), repr(a * (1 + 0.9 * tol.RTOL)))
    assert not tol.numbers_close(repr(a), repr(a * (1 + 1.1 * tol.RTOL)))
    assert tol.numbers_close("0.0", repr(0.9 * tol.ATOL))
    assert not tol.numbers_close("0.0", repr(1.1 * tol.ATOL))


@pytest.mark.parametrize("text, zeros", [
    ("x = -0.0", ["-0.0"]), ("[-0. , 1.]", ["-0."]), ("-0e+00", ["-0e+00"]),
    ("lateral error -0.000000 m", ["-0.000000"]), ("-0.5", []), ("x - 0.0", []),
    ("ch1-0", []), ("-0.05", []), ("1e-0", []),
])
def test_signed_zeros(text, zeros):
    assert tol.signed_zeros(text) == zeros


def test_operators_stay_in_the_text():
    skeleton, numbers = tol.split_numbers("x-1 = [-2.5, +3e-4] in F1 (4.5.1).")
    assert numbers == ["1", "-2.5", "+3e-4"]
    assert "".join(a + b for a, b in zip(skeleton, numbers + [""])) == \
        "x-1 = [-2.5, +3e-4] in F1 (4.5.1)."


def test_align_replaces_only_agreeing_texts():
    ref = [{"output_type": "stream", "name": "stdout", "text": "e = 0.30000000000000004\n"},
           {"output_type": "execute_result", "data": {"text/plain": "2.0"}, "metadata": {}}]
    test = [{"output_type": "stream", "name": "stdout", "text": "e = 0.3\n"},
            {"output_type": "execute_result", "data": {"text/plain": "2.5"}, "metadata": {}}]
    aligned = tol.align_numbers(test, ref, skip=("metadata",), sanitize=lambda s: s)
    assert aligned[0]["text"] == ref[0]["text"]
    assert aligned[1]["data"]["text/plain"] == "2.5"
    assert test[0]["text"] == "e = 0.3\n"          # the fresh outputs are not modified


def _stored_texts():
    for nb in sorted((ROOT / "notebooks").glob("*.ipynb")):
        for index, cell in enumerate(json.loads(nb.read_text())["cells"]):
            for output in cell.get("outputs", []):
                texts = [output["text"]] if "text" in output else []
                texts += [v for k, v in output.get("data", {}).items()
                          if "image" not in k and "widget" not in k]
                for text in texts:
                    yield nb.name, index, "".join(text) if isinstance(text, list) else str(text)


def test_no_stored_output_shows_a_signed_zero():
    found = [(nb, i, tol.signed_zeros(t)) for nb, i, t in _stored_texts() if tol.signed_zeros(t)]
    assert not found, f"signed zeros in stored outputs (notebook, cell, zeros): {found}"


def test_nbval_uses_the_rule():
    nbval_plugin = pytest.importorskip("nbval.plugin")
    tol.install()
    assert getattr(nbval_plugin.IPyNbCell.compare_outputs, "_numeric_tolerance", False)
