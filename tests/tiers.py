"""Whether we run in CI, decided once, and what a tier does when it cannot run.

Every test that needs something the machine may lack (Node.js, Chromium, a built book)
calls :func:`require`. Locally it skips, with its reason (pytest's ``-ra`` summary and
``make test``'s tier summary list it); under CI it fails, because a tier that CI skips
quietly is a tier nobody runs. ``.ci/run`` exports ``CI=true``.
"""

from __future__ import annotations

import os

import pytest

#: The values of ``$CI`` that mean "in CI" (GitHub Actions and most services set "true").
CI_VALUES = ("1", "true", "yes")


def in_ci() -> bool:
    """Whether ``$CI`` says this run is CI's (``1``, ``true`` or ``yes``, any case)."""
    return os.environ.get("CI", "").strip().lower() in CI_VALUES


#: Evaluated once per process: the environment does not change during a test run.
IN_CI = in_ci()


def require(ok: object, reason: str) -> None:
    """Skip (locally) or fail (in CI) when a prerequisite is missing.

    Parameters
    ----------
    ok : object
        Truthy when the prerequisite is there.
    reason : str
        What is missing and how to get it (shown in the skip or the failure).
    """
    if not ok:
        if IN_CI:
            pytest.fail(f"{reason} (CI=true: this tier must run in CI)", pytrace=False)
        pytest.skip(reason)


def skip_module_unless(ok: object, reason: str) -> None:
    """:func:`require` for a whole module, at import time.

    Parameters
    ----------
    ok : object
        Truthy when the prerequisite is there.
    reason : str
        What is missing and how to get it.
    """
    if not ok:
        if IN_CI:
            pytest.fail(f"{reason} (CI=true: this tier must run in CI)", pytrace=False)
        pytest.skip(reason, allow_module_level=True)
