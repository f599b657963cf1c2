"""Exceptions raised by formation_lib.

Every error a user can cause is a :class:`ValueError` subclass with a
one-line message that names the offending field and its allowed range.
"""

from __future__ import annotations

__all__ = ["ScenarioError", "ParameterError", "SingularConfiguration", "SimulationDiverged",
           "ResolutionWarning"]


class ScenarioError(ValueError):
    """A scenario (file or dictionary) is malformed or out of range."""


class ParameterError(ValueError):
    """A function or controller parameter is out of its allowed range."""


class SingularConfiguration(ValueError):
    """A formula was evaluated where it is undefined (separation 0, offset c = 0)."""


class SimulationDiverged(RuntimeError):
    """A simulation stopped because its state became non-finite, unbounded or singular.

    Attributes
    ----------
    time : float
        Simulated time (s) at which the run was stopped: the time ``step * dt`` of the
        first state that failed the check, computed as the simulator computes every
        sample time (so it may read 0.15000000000000002 where the decimal is 0.15). It
        is not a valid state: the valid states end one step ``dt`` before it, and the
        recorded ones (``partial.t``) at or before that, when ``record_every > 1``. A run
        whose initial state fails has ``time`` 0 and an empty ``partial``. From
        :func:`~formation_lib.simulator.solve_ivp_reference`: the time of the
        right-hand-side evaluation or bound crossing that stopped the integrator.
    robot : str or None
        Name of the robot whose state failed the check; ``None`` when no one robot
        stopped the run: :func:`~formation_lib.simulator.solve_ivp_reference` out of
        its ``max_evaluations`` or its integrator failing (the message says
        "integration" there).
    reason : str
        Why the run was stopped.
    partial : object
        The :class:`~formation_lib.simulator.SimulationResult` of the valid part of the
        run, the recorded states before ``time`` (``None`` from
        :func:`~formation_lib.simulator.solve_ivp_reference`).
    """

    def __init__(self, message: str, time: float, robot: str | None, reason: str,
                 partial=None):
        super().__init__(message)
        self.time = time
        self.robot = robot
        self.reason = reason
        self.partial = partial


def check_finite(name: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`ParameterError` if it is not a finite number."""
    # one rule everywhere, as in scenario files: numbers are numbers ("7" is not 7)
    if isinstance(value, (bool, str, bytes)) or (hasattr(value, "dtype")
                                                 and value.dtype.kind not in "iuf"):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    except OverflowError:  # an integer beyond the largest float
        raise ParameterError(f"{name} must be finite, got a whole number beyond the largest "
                             f"float (1.8e308)") from None
    if out != out or out in (float("inf"), float("-inf")):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    return out


def check_positive(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` if it is a finite number > 0, else raise :class:`ParameterError`."""
    out = check_finite(name, value)
    if out <= 0.0:
        suffix = f" {unit}" if unit else ""
        raise ParameterError(f"{name} must be > 0{suffix}, got {value!r}")
    return out


def check_nonnegative(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` if it is a finite number >= 0, else raise :class:`ParameterError`."""
    out = check_finite(name, value)
    if out < 0.0:
        suffix = f" {unit}" if unit else ""
        raise ParameterError(f"{name} must be >= 0{suffix}, got {value!r}")
    return out


class ResolutionWarning(UserWarning):
    """A run's time step does not resolve a fast mode of its controller.

    Issued by :func:`~formation_lib.simulator.simulate` and
    :func:`~formation_lib.simulator.simulate_batch` for an ISM boundary layer that RK4
    cannot hold at the scenario's ``dt`` (:mod:`formation_lib.resolution`): the run
    completes, but it chatters numerically and its numbers depend on ``dt``.
    """
