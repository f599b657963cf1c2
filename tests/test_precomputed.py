"""Chapter 5's precomputed sweeps: up to date with their code, and what they claim to be.

Staleness is checked by recomputing the digests (cheap), never the data. The other checks
compare the stored data with what can be recomputed without simulating: the Monte Carlo
draws (from the seed), the Pareto masks (from the stored scores), the gain bounds.
"""

from __future__ import annotations

import numpy as np
import pytest

from formation_lib.errors import ParameterError
from formation_lib.studies import montecarlo as mc
from formation_lib.studies import precomputed as pc
from formation_lib.studies import tuning as tu


def test_every_study_file_matches_its_code_and_parameters():
    stale = pc.stale()
    assert not stale, (f"stale precomputed data: {stale}; the code or parameters they came "
                       "from changed: run `make studies-data` and commit the files")


def test_digest_changes_with_parameters_and_code(monkeypatch):
    name = "ch5-2-levels"
    before = pc.digest(name)
    study = pc.STUDIES[name]
    monkeypatch.setitem(pc.STUDIES, name, pc.Study(name, {**study.params, "seed": 8},
                                                   study.compute))
    assert pc.digest(name) != before
    monkeypatch.setitem(pc.STUDIES, name, pc.Study(name, study.params, pc._compute_monte_carlo))
    assert pc.digest(name) != before


def test_unknown_study_is_refused():
    with pytest.raises(ParameterError, match="study must be one of"):
        pc.load("ch5-9")


def test_monte_carlo_draws_are_those_of_its_seed():
    p = pc.STUDIES["ch5-2-monte-carlo"].params
    res = pc.monte_carlo()
    base = pc._base(p["dt"])
    _, draws = mc.sample_scenarios(base, pc.UNCERTAINTY, p["n_runs"], p["seed"],
                                   mc.robot_profile(rate=p["rate"]))
    assert set(draws) == set(res.draws)
    for k in draws:
        np.testing.assert_array_equal(np.asarray(draws[k]), res.draws[k], err_msg=k)
    assert res.followers == ("ISM", "PID", "BS")
    for n in res.followers:
        assert res.metrics[n]["ITAE_position"].shape == (p["n_runs"],)
        # a stopped run has no metrics; a completed one has all of them
        assert np.all(np.isfinite(res.metrics[n]["ITAE_position"]) == res.ok[n])


def test_levels_scale_the_spreads():
    levels = pc.monte_carlo_levels()
    assert sorted(levels) == [0.5, 1.0, 2.0]
    base = pc._base(0.002)
    for s, res in levels.items():
        _, draws = mc.sample_scenarios(base, pc.scaled_uncertainty(pc.UNCERTAINTY, s),
                                       res.n_runs, res.seed, mc.robot_profile(rate=50.0))
        for k in draws:
            np.testing.assert_array_equal(np.asarray(draws[k]), res.draws[k])


def test_tuning_study_is_consistent():
    st = pc.tuning_study()
    for n, sw in st.sweeps.items():
        np.testing.assert_array_equal(sw.front, tu.pareto_mask(sw.itae, sw.effort))
        space = tu.GAIN_SPACES[pc.CONTROLLER_KIND[n]]
        for o in sw.optima:
            assert list(o.gains) == list(space.names)
            for (lo, hi), v in zip(space.bounds, o.gains.values()):
                assert lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9)
            cost = np.where(o.history_ok, o.history_itae
                            + o.effort_weight * np.nan_to_num(o.history_effort), tu.FAIL_COST)
            best = int(np.argmin(cost))
            assert cost[best] == pytest.approx(o.cost)
            np.testing.assert_allclose(o.history_gains[best], list(o.gains.values()))
    for res in st.monte_carlo.values():
        assert res.n_runs == st.params["n_mc"]


def test_scaled_uncertainty():
    u = pc.scaled_uncertainty(pc.UNCERTAINTY, 2.0)
    assert u.position_spread == pytest.approx(0.6)
    assert u.noise_position_std == pytest.approx(0.01)
    assert pc.scaled_uncertainty(pc.UNCERTAINTY, 10.0).c_model_spread == 0.9
    with pytest.raises(ParameterError, match="factor"):
        pc.scaled_uncertainty(pc.UNCERTAINTY, -1.0)


def test_digests_cover_every_module_a_study_imports():
    """Every module of the package loaded while a study computes enters the digests."""
    import subprocess
    import sys

    script = (
        "import sys\n"
        "from formation_lib.studies import precomputed as pc\n"
        "p = pc.STUDIES['ch5-4-tuning'].params\n"
        "problems = pc._problems(p)\n"
        "problems['ISM'].evaluate_gains([pc.tu.THESIS_GAINS['ism']])\n"
        "pc._run_mc(pc._base(p['dt']), {**p, 'record_every': 50}, pc.UNCERTAINTY, 2, 0)\n"
        "print('\\n'.join(sorted(m.__file__ for n, m in sys.modules.items()\n"
        "      if n.startswith('formation_lib') and getattr(m, '__file__', None))))\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True).stdout.split()
    covered = {str(p) for p in pc.code_files()} | {pc.__file__}
    loaded = set(out)
    missing = sorted(loaded - covered)
    assert not missing, f"modules a study loads but its digest ignores: {missing}"
    for name in ("model.py", "signals.py", "user_laws.py", "_kernel.py", "metrics.py"):
        assert any(p.name == name for p in pc.code_files()), name


@pytest.mark.parametrize("name", sorted(pc.STUDIES))
def test_a_sample_of_each_study_recomputes_at_tolerance(name):
    """The stored numbers are this machine's numbers too (the digest checks only the code)."""
    wrong = pc.recheck(name)
    assert not wrong, "\n".join(wrong[:20])


def test_recheck_sees_a_changed_number(monkeypatch):
    """recheck compares something: a stored optimum moved by 1e-6 relative is reported."""
    problem, res = pc.continuous_tuning()
    moved = tu.TuningResult(res.gains, res.cost, res.itae * (1 + 1e-6), res.effort, res.nfev,
                            res.history_gains, res.history_itae, res.history_effort,
                            res.history_ok, res.effort_weight)
    monkeypatch.setattr(pc, "continuous_tuning", lambda name="": (problem, moved))
    wrong = pc.recheck("ch5-4-continuous")
    assert len(wrong) == 1 and "itae" in wrong[0]
