"""The scenarios of chapter 5's explorers as their live twins on the static book build them.

The book's pages run each explorer's scenario in the reader's browser
(``book/_static/live/explorers.mjs``). The browser builds the scenario from the slider
values with the rule written here, and ``tests/test_live_twins.py`` checks under Node that
both builders give the same scenario for every control end and choice.

* :func:`realism_controls` / :func:`realism_dict` -- section 5.1's panel
  (:func:`formation_lib.studies._explore_internal.explore_realism`): the 4.5.1 follower alone with
  actuator limits, a turn-rate bias, sampled-data control with a delay, and a model ``c``.
  Measurement noise (the notebook's seed 1) is drawn in the browser from numpy's stream
  (``book/_static/live/nprandom.mjs``, equal to numpy's draw for draw), the generator's
  start and the ziggurat's tables carried by the page.
* :func:`safety_controls` / :func:`safety_dict` -- section 5.3's panel
  (:func:`formation_lib.studies._explore_internal.explore_safety`): the thesis' line formation from
  the reversed start, with or without the safety filter, limits and sampling.
* :func:`scale_controls` / :func:`scale_dict` -- section 5.5's panel
  (:func:`formation_lib.studies._explore_internal.explore_scale`): a formation of up to 20
  followers through a turn. The page carries each formation's scenario at 20 followers
  (a smaller one is its first ``n``: tested) or, for the tree, at every ``n``.
* :func:`comparison_controls` / :func:`comparison_model` / :func:`comparison_study` --
  section 5.2's panel (:func:`formation_lib.studies._explore_internal.explore_comparison`):
  a Monte Carlo of 30 runs. The page carries, per seed of its slider, the uniform draws
  Python makes (``montecarlo._draws``) and each run's noise generator start, and draws the
  noise itself with numpy's stream (``nprandom.mjs``, equal to numpy's draw for draw).
* :func:`tuning_controls` / :func:`tuning_problem` / :func:`tuning_model` -- section 5.4's
  panel (:func:`formation_lib.studies._explore_internal.explore_tuning`): the page scores
  gains with the cost of :meth:`~formation_lib.studies.tuning.TuningProblem.evaluate_gains`
  and runs its own optimiser (a seeded differential evolution, not scipy's) on the same
  budget; Python re-evaluates the best gains it shows (tests/test_live_twins.py).
"""

from __future__ import annotations

from typing import Any

from ..errors import ParameterError
from ..interactive.params import Control, _slider
from . import _explore_internal as explore
from . import montecarlo as mc

__all__ = ["REALISM_RATES", "HALF_TRACK", "realism_bases", "realism_controls", "realism_dict",
           "realism_model", "SAFETY_RATES", "safety_controls", "safety_dict", "safety_model",
           "SCALE_MAX", "PREFIX_KINDS", "scale_controls", "scale_dict", "scale_model",
           "SCALE_RECORD_EVERY", "TUNING_BUDGET", "TUNING_EFFORTS", "tuning_controls",
           "tuning_problem", "tuning_model", "tuning_spec", "COMPARISON_RATES",
           "COMPARISON_RUNS", "COMPARISON_SEEDS", "comparison_controls", "comparison_model",
           "comparison_study"]

#: The controller rates of the realism explorer (Hz; 0: continuous).
REALISM_RATES: tuple[int, ...] = (0, 1000, 500, 250, 200, 100, 50, 20)
_CONTROLLERS = ("ISM", "PID", "BS")
#: The energy metric's ``b`` (m): half of :data:`~formation_lib.studies.montecarlo.ROBOT_LIMITS`'
#: track, as :func:`~formation_lib.studies.montecarlo.result_metrics` takes by default.
HALF_TRACK: float = 0.5 * mc.ROBOT_LIMITS["track"]


