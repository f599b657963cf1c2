"""Gain tuning: search space, costs, the optimiser's guarantees, the Pareto filter.

Independent reasons:

* the Pareto mask is checked against the definition (an O(n^2) dominance test);
* the cost of a gain vector is ``ITAE + w E`` of its own run, recomputed here
  from :func:`formation_lib.simulate` and :mod:`formation_lib.metrics`;
* differential evolution evaluates its initial population, which contains
  ``x0``: the best cost found can never exceed the cost of ``x0``;
* a run stopped by the kernel (here: its separation falls below a ``sigma_min``
  larger than ``sigma_d``) is charged :data:`~formation_lib.studies.tuning.FAIL_COST`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import formation_lib as fl
from formation_lib.errors import ParameterError
from formation_lib.metrics import performance_indices
from formation_lib.studies import montecarlo as mc
from formation_lib.studies import tuning as tu

BASE = fl.load_scenario("analysis-fixed").replace(duration=3.0, dt=0.002)


def test_gain_space():
    sp = tu.GainSpace(("a", "b"), ((0.1, 10.0), (1.0, 100.0)))
    assert sp.log_bounds == [(-1.0, 1.0), (0.0, 2.0)]
    assert sp.gains([0.0, 1.0]) == {"a": 1.0, "b": 10.0}
    with pytest.raises(fl.ParameterError):
        tu.GainSpace(("a",), ((1.0, 0.5),))
    with pytest.raises(fl.ParameterError):
        tu.GainSpace(("a", "b"), ((0.1, 1.0),))
    for kind, gains in tu.THESIS_GAINS.items():
        space = tu.GAIN_SPACES[kind]
        assert set(gains) == set(space.names)
        for n, (lo, hi) in zip(space.names, space.bounds):
            assert lo <= gains[n] <= hi


def test_pareto_mask_matches_definition():
    rng = np.random.default_rng(1)
    a = rng.uniform(size=200)
    b = rng.uniform(size=200)
    a[:10] = a[10:20]                      # ties in one objective
    b[5] = np.nan
    mask = tu.pareto_mask(a, b)
    for i in range(len(a)):
        if not (np.isfinite(a[i]) and np.isfinite(b[i])):
            assert not mask[i]
            continue
        dominated = any((a[j] <= a[i] and b[j] <= b[i] and (a[j] < a[i] or b[j] < b[i]))
                        for j in range(len(a)) if np.isfinite(a[j]) and np.isfinite(b[j]))
        assert mask[i] == (not dominated), i
    with pytest.raises(fl.ParameterError):
        tu.pareto_mask([1.0], [1.0, 2.0])


@pytest.mark.parametrize("effort", ["energy", "wheel_variation"])
def test_cost_is_itae_plus_weighted_effort_of_the_run(effort):
    w = 0.3
    p = tu.TuningProblem(BASE, "BS", effort_weight=w, effort=effort)
    gains = {"k1": 5.0, "k2": 3.0, "k3": 0.5}
    ev = p.evaluate_gains([gains, tu.THESIS_GAINS["backstepping"]])
    r = fl.simulate(p.scenario_for(gains), record_every=p.record_every)
    pos = np.linalg.norm(r["BS"].front_point - r["BS"].desired_point, axis=1)
    itae = performance_indices(r.t, pos).ITAE
    if effort == "energy":
        e = mc.energy(r.t, r.inputs[:, 1], 0.08)
    else:
        e = mc.wheel_variation(r.inputs[:, 1], 0.08)
    assert ev.ok.all()
    assert ev.itae[0] == pytest.approx(itae, rel=1e-12)
    assert ev.effort[0] == pytest.approx(e, rel=1e-12)
    assert ev.cost[0] == pytest.approx(itae + w * e, rel=1e-12)


def test_stopped_run_costs_fail_cost():
    # a follower started within sigma_min of its leader: the run stops at once
    sc = BASE.replace(sigma_min=0.5).with_follower("PID", pose=[0.0, 0.3, 0.0])
    with pytest.raises(fl.SimulationDiverged):
        fl.simulate(tu.TuningProblem(sc, "PID").base)
    p = tu.TuningProblem(sc, "PID")
    ev = p.evaluate_gains([tu.THESIS_GAINS["pid"]])
    assert not ev.ok[0]
    assert ev.cost[0] == tu.FAIL_COST


def test_optimise_is_seeded_and_never_worse_than_x0():
    p = tu.TuningProblem(BASE, "PID", effort_weight=0.01, effort="wheel_variation")
    x0 = tu.THESIS_GAINS["pid"]
    a = tu.optimise(p, maxiter=2, popsize=3, seed=7, x0=x0)
    b = tu.optimise(p, maxiter=2, popsize=3, seed=7, x0=x0)
    assert a.gains == b.gains and a.cost == b.cost
    base_cost = p.evaluate_gains([x0]).cost[0]
    assert a.cost <= base_cost
    assert a.nfev == len(a.history_itae) == len(a.history_gains)
    assert a.cost == pytest.approx(np.min(a.history_itae + 0.01 * a.history_effort))
    for n, (lo, hi) in zip(p.space.names, p.space.bounds):
        assert lo * (1 - 1e-12) <= a.gains[n] <= hi * (1 + 1e-12)
    # the best gains reproduce their cost
    ev = p.evaluate_gains([a.gains])
    assert ev.cost[0] == pytest.approx(a.cost, rel=1e-9)


def test_pareto_sweep_pools_and_filters():
    p = tu.TuningProblem(BASE, "BS", effort="wheel_variation")
    sw = tu.pareto_sweep(p, [0.0, 1.0], maxiter=1, popsize=3, seed=0)
    assert len(sw.optima) == 2 and sw.weights == (0.0, 1.0)
    n = sum(o.nfev for o in sw.optima)
    assert len(sw.itae) == len(sw.effort) == len(sw.front) == n
    np.testing.assert_array_equal(sw.front, tu.pareto_mask(sw.itae, sw.effort))
    # each optimum is no worse than any pooled point for its own weight
    for w, o in zip(sw.weights, sw.optima):
        pooled = o.history_itae + w * o.history_effort
        assert o.cost <= np.nanmin(pooled) + 1e-12


def test_bad_problem_arguments():
    with pytest.raises(fl.ParameterError, match="effort_weight"):
        tu.TuningProblem(BASE, "BS", effort_weight=-1.0)
    with pytest.raises(fl.ParameterError, match="effort"):
        tu.TuningProblem(BASE, "BS", effort="power")
    with pytest.raises(fl.ParameterError, match="maxiter"):
        tu.optimise(tu.TuningProblem(BASE, "BS"), maxiter=0)
    with pytest.raises(fl.ScenarioError):
        tu.TuningProblem(BASE, "nobody")
    assert math.isfinite(tu.FAIL_COST)


# --- the ISM's guarantee and its in-layer loop (issue 19 items 8, 9, 14) -----------------

def test_effort_weight_has_the_unit_that_makes_the_cost_one_quantity():
    assert tu.effort_weight_unit("wheel_variation") == "s³"     # m s² / (m/s)
    assert tu.effort_weight_unit("energy") == "s³/m"            # m s² / (m²/s)
    with pytest.raises(ParameterError, match="effort"):
        tu.effort_weight_unit("joules")


def test_ism_guarantee_terms_and_boundaries():
    """The leader term from the sympy bounds against the hand formulas, and each verdict
    on both sides of its boundary: k = v_l = 2 m/s in advance, k = |v_l cos phi_d| = 1
    m/s for the separation channel at the formation."""
    v, w, sd, pd = 2.0, 1.0, 1.5, 2 * math.pi / 3
    base = {"lam": 1.0, "epsilon": 0.5}
    g = tu.ism_guarantee({**base, "k": 7.0}, "analysis-fixed", "ISM")
    assert g.leader_term[0] == pytest.approx(abs(v * math.cos(pd)), rel=1e-12)
    assert g.leader_term[1] == pytest.approx(v * math.sin(pd) / sd - w, rel=1e-12)
    # The thesis' k = 7 with the book's thin layer meets every condition of the theorem;
    # with a 0.5 layer k/epsilon = 14 falls below 2 g (ch3-2's region), and only that fails.
    assert tu.ism_guarantee({**base, "epsilon": 0.01, "k": 7.0}, "analysis-fixed",
                            "ISM").guaranteed
    assert not g.guaranteed and g.failed == ("k/epsilon > 2 g",)
    assert g.region.conditions["k/epsilon > 2 g"][1] == pytest.approx(2 * g.region.g)
    for k, advance, sep in ((2.0 + 1e-9, True, True), (2.0 - 1e-9, False, True),
                            (1.0 + 1e-9, False, True), (1.0 - 1e-9, False, False)):
        g = tu.ism_guarantee({**base, "k": k}, "analysis-fixed", "ISM")
        assert g.advance_bound is advance and g.in_layer[0] is sep
        assert g.in_layer[1] is True                 # |(L u)_phi| = 0.155 < k
    with pytest.raises(ParameterError, match="epsilon"):
        tu.ism_guarantee({"lam": 1.0, "k": 1.0, "epsilon": 0.0}, "analysis-fixed", "ISM")


def test_in_layer_loop_is_pi_and_its_integral_cancels_the_leader_term():
    """Integrate S' = -(k/eps) S - Lu, I' = S - lam I (in the layer) and the proportional
    law e' = -(lam + k/eps) e - Lu: their ends and poles against the claim."""
    from scipy.integrate import solve_ivp

    gains = {"lam": 16.1, "k": 0.997, "epsilon": 0.565}
    g = tu.ism_guarantee(gains, "analysis-fixed", "ISM")
    lam, k, eps = gains["lam"], gains["k"], gains["epsilon"]
    A = np.array([[-k / eps, 0.0], [1.0, -lam]])
    np.testing.assert_allclose(sorted(np.linalg.eigvals(A).real), sorted(g.poles), rtol=1e-12)
    assert g.integral_gain == pytest.approx(28.4, abs=0.1)      # the figure, 28 1/s²
    for j, lu in enumerate(g.leader_term):
        sol = solve_ivp(lambda _, x, lu=lu: [-(k / eps) * x[0] - lu, x[0] - lam * x[1]], (0, 40),
                        [0.0, 0.0], rtol=1e-11, atol=1e-13)
        S, I = sol.y[:, -1]
        assert lam * I == pytest.approx(g.integral_end[j], rel=1e-6)
        assert S - lam * I == pytest.approx(0.0, abs=1e-9)       # e -> 0
        p = solve_ivp(lambda _, e, lu=lu: [-(lam + k / eps) * e[0] - lu], (0, 40), [0.0],
                      rtol=1e-11, atol=1e-13)
        assert p.y[0, -1] == pytest.approx(g.proportional_offset[j], rel=1e-6)
    assert g.proportional_offset[0] == pytest.approx(-0.056, abs=1e-3)   # the issue's -5.6 cm


