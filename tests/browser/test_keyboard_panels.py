"""One live panel of each kind driven by keyboard alone, as a screen-reader user meets it.

Issue 26, item 3. On the built book, for a chapter-4 control panel (its tab group), the
chapter-1 drive widget, the chapter-2 geometry widget, a chapter-3 sliding-mode widget
and each chapter-5 explorer that is live on its page:

* Tab, from just before the panel until focus leaves it, reaches every control it shows
  (sliders, drop-downs, check boxes, buttons, the selected tab, the "your own scenario"
  box and, once Enter has opened it, its file input and text field);
* every control Tab lands on draws a focus ring (a computed outline or box-shadow);
* each slider has a label, shows its unit (not only on hover) and speaks its value as
  ``aria-valuetext`` "name = value unit", kept up to date; the keys of the ARIA Authoring
  Practices move it: Home and End to its ends, the arrows by one step, Page Up and Page
  Down by more than one step and back;
* the arrow keys (and Home, End) move between the tabs of a tab group, focus following;
* after a run started from the keyboard, the metrics shown change, and the panel's polite
  live region (``aria-live="polite"``) says so in one short line that carries one of the
  numbers now shown.

The panels' numbers are checked against Python elsewhere (test_browser_live.py,
test_browser_sliding.py, test_browser_twins.py); here only what a keyboard and a screen
reader get. Waits are bounded hangs (no verdict on speed).
"""

from __future__ import annotations

import json
import math
import re

import pytest
from browser_support import BOOK_HTML

#: (name, page, CSS selector of the panel's outermost element, the live element inside it)
CASES = [
    ("ch4-panel", "notebooks/ch4-2-line.html", ".fl-live-group", ".fl-live"),
    ("ch1-drive", "notebooks/ch1-unicycle.html",
     ".fl-live-widget[data-widget=unicycle-drive]", None),
    ("ch2-geometry", "notebooks/ch2-leader-follower.html",
     ".fl-live-widget[data-widget=formation-geometry]", None),
    ("ch3-sliding", "notebooks/ch3-1-sliding-mode-basics.html",
     ".fl-live-widget[data-widget=scalar-smc]", None),
    ("ch5-realism", "notebooks/ch5-1-realism.html", ".fl-live-widget[data-widget=realism]", None),
    ("ch5-fair", "notebooks/ch5-2-fair-comparison.html", ".fl-live-widget, .fl-live-group", None),
    ("ch5-safety", "notebooks/ch5-3-safety.html", ".fl-live-widget[data-widget=safety]", None),
    ("ch5-tuning", "notebooks/ch5-4-tuning.html", ".fl-live-widget, .fl-live-group", None),
    ("ch5-scale", "notebooks/ch5-5-scale.html", ".fl-live-widget[data-widget=scale]", None),
]

#: What Tab may land on inside a panel (a tab with tabindex -1 is reached by the arrows).
CONTROLS = ("input, select, button, textarea, summary, [role=tab], a[href], "
            "[tabindex]:not([tabindex='-1'])")

MARK_JS = """([root, sel]) => {
  const shown = (e) => !e.closest('[hidden]') && !e.hidden && !e.disabled
                       && !e.closest('fieldset[disabled]') && e.getClientRects().length > 0
                       && getComputedStyle(e).visibility !== 'hidden';
  const all = [...root.querySelectorAll(sel)].filter(shown)
     .filter((e) => !(e.getAttribute('role') === 'tab' && e.tabIndex < 0))
     // a box made focusable because it scrolls (fl-a11y.js) comes and goes with its
     // content's width: not a control (test_a11y.py holds it to axe's rule)
     .filter((e) => !e.dataset.flScroll);
  all.forEach((e, i) => { if (!e.dataset.kbd) e.dataset.kbd = 'k' + i + '-' + e.tagName; });
  return all.map((e) => e.dataset.kbd);
}"""

ACTIVE_JS = """(root) => {
  const a = document.activeElement;
  if (!a || !root.contains(a)) return null;
  const cs = getComputedStyle(a);
  const ring = (cs.outlineStyle !== 'none' && parseFloat(cs.outlineWidth) > 0)
               || (cs.boxShadow && cs.boxShadow !== 'none');
  const details = a.tagName === 'SUMMARY' ? a.parentElement : null;
  return {id: a.dataset.kbd || null, tag: a.tagName, type: a.type || null,
          role: a.getAttribute('role'), name: a.name || a.textContent.trim().slice(0, 40),
          ring, outline: cs.outlineStyle + ' ' + cs.outlineWidth, shadow: cs.boxShadow,
          closedDetails: Boolean(details && details.tagName === 'DETAILS' && !details.open)};
}"""

