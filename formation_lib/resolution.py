"""Whether a run's time step resolves the sliding-mode boundary layer.

Inside its boundary layer ``|S| < epsilon`` the integral sliding mode (3.20) makes each
sliding variable obey ``dS/dt = -(k / epsilon) S``: a linear decay at the rate
``k / epsilon`` (1/s). The fixed-step RK4 integrator multiplies such a mode by
``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`` per step, ``z = -(k / epsilon) dt``, and
``|R(z)| <= 1`` on the negative real axis only down to ``z = -RK4_STABILITY_LIMIT``. Beyond
it the integrator throws the state out of the layer at every step: the run chatters
numerically, and its signals and efforts are an artefact of ``dt``, not of the law (a
change of 1e-15 m in an initial position can then move an effort far beyond rounding:
``tests/test_resolution.py`` finds more than 1e-3 relative where a resolved run moves by
less than 1e-8).
The limit is where the layer turns unstable, not where the run becomes accurate: the
error of a run grows with ``(k / epsilon) dt`` inside the limit already
(``tests/test_resolution.py`` measures both against a run at ``dt / 8``).
:func:`boundary_layer_resolution` reports ``(k / epsilon) dt`` for every ISM follower;
:func:`~formation_lib.simulator.simulate` and
:func:`~formation_lib.simulator.simulate_batch` warn
(:class:`~formation_lib.errors.ResolutionWarning`) when it exceeds the limit.

Only continuous-time control is checked. With ``[sampling]`` the law is evaluated once
per sampling period and held, so a chattering band there is the sampled controller's
own behaviour (section 5.1), which RK4 integrates exactly between samples. The sign
function (``epsilon = 0``) has no layer to resolve, and the terminal forms (``q < p``)
no linear layer rate; neither is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

from ._checks import RK4_STABILITY_LIMIT, unresolved_layer_message
from .controllers import IntegralSlidingMode
from .scenario import Scenario

__all__ = ["RK4_STABILITY_LIMIT", "LayerResolution", "boundary_layer_resolution",
           "unresolved_message"]

@dataclass(frozen=True)
class LayerResolution:
    """How one ISM follower's boundary layer compares with the time step.

    Attributes
    ----------
    follower : str
        The follower's name.
    rate : float
        The layer's decay rate ``k / epsilon`` (1/s).
    dt : float
        The integration step (s).
    """

    follower: str
    rate: float
    dt: float

    @property
    def step_ratio(self) -> float:
        """``rate * dt``, dimensionless: RK4 holds the layer while it is at most the limit."""
        return self.rate * self.dt

    @property
    def resolved(self) -> bool:
        """Whether ``step_ratio <= RK4_STABILITY_LIMIT``."""
        return self.step_ratio <= RK4_STABILITY_LIMIT

    @property
    def largest_dt(self) -> float:
        """The largest step (s) that would resolve this layer."""
        return RK4_STABILITY_LIMIT / self.rate


def boundary_layer_resolution(scenario: Scenario) -> tuple[LayerResolution, ...]:
    """The boundary-layer resolution of every continuous-time ISM follower.

    Parameters
    ----------
    scenario : Scenario
        The scenario; one with ``[sampling]`` has nothing to report (see the module).

    Returns
    -------
    tuple of LayerResolution
        One per follower with an :class:`~formation_lib.controllers.IntegralSlidingMode`
        controller, ``epsilon > 0`` and ``q == p``, in the scenario's order.

    Examples
    --------
    >>> from formation_lib import load_scenario
    >>> [round(r.step_ratio, 6) for r in boundary_layer_resolution(load_scenario("line-ism"))]
    [0.85, 0.85, 0.85, 0.85]
    """
    if scenario.sampling_rate is not None:
        return ()
    out = []
    for follower in scenario.followers:
        law = follower.controller
        if isinstance(law, IntegralSlidingMode) and law.epsilon > 0 and law.q == law.p:
            out.append(LayerResolution(follower.name, float(law.k) / float(law.epsilon),
                                       float(scenario.dt)))
    return tuple(out)


def unresolved_message(scenario: Scenario) -> str | None:
    """A one-line explanation if some boundary layer is not resolved, else ``None``.

    Parameters
    ----------
    scenario : Scenario
        The scenario to check.
    """
    bad = [r for r in boundary_layer_resolution(scenario) if not r.resolved]
    if not bad:
        return None
    worst = max(bad, key=lambda r: r.step_ratio)
    names = ", ".join(repr(r.follower) for r in bad)
    return f"scenario {scenario.name!r}: " + unresolved_layer_message(names, worst.dt, worst.rate)
