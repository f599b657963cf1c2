"""The compiled kernel's cache: stale everywhere numba looks, and no cache folder at all."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from formation_lib import _jitcache as J


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A fake package (kernel and laws sources) and all three folders numba may use."""
    from numba.core import config

    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "_kernel.py").write_text("# kernel\n")
    (pkg / "_laws.py").write_text("A = 1\n")
    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "numba-cache-dir"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "user-cache"))
    return pkg


def _fake_cache(folders):
    for d in folders:
        d.mkdir(parents=True, exist_ok=True)
        (d / "_kernel.run_serial-431.py311.nbi").write_bytes(b"old index")
        (d / "_kernel.run_serial-431.py311.1.nbc").write_bytes(b"old code")
        (d / "_laws.wrap-30.py311.nbi").write_bytes(b"laws' own cache, keyed on _laws.py")


def _kernel_files(d):
    return sorted(p.name for p in d.glob("_kernel.*.nb[ic]"))


def test_every_folder_numba_may_use_is_listed(package, tmp_path):
    dirs = J.cache_dirs(package / "_kernel.py")
    assert dirs[0].parent == tmp_path / "numba-cache-dir"  # NUMBA_CACHE_DIR first
    assert dirs[1] == package / "__pycache__"
    assert str(dirs[2]).startswith(str(tmp_path / "user-cache" / "numba"))


def test_a_change_to_laws_drops_the_kernel_cache_in_every_folder(package):
    kernel, laws = package / "_kernel.py", package / "_laws.py"
    dirs = J.cache_dirs(kernel)
    _fake_cache(dirs)
    J.prepare_cache(kernel, laws)  # no stamp yet: the caches may be stale, dropped
    assert all(_kernel_files(d) == [] for d in dirs)
    assert all((d / "_laws.wrap-30.py311.nbi").exists() for d in dirs)
    _fake_cache(dirs)
    J.prepare_cache(kernel, laws)  # same sources: kept
    assert all(len(_kernel_files(d)) == 2 for d in dirs)
    laws.write_text("A = 2\n")
    J.prepare_cache(kernel, laws)  # _laws.py changed: dropped everywhere, also ~/.cache
    assert all(_kernel_files(d) == [] for d in dirs)


_NO_WRITABLE_FOLDER = """
import tempfile
real = tempfile.TemporaryFile
allowed = tempfile.gettempdir() + "/formation_lib-numba-"

def read_only(*args, dir=None, **kwargs):  # numba's and the guard's writability test
    if dir is not None and not str(dir).startswith(allowed):
        raise PermissionError(30, "Read-only file system", str(dir))
    return real(*args, dir=dir, **kwargs)

tempfile.TemporaryFile = read_only
import formation_lib
from numba.core import config
from formation_lib import _laws
assert _laws.wrap(7.0) == 7.0 - 2 * 3.141592653589793
print(config.CACHE_DIR)
"""


def test_import_works_without_any_writable_cache_folder(tmp_path):
    """A read-only install and a read-only HOME: numba had no locator and importing
    raised 'cannot cache function ... no locator available'. Now it compiles into a
    temporary folder, silently."""
    env_cache = tmp_path / "home-cache"
    res = subprocess.run([sys.executable, "-c", _NO_WRITABLE_FOLDER], capture_output=True,
                         text=True, timeout=600, cwd=tmp_path,
                         env={**__import__("os").environ, "XDG_CACHE_HOME": str(env_cache),
                              "NUMBA_CACHE_DIR": ""})
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""
    used = Path(res.stdout.strip())
    try:
        assert str(used).startswith(tempfile.gettempdir() + "/formation_lib-numba-")
        assert list(used.rglob("_laws.wrap-*.nbi"))  # the cache works there
    finally:
        shutil.rmtree(used, ignore_errors=True)
