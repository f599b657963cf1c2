"""Trace the client's shell socket while nbclient runs a notebook; print the trace of the first
cell whose execute_reply the client saw late (the stall of issue 14).

    python tools/nbclient_stall_trace.py NOTEBOOK.ipynb

Diagnostic only: it wraps pyzmq's asyncio socket handlers and ``zmq.Socket.send_multipart``
to log, per event, what the shell socket did. A stalled cell shows a ``comm_msg`` written raw
(jupyter_client's ``Session.send`` through a blocking shadow socket) right after the reply
arrived, then no ``handle_events`` until the poll times out (per-cell timeout 3 s here).
"""
import sys, time, collections
from datetime import datetime, timezone
import nbformat, zmq
from nbclient import NotebookClient
from zmq import _future as F
TAGGED = set()
LOG = collections.deque(maxlen=4000)
t0 = time.perf_counter()
def log(*a): LOG.append((round(time.perf_counter() - t0, 4),) + a)
orig_he, orig_sre, orig_ase = F._AsyncSocket._handle_events, F._AsyncSocket._schedule_remaining_events, F._AsyncSocket._add_send_event
def he(self, fd=0, events=0):
    if (id(self) in TAGGED): log("shell", "handle_events", self._shadow_sock.get(zmq.EVENTS), self._state, len(self._recv_futures))
    return orig_he(self, fd, events)
def sre(self, events=None):
    if (id(self) in TAGGED): log("shell", "sched_remaining", self._shadow_sock.get(zmq.EVENTS) if events is None else events, self._state, len(self._recv_futures))
    return orig_sre(self, events)
def ase(self, kind, msg=None, kwargs=None, future=None):
    if (id(self) in TAGGED): log("shell", "send", kind)
    r = orig_ase(self, kind, msg, kwargs, future)
    if (id(self) in TAGGED): log("shell", "sent", "EVENTS after", self._shadow_sock.get(zmq.EVENTS), self._state, len(self._recv_futures))
    return r
F._AsyncSocket._handle_events, F._AsyncSocket._schedule_remaining_events, F._AsyncSocket._add_send_event = he, sre, ase
UNDER = set()
orig_sm = zmq.Socket.send_multipart
def sm(self, msg_parts, *a, **k):
    if self.underlying in UNDER:
        import json
        kind = "?"
        try:
            kind = json.loads(bytes(msg_parts[[bytes(x) for x in msg_parts].index(b"<IDS|MSG>") + 2]))["msg_type"]
        except Exception: pass
        log("shell", "RAW SEND (Session.send via shadow)", kind)
    return orig_sm(self, msg_parts, *a, **k)
zmq.Socket.send_multipart = sm
nb = nbformat.read(sys.argv[1], 4)
c = NotebookClient(nb, timeout=3, kernel_name="python3", resources={"metadata": {"path": str(__import__("pathlib").Path(sys.argv[1]).resolve().parent)}})
found = []
def started(cell, cell_index):
    if c.kc is not None:
        TAGGED.add(id(c.kc.shell_channel.socket)); UNDER.add(c.kc.shell_channel.socket.underlying)
    log("shell", "CELL START", cell_index)
def done(cell, cell_index, execute_reply, **kw):
    sent = execute_reply["header"]["date"]
    if isinstance(sent, str): sent = datetime.fromisoformat(sent.replace("Z", "+00:00"))
    lag = (datetime.now(timezone.utc) - sent).total_seconds()
    log("shell", "CELL DONE", cell_index, "lag", round(lag, 2))
    if lag > 1 and not found:
        found.append(cell_index)
        idx = max(i for i, e in enumerate(LOG) if e[1:3] == ("shell", "CELL START") and e[3] == cell_index - 1)
        for e in list(LOG)[idx:]:
            print(e)
c.on_cell_start = started; c.on_cell_executed = done
c.execute()
print("late cells found:", found)
