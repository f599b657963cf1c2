"""One live panel of each kind, driven by keyboard alone, in Chromium (issue 26, item 3).

On ``fixtures/keyboard_page.md`` (built with the book's ``_config.yml``): a chapter-4
panel, the chapter-1 drive widget, a chapter-3 sliding-mode widget and a chapter-5
explorer. For each, from the element just before the panel, Tab reaches the slider (no
mouse, no script moving focus inside the panel); then the keys of the ARIA Authoring
Practices' slider move it: arrows one step, Page Up and Page Down further in the same
directions, Home to the minimum, End to the maximum. Checked at each key:

* the focused slider shows a focus ring (an outline of at least 2 px, not ``none``);
* its ``aria-valuetext`` carries the value with the control's unit;
* the panel redrew, and its numbers changed on the keys that moved the value to an end;
* the polite live region (``role=status``, ``aria-live=polite``) announces the run in
  one short sentence (one line, at most 240 characters), different after a change.

The tab list of a panel group moves by arrows, Home and End, also when a key comes before
the page's live code has loaded (``book/_static/fl-lazy-live.mjs`` replays it).

No console error, no request off the machine.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from browser_support import FIXTURES, ROOT, _vendor_module, require, static_server

#: (selector of the panel, the slider's name, where its unit comes from)
PANELS = {
    "chapter-4 panel": (".fl-live", None),
    "chapter-1 widget": (".fl-live-widget[data-widget=unicycle-drive]", "v"),
    "sliding-mode widget": (".fl-live-widget[data-widget=scalar-smc]", "epsilon"),
    "chapter-5 explorer": (".fl-live-widget[data-widget=realism]", "c_model"),
}
MAX_TABS = 60
MAX_ANNOUNCEMENT = 240

NUMBERS_JS = """(el) => JSON.stringify([...el.querySelectorAll('[data-quantity], td[data-metric]')]
                  .map(e => e.dataset.value ?? e.textContent))"""
FOCUS_JS = """(el) => { const a = document.activeElement; if (!a || !el.contains(a)) return null;
  const s = getComputedStyle(a);
  return {name: a.name, type: a.type, value: a.value, valuetext: a.getAttribute('aria-valuetext'),
          outline: s.outlineStyle, width: parseFloat(s.outlineWidth)}; }"""


@pytest.fixture(scope="session")
def keyboard_fixture_book(tmp_path_factory) -> Path:
    """fixtures/keyboard_page.md built with the book's _config.yml (executed)."""
    vendor = _vendor_module()
    require(vendor.up_to_date(), "vendored JavaScript missing: run `make vendor` (or make book)")
    jb = Path(sys.executable).with_name("jupyter-book")
    require(jb.is_file(), "jupyter-book is not installed next to the test interpreter")
    src = tmp_path_factory.mktemp("keyboard-book")
    config = (ROOT / "_config.yml").read_text()
    config = re.sub(r"(?m)^(\s*execute_notebooks:).*$", r"\1 force", config)
    (src / "_config.yml").write_text(config)
    (src / "_toc.yml").write_text("format: jb-book\nroot: book/keyboard_page\n")
    book = src / "book"
    book.mkdir()
    for name in ("_static", "_ext", "references.bib"):
        (book / name).symlink_to(ROOT / "book" / name)
    shutil.copy(FIXTURES / "keyboard_page.md", book / "keyboard_page.md")
    proc = subprocess.run([str(jb), "build", str(src), "-W", "-n", "--keep-going"],
                          capture_output=True, text=True, cwd=src)
    assert proc.returncode == 0, f"keyboard fixture book build failed:\n" \
                                 f"{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}"
    return src / "_build" / "html"


def _renders(page, root) -> int:
    return int(page.evaluate("(el) => Number(el.dataset.renders || 0)", root))


def _settled(page, root, after: int, what: str) -> None:
    # a redraw after `after`, and no run pending (the panels' idle() where they have one)
    js = (f"(el) => Number(el.dataset.renders || 0) > {after} && el.dataset.state !== 'busy' "
          "&& (!el.flLive || typeof el.flLive.idle !== 'function' || el.flLive.idle())")
    try:
        page.wait_for_function(js, arg=root, timeout=60_000)
    except Exception as exc:  # playwright TimeoutError
        raise AssertionError(f"no redraw within 60 s after {what}") from exc