def realism_controls() -> tuple[Control, ...]:
    """The realism explorer's controls, as the notebook's ipywidgets panel has them.

    Keys ``controller`` (choice), ``v_max`` (m/s), ``omega_max`` (rad/s), ``rate_hz``
    (choice of :data:`REALISM_RATES` as strings, ``"0"``: continuous), ``delay_periods``
    (whole sampling periods), ``noise_mm`` (measurement noise, mm and mrad, with a sampled
    controller only), ``omega_bias`` (rad/s) and ``c_model`` (m); every slider's
    ends are valid (:data:`formation_lib.interactive.params.VALID_RANGES`).
    """
    g = "realism"
    return (Control("controller", "controller", "choice", "ISM", options=_CONTROLLERS,
                    group=g),
            _slider("v_max", "v_max", 3.0, 0.6, 5.0, 0.1, "m/s", g),
            _slider("omega_max", "ω_max", 20.0, 1.0, 60.0, 1.0, "rad/s", g),
            Control("rate_hz", "rate (Hz; 0: continuous)", "choice", "0",
                    options=tuple(str(r) for r in REALISM_RATES), group=g),
            _slider("delay_periods", "delay (periods)", 0.0, 0.0, 3.0, 1.0, "", g),
            _slider("noise_mm", "noise (mm, mrad; sampled only)", 0.0, 0.0, 20.0, 1.0, "mm", g),
            _slider("omega_bias", "ω bias", 0.0, -2.0, 2.0, 0.1, "rad/s", g),
            _slider("c_model", "c_model", 0.1, 0.02, 0.3, 0.01, "m", g))


def realism_bases() -> dict[str, dict]:
    """``{controller: scenario dictionary}``: the 4.5.1 run with that follower alone."""
    return {name: explore.alone(name).to_dict() for name in _CONTROLLERS}


def realism_dict(controller: str = "ISM", v_max: float = 3.0, omega_max: float = 20.0,
                 rate_hz: int | str = 0, delay_periods: float = 0, omega_bias: float = 0.0,
                 c_model: float = 0.1, noise_mm: float = 0.0) -> dict[str, Any]:
    """The scenario of :func:`~formation_lib.studies._explore_internal.explore_realism`.

    Parameters
    ----------
    controller : {"ISM", "PID", "BS"}
    v_max, omega_max : float
        Actuator limits (m/s, rad/s), > 0.
    rate_hz : int or str
        Controller rate (Hz), one of :data:`REALISM_RATES`; 0: continuous.
    delay_periods : float
        Measurement delay in whole sampling periods (ignored in continuous time).
    omega_bias : float
        Constant turn-rate disturbance (rad/s); 0: none.
    c_model : float
        The ``c`` the controller believes (m), > 0.
    noise_mm : float
        Measurement noise (mm on the position, mrad on the heading, seed 1), >= 0; with a
        sampled controller only (ignored in continuous time, as the notebook's panel).

    Returns
    -------
    dict
        The scenario as :meth:`formation_lib.Scenario.to_dict` gives it (validated).
    """
    if controller not in _CONTROLLERS:
        raise ParameterError(f"controller must be one of {', '.join(_CONTROLLERS)}, "
                             f"got {controller!r}")
    rate = int(rate_hz)
    if rate not in REALISM_RATES:
        raise ParameterError(f"rate_hz must be one of {REALISM_RATES}, got {rate_hz!r}")
    top: dict[str, Any] = {"limits": {"v_max": float(v_max), "omega_max": float(omega_max)}}
    if omega_bias:
        top["disturbance"] = {"omega_bias": float(omega_bias)}
    if rate:
        top["sampling"] = {"rate": float(rate), "delay": delay_periods / rate}
        if noise_mm:
            top["noise"] = {"position_std": noise_mm / 1000, "heading_std": noise_mm / 1000,
                            "seed": 1}
    sc = explore.alone(controller).replace(**top).with_follower(controller,
                                                                 c_model=float(c_model))
    return sc.to_dict()


#: The seed of the realism explorer's measurement noise (the notebook's).
REALISM_NOISE_SEED = 1


def realism_model() -> dict[str, Any]:
    """What the realism twin's page carries (``data-model``), besides its controls:
    ``{"bases": realism_bases(), "half_track": HALF_TRACK, "noise_start": the noise
    generator's start, "ziggurat": numpy's tables}`` (see :mod:`._numpy_stream`)."""
    from ._numpy_stream import pcg64_start, ziggurat_tables

    return {"bases": realism_bases(), "half_track": HALF_TRACK,
            "noise_start": pcg64_start(REALISM_NOISE_SEED), "ziggurat": ziggurat_tables()}


