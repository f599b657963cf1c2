"""Performance indices, convergence times, effort and chattering on analytic signals."""

from __future__ import annotations

import numpy as np
import pytest

import formation_lib as fl
from formation_lib import metrics as M

# e(t) = e0 exp(-a t) on [0, T]: the four integrals in closed form


def _closed_forms(e0, a, T):
    x = np.exp(-a * T)
    return {"ISE": e0 ** 2 * (1 - x ** 2) / (2 * a),
            "ITSE": e0 ** 2 * (1 - x ** 2 * (1 + 2 * a * T)) / (4 * a ** 2),
            "IAE": abs(e0) * (1 - x) / a,
            "ITAE": abs(e0) * (1 - x * (1 + a * T)) / a ** 2}


def _trapezoid_bounds(e0, a, T, h):
    """|trapezoid - integral| <= T h^2 / 12 max|f''| for each integrand f."""
    t = np.linspace(0, T, 200001)  # the maximum of an analytic |f''|, on a fine grid
    second = {"ISE": 4 * a ** 2 * e0 ** 2 * np.exp(-2 * a * t),
              "ITSE": e0 ** 2 * np.abs(4 * a ** 2 * t - 4 * a) * np.exp(-2 * a * t),
              "IAE": a ** 2 * abs(e0) * np.exp(-a * t),
              "ITAE": abs(e0) * np.abs(a ** 2 * t - 2 * a) * np.exp(-a * t)}
    return {k: T * h ** 2 / 12 * np.max(v) * 1.0001 for k, v in second.items()}


@pytest.mark.parametrize("e0, a, T, n", [(0.4, 1.3, 10.0, 10001), (-0.25, 0.5, 10.0, 2001),
                                         (2.0, 5.0, 3.0, 30001), (1.0, 0.05, 20.0, 401)])
def test_indices_of_an_exponential(e0, a, T, n):
    t = np.linspace(0.0, T, n)
    got = M.performance_indices(t, e0 * np.exp(-a * t)).as_dict()
    exact = _closed_forms(e0, a, T)
    bound = _trapezoid_bounds(e0, a, T, t[1] - t[0])
    for key in ("ISE", "ITSE", "IAE", "ITAE"):
        assert abs(got[key] - exact[key]) <= bound[key] + 1e-15 * exact[key], key


def test_indices_are_exact_for_piecewise_linear_absolute_error():
    """The trapezoid rule integrates a piecewise-linear |e| exactly (IAE), and t |e| with
    |e| constant exactly (ITAE)."""
    t = np.linspace(0, 4, 9)
    e = np.array([1.0, 0.5, 0.0, -0.5, -1.0, -0.5, 0.0, 0.5, 1.0])  # zeros on samples
    assert M.performance_indices(t, e).IAE == pytest.approx(2.0, abs=1e-15)
    c = np.full(9, -0.3)
    idx = M.performance_indices(t, c)
    assert idx.IAE == pytest.approx(1.2, abs=1e-15)
    assert idx.ITAE == pytest.approx(0.3 * 8.0, abs=1e-14)
    assert idx.ISE == pytest.approx(0.09 * 4, abs=1e-15)
    assert idx.ITSE == pytest.approx(0.09 * 8.0, abs=1e-14)


def test_index_ordering_inequalities():
    """ISE <= max|e| IAE and ITSE <= max|e| ITAE hold for any signal (a check the printed
    Table 4.2 row for ISM fails)."""
    rng = np.random.default_rng(4)
    t = np.linspace(0, 10, 1001)
    for _ in range(20):
        e = rng.normal(size=t.size).cumsum() * 0.01
        idx = M.performance_indices(t, e)
        m = np.max(np.abs(e))
        assert idx.ISE <= m * idx.IAE * (1 + 1e-12)
        assert idx.ITSE <= m * idx.ITAE * (1 + 1e-12)


def test_indices_reject_bad_input():
    t = np.linspace(0, 1, 11)
    with pytest.raises(ValueError, match="equal length"):
        M.performance_indices(t, np.zeros(10))
    with pytest.raises(ValueError, match="finite"):
        M.performance_indices(t, np.r_[np.zeros(10), np.nan])
    assert M.performance_indices(t[:1], np.ones(1)).ISE == 0.0


