"""formation_lib: leader-follower formation control of unicycle robots.

The library behind *Formation Control, Interactively*. Load a scenario (a thesis
run, by name, or a TOML or JSON file), simulate every robot and controller
together, and read the signals of any robot by name:

>>> import formation_lib as fl
>>> scenario = fl.load_scenario("analysis-fixed")       # thesis section 4.5.1
>>> result = fl.simulate(scenario)
>>> result.followers
('ISM', 'PID', 'BS')
>>> bs = fl.follower_metrics(result)["BS"]["separation"]
>>> sorted(bs)[:4]
['IAE', 'ISE', 'ITAE', 'ITSE']

The package is layered; each layer imports only the ones below it:

* the simulation core, flat in this package: :mod:`~formation_lib.errors`, the
  laws (``_laws``) and the compiled kernel (``_kernel``),
  :mod:`~formation_lib.kinematics`, :mod:`~formation_lib.geometry`,
  :mod:`~formation_lib.model`, :mod:`~formation_lib.controllers`,
  :mod:`~formation_lib.motions`, :mod:`~formation_lib.realism`,
  :mod:`~formation_lib.scenario`, :mod:`~formation_lib.simulator`,
  :mod:`~formation_lib.metrics`, :mod:`~formation_lib.plotting`,
  :mod:`~formation_lib.resolution`, :mod:`~formation_lib.warmup`, :mod:`~formation_lib.cli`;
* :mod:`formation_lib.symbolic` -- the sympy derivations (needs ``sympy``);
* :mod:`formation_lib.thesis` -- the thesis' figures and tables, recomputed and examined;
* :mod:`formation_lib.interactive` -- the parameter model, panels and display helpers
  (the widgets need ``ipywidgets``);
* :mod:`formation_lib.studies` -- chapter 5's sweeps.
"""

# _kernel comes before every module that compiles: its cache guard runs first
from . import (
    _kernel,  # noqa: F401
    controllers,
    errors,
    geometry,
    kinematics,
    metrics,
    model,
    motions,
    plotting,
    realism,
    resolution,
    scenario,
    signals,
    simulator,
    user_laws,
    warmup,
)
from ._version import __version__ as __version__
from .controllers import (
    PID,
    Backstepping,
    Controller,
    ControlOutput,
    FunctionLaw,
    IntegralSlidingMode,
    controller_from_spec,
)
from .errors import (
    ParameterError,
    ResolutionWarning,
    ScenarioError,
    SimulationDiverged,
    SingularConfiguration,
)
from .metrics import convergence_time, follower_metrics, metrics_table, performance_indices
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

__all__ = [
    "PID", "Backstepping", "Controller", "ControlOutput", "IntegralSlidingMode",
    "controller_from_spec", "ParameterError", "ResolutionWarning", "ScenarioError",
    "SimulationDiverged",
    "SingularConfiguration", "ConstantMotion", "PiecewiseMotion", "SPathMotion",
    "TrackedPath", "motion_from_spec", "FollowerSpec", "LeaderSpec", "Scenario",
    "builtin_scenarios", "load_scenario", "scenario_from_dict", "BatchResult",
    "SimulationResult", "simulate", "simulate_batch", "solve_ivp_reference",
    "FunctionLaw", "follower_metrics", "performance_indices", "convergence_time", "metrics_table",
    "controllers", "errors", "geometry", "kinematics", "metrics", "model", "motions",
    "plotting", "realism", "resolution", "scenario", "signals", "simulator", "user_laws",
    "warmup",
]