#: The controller rates of the safety explorer (Hz; 0: continuous).
SAFETY_RATES: tuple[int, ...] = (0, 100, 50, 20)


def safety_controls() -> tuple[Control, ...]:
    """The safety explorer's controls, as the notebook's ipywidgets panel has them.

    Keys ``controller`` (choice), ``filtered`` and ``limits`` (checkboxes: the safety
    filter, :data:`~formation_lib.studies._explore_internal.LIMITS`), ``d_safe`` (m),
    ``log10_alpha``
    (the barrier rate is ``10 ** log10_alpha`` 1/s; 0.7 to start, ``alpha`` = 5.01 1/s),
    ``rate_hz`` (choice of
    :data:`SAFETY_RATES` as strings) and ``duration`` (s).
    """
    g = "safety"
    # the notebook's dropdown starts at its first option, ISM
    return (Control("controller", "controller", "choice", "ISM", options=_CONTROLLERS, group=g),
            Control("filtered", "safety filter", "bool", True, group=g),
            _slider("d_safe", "d_safe", 0.3, 0.05, 0.45, 0.05, "m", g),
            # 0.7, on the slider's grid (the notebook's FloatLogSlider starts at alpha = 5)
            _slider("log10_alpha", "log₁₀ α (1/s)", 0.7, -0.5, 2.0, 0.1, "", g),
            Control("limits", "robot limits", "bool", False, group=g),
            Control("rate_hz", "rate (Hz; 0: continuous)", "choice", "0",
                    options=tuple(str(r) for r in SAFETY_RATES), group=g),
            _slider("duration", "duration", 10.0, 2.0, 30.0, 1.0, "s", g))


def safety_dict(controller: str = "BS", filtered: bool = True, d_safe: float = 0.3,
                alpha: float = 5.0, limits: bool = False, rate_hz: int | str = 0,
                duration: float = 10.0) -> dict[str, Any]:
    """The scenario of :func:`~formation_lib.studies._explore_internal.explore_safety`.

    Parameters
    ----------
    controller : {"ISM", "PID", "BS"}
    filtered : bool
        With the safety filter (``d_safe`` m, barrier rate ``alpha`` 1/s, both > 0).
    limits : bool
        With :data:`~formation_lib.studies._explore_internal.LIMITS`.
    rate_hz : int or str
        Controller rate (Hz), one of :data:`SAFETY_RATES`; 0: continuous.
    duration : float
        Simulated time (s), > 0.

    Returns
    -------
    dict
        The scenario as :meth:`formation_lib.Scenario.to_dict` gives it (validated).
    """
    if controller not in _CONTROLLERS:
        raise ParameterError(f"controller must be one of {', '.join(_CONTROLLERS)}, "
                             f"got {controller!r}")
    rate = int(rate_hz)
    if rate not in SAFETY_RATES:
        raise ParameterError(f"rate_hz must be one of {SAFETY_RATES}, got {rate_hz!r}")
    top: dict[str, Any] = {"duration": float(duration)}
    if filtered:
        top["safety"] = {"d_safe": float(d_safe), "alpha": float(alpha)}
    if limits:
        top.update(explore.LIMITS)
    if rate:
        top["sampling"] = {"rate": float(rate)}
    return explore.reversed_start(controller, **top).to_dict()


def safety_model() -> dict[str, Any]:
    """What the safety twin's page carries besides its controls: ``{"bases": {controller:
    the reversed start's scenario}, "limits": LIMITS' limits}``."""
    return {"bases": {c: explore.reversed_start(c).to_dict() for c in _CONTROLLERS},
            "limits": dict(explore.LIMITS["limits"])}


#: The largest formation of the scale explorer (followers), as the notebook's slider.
SCALE_MAX = 20
#: The scale explorer records every 5th step, as explore_scale runs it.
SCALE_RECORD_EVERY = 5
#: Formations whose scenario at ``n`` followers is the first ``n`` of the largest one
#: (the tree's is not: its branching depends on ``n``).
PREFIX_KINDS = ("line abreast", "wedge", "column")


