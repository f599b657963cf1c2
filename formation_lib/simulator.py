"""Simulate a formation: every robot and controller state integrated together.

The closed loop (all poses plus all controller states) is integrated with the
classical fourth-order Runge-Kutta method at the scenario's fixed step ``dt``
by a compiled kernel; the followers' inputs are recomputed at every stage, so
this is the continuous-time closed loop. With ``[sampling] rate`` set, the
followers' controllers run only at that rate and their inputs are held
(zero-order hold) in between, while the robots still move continuously.

A run stops with :class:`~formation_lib.errors.SimulationDiverged` (when, which
robot, why) as soon as a state or input is non-finite, a separation falls below
``sigma_min``, or a robot passes the divergence bounds: position
``|x|, |y| <= 1e6`` m, speed ``|v| <= 1e3`` m/s, turn rate ``|omega| <= 1e6``
rad/s (``_kernel.STATE_BOUND``, ``SPEED_BOUND``, ``TURN_RATE_BOUND``; the
built-in runs stay below 2e2 m/s and 2e3 rad/s).

The recorded histories need about ``n_rec (1 + 19 R) 8`` bytes for ``n_rec``
samples of ``R`` robots; a run whose outputs would exceed
:data:`MAX_OUTPUT_BYTES` (override: the ``memory_limit`` argument) is refused
before anything is allocated.

Accuracy is checked in the tests: results converge at fourth order as ``dt``
shrinks and agree with :func:`scipy.integrate.solve_ivp` (see
:func:`solve_ivp_reference`).
"""

from __future__ import annotations

import csv
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from . import _batch_kernel as _BK
from . import _kernel as K
from . import user_laws
from ._checks import topological
from ._interrupt import run_sliced as _run_kernel
from ._io import atomic_write, check_output_path
from ._stacking import stack_members
from .errors import (
    ParameterError,
    ResolutionWarning,
    ScenarioError,
    SimulationDiverged,
    check_positive,
)
from .resolution import unresolved_message
from .scenario import LEADER_NAME, Scenario, load_scenario
from .signals import RobotSignals

__all__ = ["SimulationResult", "BatchResult", "simulate", "simulate_batch",
           "solve_ivp_reference", "Formation", "MAX_OUTPUT_BYTES", "output_bytes"]

#: Largest memory (bytes) the recorded histories of one call may take; override with the
#: ``memory_limit`` argument of :func:`simulate` and :func:`simulate_batch`.
MAX_OUTPUT_BYTES = 2 * 1024 ** 3
#: Values recorded per robot and sample: pose 3, input 2, signals, internals, states.
_PER_ROBOT = 3 + 2 + K.N_SIG + K.N_AUX + K.N_CTRL


@dataclass(frozen=True)
class Formation:
    """A scenario flattened into kernel arrays (robots in topological order)."""

    names: tuple[str, ...]
    parent: np.ndarray
    kind: np.ndarray
    params: np.ndarray
    sigma_d: np.ndarray
    phi_d: np.ndarray
    c: np.ndarray
    poses: np.ndarray
    segments: np.ndarray
    controllers: tuple
    ext: np.ndarray
    obstacles: np.ndarray
    n_obstacles: int
    noise: np.ndarray
    delay_samples: int

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> Formation:
        order = topological(scenario.followers)
        names = (LEADER_NAME,) + tuple(f.name for f in order)
        index = {n: i for i, n in enumerate(names)}
        n = len(names)
        parent = np.full(n, -1, dtype=np.int64)
        kind = np.zeros(n, dtype=np.int64)
        params = np.zeros((n, K.N_PARAMS))
        sigma_d = np.zeros(n)
        phi_d = np.zeros(n)
        c = np.full(n, scenario.c)
        poses = np.zeros((n, 3))
        segments = scenario.leader.motion.segments()
        if len(segments) == 0:
            segments = np.zeros((1, 3))
        params[0] = scenario.leader.motion.params(0)
        poses[0] = scenario.leader.pose
        for i, f in enumerate(order, start=1):
            parent[i] = index[f.leader]
            kind[i] = f.controller.kind_code
            params[i] = f.controller.params()
            sigma_d[i] = f.sigma_d
            phi_d[i] = f.phi_d
            if f.c is not None:
                c[i] = f.c
            poses[i] = f.pose
        ext = K.default_ext(c)
        for i, f in enumerate(order, start=1):
            if f.c_model is not None:
                ext[i, K.X_CMODEL] = f.c_model
            for table in (f.limits, f.disturbance, f.safety):
                if table is not None:
                    table.fill_ext(ext[i])
        obstacles = np.zeros((max(1, len(scenario.obstacles)), 3))
        for m, o in enumerate(scenario.obstacles):
            obstacles[m] = (o.center[0], o.center[1], o.radius)
        delay = 0
        noise = np.zeros((0, n, 3))
        if scenario.sampling_rate is not None:
            delay = int(round(scenario.sampling_delay * scenario.sampling_rate))
            if scenario.noise is not None:
                n_samples = int(scenario.duration * scenario.sampling_rate) + 2
                noise = scenario.noise.draw(n_samples, n)
        return cls(names, parent, kind, params, sigma_d, phi_d, c, poses, segments,
                   (None,) + tuple(f.controller for f in order), ext, obstacles,
                   len(scenario.obstacles), noise, delay)


