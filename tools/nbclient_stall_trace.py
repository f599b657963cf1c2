"""Trace the client's shell socket while nbclient runs a notebook (the stall of issue 14).

    python tools/nbclient_stall_trace.py NOTEBOOK.ipynb [--timeout 3]

Diagnostic only. It wraps pyzmq's asyncio socket handlers and ``zmq.Socket.send_multipart``
to log what the client's shell socket does, and prints the log from the cell before the
first cell whose ``execute_reply`` the client received more than 1 s after the kernel sent
it. A stalled cell shows a ``comm_msg`` written raw (jupyter_client's ``Session.send``, through
a blocking shadow of the asyncio socket) just after the reply arrived, then no
``handle_events`` until the poll times out ``--timeout`` seconds later. Run it on the
``interact`` notebook that ``tools/nbclient_stall_repro.py`` builds, or on any notebook.
"""
from __future__ import annotations

import argparse
import collections
import json
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import nbformat
import zmq
from nbclient import NotebookClient
from zmq import _future

LOG: collections.deque = collections.deque(maxlen=4000)
START = time.perf_counter()
TRACED: set[int] = set()        # id() of the traced asyncio socket
UNDERLYING: set[int] = set()    # its libzmq address, shared by every shadow of it


def log(*entry) -> None:
    LOG.append((round(time.perf_counter() - START, 4),) + entry)


def install() -> None:
    """Wrap the socket methods that see the shell socket's events."""
    cls = _future._AsyncSocket
    handle, remaining = cls._handle_events, cls._schedule_remaining_events
    raw_send = zmq.Socket.send_multipart

    def handle_events(self, fd=0, events=0):
        if id(self) in TRACED:
            log("handle_events", int(self._shadow_sock.get(zmq.EVENTS)))
        return handle(self, fd, events)

    def schedule_remaining(self, events=None):
        if id(self) in TRACED:
            log("check EVENTS", int(self._shadow_sock.get(zmq.EVENTS)))
        return remaining(self, events)

    def send_multipart(self, parts, *args, **kwargs):
        if self.underlying in UNDERLYING:
            frames = [bytes(p) for p in parts]
            kind = "?"
            if b"<IDS|MSG>" in frames:
                kind = json.loads(frames[frames.index(b"<IDS|MSG>") + 2])["msg_type"]
            log("raw send", kind)
        return raw_send(self, parts, *args, **kwargs)

    cls._handle_events, cls._schedule_remaining_events = handle_events, schedule_remaining
    zmq.Socket.send_multipart = send_multipart


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebook", type=Path)
    parser.add_argument("--timeout", type=int, default=3, help="per-cell timeout (s)")
    args = parser.parse_args(argv)
    install()
    nb = nbformat.read(args.notebook, as_version=4)
    client = NotebookClient(nb, timeout=args.timeout, kernel_name="python3", resources={
        "metadata": {"path": str(args.notebook.resolve().parent)}})
    found: list[int] = []

    def started(cell, cell_index):
        if client.kc is not None and not TRACED:
            TRACED.add(id(client.kc.shell_channel.socket))
            UNDERLYING.add(client.kc.shell_channel.socket.underlying)
        log("CELL START", cell_index)

    def done(cell, cell_index, execute_reply, **_):
        sent = execute_reply["header"]["date"]
        if isinstance(sent, str):
            sent = datetime.fromisoformat(sent.replace("Z", "+00:00"))
        lag = (datetime.now(UTC) - sent).total_seconds()
        log("CELL DONE", cell_index, "reply seen after", round(lag, 2), "s")
        if lag > 1.0 and not found:
            found.append(cell_index)
            first = max(i for i, e in enumerate(LOG)
                        if e[1] == "CELL START" and e[2] in (cell_index - 1, cell_index))
            for entry in list(LOG)[first:]:
                print(*entry)

    client.on_cell_start, client.on_cell_executed = started, done
    client.execute()
    print("first late cell:", found or "none")
    return 0


if __name__ == "__main__":
    sys.exit(main())