def _status(root) -> str:
    live = root.locator("[role=status][aria-live=polite]")
    assert live.count() >= 1, "no polite live region"
    return (live.first.text_content() or "").strip()


def _unit(root, name: str) -> str:
    model = json.loads(root.get_attribute("data-model"))
    return next(c.get("unit") or "" for c in model["controls"] if c["key"] == name)


@pytest.mark.parametrize("kind", list(PANELS))
def test_panel_by_keyboard(keyboard_fixture_book, new_page, kind):
    selector, name = PANELS[kind]
    with static_server(keyboard_fixture_book) as url:
        page, probe = new_page()
        page.goto(url + "book/keyboard_page.html", wait_until="load")
        root = page.locator(selector).first
        root.scroll_into_view_if_needed()
        handle = root.element_handle()
        page.wait_for_function("(el) => Number(el.dataset.renders || 0) >= 1",
                               arg=handle, timeout=60_000)
        _settled(page, handle, 0, f"{kind}: the first run")
        # the starting point: the page element just before the panel (a keyboard user
        # arrives there by Tab or by a heading jump; from there on, keys only)
        page.evaluate("(el) => { const p = document.createElement('a'); p.href = '#';"
                      " p.textContent = 'before'; p.id = 'fl-kbd-start';"
                      " el.parentNode.insertBefore(p, el); p.focus(); }", handle)
        focus = None
        for _ in range(MAX_TABS):
            page.keyboard.press("Tab")
            focus = page.evaluate(FOCUS_JS, handle)
            if focus and focus["type"] == "range" and (name is None or focus["name"] == name):
                break
        assert focus and focus["type"] == "range", f"{kind}: Tab never reached a slider"
        name = focus["name"]
        slider = root.locator(f"input[type=range][name='{name}']")
        lo, hi = float(slider.get_attribute("min")), float(slider.get_attribute("max"))
        step = float(slider.get_attribute("step"))
        unit = _unit(root, name) if root.get_attribute("data-model") else ""
        before_numbers = page.evaluate(NUMBERS_JS, handle)
        before_status = _status(root)
        for key in ("ArrowRight", "ArrowLeft", "PageUp", "PageDown", "End", "Home"):
            old = float(slider.input_value())
            n = _renders(page, handle)
            page.keyboard.press(key)
            new = float(slider.input_value())
            where = f"{kind} {name} {key} ({old} -> {new})"
            want = {"ArrowRight": min(hi, old + step), "ArrowLeft": max(lo, old - step),
                    "End": hi, "Home": lo}.get(key)
            if want is not None:
                assert new == pytest.approx(want), where
            elif key == "PageUp":
                assert new > old or old == hi, where
            else:
                assert new < old or old == lo, where
            focus = page.evaluate(FOCUS_JS, handle)
            assert focus and focus["name"] == name, f"{where}: focus left the slider"
            assert focus["outline"] != "none" and focus["width"] >= 2, \
                f"{where}: no visible focus ring ({focus['outline']} {focus['width']} px)"
            assert focus["valuetext"], f"{where}: no aria-valuetext"
            if unit:
                assert unit in focus["valuetext"], \
                    f"{where}: aria-valuetext {focus['valuetext']!r} without its unit {unit!r}"
            if new == old:
                continue
            _settled(page, handle, n, where)
            numbers = page.evaluate(NUMBERS_JS, handle)
            status = _status(root)
            assert status and "\n" not in status and len(status) <= MAX_ANNOUNCEMENT, \
                f"{where}: announcement {status!r}"
            if key in ("End", "Home"):
                assert numbers != before_numbers, f"{where}: the numbers did not change"
                assert status != before_status, f"{where}: the announcement did not change"
            before_numbers, before_status = numbers, status
        assert not probe.problems(), probe.problems()


