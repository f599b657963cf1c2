"""Live notebooks end to end: Voilà on 127.0.0.1, sliders moved in a real browser.

Voilà executes a notebook and serves it as a dashboard; the tests then

* (the fixture panel tests/browser/fixtures/voila_panel.ipynb and every chapter-4
  notebook with a control panel) move a gain slider, typing a new value into its
  readout as a reader can, and wait for the figure image and the metrics table of the
  same panel to change; the time from the change to the redrawn panel is printed at the
  end of the run (a figure, never an assertion);
* (the fixture and every notebook that displays widgets) put every slider at both ends
  of its range, one at a time: the kernel must report no error (an exception in a
  widget callback reaches the page only as an iopub error message, which the test reads
  off the websocket), no traceback may appear on the page, and the panel must react: a
  redrawn figure, or a readable message where the run is refused.

The page must also stay offline (no request outside 127.0.0.1) and log no console error.

Timeouts (see ``browser_support``): the server's start and the page's first byte (a kernel
start, waiting for a free kernel: ``MAX_KERNELS`` run at a time) are events, waited for;
everything else is bounded by a reference time on the reference machine x the machine's
slowness, measured at the start of the run (a warm 4.5.1 run) x ``MARGIN``. A failure says
which bound it hit and how it was derived. A wait for the kernel is no pause: it ends when
the kernel has answered every request the page sent (``KernelMonitor.settle``). Each page
is closed as a reader closes it, and its kernel must then end (checked once the next
dashboard has loaded, and at the end of the module). The time from opening a page to its
first control is printed at the end of the run (``benchmarks/bench_dashboards.py`` prints
it too).
"""

from __future__ import annotations

import json
import re
import time
import warnings
from pathlib import Path

import pytest
from browser_support import (
    FIXTURES,
    ROOT,
    ROUND_TRIPS,
    TIME_TO_CONTROLS,
    Calibration,
    KernelMonitor,
    PageProbe,
)


def shows_widgets(nb: Path) -> bool:
    """The notebook's stored outputs display ipywidgets (it has something to slide)."""
    cells = json.loads(nb.read_text()).get("cells", [])
    return any("application/vnd.jupyter.widget-view+json" in out.get("data", {})
               for cell in cells for out in cell.get("outputs", []))


FIXTURE_PANEL = FIXTURES / "voila_panel.ipynb"
WIDGET_NOTEBOOKS = [nb for nb in sorted((ROOT / "notebooks").glob("*.ipynb")) if shows_widgets(nb)]
#: Where the gain-slider round trip is measured: the fixture and the chapter-4 panels.
GAIN_NOTEBOOKS = [FIXTURE_PANEL] + [nb for nb in WIDGET_NOTEBOOKS if nb.name.startswith("ch4")]
#: Where every slider goes to both ends: the fixture and every notebook with widgets.
ALL_NOTEBOOKS = [FIXTURE_PANEL] + WIDGET_NOTEBOOKS

#: Slider labels that name a controller gain (ISM, PID, backstepping), as the panels print them.
GAIN_LABEL = re.compile(r"^\s*(gain\b.*|k|k_?\d|k[pid]|λ|lambda|ε|epsilon)\s*$", re.IGNORECASE)

#: Text that means Python failed in front of the reader (an error output, a printed
#: traceback, Voilà's own error notice). A message naming an exception, such as a
#: notebook printing ``SingularConfiguration: c = 0 ...`` on purpose, is not one.
TRACEBACK = re.compile(r"Traceback \(most recent call last\)|There was an error when executing")

SLIDER = ".widget-slider"

#: The panel of a slider: its nearest ancestor that holds a figure (a widget Image) or an
#: Output widget (interact and hand-made panels draw matplotlib figures into one).
PANEL_JS = """(slider) => {
  let n = slider;
  while (n && !n.querySelector('img.widget-image, .widget-output')) n = n.parentElement;
  return n || document.body;
}"""

