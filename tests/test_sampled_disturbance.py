"""A sampled controller's robot gets its input disturbance once (found with issue 22's twins).

In sampled-data mode ``_kernel._run_one`` evaluates the controllers at each sample through
``_rhs``, which adds the disturbance to the command it returns (``U_cmd``); that command is
held, and every integration stage then adds the disturbance again to the held input. So a
bias ``b`` on omega moves the applied omega by ``2 b`` with a sampled controller and by
``b`` in continuous time. At ``t = 0`` both runs start from the same state and the same
controller output, so the applied omega must differ from the undisturbed run by exactly
``b`` in both. It failed (2 ``b``) until the held command was queued without the
disturbance (``_kernel._run_one``).
"""

from __future__ import annotations

import pytest

import formation_lib as fl
from formation_lib.studies import _explore_internal as ex

BIAS = 0.3   # rad/s


def _omega0(**top) -> float:
    return float(fl.simulate(ex.alone("PID").replace(**top)).inputs[0, 1, 1])


def test_continuous_bias_is_applied_once():
    assert _omega0(disturbance={"omega_bias": BIAS}) - _omega0() == pytest.approx(BIAS,
                                                                                 abs=1e-12)


def test_sampled_bias_is_applied_once():
    sampling = {"rate": 50.0, "delay": 0.0}
    moved = _omega0(disturbance={"omega_bias": BIAS}, sampling=sampling)
    assert moved - _omega0(sampling=sampling) == pytest.approx(BIAS, abs=1e-12)
