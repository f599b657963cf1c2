"""Print the book to one PDF: ``python tools/book_pdf.py`` (``make pdf``).

Jupyter Book's ``pdfhtml`` builder builds the book as a single HTML page and prints it with
Chromium through pyppeteer, which downloads a Chromium of its own: not possible on a
machine without network access, and a second browser next to the one the tests use. This
does the same two steps with what the project already has: ``jupyter-book build
--builder singlehtml`` (into ``_build/singlehtml``), then the system Chromium (Debian's
``chromium``, ``$CHROMIUM``) driven by Playwright prints that page, served on 127.0.0.1,
once MathJax has typeset it. The PDF is ``_build/pdf/book.pdf``.

The live panels are scripts: on paper they show their first run (the page waits until
each has drawn), and the animations their first frame.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests" / "browser"))

from browser_support import CHROMIUM_ARGS, chromium_path, static_server  # noqa: E402

WAIT_JS = """async () => {
  if (window.MathJax?.startup?.promise) await MathJax.startup.promise;
  // Figures load lazily on the web (book/_ext/lean_pages.py); on paper every one is there.
  document.querySelectorAll('img[loading=lazy]').forEach(i => { i.loading = 'eager'; });
  if (window.flLoadAllAnimations) await window.flLoadAllAnimations();
  const t0 = performance.now();
  for (const p of document.querySelectorAll('.fl-live')) {
    while (Number(p.dataset.renders || 0) < 1 && p.dataset.state !== 'error' &&
           !p.closest('[hidden]') && performance.now() - t0 < 300000) {
      p.scrollIntoView();
      await new Promise(r => setTimeout(r, 100));
    }
  }
  while (![...document.images].every(i => i.complete) && performance.now() - t0 < 300000)
    await new Promise(r => setTimeout(r, 100));
}"""


def build_singlehtml() -> Path:
    """``jupyter-book build --builder singlehtml``; returns the folder with index.html."""
    jb = Path(sys.executable).with_name("jupyter-book")
    cmd = [str(jb), "build", str(ROOT), "--builder", "singlehtml", "-W", "-n", "--keep-going"]
    subprocess.run(cmd, check=True, cwd=ROOT)
    out = ROOT / "_build" / "singlehtml"
    if not (out / "index.html").is_file():
        raise SystemExit(f"book_pdf: the single-page build wrote no {out / 'index.html'}")
    return out


def single_page(html_dir: Path) -> str:
    """The page holding the whole book, relative to ``html_dir``: Jupyter Book's
    ``index.html`` only forwards to the root document (``book/intro.html``)."""
    index = (html_dir / "index.html").read_text(encoding="utf-8", errors="replace")
    m = re.search(r'http-equiv="Refresh"\s+content="0;\s*url=([^"]+)"', index, re.I)
    return m.group(1) if m else "index.html"


def print_pdf(html_dir: Path, pdf: Path) -> None:
    """Print ``html_dir/index.html`` to ``pdf`` with the system Chromium."""
    from playwright.sync_api import sync_playwright

    # A hosted runner has Google Chrome rather than Debian's Chromium; either prints alike.
    exe = chromium_path() or shutil.which("google-chrome")
    if exe is None:
        raise SystemExit("book_pdf: Chromium not found (apt-get install chromium, or set "
                         "$CHROMIUM)")
    pdf.parent.mkdir(parents=True, exist_ok=True)
    with static_server(html_dir) as url, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1000, "height": 1400})
            page.set_default_timeout(600_000)
            page.goto(url + single_page(html_dir), wait_until="load")
            page.evaluate(WAIT_JS)
            page.emulate_media(media="print")
            page.pdf(path=str(pdf), format="A4", print_background=True,
                     margin={"top": "18mm", "bottom": "18mm", "left": "16mm",
                             "right": "16mm"})
        finally:
            browser.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--no-build", action="store_true",
                        help="print the existing _build/singlehtml without building it")
    parser.add_argument("--out", type=Path, default=ROOT / "_build" / "pdf" / "book.pdf")
    args = parser.parse_args(argv)
    html_dir = ROOT / "_build" / "singlehtml" if args.no_build else build_singlehtml()
    print_pdf(html_dir, args.out)
    shown = args.out.relative_to(ROOT) if args.out.is_relative_to(ROOT) else args.out
    print(f"book_pdf: wrote {shown} ({args.out.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
