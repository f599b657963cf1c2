"""``ipywidgets.interact`` without the client round trip that can stall a notebook run.

Use :func:`panel` wherever a notebook would call ``interact``.

Why this module exists (issue 14):
``ipywidgets.interact`` shows the function's figure and text inside an ``Output`` widget
by *routing*: the kernel tags the outputs with the running cell's message id, and the
client (JupyterLab, Voilà, nbclient) moves them into the widget. nbclient, which
nbconvert, myst-nb and Voilà execute notebooks with, then sends the widget's new
``outputs`` back to the kernel: one ``comm_msg`` on the *shell* socket per output, from
its IOPub handler, while it awaits the cell's ``execute_reply`` on that same socket.
jupyter_client writes that message through a blocking shadow of the asyncio socket
(``Session.send``), so libzmq processes the socket's pending commands without pyzmq's
asyncio wrapper re-checking ``zmq.EVENTS``: when the reply has just arrived, its
wake-up of the edge-triggered ``zmq.FD`` is consumed and the client does not see the
reply until its poll times out. The panel's last output (the line it prints) is
flushed just before the kernel replies, so the two often meet: in 19 of 120 such cells
under load, 0 of 120 with :func:`panel` (``tools/nbclient_stall_repro.py``). With no
cell timeout (nbconvert's default) the run hangs for good: the kernel idle in
``epoll_wait``, the client waiting.

:func:`panel` builds the same controls with ``ipywidgets.interactive`` but calls the
function with its output *captured in the kernel* and assigns the result to the
``Output`` widget's synced ``outputs`` trait: the outputs reach every client as widget
state (and nbclient saves them into the notebook's widget state as before), and the
client never has to send anything back during a cell.
"""

from __future__ import annotations

import base64
import sys
import traceback
from collections.abc import Callable
from typing import Any

__all__ = ["capture_outputs", "panel"]


class _Stream:
    """A text stream that appends to an output list, merging consecutive writes."""

    def __init__(self, outputs: list[dict], name: str) -> None:
        self.outputs, self.name = outputs, name

    def write(self, text: str) -> int:
        if not text:
            return 0
        last = self.outputs[-1] if self.outputs else None
        if last and last["output_type"] == "stream" and last["name"] == self.name:
            last["text"] += text
        else:
            self.outputs.append({"output_type": "stream", "name": self.name, "text": text})
        return len(text)

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False


def _jsonable(data: dict) -> dict:
    """Display data with bytes (a PNG from an older formatter) as base64 text."""
    return {k: base64.b64encode(v).decode("ascii") if isinstance(v, bytes) else v
            for k, v in data.items()}


def capture_outputs(func: Callable[..., Any], **kwargs: Any) -> list[dict]:
    """Call ``func(**kwargs)``; return what it showed as nbformat output dicts, in order.

    Captures ``print`` (``stdout``/``stderr`` streams), ``display`` and matplotlib
    figures shown with ``plt.show()`` (or left open: they are shown and closed at the
    end, as the inline backend does). A raised exception becomes a ``stderr`` stream
    holding its traceback, as ``interact`` would show it. A non-None return value is
    displayed, as ``interact`` does.

    Parameters
    ----------
    func : callable
        The panel function.
    **kwargs
        Its arguments (the controls' values).

    Returns
    -------
    list of dict
        ``{"output_type": "stream", "name", "text"}`` and
        ``{"output_type": "display_data", "data", "metadata"}`` entries.
    """
    from IPython.core.displaypub import DisplayPublisher
    from IPython.core.getipython import get_ipython
    from IPython.display import display

    outputs: list[dict] = []

    class _Publisher(DisplayPublisher):
        def publish(self, data, metadata=None, source=None, *, transient=None, update=False,
                    **kw):
            outputs.append({"output_type": "display_data", "data": _jsonable(dict(data)),
                            "metadata": dict(metadata or {})})

        def clear_output(self, wait=False):
            outputs.clear()

    shell = get_ipython()
    before = _open_figures()
    saved = sys.stdout, sys.stderr, getattr(shell, "display_pub", None)
    sys.stdout, sys.stderr = _Stream(outputs, "stdout"), _Stream(outputs, "stderr")
    if shell is not None:
        shell.display_pub = _Publisher(shell=shell, parent=shell)
    try:
        try:
            result = func(**kwargs)
            _show_new_figures(before)
            if result is not None:
                display(result)
        except Exception:
            _show_new_figures(before)
            sys.stderr.write(traceback.format_exc())
    finally:
        sys.stdout, sys.stderr = saved[0], saved[1]
        if shell is not None:
            shell.display_pub = saved[2]
    return outputs


def _open_figures() -> set[int]:
    """The numbers of the open pyplot figures (none when pyplot was never imported)."""
    if "matplotlib.pyplot" not in sys.modules:
        return set()
    return set(sys.modules["matplotlib.pyplot"].get_fignums())


def _show_new_figures(before: set[int]) -> None:
    """Show and close the figures the function opened and left open (the inline backend's
    end-of-cell step); figures that were open before the call are not the panel's."""
    new = sorted(_open_figures() - before)
    if not new:
        return
    import matplotlib.pyplot as plt
    from IPython.display import display

    for num in new:
        fig = plt.figure(num)
        display(fig)
        plt.close(fig)


def panel(func: Callable[..., Any], /, **controls: Any):
    """Display ``func``'s controls and output, as ``ipywidgets.interact(func, **controls)``.

    The controls are built exactly as ``interact`` builds them (a list gives a dropdown,
    a widget is used as given, ...). Every call's output is captured in the kernel
    (:func:`capture_outputs`) and set as the ``Output`` widget's ``outputs``, so no client
    message is needed to show it (see the module notes for the stall this avoids).

    Parameters
    ----------
    func : callable
        Called with the controls' values, once now and after every change.
    **controls
        ``interact`` abbreviations or widgets, one per argument of ``func``.

    Returns
    -------
    ipywidgets.interactive
        The displayed panel (its ``out`` is the Output widget, ``kwargs`` the last values).
    """
    import ipywidgets as W
    from IPython.display import display

    class Panel(W.interactive):
        """``ipywidgets.interactive`` whose output is captured in the kernel."""

        def update(self, *args):  # noqa: D401 (a traitlets callback)
            self.kwargs = {w._kwarg: w.get_interact_value() for w in self.kwargs_widgets}
            self.out.outputs = tuple(capture_outputs(self.f, **self.kwargs))

    Panel.__name__ = Panel.__qualname__ = "interactive"  # its repr, as interact's
    widget = Panel(func, **controls)
    display(widget)
    return widget
