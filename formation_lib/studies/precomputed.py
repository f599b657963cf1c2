"""Chapter 5's heavy sweeps, computed once and shipped with the package as data.

A Monte Carlo comparison of 150 draws or a gain optimisation of a few hundred runs takes
tens of seconds on a slow machine: too long for a notebook a reader re-runs, and far too
long for a Voilà dashboard, which executes the whole notebook before it shows a control.
So those sweeps run once, in ``make studies-data`` (``python -m
formation_lib.studies.precomputed``), and the notebooks load their results from
``formation_lib/studies/data/<name>.npz``.

Each file records a *digest* of what it came from: its parameters, the source text of every
module that can change its numbers (the kernel and laws, the simulator, the scenario
schema, the scenario files, the Monte Carlo and tuning modules) and the source of the
functions below that compute it. :func:`stale` recomputes
the digests, which costs nothing compared with recomputing the data, and a unit test fails
when a file no longer matches its code: rerun ``make studies-data``.

Examples
--------
>>> from formation_lib.studies import precomputed
>>> sorted(precomputed.STUDIES)
['ch5-2-levels', 'ch5-2-monte-carlo', 'ch5-4-tuning']
>>> mcr = precomputed.monte_carlo("ch5-2-monte-carlo")
>>> mcr.n_runs, mcr.followers
(150, ('ISM', 'PID', 'BS'))
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from . import montecarlo as mc
from . import tuning as tu

__all__ = ["STUDIES", "DATA_DIR", "Study", "digest", "stale", "load", "compute",
           "monte_carlo", "monte_carlo_levels", "tuning_study", "TuningStudy",
           "UNCERTAINTY", "CONTROLLER_KIND", "scaled_uncertainty"]

DATA_DIR = Path(__file__).resolve().parent / "data"
_PACKAGE = Path(__file__).resolve().parent.parent

#: Source files whose text enters every digest (relative to the package): everything that
#: can change a simulated number.
CODE_FILES = ("_laws.py", "_kernel.py", "_batch_kernel.py", "_vecmath.py", "simulator.py",
              "scenario.py",
              "controllers.py", "motions.py", "realism.py", "metrics.py", "kinematics.py",
              "geometry.py", "errors.py", "studies/montecarlo.py", "studies/tuning.py")

#: The uncertainty of chapter 5's Monte Carlo comparisons (section 5.2).
UNCERTAINTY = mc.Uncertainty(position_spread=0.3, heading_spread=0.3, c_model_spread=0.2,
                             v_bias_spread=0.1, omega_bias_spread=0.2,
                             noise_position_std=0.005, noise_heading_std=0.005)

#: Controller kind (scenario file, :data:`tuning.THESIS_GAINS`) of each follower name.
CONTROLLER_KIND = {"ISM": "ism", "PID": "pid", "BS": "backstepping"}


@dataclass(frozen=True)
class Study:
    """A precomputed sweep: its parameters and the function that computes its arrays."""

    name: str
    params: Mapping[str, Any]
    compute: Callable[[Mapping[str, Any]], dict[str, np.ndarray]]


# --------------------------------------------------------------------------- sweeps


def _base(dt: float = 0.002):
    from ..scenario import load_scenario

    return load_scenario("analysis-fixed").replace(dt=dt)


def scaled_uncertainty(u: mc.Uncertainty, factor: float) -> mc.Uncertainty:
    """Every spread, amplitude and noise level of ``u`` times ``factor`` (>= 0).

    The relative ``c_model`` spread is capped at 0.9 (``c_model`` stays > 0); the
    disturbance's frequency range is kept.
    """
    f = float(factor)
    if not f >= 0:
        raise ParameterError(f"factor must be >= 0, got {factor!r}")
    out = {k: (v if k == "frequency" else f * v) for k, v in asdict(u).items()}
    out["c_model_spread"] = min(0.9, out["c_model_spread"])
    return mc.Uncertainty(**out)


def _mc_arrays(res: mc.MonteCarloResult, prefix: str = "") -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for n in res.followers:
        for k, v in res.metrics[n].items():
            out[f"{prefix}metric/{n}/{k}"] = np.asarray(v)
        out[f"{prefix}ok/{n}"] = np.asarray(res.ok[n])
        out[f"{prefix}messages/{n}"] = np.asarray(res.messages[n], dtype=str)
    for k, v in res.draws.items():
        out[f"{prefix}draw/{k}"] = np.asarray(v)
    out[f"{prefix}followers"] = np.asarray(res.followers, dtype=str)
    out[f"{prefix}seed"] = np.asarray(res.seed)
    out[f"{prefix}n_runs"] = np.asarray(res.n_runs)
    return out


def _mc_from(arrays: Mapping[str, np.ndarray], prefix: str = "") -> mc.MonteCarloResult:
    followers = tuple(str(n) for n in arrays[f"{prefix}followers"])
    metrics: dict[str, dict[str, np.ndarray]] = {n: {} for n in followers}
    draws: dict[str, np.ndarray] = {}
    for key, v in arrays.items():
        if not key.startswith(prefix):
            continue
        parts = key[len(prefix):].split("/")
        if parts[0] == "metric":
            metrics[parts[1]][parts[2]] = v
        elif parts[0] == "draw":
            draws[parts[1]] = v
    ok = {n: arrays[f"{prefix}ok/{n}"].astype(bool) for n in followers}
    messages = {n: tuple(str(m) for m in arrays[f"{prefix}messages/{n}"]) for n in followers}
    return mc.MonteCarloResult(followers, metrics, ok, messages, draws,
                               int(arrays[f"{prefix}seed"]), int(arrays[f"{prefix}n_runs"]))


def _run_mc(base, params: Mapping[str, Any], uncertainty: mc.Uncertainty, n_runs: int,
            seed: int) -> mc.MonteCarloResult:
    band = {k: params[k] for k in ("tol", "mode") if k in params}
    return mc.run_monte_carlo(base, uncertainty, n_runs, seed=seed,
                              extra=mc.robot_profile(rate=params["rate"]),
                              record_every=params["record_every"], **band)


def _compute_monte_carlo(params: Mapping[str, Any]) -> dict[str, np.ndarray]:
    res = _run_mc(_base(params["dt"]), params, UNCERTAINTY, params["n_runs"], params["seed"])
    return _mc_arrays(res)


def _compute_levels(params: Mapping[str, Any]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {"levels": np.asarray(params["levels"], dtype=float)}
    for j, s in enumerate(params["levels"]):
        res = _run_mc(_base(params["dt"]), params, scaled_uncertainty(UNCERTAINTY, s),
                      params["n_runs"], params["seed"])
        out.update(_mc_arrays(res, prefix=f"level{j}/"))
    return out


def _problems(params: Mapping[str, Any]) -> dict[str, tu.TuningProblem]:
    base = _base(params["dt"]).replace(**mc.robot_profile(rate=params["rate"]))
    return {n: tu.TuningProblem(base, n, effort=params["effort"]) for n in CONTROLLER_KIND}


def _compute_tuning(params: Mapping[str, Any]) -> dict[str, np.ndarray]:
    problems = _problems(params)
    out: dict[str, np.ndarray] = {"weights": np.asarray(params["weights"], dtype=float)}
    smooth = {}
    for n, p in problems.items():
        sw = tu.pareto_sweep(p, params["weights"], maxiter=params["maxiter"],
                             popsize=params["popsize"], seed=params["seed"],
                             x0=tu.THESIS_GAINS[CONTROLLER_KIND[n]])
        for key in ("gains", "itae", "effort", "front"):
            out[f"sweep/{n}/{key}"] = np.asarray(getattr(sw, key))
        for j, o in enumerate(sw.optima):
            pre = f"optimum/{n}/{j}/"
            out[pre + "gain_names"] = np.asarray(list(o.gains), dtype=str)
            out[pre + "gain_values"] = np.asarray(list(o.gains.values()), dtype=float)
            out[pre + "scores"] = np.asarray([o.cost, o.itae, o.effort, o.nfev], dtype=float)
            for key in ("history_gains", "history_itae", "history_effort", "history_ok"):
                out[pre + key] = np.asarray(getattr(o, key))
        smooth[n] = sw.optima[params["robust_weight_index"]].gains
    plain = _base(params["dt"])
    tuned = plain
    for n in CONTROLLER_KIND:
        tuned = tuned.with_follower(n, controller=problems[n].controller(smooth[n]))
    for label, sc in (("thesis", plain), ("tuned", tuned)):
        res = _run_mc(sc, params, UNCERTAINTY, params["n_mc"], params["mc_seed"])
        out.update(_mc_arrays(res, prefix=f"mc-{label}/"))
    return out


#: Functions every study's computation goes through (their source enters each digest).
_HELPERS = (_base, scaled_uncertainty, _mc_arrays, _run_mc, _problems)

STUDIES: dict[str, Study] = {
    s.name: s for s in (
        Study("ch5-2-monte-carlo",
              {"scenario": "analysis-fixed", "dt": 0.002, "n_runs": 150, "seed": 2024,
               "rate": 50.0, "record_every": 5, "tol": 0.02, "mode": "absolute",
               "uncertainty": asdict(UNCERTAINTY)},
              _compute_monte_carlo),
        Study("ch5-2-levels",
              {"scenario": "analysis-fixed", "dt": 0.002, "n_runs": 30, "seed": 7,
               "levels": [0.5, 1.0, 2.0], "rate": 50.0, "record_every": 5, "tol": 0.02,
               "mode": "absolute", "uncertainty": asdict(UNCERTAINTY)},
              _compute_levels),
        Study("ch5-4-tuning",
              {"scenario": "analysis-fixed", "dt": 0.002, "rate": 50.0,
               "effort": "wheel_variation", "weights": [0.0, 0.05], "maxiter": 5,
               "popsize": 5, "seed": 1, "robust_weight_index": 1, "n_mc": 40,
               "mc_seed": 2024, "record_every": 5, "uncertainty": asdict(UNCERTAINTY)},
              _compute_tuning),
    )
}


# --------------------------------------------------------------------------- files


def _study(name: str) -> Study:
    if name not in STUDIES:
        raise ParameterError(f"study must be one of {', '.join(STUDIES)}, got {name!r}")
    return STUDIES[name]


def digest(name: str) -> str:
    """SHA-256 of a study's parameters and of the code and scenario files it depends on."""
    study = _study(name)
    h = hashlib.sha256()
    h.update(name.encode())
    h.update(json.dumps(study.params, sort_keys=True).encode())
    import inspect

    for func in (study.compute, *_HELPERS):
        h.update(inspect.getsource(func).encode())
    files = [_PACKAGE / f for f in CODE_FILES]
    files += sorted((_PACKAGE / "scenarios").glob("*.toml"))
    for path in files:
        h.update(path.relative_to(_PACKAGE).as_posix().encode())
        h.update(path.read_bytes().replace(b"\r\n", b"\n"))
    return h.hexdigest()