@dataclass(frozen=True)
class SimulationResult:
    """Time histories of one run.

    Attributes
    ----------
    scenario : Scenario
    t : ndarray, shape (N,)
        Recorded times (s).
    robots : tuple of str
        Robot names, ``"leader"`` first, then followers in topological order.
    poses : ndarray, shape (N, R, 3)
        ``(x, y, theta)`` of each robot; ``theta`` wrapped to [-pi, pi).
    inputs : ndarray, shape (N, R, 2)
        ``(v, omega)`` applied by each robot.
    followers : tuple of str
        ``robots[1:]``.
    sigma, phi : ndarray, shape (N, F)
        Separation (m) and bearing (rad) of each follower to its leader.
    e_sigma, e_phi : ndarray, shape (N, F)
        ``sigma_d - sigma`` and ``wrap(phi_d - phi)``.
    internals_raw : ndarray, shape (N, F, 4)
        Controller internals, named by each controller's ``internal_names``.
    controller_states : ndarray, shape (N, F, 4)
        Controller internal states (integrals, filter states, reference heading).
    min_distance : ndarray, shape (N, F)
        Distance (m) from each follower's front point to the nearest other robot's.
    filter_active : ndarray of bool, shape (N, F)
        Whether the safety filter changed the follower's input.
    """

    scenario: Scenario
    t: np.ndarray
    robots: tuple[str, ...]
    poses: np.ndarray
    inputs: np.ndarray
    sigma: np.ndarray
    phi: np.ndarray
    e_sigma: np.ndarray
    e_phi: np.ndarray
    internals_raw: np.ndarray
    controller_states: np.ndarray
    formation: Formation = field(repr=False)
    min_distance: np.ndarray | None = None
    filter_active: np.ndarray | None = None

    @property
    def followers(self) -> tuple[str, ...]:
        return self.robots[1:]

    def index(self, robot: str) -> int:
        """Index of ``robot`` in :attr:`robots`."""
        try:
            return self.robots.index(robot)
        except ValueError:
            raise ScenarioError(f"no robot named {robot!r}; robots: "
                                f"{', '.join(self.robots)}") from None

    def __getitem__(self, robot: str) -> RobotSignals:
        """The named signals of one robot: ``result["BS"].e_sigma``, ``result["leader"].v``.

        See :class:`~formation_lib.signals.RobotSignals` for every name and unit.
        """
        if not isinstance(robot, str):
            raise TypeError(f"index a result by robot name (one of {', '.join(self.robots)}), "
                            f"got {robot!r}")
        return RobotSignals(self, robot)

    def __iter__(self):
        raise TypeError("a SimulationResult is indexed by robot name; iterate over "
                        "result.robots or result.followers")

    def __contains__(self, robot: object) -> bool:
        return robot in self.robots

    def plot(self, layout: str = "paths", caption: str | None = None, **kwargs):
        """Draw one of the book's standard layouts and return the figure.

        Parameters
        ----------
        layout : {"paths", "velocities", "errors"}
            Paths with robot glyphs; linear and angular velocities; separation and
            bearing errors (the three layouts of the thesis' figures).
        caption : str, optional
            Figure title.
        **kwargs
            Passed to :func:`formation_lib.plotting.plot_paths`, ``plot_velocities`` or
            ``plot_errors`` (for example ``robots=[...]`` or ``followers=[...]``).
        """
        from . import plotting

        drawers = {"paths": plotting.figure_paths, "velocities": plotting.figure_velocities,
                   "errors": plotting.figure_errors}
        if not isinstance(layout, str) or layout not in drawers:  # a list: unhashable
            raise ParameterError(f"layout must be one of {tuple(drawers)}, got {layout!r}")
        return drawers[layout](self, caption=caption, **kwargs)

    def to_pandas(self):
        """The run as a long-format ``pandas.DataFrame`` (one row per time and robot).

        Columns ``t, robot, x, y, theta, v, omega, sigma, phi, e_sigma, e_phi`` (NaN
        in the follower columns for the root leader). Needs pandas, which the book
        does not depend on.
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("to_pandas() needs pandas (pip install pandas)") from None
        n, r = self.poses.shape[:2]
        cols: dict[str, np.ndarray] = {
            "t": np.repeat(self.t, r), "robot": np.tile(np.array(self.robots, dtype=object), n),
            "x": self.poses[:, :, 0].ravel(), "y": self.poses[:, :, 1].ravel(),
            "theta": self.poses[:, :, 2].ravel(), "v": self.inputs[:, :, 0].ravel(),
            "omega": self.inputs[:, :, 1].ravel()}
        for name in ("sigma", "phi", "e_sigma", "e_phi"):
            full = np.full((n, r), np.nan)
            full[:, 1:] = getattr(self, name)
            cols[name] = full.ravel()
        return pd.DataFrame(cols)

    def to_csv(self, path) -> None:
        """Write the long-format CSV ``t,robot,x,y,theta,v,omega,sigma,phi``.

        The file is written to a temporary file and moved into place when complete:
        an existing file is never left truncated.
        """
        check_output_path(path, "path")  # a missing folder named, not its temporary file
        atomic_write(path, self.write_csv)

    def write_csv(self, fh) -> None:
        """Write the long-format CSV to an open text file (RFC 4180, via :mod:`csv`)."""
        out = csv.writer(fh, lineterminator="\n")
        out.writerow(("t", "robot", "x", "y", "theta", "v", "omega", "sigma", "phi"))
        n, r = self.poses.shape[:2]
        for k in range(n):
            t = f"{self.t[k]:.10g}"
            for i in range(r):
                x, y, th = self.poses[k, i]
                v, w = self.inputs[k, i]
                if i == 0:
                    tail = ("", "")
                else:
                    tail = (f"{self.sigma[k, i - 1]:.10g}", f"{self.phi[k, i - 1]:.10g}")
                out.writerow((t, self.robots[i], f"{x:.10g}", f"{y:.10g}", f"{th:.10g}",
                              f"{v:.10g}", f"{w:.10g}", *tail))


@dataclass(frozen=True)
class BatchResult:
    """Histories of ``B`` runs of one formation topology.

    Arrays carry a leading batch axis; see :class:`SimulationResult` for the
    rest. ``status[b]`` is 0 for a completed run; for a stopped run,
    ``messages[b]`` says when, which robot and why, and its arrays hold the
    valid part up to ``n_valid[b]`` samples (the rest is NaN).
    """

    scenarios: tuple[Scenario, ...]
    t: np.ndarray
    robots: tuple[str, ...]
    poses: np.ndarray
    inputs: np.ndarray
    sigma: np.ndarray
    phi: np.ndarray
    e_sigma: np.ndarray
    e_phi: np.ndarray
    internals_raw: np.ndarray
    controller_states: np.ndarray
    status: np.ndarray
    n_valid: np.ndarray
    messages: tuple[str, ...]
    min_distance: np.ndarray | None = None
    filter_active: np.ndarray | None = None

    @property
    def followers(self) -> tuple[str, ...]:
        return self.robots[1:]

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of runs that completed."""
        return self.status == K.OK

    def result(self, b: int) -> SimulationResult:
        """Member ``b`` (``-B`` to ``B - 1``) as a :class:`SimulationResult` (valid part only)."""
        count = len(self.scenarios)
        if isinstance(b, bool) or not isinstance(b, (int, np.integer)) or not -count <= b < count:
            raise ParameterError(f"b must be an integer from {-count} to {count - 1} (the "
                                 f"batch has {count} runs), got {b!r}")
        n = int(self.n_valid[b])
        return SimulationResult(self.scenarios[b], self.t[:n], self.robots, self.poses[b, :n],
                                self.inputs[b, :n], self.sigma[b, :n], self.phi[b, :n],
                                self.e_sigma[b, :n], self.e_phi[b, :n],
                                self.internals_raw[b, :n], self.controller_states[b, :n],
                                Formation.from_scenario(self.scenarios[b]),
                                None if self.min_distance is None else self.min_distance[b, :n],
                                None if self.filter_active is None else self.filter_active[b, :n])


