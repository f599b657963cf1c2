"""``python -m formation_lib``: the core commands of :mod:`formation_lib.cli` plus the
layers' own (``reproduce``, from :mod:`formation_lib.thesis.reproduce`)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from . import cli


def main(argv: Sequence[str] | None = None) -> int:
    """Run the full command line; returns the exit status."""
    from .thesis.reproduce import COMMAND as REPRODUCE

    return cli.main(argv, commands=[REPRODUCE])


if __name__ == "__main__":
    sys.exit(main())
