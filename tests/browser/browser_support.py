"""Helpers and fixtures of the browser tests: system Chromium, Playwright, local servers.

The tests never download a browser (no ``playwright install``): they drive the system
Chromium (``/usr/bin/chromium``, Debian package ``chromium``; another binary can be named
with ``$CHROMIUM``). Without it, or without the ``playwright`` package, every browser test
is skipped with the reason, except under ``CI=true``, where they fail: CI must run them.

Everything a test loads is served on 127.0.0.1 (a static server for the built book, a Voilà
server for the live notebooks); a request to any other host is recorded and makes the test
fail, and Chromium is started so that it cannot resolve any other host name anyway.
"""

from __future__ import annotations

import functools
import http.server
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

import pytest
from tiers import IN_CI, require  # noqa: F401 - the browser tests take both from here

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
FIXTURES = HERE / "fixtures"
#: The built book under test (``make book`` writes it here); ``$BOOK_HTML`` names another build.
BOOK_HTML = Path(os.environ.get("BOOK_HTML") or ROOT / "_build" / "html")

#: Flags for a headless, quiet Chromium on a machine with a closed network: no sandbox (root),
#: no GPU, none of Chromium's own background connections, no host name but localhost resolves.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--no-first-run",
    "--disable-dev-shm-usage",
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE localhost, EXCLUDE 127.0.0.1",
]

LOCAL_HOSTS = {"127.0.0.1", "localhost", "::1", "[::1]"}

#: Round trips measured by the Voilà tests, printed at the end of the run.
ROUND_TRIPS: dict[str, list[float]] = {}
#: Seconds from a dashboard's first byte to its first control, printed at the end of the run.
TIME_TO_CONTROLS: dict[str, float] = {}
#: Every comparison with Python made at a tolerance looser than 1e-9, or not made, with its
#: reason: printed at the end of the run (no tolerance is infinite or silent).
LOOSE_COMPARISONS: list[str] = []


def chromium_path() -> str | None:
    """The system Chromium, or None."""
    named = os.environ.get("CHROMIUM")
    for candidate in (named, shutil.which("chromium"), "/usr/bin/chromium"):
        if candidate and Path(candidate).is_file() and os.access(candidate, os.X_OK):
            return candidate
    return None


def is_local(url: str) -> bool:
    """True for URLs that stay on this machine (or in the page: data:, blob:, about:)."""
    parts = urlsplit(url)
    if parts.scheme in ("data", "blob", "about", "javascript", "chrome-error"):
        return True
    return parts.hostname in LOCAL_HOSTS


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def browser():
    """One headless Chromium for the session (Playwright, system binary)."""
    path = chromium_path()
    require(path, "Chromium not found (install Debian's package: apt-get install chromium); "
                  "the browser tests never download a browser")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:  # pragma: no cover - depends on the environment
        require(False, "the playwright Python package is not installed (pip install -r "
                       "requirements.txt)")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=path, args=CHROMIUM_ARGS, headless=True)
        try:
            yield b
        finally:
            b.close()


@dataclass
class PageProbe:
    """Everything a page did that a test may object to."""

    console_errors: list[str] = field(default_factory=list)
    page_errors: list[str] = field(default_factory=list)
    external: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)

    def attach(self, page) -> PageProbe:
        page.on("console", self._console)
        page.on("pageerror", lambda exc: self.page_errors.append(str(exc)))
        page.on("request", self._request)
        page.on("requestfailed", lambda r: self.failed.append(f"{r.url} ({r.failure})"))
        page.on("response", self._response)
        return self

    def _console(self, msg) -> None:
        if msg.type == "error":
            loc = msg.location or {}
            where = f" [{loc.get('url', '')}:{loc.get('lineNumber', '')}]" if loc else ""
            self.console_errors.append(msg.text + where)

    def _request(self, request) -> None:
        if not is_local(request.url):
            self.external.append(request.url)

    def _response(self, response) -> None:
        if response.status >= 400:
            self.failed.append(f"{response.url} (HTTP {response.status})")

    def mark(self) -> tuple[int, int, int, int]:
        """Where the record stands now (for :meth:`problems` of a stretch of time)."""
        return (len(self.console_errors), len(self.page_errors), len(self.external),
                len(self.failed))

    def problems(self, start: tuple | None = None, end: tuple | None = None) -> list[str]:
        """Everything recorded, or from mark ``start`` to mark ``end``."""
        start, end = start or (0, 0, 0, 0), end or (None,) * 4
        lists = (self.console_errors, self.page_errors, self.external, self.failed)
        kept = [items[a:b] for items, a, b in zip(lists, start, end)]
        out = [f"console error: {m}" for m in kept[0]]
        out += [f"page error: {m}" for m in kept[1]]
        out += [f"request outside localhost: {u}" for u in kept[2]]
        out += [f"failed request: {u}" for u in kept[3]]
        return out