#: What a reader sees of a panel: its figures, its texts (HTML widgets, printed output)
#: and its tables.
STATE_JS = """(slider) => {
  const panel = (PANEL_JS)(slider);
  return {
    images: [...panel.querySelectorAll('img')].map(i => i.src),
    html: [...panel.querySelectorAll('.widget-html, .widget-output')].map(h => h.innerText),
    tables: [...panel.querySelectorAll('.widget-html table, .widget-output table')]
              .map(t => t.innerHTML),
  };
}""".replace("PANEL_JS", PANEL_JS)

#: Mark the tab titles to click (outermost first) to show a slider inside ipywidgets Tabs.
REVEAL_JS = """(slider) => {
  const titles = [];
  for (let n = slider; n && n.parentElement; n = n.parentElement) {
    const p = n.parentElement;
    if (p.classList.contains('widget-tab-contents')) {
      const i = [...p.children].indexOf(n);
      const bar = p.parentElement.querySelector(':scope > .widget-tab-bar');
      const li = bar && bar.querySelectorAll('.lm-TabBar-tab')[i];
      if (li) titles.unshift(li);
    }
  }
  document.querySelectorAll('[data-reveal-step]')
    .forEach(e => e.removeAttribute('data-reveal-step'));
  titles.forEach((li, k) => li.setAttribute('data-reveal-step', String(k)));
  return titles.length;
}"""


def _rel(nb: Path) -> str:
    return nb.relative_to(ROOT).as_posix()


#: Reference times (s, on the reference machine of ``browser_support``): a dashboard's
#: first control (Voilà executes the cells before it first: the slowest chapter-5 notebook
#: takes about 25 s there), one callback of a panel, any other wait on the page. These
#: bound a verdict, they are not targets: speed is measured by benchmarks/bench_dashboards.py.
TO_CONTROLS_S = 30.0
CALLBACK_S = 10.0
PAGE_WAIT_S = 5.0
#: Set by the ``dashboard`` fixture for the helpers below.
BOUNDS: dict[str, object] = {}


def _callback_timeout():
    return BOUNDS.get("callback", 90.0)


@pytest.fixture(scope="module", params=ALL_NOTEBOOKS, ids=[nb.stem for nb in ALL_NOTEBOOKS])
def dashboard(request, browser, voila_server, calibration: Calibration):
    """One Voilà page per notebook, shared by the tests of this module."""
    nb: Path = request.param
    to_controls = calibration.timeout(TO_CONTROLS_S, f"the first control of {_rel(nb)}")
    BOUNDS["callback"] = calibration.timeout(CALLBACK_S, "a panel callback")
    BOUNDS["page"] = calibration.timeout(PAGE_WAIT_S, "a page update")
    # A reader who asked for reduced motion: the offline template then keeps the cell
    # placeholders still. Their shimmer (a background animation under every cell still
    # running) repaints the page every frame: measured, it nearly doubled Chromium's CPU
    # time while a chapter-3 notebook executed, CPU the kernel then lacks on two cores.
    ctx = browser.new_context(viewport={"width": 1400, "height": 1000},
                              service_workers="block", reduced_motion="reduce")
    page = ctx.new_page()
    page.set_default_timeout(BOUNDS["page"].ms)
    probe = PageProbe().attach(page)
    kernel = KernelMonitor(page)
    # The first byte comes once the server has a kernel for the page (a kernel start,
    # perhaps waiting for a free one): an event, waited for with an ample bound only.
    try:
        page.goto(voila_server + "voila/render/" + _rel(nb), wait_until="commit",
                  timeout=600_000)
    except Exception as exc:  # playwright's TimeoutError
        raise AssertionError(f"{_rel(nb)}: no answer within 600 s (an ample bound, not "
                             "calibrated: a kernel start)") from exc
    t0 = time.monotonic()
    # Voilà shows each cell's output once it has run; wait for the first slider.
    try:
        page.wait_for_selector(f"{SLIDER} .widget-readout", timeout=to_controls.ms)
    except Exception as exc:  # playwright's TimeoutError
        raise AssertionError(to_controls.message(f"the first slider of {_rel(nb)}")) from exc
    TIME_TO_CONTROLS[nb.stem] = time.monotonic() - t0
    # Voilà renders progressively: the later cells are still running. Each waits for its
    # output under a skeleton placeholder; the page is complete once none is left.
    try:
        # polled every 100 ms, not every frame: a frame requested for each check kept
        # Chromium drawing while the kernel executed the notebook
        page.wait_for_function("() => !document.querySelector('.voila-skeleton-container')",
                               timeout=to_controls.ms, polling=100)
    except Exception as exc:  # playwright's TimeoutError
        raise AssertionError(to_controls.message(f"the last cell of {_rel(nb)}")) from exc
    kernel.settle(since=t0, timeout=BOUNDS["callback"])
    # The previous dashboard's kernel ended while this page loaded (its check, below).
    _closed_kernels_gone()
    yield nb, page, probe, kernel
    kernel.close()
    CLOSED.append((nb, kernel, voila_server))
    ctx.close()


