"""How much each page of the built book downloads before the reader scrolls.

Loads every page of ``_build/html`` in headless Chromium (the system binary, as the browser
tests) at 1280 x 900 and at 390 x 844, waits until the network is idle, and prints the bytes
of every response the page received, largest page first, with its three largest files.
Issue 27's target is at most 3 MB per page before scrolling. A byte count, not a time: it is
the same on every machine, and ``tests/browser/test_reading.py`` holds it.

Run after ``make book``: ``python benchmarks/page_weight.py [--width 390]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT / "tests"), str(ROOT / "tests" / "browser")]

from browser_support import (  # noqa: E402
    BOOK_HTML,
    CHROMIUM_ARGS,
    PAGE_WEIGHT_LIMIT,
    built_pages,
    chromium_path,
    page_bytes,
    static_server,
)

TARGET = PAGE_WEIGHT_LIMIT


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--width", type=int, default=1280)
    args = parser.parse_args(argv)
    from playwright.sync_api import sync_playwright

    pages = built_pages(BOOK_HTML)
    if not pages:
        raise SystemExit("page_weight: no built book (run make book)")
    height = 900 if args.width >= 1000 else 844
    rows = []
    with static_server(BOOK_HTML) as base, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)
        for name in pages:
            ctx = browser.new_context(viewport={"width": args.width, "height": height},
                                      service_workers="block")
            page = ctx.new_page()
            sizes = page_bytes(page, base + name)
            ctx.close()
            top = sorted(sizes.items(), key=lambda kv: -kv[1])[:3]
            rows.append((sum(sizes.values()), name, top, base))
        browser.close()
    rows.sort(reverse=True)
    print(f"page weight before scrolling, {args.width} px (target <= {TARGET / 1e6:.1f} MB)")
    for total, name, top, base in rows:
        files = ", ".join(f"{u.removeprefix(base)} {b / 1e6:.2f}" for u, b in top)
        print(f"{total / 1e6:6.2f} MB  {name:50s} {files}")
    over = [r for r in rows if r[0] > TARGET]
    print(f"{len(over)} of {len(rows)} pages over the target")
    return 0


if __name__ == "__main__":
    sys.exit(main())