@pytest.fixture
def new_page(browser):
    """``new_page() -> (page, probe)``: a fresh context and page with a :class:`PageProbe`."""
    contexts = []

    def _new(viewport=None):
        ctx = browser.new_context(viewport=viewport or {"width": 1280, "height": 900},
                                  service_workers="block")
        contexts.append(ctx)
        page = ctx.new_page()
        page.set_default_timeout(120_000)   # a hang bound: no verdict on speed
        return page, PageProbe().attach(page)

    yield _new
    for ctx in contexts:
        ctx.close()


#: The viewport height the shared pages of each width are loaded at: a laptop's 1280 x 900
#: px and a phone's 390 x 844 px (the checks of test_reading.py read the same loads).
SHARED_HEIGHTS = {1280: 900, 390: 844}


@dataclass
class SharedPage:
    """A book page loaded once at one viewport and left open for the checks that read it.

    ``sizes`` holds the bytes of each response until the network was first idle (the
    context is fresh, so they start from an empty cache: test_reading.py's page weight),
    ``requested`` every URL the page asked for since it was opened, ``probe`` everything
    it did since then that a test may object to, and ``results`` what a check computed on
    it once (an axe-core scan), by name."""

    page: object
    url: str
    probe: PageProbe = field(default_factory=PageProbe)
    sizes: dict[str, int] = field(default_factory=dict)
    requested: list[str] = field(default_factory=list)
    results: dict = field(default_factory=dict)


class SharedBookPages:
    """The book pages this worker holds open, by ``(page, width, height)``: the checks of
    several modules that only read a page share one load of it (each with a fresh context;
    the two most recent kept). The tests of one page run one after another on one worker
    (``XDIST_GROUP_PARAM``, tests/browser/conftest.py)."""

    KEEP = 2

    def __init__(self, browser, base_url: str):
        self.browser, self.base_url = browser, base_url
        self.open: dict[tuple, tuple[object, SharedPage]] = {}

    def get(self, page_name: str, width: int, height: int | None = None) -> SharedPage:
        """The page loaded at ``width`` x ``height`` (by default ``SHARED_HEIGHTS[width]``)
        until the network was idle (:func:`page_bytes`); loaded now if needed."""
        height = height or SHARED_HEIGHTS.get(width, 900)
        key = (page_name, width, height)
        if key not in self.open:
            while len(self.open) >= self.KEEP:
                ctx, _shared = self.open.pop(next(iter(self.open)))
                ctx.close()
            ctx = self.browser.new_context(viewport={"width": width, "height": height},
                                           service_workers="block")
            page = ctx.new_page()
            page.set_default_timeout(120_000)   # a hang bound: no verdict on speed
            shared = SharedPage(page, self.base_url + page_name)
            shared.probe.attach(page)
            page.on("request", lambda r, seen=shared.requested: seen.append(r.url))
            shared.sizes = page_bytes(page, shared.url)
            self.open[key] = (ctx, shared)
        self.open[key] = self.open.pop(key)   # the most recent last
        return self.open[key][1]

    def close(self) -> None:
        for ctx, _shared in self.open.values():
            ctx.close()
        self.open.clear()