def _path(name: str) -> Path:
    return DATA_DIR / f"{name}.npz"


def _meta(name: str) -> dict[str, Any]:
    with np.load(_path(name), allow_pickle=False) as f:
        return json.loads(str(f["__meta__"]))


def stale(names: Sequence[str] | None = None) -> list[str]:
    """The studies whose file is missing or was computed from other code or parameters."""
    out = []
    for name in names or list(STUDIES):
        if not _path(name).is_file() or _meta(name).get("digest") != digest(name):
            out.append(name)
    return out


def load(name: str) -> dict[str, np.ndarray]:
    """The arrays of a precomputed study (see :data:`STUDIES`)."""
    _study(name)
    path = _path(name)
    if not path.is_file():
        raise FileNotFoundError(f"{path.name} is missing: run `make studies-data`")
    with np.load(path, allow_pickle=False) as f:
        return {k: f[k] for k in f.files if k != "__meta__"}


def compute(name: str) -> Path:
    """Run a study and write its file (with its digest and parameters); returns the path."""
    study = _study(name)
    arrays = study.compute(study.params)
    meta = {"name": name, "digest": digest(name), "params": study.params}
    DATA_DIR.mkdir(exist_ok=True)
    path = _path(name)
    np.savez_compressed(path, __meta__=np.asarray(json.dumps(meta, sort_keys=True)), **arrays)
    return path


