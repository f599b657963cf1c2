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

The terminal forms (``q < p``) meet the step in another way. On the surface the error obeys
``de/dt = -lambda sig(e)^r``, ``r = q/p < 1``, whose right-hand side is not Lipschitz at
``e = 0``: the theorem's solution reaches zero in finite time, but RK4 with a fixed step
cannot. Its step has a positive fixed point, and the error stops there, at
:func:`terminal_error_floor` ``= x_r (lambda dt)^(1 / (1 - r))``, with the dimensionless
:func:`rk4_terminal_fixed_point` ``x_r`` (section 3.2 shows it in a run).

Only continuous-time control is checked against RK4's limit. With ``[sampling]`` the law
is evaluated once per sampling period and held, and RK4 integrates a smooth held input
between samples: a chattering band there is the sampled controller's own behaviour
(section 5.1), not an artefact of ``dt``, so :func:`~formation_lib.simulator.simulate`
does not warn. Its layer has a limit of its own, though: held over a period ``T`` and
measured ``n`` periods late, ``S[j + 1] = S[j] - a S[j - n]`` with ``a = T k / epsilon``,
stable only for ``a < 2 sin(pi / (4 n + 2))`` (:func:`~formation_lib._checks.sampled_layer_limit`:
2, 1, 0.618, ...). :func:`sampled_layer_stability` reports ``a`` for every sampled ISM
follower, and the panels show :func:`unstable_sampled_message` as a caveat. The limit is
that of the layer's map alone, so beyond it the layer is unstable; below it a slow
controller can still chatter. The map leaves out that the held command turns the robot
within a period: :func:`turning_layer_limit` gives the linearised loop's limit
``2 (1 - U T / (2 c))`` at the slot's speed ``U``, which runs started in their slot meet,
and from a far start the reaching transient can leave a loop chattering below both
(``tests/test_resolution.py``; section 5.1 measures them).
The sign function (``epsilon = 0``) has no layer to resolve, and the terminal forms
(``q < p``) no linear layer rate in continuous time; neither is reported there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._checks import (
    RK4_STABILITY_LIMIT,
    layer_rate,
    layer_resolved,
    sampled_layer_limit,
    sampled_layer_rate,
    sampled_layer_stable,
    unresolved_layer_message,
    unstable_sampled_layer_message,
)
from .controllers import IntegralSlidingMode
from .errors import ParameterError
from .scenario import Scenario

__all__ = ["RK4_STABILITY_LIMIT", "LayerResolution", "SampledLayer", "boundary_layer_resolution",
           "rk4_terminal_fixed_point", "sampled_layer_stability", "terminal_error_floor",
           "turning_layer_limit", "unresolved_message", "unstable_sampled_message"]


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
        return layer_resolved(self.rate, self.dt)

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
        if not isinstance(law, IntegralSlidingMode):
            continue
        # the rule is _checks.layer_rate's, which the in-browser engine shares
        rate = layer_rate(law.spec_kind, float(law.epsilon), float(law.k), int(law.q), int(law.p))
        if rate > 0.0:
            out.append(LayerResolution(follower.name, rate, float(scenario.dt)))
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


@dataclass(frozen=True)
class SampledLayer:
    """How one sampled ISM follower's boundary layer compares with the control period.

    Attributes
    ----------
    follower : str
        The follower's name.
    rate : float
        The layer's loop gain ``k / epsilon`` (1/s).
    period : float
        The control period ``T = 1 / sampling_rate`` (s).
    delay_periods : int
        The measurement delay in whole control periods.
    """

    follower: str
    rate: float
    period: float
    delay_periods: int

    @property
    def ratio(self) -> float:
        """``a = T k / epsilon``, dimensionless."""
        return self.rate * self.period

    @property
    def limit(self) -> float:
        """The largest stable ``a`` with this delay, ``2 sin(pi / (4 n + 2))``."""
        return sampled_layer_limit(self.delay_periods)

    @property
    def stable(self) -> bool:
        """Whether ``ratio < limit``: the layer's map alone is stable."""
        return sampled_layer_stable(self.rate, self.period, self.delay_periods)

    @property
    def lowest_sampling_rate(self) -> float:
        """The control rate (Hz) at which ``a`` would equal the limit."""
        return self.rate / self.limit