@pytest.fixture(scope="session")
def shared_book_pages(browser, book_server) -> Iterator[SharedBookPages]:
    """This worker's :class:`SharedBookPages` of the built book."""
    pages = SharedBookPages(browser, book_server)
    yield pages
    pages.close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):  # noqa: A002 - signature of the base class
        pass

    def do_GET(self):  # noqa: N802 - name of the base class
        # The browser's own request for a site icon (not made by the page) would log a
        # 404 "console error" that has nothing to do with the book: answer it empty,
        # unless the book ships a favicon.ico at its root.
        if self.path.split("?")[0] == "/favicon.ico" and not Path(self.directory,
                                                                   "favicon.ico").exists():
            self.send_response(204)
            self.end_headers()
            return
        super().do_GET()


@contextmanager
def static_server(directory: Path) -> Iterator[str]:
    """Serve ``directory`` on 127.0.0.1 (free port); yields the base URL (with ``/``)."""
    handler = functools.partial(_QuietHandler, directory=str(directory))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_port}/"
    finally:
        server.shutdown()
        server.server_close()


def built_pages(html_dir: Path) -> list[str]:
    """Every HTML page of the last build of a book, relative to its root.

    The documents are read from the build's search index (files left over from earlier
    builds are not pages of this one), plus the index, search and general-index pages.
    """
    index = html_dir / "searchindex.js"
    if not (html_dir / "index.html").is_file() or not index.is_file():
        return []
    match = re.search(r'"docnames":\s*(\[[^\]]*\])', index.read_text())
    docs = json.loads(match.group(1)) if match else []
    pages = [f"{d}.html" for d in docs]
    pages += [p for p in ("index.html", "genindex.html", "search.html", "py-modindex.html")
              if (html_dir / p).is_file()]
    return sorted(set(pages))


@pytest.fixture(scope="session")
def book_server() -> Iterator[str]:
    """The built book (``_build/html``) served on 127.0.0.1."""
    require((BOOK_HTML / "index.html").is_file(),
            "the book is not built: run `make book` before the browser tests")
    with static_server(BOOK_HTML) as url:
        yield url


def _vendor_module():
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import vendor_assets
    finally:
        sys.path.pop(0)
    return vendor_assets


@pytest.fixture(scope="session")
def fixture_book(tmp_path_factory) -> Path:
    """A one-page book (tests/browser/fixtures/book_page.md) built with the book's _config.yml.

    It carries one of each thing the browser checks look for (equations, a figure, saved
    widget state, a jshtml animation), so those checks run even while the book's own pages
    have none of them.
    """
    vendor = _vendor_module()
    require(vendor.up_to_date(), "vendored JavaScript missing: run `make vendor` (or make book)")
    jb = Path(sys.executable).with_name("jupyter-book")
    require(jb.is_file(), "jupyter-book is not installed next to the test interpreter")
    src = tmp_path_factory.mktemp("fixture-book")
    # The book renders stored outputs (execute_notebooks: off); the fixture page is a text
    # notebook without outputs, so this build executes it.
    config = (ROOT / "_config.yml").read_text()
    config = re.sub(r"(?m)^(\s*execute_notebooks:).*$", r"\1 force", config)
    (src / "_config.yml").write_text(config)
    (src / "_toc.yml").write_text("format: jb-book\nroot: book/book_page\n")
    book = src / "book"
    book.mkdir()
    for name in ("_static", "_ext", "references.bib"):
        (book / name).symlink_to(ROOT / "book" / name)
    shutil.copy(FIXTURES / "book_page.md", book / "book_page.md")
    proc = subprocess.run([str(jb), "build", str(src), "-W", "-n", "--keep-going"],
                          capture_output=True, text=True, cwd=src)
    assert proc.returncode == 0, f"fixture book build failed:\n{proc.stdout[-4000:]}\n" \
                                 f"{proc.stderr[-4000:]}"
    return src / "_build" / "html"