def test_each_tuning_result_checks_the_bounds_and_the_run_agrees():
    """Every precomputed ISM result: its verdicts, and the run's surface against them.
    Where the separation channel cannot rest in its layer (k < |L u_sigma|) the run's
    S_sigma must stay saturated and drift at the predicted |L u_sigma| - k."""
    from formation_lib.studies import precomputed

    study = precomputed.tuning_study("ch5-4-tuning")
    prob_c, res_c = precomputed.continuous_tuning("ch5-4-continuous")
    problem_50 = study.problems["ISM"]
    cases = [(prob_c, res_c.gains)]
    cases += [(problem_50, o.gains) for o in study.sweeps["ISM"].optima]
    for problem, gains in cases:
        g = tu.ism_guarantee(gains, problem.base, "ISM")
        r = fl.simulate(problem.scenario_for(gains), record_every=5)
        occ = tu.layer_occupancy(r, "ISM", gains["epsilon"])
        if not g.in_layer[0]:
            assert occ.outside[0] > 0.9
            assert occ.slope[0] == pytest.approx(g.drift[0], rel=0.05)
    # the continuous result breaks both conditions on the separation channel
    g = tu.ism_guarantee(res_c.gains, prob_c.base, "ISM")
    assert not g.advance_bound and not g.in_layer[0] and g.in_layer[1]