SLIDER_JS = """(i) => {
  const lab = i.labels && i.labels[0];
  const box = i.closest('.fl-live-control') || i.parentElement;
  const out = box.querySelector('output');
  return {value: Number(i.value), min: Number(i.min), max: Number(i.max), step: Number(i.step),
          label: lab ? lab.innerText.trim() : '', shown: box.innerText,
          readout: out ? out.textContent.trim() : null,
          valuetext: i.getAttribute('aria-valuetext') || ''};
}"""

VALUES_JS = """(root) => Object.fromEntries(
  [...root.querySelectorAll('td[data-metric], [data-quantity]')]
    .map((e) => [e.dataset.metric || e.dataset.quantity, e.dataset.value]))"""

LIVE_JS = """(root) => [...root.querySelectorAll('[aria-live=polite]')]
  .filter((e) => !e.closest('[hidden]')).map((e) => e.textContent.trim())"""

RENDERS_JS = "(el) => Number(el.dataset.renders || 0)"


def _renders(page, live) -> int:
    return page.evaluate(RENDERS_JS, live)


def _wait_idle(page, live, after: int, where: str, what: str) -> None:
    try:
        page.wait_for_function(
            f"(el) => Number(el.dataset.renders || 0) > {after} && "
            "(el.flLive.idle ? el.flLive.idle() : true)", arg=live, timeout=120_000)
    except Exception as exc:  # playwright TimeoutError
        raise AssertionError(f"{where}: no redraw within 120 s after {what}") from exc


def _units(page, root) -> dict[str, str]:
    """Each slider's unit, by its input name, from the panel's model (data-model)."""
    models = page.evaluate("""(root) => [root, ...root.querySelectorAll('[data-model]')]
        .filter((e) => e.dataset && e.dataset.model).map((e) => e.dataset.model)""", root)
    out = {}
    for m in models:
        for c in json.loads(m).get("controls", []):
            out[c["key"]] = c.get("unit", "")
    return out


def _numbers(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)]


def check_slider(page, slider, unit: str, where: str) -> list[str]:
    """Label, unit, aria-valuetext, and the APG keys of one focused slider."""
    problems = []
    s = page.evaluate(SLIDER_JS, slider)
    name = slider.get_attribute("name")
    if not s["label"]:
        problems.append(f"{where}: slider {name} has no label")
    shown_unit = unit.split()[-1] if unit else ""
    if unit and shown_unit not in s["shown"] and shown_unit not in s["valuetext"]:
        problems.append(f"{where}: slider {name} does not show its unit {unit!r} "
                        f"(shown: {s['shown']!r})")
    if not re.fullmatch(r".+ = .+", s["valuetext"]):
        problems.append(f"{where}: slider {name}: aria-valuetext {s['valuetext']!r} is not "
                        "'name = value unit'")
    elif unit and unit not in s["valuetext"] and not re.search(r"[^\d.\s-]\s*$",
                                                               s["valuetext"]):
        problems.append(f"{where}: slider {name}: aria-valuetext {s['valuetext']!r} "
                        f"lacks the unit {unit!r}")
    step, lo, hi = s["step"], s["min"], s["max"]
    tol = 1e-9 * max(1.0, abs(hi), abs(lo))

    def press(key: str) -> float:
        page.keyboard.press(key)
        return float(slider.input_value())

    got = {"Home": press("Home"), "End": press("End")}
    after_end = page.evaluate(SLIDER_JS, slider)
    got["PageDown"] = press("PageDown")
    got["PageUp"] = press("PageUp")
    got["Home2"] = press("Home")
    got["ArrowRight"] = press("ArrowRight")
    got["ArrowUp"] = press("ArrowUp")
    got["ArrowLeft"] = press("ArrowLeft")
    got["ArrowDown"] = press("ArrowDown")
    want = {"Home": lo, "End": hi, "PageUp": hi, "Home2": lo, "ArrowRight": lo + step,
            "ArrowUp": min(hi, lo + 2 * step), "ArrowLeft": lo + step, "ArrowDown": lo}
    for k, v in want.items():
        if abs(got[k] - v) > tol + 1e-9 * abs(v):
            problems.append(f"{where}: slider {name}: {k.rstrip('2')} gave {got[k]}, want {v}")
    if not (got["PageDown"] < hi - step + tol):
        problems.append(f"{where}: slider {name}: Page Down from the end moved to "
                        f"{got['PageDown']} (want at least one step down from {hi})")
    if after_end["valuetext"] == s["valuetext"] and s["value"] != hi:
        problems.append(f"{where}: slider {name}: aria-valuetext not updated at the end "
                        f"({after_end['valuetext']!r})")
    elif after_end["readout"] and after_end["readout"] not in after_end["valuetext"]:
        problems.append(f"{where}: slider {name}: aria-valuetext {after_end['valuetext']!r} "
                        f"does not say the value shown {after_end['readout']!r}")
    # back where it was (its value, not a key sequence: the next checks start there)
    page.evaluate("""([i, v]) => { i.value = String(v);
        i.dispatchEvent(new Event('input', {bubbles: true})); }""", [slider, s["value"]])
    return problems