_REASONS = {
    K.NON_FINITE: "its state or input became non-finite (NaN or infinity)",
    K.SINGULAR: "its separation fell below sigma_min, where F^-1 loses rank and the "
                "bearing is undefined",
    K.UNBOUNDED: f"its position left the box |x|, |y| <= {K.STATE_BOUND:g} m (diverged)",
    K.TOO_FAST: f"its speed exceeded |v| <= {K.SPEED_BOUND:g} m/s (diverged)",
    K.TOO_FAST_TURN: f"its turn rate exceeded |omega| <= {K.TURN_RATE_BOUND:g} rad/s "
                     f"(diverged)",
}


def _members(scenarios: Sequence[Scenario]):
    """The first member's :class:`Formation` and the batch's stacked kernel arrays
    ``(X0, P, SD, PD, C, EXT, NOISE)``, checked to share one structure
    (:func:`formation_lib._stacking.stack_members`)."""
    return stack_members(scenarios, Formation.from_scenario)


def output_bytes(n_runs: int, n_robots: int, n_steps: int, record_every: int) -> int:
    """Bytes the recorded histories of ``n_runs`` runs take (``n_rec (1 + 19 R) 8`` each).

    Parameters
    ----------
    n_runs : int
        Number of runs (a count).
    n_robots : int
        Robots per run (a count).
    n_steps : int
        Integration steps per run (a count).
    record_every : int
        Steps per recorded sample (a count).
    """
    n_rec = n_steps // record_every + 1
    return n_runs * n_rec * (1 + _PER_ROBOT * n_robots) * 8


def _record_every(value, scenario: Scenario) -> int:
    if value is None:
        return scenario.record_every
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ScenarioError(f"record_every must be an integer >= 1, got {value!r}")
    if value > scenario.n_steps:
        raise ScenarioError(f"record_every must be <= the number of steps ({scenario.n_steps} "
                            f"= duration / dt), got {value!r}: a single sample would make "
                            f"every error index 0")
    return int(value)


def _noise_bytes(scenarios: Sequence[Scenario], n_robots: int) -> int:
    """Bytes of the noise arrays :class:`Formation` draws, and their stacked copy."""
    total = 0
    for s in scenarios:
        if s.noise is not None and s.sampling_rate is not None:
            total += (int(s.duration * s.sampling_rate) + 2) * n_robots * 3 * 8
    return 2 * total


