"""The live panels of the static book (book/_static/live/), in Chromium, offline.

On every live panel of the built book (``_build/html``) and of a fixture page built with
the book's configuration (``fixtures/live_page.md``), each slider goes to both ends and to
the middle, by mouse and by keyboard; each dropdown through its options. After each move:

* the panel redrew (its ``data-renders`` and ``data-draws`` counters moved on);
* the metric cells changed when the scenario did, and never show NaN;
* the values shown equal formation_lib's on the panel's ``data-spec``: ``simulate`` and
  ``follower_metrics`` run in this process on that JSON (indices within 1e-9 relative,
  convergence times within one step), and a run Python stops is one the panel reports as
  stopped;
* no console error, no request off the machine.

One touch drag on a 390 px wide viewport moves a slider. The chapter-1 and chapter-2
widgets are checked against formation_lib's kinematics and geometry.

Waiting: every redraw raises an event (``fl-live-render``), which the tests wait for; the
time limit is calibrated on the first render of the page (40 times it, at least 20 s), so
a slow machine waits longer rather than failing, and a failure says which limit it hit.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import pytest
from browser_support import (
    BOOK_HTML,
    FIXTURES,
    LOOSE_COMPARISONS,
    ROOT,
    PageProbe,
    _vendor_module,
    require,
    static_server,
)

RENDERS_JS = "(el) => Number(el.dataset.renders || 0)"
METRICS_JS = """(el) => Object.fromEntries([...el.querySelectorAll('td[data-metric]')]
                  .map(td => [td.dataset.metric, td.dataset.value]))"""
TABLE_TEXT_JS = "(el) => el.querySelector('.fl-live-metrics')?.textContent || ''"


def live_pages(html_dir: Path) -> list[tuple[str, int]]:
    """``(page, number of .fl-live panels)`` for every page of a build that has panels."""
    out = []
    for path in sorted(html_dir.rglob("*.html")):
        if "_static" in path.parts or "_sources" in path.parts:
            continue
        n = len(re.findall(r'class="fl-live"', path.read_text(errors="replace")))
        if n:
            out.append((path.relative_to(html_dir).as_posix(), n))
    return out


@pytest.fixture(scope="session")
def live_fixture_book(tmp_path_factory) -> Path:
    """fixtures/live_page.md built with the book's _config.yml (executed: a text notebook)."""
    vendor = _vendor_module()
    require(vendor.up_to_date(), "vendored JavaScript missing: run `make vendor` (or make book)")
    require((ROOT / "book/_static/live/engine/index.mjs").is_file(),
            "the browser engine (book/_static/live/engine/) is missing")
    jb = Path(sys.executable).with_name("jupyter-book")
    require(jb.is_file(), "jupyter-book is not installed next to the test interpreter")
    src = tmp_path_factory.mktemp("live-book")
    config = (ROOT / "_config.yml").read_text()
    config = re.sub(r"(?m)^(\s*execute_notebooks:).*$", r"\1 force", config)
    (src / "_config.yml").write_text(config)
    (src / "_toc.yml").write_text("format: jb-book\nroot: book/live_page\n")
    book = src / "book"
    book.mkdir()
    for name in ("_static", "_ext", "references.bib"):
        (book / name).symlink_to(ROOT / "book" / name)
    shutil.copy(FIXTURES / "live_page.md", book / "live_page.md")
    proc = subprocess.run([str(jb), "build", str(src), "-W", "-n", "--keep-going"],
                          capture_output=True, text=True, cwd=src)
    assert proc.returncode == 0, f"live fixture book build failed:\n{proc.stdout[-4000:]}\n" \
                                 f"{proc.stderr[-4000:]}"
    return src / "_build" / "html"


# ------------------------------------------------------------------ Python's numbers


#: How far the sensitivity probe moves every follower's start (m): a few units in the last
#: place of the coordinates, the size of the differences between JavaScript's and numpy's
#: sin, cos and atan2.
PROBE = 1e-15
#: The comparison allows this many times the probe's effect (and never less than 1e-9).
SENSITIVITY_FACTOR = 100.0


def _run(spec: dict):
    import formation_lib as fl
    from formation_lib.interactive.panel import formation_warning
    from formation_lib.metrics import follower_metrics
    from formation_lib.scenario import scenario_from_dict

    sc = scenario_from_dict(spec)
    result = fl.simulate(sc)
    return sc, follower_metrics(result), formation_warning(result)


@lru_cache(maxsize=512)
def python_metrics(spec_json: str) -> dict | str:
    """formation_lib's metrics on a panel's data-spec (or the message of a stopped run)."""
    from formation_lib.errors import SimulationDiverged

    spec = json.loads(spec_json)
    try:
        sc, metrics, warning = _run(spec)
    except SimulationDiverged as exc:
        return f"stopped: {exc}"
    except ValueError as exc:
        return f"invalid: {exc}"
    fractional = any(f["controller"].get("kind") == "ism"
                     and f["controller"].get("q", 1) != f["controller"].get("p", 1)
                     for f in spec["followers"])
    return {"dt": sc.dt, "metrics": metrics, "unstable": warning, "fractional": fractional}


@lru_cache(maxsize=512)
def python_probe(spec_json: str) -> dict | None:
    """The metrics when every follower starts PROBE m away (the run's own sensitivity to
    last-bit differences, which sets the tolerance of the comparison); None when that run
    stops."""
    from formation_lib.errors import SimulationDiverged

    probe = json.loads(spec_json)
    for f in probe["followers"]:
        f["pose"] = [f["pose"][0] + PROBE, f["pose"][1] - PROBE, f["pose"][2]]
    try:
        return _run(probe)[1]
    except (SimulationDiverged, ValueError):
        return None


