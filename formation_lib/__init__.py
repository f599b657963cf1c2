"""formation_lib: leader-follower formation control of unicycle robots.

The library behind *Formation Control, Interactively*. The main entry points:

>>> import formation_lib as fl
>>> scenario = fl.load_scenario("analysis-fixed")      # doctest: +SKIP
>>> result = fl.simulate(scenario)                       # doctest: +SKIP
>>> fl.follower_metrics(result)                          # doctest: +SKIP
"""

from . import _kernel  # noqa: F401  (first: its cache guard runs before numba compiles)
from .controllers import (
                          PID,
                          Backstepping,
                          Controller,
                          ControlOutput,
                          IntegralSlidingMode,
                          controller_from_spec,
)
from .errors import ParameterError, ScenarioError, SimulationDiverged, SingularConfiguration
from .motions import ConstantMotion, PiecewiseMotion, SPathMotion, TrackedPath, motion_from_spec
from .scenario import (
                          FollowerSpec,
                          LeaderSpec,
                          Scenario,
                          builtin_scenarios,
                          load_scenario,
                          scenario_from_dict,
)
from .simulator import BatchResult, SimulationResult, simulate, simulate_batch, solve_ivp_reference

__version__ = "0.1.0"

__all__ = [
    "PID", "Backstepping", "Controller", "ControlOutput", "IntegralSlidingMode",
    "controller_from_spec", "ParameterError", "ScenarioError", "SimulationDiverged",
    "SingularConfiguration", "ConstantMotion", "PiecewiseMotion", "SPathMotion",
    "TrackedPath", "motion_from_spec", "FollowerSpec", "LeaderSpec", "Scenario",
    "builtin_scenarios", "load_scenario", "scenario_from_dict", "BatchResult",
    "SimulationResult", "simulate", "simulate_batch", "solve_ivp_reference",
]
