"""Where the CPU of an accessibility scan goes: each phase of ``test_a11y.scan``, per page.

A measurement, never a verdict (as ``voila_profile.py`` is for the Voilà kernels). Each
page of the built book is loaded in a fresh context of its own Chromium, as
``shared_book_pages`` loads it, and scanned as ``test_a11y.scan`` scans it, phase by phase,
with the same scripts; after each phase the CPU of Chromium's processes (browser,
renderer, GPU, workers: every descendant of this process) is read from ``/proc``. After
the scan the page is left alone for ``IDLE_S`` seconds: the CPU it spends then is work
nobody checks (an animation, a panel computing ahead), printed per second. The load of a
page is not split (a renderer of the context just closed may end during it), only timed.

Usage (with a built book, ``make book``)::

    python tests/browser/a11y_profile.py [--width 1280|390] [PAGE ...]

Phases: ``mathjax`` (the typesetting the scan waits for), ``axe-load`` (injecting
axe-core), ``panels`` (every visible live panel's first run), ``tab panels`` and
``tab scans`` (each panel tab but the first: its panel's first run, its pane's scan),
``again`` (the first tabs selected again), ``scan`` (the whole page).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: Seconds the page is left alone after its scan (its idle CPU is measured over them).
IDLE_S = 2.0


def tree_cpu(root: int) -> float:
    """CPU seconds (user + system) of the live descendants of ``root``."""
    tick = os.sysconf("SC_CLK_TCK")
    children: dict[int, list[tuple[int, float]]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2:].split()
        children.setdefault(int(fields[1]), []).append(
            (int(entry), (int(fields[11]) + int(fields[12])) / tick))
    total, stack = 0.0, [root]
    while stack:
        for pid, cpu in children.get(stack.pop(), []):
            total += cpu
            stack.append(pid)
    return total


def _page_phases(browser, url: str, width: int, a11y) -> tuple[float, dict, float, int]:
    """``(load wall s, CPU s by phase, idle CPU s per s, elements)`` of one page."""
    from browser_support import SHARED_HEIGHTS, page_bytes

    me = os.getpid()
    ctx = browser.new_context(viewport={"width": width, "height": SHARED_HEIGHTS.get(width, 900)},
                              service_workers="block")
    page = ctx.new_page()
    page.set_default_timeout(120_000)
    t0 = time.perf_counter()
    page_bytes(page, url)
    load_s = time.perf_counter() - t0
    phases: dict[str, float] = {}
    last = [tree_cpu(me)]

    def mark(phase: str) -> None:
        now = tree_cpu(me)
        phases[phase] = phases.get(phase, 0.0) + now - last[0]
        last[0] = now

    def wait_panels() -> None:
        page.evaluate(a11y.WAIT_PANELS_JS, page.evaluate_handle(a11y.VISIBLE_PANELS_JS))

    try:
        page.evaluate("async () => { if (window.MathJax?.startup?.promise) "
                      "await MathJax.startup.promise; }")
        mark("mathjax")
        page.add_script_tag(path=str(a11y.AXE))
        mark("axe-load")
        wait_panels()
        mark("panels")
        others = page.evaluate(a11y.OTHER_TABS_JS)
        for g, t in others:
            pane = page.evaluate_handle(a11y.SELECT_TAB_JS, [g, t])
            wait_panels()
            mark("tab panels")
            page.evaluate(a11y.AXE_RUN_JS, [pane, a11y.TAGS])
            mark("tab scans")
        for g in sorted({g for g, _t in others}):
            page.evaluate_handle(a11y.SELECT_TAB_JS, [g, 0])
        wait_panels()
        mark("again")
        page.evaluate("() => window.scrollTo(0, 0)")
        page.evaluate(a11y.AXE_RUN_JS, [None, a11y.TAGS])
        mark("scan")
        time.sleep(IDLE_S)
        idle = (tree_cpu(me) - last[0]) / IDLE_S
        elements = page.evaluate("() => document.querySelectorAll('*').length")
    finally:
        ctx.close()
    return load_s, phases, idle, elements


def profile(pages: list[str] | None, width: int) -> None:
    """Print each page's phases (CPU s) and their totals over ``pages`` (default: all)."""
    sys.path[:0] = [str(HERE), str(HERE.parent)]
    import test_a11y as a11y
    from browser_support import BOOK_HTML, CHROMIUM_ARGS, chromium_path, static_server
    from playwright.sync_api import sync_playwright

    pages = pages or a11y.PAGES
    if not pages:
        sys.exit("the book is not built: run `make book` first")
    totals: dict[str, float] = {}
    with static_server(BOOK_HTML) as base, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS,
                                     headless=True)
        for name in pages:
            load_s, phases, idle, elements = _page_phases(browser, base + name, width, a11y)
            for k, v in phases.items():
                totals[k] = totals.get(k, 0.0) + v
            totals["idle per s"] = totals.get("idle per s", 0.0) + idle
            print(f"{name:48} load {load_s:4.1f} s wall, {elements:6d} elements; CPU s: "
                  + ", ".join(f"{k} {v:.1f}" for k, v in phases.items() if v >= 0.05)
                  + f"; idle {idle:.2f} CPU s per s", flush=True)
        browser.close()
    print(f"all {len(pages)} pages at {width} px, CPU s: "
          + ", ".join(f"{k} {v:.1f}" for k, v in totals.items()))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--width", type=int, default=1280, choices=(1280, 390),
                        help="viewport width (px), as test_a11y scans")
    parser.add_argument("pages", nargs="*", help="pages of the build (default: every page)")
    args = parser.parse_args()
    profile(args.pages or None, args.width)
