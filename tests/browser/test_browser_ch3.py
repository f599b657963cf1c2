"""Chapter 3's controller-page widgets on a page built like the book's, in Chromium.

The three widgets of ch3-2 (``ism-layer``), ch3-3 (``pid-roots``) and ch3-4 (``bs-gains``),
on ``fixtures/ch3_page.md`` built with the book's ``_config.yml`` (and on the built book's
own pages when it is built). Each slider goes to both ends by keyboard (Home, End) and
back. After every move the widget redrew, its numbers changed, and they equal
``formation_lib.studies._ch3_internal``'s for the values the page reports in
``data-values``, at the tolerances of tests/test_ch3_live.py (1e-9 relative for the
engine's runs, which are not chaotic at any setting; 1e-7 for the roots, found by two
methods). The slider says its value with its unit (``aria-valuetext``). No console
error, no request off the machine.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from browser_support import BOOK_HTML, FIXTURES, ROOT, _vendor_module, require, static_server

from formation_lib.studies import _ch3_internal as c3

sys.path.insert(0, str(ROOT / "tests"))
from test_ch3_live import TOL, TOL_ROOTS  # noqa: E402

sys.path.pop(0)

KINDS = ("ism-layer", "pid-roots", "bs-gains")
BOOK_PAGES = {"ism-layer": "notebooks/ch3-2-integral-sliding-mode.html",
              "pid-roots": "notebooks/ch3-3-pid.html",
              "bs-gains": "notebooks/ch3-4-backstepping.html"}


@pytest.fixture(scope="session")
def ch3_fixture_book(tmp_path_factory) -> Path:
    """fixtures/ch3_page.md built with the book's _config.yml (executed: a text notebook)."""
    vendor = _vendor_module()
    require(vendor.up_to_date(), "vendored JavaScript missing: run `make vendor` (or make book)")
    jb = Path(sys.executable).with_name("jupyter-book")
    require(jb.is_file(), "jupyter-book is not installed next to the test interpreter")
    src = tmp_path_factory.mktemp("ch3-book")
    config = (ROOT / "_config.yml").read_text()
    config = re.sub(r"(?m)^(\s*execute_notebooks:).*$", r"\1 force", config)
    (src / "_config.yml").write_text(config)
    (src / "_toc.yml").write_text("format: jb-book\nroot: book/ch3_page\n")
    book = src / "book"
    book.mkdir()
    for name in ("_static", "_ext", "references.bib"):
        (book / name).symlink_to(ROOT / "book" / name)
    shutil.copy(FIXTURES / "ch3_page.md", book / "ch3_page.md")
    proc = subprocess.run([str(jb), "build", str(src), "-W", "-n", "--keep-going"],
                          capture_output=True, text=True, cwd=src)
    assert proc.returncode == 0, f"ch3 fixture book build failed:\n{proc.stdout[-4000:]}\n" \
                                 f"{proc.stderr[-4000:]}"
    return src / "_build" / "html"


def _quantities(w) -> dict:
    return {q.get_attribute("data-quantity"): json.loads(q.get_attribute("data-value"))
            for q in w.locator("[data-quantity]").all()}


def _check(kind: str, values: dict, q: dict, where: str) -> None:
    if kind == "pid-roots":
        py = c3.pid_roots_quantities(values["kp"], values["ki"], values["kd"])
        scale = max(1.0, abs(complex(py["root_re"], py["root_im"])))
        for key in ("root_re", "root_im", "decay_rate"):
            assert q[key] == pytest.approx(py[key], rel=TOL_ROOTS, abs=TOL_ROOTS * scale), \
                f"{where}: {key} {q[key]} vs Python {py[key]}"
    elif kind == "ism-layer":
        r, entry, band = c3.ism_layer_run(values["k"], values["lam"], values["epsilon"])
        assert q["late_band"] == pytest.approx(band, rel=TOL), f"{where}: max |S| {q} vs {band}"
        if entry is None:
            assert q["entry_time"] is None, where
        else:
            assert q["entry_time"] == pytest.approx(entry, abs=1.01 * r.t[1]), where
    else:
        _r, path = c3.bs_gains_run(values["k1"], values["k2"], values["k3"])
        assert q["V0"] == pytest.approx(path.V[0], rel=TOL), where
        assert q["V_end"] == pytest.approx(path.V[-1], abs=TOL * path.V[0]), where
        assert q["max_rise"] == pytest.approx(path.max_rise, abs=TOL * path.V[0]), where


def _wait(page, w, after: int, what: str) -> None:
    try:
        page.wait_for_function(f"(el) => Number(el.dataset.renders || 0) > {after} "
                               "&& el.flLive.idle()", arg=w.element_handle(), timeout=60_000)
    except Exception as exc:  # playwright TimeoutError
        raise AssertionError(f"no redraw within 60 s after {what}") from exc


def _drive(page, w, kind: str) -> int:
    w.scroll_into_view_if_needed()
    page.wait_for_function("(el) => Number(el.dataset.renders || 0) >= 1 && el.flLive.idle()",
                           arg=w.element_handle(), timeout=60_000)
    assert w.get_attribute("data-state") == "ok", w.locator(".fl-live-status").text_content()
    model = json.loads(w.get_attribute("data-model"))
    _check(kind, json.loads(w.get_attribute("data-values")), _quantities(w), f"{kind} start")
    before = _quantities(w)
    moves = 0
    for c in model["controls"]:
        control = w.locator(f"[name='{c['key']}']")
        label = control.get_attribute("aria-valuetext") or ""
        assert label, f"{kind} {c['key']}: no aria-valuetext"
        assert not c["unit"] or label.endswith(c["unit"]), f"{kind} {c['key']}: {label!r}"
        for key, want in (("Home", c["min"]), ("End", c["max"]), (None, c["value"])):
            if key is not None and want == c["value"]:
                continue              # already there: no input event, nothing to redraw
            n = int(w.get_attribute("data-renders"))
            if key is None:
                page.evaluate("([el, k, v]) => el.flLive.set(k, v)",
                              [w.element_handle(), c["key"], c["value"]])
            else:
                control.focus()
                page.keyboard.press(key)
                assert float(control.input_value()) == pytest.approx(want)
            _wait(page, w, n, f"{kind} {c['key']} -> {key}")
            values = json.loads(w.get_attribute("data-values"))
            q = _quantities(w)
            where = f"{kind} {json.dumps(values)}"
            assert w.get_attribute("data-state") == "ok", where
            if key is not None:
                assert q != before, f"{where}: the numbers did not change"
                moves += 1
            before = q
            _check(kind, values, q, where)
    return moves


def test_ch3_widgets_live_and_equal_to_python(ch3_fixture_book, new_page):
    with static_server(ch3_fixture_book) as url:
        page, probe = new_page()
        page.goto(url + "book/ch3_page.html", wait_until="load")
        for kind in KINDS:
            w = page.locator(f".fl-live-widget[data-widget={kind}]")
            assert w.count() == 1, f"no {kind} widget"
            assert _drive(page, w, kind) >= 5, kind
        assert not probe.problems(), probe.problems()


@pytest.mark.parametrize("kind", KINDS)
def test_ch3_pages_carry_their_widget(kind):
    # on the built book, each controller page has its live widget (skipped when not built)
    path = BOOK_HTML / BOOK_PAGES[kind]
    if not path.is_file():
        pytest.skip("the book is not built")
    assert f'data-widget="{kind}"' in path.read_text(errors="replace"), path.name
