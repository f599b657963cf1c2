"""Time every Voilà dashboard from its first byte to its first control; prints, asserts nothing.

    python benchmarks/bench_dashboards.py [notebooks ...]

Starts Voilà on 127.0.0.1 (the offline template and the bounded kernel manager of the
browser tests) and the system Chromium (Playwright, never downloaded), opens each notebook
whose stored outputs display widgets, one at a time, and prints the seconds from the first
byte of the page (a kernel is running for it) to the first slider readout on screen (Voilà
has executed the cells up to it: it renders progressively, as for ``make app``, so the later
cells may still be running), and from the request to that control. Each page is then
closed as a reader closes it, which shuts its kernel down. The calibration of the browser
tests (a warm 4.5.1 run) is printed first, so figures from different machines can be
compared. Issue 14's bound: 15 s on a machine where the warm run takes about 115 ms.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests" / "browser"))

from browser_support import (  # noqa: E402 - after the path is set
    CHROMIUM_ARGS,
    KernelMonitor,
    chromium_path,
    free_port,
    measure_calibration,
    voila_command,
    voila_env,
)
from test_browser_voila import WIDGET_NOTEBOOKS  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="*", type=Path, default=WIDGET_NOTEBOOKS)
    parser.add_argument("--timeout", type=float, default=600.0,
                        help="seconds to wait for a first control before giving up")
    parser.add_argument("--voila-arg", action="append", default=[], metavar="ARG",
                        help="one more option for Voilà (repeatable), e.g. "
                             "--voila-arg=--VoilaConfiguration.progressive_rendering=True")
    args = parser.parse_args(argv)
    chromium = chromium_path()
    if chromium is None:
        print("Chromium not found (Debian: apt-get install chromium); nothing measured")
        return 1
    from playwright.sync_api import sync_playwright

    print("calibration:", measure_calibration().describe(), flush=True)
    port = free_port()
    log = open("/dev/null", "w")  # noqa: SIM115 - closed with the server
    proc = subprocess.Popen(voila_command(ROOT, port) + args.voila_arg, cwd=ROOT,
                            env=voila_env(), stdout=log, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}/"
    try:
        while True:
            try:
                with urllib.request.urlopen(base, timeout=2):
                    break
            except OSError:
                if proc.poll() is not None:
                    print("Voilà exited with", proc.returncode)
                    return 1
                time.sleep(0.25)
        print(f"{'dashboard':34s} {'to controls (s)':>15s} {'request to controls (s)':>24s}",
              flush=True)
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
            for nb in args.notebooks:
                nb = Path(nb).resolve()
                page = browser.new_context(viewport={"width": 1400, "height": 1000}).new_page()
                kernel = KernelMonitor(page)
                t_request = time.monotonic()
                page.goto(base + "voila/render/" + nb.relative_to(ROOT).as_posix(),
                          wait_until="commit", timeout=args.timeout * 1000)
                t0 = time.monotonic()
                try:
                    page.wait_for_selector(".widget-slider .widget-readout",
                                           timeout=args.timeout * 1000)
                    now = time.monotonic()
                    shown = f"{now - t0:15.1f} {now - t_request:24.1f}"
                except Exception:  # playwright's TimeoutError
                    shown = f"{'> ' + format(args.timeout, 'g'):>15s}"
                print(f"{nb.name:34s} {shown}", flush=True)
                kernel.shutdown(base)
            browser.close()
    finally:
        proc.terminate()
        proc.wait(timeout=30)
        log.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
