"""Output files: atomic for regular files, written into for streams and devices.

Every output of the package (CSV, JSON, the ``reproduce`` set) goes through
:func:`atomic_writer`. The rules:

* a regular file, or a path that does not exist yet, is written to a temporary
  file in the destination's folder and moved over the destination with
  :func:`os.replace` only once it is complete: a full disk, a file-size limit,
  Ctrl-C or a termination signal leave the old file (or no file) and no
  temporary behind;
* a stream is written into, never renamed over: ``/dev/stdout``,
  ``/dev/stderr`` and ``/dev/fd/N`` write into the process's own descriptor (so
  ``>> log`` keeps the log's earlier content); a character device such as
  ``/dev/null``, a FIFO or a Unix socket is opened (connected) and written;
* a folder or a block device is refused, with the path named.

The temporary file's name is short (``.NAME-PREFIX.XXXXXXXX.tmp``, at most 46
bytes) whatever the destination's length, so every name the file system
accepts (up to 255 bytes) can be written. :func:`check_output_path` checks,
before a long run starts, what can be checked: the folder exists and is
writable, the name is free of a folder and not too long.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import socket
import stat
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from .errors import ParameterError

__all__ = ["atomic_write", "atomic_writer", "same_file", "check_output_path", "stream_fd"]

#: Bytes of the destination's name kept in the temporary file's name.
_TMP_NAME_BYTES = 32
_FD_PATH = re.compile(r"^/(?:dev|proc/self)/fd/(\d+)$")
_PID_FD_PATH = re.compile(r"^/proc/(\d+)/fd/(\d+)$")


def _named_fd(text: str) -> int | None:
    named = {"/dev/stdin": 0, "/dev/stdout": 1, "/dev/stderr": 2}
    if text in named:
        return named[text]
    match = _FD_PATH.match(text)
    if match:
        return int(match.group(1))
    match = _PID_FD_PATH.match(text)
    if match and int(match.group(1)) == os.getpid():
        return int(match.group(2))
    return None


def stream_fd(path: str | os.PathLike) -> int | None:
    """The descriptor ``path`` names (``/dev/stdout`` 1, ``/dev/fd/5`` 5), else ``None``.

    Also through links to one (``out -> /dev/stdout``): resolving such a link fully
    would give the file the descriptor is open on, and replacing that file would
    lose what it held.
    """
    text = os.fspath(path)
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    for _ in range(40):  # the kernel's own limit of links followed
        fd = _named_fd(text)
        if fd is not None or not os.path.islink(text):
            return fd
        try:
            text = os.path.join(os.path.dirname(text), os.readlink(text))
        except OSError:
            return None
    return None


def _name_max(folder: Path) -> int:
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return 255


def _tmp_prefix(name: str) -> str:
    """``.NAME.`` with NAME cut to :data:`_TMP_NAME_BYTES` bytes (on a character boundary)."""
    raw = os.fsencode(name)[:_TMP_NAME_BYTES]
    return "." + raw.decode("utf-8", errors="ignore").replace(os.sep, "_") + "."


def _path_text(path: str | os.PathLike, option: str) -> str:
    """``path`` as text; a value that is no path (``None``, a number) or a NUL byte named."""
    try:
        text = os.fsdecode(os.fspath(path))
    except TypeError:
        raise ParameterError(f"{option} must be a file path (str or os.PathLike), got "
                             f"{type(path).__name__}") from None
    if "\0" in text:
        raise ParameterError(f"{option} {text!r}: a file name cannot hold a NUL byte")
    return text


def check_output_path(path: str | os.PathLike, option: str = "output") -> None:
    """Refuse, before any work, an output path that cannot be written.

    Parameters
    ----------
    path : str or PathLike
        The output file.
    option : str
        How the user gave it (``"--csv"``), for the message.

    Raises
    ------
    ValueError
        The path is empty or a folder, its folder is missing or not writable,
        its name is longer than the file system allows, or it is a block device;
        :class:`~formation_lib.errors.ParameterError` (a ``ValueError``) when it is
        no path at all (``None``, a number) or holds a NUL byte.
    """
    text = _path_text(path, option)
    if not text:
        raise ValueError(f"{option} needs a file name (or - for standard output)")
    fd = stream_fd(text)
    if fd is not None:
        try:
            os.fstat(fd)
        except OSError:
            raise ValueError(f"{option} {text}: descriptor {fd} is not open") from None
        return
    dest = Path(os.path.realpath(text))
    try:
        st = os.stat(dest)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        if exc.errno not in (errno.ENAMETOOLONG, errno.ENOTDIR):  # reported below, better
            raise ValueError(f"{option} {text}: cannot use it ({exc.strerror})") from None
        st = None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise ValueError(f"{option} {text} is a folder; give a file name inside it")
        if stat.S_ISBLK(st.st_mode):
            raise ValueError(f"{option} {text} is a block device; give a regular file")
        if not stat.S_ISREG(st.st_mode):  # a device, FIFO or socket: written into
            if not os.access(dest, os.W_OK):
                raise ValueError(f"{option} {text}: permission denied")
            return
    folder = dest.parent
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise ValueError(f"{option} {text}: the folder {str(folder)!r} {what}")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {text}: cannot write into the folder {str(folder)!r} "
                         f"(permission denied)")
    length = len(os.fsencode(dest.name))
    limit = _name_max(folder)
    if length > limit:
        raise ValueError(f"{option} {text}: the file name is {length} bytes, longer than the "
                         f"file system's limit of {limit} bytes")


@contextlib.contextmanager
def _into_stream(fd: int, mode: str, **open_kwargs: Any) -> Iterator[IO]:
    """Write into an already open descriptor (a copy of it: the caller's stays open)."""
    with os.fdopen(os.dup(fd), mode, **open_kwargs) as fh:
        yield fh
        fh.flush()


@contextlib.contextmanager
def _into_socket(path: Path, mode: str, **open_kwargs: Any) -> Iterator[IO]:
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
        sock.connect(os.fspath(path))
        with sock.makefile(mode, **open_kwargs) as fh:
            yield fh
            fh.flush()


@contextlib.contextmanager
def atomic_writer(path: str | os.PathLike, mode: str = "w", **open_kwargs: Any
                  ) -> Iterator[IO]:
    """Open ``path`` for writing by the rules of this module (see above).

    Parameters
    ----------
    path : str or PathLike
        Destination. Its folder must exist.
    mode : {"w", "wb"}
        Text or binary.
    **open_kwargs
        Passed to :func:`open` (``encoding``, ``newline``).

    For a regular file, on any exception (including ``KeyboardInterrupt``) the
    temporary file is removed and ``path`` is left as it was. A stream or device
    cannot be rolled back: what was written stays written.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    path = _path_text(path, "path")
    fd = stream_fd(path)
    if fd is not None:
        with _into_stream(fd, mode, **open_kwargs) as fh:
            yield fh
        return
    dest = Path(os.path.realpath(path))  # through a link: replace its target, keep the link
    try:
        st = os.stat(dest)
    except FileNotFoundError:
        st = None
    if st is not None and not stat.S_ISREG(st.st_mode):
        if stat.S_ISDIR(st.st_mode) or stat.S_ISBLK(st.st_mode):
            check_output_path(path)  # raises, naming the path
        if stat.S_ISSOCK(st.st_mode):
            with _into_socket(dest, mode, **open_kwargs) as fh:
                yield fh
            return
        with open(dest, mode, **open_kwargs) as fh:  # a character device or a FIFO
            yield fh
        return
    fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(dest.name), suffix=".tmp", dir=dest.parent)
    try:
        with os.fdopen(fd, mode, **open_kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        if st is not None:
            with contextlib.suppress(OSError):
                os.chmod(tmp, st.st_mode & 0o7777)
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
    """Call ``write(fh)`` on the file :func:`atomic_writer` opens for ``path``.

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