def scale_controls() -> tuple[Control, ...]:
    """The scale explorer's controls: ``kind`` (a formation of
    :data:`~formation_lib.studies._explore_internal.BUILDERS`), ``n`` (followers, 2 to
    :data:`SCALE_MAX`), ``controller``, ``turn`` (rad/s) and ``limits`` (checkbox)."""
    g = "scale"
    return (Control("kind", "formation", "choice", "line abreast",
                    options=tuple(explore.BUILDERS), group=g),
            _slider("n", "followers", 12.0, 2.0, float(SCALE_MAX), 1.0, "", g),
            Control("controller", "controller", "choice", "ISM", options=_CONTROLLERS, group=g),
            _slider("turn", "turn", 0.15, -0.5, 0.5, 0.05, "rad/s", g),
            Control("limits", "robot limits", "bool", True, group=g))


def _turn(turn: float):
    from ..motions import PiecewiseMotion

    return PiecewiseMotion(segments_=((0.0, 1.0, 0.0), (2.0, 1.0, float(turn)),
                                      (8.0, 1.0, 0.0)))


def scale_dict(kind: str = "wedge", n: int = 12, controller: str = "BS", turn: float = 0.15,
               limits: bool = True) -> dict[str, Any]:
    """The scenario of :func:`~formation_lib.studies._explore_internal.explore_scale`.

    Parameters
    ----------
    kind : str
        A formation of :data:`~formation_lib.studies._explore_internal.BUILDERS`.
    n : int
        Followers, 1 to :data:`SCALE_MAX`.
    controller : {"ISM", "PID", "BS"}
        Every follower's controller, with the thesis' gains.
    turn : float
        The leader's turn rate from 2 s to 8 s (rad/s).
    limits : bool
        With :data:`~formation_lib.studies._explore_internal.LIMITS`.
    """
    if controller not in _CONTROLLERS:
        raise ParameterError(f"controller must be one of {', '.join(_CONTROLLERS)}, "
                             f"got {controller!r}")
    if int(n) != n or not 1 <= n <= SCALE_MAX:
        raise ParameterError(f"n must be a whole number of followers from 1 to {SCALE_MAX}, "
                             f"got {n!r}")
    return explore.formation(kind, explore.THESIS[controller], n=int(n), motion=_turn(turn),
                             limits=limits).to_dict()


def scale_model() -> dict[str, Any]:
    """What the scale twin's page carries besides its controls: ``{"bases": {kind: {n:
    scenario}}`` (``n`` = :data:`SCALE_MAX` only for :data:`PREFIX_KINDS`),
    ``"controllers": {name: the thesis' controller spec}``, ``"limits"``, ``"max"``,
    ``"record_every"}``."""
    bases: dict[str, dict[str, dict]] = {}
    for kind in explore.BUILDERS:
        ns = (SCALE_MAX,) if kind in PREFIX_KINDS else range(2, SCALE_MAX + 1)
        bases[kind] = {str(n): scale_dict(kind, n, "ISM") for n in ns}
    return {"bases": bases, "max": SCALE_MAX, "record_every": SCALE_RECORD_EVERY,
            "controllers": {c: explore.THESIS[c].spec() for c in _CONTROLLERS},
            "limits": dict(explore.LIMITS["limits"])}


#: The tuning explorer's optimiser budget, as explore_tuning runs it: ``maxiter``
#: generations after the first, ``popsize`` times the number of gains per generation.
TUNING_BUDGET: dict[str, int] = {"maxiter": 3, "popsize": 4}
#: The effort terms the tuning explorer offers (``TuningProblem.effort``).
TUNING_EFFORTS: tuple[str, ...] = ("wheel_variation", "energy")
#: Where each gain of :data:`~formation_lib.studies.tuning.GAIN_SPACES` goes in the
#: controller's table of the scenario (``lam`` is the file's ``lambda``).
_GAIN_KEYS = {"lam": "lambda"}