def _check_memory(scenarios: Sequence[Scenario], rec_every: int, memory_limit) -> None:
    if memory_limit is None:
        memory_limit = MAX_OUTPUT_BYTES
    if isinstance(memory_limit, (np.integer, np.floating)):  # a number of bytes all the same
        memory_limit = memory_limit.item()
    if isinstance(memory_limit, bool) or not isinstance(memory_limit, (int, float)) \
            or not memory_limit > 0:
        raise ScenarioError(f"memory_limit must be a number of bytes > 0, got {memory_limit!r}")
    s0 = scenarios[0]
    n_robots = len(s0.followers) + 1
    need = output_bytes(len(scenarios), n_robots, s0.n_steps, rec_every)
    noise = _noise_bytes(scenarios, n_robots)
    if noise and need + noise > memory_limit:
        raise ScenarioError(
            f"the measurement noise would need {noise / 2 ** 20:.4g} MiB and the recorded "
            f"outputs {need / 2 ** 20:.4g} MiB, over the limit of "
            f"{memory_limit / 2 ** 20:.4g} MiB (memory_limit): noise is drawn once per "
            f"control sample (duration {s0.duration:g} s x sampling.rate "
            f"{s0.sampling_rate:g} Hz) for {n_robots} robots; lower sampling.rate, shorten "
            f"the run, or pass a larger memory_limit")
    if need > memory_limit:
        runs = f"{len(scenarios)} runs x " if len(scenarios) > 1 else ""
        raise ScenarioError(
            f"the recorded outputs would need {need / 2 ** 20:.4g} MiB, over the limit of "
            f"{memory_limit / 2 ** 20:.4g} MiB (memory_limit): {runs}duration {s0.duration:g} s "
            f"/ dt {s0.dt:g} s / record_every {rec_every} = "
            f"{s0.n_steps // rec_every + 1} samples of {n_robots} robots; raise record_every "
            f"or dt, shorten the run, or pass a larger memory_limit")


def _stop_messages(scenarios: Sequence[Scenario], names: Sequence[str], status) -> list[str]:
    """Per member: "" for a completed run, else when, which robot and why it stopped."""
    messages = []
    for b, sc in enumerate(scenarios):
        code, step = int(status[b, 0]), int(status[b, 1])
        if code == K.OK:
            messages.append("")
            continue
        messages.append(f"scenario {sc.name!r}: robot {names[int(status[b, 2])]!r} stopped at "
                        f"t = {step * sc.dt:.4g} s: {_REASONS[code]}")
    return messages


def _outputs(B: int, n_rec: int, R: int):
    """The kernels' output arrays, uninitialised (a completed run writes every sample; NaN
    first would write them twice), and status; then :func:`_blank_stopped`.

    The six float arrays are views of one block. glibc's malloc adapts its mmap
    threshold to the largest block freed (and its trim threshold to twice that): six
    blocks of a few MB come from the heap after the first run, but freed together they
    exceed the trim threshold, the heap is handed back to the system, and the next run
    page-faults every page of its outputs again (1,400 faults, a tenth of a 4.5.1 run
    recorded at every step). One block of the same total is reused from the heap by the
    next run of the same size, without faults.
    """
    widths = (3, 2, K.N_SIG, K.N_AUX, K.N_CTRL)
    per_sample = 1 + R * sum(widths)
    block = np.empty(B * n_rec * per_sample)
    T = block[:B * n_rec].reshape(B, n_rec)
    arrays = [T]
    start = B * n_rec
    for w in widths:
        size = B * n_rec * R * w
        arrays.append(block[start:start + size].reshape(B, n_rec, R, w))
        start += size
    return (*arrays, np.zeros((B, 4), dtype=np.int64))


def _blank_stopped(status: np.ndarray, *outputs: np.ndarray) -> None:
    """NaN in every sample from ``status[b, 3]`` on of each member ``b`` that stopped."""
    for b in np.flatnonzero(status[:, 0] != K.OK):
        for out in outputs:
            out[b, int(status[b, 3]):] = np.nan


def _execute(scenarios: Sequence[Scenario], record_every: int | None, parallel: bool,
             memory_limit=None):
    s0 = scenarios[0]
    rec_every = _record_every(record_every, s0)
    _check_memory(scenarios, rec_every, memory_limit)
    f0, X0, P, SD, PD, C, EXT, NOISE = _members(scenarios)
    n_steps = s0.n_steps
    n_rec = n_steps // rec_every + 1
    B, R = X0.shape[:2]
    ctrl_every = 1
    sampled = 0
    if s0.sampling_rate is not None:
        ctrl_every = max(1, int(round(1.0 / (s0.sampling_rate * s0.dt))))
        sampled = 1
    T, Xo, Uo, So, Ao, Co, status = _outputs(B, n_rec, R)
    plain = sampled == 0 and not np.any(EXT[:, :, K.X_SAFE_ON] > 0.5)  # compiles less
    runner = K.run_batch if parallel and B > 1 else K.run_serial_plain if plain else K.run_serial

    def run(b0: int, b1: int) -> None:
        m = slice(b0, b1)
        runner(X0[m], f0.parent, f0.kind, P[m], SD[m], PD[m], C[m], EXT[m], f0.obstacles,
               f0.n_obstacles, NOISE[m], f0.delay_samples, f0.segments, s0.dt, n_steps,
               ctrl_every, sampled, rec_every, s0.sigma_min, T[m], Xo[m], Uo[m], So[m],
               Ao[m], Co[m], status[m])

    _run_kernel(run, B, runner is K.run_batch)
    _blank_stopped(status, T, Xo, Uo, So, Ao, Co)
    t = np.arange(n_rec) * (rec_every * s0.dt)
    messages = _stop_messages(scenarios, f0.names, status)
    return f0, t, Xo, Uo, So, Ao, Co, status, messages