# --------------------------------------------------------------------------- timeouts
#
# No verdict may depend on the machine's speed. A wait whose length is unbounded in
# principle (a kernel start, the first numba compile) waits for its event; every other
# wait is bounded by what it takes on the reference machine times the machine's measured
# slowness times a margin:
#
#     timeout = reference seconds x slowness x MARGIN,
#     slowness = max(1, warm 4.5.1 run now / REFERENCE_RUN_S).
#
# The calibration is measured once, at the start of the run, in the test process: one
# run of the 4.5.1 scenario to load (or compile) the cached kernel -- the compile is the
# unbounded event, waited for without a timeout, and it fills the numba cache that every
# Voilà kernel then loads -- and the median of five warm runs. A timeout's failure message
# says how it was derived.

#: A warm run of ``analysis-fixed`` (10 s at 1 ms, three followers) on the reference machine
#: of the project's benchmark notes (``benchmarks/bench_core.py``).
REFERENCE_RUN_S = 0.035
#: Safety factor on top of the measured slowness (load varies during a run).
MARGIN = 4.0


@dataclass(frozen=True)
class Calibration:
    """The machine's speed relative to the reference, measured at the start of the run."""

    warm_run_s: float
    first_run_s: float

    @property
    def slowness(self) -> float:
        return max(1.0, self.warm_run_s / REFERENCE_RUN_S)

    def timeout(self, reference_s: float, what: str) -> Timeout:
        """A bound for something that takes ``reference_s`` on the reference machine."""
        return Timeout(reference_s * self.slowness * MARGIN, reference_s, self, what)

    def describe(self) -> str:
        return (f"warm 4.5.1 run {1e3 * self.warm_run_s:.0f} ms (reference "
                f"{1e3 * REFERENCE_RUN_S:.0f} ms): slowness {self.slowness:.1f}, margin "
                f"{MARGIN:g}; first run (kernel load or compile) {self.first_run_s:.1f} s")


@dataclass(frozen=True)
class Timeout:
    """A calibrated bound: ``seconds`` = reference x slowness x margin."""

    seconds: float
    reference_s: float
    calibration: Calibration
    what: str

    @property
    def ms(self) -> float:
        return 1000.0 * self.seconds

    def message(self, waited: str = "") -> str:
        c = self.calibration
        return (f"{waited or self.what} did not happen within {self.seconds:.0f} s, a "
                f"calibrated bound: {self.reference_s:g} s on the reference machine x "
                f"slowness {c.slowness:.1f} x margin {MARGIN:g} ({c.describe()})")


def measure_calibration() -> Calibration:
    """Time a first and five warm runs of ``analysis-fixed`` in this process."""
    import statistics

    sys.path.insert(0, str(ROOT))
    try:
        import formation_lib as fl
    finally:
        sys.path.pop(0)
    sc = fl.load_scenario("analysis-fixed")
    t0 = time.perf_counter()
    fl.simulate(sc)
    first = time.perf_counter() - t0
    warm = []
    for _ in range(5):
        t0 = time.perf_counter()
        fl.simulate(sc)
        warm.append(time.perf_counter() - t0)
    return Calibration(statistics.median(warm), first)


@pytest.fixture(scope="session")
def calibration() -> Calibration:
    """The run's :class:`Calibration` (measured once per session)."""
    return measure_calibration()


# --------------------------------------------------------------------------- Voilà


#: Kernels the Voilà test server runs at a time (voila_kernels.BoundedKernelManager).
MAX_KERNELS = 2


def voila_command(root_dir: Path, port: int) -> list[str]:
    """Voilà on 127.0.0.1 serving ``root_dir`` with the offline template."""
    voila = Path(sys.executable).with_name("voila")
    return [str(voila), "--no-browser", f"--port={port}", "--Voila.ip=127.0.0.1",
            "--Voila.port_retries=0", "--template=offline", "--classic_tree=True",
            "--show_tracebacks=True",
            # the page comes at once and each cell's output as it is executed, so the first
            # control shows before the later cells have run (make app uses it too)
            "--VoilaConfiguration.progressive_rendering=True",
            "--VoilaConfiguration.multi_kernel_manager_class=voila_kernels.BoundedKernelManager",
            f"--BoundedKernelManager.max_kernels={MAX_KERNELS}",
            # Voilà's page shuts its kernel down on ``beforeunload`` with a beacon that
            # carries no XSRF token (Voilà 0.5.13 answers it 403, and the kernel lives on):
            # on this local test server the check is off, so closing a page ends its kernel.
            '--Voila.tornado_settings={"disable_check_xsrf": True}',
            f"--Voila.root_dir={root_dir}"]