def tuning_controls() -> tuple[Control, ...]:
    """The tuning explorer's controls: ``controller`` (choice), ``log10_weight`` (the effort
    weight is ``10 ** log10_weight``, in :func:`~formation_lib.studies.tuning.effort_weight_unit`;
    -1.25 to start, on the slider's grid, where the notebook's FloatLogSlider starts at
    0.05), ``effort`` (choice of :data:`TUNING_EFFORTS`) and ``seed`` (the optimiser's)."""
    g = "tuning"
    return (Control("controller", "controller", "choice", "ISM", options=_CONTROLLERS, group=g),
            _slider("log10_weight", "log₁₀ w", -1.25, -4.0, 1.0, 0.25, "", g),
            Control("effort", "effort", "choice", TUNING_EFFORTS[0], options=TUNING_EFFORTS,
                    group=g),
            _slider("seed", "seed", 0.0, 0.0, 10.0, 1.0, "", g))


def _tuning_base():
    from ..scenario import load_scenario

    return load_scenario("analysis-fixed").replace(dt=0.002, **mc.robot_profile(rate=50.0))


def tuning_problem(controller: str = "ISM", weight: float = 0.05,
                   effort: str = "wheel_variation"):
    """The :class:`~formation_lib.studies.tuning.TuningProblem` of
    :func:`~formation_lib.studies._explore_internal.explore_tuning` (``weight`` >= 0 in
    its effort's unit)."""
    from . import tuning as tu

    if controller not in _CONTROLLERS:
        raise ParameterError(f"controller must be one of {', '.join(_CONTROLLERS)}, "
                             f"got {controller!r}")
    return tu.TuningProblem(_tuning_base(), controller, effort_weight=float(weight),
                            effort=effort)


def tuning_spec(controller: str, gains: dict[str, float]) -> dict[str, Any]:
    """The scoring scenario of ``controller`` with ``gains`` (as ``scenario_for`` builds it)."""
    return tuning_problem(controller).scenario_for(gains).to_dict()


def tuning_model() -> dict[str, Any]:
    """What the tuning twin's page carries besides its controls: per controller the scoring
    scenario (``bases``), its gains' scenario keys, log10 bounds and the thesis' gains;
    ``half_track``, ``record_every``, ``fail_cost`` and ``budget`` (:data:`TUNING_BUDGET`);
    and ``guarantee``, the ISM follower's numbers that
    :func:`~formation_lib.studies.tuning.ism_guarantee` checks the gains against (the
    leader's speed and turn rate, ``sigma_d``, the initial separation error and the leader
    terms ``(L u_l)`` at the formation)."""
    import sympy as sp

    from ..symbolic.ism import ism_gain_bounds
    from ..thesis.forensics import initial_errors
    from . import tuning as tu

    out: dict[str, Any] = {"bases": {}, "gains": {}, "half_track": HALF_TRACK,
                           "record_every": 5, "fail_cost": tu.FAIL_COST,
                           "budget": dict(TUNING_BUDGET)}
    for c in _CONTROLLERS:
        p = tuning_problem(c)
        out["bases"][c] = p.base.to_dict()
        out["gains"][c] = [{"name": n, "key": _GAIN_KEYS.get(n, n), "log_bounds": list(b),
                            "thesis": tu.THESIS_GAINS[p.kind][n]}
                           for n, b in zip(p.space.names, p.space.log_bounds)]
    sc = tuning_problem("ISM").base
    f = sc.followers[0]
    motion = sc.leader.motion
    b = ism_gain_bounds()
    sym = {str(x): x for x in b.separation_term.free_symbols | b.bearing_term.free_symbols}
    values = {"v_l": motion.v, "omega_l": motion.omega, "sigma": f.sigma_d, "phi": f.phi_d}
    subs = {sym[n]: v for n, v in values.items() if n in sym}
    out["guarantee"] = {
        "v_max": abs(motion.v), "omega_max": abs(motion.omega), "sigma_d": f.sigma_d,
        "e0": initial_errors(sc)[f.name]["separation"],
        "leader_term": [float(sp.N(b.separation_term.subs(subs))),
                        float(sp.N(b.bearing_term.subs(subs)))]}
    return out


#: The controller rates of the fair-comparison explorer (Hz; 0: continuous, without noise).
COMPARISON_RATES: tuple[int, ...] = (0, 500, 100, 50, 20)
#: Runs per Monte Carlo of the fair-comparison explorer, as explore_comparison runs it.
COMPARISON_RUNS = 30
#: The seeds its slider offers (the notebook's: 0 to 20).
COMPARISON_SEEDS: tuple[int, ...] = tuple(range(21))
_SCALES = tuple(0.25 * i for i in range(13))