@pytest.mark.parametrize("fn", [M.performance_indices,
                                lambda t, e: M.convergence_time(t, e, mode="initial")])
def test_indices_and_convergence_time_need_increasing_times_and_a_sample(fn):
    # a time that goes back would enter a trapezoid with a negative width: ISE < 0
    t = np.array([0.0, 2.0, 1.0, 3.0])
    with pytest.raises(M.ParameterError, match=r"t must be strictly increasing.*t\[1\] = 2.0"):
        fn(t, np.ones(4))
    with pytest.raises(M.ParameterError, match="strictly increasing"):
        fn(np.array([0.0, 1.0, 1.0]), np.ones(3))


def test_convergence_time_needs_a_sample():
    # (the indices of an empty signal are zero: test_fused_error_indices_are_the_four_trapezoids)
    with pytest.raises(M.ParameterError, match="at least one sample"):
        M.convergence_time(np.array([]), np.array([]), mode="initial")


# --------------------------------------------------------------------- convergence time

def test_convergence_time_of_an_exponential_in_each_mode():
    e0, a, D = 0.5, 1.5, 1.5
    t = np.linspace(0, 10, 10001)
    h = t[1] - t[0]
    e = e0 * np.exp(-a * t)
    for mode, band in (("desired", 0.0066 * D), ("initial", 0.0066 * e0), ("absolute", 0.0066)):
        kw = {"desired": D} if mode == "desired" else {}
        ct = M.convergence_time(t, e, mode=mode, **kw)
        crossing = np.log(e0 / band) / a  # |e| = band
        # the first sample at or after the crossing
        assert crossing <= ct < crossing + h, (mode, ct, crossing)
    # default tolerance is Table 4.1's 0.66 %
    assert M.DEFAULT_TOLERANCE == 0.0066
    assert M.convergence_time(t, e, desired=D) == M.convergence_time(t, e, 0.0066, "desired", D)


def test_convergence_time_waits_for_the_last_exit():
    t = np.linspace(0, 10, 1001)
    e = np.exp(-2 * t)
    e[(t > 6.0) & (t < 6.5)] = 1.0  # a late excursion out of the band
    ct = M.convergence_time(t, e, tol=0.01, mode="absolute")
    assert ct == pytest.approx(6.5, abs=1e-12)  # first sample after the excursion


def test_convergence_time_never_and_always():
    t = np.linspace(0, 1, 101)
    grows = 0.01 * np.exp(3 * t)
    assert M.convergence_time(t, grows, tol=0.05, mode="absolute") is None  # ends outside
    last_out = np.zeros(101)
    last_out[-1] = 1.0
    assert M.convergence_time(t, last_out, tol=0.5, mode="absolute") is None
    assert M.convergence_time(t, np.full(101, 1e-3), tol=0.01, mode="absolute") == 0.0
    # a negative error is judged by its magnitude
    assert M.convergence_time(t, -np.exp(-5 * t), tol=0.1, mode="absolute") == \
        M.convergence_time(t, np.exp(-5 * t), tol=0.1, mode="absolute")


def test_convergence_time_rejects_bad_arguments():
    t = np.linspace(0, 1, 11)
    e = np.exp(-t)
    with pytest.raises(ValueError, match="tol"):
        M.convergence_time(t, e, tol=0.0, mode="absolute")
    with pytest.raises(ValueError, match="mode"):
        M.convergence_time(t, e, mode="relative")
    with pytest.raises(ValueError, match="desired"):
        M.convergence_time(t, e)


# ------------------------------------------------------------------ effort and chattering

