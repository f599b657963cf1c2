"""The rescaled PID (the structural law with the 1/c of M^{-1} restored): sympy, kernel, runs."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import formation_lib as fl
from formation_lib import _laws as law
from formation_lib.symbolic import control as C
from formation_lib.symbolic import models as M

THESIS = {"kp": 2.0, "ki": 4.0, "kd": 0.2, "tau": 0.01}


def _rescaled_numeric():
    lw = C.pid_rescaled_law()
    p = lw.symbols
    return C.numeric([*p.E, *p.I, *p.D, p.kp, p.ki, p.kd, *lw.arguments], lw.u)


def test_rescaled_law_equals_numeric_law_at_random_points():
    rng = np.random.default_rng(11)
    n = 200
    f = _rescaled_numeric()
    x = rng.uniform(-2, 2, (6, n))
    gains = rng.uniform(0, 5, (3, n))
    vl = rng.uniform(-2, 2, n)
    c = rng.uniform(0.02, 1.0, n)
    sym = np.array(f(*x, *gains, vl, c), dtype=float).reshape(2, -1)
    num = law.pid_rescaled_law.py_func(*x, *gains, vl, c)
    np.testing.assert_allclose(sym, np.array(num), rtol=1e-12, atol=1e-12)


def test_rescaled_law_is_the_structural_law_with_omega_over_c():
    structural = C.pid_printed_law(-1).u
    rescaled = C.pid_rescaled_law().u
    c = M.offset_symbol()
    assert sp.expand(rescaled[0] - structural[0]) == 0
    assert sp.expand(c * rescaled[1] - structural[1]) == 0


def test_rescaled_controller_equals_symbolic_law():
    rng = np.random.default_rng(12)
    f = _rescaled_numeric()
    ctrl = fl.PID(variant="rescaled", **THESIS)
    for _ in range(30):
        lp = rng.uniform(-1, 1, 3)
        fp = rng.uniform(-1, 1, 3)
        ul = rng.uniform(-1, 1, 2)
        sigma_d, phi_d, c = rng.uniform(0.3, 2.0), rng.uniform(-3, 3), rng.uniform(0.05, 0.5)
        state = rng.uniform(-0.5, 0.5, 4)
        out = ctrl.control(lp, fp, ul, sigma_d, phi_d, c, state)
        E = np.array([out.internals["E_tau"], out.internals["E_v"]])
        D = (E - state[2:]) / THESIS["tau"]
        u = np.array(f(*E, *state[:2], *D, THESIS["kp"], THESIS["ki"], THESIS["kd"],
                       ul[0], c), dtype=float).ravel()
        np.testing.assert_allclose(out.u, u, rtol=1e-10, atol=1e-10)


def test_rescaled_routh_condition():
    """a2 a1 - a3 a0 = c^2 kp ki + c v (kp^2 - ki) + v^2 kp kd: 0.4 v^2 + 0.08 (thesis gains)."""
    lin = C.pid_line_linearisation("rescaled")
    p = C.pid_symbols()
    c, v, s = M.offset_symbol(), lin.v, lin.s
    # the lateral cubic by hand: y_dot = v theta + c omega, c omega = -PID(y)
    a3, a2, a1, a0 = c * (1 + p.kd), c * p.kp + v * p.kd, c * p.ki + v * p.kp, v * p.ki
    lateral = a3 * s ** 3 + a2 * s ** 2 + a1 * s + a0
    longitudinal = (1 + p.kd) * s ** 2 + p.kp * s + p.ki
    assert sp.expand(c * lin.charpoly_ideal - lateral * longitudinal) == 0
    cond = C.pid_lateral_condition("rescaled")
    expected = c ** 2 * p.kp * p.ki + c * v * (p.kp ** 2 - p.ki) + v ** 2 * p.kp * p.kd
    assert sp.expand(cond.lhs - cond.rhs - expected) == 0
    assert sp.expand(a2 * a1 - a3 * a0 - expected) == 0
    thesis = {p.kp: 2, p.ki: 4, p.kd: sp.Rational(1, 5), c: sp.Rational(1, 10)}
    assert sp.expand(expected.subs(thesis) - (sp.Rational(2, 5) * v ** 2
                                              + sp.Rational(2, 25))) == 0
    # the structural law at the same gains violates its condition at v = 1 m/s
    assert C.pid_lateral_condition("structural").subs({**thesis, v: 1}) == sp.false
    # with the library's derivative filter the conditions hold too, over a range of speeds
    filtered = C.pid_lateral_condition("rescaled", filtered=True)
    for speed in (0.05, 0.5, 1.0, 2.0, 10.0):
        assert filtered.subs({**thesis, p.tau: sp.Rational(1, 100),
                              v: sp.nsimplify(speed)}) == sp.true
    with pytest.raises(ValueError, match="corrected"):
        C.pid_lateral_condition("corrected")


def test_rescaled_linearisation_matches_kernel_jacobian():
    lin = C.pid_line_linearisation("rescaled")
    p = C.pid_symbols()
    c_s, fs = M.offset_symbol(), M.formation_symbols()
    vals = {p.kp: 2.0, p.ki: 4.0, p.kd: 0.2, p.tau: 0.01, c_s: 0.1, lin.v: 1.0,
            fs.sigma_d: 0.5, fs.phi_d: math.pi / 2}
    A = np.array(lin.A.subs(vals), dtype=float)
    x0 = np.array([float(sp.sympify(lin.equilibrium[s]).subs(vals)) for s in lin.states])
    ctrl = fl.PID(variant="rescaled", **THESIS)

    def rhs(x):
        out = ctrl.control((0.0, 0.0, 0.0), x[:3], (1.0, 0.0), 0.5, math.pi / 2, 0.1, x[3:])
        vf, wf = out.u
        return np.concatenate([[vf * np.cos(x[2]) - 1.0, vf * np.sin(x[2]), wf],
                               out.state_rate])
    np.testing.assert_allclose(rhs(x0), 0.0, atol=1e-12)
    h = 1e-6
    Jn = np.column_stack([(rhs(x0 + h * e) - rhs(x0 - h * e)) / (2 * h) for e in np.eye(7)])
    np.testing.assert_allclose(Jn, A, rtol=1e-6, atol=1e-4)
    # every eigenvalue in the open left half-plane: the prediction the run below checks
    assert np.max(np.linalg.eigvals(Jn).real) < 0


def _line(variant: str, duration: float) -> fl.Scenario:
    """A follower 5 cm behind and 4 cm right of its slot beside a leader on a line."""
    c, sigma_d, phi_d = 0.1, 0.5, math.pi / 2
    slot = np.array([sigma_d * math.cos(phi_d), sigma_d * math.sin(phi_d)])
    axle = slot + np.array([-0.05, -0.04]) - np.array([c, 0.0])
    return fl.scenario_from_dict({
        "name": "rescaled-line", "duration": duration, "dt": 0.001, "c": c,
        "leader": {"pose": [0.0, 0.0, 0.0], "motion": {"kind": "constant", "v": 1.0,
                                                       "omega": 0.0}},
        "followers": [{"name": "F", "leader": "leader", "pose": [*axle, 0.0],
                       "sigma_d": sigma_d, "phi_d": phi_d,
                       "controller": {"kind": "pid", "variant": variant, **THESIS}}]})


def test_rescaled_pid_converges_on_the_line_where_the_structural_one_does_not():
    r = fl.simulate(_line("rescaled", 20.0))
    i = r["F"].internals
    E = np.hypot(i["E_tau"], i["E_v"])
    assert np.all(np.isfinite(E))
    assert np.max(E[r.t > 15.0]) < 1e-3 * E[0]
    try:
        s = fl.simulate(_line("structural", 20.0))
        Es = s["F"].internals
    except fl.SimulationDiverged as exc:
        Es = exc.partial["F"].internals
    assert np.max(np.hypot(Es["E_tau"], Es["E_v"])[-2000:]) > 10 * E[0]


def test_rescaled_variant_in_the_scenario_schema():
    spec = fl.PID(variant="rescaled").spec()
    assert spec["variant"] == "rescaled"
    assert fl.controller_from_spec(spec) == fl.PID(variant="rescaled")
    with pytest.raises(fl.ParameterError, match="rescaled"):
        fl.PID(variant="restored")