def sampled_layer_stability(scenario: Scenario) -> tuple[SampledLayer, ...]:
    """The sampled boundary layer of every ISM follower of a sampled scenario.

    Parameters
    ----------
    scenario : Scenario
        The scenario; one without ``[sampling]`` has nothing to report (its layers meet
        RK4's limit instead, :func:`boundary_layer_resolution`).

    Returns
    -------
    tuple of SampledLayer
        One per follower with an :class:`~formation_lib.controllers.IntegralSlidingMode`
        controller and ``epsilon > 0`` (terminal forms included), in the scenario's order.

    Examples
    --------
    >>> from formation_lib import load_scenario
    >>> sc = load_scenario("line-ism").replace(sampling={"rate": 50.0, "delay": 0.02})
    >>> [(round(r.ratio, 6), r.stable) for r in sampled_layer_stability(sc)][:2]
    [(17.0, False), (17.0, False)]
    """
    if scenario.sampling_rate is None:
        return ()
    period = 1.0 / float(scenario.sampling_rate)
    delay_periods = round(float(scenario.sampling_delay) / period)
    out = []
    for follower in scenario.followers:
        law = follower.controller
        if not isinstance(law, IntegralSlidingMode):
            continue
        # the rule is _checks.sampled_layer_rate's, which the in-browser engine shares
        rate = sampled_layer_rate(law.spec_kind, float(law.epsilon), float(law.k))
        if rate > 0.0:
            out.append(SampledLayer(follower.name, rate, period, delay_periods))
    return tuple(out)


def unstable_sampled_message(scenario: Scenario) -> str | None:
    """A one-line caveat if some sampled boundary layer is unstable, else ``None``.

    Parameters
    ----------
    scenario : Scenario
        The scenario to check (one without ``[sampling]`` gives ``None``).
    """
    bad = [r for r in sampled_layer_stability(scenario) if not r.stable]
    if not bad:
        return None
    worst = max(bad, key=lambda r: r.rate)
    names = ", ".join(repr(r.follower) for r in bad)
    return f"scenario {scenario.name!r}: " + unstable_sampled_layer_message(
        names, float(scenario.sampling_rate), worst.delay_periods, worst.rate)


def turning_layer_limit(speed: float, period: float, c: float) -> float:
    """The largest stable ``a = T k / epsilon`` of a sampled layer that turns the robot.

    Without delay, the layer's map alone is stable for ``a < 2``. Within a period the
    held command also turns the robot, and its front point's velocity with it; linearised
    about a straight run at the slot's speed ``U``, the error across the heading and the
    heading's deviation are stable only for ``a < 2 (1 - beta)``, ``beta = U T / (2 c)``
    (:func:`formation_lib.symbolic.sampled.turning_layer_map` derives it). The ISM's
    integral term is left out (of order ``lambda T``), and so is a delay.

    Parameters
    ----------
    speed : float
        The slot's (the front point's) speed ``U`` (m/s), >= 0.
    period : float
        The control period ``T`` (s), > 0.
    c : float
        The front point's offset ahead of the axle (m), > 0: with ``c = 0`` the robot
        cannot move its point sideways and no layer is stable.

    Returns
    -------
    float
        ``2 (1 - beta)``, or 0.0 when ``beta >= 1`` (no ``a > 0`` is stable: the heading's
        own correction, ``1 - 2 beta``, overshoots).

    Examples
    --------
    >>> turning_layer_limit(1.0, 0.02, 0.1)   # a straight line at 1 m/s, 50 Hz
    1.8
    """
    for name, value, low in (("speed", speed, ">= 0"), ("period", period, "> 0"),
                             ("c", c, "> 0")):
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ParameterError(f"{name} must be a finite number {low}, got {value!r}")
    if speed < 0:
        raise ParameterError(f"speed must be >= 0 (m/s), got {speed!r}")
    if period <= 0:
        raise ParameterError(f"period must be > 0 (s), got {period!r}")
    if c <= 0:
        raise ParameterError(f"c must be > 0 (m): with c = 0 the front point cannot move "
                             f"sideways and no sampled layer is stable, got {c!r}")
    beta = speed * period / (2.0 * c)
    return max(0.0, 2.0 * (1.0 - beta))


