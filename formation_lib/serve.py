"""Serve the built book on this machine: ``python -m formation_lib.serve [DIR] [--port N]``.

The book's live panels load their code as ES modules and Web Workers, which browsers allow
only over http(s), not from a page opened from disk (``file://``). This serves the built
book (``_build/html`` by default) on ``http://127.0.0.1:PORT/`` with the right content type
for ``.mjs`` modules, prints the address, and stops on Ctrl+C. Nothing leaves the machine:
the server listens on the loopback address only.

It is also a sub-command (:data:`COMMAND`, ``python -m formation_lib serve``) once
registered with :func:`formation_lib.cli.main`.
"""

from __future__ import annotations

import argparse
import http.server
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .cli import Command

__all__ = ["book_handler", "make_server", "COMMAND", "main"]

#: Content types the stock handler may not know or gets wrong for the book's files.
CONTENT_TYPES = {".mjs": "text/javascript", ".js": "text/javascript", ".wasm": "application/wasm",
                 ".json": "application/json", ".svg": "image/svg+xml"}
DEFAULT_DIR = Path("_build") / "html"


def book_handler(directory: str | Path) -> type[http.server.SimpleHTTPRequestHandler]:
    """A request handler class serving ``directory`` with the book's content types."""
    root = str(Path(directory).resolve())

    class BookHandler(http.server.SimpleHTTPRequestHandler):
        extensions_map = {**http.server.SimpleHTTPRequestHandler.extensions_map,
                          **CONTENT_TYPES}

        def __init__(self, *args, **kwargs):
            super().__init__(*args, directory=root, **kwargs)

        def log_message(self, format, *args):  # noqa: A002 - the base class's signature
            pass

    return BookHandler


def make_server(directory: str | Path = DEFAULT_DIR, port: int = 8000,
                host: str = "127.0.0.1") -> http.server.ThreadingHTTPServer:
    """A server for the built book in ``directory`` on ``host:port`` (not yet started).

    Parameters
    ----------
    directory : path
        The built book: a folder holding ``index.html`` (``make book`` writes
        ``_build/html``).
    port : int
        TCP port, 0 to 65535; 0 picks a free one.
    host : str
        Address to listen on; the loopback address by default, so that only this machine
        can connect.

    Raises
    ------
    ValueError
        ``port`` is no integer from 0 to 65535 (``True`` is no port), ``directory`` is
        no folder path or holds no built book, or ``host`` is no string.
    """
    if isinstance(port, bool) or not isinstance(port, (int, np.integer)) \
            or not 0 <= port <= 65535:
        raise ValueError(f"port must be an integer from 0 to 65535, got {port!r}")
    if not isinstance(host, str) or not host:
        raise ValueError(f"host must be an address or host name (a string), got {host!r}")
    if not isinstance(directory, (str, os.PathLike)):
        raise ValueError(f"directory must be a folder path, got {type(directory).__name__}")
    if not os.fspath(directory):
        raise ValueError("directory must be a folder path, got '' (an empty path would serve "
                         "the current folder)")
    folder = Path(directory)
    if not (folder / "index.html").is_file():
        raise ValueError(f"directory {str(folder)!r} holds no built book (no index.html): "
                         "run `make book` first, or name the folder of a build")
    return http.server.ThreadingHTTPServer((host, int(port)), book_handler(folder))


def _add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("directory", nargs="?", default=str(DEFAULT_DIR),
                   help="the built book (default: _build/html)")
    p.add_argument("--port", type=int, default=8000, help="TCP port (default 8000; 0: any)")


def _run(args: argparse.Namespace) -> int:
    server = make_server(args.directory, args.port)
    url = f"http://127.0.0.1:{server.server_port}/"
    print(f"Serving {args.directory} at {url} (Ctrl+C stops)", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0


#: ``python -m formation_lib serve [DIR] [--port N]`` (register with ``cli.main(commands=...)``).
COMMAND = Command("serve", "serve the built book on 127.0.0.1 (the live panels need http)",
                  _add_arguments, _run)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m formation_lib.serve``: returns the exit status (2 for bad input)."""
    p = argparse.ArgumentParser(prog="python -m formation_lib.serve",
                                description=__doc__.split("\n\n")[0])
    _add_arguments(p)
    try:
        args = p.parse_args(argv)
    except SystemExit as exc:  # argparse printed its usage error (or the --help)
        return int(exc.code or 0)
    try:
        return _run(args)
    except (ValueError, OSError) as exc:
        print(f"error: {' '.join(str(exc).split()) or type(exc).__name__}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