def comparison_controls() -> tuple[Control, ...]:
    """The fair-comparison explorer's controls: ``scale`` (every spread times it), ``rate_hz``
    (choice of :data:`COMPARISON_RATES` as strings), ``limits`` (checkbox: ``ROBOT_LIMITS``)
    and ``seed`` (:data:`COMPARISON_SEEDS`)."""
    g = "comparison"
    return (_slider("scale", "scale of every spread", 1.0, 0.0, 3.0, 0.25, "", g),
            Control("rate_hz", "rate (Hz; 0: continuous, no noise)", "choice", "50",
                    options=tuple(str(r) for r in COMPARISON_RATES), group=g),
            Control("limits", "ROBOT_LIMITS", "bool", True, group=g),
            _slider("seed", "seed", 0.0, 0.0, float(COMPARISON_SEEDS[-1]), 1.0, "", g))


def _comparison_setup(scale: float, rate_hz: int | str, limits: bool):
    from ..scenario import load_scenario
    from .precomputed import UNCERTAINTY, scaled_uncertainty

    rate = int(rate_hz)
    if rate not in COMPARISON_RATES:
        raise ParameterError(f"rate_hz must be one of {COMPARISON_RATES}, got {rate_hz!r}")
    extra = mc.robot_profile(rate=float(rate) if rate else None)
    if not limits:
        extra.pop("limits")
    u = scaled_uncertainty(UNCERTAINTY, scale)
    if rate == 0:     # noise needs sampled-data control
        u = mc.Uncertainty(**{**u.__dict__, "noise_position_std": 0.0, "noise_heading_std": 0.0})
    return load_scenario("analysis-fixed").replace(dt=0.002), u, extra


def comparison_study(scale: float = 1.0, rate_hz: int | str = 50, limits: bool = True,
                     seed: int = 0) -> mc.MonteCarloResult:
    """The Monte Carlo of :func:`~formation_lib.studies._explore_internal.explore_comparison`
    (its arguments; :data:`COMPARISON_RUNS` runs)."""
    base, u, extra = _comparison_setup(scale, rate_hz, limits)
    return mc.run_monte_carlo(base, u, COMPARISON_RUNS, seed=int(seed), extra=extra,
                              record_every=5, tol=0.02, mode="absolute")


def comparison_model() -> dict[str, Any]:
    """What the fair-comparison twin's page carries besides its controls: the base scenario
    (``base``), ``ROBOT_LIMITS`` (``limits``), the scaled uncertainty of every scale on the
    slider's grid (``uncertainty``, keyed by ``str(scale)``), per seed the uniform draws
    and each run's noise start (``draws``: ``montecarlo._draws`` and
    ``_numpy_stream.pcg64_start``), the ziggurat's tables (``ziggurat``), ``n_runs``,
    ``record_every`` and ``half_track``."""
    from dataclasses import asdict

    from ._numpy_stream import pcg64_start, ziggurat_tables

    base, _, _ = _comparison_setup(1.0, 50, True)
    unc = {}
    for sc in _SCALES:
        u = _comparison_setup(sc, 50, True)[1]
        unc[str(sc)] = {k: (list(v) if k == "frequency" else v) for k, v in asdict(u).items()}
    draws = {}
    for seed in COMPARISON_SEEDS:
        raw = mc._draws(COMPARISON_RUNS, seed)
        d = {k: v.tolist() for k, v in raw.items() if k != "noise_seed"}
        d["noise"] = [pcg64_start(int(s)) for s in raw["noise_seed"]]
        d["noise_seed"] = [int(s) for s in raw["noise_seed"]]
        draws[str(seed)] = d
    return {"base": base.to_dict(), "limits": dict(mc.ROBOT_LIMITS), "uncertainty": unc,
            "draws": draws, "ziggurat": ziggurat_tables(), "n_runs": COMPARISON_RUNS,
            "record_every": 5, "half_track": HALF_TRACK}