def _rk4_increment(x, ratio: float):
    """One RK4 step of ``x' = -sig(x)^ratio`` in units where ``lambda dt = 1``, minus ``x``."""
    def rate(y):
        return -np.sign(y) * np.abs(y) ** ratio
    k1 = rate(x)
    k2 = rate(x + 0.5 * k1)
    k3 = rate(x + 0.5 * k2)
    k4 = rate(x + k3)
    return (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0


def rk4_terminal_fixed_point(ratio: float) -> float:
    """The positive fixed point ``x_r`` of RK4's step for ``x' = -sig(x)^r``, ``lambda dt = 1``.

    With ``e = s x`` and ``s = (lambda dt)^(1 / (1 - r))`` one RK4 step of
    ``de/dt = -lambda sig(e)^r`` becomes ``x -> x + Phi(x)`` with no parameter left, and
    ``Phi(x_r) = 0``: the step from ``x_r`` lands on ``x_r``. ``Phi`` is positive just below
    ``x_r`` (the stages overshoot zero) and negative above it, so the step draws the error
    in and holds it there. For small ``r`` (1/5 and below) ``Phi`` has further roots far
    below (``x`` near 1e-20 and less); they repel, and ``x_r`` is the largest root.

    Parameters
    ----------
    ratio : float
        The exponent ``r = q/p``, in (0, 1) (dimensionless).

    Returns
    -------
    float
        ``x_r`` (dimensionless), to about 1e-15 relative.

    Examples
    --------
    >>> round(rk4_terminal_fixed_point(1 / 3), 6)
    0.095909
    """
    ratio = float(ratio)
    if not 0.0 < ratio < 1.0:
        raise ValueError(f"ratio must be in (0, 1) (q/p of a terminal ISM), got {ratio!r}")
    # Phi < 0 from x = 1 on (every stage is then negative); a log grid down to 1e-300 finds
    # its last sign change below, however near zero it lies
    grid = np.logspace(-300.0, 0.0, 3001)
    values = _rk4_increment(grid, ratio)
    change = np.nonzero(np.diff(np.sign(values)) != 0)[0]
    if not len(change) or not (values[change[-1]] > 0.0 > values[change[-1] + 1]):
        raise ArithmeticError(f"RK4's step for ratio {ratio!r} has no attracting positive "
                              "fixed point on the grid")
    i = int(change[-1])
    from scipy.optimize import brentq  # here: scipy.optimize would add ~0.5 s to every import

    return float(brentq(_rk4_increment, grid[i], grid[i + 1], args=(ratio,),
                        xtol=1e-300, rtol=4.0 * np.finfo(float).eps))


def terminal_error_floor(controller: IntegralSlidingMode, dt: float) -> float:
    """Where RK4 with step ``dt`` holds the error of a terminal ISM on its surface.

    ``e* = x_r (lambda dt)^(1 / (1 - r))`` with ``x_r`` from
    :func:`rk4_terminal_fixed_point` and ``r = q/p``: on the surface,
    ``de/dt = -lambda sig(e)^r`` reaches zero in finite time, and the fixed-step run stops
    at ``e*`` instead. Zero for ``q = p``, where the step shrinks the error geometrically.

    Parameters
    ----------
    controller : IntegralSlidingMode
        The ISM: its ``q``, ``p`` and ``lam`` (the error's unit to the power ``1 - r``,
        per s).
    dt : float
        The integration step (s), > 0.

    Returns
    -------
    float
        ``e*``, in the error's unit: m for the separation channel, rad for the bearing.

    Examples
    --------
    >>> from formation_lib import IntegralSlidingMode
    >>> f"{terminal_error_floor(IntegralSlidingMode(lam=1.0, k=7.0, q=1, p=3), 1e-3):.3e}"
    '3.033e-06'
    """
    if not isinstance(controller, IntegralSlidingMode):
        raise TypeError("controller must be an IntegralSlidingMode, got "
                        f"{type(controller).__name__}")
    dt = float(dt)
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a finite number > 0 (s), got {dt!r}")
    if controller.q == controller.p:
        return 0.0
    ratio = controller.q / controller.p
    return rk4_terminal_fixed_point(ratio) * (controller.lam * dt) ** (1.0 / (1.0 - ratio))
