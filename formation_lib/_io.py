"""Atomic file writes: a file is either its old self or complete, never truncated.

Every output of the package (CSV, JSON, the ``reproduce`` set) is written to a
temporary file in the destination's folder and moved over the destination with
:func:`os.replace` only once it is complete. A full disk, a file-size limit or
Ctrl-C then leave the old file (or no file) and no temporary behind.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_write", "atomic_writer", "same_file"]


@contextlib.contextmanager
def atomic_writer(path: str | os.PathLike, mode: str = "w", **open_kwargs: Any
                  ) -> Iterator[IO]:
    """Open a temporary file next to ``path``; on success it replaces ``path``.

    Parameters
    ----------
    path : str or PathLike
        Destination. Its folder must exist.
    mode : {"w", "wb"}
        Text or binary.
    **open_kwargs
        Passed to :func:`open` (``encoding``, ``newline``).

    On any exception (including ``KeyboardInterrupt``) the temporary file is
    removed and ``path`` is left as it was.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    dest = Path(os.path.realpath(path))  # through a link: replace its target, keep the link
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    try:
        with os.fdopen(fd, mode, **open_kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        if dest.exists():
            with contextlib.suppress(OSError):
                os.chmod(tmp, dest.stat().st_mode & 0o7777)
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write(path: str | os.PathLike, write: Callable[[IO], Any], binary: bool = False,
                 ) -> None:
    """Call ``write(fh)`` on a temporary file, then move it over ``path``.

    Text files are UTF-8 with ``\\n`` line ends.
    """
    if binary:
        with atomic_writer(path, "wb") as fh:
            write(fh)
    else:
        with atomic_writer(path, "w", encoding="utf-8", newline="") as fh:
            write(fh)


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether ``a`` and ``b`` name the same existing file (after resolving links)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False