def simulate(scenario: Scenario | str | Mapping, record_every: int | None = None,
             memory_limit: float | None = None) -> SimulationResult:
    """Simulate one scenario.

    Parameters
    ----------
    scenario : Scenario, str or dict
        A scenario, a built-in name, a path to a TOML file, or a dictionary.
    record_every : int, optional
        Record every n-th step (default: the scenario's ``record_every``), an integer
        from 1 to the number of steps.
    memory_limit : float, optional
        Largest size (bytes) of the recorded outputs, default :data:`MAX_OUTPUT_BYTES`.

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationDiverged
        If a state becomes non-finite or unbounded, or a separation falls below
        ``sigma_min``; the exception says when, which robot and why, and
        carries the valid part of the run as ``partial``.
    ScenarioError
        If the scenario or ``record_every`` is invalid, or the outputs would
        exceed ``memory_limit``.

    Warns
    -----
    ResolutionWarning
        If ``dt`` does not resolve an ISM boundary layer
        (:func:`formation_lib.resolution.boundary_layer_resolution`): the run completes,
        but it chatters numerically and its numbers depend on ``dt``.
    """
    scenario = load_scenario(scenario)
    unresolved = unresolved_message(scenario)
    if unresolved is not None:
        warnings.warn(unresolved, ResolutionWarning, stacklevel=2)
    if user_laws.uses_function_laws(scenario):
        return _simulate_function_laws(scenario, record_every, memory_limit)
    form, t, Xo, Uo, So, Ao, Co, status, messages = _execute([scenario], record_every, False,
                                                             memory_limit)
    n = int(status[0, 3]) if status[0, 0] != K.OK else len(t)
    result = SimulationResult(scenario, t[:n], form.names, Xo[0, :n], Uo[0, :n],
                              So[0, :n, 1:, 0], So[0, :n, 1:, 1], So[0, :n, 1:, 2],
                              So[0, :n, 1:, 3], Ao[0, :n, 1:], Co[0, :n, 1:], form,
                              So[0, :n, 1:, 4], So[0, :n, 1:, 5] > 0.5)
    if status[0, 0] != K.OK:
        code = int(status[0, 0])
        raise SimulationDiverged(messages[0], time=int(status[0, 1]) * scenario.dt,
                                 robot=form.names[int(status[0, 2])], reason=_REASONS[code],
                                 partial=result)
    return result


def _simulate_function_laws(scenario: Scenario, record_every: int | None,
                            memory_limit=None) -> SimulationResult:
    """:func:`simulate` for a scenario with user-written laws (:mod:`formation_lib.user_laws`)."""
    user_laws.check_supported(scenario)
    rec_every = _record_every(record_every, scenario)
    _check_memory([scenario], rec_every, memory_limit)
    form = Formation.from_scenario(scenario)
    n_rec = scenario.n_steps // rec_every + 1
    T, Xo, Uo, So, Ao, Co, status = user_laws.integrate(form, scenario, rec_every, n_rec)
    code = int(status[0])
    n = int(status[3]) if code != K.OK else n_rec
    t = np.arange(n_rec) * (rec_every * scenario.dt)
    result = SimulationResult(scenario, t[:n], form.names, Xo[:n], Uo[:n], So[:n, 1:, 0],
                              So[:n, 1:, 1], So[:n, 1:, 2], So[:n, 1:, 3], Ao[:n, 1:],
                              Co[:n, 1:], form, So[:n, 1:, 4], So[:n, 1:, 5] > 0.5)
    if code != K.OK:
        robot = form.names[int(status[2])]
        when = int(status[1]) * scenario.dt
        raise SimulationDiverged(f"scenario {scenario.name!r}: robot {robot!r} stopped at "
                                 f"t = {when:.4g} s: {_REASONS[code]}", time=when, robot=robot,
                                 reason=_REASONS[code], partial=result)
    return result


def simulate_batch(scenarios: Sequence[Scenario | str | Mapping],
                   record_every: int | None = None, parallel: bool = True,
                   memory_limit: float | None = None, executor=None,
                   chunk_size: int | None = None) -> BatchResult:
    """Simulate many scenarios of the same topology together (threads over the batch).

    Runs that diverge do not raise; see :attr:`BatchResult.status` and
    :attr:`BatchResult.messages`. ``record_every`` and ``memory_limit`` are as in
    :func:`simulate` (the limit applies to the whole batch).

    A batch with continuous-time control, no safety filter and no obstacles runs in the
    lockstep kernel (:mod:`formation_lib._batch_kernel`, see :func:`_lockstep_plan`);
    any other batch runs one kernel per member. The per-member kernel gives the single
    runs' results bit for bit; the lockstep kernel's differ from them in the last bits,
    which the dynamics amplify: the tests hold every recorded signal of every member to
    its single run within 1e-9 relative. A member whose ISM boundary layer ``dt`` does not
    resolve (:mod:`formation_lib.resolution`, warned as for :func:`simulate`) chatters,
    and its signals move with any last bit, its single run's included: no such bound holds
    for it.

    Parameters
    ----------
    scenarios : sequence of Scenario, str or dict
        The members (scenarios, built-in names, paths or dictionaries), all of one
        topology (the same robots and leaders).
    record_every : int, optional
        Record every n-th step (a count; default: the first scenario's).
    parallel : bool
        Spread the members over the cores (numba threads); ``False`` runs them in turn.
    memory_limit : float, optional
        Largest size (bytes) of the whole batch's recorded outputs, default
        :data:`MAX_OUTPUT_BYTES`.
    executor : concurrent.futures.Executor, optional
        Run the batch as chunks on this executor instead of in this process: a
        ``ProcessPoolExecutor`` (use the ``"spawn"`` start method: numba's threads
        do not survive a fork), ``distributed.Client(...).get_executor()`` for a
        Dask cluster, or Ray's. Each chunk is one :func:`simulate_batch` call in a
        worker, so the scenarios must pickle (a :class:`~formation_lib.FunctionLaw`
        built from a lambda does not). The results are the same numbers as without
        an executor: chunks start at multiples of the lockstep kernel's chunk, so
        every member is stepped in the same position as in process.
    chunk_size : int, optional
        Members per executor task, rounded up to a multiple of the lockstep chunk
        (:data:`formation_lib._batch_kernel.CHUNK`, 256); default: the batch split in
        about 8 tasks.
    """
    scs = tuple(load_scenario(s) for s in scenarios)
    if not scs:
        raise ScenarioError("simulate_batch needs at least one scenario")
    _warn_unresolved(scs)
    if executor is not None:
        return _simulate_on(executor, scs, record_every, parallel, memory_limit, chunk_size)
    if chunk_size is not None:
        raise ParameterError("chunk_size applies only with an executor")
    out = _execute_lockstep(scs, record_every, parallel, memory_limit) if _LOCKSTEP else None
    if out is None:  # a batch the lockstep kernel does not support: one kernel per member
        out = _execute(scs, record_every, parallel, memory_limit)
    f0, t, Xo, Uo, So, Ao, Co, status, messages = out
    n_valid = np.where(status[:, 0] == K.OK, len(t), status[:, 3])
    return BatchResult(scs, t, f0.names, Xo, Uo, So[:, :, 1:, 0], So[:, :, 1:, 1],
                       So[:, :, 1:, 2], So[:, :, 1:, 3], Ao[:, :, 1:], Co[:, :, 1:],
                       status[:, 0].copy(), n_valid, tuple(messages), So[:, :, 1:, 4],
                       So[:, :, 1:, 5] > 0.5)


