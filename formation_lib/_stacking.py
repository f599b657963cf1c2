"""A batch's kernel arrays, stacked without one Formation per member.

:func:`formation_lib.simulate_batch` runs members that share a structure (robots and
leaders, controller kinds, the run's timing, the leader's segments, obstacles): a tuning
or Monte Carlo batch differs only in gains, poses and geometry. :func:`stack_members`
checks the shared part against the first member and writes each member's own values
into the stacked arrays directly, column by column, with the functions
:meth:`~formation_lib.simulator.Formation.from_scenario` uses (``_rules.column_value``
over each class's ``ROW``). This module is an implementation detail.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import fields

import numpy as np

from . import _kernel as K
from ._checks import topological
from ._rules import column_value
from .controllers import _SPEC_KEYS, Controller
from .errors import ScenarioError
from .motions import Motion

__all__ = ["stack_members"]


class _Fields(Mapping):
    """An object's fields by scenario key, for :func:`_rules.column_value`: the mapping
    that ``Controller.params`` and ``Motion.params`` build, read lazily (only the keys a
    column uses)."""

    __slots__ = ("obj", "attrs", "extra")

    def __init__(self, obj, attrs: Mapping[str, str], extra: Mapping[str, object]):
        self.obj, self.attrs, self.extra = obj, attrs, extra

    def __getitem__(self, key: str):
        if key in self.extra:
            return self.extra[key]
        return getattr(self.obj, self.attrs[key])

    def __iter__(self):
        return iter((*self.attrs, *self.extra))

    def __len__(self) -> int:
        return len(self.attrs) + len(self.extra)


def _rows(P: np.ndarray, i: int, objects: Sequence, base: type) -> None:
    """``P[b, i] = objects[b].params()`` for every member ``b``, column by column.

    Members of a tuning or Monte Carlo batch share the class of a robot's controller
    (and of the leader's motion): when it keeps ``base.params``, its ``ROW`` is read
    once per column for all members, through the same :func:`_rules.column_value` (a
    field's column is ``float`` of the field, as there); otherwise each member's own
    ``params()``.
    """
    cls = type(objects[0])
    if cls.params is not base.params or any(type(o) is not cls for o in objects):
        for b, obj in enumerate(objects):
            P[b, i] = obj.params()
        return
    if base is Motion:  # Motion.params: every field (segments_ as segments) and the offset
        attrs = {f.name.rstrip("_"): f.name for f in fields(cls)}
        extra = {"segment_offset": 0}
    else:
        attrs, extra = _SPEC_KEYS[cls.spec_kind], {}
    for column, value in cls.ROW:
        if isinstance(value, str) and value not in extra:
            name = attrs[value]
            P[:, i, column] = [float(getattr(o, name)) for o in objects]
        else:
            P[:, i, column] = [column_value(value, _Fields(o, attrs, extra)) for o in objects]


def stack_members(scenarios: Sequence, formation: Callable):
    """The first member's ``formation(scenarios[0])`` and every member's kernel arrays, stacked
    ``(X0, P, SD, PD, C, EXT, NOISE)``, after checking that the members share what a batch
    shares (robots and leaders, controller kinds, dt, duration and sampling rate, leader
    segments, obstacles and delay); a member that does not is named in the error.

    The arrays equal ``np.stack`` of each member's Formation (the tests hold them bit for
    bit), built without one Formation per member: what members share is computed once,
    what differs (gains, poses, geometry, realism tables) is written into the stacked
    arrays directly.

    Parameters
    ----------
    scenarios : sequence of Scenario
        The batch's members (loaded scenarios).
    formation : callable
        :meth:`formation_lib.simulator.Formation.from_scenario`, called for the first
        member (and for members with sampling or obstacles of their own).

    Returns
    -------
    tuple
        ``(first, X0, P, SD, PD, C, EXT, NOISE)``: the first member's Formation, poses
        (B, R, 3) in m, m, rad, parameter rows (B, R, N_PARAMS), desired separations
        (B, R) in m and bearings (B, R) in rad, front-point offsets (B, R) in m,
        extension rows (B, R, N_EXT) and noise draws (B, N, R, 3).
    """
    s0 = scenarios[0]
    f0 = formation(s0)
    B, n = len(scenarios), len(f0.names)
    layout0 = tuple((f.name, f.leader) for f in s0.followers)
    position = {name: k for k, (name, _) in enumerate(layout0)}
    perm = [position[name] for name in f0.names[1:]]
    topo0 = tuple(layout0[k] for k in perm)
    kinds0 = tuple(int(k) for k in f0.kind[1:])
    run0 = (s0.dt, s0.n_steps, s0.sampling_rate)
    seg0 = f0.segments
    ordered, draws = [], []
    for b, s in enumerate(scenarios):
        fs = s.followers
        if tuple((f.name, f.leader) for f in fs) == layout0:
            order = [fs[k] for k in perm]
        else:  # another file order may still give the same tree in topological order
            order = topological(fs)
            if tuple((f.name, f.leader) for f in order) != topo0:
                raise ScenarioError(f"simulate_batch: every scenario must have the same robots "
                                    f"and leaders (member {b}, {s.name!r}, differs from "
                                    f"member 0)")
        if tuple(f.controller.kind_code for f in order) != kinds0:
            raise ScenarioError(f"simulate_batch: every scenario must use the same controller "
                                f"kinds (member {b}, {s.name!r}, differs from member 0)")
        if (s.dt, s.n_steps, s.sampling_rate) != run0:
            raise ScenarioError(f"simulate_batch: every scenario must share dt, duration and "
                                f"sampling rate (member {b}, {s.name!r}: dt {s.dt:g} s, "
                                f"{s.n_steps} steps, member 0: dt {s0.dt:g} s, "
                                f"{s0.n_steps} steps)")
        seg = s.leader.motion.segments() if b else seg0
        seg = seg if len(seg) else np.zeros((1, 3))
        if seg is not seg0 and (seg.shape != seg0.shape or (
                seg.tobytes() != seg0.tobytes() and not np.array_equal(seg, seg0))):
            raise ScenarioError(f"simulate_batch: piecewise leader segments must be equal "
                                f"(member {b}, {s.name!r}, differs from member 0)")
        if s.obstacles is not s0.obstacles or s.sampling_rate is not None:
            # rare in a batch: the obstacle table, delay and noise of a whole Formation
            form = f0 if b == 0 else formation(s)
            if not np.array_equal(form.obstacles, f0.obstacles) or \
                    form.delay_samples != f0.delay_samples:
                raise ScenarioError(f"simulate_batch: obstacles and sampling delay must be "
                                    f"equal (member {b}, {s.name!r}, differs from member 0)")
            if s.sampling_rate is not None:  # then every member is
                draws.append(form.noise)
        ordered.append(order)
    X0 = np.zeros((B, n, 3))
    P = np.zeros((B, n, K.N_PARAMS))
    SD = np.zeros((B, n))
    PD = np.zeros((B, n))
    C = np.empty((B, n))
    X0[:, 0] = [s.leader.pose for s in scenarios]
    _rows(P, 0, [s.leader.motion for s in scenarios], Motion)
    C[:] = np.array([s.c for s in scenarios], dtype=float)[:, None]
    for i in range(1, n):
        col = [order[i - 1] for order in ordered]
        X0[:, i] = [f.pose for f in col]
        SD[:, i] = [f.sigma_d for f in col]
        PD[:, i] = [f.phi_d for f in col]
        for b, f in enumerate(col):
            if f.c is not None:
                C[b, i] = f.c
        _rows(P, i, [f.controller for f in col], Controller)
    EXT = np.zeros((B, n, K.N_EXT))
    EXT[:] = K.default_ext(np.zeros(n))
    EXT[:, :, K.X_CMODEL] = C
    for b, order in enumerate(ordered):
        for i, f in enumerate(order, start=1):
            if f.c_model is not None:
                EXT[b, i, K.X_CMODEL] = f.c_model
            for table in (f.limits, f.disturbance, f.safety):
                if table is not None:
                    table.fill_ext(EXT[b, i])
    # sampled members all have their draws (possibly empty); unsampled ones no noise
    NOISE = np.zeros((B, max((d.shape[0] for d in draws), default=0), n, 3))
    for b, d in enumerate(draws):
        NOISE[b, :d.shape[0]] = d
    return f0, X0, P, SD, PD, C, EXT, NOISE
