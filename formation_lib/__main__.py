"""``python -m formation_lib``: the core commands of :mod:`formation_lib.cli` plus the
layers' own (``reproduce``, from :mod:`formation_lib.thesis.reproduce`)."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from . import cli


def main(argv: Sequence[str] | None = None) -> int:
    """Run the full command line; returns the exit status."""
    from .serve import COMMAND as SERVE
    from .thesis.reproduce import COMMAND as REPRODUCE

    return cli.main(argv, commands=[REPRODUCE, SERVE])


def _exit(status: int) -> None:
    """Exit with ``status``; after a signal, at once.

    A run cut short by a signal may leave a compiled kernel running in a worker thread
    (see :mod:`formation_lib._interrupt`); the interpreter's shutdown would wait on the
    threads and finalisers for a second or more. The outputs are complete or removed by
    then, so the process ends without it.
    """
    if status > 128:
        for stream in (sys.stdout, sys.stderr):
            try:
                if stream is not None:
                    stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(status)
    sys.exit(status)


if __name__ == "__main__":
    _exit(main())