#: Kernels of closed dashboards not yet seen gone: each must end within the bound of
#: ``KernelMonitor.wait_gone`` from its page's closing. They are checked once the next
#: dashboard has loaded (the kernel ends meanwhile) and at the end of the module.
CLOSED: list[tuple[Path, KernelMonitor, str]] = []


def _closed_kernels_gone() -> None:
    while CLOSED:
        nb, kernel, base_url = CLOSED.pop(0)
        try:
            kernel.wait_gone(base_url)
        except AssertionError as exc:
            raise AssertionError(f"the dashboard closed before, {_rel(nb)}: {exc}") from None


@pytest.fixture(scope="module", autouse=True)
def _every_kernel_gone():
    """At the end of the module: the last dashboard's kernel ended too."""
    yield
    _closed_kernels_gone()


#: Label, readout and range of every slider, read in one call (the handle's ARIA values are
#: in the slider's own scale).
SLIDERS_JS = """() => [...document.querySelectorAll('SLIDER')].map((s, index) => {
  const handle = s.querySelector('.noUi-handle');
  const text = sel => { const e = s.querySelector(sel); return e ? e.innerText.trim() : ''; };
  const num = name => {
    const v = handle && handle.getAttribute(name);
    if (v === null || v === '' || !Number.isFinite(Number(v)))
      throw new Error(`slider ${index} (${text('.widget-label')}): no numeric ${name}`);
    return Number(v);
  };
  return {index, label: text('.widget-label'), readout: text('.widget-readout'),
          min: num('aria-valuemin'), max: num('aria-valuemax'), value: num('aria-valuenow')};
})""".replace("SLIDER", SLIDER)


def sliders(page):
    """The sliders of the page with label, range and current value."""
    return page.evaluate(SLIDERS_JS)


def reveal(page, index: int) -> None:
    """Make slider ``index`` visible: select the tabs it sits in."""
    slider = page.locator(SLIDER).nth(index)
    if slider.is_visible():
        return
    for k in range(slider.evaluate(REVEAL_JS)):
        page.locator(f'[data-reveal-step="{k}"]').click()
    assert slider.is_visible(), f"slider {index} stays hidden (not in a tab the test can open)"


def press_key(page, kernel, index: int, key: str) -> float:
    """Focus slider ``index``'s handle, press ``key`` (Home, End, PageUp, ...), wait for the
    kernel. Keys work in the slider's own scale (also for logarithmic sliders)."""
    reveal(page, index)
    handle = page.locator(SLIDER).nth(index).locator(".noUi-handle").first
    handle.scroll_into_view_if_needed()
    t0 = time.monotonic()
    handle.focus()
    page.keyboard.press(key)
    _settle(page, kernel, index, t0, f"after {key}")
    return t0


def _settle(page, kernel, index: int, t0: float, what: str) -> None:
    try:
        kernel.settle(since=t0, timeout=_callback_timeout())
    except AssertionError as exc:
        s = page.locator(SLIDER).nth(index)
        raise AssertionError(f"slider {s.locator('.widget-label').first.inner_text()!r} {what} "
                             f"(readout {s.locator('.widget-readout').inner_text()!r}): "
                             f"{exc}") from None