def tab_through(page, root, where: str) -> tuple[list[dict], list[str]]:
    """Tab from just before ``root`` until focus leaves it; open closed <details> with Enter
    and check each slider met on the way. Returns the stops and the problems found."""
    page.evaluate("""(root) => { const b = document.createElement('button');
        b.id = 'kbd-start'; b.textContent = 'start'; root.before(b); b.focus(); }""", root)
    units = _units(page, root)
    stops, problems = [], []
    for _ in range(400):
        page.keyboard.press("Tab")
        a = page.evaluate(ACTIVE_JS, root)
        if a is None:
            break
        stops.append(a)
        if not a["ring"]:
            problems.append(f"{where}: no visible focus ring on {a['tag']} {a['name']!r} "
                            f"(outline {a['outline']}, box-shadow {a['shadow']})")
        if a["closedDetails"]:
            page.keyboard.press("Enter")
        if a["tag"] == "INPUT" and a["type"] == "range":
            slider = page.evaluate_handle("() => document.activeElement")
            name = a["name"]
            problems += check_slider(page, slider, units.get(name, ""), where)
    else:
        problems.append(f"{where}: focus never left the panel after 400 Tabs (a trap)")
    return stops, problems


def check_tabs(page, root, where: str) -> list[str]:
    """Arrow keys, Home and End on a tab list: selection and focus follow."""
    tabs = root.locator(":scope > .fl-live-tabs > [role=tab]")
    n = tabs.count()
    if n < 2:
        return []
    problems = []
    state_js = """(root) => {
        const t = [...root.querySelectorAll(':scope > .fl-live-tabs > [role=tab]')];
        return {selected: t.findIndex((x) => x.getAttribute('aria-selected') === 'true'),
                focused: t.indexOf(document.activeElement)}; }"""
    tabs.nth(0).focus()
    for key, want in (("ArrowRight", 1), ("ArrowLeft", 0), ("ArrowLeft", n - 1),
                      ("Home", 0), ("End", n - 1), ("ArrowRight", 0)):
        page.keyboard.press(key)
        st = page.evaluate(state_js, root.element_handle())
        if st != {"selected": want, "focused": want}:
            problems.append(f"{where}: tab list: {key} gave {st}, want tab {want} selected "
                            "and focused")
    return problems


def announce_after_run(page, root, live, where: str, action: str | None,
                       redraws_on_input: bool = True) -> list[str]:
    """A run started by the keyboard: the metrics shown change and the live region says so.

    ``redraws_on_input``: the panel re-runs on a slider move (a study panel waits for Run).
    """
    rh = root.element_handle()
    # tab_through's own key presses may have left a run (its reset) in flight: the numbers
    # "before" are the settled ones
    try:
        page.wait_for_function("(el) => !el.flLive || !el.flLive.idle || el.flLive.idle()",
                               arg=live, timeout=120_000)
    except Exception as exc:  # playwright TimeoutError
        raise AssertionError(f"{where}: the panel did not settle within 120 s") from exc
    before = page.evaluate(VALUES_JS, live)
    said = page.evaluate(LIVE_JS, rh)
    slider = root.locator("input[type=range]").first
    slider.focus()
    n = _renders(page, live)
    value = float(slider.input_value())
    hi = float(slider.get_attribute("max"))
    page.keyboard.press("Home" if math.isclose(value, hi) else "End")
    if redraws_on_input:
        _wait_idle(page, live, n, where, "End on the first slider")
    if action:
        button = root.locator(f"button[name={action}]")
        button.focus()
        n = _renders(page, live)
        page.keyboard.press("Enter")
        _wait_idle(page, live, n, where, f"Enter on {action}")
    after = page.evaluate(VALUES_JS, live)
    now = page.evaluate(LIVE_JS, rh)
    problems = []
    if not now:
        return [f"{where}: no polite live region (aria-live=polite)"]
    if after == before:
        problems.append(f"{where}: the metrics shown did not change after the run "
                        f"({slider.get_attribute('name')} from {value} to "
                        f"{slider.input_value()}; live region: {now})")
    shown = [json.loads(v) for v in after.values() if v not in (None, "null")]
    shown = [v for v in shown if isinstance(v, (int, float))]
    line = max(now, key=len)
    if now == said:
        problems.append(f"{where}: the live region did not change: {line!r}")
    if "\n" in line or len(line) > 200 or not line:
        problems.append(f"{where}: the announcement is not one short line: {line!r}")
    if not any(math.isclose(x, v, rel_tol=6e-3, abs_tol=6e-3) or
               math.isclose(x, abs(v), rel_tol=6e-3, abs_tol=6e-3)
               for x in _numbers(line) for v in shown):
        problems.append(f"{where}: the announcement {line!r} carries none of the numbers "
                        f"shown ({', '.join(f'{v:.4g}' for v in shown[:8])})")
    return problems