#: Relative tolerance on runs of an ISM with q/p < 1: |e|^(q/p) is not Lipschitz at e = 0,
#: so last-bit differences of pow() at every step (not only at the start, which is what
#: the probe moves) grow; measured up to 2e-5 on the figure-eight with q/p = 1/3.
FRACTIONAL_TOLERANCE = 1e-4


def _tolerance(want, moved) -> float | None:
    """The relative tolerance of one value: 1e-9, or 100 times Python's own spread when its
    start moves by a few units in the last place; None when that probe run stopped (no digit
    of such a run is reproducible: the value is not compared, and the test output says so)."""
    if moved is None:
        return None
    spread = abs(moved - want) / max(abs(want), 1e-300)
    return max(1e-9, SENSITIVITY_FACTOR * spread)


def _disagreements(shown: dict[str, str], py: dict, probed: dict | None,
                   with_probe: bool) -> tuple[list[str], int, list[str]]:
    """``(problems, values compared looser than 1e-9, values not compared)``.

    Without the probe (``with_probe`` false) every value is held to the tightest rule:
    1e-9 relative (FRACTIONAL_TOLERANCE for a fractional ISM) and convergence times within
    one step. Each tolerance with the probe is at least that wide, so a panel that passes
    this passes the rule with the probe too, and the probe run is needed only when it fails.
    """
    problems, loose, skipped = [], 0, []
    for cell, raw in shown.items():
        name, err, key = cell.split("/")
        want = py["metrics"][name][err][key]
        moved = probed[name][err][key] if with_probe and probed is not None else None
        got = json.loads(raw)
        if key == "convergence_time":
            if with_probe and probed is not None and (moved is None) != (want is None):
                loose += 1
                continue                     # the probe flips it: not a reliable number
            slack = 1.0001 * py["dt"] + (0.0 if moved is None or want is None
                                         else SENSITIVITY_FACTOR * abs(moved - want))
            if (want is None) != (got is None) or (want is not None and abs(got - want) > slack):
                problems.append(f"{cell}: shown {got}, Python {want} (allowed {slack:g} s)")
            continue
        tol = _tolerance(want, moved) if with_probe else 1e-9
        if tol is None:
            skipped.append(cell)
            continue
        if py["fractional"]:
            tol = max(tol, FRACTIONAL_TOLERANCE)
        loose += tol > 1e-9
        if got is None or not math.isclose(got, want, rel_tol=tol, abs_tol=1e-12):
            problems.append(f"{cell}: shown {got!r}, Python {want!r} (relative tolerance "
                            f"{tol:.2g}" + (f" from the probe: {moved!r})" if with_probe
                                            else ")"))
    return problems, loose, skipped


def compare_with_python(shown: dict[str, str], spec_json: str, state: str, where: str) -> None:
    """Every metric cell equals formation_lib's value on the same scenario.

    Within 1e-9 relative on a well-conditioned run; where Python's own result moves when
    the start moves by a few units in the last place (a stiff transient, a diverging law),
    within 100 times that movement; with a fractional-power ISM, within FRACTIONAL_TOLERANCE.
    Convergence times within one step (or the probe's spread). The probe run (a second
    simulation) is made only when a value misses the tightest of these rules: the verdict
    is the same, and most moves need one simulation, not two.
    """
    py = python_metrics(spec_json)
    if isinstance(py, str):
        assert state == "error", f"{where}: Python: {py}; the panel shows a completed run"
        assert all(v == "null" for v in shown.values()), \
            f"{where}: a stopped run must not show numbers: {shown}"
        return
    assert state == "ok", f"{where}: the panel reports an error but Python completes the run"
    if py["unstable"]:
        status = panel_status.get(where.split(", ")[0], "")
        assert "not kept" in status, f"{where}: Python: {py['unstable']}; panel: {status!r}"
    problems, loose, skipped = _disagreements(shown, py, None, with_probe=False)
    if problems:
        problems, loose, skipped = _disagreements(shown, py, python_probe(spec_json),
                                                  with_probe=True)
    for cell in skipped:
        LOOSE_COMPARISONS.append(f"{where}, {cell}: not compared (Python's probe run, "
                                 "its start moved by a few ulps, stopped)")
    if loose:
        LOOSE_COMPARISONS.append(f"{where}: {loose} values compared at the run's own "
                                 f"sensitivity (100 x Python's spread under a probe of the "
                                 f"start, or {FRACTIONAL_TOLERANCE:g} for a fractional ISM)")
    assert not problems, f"{where}: the panel disagrees with formation_lib:\n  " + \
        "\n  ".join(problems[:12])


# ------------------------------------------------------------------ driving a panel


class Panel:
    """One .fl-live element on a page, with a calibrated wait for its redraws."""

    def __init__(self, page, locator, where: str):
        self.page, self.loc, self.where = page, locator, where
        self.handle = locator.element_handle()
        self.limit_ms = 20_000.0

    def renders(self) -> int:
        return self.page.evaluate(RENDERS_JS, self.handle)

    def wait_render(self, after: int, what: str) -> None:
        try:
            # a redraw after the move, and none pending (several key presses may queue runs)
            self.page.wait_for_function(
                f"(el) => Number(el.dataset.renders || 0) > {after} && el.flLive.idle()",
                arg=self.handle, timeout=self.limit_ms)
        except Exception as exc:  # playwright TimeoutError
            raise AssertionError(
                f"{self.where}: no redraw within {self.limit_ms / 1000:.0f} s after {what} "
                "(limit calibrated as 40 x the page's first render, at least 20 s)") from exc

    def calibrate(self) -> None:
        t = self.page.evaluate("(el) => el.flLive && el.flLive.lastTimings", self.handle) or {}
        first = float(t.get("roundTrip") or 0.0) + float(t.get("draw") or 0.0)
        self.limit_ms = max(20_000.0, 40.0 * first)

    def state(self) -> dict:
        return self.page.evaluate("""(el) => ({state: el.dataset.state, spec: el.dataset.spec,
            draws: el.flLive.figures.draws, status: el.querySelector('.fl-live-status')
            .textContent, error: el.dataset.error || null})""", self.handle)

    def metrics(self) -> dict[str, str]:
        return self.page.evaluate(METRICS_JS, self.handle)