def type_value(page, kernel, index: int, text: str) -> float:
    """Type ``text`` into slider ``index``'s readout (Enter) and wait for the kernel.

    The readout shows negative numbers with a Unicode minus sign, which it does not parse
    back: it is typed as an ASCII hyphen.
    """
    text = text.replace("\u2212", "-")
    before = position(page, index)
    reveal(page, index)
    readout = page.locator(SLIDER).nth(index).locator(".widget-readout")
    readout.scroll_into_view_if_needed()
    t0 = time.monotonic()
    readout.click()
    page.keyboard.press("Control+A")
    page.keyboard.type(text)
    page.keyboard.press("Enter")
    bound = BOUNDS["page"]
    deadline = time.monotonic() + bound.seconds
    while position(page, index) == before:
        assert time.monotonic() < deadline, bound.message(f"typing {text!r} moving slider "
                                                          f"{index}")
        page.wait_for_timeout(25)
    _settle(page, kernel, index, t0, f"after typing {text!r}")
    return t0


def position(page, index: int) -> float:
    """The handle's position, in the slider's own scale."""
    handle = page.locator(SLIDER).nth(index).locator(".noUi-handle").first
    return float(handle.get_attribute("aria-valuenow"))


def panel_state(page, index: int) -> dict:
    """Figures, HTML texts and tables of the panel of slider ``index``."""
    return page.locator(SLIDER).nth(index).evaluate(STATE_JS)


#: The page's text around the first match of ``TRACEBACK`` (300 characters each side), or
#: null. Searched in the page: after every slider move, the whole text of a long chapter
#: page was sent to the test to find nothing.
TRACEBACK_JS = """(pattern) => {
  const text = document.body.innerText;
  const tb = new RegExp(pattern).exec(text);
  return tb ? text.slice(Math.max(0, tb.index - 300), tb.index + tb[0].length + 300) : null;
}"""


def assert_healthy(nb: Path, page, probe, kernel, what: str) -> None:
    problems = list(probe.problems())
    problems += [f"kernel error: {e[:600]}" for e in kernel.errors]
    around = page.evaluate(TRACEBACK_JS, TRACEBACK.pattern)
    if around is not None:
        problems.append(f"traceback on the page: ...{around}")
    assert not problems, f"{_rel(nb)} {what}:\n  " + "\n  ".join(problems)


#: The animation of a cell placeholder (and of the loading spinner) as the page styles it,
#: read on a placeholder added for the purpose (the page's own are gone once it is complete).
STILL_JS = """() => {
  const post = document.createElement('div');
  post.className = 'voila-skeleton-post';
  post.innerHTML = '<div class="voila-skeleton-avatar"></div>'
                 + '<div class="voila-skeleton-line"></div>';
  const spin = document.createElement('div');
  spin.className = 'spinner';
  document.body.append(post, spin);
  const names = [...post.children, spin].map(e => getComputedStyle(e).animationName);
  post.remove(); spin.remove();
  return names;
}"""


def test_page_loads_offline(dashboard):
    """The dashboard renders its panel with no error, offline; for a reader who asked for
    reduced motion, its placeholders and spinner are still."""
    nb, page, probe, kernel = dashboard
    assert page.locator(SLIDER).count() >= 1, "no slider in the dashboard"
    assert_healthy(nb, page, probe, kernel, "after loading")
    assert page.evaluate("matchMedia('(prefers-reduced-motion: reduce)').matches")
    assert page.evaluate(STILL_JS) == ["none"] * 3, "placeholders animate under reduced motion"