def test_tabs_by_keyboard(keyboard_fixture_book, new_page):
    # the tab list is one Tab stop; arrows, Home and End move the selection and the focus,
    # show the selected tab's pane (and start its panel), hide the others
    with static_server(keyboard_fixture_book) as url:
        page, probe = new_page()
        page.goto(url + "book/keyboard_page.html", wait_until="load")
        group = page.locator(".fl-live-group").first
        group.scroll_into_view_if_needed()
        handle = group.element_handle()
        page.evaluate("(el) => { const p = document.createElement('a'); p.href = '#';"
                      " p.textContent = 'before'; el.parentNode.insertBefore(p, el); p.focus(); }",
                      handle)
        page.keyboard.press("Tab")
        tabs = group.locator("[role=tab]")
        assert tabs.count() == 2
        state_js = """(el) => { const tabs = [...el.querySelectorAll('[role=tab]')];
            const a = document.activeElement;
            return {focused: tabs.indexOf(a),
                    selected: tabs.map(t => t.getAttribute('aria-selected')),
                    hidden: [...el.querySelectorAll('[role=tabpanel]')].map(p => p.hidden),
                    outline: a && getComputedStyle(a).outlineStyle}; }"""
        s = page.evaluate(state_js, handle)
        assert s["focused"] == 0 and s["selected"] == ["true", "false"], s
        assert s["outline"] != "none", f"no focus ring on the tab: {s}"
        # a key pressed before the page's panel code has loaded is replayed once it has
        # (fl-lazy-live.mjs), so the state is waited for rather than read at once
        for key, want in (("ArrowRight", 1), ("ArrowLeft", 0), ("End", 1), ("Home", 0),
                          ("ArrowLeft", 1)):
            page.keyboard.press(key)
            try:
                page.wait_for_function(f"(el) => ({state_js})(el).focused === {want}",
                                       arg=handle, timeout=30_000)
            except Exception:  # playwright TimeoutError: the assertion below reports the state
                pass
            s = page.evaluate(state_js, handle)
            assert s["focused"] == want, f"{key}: {s}"
            assert s["selected"] == ["true" if i == want else "false" for i in range(2)], s
            assert s["hidden"] == [i != want for i in range(2)], s
        # the pane shown by keyboard runs its panel
        pane = group.locator("[role=tabpanel]").nth(1).locator(".fl-live")
        page.wait_for_function("(el) => Number(el.dataset.renders || 0) >= 1",
                               arg=pane.element_handle(), timeout=60_000)
        assert not probe.problems(), probe.problems()


def test_a_tab_key_before_the_panel_code_has_loaded_is_replayed(keyboard_fixture_book,
                                                                new_page):
    # the page's live code (live/panel.mjs) loads only when a panel nears the viewport or
    # takes focus; a key on a tab before it is there must not be lost. The request for it
    # is held until the key was pressed, so the key always comes first.
    with static_server(keyboard_fixture_book) as url:
        page, probe = new_page()
        held = []
        page.route("**/live/panel.mjs", lambda route: held.append(route))
        page.goto(url + "book/keyboard_page.html", wait_until="load")
        group = page.locator(".fl-live-group").first
        handle = group.element_handle()
        group.locator("[role=tab]").first.focus()
        page.keyboard.press("End")
        for _ in range(600):    # until the page asks for its code (a condition, not a pace)
            if held:
                break
            page.wait_for_timeout(50)
        assert held, "focusing a tab did not start loading the panel code"
        state_js = """(el) => { const tabs = [...el.querySelectorAll('[role=tab]')];
            return {focused: tabs.indexOf(document.activeElement),
                    selected: tabs.map(t => t.getAttribute('aria-selected'))}; }"""
        early = page.evaluate(state_js, handle)
        assert early == {"focused": 0, "selected": ["true", "false"]}, \
            f"the key acted before the code was there: {early}"
        for route in held:
            route.continue_()
        try:
            page.wait_for_function(f"(el) => ({state_js})(el).focused === 1", arg=handle,
                                   timeout=60_000)
        except Exception as exc:  # playwright TimeoutError
            raise AssertionError("the key pressed before the code loaded was lost: "
                                 f"{page.evaluate(state_js, handle)}") from exc
        assert page.evaluate(state_js, handle) == {"focused": 1, "selected": ["false", "true"]}
        pane = group.locator("[role=tabpanel]").nth(1).locator(".fl-live")
        page.wait_for_function("(el) => Number(el.dataset.renders || 0) >= 1",
                               arg=pane.element_handle(), timeout=60_000)
        assert not probe.problems(), probe.problems()