def open_panel(page, index: int, where: str) -> Panel:
    """Show the index-th .fl-live of the page (selecting its tab) and wait for its first run."""
    loc = page.locator(".fl-live").nth(index)
    handle = loc.element_handle()
    tab_index = page.evaluate("""(el) => {
        const pane = el.closest('[role=tabpanel]');
        if (!pane) return -1;
        return [...pane.parentElement.querySelectorAll(':scope > [role=tabpanel]')].indexOf(pane);
    }""", handle)
    if tab_index >= 0:
        group = loc.locator("xpath=ancestor::div[contains(@class,'fl-live-group')][1]")
        group.locator("[role=tab]").nth(tab_index).click()
    loc.scroll_into_view_if_needed()
    panel = Panel(page, loc, where)
    try:
        page.wait_for_function("(el) => Number(el.dataset.renders || 0) >= 1", arg=handle,
                               timeout=120_000)
    except Exception as exc:
        raise AssertionError(f"{where}: the panel did not draw its first run within 120 s "
                             "(engine loading and first run)") from exc
    panel.calibrate()
    return panel


#: The last status line of each panel (by its description), for compare_with_python.
panel_status: dict[str, str] = {}


def check_move(panel: Panel, before: dict, before_metrics: dict, what: str) -> tuple[dict, dict]:
    """After a move: redrawn, metrics changed if the scenario did, equal to Python's."""
    now = panel.state()
    shown = panel.metrics()
    where = f"{panel.where}, {what}"
    text = panel.page.evaluate(TABLE_TEXT_JS, panel.handle)
    assert "NaN" not in text and "Infinity" not in text, f"{where}: NaN in the table: {text}"
    if now["state"] == "ok":
        assert now["draws"] > before["draws"], f"{where}: the figures did not redraw"
        if now["spec"] != before["spec"] and before["state"] == "ok":
            assert shown != before_metrics, f"{where}: the scenario changed, the metrics did not"
    else:
        assert now["status"].strip(), f"{where}: an error state without a message"
        # every slider position is a valid scenario (params.VALID_RANGES): a run may stop,
        # but the engine never refuses what a control can set
        kind = json.loads(now["error"] or "{}").get("kind")
        assert kind != "invalid", f"{where}: a control reached an invalid scenario: " \
                                  f"{now['status']}"
        assert "\n" not in now["status"].strip(), f"{where}: the message is not one line"
    panel_status[panel.where] = now["status"]
    compare_with_python(shown, now["spec"], now["state"], where)
    return now, shown