def voila_env() -> dict[str, str]:
    """Environment for Voilà: the offline template folder on JUPYTER_PATH."""
    env = dict(os.environ)
    extra = str(ROOT / "tools" / "jupyter")
    env["JUPYTER_PATH"] = os.pathsep.join(p for p in (extra, env.get("JUPYTER_PATH")) if p)
    # voila_kernels.BoundedKernelManager lives next to this file
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(HERE), env.get("PYTHONPATH")) if p)
    return env


@pytest.fixture(scope="session")
def voila_server(tmp_path_factory) -> Iterator[str]:
    """A Voilà server on 127.0.0.1 (free port) serving the repository; yields its base URL."""
    voila = Path(sys.executable).with_name("voila")
    require(voila.is_file(), "voila is not installed (pip install -r requirements.txt)")
    port = free_port()
    log = tmp_path_factory.mktemp("voila") / "voila.log"
    with log.open("w") as out:
        proc = subprocess.Popen(voila_command(ROOT, port), cwd=ROOT, env=voila_env(),
                                stdout=out, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}/"
    try:
        import urllib.request

        # Starting the server is an event (imports, extensions): wait for it while the
        # process lives, with an ample bound in case it hangs.
        deadline = time.monotonic() + 600
        while True:
            if proc.poll() is not None:
                pytest.fail(f"Voilà exited with {proc.returncode}:\n{log.read_text()[-3000:]}")
            try:
                with urllib.request.urlopen(base, timeout=2) as resp:
                    if resp.status == 200:
                        break
            except OSError:
                pass
            if time.monotonic() > deadline:
                pytest.fail("Voilà did not answer within 600 s (an ample bound, not calibrated):\n"
                            f"{log.read_text()[-3000:]}")
            time.sleep(0.25)
        yield base
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


_ERROR = re.compile(rb'"msg_type":\s*"error"')
_ANSI = re.compile(r"\\u001b\[[0-9;]*m|\x1b\[[0-9;]*m")
_STDERR_TB = re.compile(rb'"name":\s*"stderr".{0,200}Traceback', re.DOTALL)

#: Counts the frames the page sends on its kernel websockets (installed before the page's
#: own scripts), so that :meth:`KernelMonitor.settle` knows when it has seen them all.
_COUNT_SENT_JS = """(() => {
  const send = WebSocket.prototype.send;
  window.__flKernelFramesSent = 0;
  WebSocket.prototype.send = function (data) {
    const counted = this.readyState === WebSocket.OPEN
      && String(this.url).includes('/api/kernels/');
    const out = send.call(this, data);
    if (counted) window.__flKernelFramesSent += 1;
    return out;
  };
})()"""

#: Resolves once the page has run its pending tasks and drawn a frame (the widget manager
#: applies a kernel message in promise chains and Lumino messages after the frame arrived),
#: with the number of kernel frames it has sent by then.
_FLUSH_JS = """() => new Promise(resolve => requestAnimationFrame(
  () => setTimeout(() => resolve(window.__flKernelFramesSent || 0), 0)))"""


def kernel_message(payload: str | bytes) -> tuple[str, dict, dict, bytes | None] | None:
    """``(channel, header, parent_header, content)`` of a kernel websocket frame.

    A frame is JSON text (Jupyter's legacy websocket protocol) or binary
    (``v1.kernel.websocket.jupyter.org``: the number of offsets and the offsets, 64-bit
    little-endian, then the channel and the header, parent header, metadata and content
    JSON parts). ``content`` is the raw JSON part (parsed only where needed); None when the
    frame is neither.
    """
    try:
        if isinstance(payload, str):
            msg = json.loads(payload)
            return (msg.get("channel", ""), msg.get("header") or {},
                    msg.get("parent_header") or {}, json.dumps(msg.get("content", {})).encode())
        data = bytes(payload)
        n = int.from_bytes(data[:8], "little")
        if not 6 <= n <= 4096 or len(data) < 8 * (n + 1):
            return None
        off = [int.from_bytes(data[8 * (i + 1):8 * (i + 2)], "little") for i in range(n)]
        part = [data[off[i]:off[i + 1]] for i in range(5)]
        return (part[0].decode(), json.loads(part[1] or b"{}"), json.loads(part[2] or b"{}"),
                part[4])
    except (ValueError, UnicodeDecodeError, AttributeError):
        return None


