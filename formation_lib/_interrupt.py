"""Compiled kernels that a signal can interrupt: run in a worker thread, in member slices.

A compiled kernel does not return to the interpreter until it is done, and the
interpreter runs a signal's handler only between bytecodes: Ctrl-C or SIGTERM
would wait for the whole run. The kernels' entry points release the GIL
(``nogil=True``), so :func:`run_sliced` runs them in a worker thread while the
main thread waits, where the handler runs within 0.05 s and raises. A batch is
stepped in slices of members, and a cancelled worker stops at the end of its
slice. A single run is one slice: cancelled, it runs on in the background until
it ends (its results are discarded); stopping it mid-run would need a resumable
kernel.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numba

from ._batch_kernel import CHUNK

__all__ = ["run_sliced", "member_slices", "SLICE_MEMBERS"]

#: Fewest members per kernel call of a batch (default: one lockstep chunk per thread);
#: rounded up to a multiple of the lockstep chunk, so that a member is stepped in the same
#: lane as in one call (the same numbers, bit for bit).
SLICE_MEMBERS: int | None = None
#: numba's ``workqueue`` threading layer aborts on two parallel kernels at once: one
#: cancelled in the background and the next one started.
_PARALLEL_LOCK = threading.Lock()


def member_slices(n_members: int) -> list[tuple[int, int]]:
    """``[(b0, b1), ...]``: at most 16 slices of at least :data:`SLICE_MEMBERS` members.

    A cancelled batch stops at the end of a slice: the slices bound the work done in
    the background after an interrupt.
    """
    fewest = SLICE_MEMBERS if SLICE_MEMBERS is not None else CHUNK * numba.get_num_threads()
    size = max(fewest, -(-n_members // 16))
    size = -(-size // CHUNK) * CHUNK
    return [(b, min(n_members, b + size)) for b in range(0, n_members, size)]


def run_sliced(run: Callable[[int, int], None], n_members: int, parallel: bool) -> None:
    """Call ``run(b0, b1)`` over the batch's member slices, interruptibly.

    A compiled kernel does not return to the interpreter until it is done, so a
    signal (Ctrl-C, SIGTERM) would wait for the whole run. The kernels release the
    GIL (``nogil=True``): they run in a worker thread while the main thread waits,
    where the signal's handler runs at once (within 0.05 s) and raises. The worker,
    told to stop, ends after its current slice; its results are discarded. Outside
    the main thread (where no signal is delivered) the slices run in the caller.
    """
    slices = member_slices(n_members)
    lock = _PARALLEL_LOCK if parallel else None

    def steps(cancel: threading.Event | None = None) -> None:
        for b0, b1 in slices:
            if cancel is not None and cancel.is_set():
                return
            if lock is None:
                run(b0, b1)
            else:
                with lock:
                    run(b0, b1)

    if threading.current_thread() is not threading.main_thread():
        steps()
        return
    cancel, done, failure = threading.Event(), threading.Event(), []

    def work() -> None:
        try:
            steps(cancel)
        except BaseException as exc:  # re-raised in the caller's thread
            failure.append(exc)
        finally:
            done.set()

    threading.Thread(target=work, name="formation_lib kernel", daemon=True).start()
    try:
        while not done.wait(0.05):
            pass
    except BaseException:
        cancel.set()
        raise
    if failure:
        raise failure[0]