def test_gain_slider_redraws_figure_and_table(dashboard):
    """Moving a gain slider changes the panel's figure and its metrics table."""
    nb, page, probe, kernel = dashboard
    if nb not in GAIN_NOTEBOOKS:
        pytest.skip("not a chapter-4 control panel")
    all_sliders = sliders(page)
    gains = [s for s in all_sliders if GAIN_LABEL.match(s["label"])]
    assert gains, f"no gain slider among {[s['label'] for s in all_sliders]}"
    times = []
    for s in gains[:3]:
        key = "PageUp" if s["max"] - s["value"] > 1e-12 else "PageDown"  # five steps
        before = panel_state(page, s["index"])
        assert before["images"] and before["tables"], f"slider {s['label']!r}: no figure/table"
        t0 = press_key(page, kernel, s["index"], key)
        page.wait_for_function(
            "([slider, imgs, tables]) => { const now = (STATE_JS)(slider);"
            "  return JSON.stringify(now.images) !== JSON.stringify(imgs)"
            "      && JSON.stringify(now.tables) !== JSON.stringify(tables); }"
            .replace("STATE_JS", STATE_JS),
            arg=[page.locator(SLIDER).nth(s["index"]).element_handle(),
                 before["images"], before["tables"]],
            timeout=BOUNDS["callback"].ms)
        times.append(time.monotonic() - t0)
        after = panel_state(page, s["index"])
        assert after["images"] != before["images"] and after["tables"] != before["tables"]
        assert_healthy(nb, page, probe, kernel, f"after {key} on {s['label']!r}")
    ROUND_TRIPS.setdefault(nb.stem, []).extend(times)


def test_every_slider_at_both_ends(dashboard):
    """Each slider at its minimum and its maximum: no traceback, a redraw or a message.

    The panel at an end is compared with the panel at the notebook's own value of that
    slider (not with the other end: the two ends of a periodic range, such as a heading
    of -180 and 180 degrees, are the same run). A chapter-4 control panel re-simulates on
    every change, so each of its sliders must change what the panel shows; elsewhere a
    slider may have no effect in the notebook's current settings (a delay without sampling,
    say): that is reported as a warning, not a failure.
    """
    nb, page, probe, kernel = dashboard
    checked = 0
    inert = []
    for s in sliders(page):
        base = panel_state(page, s["index"])
        for end, key in ((s["min"], "Home"), (s["max"], "End")):
            if abs(position(page, s["index"]) - end) < 1e-12:
                continue  # already there (the page rendered at this end)
            press_key(page, kernel, s["index"], key)
            after = panel_state(page, s["index"])
            what = (f"with {s['label']!r} at its {'minimum' if key == 'Home' else 'maximum'} "
                    f"({page.locator(SLIDER).nth(s['index']).locator('.widget-readout').inner_text()})")
            assert_healthy(nb, page, probe, kernel, what)
            if after == base:
                assert nb not in GAIN_NOTEBOOKS, f"{_rel(nb)} {what}: the panel did not react"
                inert.append(what)
                continue
            if after["images"] == base["images"]:
                changed = [t for t, b in zip(after["html"], base["html"]) if t != b]
                assert any(len(re.findall(r"[A-Za-z]{3,}", t)) >= 3 for t in changed), (
                    f"{_rel(nb)} {what}: figure unchanged and no readable message: {changed}")
            checked += 1
        # back to where it was (the value the reader saw), so the next slider starts from
        # the notebook's values
        if abs(position(page, s["index"]) - s["value"]) > 1e-12:
            type_value(page, kernel, s["index"], s["readout"])
            assert_healthy(nb, page, probe, kernel, f"after resetting {s['label']!r}")
    assert checked > 0
    if inert:
        warnings.warn(f"{_rel(nb)}: the panel showed no change {'; '.join(inert)}", stacklevel=1)


def test_notebook_list_offline(browser, voila_server):
    """Voilà's notebook list (the landing page of ``make app``) loads offline, error-free."""
    ctx = browser.new_context(service_workers="block")
    try:
        page = ctx.new_page()
        probe = PageProbe().attach(page)
        page.goto(voila_server + "voila/tree/notebooks", wait_until="load")
        names = page.locator("a").all_inner_texts()
        assert any(n.strip().endswith(".ipynb") for n in names), names
        page.wait_for_timeout(300)
        assert not probe.problems(), probe.problems()
    finally:
        ctx.close()