class KernelMonitor:
    """Watches the kernel websocket of a Voilà page: requests, busy and idle states, errors.

    An exception raised in a widget callback reaches the page only as an iopub ``error``
    message (Voilà shows nothing), so the tests read the messages themselves. Every request
    the page sends on the shell channel (a widget's change, a state request) is answered by
    the kernel with ``busy`` ... ``idle`` status messages naming it as their parent: the
    kernel has finished what the page asked once every such request has had its ``idle``.
    """

    def __init__(self, page):
        self.page = page
        self.idle: list[float] = []
        self.errors: list[str] = []
        self.last_frame = 0.0
        self.kernel_id: str | None = None
        #: shell requests sent and not yet answered by an ``idle`` (msg_id -> send time)
        self.pending: dict[str, float] = {}
        #: requests (by msg_id) the kernel reported ``busy`` for and not yet ``idle``
        self.busy: set[str] = set()
        self._answered: set[str] = set()
        self.frames_sent = 0
        self.closed_at: float | None = None
        #: the page's kernel websocket (the last one opened)
        self._ws = None
        page.add_init_script(_COUNT_SENT_JS)
        page.on("websocket", self._socket)

    def _socket(self, ws) -> None:
        if "/api/kernels/" in ws.url:
            found = re.search(r"/api/kernels/([0-9a-f-]+)", ws.url)
            self.kernel_id = found.group(1) if found else self.kernel_id
            self._ws = ws
            ws.on("framereceived", self._frame)
            ws.on("framesent", self._sent)

    def _sent(self, payload) -> None:
        self.frames_sent += 1
        msg = kernel_message(payload)
        if msg is None:
            return
        channel, header, _parent, _content = msg
        msg_id = header.get("msg_id")
        if channel == "shell" and msg_id and msg_id not in self._answered:
            self.pending[msg_id] = time.monotonic()

    def _frame(self, payload) -> None:
        data = payload if isinstance(payload, bytes) else str(payload).encode()
        now = time.monotonic()
        self.last_frame = now
        msg = kernel_message(payload)
        if msg is not None and msg[1].get("msg_type") == "status":
            parent = msg[2].get("msg_id")
            state = json.loads(msg[3] or b"{}").get("execution_state")
            if state == "busy" and parent:
                self.busy.add(parent)
            elif state == "idle":
                self.idle.append(now)
                if parent:
                    self.busy.discard(parent)
                    self.pending.pop(parent, None)
                    self._answered.add(parent)
        if _ERROR.search(data) or _STDERR_TB.search(data):
            text = data.decode("utf-8", "replace")
            found = re.search(r'"ename":\s*"([^"]*)",\s*"evalue":\s*"((?:[^"\\]|\\.)*)"', text)
            if found:
                self.errors.append(f"{found.group(1)}: {found.group(2)}")
            else:
                at = max(text.find('"text"'), 0)
                self.errors.append(_ANSI.sub("", text[at:at + 1500]))

    def _done(self, since: float) -> bool:
        return (bool(self.idle) and self.idle[-1] > since and not self.pending
                and not self.busy)

    def settle(self, since: float, timeout: Timeout | float = 90.0) -> None:
        """Wait until the kernel has answered everything the page asked of it.

        That is: an ``idle`` came after ``since``, every shell request the page sent has
        had its ``idle``, no request is still ``busy``, and the page, having run its
        pending tasks and drawn a frame (it applies the kernel's messages there), sent
        nothing new (a widget sends a change it held back while the kernel was busy once
        the ``idle`` comes). Event-driven: no fixed pause.

        ``timeout``: a calibrated :class:`Timeout`, or seconds (an ample bound).
        """
        seconds = timeout.seconds if isinstance(timeout, Timeout) else float(timeout)
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if self._done(since):
                sent_by_page = self.page.evaluate(_FLUSH_JS)
                # the page's count comes back before the websocket events of its last
                # frames may have: wait for those events too
                while self.frames_sent < sent_by_page and time.monotonic() < deadline:
                    self._next_frame("framesent", deadline)
                if self._done(since):
                    return
                continue
            self._next_frame("framereceived", deadline)
        if isinstance(timeout, Timeout):
            raise AssertionError(timeout.message("the kernel going idle") + self._state())
        raise AssertionError(f"the kernel did not go idle within {seconds:.0f} s (an ample "
                             f"bound, not calibrated){self._state()}")

    def _next_frame(self, event: str, deadline: float) -> None:
        """Wait for the kernel websocket's next ``event`` ("framereceived", "framesent"),
        at most until ``deadline`` and 0.1 s at a time.

        Only a frame changes what :meth:`_done` reads, so this waits for one rather than
        polling: a 10 ms poll was a Python-to-Playwright round trip every 10 ms while a
        kernel computed, CPU (the test, Playwright's driver) the kernel lacks on two cores.
        The 0.1 s cap bounds the delay should a frame be dispatched just before the
        listener is in place (its handler has then already updated the state).
        """
        from playwright.sync_api import Error as PlaywrightError

        left = min(0.1, deadline - time.monotonic())
        if left <= 0:
            return
        if self._ws is None or self._ws.is_closed():
            self.page.wait_for_timeout(10)
            return
        try:
            self._ws.wait_for_event(event, timeout=1000.0 * left)
        except PlaywrightError:     # no frame within ``left``, or the socket closed
            pass

    def _state(self) -> str:
        return (f" [{len(self.pending)} request(s) unanswered, {len(self.busy)} busy, "
                f"frames sent {self.frames_sent}]")

    def close(self) -> None:
        """Close the page as a reader does: Voilà's ``beforeunload`` handler asks the
        server to shut the kernel down (see :meth:`wait_gone`)."""
        self.closed_at = time.monotonic()
        self.page.close(run_before_unload=True)

    def wait_gone(self, base_url: str, timeout: float = 120.0) -> None:
        """Wait until the server no longer knows the kernel, up to ``timeout`` seconds
        after :meth:`close` (an ample bound: a process ending)."""
        import urllib.error
        import urllib.request

        if self.kernel_id is None:
            return
        deadline = (self.closed_at or time.monotonic()) + timeout
        while True:
            try:
                urllib.request.urlopen(f"{base_url}api/kernels/{self.kernel_id}", timeout=5)
            except urllib.error.HTTPError as exc:
                if exc.code == 404:
                    return
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise AssertionError(f"kernel {self.kernel_id} still runs {timeout:.0f} s after "
                                     "its page closed (an ample bound, not calibrated)")
            time.sleep(0.2)

    def shutdown(self, base_url: str, timeout: float = 120.0) -> None:
        """:meth:`close`, then :meth:`wait_gone`."""
        self.close()
        self.wait_gone(base_url, timeout)


#: Issue 27's bound on what a page downloads before the reader scrolls, in bytes.
PAGE_WEIGHT_LIMIT = 3_000_000


def page_bytes(page, url: str) -> dict[str, int]:
    """Bytes of each response ``url`` receives until the network is idle: ``{url: bytes}``."""
    sizes: dict[str, int] = {}

    def finished(request):
        try:
            sizes[request.url] = request.sizes()["responseBodySize"]
        except Exception:  # noqa: BLE001 - a request torn down with its page has no sizes
            pass

    page.on("requestfinished", finished)
    page.goto(url, wait_until="networkidle")
    page.wait_for_timeout(500)
    page.remove_listener("requestfinished", finished)
    return sizes