def test_control_effort_of_known_inputs():
    t = np.linspace(0, 4 * np.pi, 4001)  # two full periods of sin
    u = np.stack([np.full_like(t, -2.0), 3.0 * np.sin(t)], 1)
    eff = M.control_effort(t, u)
    assert eff["peak_v"] == 2.0
    assert eff["peak_omega"] == pytest.approx(3.0, rel=1e-6)
    assert eff["int_v2"] == pytest.approx(4.0 * 4 * np.pi, rel=1e-14)
    # the trapezoid rule is exact (to rounding) for sin^2 over whole periods
    assert eff["int_omega2"] == pytest.approx(9.0 * 2 * np.pi, rel=1e-12)


@pytest.mark.parametrize("amplitude, half_period, n", [(1.0, 50, 1001), (0.3, 7, 500),
                                                       (5.0, 1, 64)])
def test_chattering_of_a_square_wave(amplitude, half_period, n):
    """A square wave of amplitude A switching every `half_period` samples: each jump adds
    2A of variation, and consecutive jumps alternate in sign (one reversal each)."""
    k = np.arange(n)
    t = k * 0.001
    w = amplitude * (-1.0) ** (k // half_period)
    jumps = (n - 1) // half_period
    ch = M.chattering(t, w)
    assert ch["total_variation"] == pytest.approx(2 * amplitude * jumps, rel=1e-14)
    assert ch["reversals"] == jumps - 1


def test_chattering_of_smooth_signals():
    t = np.linspace(0, 10, 10001)
    ramp = M.chattering(t, 0.3 * t)
    assert ramp["reversals"] == 0 and ramp["total_variation"] == pytest.approx(3.0, rel=1e-12)
    # a sine of 5 periods: 10 extrema inside, total variation 4 A per period
    sine = M.chattering(t, 2.0 * np.sin(2 * np.pi * t / 2.0 + 0.1))
    assert sine["reversals"] == 10
    assert sine["total_variation"] == pytest.approx(40.0, rel=1e-3)
    # t_start restricts the count to the tail
    tail = M.chattering(t, 2.0 * np.sin(2 * np.pi * t / 2.0 + 0.1), t_start=5.0)
    assert tail["reversals"] == 5


def test_chattering_ignores_rounding_noise_on_a_flat_signal(builtin):
    """The docstring: 'numerical noise on a flat signal does not count'. A converged
    omega of 1 rad/s carrying rounding noise (1e-15) has no chattering; nor has the
    converged backstepping follower of 4.5.1 (omega constant to ~1e-12)."""
    rng = np.random.default_rng(0)
    t = np.linspace(0, 5, 5001)
    w = 1.0 + 1e-15 * rng.standard_normal(t.size)
    assert M.chattering(t, w)["reversals"] == 0
    r = builtin("analysis-fixed")
    assert M.chattering(r.t, r["BS"].input[:, 1], t_start=5.0)["reversals"] == 0


# ------------------------------------------------------------------- on simulated runs

def test_follower_metrics_are_the_functions_above(builtin):
    r = builtin("analysis-fixed")
    m = M.follower_metrics(r)
    assert set(m) == set(r.followers)
    for j, name in enumerate(r.followers):
        f = r.scenario.follower(name)
        for key, e, desired in (("separation", r.e_sigma[:, j], f.sigma_d),
                                ("bearing", r.e_phi[:, j], f.phi_d)):
            entry = m[name][key]
            assert {"ISE", "ITSE", "IAE", "ITAE", "convergence_time", "final_error"} <= set(entry)
            idx = M.performance_indices(r.t, e)
            assert entry["ISE"] == idx.ISE and entry["ITAE"] == idx.ITAE
            assert entry["final_error"] == e[-1]
            assert entry["convergence_time"] == M.convergence_time(r.t, e, desired=desired)
        assert m[name]["effort"] == M.control_effort(r.t, r[name].input)
    rows = M.metrics_table(r, "bearing")
    assert [row[0] for row in rows] == list(r.followers)
    assert rows[0][1] == m[r.followers[0]]["bearing"]["ISE"]
    with pytest.raises(ValueError, match="which"):
        M.metrics_table(r, "heading")


def test_metrics_never_converged_is_none():
    """A run too short to converge reports convergence_time None (JSON null)."""
    r = fl.simulate(fl.load_scenario("analysis-fixed").replace(duration=0.05))
    m = M.follower_metrics(r)
    assert m["PID"]["separation"]["convergence_time"] is None


def test_an_empty_band_holds_only_an_error_that_is_zero_throughout():
    """A zero desired value gives an empty band: exact zeros after a transient do not count.

    Which samples come out exactly zero depends on the last bit of a libm (the book's
    engine and numpy differ there), so a run converging "into" an empty band is not a
    number two engines can agree on; an error that is zero from the start is.
    """
    t = np.linspace(0.0, 1.0, 5)
    assert M.convergence_time(t, [0.3, 0.1, 0.0, 0.0, 0.0], mode="desired", desired=0.0) is None
    assert M.convergence_time(t, np.zeros(5), mode="desired", desired=0.0) == 0.0
    assert M.convergence_time(t, [0.0, 0.0, 0.1, 0.0, 0.0], mode="initial") is None
    assert M.convergence_time(t, [0.3, 0.1, 0.0, 0.0, 0.0], mode="desired", desired=1.0) == 0.5


def _index_cases():
    """Signals of awkward lengths (empty, one sample, below and above numpy's blocks of 8
    and 128), irregular times and sign changes, longest first (so that the engine's reused
    scratch holds a longer signal's terms when it meets a shorter one)."""
    rng = np.random.default_rng(22)
    cases = []
    for n in (10001, 1000, 257, 129, 128, 9, 8, 7, 2, 1, 0):
        t = np.cumsum(rng.uniform(0.0005, 0.0015, n))
        e = rng.normal(0.0, 0.3, n) * np.exp(-t)
        cases.append((t, e))
    return cases


def test_fused_error_indices_are_the_four_trapezoids():
    """_metric_core.error_indices (the one pass of performance_indices and of the engine)
    gives the four trapezoids of ``_metric_core.trapezoid`` to the last bit (the same
    products and pairwise sums, on this machine) and numpy's to rounding; its scratch may
    be longer than the signal and hold another's terms."""
    from formation_lib import _metric_core as core

    terms = np.full(4 * 10000, 123.0)
    out = np.empty(4)
    for t, e in _index_cases():
        core.error_indices(t, e, terms, out)
        four = [core.trapezoid(np.ascontiguousarray(y), t)
                for y in (e * e, t * e * e, np.abs(e), t * np.abs(e))]
        np.testing.assert_array_equal(out, four, err_msg=f"n = {t.size}")
        ref = M.performance_indices(t, e).as_dict()
        np.testing.assert_array_equal(out, [ref[k] for k in ("ISE", "ITSE", "IAE", "ITAE")],
                                      err_msg=f"n = {t.size}")
        if t.size >= 2:  # numpy's own trapezoid: another summation order, to rounding
            np.testing.assert_allclose(out, [np.trapezoid(y, t) for y in (
                e * e, t * e * e, np.abs(e), t * np.abs(e))], rtol=1e-12, atol=1e-15)


def test_engine_indices_are_pythons(tmp_path):
    """The engine's performanceIndices (metrics.mjs, the fused core with a scratch buffer
    kept between calls) equals Python's on the same samples, bit for bit: no elementary
    function is involved, only the same IEEE products and sums in the same order."""
    import json

    from noderun import run_module

    cases = [c for c in _index_cases() if c[0].size >= 2]
    src = tmp_path / "signals.json"
    src.write_text(json.dumps([[t.tolist(), e.tolist()] for t, e in cases]))
    script = (
        "import { readFileSync } from 'node:fs';\n"
        "import { performanceIndices } from './book/_static/live/engine/metrics.mjs';\n"
        f"const cases = JSON.parse(readFileSync({json.dumps(str(src))}, 'utf8'));\n"
        "const out = cases.map(([t, e]) => performanceIndices(Float64Array.from(t),\n"
        "                                                     Float64Array.from(e)));\n"
        "console.log(JSON.stringify(out));\n")
    got = json.loads(run_module(script))
    assert len(got) == len(cases)
    for (t, e), js in zip(cases, got):
        py = M.performance_indices(t, e).as_dict()
        assert js == py, t.size