# --------------------------------------------------------------------------- typed views


def monte_carlo(name: str = "ch5-2-monte-carlo") -> mc.MonteCarloResult:
    """A precomputed Monte Carlo comparison (without its scenarios)."""
    return _mc_from(load(name))


def monte_carlo_levels(name: str = "ch5-2-levels") -> dict[float, mc.MonteCarloResult]:
    """``{spread factor: MonteCarloResult}`` of the uncertainty-level study."""
    arrays = load(name)
    return {float(s): _mc_from(arrays, prefix=f"level{j}/")
            for j, s in enumerate(arrays["levels"])}


@dataclass(frozen=True)
class TuningStudy:
    """The precomputed tuning of section 5.4.

    Attributes
    ----------
    problems : dict
        ``{follower: TuningProblem}`` (4.5.1 run, ``ROBOT_LIMITS``, 50 Hz).
    sweeps : dict
        ``{follower: ParetoSweep}`` for the effort weights of the study.
    monte_carlo : dict
        ``{"thesis" | "tuned": MonteCarloResult}``: the thesis' gains and the gains tuned
        with the penalty, under the uncertainty of section 5.2.
    params : dict
        The study's parameters.
    """

    problems: dict[str, tu.TuningProblem]
    sweeps: dict[str, tu.ParetoSweep]
    monte_carlo: dict[str, mc.MonteCarloResult]
    params: dict[str, Any]