def slider_targets(c: dict) -> list[tuple[str, float]]:
    lo, hi, step = c["min"], c["max"], c["step"]
    n = round((hi - lo) / step)
    mid = lo + step * (n // 2)
    return [("min", lo), ("max", hi), ("middle", mid)]


def exercise_panel(page, panel: Panel) -> int:
    """Every control of the panel through its positions; returns the number of moves.

    Every slider goes to its minimum, its maximum and its middle, and every choice of a
    drop-down is taken, each move checked against Python. The first slider goes there by
    mouse and again by keyboard; the later ones alternate between the two (the sliders
    are native range inputs, so what depends on the book's code, an input event at each
    value, is the same either way, while every move costs an engine run and a redraw).
    """
    model = json.loads(panel.loc.get_attribute("data-model"))
    state, shown = panel.state(), panel.metrics()
    moves = 0
    sliders_seen = 0
    for c in model["controls"]:
        sel = f"[name='{c['key']}']"
        control = panel.loc.locator(sel).first
        control.scroll_into_view_if_needed()
        if c["kind"] != "float":
            for option in [o for o in c["options"] if o != c["value"]] + [c["value"]]:
                n = panel.renders()
                control.select_option(option)
                panel.wait_render(n, f"{c['key']} = {option}")
                state, shown = check_move(panel, state, shown, f"{c['key']} = {option}")
                moves += 1
            continue
        box = control.bounding_box()
        assert box and box["height"] >= 44, \
            f"{panel.where}: slider {c['key']} is {box and box['height']} px tall (< 44 px)"
        y = box["y"] + box["height"] / 2
        by_mouse = sliders_seen == 0 or sliders_seen % 2 == 1
        by_keyboard = sliders_seen % 2 == 0
        sliders_seen += 1
        for label, value in slider_targets(c) if by_mouse else []:
            # by mouse: a click at the left end, the right end, the middle of the track
            frac = {"min": 0.0, "max": 1.0, "middle": 0.5}[label]
            x = box["x"] + 1 + frac * (box["width"] - 2)
            if label != "middle" and float(control.input_value()) == pytest.approx(value):
                continue  # already there: no input event, nothing to redraw
            n = panel.renders()
            page.mouse.click(x, y)
            got = float(control.input_value())
            if label != "middle":
                assert got == pytest.approx(value), f"{c['key']}: mouse to {label} gave {got}"
            panel.wait_render(n, f"mouse: {c['key']} to {label}")
            state, shown = check_move(panel, state, shown, f"mouse: {c['key']} to {label}")
            moves += 1
        for label, value in slider_targets(c) if by_keyboard else []:
            # by keyboard: Home, End, and from Home the arrow key to the middle
            control.focus()
            if float(control.input_value()) == pytest.approx(value):
                continue
            n = panel.renders()
            if label == "min":
                page.keyboard.press("Home")
            elif label == "max":
                page.keyboard.press("End")
            else:
                page.keyboard.press("Home")
                for _ in range(round((value - c["min"]) / c["step"])):
                    page.keyboard.press("ArrowRight")
            got = float(control.input_value())
            assert got == pytest.approx(value, abs=1e-9 + 1e-9 * abs(value)), \
                f"{c['key']}: keyboard to {label} gave {got}, want {value}"
            panel.wait_render(n, f"keyboard: {c['key']} to {label}")
            state, shown = check_move(panel, state, shown, f"keyboard: {c['key']} to {label}")
            moves += 1
        # back to the scenario's value (later sliders start from the thesis' conditions)
        n = panel.renders()
        panel.page.evaluate("([el, k, v]) => el.flLive.set(k, v)",
                            [panel.handle, c["key"], c["value"]])
        panel.wait_render(n, f"{c['key']} back to {c['value']}")
        state, shown = panel.state(), panel.metrics()
    return moves


class PanelPages:
    """The page whose panels the tests exercise, loaded once for all of them: the tests of
    one page (one per panel) run one after another on one worker (``XDIST_GROUP_PARAM``,
    tests/browser/conftest.py), and each exercises its own panel on the same load. A panel
    is only started when it is first shown, and every control is set back to the
    scenario's value after its moves, so each panel starts from the thesis' values as on a
    fresh load; the page's probe holds everything the page did since it was loaded."""

    def __init__(self, browser):
        self.browser = browser
        self.url: str | None = None
        self.ctx = self.page = self.probe = None

    def get(self, url: str):
        """``(page, probe)`` of ``url`` (fresh context, ``load`` event), loaded if needed."""
        if url != self.url:
            self.close()
            self.ctx = self.browser.new_context(viewport={"width": 1280, "height": 900},
                                                service_workers="block")
            self.page = self.ctx.new_page()
            self.page.set_default_timeout(120_000)   # a hang bound: no verdict on speed
            self.probe = PageProbe().attach(self.page)
            self.page.goto(url, wait_until="load")
            self.url = url
        return self.page, self.probe

    def close(self) -> None:
        if self.ctx is not None:
            self.ctx.close()
        self.url = self.ctx = self.page = self.probe = None


@pytest.fixture(scope="module")
def panel_pages(browser):
    """This module's :class:`PanelPages` (one page open at a time)."""
    pages = PanelPages(browser)
    yield pages
    pages.close()


def run_page_panel(panel_pages: PanelPages, base: str, page_path: str, index: int) -> None:
    page, probe = panel_pages.get(base + page_path)
    where = f"{page_path} panel {index}"
    panel = open_panel(page, index, where)
    first = panel.state()
    assert first["state"] == "ok", f"{where}: the thesis' values do not run: {first['status']}"
    panel_status[where] = first["status"]
    compare_with_python(panel.metrics(), first["spec"], "ok", f"{where}, initial")
    moves = exercise_panel(page, panel)
    assert moves > 10
    problems = probe.problems()
    assert not problems, f"{where}:\n  " + "\n  ".join(problems)


# ------------------------------------------------------------------ the tests

BOOK_PANELS = [(p, i) for p, n in live_pages(BOOK_HTML) for i in range(n)] \
    if BOOK_HTML.is_dir() else []
#: The tests of one book page share its load (``panel_pages``): under xdist they form one
#: group (tests/browser/conftest.py), run by one worker.
XDIST_GROUP_PARAM = "page_path"


@pytest.mark.parametrize("page_path, index", BOOK_PANELS or [
    pytest.param(None, None, id="no-live-panels")])
def test_book_live_panel(book_server, panel_pages, page_path, index):
    """Every live panel of the built book: every control at its ends and middle (by mouse
    and by keyboard), each run equal to Python's."""
    if page_path is None:
        pytest.skip("the built book has no live panels (make book)")
    run_page_panel(panel_pages, book_server, page_path, index)


def test_fixture_live_panels(panel_pages, live_fixture_book):
    """The fixture page: a tagged cell with two tabs and a directive, each panel exercised."""
    pages = dict(live_pages(live_fixture_book))
    assert pages.get("book/live_page.html") == 3
    html = (live_fixture_book / "book/live_page.html").read_text()
    assert "in Jupyter this cell shows" in html           # the input is still there
    assert "widget-view+json" not in html                 # the stored output is not
    # the panels' module loads when a panel nears the viewport (book/_ext/lean_pages.py)
    assert 'type="module"' in html and "fl-lazy-live.mjs" in html
    with static_server(live_fixture_book) as base:
        try:
            for i in range(3):
                run_page_panel(panel_pages, base, "book/live_page.html", i)
        finally:
            panel_pages.close()   # the server goes with this block


def test_fixture_runs_split_across_workers_where_the_robots_allow(new_page, live_fixture_book):
    """§4.5.1's three followers of the leader run in two workers (live/split.mjs), to
    Python's numbers; line-bs's chain (one subtree of the leader) runs whole."""
    with static_server(live_fixture_book) as base:
        page, probe = new_page()
        page.goto(base + "book/live_page.html", wait_until="load")
        cores = page.evaluate("() => navigator.hardwareConcurrency")
        for index, parts in [(0, 2), (2, 1)]:
            where = f"book/live_page.html panel {index}"
            panel = open_panel(page, index, where)
            got = panel.loc.evaluate("(el) => el.flLive.lastTimings.stages.parts")
            assert got == parts, f"{where}: a run in {got} parts (hardwareConcurrency {cores})"
            first = panel.state()
            compare_with_python(panel.metrics(), first["spec"], "ok", f"{where}, split")
        assert not probe.problems()


def test_fixture_a_followers_gain_reruns_its_subtree_only(new_page, live_fixture_book):
    """§4.5.1's panel (the ISM targeted): the ISM's gain k reruns the ISM's subtree alone
    (live/split.mjs' part cache: PID and BS from the last run), the leader's speed all
    three, and the metric cells equal Python's either way; with the cache off
    (formationLive.setPartCache(false)) the gain reruns all three."""
    with static_server(live_fixture_book) as base:
        page, probe = new_page()
        page.goto(base + "book/live_page.html", wait_until="load")
        where = "book/live_page.html panel 0"
        panel = open_panel(page, 0, where)

        def ran() -> list:
            return panel.loc.evaluate("(el) => [el.dataset.ran, "
                                      "el.flLive.lastTimings.stages.cached]")

        assert ran() == ["ISM PID BS", 0], f"{where}: the first run: {ran()}"
        steps = [(True, "k", 9.0, "ISM", 2), (True, "v", 1.5, "ISM PID BS", 0),
                 (False, "k", 6.0, "ISM PID BS", 0), (True, "k", 8.0, "ISM", 2)]
        for cache, key, value, want, cached in steps:
            page.evaluate("(on) => formationLive.setPartCache(on)", cache)
            n = panel.renders()
            panel.page.evaluate("([el, k, v]) => el.flLive.set(k, v)", [panel.handle, key, value])
            panel.wait_render(n, f"{key} = {value}")
            what = f"{key} = {value}, cache {'on' if cache else 'off'}"
            assert ran() == [want, cached], f"{where}, {what}: ran {ran()}"
            state = panel.state()
            compare_with_python(panel.metrics(), state["spec"], state["state"], f"{where}, {what}")
        page.evaluate("() => formationLive.setPartCache(true)")
        assert not probe.problems()


#: The page's own fresh run of a panel's data-spec: the engine's whole run and its metrics,
#: each as the JSON a metric cell holds (full precision), keyed as the cells are.
FRESH_RUN_JS = """async (el) => {
  const live = document.querySelector('script[src*="fl-lazy-live"]').src;
  const engine = await import(new URL('live/engine/index.mjs', live).href);
  const {SIGNALS} = await import(new URL('live/common.mjs', live).href);
  const run = engine.simulate(JSON.parse(el.dataset.spec), {signals: SIGNALS});
  const out = {};
  for (const td of el.querySelectorAll('td[data-metric]')) {
    const [name, err, key] = td.dataset.metric.split('/');
    const v = run.metrics[name]?.[err]?.[key];
    out[td.dataset.metric] = typeof v === 'number' && Number.isFinite(v)
      ? JSON.stringify(v) : 'null';
  }
  return out;
}"""


def _k_panel_ahead_unbounded(new_page, base: str):
    """The fixture's §4.5.1 panel loaded, computing ahead on with the reader's pace taken
    as unbounded: ``(page, probe, where, panel, its k slider)``."""
    page, probe = new_page()
    page.goto(base + "book/live_page.html", wait_until="load")
    where = "book/live_page.html panel 0"
    panel = open_panel(page, 0, where)
    page.evaluate("() => formationLive.setAhead(true, {paceMs: Infinity})")
    return page, probe, where, panel, panel.loc.locator("input[name='k']")


def test_fixture_keyboard_steps_are_served_from_runs_computed_ahead(new_page, live_fixture_book):
    """§4.5.1's panel, its gain k focused: the next keyboard moves (live/common.mjs'
    keyValue, Chromium's own values for ArrowRight, ArrowLeft, PageUp and PageDown) are
    computed ahead while the panel is idle; a press whose scenario was kept is shown from
    it (stages.ahead), the step on always (how many more are computed depends on how fast
    they run, not checked here), and every press shows the metric cells bit for bit of a
    fresh run of the panel's data-spec in the page, equal to Python's. The panel computes
    ahead only the runs that finish well before the reader's next move is likely (its pace,
    measured; ``setAhead``'s ``paceMs``): taken here as unbounded, so that the verdict does
    not depend on the machine's speed (nor on how long this test waits between presses),
    and then as 0, after which no press is served from a run computed ahead. Every press is
    a keyboard step, so the back-off (moves that land on no value computed ahead) never
    stops it."""
    with static_server(live_fixture_book) as base:
        page, probe, where, panel, slider = _k_panel_ahead_unbounded(new_page, base)
        slider.focus()
        served = []
        keys = ["ArrowRight", "ArrowRight", "ArrowLeft", "PageUp", "PageDown"]
        for i, key in enumerate(keys + ["ArrowRight", "ArrowRight"]):
            if i == len(keys):  # from now on nothing is computed ahead, nothing kept
                page.evaluate("() => formationLive.setAhead(true, {paceMs: 0})")
            try:
                page.wait_for_function("() => formationLive.aheadState().idle",
                                       timeout=panel.limit_ms)
            except Exception as exc:
                raise AssertionError(f"{where}: computing ahead did not settle") from exc
            if i == len(keys):
                page.evaluate("() => formationLive.clearAhead()")
            want, kept = panel.loc.evaluate("""async (el, key) => {
                const live = document.querySelector('script[src*="fl-lazy-live"]').src;
                const {applyValues, keyValue} = await import(new URL('live/common.mjs',
                                                                     live).href);
                const p = el.flLive;
                const c = p.model.controls.find(cc => cc.key === 'k');
                const v = keyValue(c, Number(el.querySelector("input[name='k']").value), key);
                const spec = applyValues(p.base, p.model, {...p.values, k: v});
                return [v, formationLive.aheadHas(el, spec)];
            }""", key)
            n = panel.renders()
            page.keyboard.press(key)
            panel.wait_render(n, key)
            got = panel.loc.evaluate("""(el) => [Number(el.querySelector("input[name='k']")
                .value), el.flLive.lastTimings.stages.ahead]""")
            assert got[0] == want, f"{where}, {key}: the slider went to {got[0]}, keyValue {want}"
            assert got[1] == kept, f"{where}, {key}: kept {kept}, served from it {got[1]}"
            served.append(got[1])
            shown = panel.metrics()
            assert shown == panel.loc.evaluate(FRESH_RUN_JS), \
                f"{where}, {key}: the cells differ from a fresh run of the same scenario"
            state = panel.state()
            compare_with_python(shown, state["spec"], state["state"], f"{where}, {key}")
        # the step on (ArrowRight, the direction of the last move) is always computed ahead
        assert served[:2] == [True, True], f"{where}: served from runs computed ahead: {served}"
        assert served[len(keys):] == [False, False], \
            f"{where}: served from runs computed ahead with paceMs 0: {served}"
        assert not page.evaluate("() => formationLive.aheadState().backedOff"), \
            f"{where}: keyboard steps only, yet computing ahead backed off"
        assert not probe.problems()


def test_fixture_key_press_computes_its_next_step_beside_its_run(new_page, live_fixture_book):
    """§4.5.1's panel, its gain k focused: a key press whose value was not computed ahead
    (Home) runs, and while it runs its next step (ArrowRight from there) starts computing
    ahead beside it, on the core the run leaves idle (only the ISM's subtree reruns: one
    worker); the press after it is served from that run. A click on the track (a pointer
    move) starts nothing beside its run. The reader's pace is taken as unbounded
    (``setAhead``), so that the verdict does not depend on the machine's speed."""
    with static_server(live_fixture_book) as base:
        page, probe, where, panel, slider = _k_panel_ahead_unbounded(new_page, base)

        def settle(what):
            try:
                page.wait_for_function("() => formationLive.aheadState().idle",
                                       timeout=panel.limit_ms)
            except Exception as exc:
                raise AssertionError(f"{where}: computing ahead did not settle {what}") from exc

        def press(key):
            n = panel.renders()
            page.keyboard.press(key)
            panel.wait_render(n, key)
            return panel.loc.evaluate("(el) => el.flLive.lastTimings.stages.ahead === true")

        slider.focus()
        settle("after the focus")
        page.evaluate("() => formationLive.clearAhead()")
        before = page.evaluate("() => formationLive.aheadState().beside")
        assert press("Home") is False, f"{where}: Home was served from a run computed ahead"
        settle("after Home")
        beside = page.evaluate("() => formationLive.aheadState().beside") - before
        assert beside >= 1, f"{where}: Home's run started no run ahead beside it"
        assert press("ArrowRight") is True, \
            f"{where}: the step after Home was not served from the run computed beside it"
        shown = panel.metrics()
        assert shown == panel.loc.evaluate(FRESH_RUN_JS), \
            f"{where}: the cells differ from a fresh run of the same scenario"
        state = panel.state()
        compare_with_python(shown, state["spec"], state["state"], f"{where}, after Home")
        # a pointer move: nothing beside its run
        settle("after ArrowRight")
        page.evaluate("() => formationLive.clearAhead()")
        before = page.evaluate("() => formationLive.aheadState().beside")
        box = slider.bounding_box()
        n = panel.renders()
        page.mouse.click(box["x"] + 0.3 * box["width"], box["y"] + box["height"] / 2)
        panel.wait_render(n, "a click on the track")
        settle("after the click")
        assert page.evaluate("() => formationLive.aheadState().beside") == before, \
            f"{where}: a click on the track started runs ahead beside its run"
        assert not probe.problems()


def test_fixture_unsupported_panel_says_so(live_fixture_book):
    """A panel the engine cannot run: a plain note with the reason and the launch buttons."""
    html = (live_fixture_book / "book/live_page.html").read_text()
    note = re.search(r'<div class="fl-live-unsupported".*?</div>', html, re.S)
    assert note, "no note for the unsupported panel"
    assert "Monte Carlo" in note.group(0) and "runs in Python" in note.group(0)
    assert "mybinder.org/v2/gh/" in note.group(0) and "colab.research.google.com" in note.group(0)


def test_fixture_touch_drag_on_a_phone(browser, live_fixture_book):
    """390 px wide, touch: a drag moves a slider and the panel redraws; figures fit the width."""
    with static_server(live_fixture_book) as base:
        ctx = browser.new_context(viewport={"width": 390, "height": 844}, has_touch=True,
                                  is_mobile=True, device_scale_factor=2,
                                  service_workers="block")
        try:
            page = ctx.new_page()
            page.goto(base + "book/live_page.html", wait_until="load")
            panel = open_panel(page, 0, "touch")
            slider = panel.loc.locator("input[type=range]").first
            slider.scroll_into_view_if_needed()
            box = slider.bounding_box()
            assert box["height"] >= 44, f"slider hit area {box['height']} px < 44 px"
            before = float(slider.input_value())
            n = panel.renders()
            cdp = ctx.new_cdp_session(page)
            y = box["y"] + box["height"] / 2
            x0 = box["x"] + box["width"] * 0.5
            x1 = box["x"] + box["width"] - 2
            cdp.send("Input.dispatchTouchEvent",
                     {"type": "touchStart", "touchPoints": [{"x": x0, "y": y}]})
            for k in range(1, 9):
                cdp.send("Input.dispatchTouchEvent", {"type": "touchMove", "touchPoints": [
                    {"x": x0 + (x1 - x0) * k / 8, "y": y}]})
            cdp.send("Input.dispatchTouchEvent", {"type": "touchEnd", "touchPoints": []})
            panel.wait_render(n, "a touch drag")
            after = float(slider.input_value())
            assert after > before, f"the touch drag did not move the slider ({before} -> {after})"
            widths = page.evaluate("""(el) => [el.getBoundingClientRect().width,
                ...[...el.querySelectorAll('canvas')].map(c => c.getBoundingClientRect().right),
                document.documentElement.scrollWidth, window.innerWidth]""",
                                   panel.handle)
            assert max(widths[1:-2]) <= widths[-1] + 1, \
                f"a figure is wider than the phone: {widths}"
            assert widths[-2] <= widths[-1], f"the page scrolls sideways: {widths[-2:]}"
        finally:
            ctx.close()


def test_fixture_widgets_agree_with_python(new_page, live_fixture_book):
    """Chapter 1-2 widgets: end pose and separation/bearing equal formation_lib's."""
    import numpy as np

    from formation_lib import geometry, kinematics
    from formation_lib.interactive._widgets_internal import GEOMETRY_OFFSET

    with static_server(live_fixture_book) as base:
        page, probe = new_page()
        page.goto(base + "book/live_page.html", wait_until="load")
        drive = page.locator(".fl-live-widget[data-widget=unicycle-drive]")
        geo = page.locator(".fl-live-widget[data-widget=formation-geometry]")
        for w in (drive, geo):
            w.scroll_into_view_if_needed()
            page.wait_for_function("(el) => Number(el.dataset.renders || 0) >= 1",
                                   arg=w.element_handle(), timeout=60_000)

        def quantities(w):
            return {q.get_attribute("data-quantity"): json.loads(q.get_attribute("data-value"))
                    for q in w.locator("[data-quantity]").all()}

        def wait_render(w, n):
            page.wait_for_function(f"(el) => Number(el.dataset.renders) > {n}",
                                   arg=w.element_handle(), timeout=60_000)

        def move(w, key, frac):
            # The value is set as the slider's own input event would set it: this test is
            # about agreement with Python; pointer input has its own tests above, and a click
            # on a page still scrolling under load can miss the slider.
            s = w.locator(f"input[name={key}]")
            s.scroll_into_view_if_needed()
            n = int(w.get_attribute("data-renders"))
            s.evaluate("""(el, frac) => {
                const lo = Number(el.min), hi = Number(el.max);
                el.value = String(lo + frac * (hi - lo));
                el.dispatchEvent(new Event("input", {bubbles: true}));
            }""", frac)
            wait_render(w, n)

        # drive: one committed segment, then a preview at other slider values
        n = int(drive.get_attribute("data-renders"))
        drive.locator("button[name=drive]").click()
        wait_render(drive, n)
        move(drive, "omega", 0.0)
        move(drive, "T", 1.0)
        vals = json.loads(drive.get_attribute("data-values"))
        pose = np.zeros(3)
        for v, w, T in vals["segments"] + [[vals["v"], vals["omega"], vals["T"]]]:
            pose = kinematics.exact_step(pose, (v, w), T)
        q = quantities(drive)
        assert q["segments"] == 1
        assert (q["end_x"], q["end_y"]) == pytest.approx(tuple(pose[:2]), abs=1e-12)
        assert q["end_theta"] == pytest.approx(float(geometry.wrap_angle(pose[2])), abs=1e-12)
        # geometry: follower off its pose, another bearing and heading
        geo.locator("input[name=perturb]").check()
        move(geo, "phi_d_deg", 0.25)
        move(geo, "heading_deg", 0.9)
        vals = json.loads(geo.get_attribute("data-values"))
        thl, phid = math.radians(vals["heading_deg"]), math.radians(vals["phi_d_deg"])
        lp = np.array([0.0, 0.0, thl])
        fp = geometry.pose_from_separation_bearing(lp, vals["sigma_d"], phid, thl, vals["c"])
        fp = fp + np.asarray(GEOMETRY_OFFSET)
        sigma, phi = geometry.separation_bearing(lp, fp, vals["c"])
        q = quantities(geo)
        assert q["sigma"] == pytest.approx(float(sigma), abs=1e-12)
        assert q["phi"] == pytest.approx(float(phi), abs=1e-12)
        assert q["gamma"] == pytest.approx(float(geometry.relative_orientation(phi, thl, fp[2])),
                                           abs=1e-12)
        # no slider reaches a singular value (sigma_d's starts one step above 0); set
        # directly, the widget's own guard gives a message, not a figure
        assert float(geo.locator("input[name=sigma_d]").get_attribute("min")) > 0
        n = int(geo.get_attribute("data-renders"))
        geo.evaluate("(el) => { el.flLive.state.values.sigma_d = 0; el.flLive.draw(); }")
        wait_render(geo, n)
        assert geo.get_attribute("data-state") == "error"
        assert "sigma_d must be > 0" in geo.locator(".fl-live-status").inner_text()
        assert not probe.problems(), probe.problems()


def widget_pages(html_dir: Path) -> list[str]:
    """Every page of a build with a live widget (``.fl-live-widget``)."""
    out = []
    for path in sorted(html_dir.rglob("*.html")):
        if "_static" in path.parts or "_sources" in path.parts:
            continue
        if 'class="fl-live-widget"' in path.read_text(errors="replace"):
            out.append(path.relative_to(html_dir).as_posix())
    return out


WIDGET_PAGES = widget_pages(BOOK_HTML) if BOOK_HTML.is_dir() else []
#: Widgets that run on their Run button (a study of many runs), not on every move.
RUN_WIDGETS = ("tuning", "comparison")


@pytest.mark.parametrize("page_path", WIDGET_PAGES or [
    pytest.param(None, id="no-live-widgets")])
def test_every_widget_slider_end_is_valid(book_server, new_page, page_path):
    """Every slider of every live widget of the page to both ends by keyboard (Home, End):
    each end redraws, and none is a value the page refuses. A chapter-1/2 widget must draw
    (its error state is a refusal: sigma_d or c at 0); a study widget may show a run that
    stopped (it diverged, and says so), never a refused one ("cannot run: ..."). The
    chapter-4 panels' ends are walked by test_book_live_panel."""
    if page_path is None:
        pytest.skip("the built book has no live widgets (make book)")
    page, probe = new_page()
    page.goto(book_server + page_path, wait_until="load")
    widgets = page.locator(".fl-live-widget[data-model]")
    n_sliders = 0
    from formation_lib.interactive.params import VALID_RANGES

    for i in range(widgets.count()):
        w = widgets.nth(i)
        w.scroll_into_view_if_needed()
        kind = w.get_attribute("data-widget")
        on_demand = kind in RUN_WIDGETS
        page.wait_for_function("(el) => el.dataset.state === 'idle'" if on_demand else
                               "(el) => Number(el.dataset.renders || 0) >= 1",
                               arg=w.element_handle(), timeout=120_000)
        model = json.loads(w.get_attribute("data-model"))
        for c in model["controls"]:
            if c["kind"] != "float":
                continue
            control = w.locator(f"input[type=range][name='{c['key']}']")
            assert float(control.get_attribute("min")) == c["min"], (kind, c["key"])
            assert float(control.get_attribute("max")) == c["max"], (kind, c["key"])
            n_sliders += 1
            for key, want in (("Home", c["min"]), ("End", c["max"])):
                where = f"{page_path} {kind} {c['key']} -> {key} ({want})"
                n = int(w.get_attribute("data-renders") or 0)
                before = control.input_value()
                control.focus()
                page.keyboard.press(key)
                assert float(control.input_value()) == pytest.approx(want), where
                if on_demand:
                    # runs on its Run button (tests/test_live_twins.py runs these ends)
                    assert VALID_RANGES[c["key"]].contains(want), where
                    continue
                # Already at the end: no input event, so no new render to wait for; but the
                # previous slider's reset may still be running, so wait for idle either way.
                redrawn = (f"Number(el.dataset.renders || 0) > {n} && "
                           if control.input_value() != before else "")
                try:
                    page.wait_for_function(
                        f"(el) => {redrawn}(!el.flLive.idle || el.flLive.idle())",
                        arg=w.element_handle(), timeout=120_000)
                except Exception as exc:  # playwright TimeoutError
                    raise AssertionError(f"{where}: no redraw within 120 s") from exc
                state = w.get_attribute("data-state")
                status = w.locator(".fl-live-status").first.inner_text().strip()
                if kind in ("unicycle-drive", "formation-geometry"):
                    assert state == "ok", f"{where}: refused: {status}"
                else:
                    assert not status.startswith("cannot run"), f"{where}: refused: {status}"
                    assert state == "ok" or "stopped" in status, f"{where}: {state}: {status}"
            page.evaluate("([el, k, v]) => el.flLive.set ? el.flLive.set(k, v) : null",
                          [w.element_handle(), c["key"], c["value"]])
    assert n_sliders, f"{page_path}: no slider in its widgets"
    assert not probe.problems(), probe.problems()


#: Where each part of a panel is, in viewport pixels, after the error plots are scrolled in.
LAYOUT_JS = """(el) => {
  const box = (e) => { const r = e.getBoundingClientRect(); return [r.top, r.bottom, r.height]; };
  const form = el.querySelector('.fl-live-controls');
  const canvases = [...el.querySelectorAll('.fl-live-figs > .fl-live-fig:nth-child(3) canvas')];
  const slider = [...form.querySelectorAll('input[type=range]')][0];
  const help = form.querySelector('.fl-live-help');
  return {form: box(form), slider: box(slider), plot: box(canvases[canvases.length - 1]),
          viewport: window.innerHeight, unit: form.querySelector('.fl-live-unit')?.textContent,
          help: help ? [help.textContent, help.getBoundingClientRect().height] : null,
          note: el.querySelector('.fl-live-band-note')?.textContent || '',
          anchor: document.getElementById('live-panel')?.contains(el) ?? false,
          // a scrolling ancestor would hold a sticky box in place: named in a failure
          clipping: (() => {
            const out = [];
            for (let a = form.parentElement; a; a = a.parentElement) {
              const st = getComputedStyle(a);
              const name = `${a.tagName.toLowerCase()}.${[...a.classList].join('.')}`;
              if (st.overflowX !== 'visible' || st.overflowY !== 'visible') {
                out.push(`${name} ${st.overflowX}/${st.overflowY}`);
              }
            }
            return out;
          })()};
}"""


@pytest.mark.parametrize("width, height", [(1280, 900), (390, 844)], ids=["laptop", "phone"])
def test_fixture_panel_controls_and_plot_on_screen_together(browser, live_fixture_book,
                                                            width, height):
    """Issue 27 item 8: the error plot a slider changes and the slider are seen together.

    The page is scrolled until the panel's last error plot is whole at the bottom of the
    viewport; the controls (sticky) must then still show a whole slider, its unit and its
    one-line meaning (printed, not a tooltip), and the band the plot draws is explained.
    """
    with static_server(live_fixture_book) as base:
        ctx = browser.new_context(viewport={"width": width, "height": height},
                                  service_workers="block")
        try:
            page = ctx.new_page()
            page.goto(base + "book/live_page.html", wait_until="load")
            panel = open_panel(page, 0, f"layout at {width}x{height}")
            page.evaluate("""(el) => {
              const sel = '.fl-live-figs > .fl-live-fig:nth-child(3) canvas';
              const c = [...el.querySelectorAll(sel)];
              const r = c[c.length - 1].getBoundingClientRect();
              window.scrollBy(0, r.bottom - window.innerHeight + 8);
            }""", panel.handle)
            # two animation frames: the scroll and the sticky layout are applied
            page.evaluate("() => new Promise((r) => requestAnimationFrame(() => "
                          "requestAnimationFrame(r)))")
            got = page.evaluate(LAYOUT_JS, panel.handle)
            vh = got["viewport"]
            top, bottom, h = got["plot"]
            assert h > 100 and top >= 0 and bottom <= vh, f"error plot not whole on screen: {got}"
            s_top, s_bottom, s_h = got["slider"]
            assert s_h >= 44 and s_top >= 0 and s_bottom <= top + 1, \
                f"no slider on screen above the plot it changes: {got}"
            assert got["unit"] and got["unit"].startswith(" ("), got
            assert got["help"] and got["help"][0] and got["help"][1] > 0, got
            assert "convergence band" in got["note"] and "0.66" in got["note"], got
            assert got["anchor"], "the page's first panel is not the target #live-panel"
        finally:
            ctx.close()
