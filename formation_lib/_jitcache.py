"""Where numba caches the compiled kernel, and when that cache is stale.

numba keys a cached function on its own source file, so a kernel compiled
against an older ``_laws.py`` would be reused after ``_laws.py`` changed. The
guard below stamps every cache folder numba may use for ``_kernel.py`` with a
digest of both sources and empties the folders whose stamp differs.

numba looks for a writable folder in this order: ``NUMBA_CACHE_DIR``, the
package's ``__pycache__``, the user cache (``~/.cache/numba``). When none is
writable (a read-only install on a locked-down machine) ``cache=True`` would
fail at import; the guard then points numba at a fresh temporary folder, so the
kernel compiles once per process and nothing is written elsewhere.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

__all__ = ["cache_dirs", "prepare_cache", "sources_digest"]

#: Name of the stamp file written next to the cached kernel.
STAMP_SUFFIX = ".laws-digest"


def sources_digest(*files: Path) -> str:
    """SHA-256 of the concatenated bytes of ``files``."""
    h = hashlib.sha256()
    for f in files:
        h.update(Path(f).read_bytes())
    return h.hexdigest()


def cache_dirs(py_file: Path) -> list[Path]:
    """Every folder numba may cache the functions of ``py_file`` in, in numba's order."""
    from numba.core import config
    from numba.core.caching import _CacheLocator
    from numba.misc.appdirs import AppDirs

    sub = _CacheLocator.get_suitable_cache_subpath(str(py_file))
    out = []
    if config.CACHE_DIR:
        out.append(Path(config.CACHE_DIR) / sub)
    out.append(Path(py_file).parent / "__pycache__")
    out.append(Path(AppDirs(appname="numba", appauthor=False).user_cache_dir) / sub)
    return out


def _writable(folder: Path) -> bool:
    """numba's own test: the folder can be created and a file written in it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def _drop_if_stale(folder: Path, stem: str, digest: str) -> None:
    stamp = folder / f"{stem}{STAMP_SUFFIX}"
    try:
        if stamp.is_file() and stamp.read_text() == digest:
            return
        for old in folder.glob(f"{stem}.*.nb[ic]"):
            old.unlink(missing_ok=True)
        stamp.write_text(digest)
    except OSError:  # a folder we cannot clean is one numba cannot write to either
        pass


def prepare_cache(py_file: Path, *dependencies: Path) -> Path | None:
    """Drop stale caches of ``py_file`` everywhere; make sure numba has a usable folder.

    Parameters
    ----------
    py_file : Path
        The module whose functions are compiled with ``cache=True``.
    *dependencies : Path
        Sources those functions call into (their changes must invalidate the cache).

    Returns
    -------
    Path or None
        The temporary cache folder set up when no standard folder is writable,
        else ``None``.
    """
    py_file = Path(os.path.abspath(py_file))  # as numba names it (links not resolved)
    try:
        digest = sources_digest(py_file, *dependencies)
    except OSError:
        return None
    stem = py_file.stem
    usable = False
    for folder in cache_dirs(py_file):
        if folder.is_dir():
            _drop_if_stale(folder, stem, digest)
        if not usable and _writable(folder):
            usable = True
            _drop_if_stale(folder, stem, digest)
    if usable:
        return None
    from numba.core import config

    try:
        temporary = Path(tempfile.mkdtemp(prefix="formation_lib-numba-"))
    except OSError:
        return None
    config.CACHE_DIR = str(temporary)
    return temporary