def tuning_study(name: str = "ch5-4-tuning") -> TuningStudy:
    """The precomputed tuning study: Pareto sweeps and the Monte Carlo check."""
    arrays = load(name)
    params = dict(_study(name).params)
    problems = _problems(params)
    sweeps = {}
    for n in CONTROLLER_KIND:
        optima = []
        for j, w in enumerate(arrays["weights"]):
            pre = f"optimum/{n}/{j}/"
            names = [str(k) for k in arrays[pre + "gain_names"]]
            cost, itae, effort, nfev = arrays[pre + "scores"]
            optima.append(tu.TuningResult(
                dict(zip(names, (float(v) for v in arrays[pre + "gain_values"]))),
                float(cost), float(itae), float(effort), int(nfev),
                arrays[pre + "history_gains"], arrays[pre + "history_itae"],
                arrays[pre + "history_effort"], arrays[pre + "history_ok"].astype(bool),
                float(w)))
        pre = f"sweep/{n}/"
        sweeps[n] = tu.ParetoSweep(tuple(float(w) for w in arrays["weights"]), tuple(optima),
                                   arrays[pre + "gains"], arrays[pre + "itae"],
                                   arrays[pre + "effort"], arrays[pre + "front"].astype(bool))
    mcs = {label: _mc_from(arrays, prefix=f"mc-{label}/") for label in ("thesis", "tuned")}
    return TuningStudy(problems, sweeps, mcs, params)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m formation_lib.studies.precomputed [--check] [names]``."""
    parser = argparse.ArgumentParser(description="Compute chapter 5's precomputed sweeps.")
    parser.add_argument("names", nargs="*", help=f"studies (default: all of {list(STUDIES)})")
    parser.add_argument("--check", action="store_true",
                        help="only report stale files (exit 1 if any)")
    parser.add_argument("--force", action="store_true", help="recompute up-to-date files too")
    args = parser.parse_args(argv)
    names = args.names or list(STUDIES)
    old = stale(names)
    if args.check:
        for n in old:
            print(f"stale: {n} (run `make studies-data`)")
        return 1 if old else 0
    import time

    for n in names:
        if n not in old and not args.force:
            print(f"{n}: up to date")
            continue
        t0 = time.perf_counter()
        path = compute(n)
        print(f"{n}: wrote {path.name} ({path.stat().st_size / 1024:.0f} kB) in "
              f"{time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