@pytest.mark.parametrize(("name", "page_path", "selector", "inner"), CASES,
                         ids=[c[0] for c in CASES])
def test_panel_by_keyboard(book_server, new_page, name, page_path, selector, inner):
    html = (BOOK_HTML / page_path)
    if not html.is_file():
        pytest.skip(f"{page_path} is not in this build")
    page, probe = new_page()
    page.goto(book_server + page_path, wait_until="load")
    roots = page.locator(selector)
    if roots.count() == 0:
        pytest.skip(f"{page_path}: no live control on this page in this build (its figures "
                    "are precomputed; the live version is another branch's work)")
    root = roots.first
    root.scroll_into_view_if_needed()
    # the panels' code loads as a panel nears the viewport (book/_ext/lean_pages.py): the
    # panel is built, controls and all, only then
    try:
        page.wait_for_function("(el) => el.querySelector('input, select') !== null",
                               arg=root.element_handle(), timeout=120_000)
    except Exception as exc:
        raise AssertionError(f"{name}: the panel's controls were not built within 120 s") \
            from exc
    live = (root.locator(inner).first if inner else root).element_handle()
    where = f"{name} ({page_path})"
    # A study panel (ch5-2, ch5-4) computes only when asked: its first result comes from
    # Enter on its Run button, pressed by keyboard like everything else here.
    runs_on_request = root.locator("button[name=run]").count() > 0
    if runs_on_request:
        try:
            page.wait_for_function("(el) => el.dataset.state === 'idle'", arg=live,
                                   timeout=120_000)
        except Exception as exc:
            raise AssertionError(f"{where}: the study panel was not ready within 120 s") from exc
        root.locator("button[name=run]").focus()
        page.keyboard.press("Enter")
        _wait_idle(page, live, 0, where, "Enter on run")
    try:
        page.wait_for_function("(el) => Number(el.dataset.renders || 0) >= 1 && "
                               "(el.flLive.idle ? el.flLive.idle() : true)",
                               arg=live, timeout=120_000)
    except Exception as exc:
        raise AssertionError(f"{name}: the panel did not draw within 120 s") from exc
    expected = page.evaluate(MARK_JS, [root.element_handle(), CONTROLS])
    stops, problems = tab_through(page, root.element_handle(), where)
    expected = set(expected) | set(page.evaluate(MARK_JS, [root.element_handle(), CONTROLS]))
    reached = {s["id"] for s in stops}
    missed = sorted(expected - reached)
    if missed:
        problems.append(f"{where}: Tab never reached {missed}")
    kinds = {(s["tag"], s["type"]) for s in stops}
    assert ("INPUT", "range") in kinds, f"{where}: Tab reached no slider: {stops}"
    if inner:   # the chapter-4 panels: the scenario box's file input is a stop
        assert ("INPUT", "file") in kinds, f"{where}: Tab never reached the file input"
    problems += check_tabs(page, root, where)
    action = "drive" if name == "ch1-drive" else ("run" if runs_on_request else None)
    problems += announce_after_run(page, root, live, where, action,
                                   redraws_on_input=not runs_on_request)
    problems += probe.problems()
    assert not problems, "\n  ".join([f"{len(problems)} problems:"] + problems[:30])