def _warn_unresolved(scs: Sequence[Scenario]) -> None:
    """One :class:`ResolutionWarning` for the members whose boundary layer ``dt`` misses."""
    found = [(b, m) for b, m in enumerate(map(unresolved_message, scs)) if m is not None]
    if found:
        b, first = found[0]
        warnings.warn(f"{len(found)} of {len(scs)} batch members are not resolved by their "
                      f"dt; the first, member {b}: {first}", ResolutionWarning, stacklevel=3)


def _simulate_on(executor, scs: tuple[Scenario, ...], record_every, parallel: bool,
                 memory_limit, chunk_size) -> BatchResult:
    """:func:`simulate_batch` as chunks on ``executor``, joined in order."""
    from ._batch_kernel import CHUNK

    _check_memory(scs, _record_every(record_every, scs[0]), memory_limit)
    _members(scs)  # one topology, before any task
    if chunk_size is None:
        chunk_size = -(-len(scs) // 8)
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ParameterError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    size = -(-chunk_size // CHUNK) * CHUNK
    futures = [executor.submit(simulate_batch, scs[b:b + size], record_every, parallel,
                               memory_limit)
               for b in range(0, len(scs), size)]
    parts = [f.result() for f in futures]
    first = parts[0]

    def cat(name):
        arrays = [getattr(p, name) for p in parts]
        return None if arrays[0] is None else np.concatenate(arrays)

    return BatchResult(scs, first.t, first.robots, cat("poses"), cat("inputs"), cat("sigma"),
                       cat("phi"), cat("e_sigma"), cat("e_phi"), cat("internals_raw"),
                       cat("controller_states"), cat("status"), cat("n_valid"),
                       tuple(m for p in parts for m in p.messages), cat("min_distance"),
                       cat("filter_active"))


#: Whether :func:`simulate_batch` steps a supported batch in lockstep
#: (:mod:`formation_lib._batch_kernel`); ``False`` forces one kernel per member (benchmarks).
_LOCKSTEP = True


def _lockstep_plan(forms: Sequence[Formation], scenarios: Sequence[Scenario]):
    """Arguments of the lockstep kernel for a batch it supports, else ``None``.

    Supported: continuous-time control (no ``[sampling]``), no safety filter, no
    obstacles, built-in controllers, the same leader motion kind in every member and,
    per robot, the same ISM switching form and PID variant, and no terminal ISM (q < p).
    Returns ``(mode, motion_const, lim_on, dist_on, cm_on)`` (see
    :func:`_batch_kernel.run_lockstep`).
    """
    if scenarios[0].sampling_rate is not None or any(f.n_obstacles for f in forms):
        return None
    return _plan(forms[0], np.stack([f.params for f in forms]), np.stack([f.c for f in forms]),
                 np.stack([f.ext for f in forms]))


def _plan(f0: Formation, P: np.ndarray, C: np.ndarray, E: np.ndarray):
    """:func:`_lockstep_plan` from the stacked arrays of a batch without sampling or
    obstacles (``P`` (B, R, N_PARAMS), ``C`` (B, R), ``E`` (B, R, N_EXT))."""
    if f0.kind[0] != K.KIND_MOTION or not np.all(np.isin(f0.kind[1:], (K.KIND_ISM, K.KIND_PID,
                                                                       K.KIND_BS))):
        return None
    if np.any(E[:, :, K.X_SAFE_ON] > 0.5):
        return None
    motion = P[:, 0, K.P_MOTION_KIND].astype(np.int64)
    if np.any(motion != motion[0]):
        return None
    mode = np.zeros(len(f0.kind), dtype=np.int64)
    for i in range(1, len(f0.kind)):
        if f0.kind[i] == K.KIND_ISM:
            # terminal ISM: a power per member, not vectorised
            if np.any(P[:, i, K.P_ISM_RATIO] != 1.0):
                return None
            form = (np.where(P[:, i, K.P_ISM_EPSILON] > 0.0, _BK.ISM_BOUNDARY, 0)
                    + np.where(P[:, i, K.P_ISM_PRINTED] > 0.5, _BK.ISM_PRINTED, 0))
        elif f0.kind[i] == K.KIND_PID:
            form = P[:, i, K.P_PID_VARIANT].astype(np.int64)
        else:
            continue
        if np.any(form != form[0]):
            return None
        mode[i] = form[0]
    no_limit = K.default_ext(np.zeros(1))[0, K.X_VMAX:K.X_WHEEL_MAX + 1]
    lim_on = int(np.any(E[:, :, K.X_VMAX:K.X_WHEEL_MAX + 1] != no_limit))
    dist_on = int(np.any(E[:, :, K.X_DV_BIAS:K.X_DIST_FREQ + 1] != 0.0))
    cm_on = int(np.any(E[:, :, K.X_CMODEL] != C))
    return mode, int(motion[0] == K.MOTION_CONSTANT), lim_on, dist_on, cm_on


def _leader_shared(X0: np.ndarray, P: np.ndarray, E: np.ndarray) -> int:
    """1 when every member's root leader is the same, bit for bit, else 0.

    The leader's path is a function of its initial pose ``X0[:, 0]``, its motion
    parameters ``P[:, 0]`` and the batch's one table of segments: equal bits there give
    equal bits all along, so the lockstep kernel steps it in one lane of each chunk (see
    :func:`_batch_kernel.run_lockstep`). The bits are compared, not the values: a leader
    starting at ``y = -0.0`` records ``-0.0`` where one at ``0.0`` records ``0.0``. Its
    ``EXT`` row (``E[:, 0]``), which the lockstep kernel does not read, is compared too,
    so that a leader with limits or a disturbance of its own would not be shared by
    mistake.
    """
    lead = np.concatenate([X0[:, 0], P[:, 0], E[:, 0]], axis=1).view(np.uint64)
    return int(np.all(lead == lead[:1]))


def _execute_lockstep(scenarios: Sequence[Scenario], record_every: int | None, parallel: bool,
                      memory_limit=None):
    """:func:`_execute` through the lockstep kernel, or ``None`` for a batch it does not
    support (checked before the outputs are allocated)."""
    s0 = scenarios[0]
    if s0.sampling_rate is not None or any(s.obstacles or user_laws.uses_function_laws(s)
                                           for s in scenarios):
        return None
    rec_every = _record_every(record_every, s0)
    _check_memory(scenarios, rec_every, memory_limit)
    f0, X0, P, SD, PD, C, EXT, _ = _members(scenarios)  # also checks the shared topology
    plan = _plan(f0, P, C, EXT)
    if plan is None:
        return None
    mode, motion_const, lim_on, dist_on, cm_on = plan
    leader_shared = _leader_shared(X0, P, EXT)
    n_steps = s0.n_steps
    n_rec = n_steps // rec_every + 1
    B, R = X0.shape[:2]
    T, Xo, Uo, So, Ao, Co, status = _outputs(B, n_rec, R)
    runner = _BK.run_lockstep if parallel else _BK.run_lockstep_serial

    def run(b0: int, b1: int) -> None:
        m = slice(b0, b1)
        runner(X0[m], f0.parent, f0.kind, mode, P[m], SD[m], PD[m], C[m], EXT[m], f0.segments,
               motion_const, leader_shared, lim_on, dist_on, cm_on, s0.dt, n_steps, rec_every,
               s0.sigma_min, _BK.CHUNK, T[m], Xo[m], Uo[m], So[m], Ao[m], Co[m], status[m])

    _run_kernel(run, B, parallel)
    _blank_stopped(status, T, Xo, Uo, So, Ao, Co)
    t = np.arange(n_rec) * (rec_every * s0.dt)
    messages = _stop_messages(scenarios, f0.names, status)
    return f0, t, Xo, Uo, So, Ao, Co, status, messages


#: Most right-hand-side evaluations :func:`solve_ivp_reference` spends by default.
MAX_IVP_EVALUATIONS = 2_000_000
_IVP_METHODS = ("RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA")  # solve_ivp's names


def solve_ivp_reference(scenario: Scenario | str | Mapping, t_eval=None, rtol: float = 1e-10,
                        atol: float = 1e-12, method: str = "DOP853",
                        max_evaluations: int = MAX_IVP_EVALUATIONS):
    """Integrate the same continuous closed loop with :func:`scipy.integrate.solve_ivp`.

    An independent integrator for the accuracy tests and the benchmark. Returns
    ``(t, poses)`` with poses of shape (len(t), R, 3), headings unwrapped.

    A diverging case cannot hang it: integration stops with
    :class:`SimulationDiverged` when a position leaves ``|x|, |y| <= 1e6`` m, a
    derivative becomes non-finite, or ``max_evaluations`` right-hand-side
    evaluations are spent (an adaptive step shrinking without end).

    Parameters
    ----------
    scenario : Scenario, str or dict
        A scenario, a built-in name, a path to a TOML file, or a dictionary.
    t_eval : array_like, optional
        Times (s) of the output, finite, increasing and within ``[0, duration]``
        (default: 101 evenly spaced times from 0 to ``duration``).
    rtol : float
        Relative tolerance (dimensionless) of :func:`scipy.integrate.solve_ivp`.
    atol : float
        Absolute tolerance (in the state's units: m, rad) of the integrator.
    method : str
        The integrator: ``"DOP853"``, ``"RK45"``, ``"RK23"``, ``"Radau"``, ``"BDF"``,
        ``"LSODA"`` or a :class:`scipy.integrate.OdeSolver` class.
    max_evaluations : int
        Most right-hand-side evaluations allowed (a count).
    """
    from scipy.integrate import OdeSolver, solve_ivp

    scenario = load_scenario(scenario)
    f = Formation.from_scenario(scenario)
    if scenario.sampling_rate is not None:
        raise ScenarioError("solve_ivp_reference integrates the continuous closed loop; "
                            "remove [sampling] from the scenario")
    y0 = K.initial_state(f.poses, f.parent, f.kind, f.params, f.sigma_d, f.phi_d, f.c, f.ext)
    if t_eval is None:
        t_eval = np.linspace(0.0, scenario.duration, 101)
    t_eval = np.atleast_1d(np.asarray(t_eval, dtype=float))
    # a recorded time k (record_every dt) may pass duration by a rounding: it is the end
    slack = 1e-9 * scenario.duration
    if t_eval.ndim != 1 or t_eval.size == 0 or not np.all(np.isfinite(t_eval)) \
            or np.any(np.diff(t_eval) <= 0) or t_eval[0] < 0 \
            or t_eval[-1] > scenario.duration + slack:
        # scipy would drop a NaN time unsaid, and fail on none with an AttributeError
        raise ParameterError(f"t_eval must be finite, increasing times (s) within [0, "
                             f"duration = {scenario.duration:g}], at least one, got "
                             f"{t_eval.tolist()!r}"[:300])
    t_eval = np.minimum(t_eval, scenario.duration)
    for name, tol in (("rtol", rtol), ("atol", atol)):
        check_positive(name, tol)  # a NaN tolerance stopped "robot 'leader' at t = nan s"

    # a count, as record_every and memory_limit: a numpy integer is one
    if isinstance(max_evaluations, bool) \
            or not isinstance(max_evaluations, (int, np.integer)) or max_evaluations < 1:
        raise ParameterError(f"max_evaluations must be an integer >= 1 (a count), got "
                             f"{max_evaluations!r}")
    max_evaluations = int(max_evaluations)
    solver = isinstance(method, type) and issubclass(method, OdeSolver)
    if not (solver or isinstance(method, str) and method in _IVP_METHODS):
        raise ParameterError(f"method must be one of {', '.join(_IVP_METHODS)} (or a scipy "
                             f"OdeSolver class), got {method!r}")
    n_state = 3 + K.N_CTRL
    calls = [0]

    def stop(t, robot: str | None, why: str) -> SimulationDiverged:
        who = "integration" if robot is None else f"robot {robot!r}"  # None: no one robot
        return SimulationDiverged(f"scenario {scenario.name!r}: solve_ivp: {who} stopped at "
                                  f"t = {t:.4g} s: {why}", time=float(t), robot=robot, reason=why)

    def rhs(t, y):
        calls[0] += 1
        if calls[0] > max_evaluations:
            raise stop(t, None, f"{max_evaluations} right-hand-side evaluations spent "
                                f"(max_evaluations): the step size shrank without end, as it "
                                f"does near a divergence")
        # contiguous: Radau and BDF pass columns of their finite-difference Jacobian
        d = K.closed_loop_rhs(t, np.ascontiguousarray(y), f.parent, f.kind, f.params, f.sigma_d,
                              f.phi_d, f.c, f.ext, f.obstacles, f.n_obstacles, f.segments)
        rates = d.reshape(-1, n_state)
        for i in range(rates.shape[0]):  # the kernel's checks, in topological order
            if not np.all(np.isfinite(rates[i])):
                raise stop(t, f.names[i], _REASONS[K.NON_FINITE])
            if np.hypot(rates[i, 0], rates[i, 1]) > K.SPEED_BOUND:
                raise stop(t, f.names[i], _REASONS[K.TOO_FAST])
            if abs(rates[i, 2]) > K.TURN_RATE_BOUND:
                raise stop(t, f.names[i], _REASONS[K.TOO_FAST_TURN])
        return d

    def escaped(t, y):
        xy = y.reshape(-1, n_state)[:, :2]
        return K.STATE_BOUND - np.max(np.abs(xy))

    escaped.terminal = True
    with np.errstate(all="ignore"):
        sol = solve_ivp(rhs, (0.0, scenario.duration), y0, method=method, t_eval=t_eval,
                        rtol=rtol, atol=atol, events=escaped)
    if sol.status == 1:
        y_end = sol.y_events[0][0].reshape(-1, n_state)
        robot = f.names[int(np.argmax(np.max(np.abs(y_end[:, :2]), axis=1)))]
        why = _REASONS[K.UNBOUNDED]
        t_stop = float(sol.t_events[0][0])
        raise SimulationDiverged(f"scenario {scenario.name!r}: robot {robot!r} stopped at "
                                 f"t = {t_stop:.4g} s: {why}", time=t_stop, robot=robot,
                                 reason=why)
    if not sol.success:
        raise SimulationDiverged(f"scenario {scenario.name!r}: solve_ivp: integration failed: "
                                 f"{sol.message}", time=float(sol.t[-1]) if len(sol.t) else 0.0,
                                 robot=None, reason=str(sol.message))
    states = sol.y.T.reshape(len(sol.t), len(f.names), 3 + K.N_CTRL)
    return sol.t, states[:, :, :3]
