"""The thesis' qualitative conclusions of 4.5-4.6, evaluated by formation_lib.thesis.

Each test states the independent reason for what it asserts: a closed-form
model of the error (the corrected PID's error is linear), a Lyapunov bound
(backstepping), the sliding-variable bound of ISM started on its surface, the
stability of the discretised boundary layer, or the printed numbers alone.
Nothing is asserted because a run happened to give it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm
from tiers import require

import formation_lib as fl
from formation_lib import metrics
from formation_lib import thesis as T
from formation_lib.geometry import desired_point, leader_frame_errors, wrap_angle
from formation_lib.kinematics import front_point

TOL = metrics.DEFAULT_TOLERANCE


def _fixed_with(**controllers):
    sc = fl.load_scenario("analysis-fixed")
    for name, ctrl in controllers.items():
        sc = sc.with_follower(name, controller=ctrl)
    return sc


# ----------------------------------------------------------------------------- PID


def pid_linear_model(scenario: fl.Scenario, t: np.ndarray):
    """Separation and bearing errors of the corrected PID from its linear error dynamics.

    The corrected law makes the leader-frame front-point error obey, per axis,
    ``E' = -(kp E + ki I + kd D)``, ``I' = E``, ``D = (E - f) / tau``,
    ``f' = D`` -- whatever the leader does. The follower's front point in the
    leader frame is ``sigma_d u(phi_d) + E``, which gives sigma and phi.
    """
    f = scenario.follower("PID")
    pid = f.controller
    lp, fp = np.asarray(scenario.leader.pose), np.asarray(f.pose)
    e_tau, e_v = leader_frame_errors(lp, fp, f.sigma_d, f.phi_d, scenario.c)
    s0 = pid.initial_state(lp, fp, f.sigma_d, f.phi_d, scenario.c)   # (I_tau, I_v, f_tau, f_v)
    kp, ki, kd, tau = pid.kp, pid.ki, pid.kd, pid.tau
    A = np.array([[-kp - kd / tau, -ki, kd / tau], [1.0, 0.0, 0.0],
                  [1.0 / tau, 0.0, -1.0 / tau]])
    E = np.empty((len(t), 2))
    for axis, (e0, i0, f0) in enumerate(((e_tau, s0[0], s0[2]), (e_v, s0[1], s0[3]))):
        x0 = np.array([float(e0), i0, f0])
        E[:, axis] = [(expm(A * tk) @ x0)[0] for tk in t]
    rel = f.sigma_d * np.array([math.cos(f.phi_d), math.sin(f.phi_d)]) + E
    sigma = np.hypot(rel[:, 0], rel[:, 1])
    phi = np.arctan2(rel[:, 1], rel[:, 0])
    return f.sigma_d - sigma, wrap_angle(f.phi_d - phi), A


@pytest.mark.parametrize("name", ["analysis-fixed", "analysis-variable"])
def test_pid_convergence_times_match_the_linear_error_model(builtin, name):
    res = builtin(name)
    sc = res.scenario
    t = res.t[::10]
    e_s, e_p, _ = pid_linear_model(sc, t)
    f = sc.follower("PID")
    sim = T.convergence_table(res) if name == "analysis-fixed" else None
    for err, e_model, desired in (("separation", e_s, f.sigma_d), ("bearing", e_p, f.phi_d)):
        t_model = metrics.convergence_time(t, e_model, TOL, "desired", desired)
        t_sim = metrics.convergence_time(res.t, res["PID"].errors()[err], TOL, "desired",
                                         desired)
        assert t_model is not None and t_sim is not None
        assert t_sim == pytest.approx(t_model, abs=0.02)      # 10 ms model grid
        if sim is not None:
            assert sim.value("PID", err) == t_sim


def test_corrected_pid_separation_converges_so_the_claim_fails(builtin):
    # Hurwitz: every root of det(sI - A) has a negative real part, so E -> 0 and
    # sigma -> sigma_d; the slowest rate kp / (2 (1 + kd)) ~ 0.83 1/s leaves a factor
    # exp(-8) of the initial error after 10 s, far inside the 0.66 % band.
    res = builtin("analysis-fixed")
    _, _, A = pid_linear_model(res.scenario, res.t[:2])
    assert np.all(np.linalg.eigvals(A).real < 0)
    for name in ("analysis-fixed", "analysis-variable"):
        claim = T.claim_pid_separation_not_converging(builtin(name))
        assert not claim.holds
        assert claim.evidence["convergence_time"] < builtin(name).t[-1]


def test_printed_pid_separation_does_not_converge():
    # (3.33)-(3.34) as printed add +kp E_tau to v_l: positive feedback, the error grows
    run = T.run_scenario(_fixed_with(PID=fl.PID(variant="printed")))
    claim = T.claim_pid_separation_not_converging(run)
    assert claim.holds
    if not claim.evidence["diverged"]:
        e0 = abs(T.initial_errors("analysis-fixed")["PID"]["separation"])
        assert claim.evidence["max_abs_error"] > 10 * e0


# ----------------------------------------------------------------------------- BS


def bs_time_bounds(scenario: fl.Scenario) -> dict[str, float]:
    """Upper bounds on the BS convergence times from its Lyapunov function.

    ``V = (x^2 + y^2)/2 + c k3 theta^2 / (2 k2)`` with ``Vdot = -k1 x^2 - k2 y^2
    - (k3^2/k2) theta^2 <= -2 r V``, ``r = min(k1, k2, k3/c)``; theta(0) = 0 (the
    reference heading starts at the follower's), so ``|P_d - P_f| <= sqrt(2 V)
    <= |P_d - P_f|(0) exp(-r t)``. The separation error is at most
    ``|P_d - P_f|`` (triangle inequality); the bearing error at most
    ``asin(|P_d - P_f| / sigma_d)``.
    """
    f = scenario.follower("BS")
    bs = f.controller
    r = min(bs.k1, bs.k2, bs.k3 / scenario.c)
    lp = np.asarray(scenario.leader.pose)
    d0 = float(np.linalg.norm(desired_point(lp, f.sigma_d, f.phi_d)
                              - front_point(np.asarray(f.pose), scenario.c)))
    band_s = TOL * f.sigma_d
    band_p = f.sigma_d * math.sin(TOL * abs(f.phi_d))
    return {"separation": math.log(d0 / band_s) / r, "bearing": math.log(d0 / band_p) / r}


@pytest.mark.parametrize("name", ["analysis-fixed", "analysis-variable"])
def test_bs_settles_within_its_lyapunov_bound(builtin, name):
    res = builtin(name)
    bounds = bs_time_bounds(res.scenario)
    tab = T.convergence_table(res)
    for err in ("separation", "bearing"):
        assert tab.value("BS", err) is not None
        assert tab.value("BS", err) <= bounds[err]


@pytest.mark.parametrize("name", ["analysis-fixed", "analysis-variable"])
def test_bs_is_faster_than_pid(builtin, name):
    # BS's Lyapunov bound is below the PID's time from its exact linear model
    res = builtin(name)
    bounds = bs_time_bounds(res.scenario)
    e_s, e_p, _ = pid_linear_model(res.scenario, res.t[::10])
    f = res.scenario.follower("PID")
    t_pid = {"separation": metrics.convergence_time(res.t[::10], e_s, TOL, "desired",
                                                    f.sigma_d),
             "bearing": metrics.convergence_time(res.t[::10], e_p, TOL, "desired", f.phi_d)}
    for err in ("separation", "bearing"):
        assert bounds[err] < t_pid[err]
    ev = T.claim_bs_fastest(res).evidence
    for err in ("separation", "bearing"):
        assert ev["BS"][err] < ev["PID"][err]


# ----------------------------------------------------------------------------- ISM


def ism_on_surface_brackets(scenario: fl.Scenario) -> dict[str, tuple[float, float]]:
    """Brackets of the convergence times of ISM started on its surface (S(0) = 0).

    In the boundary layer ``S' = -(k/eps) S - d`` with ``d = L u_l`` (the leader
    term the law ignores), so ``|S| <= eps |d|max / k``. With ``I' = e = S -
    lambda I`` and ``I(0) = -e0/lambda``: ``|e - e0 exp(-lambda t)| <= 2 max|S|``.
    Here ``|d_sigma| <= v_l``, ``|d_phi| <= v_l / sigma_min + |omega_l|``.
    """
    f = scenario.follower("ISM")
    ism = f.controller
    m = scenario.leader.motion
    v_l, w_l = m.v, m.omega
    e0 = T.initial_errors(scenario)["ISM"]
    sigma_min = f.sigma_d - abs(e0["separation"]) - 0.05
    out = {}
    for err, d_max, desired in (("separation", v_l, f.sigma_d),
                                ("bearing", v_l / sigma_min + abs(w_l), f.phi_d)):
        dev = 2 * ism.epsilon * d_max / ism.k
        band = TOL * abs(desired)
        assert dev < band            # the bracket is informative
        a = abs(e0[err])
        out[err] = (math.log(a / (band + dev)) / ism.lam, math.log(a / (band - dev)) / ism.lam)
    return out


def test_ism_on_its_surface_converges_at_rate_lambda_and_bs_is_then_fastest():
    ism = fl.IntegralSlidingMode(lam=1.0, k=7.0, epsilon=0.01, start_on_surface=True)
    sc = _fixed_with(ISM=ism)
    run = T.run_scenario(sc)
    tab = T.convergence_table(run)
    brackets = ism_on_surface_brackets(sc)
    bounds = bs_time_bounds(sc)
    for err, (lo, hi) in brackets.items():
        assert lo <= tab.value("ISM", err) <= hi
        assert bounds[err] < lo            # BS's bound beats ISM's earliest possible time
    assert T.claim_bs_fastest(run).holds


# ----------------------------------------------------------------------------- chattering


def test_ism_with_sgn_chatters_at_the_start():
    # eps = 0: on S = 0 the discontinuous law must switch at every integration step
    run = T.run_scenario(_fixed_with(ISM=fl.IntegralSlidingMode(1.0, 7.0, 0.0)))
    ev = T.claim_chatter(run, window=(0.0, 0.5)).evidence
    assert ev["ISM"]["chatters"]


def test_ism_sampled_at_100_hz_chatters():
    # sampled boundary layer: S_{n+1} ~ (1 - h k / eps) S_n with h k / eps = 7 > 2:
    # unstable inside the layer, so the held input flips sign from sample to sample
    sc = fl.load_scenario("analysis-fixed").replace(sampling={"rate": 100.0})
    ism = sc.follower("ISM").controller
    assert (1 / 100.0) * ism.k / ism.epsilon > 2
    ev = T.claim_chatter(T.run_scenario(sc), window=(0.0, 0.5)).evidence
    assert ev["ISM"]["chatters"]


def test_continuous_ism_with_boundary_layer_does_not_chatter(builtin):
    # RK4 on the layer dynamics S' = -(k/eps) S with h k / eps = 0.7: amplification
    # R(-0.7) = 1 - 0.7 + 0.7^2/2 - 0.7^3/6 + 0.7^4/24 > 0, monotone, no sign flips
    res = builtin("analysis-fixed")
    ism = res.scenario.follower("ISM").controller
    z = -res.scenario.dt * ism.k / ism.epsilon
    assert 0 < 1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24 < 1
    ev = T.claim_chatter(res, window=(0.0, 0.5)).evidence
    assert not ev["ISM"]["chatters"]


def test_chattering_is_one_definition_with_its_boundary():
    """metrics.chatters: six fast reversals chatter, five do not; slow ones never do."""
    gap = fl.metrics.CHATTER_MAX_GAP
    n = fl.metrics.CHATTER_MIN_REVERSALS

    def zigzag(reversals, spacing):
        # a triangle wave with `reversals` slope reversals `spacing` s apart, then flat
        t = np.arange(0.0, (reversals + 3) * spacing, spacing / 10)
        k = np.minimum(np.floor(t / spacing), reversals + 1)
        w = np.where(k % 2 == 0, t - k * spacing, (k + 1) * spacing - t)
        w[t >= (reversals + 1) * spacing] = w[t < (reversals + 1) * spacing][-1]
        return t, w

    assert fl.metrics.chatters(*zigzag(n, 0.8 * gap))["chatters"]
    assert not fl.metrics.chatters(*zigzag(n - 1, 0.8 * gap))["chatters"]
    slow = fl.metrics.chatters(*zigzag(3 * n, 1.5 * gap))
    assert slow["reversals"] >= 3 * n - 1 and not slow["chatters"]


def test_a_turning_path_is_not_chattering_by_itself():
    """omega following a smooth reference (the path's turns) never counts."""
    t = np.linspace(0.0, 20.0, 20001)
    ref = np.sin(3.0 * t)
    assert not fl.metrics.chatters(t, ref, reference=ref)["chatters"]
    assert fl.metrics.chatters(t, ref + 0.01 * np.sign(np.sin(2 * np.pi * 50 * t)),
                               reference=ref)["chatters"]


# ----------------------------------------------------------------------------- thesis quotes

SEED = Path(__file__).resolve().parents[2] / "shared" / "seed"


def _thesis_text() -> str:
    files = sorted(SEED.glob("*.txt")) if SEED.is_dir() else []
    require(files, f"the thesis text is not at {SEED.name}/ beside the project")
    return " ".join(" ".join(f.read_text(encoding="utf-8").split()) for f in files)


def _normalised(text: str) -> str:
    return " ".join(text.split())


def test_every_claim_quotes_the_thesis_verbatim():
    text = _thesis_text()
    quotes = [(k, q.section, q.sentence) for k, q in T.THESIS_QUOTES.items()]
    quotes += [(c.figure, c.section, c.quote) for cs in T.FIGURE_CLAIMS.values() for c in cs]
    missing = [(k, sentence) for k, _, sentence in quotes if _normalised(sentence) not in text]
    assert not missing, f"quotes not found verbatim in the thesis: {missing}"


def test_no_quote_is_given_two_sections():
    sections: dict[str, set[str]] = {}
    for q in T.THESIS_QUOTES.values():
        sections.setdefault(q.sentence, set()).add(q.section)
    for cs in T.FIGURE_CLAIMS.values():
        for c in cs:
            sections.setdefault(c.quote, set()).add(c.section)
    twice = {q: s for q, s in sections.items() if len(s) > 1}
    assert not twice, twice


def test_every_evaluated_claim_carries_its_quote(builtin):
    checks = T.evaluate_claims(builtin("analysis-fixed"), builtin("analysis-variable"))
    assert set(checks) == set(T.THESIS_QUOTES) == set(T.CLAIM_LABELS)
    for key, c in checks.items():
        assert c.quote == T.THESIS_QUOTES[key].sentence and c.section


def test_the_451_chatter_claim_is_about_the_ism_alone(builtin):
    """Thesis 4.5.1 notices chattering in the ISM only, with no time window."""
    c = T.evaluate_claims(builtin("analysis-fixed"), builtin("analysis-variable"))["chatter"]
    assert "ISM" in c.claim and "BS" not in c.claim and "whole run" in c.claim
    assert c.holds == c.evidence["ISM"]["chatters"]


# ----------------------------------------------------------------------------- printed tables


def test_pid_is_not_best_on_heading_even_in_the_thesis_table_4_3(builtin):
    # printed Table 4.3: BS has the smaller ITSE (0.0145 < 0.0202) and ITAE (0.0212 < 0.1214)
    tab = T.index_table("4.3", builtin("analysis-fixed"))
    claim = T.claim_best_on(tab, "PID", source="thesis")
    assert not claim.holds
    assert claim.evidence["best"] == {"ISE": "PID", "ITSE": "BS", "IAE": "PID", "ITAE": "BS"}


def test_ism_is_best_on_separation_in_the_thesis_tables(builtin):
    # printed Tables 4.2 and 4.4: ISM has the smallest entry in every column
    tabs = {"4.2": T.index_table("4.2", builtin("analysis-fixed")),
            "4.4": T.index_table("4.4", builtin("analysis-variable"))}
    assert T.claim_ism_best_separation(tabs, source="thesis").holds


def test_the_thesis_rapidity_order_contradicts_its_own_table_4_1(builtin):
    # Table 4.1: BS settles by 0.77 s, ISM by 4 s, the PID separation never;
    # so by the later of the two times the order is BS, ISM, PID -- not "BS, PID, ISM"
    tab = T.convergence_table(builtin("analysis-fixed"))
    claim = T.claim_rapidity_order(tab, source="thesis")
    assert not claim.holds
    assert claim.evidence["order"] == ["BS", "ISM", "PID"]
    assert T.claim_bs_fastest(tab, source="thesis").holds


# --------------------------------------------------------------- "fastest" (issue 11.6)


def _times(**ctrl):
    """A Table-4.1-like ConvergenceTable from ``ISM=(d_e, h_e)`` etc. (thesis columns)."""
    rows = tuple(T.ConvergenceRow(n, None, None, *ctrl[n]) for n in T.CONTROLLERS)
    return T.ConvergenceTable("4.1", "test", "analysis-fixed", TOL, "desired", 10.0, "front",
                              rows)


def test_the_two_definitions_of_fastest_differ_where_they_should():
    # BS first on the later of its two times (0.9 < 1.0), yet the ISM is first on the
    # bearing alone (0.1 < 0.9): "response" holds, "each error" fails.
    tab = _times(ISM=(1.0, 0.1), PID=(2.0, 2.0), BS=(0.5, 0.9))
    resp = T.claim_bs_fastest(tab, source="thesis")
    each = T.claim_bs_fastest(tab, source="thesis", definition="each error")
    assert resp.holds and not each.holds
    assert resp.evidence["verdicts"] == {"response": True, "each error": False}
    assert resp.evidence["response_time"] == {"ISM": 1.0, "PID": 2.0, "BS": 0.9}
    # first on both errors implies first on the response time
    tab = _times(ISM=(1.0, 1.2), PID=(None, 2.0), BS=(0.5, 0.6))
    assert T.claim_bs_fastest(tab, source="thesis", definition="each error").holds
    assert T.claim_bs_fastest(tab, source="thesis").holds
    with pytest.raises(fl.ParameterError, match="definition"):
        T.claim_bs_fastest(tab, source="thesis", definition="mean")


def test_rapidity_and_bs_fastest_rank_by_the_same_response_time():
    tab = _times(ISM=(1.0, 0.1), PID=(2.0, 2.0), BS=(0.5, 0.9))
    assert (T.claim_rapidity_order(tab, source="thesis").evidence["response_time"]
            == T.claim_bs_fastest(tab, source="thesis").evidence["response_time"])


# --------------------------------------------------------------- slip, Table 4.1 (11.4, 11.5)


def test_mixed_slip_scores_each_row_on_its_own_followers_run():
    # the followers do not interact: the mixed reading's PID rows are the stated run's,
    # its ISM and BS rows those of the all-three slip
    stated, every, mixed = T.slip_readings()
    assert mixed["phi_d"]["PID"] == stated["phi_d"]["PID"]
    assert mixed["phi_d"]["ISM"] == mixed["phi_d"]["BS"] == T.SLIP_BEARING
    for key, err in mixed["log_error"].items():
        source = stated if key[1] == "PID" else every
        assert err == pytest.approx(source["log_error"][key], abs=1e-12)
    md = T.slip_readings_markdown([stated, every, mixed])
    assert md.count("\n") == 2 + 6 + 1 and "mean decade error" in md


def test_with_the_mixed_slip_an_initial_error_band_fits_the_printed_ism_and_bs_times():
    # The thesis' printed Table 4.1 is an independent measurement: with phi_d = 4 pi/3
    # for ISM and BS and the band 0.66 % of the initial error, our four ISM and BS
    # times fall within 25 % of its 1.89, 4.0, 0.77 and 0.65 s -- and backstepping,
    # by its response time, is then the fastest.
    v = T.standard_conditions()["4 pi/3 for ISM, BS, initial band"]
    run = T.run_scenario(v.apply("analysis-fixed"))
    tab = T.convergence_table(run, mode=v.band)
    for ctrl in ("ISM", "BS"):
        for err in ("separation", "bearing"):
            assert 0.75 <= tab.value(ctrl, err, "ratio") <= 1.25, (ctrl, err)
    assert T.claim_bs_fastest(tab).holds


# --------------------------------------------------------------- PID with v_l only (11.3)


def test_a_pid_that_feeds_forward_v_l_only_is_unstable_at_the_thesis_gains():
    # Routh-Hurwitz of the structural PID's lateral loop on a line (controllers.PID):
    # stable only if (c kp + v kd)(c ki + v kp) > (1 + c kd) v ki. At the thesis' gains
    # and the 4.5 leader speed v = 2 m/s the condition fails, so its error cannot settle.
    sc = fl.load_scenario("analysis-fixed")
    pid = sc.follower("PID").controller
    c, v = sc.c, sc.leader.motion.v
    assert not ((c * pid.kp + v * pid.kd) * (c * pid.ki + v * pid.kp)
                > (1 + c * pid.kd) * v * pid.ki)
    cond = T.standard_conditions()["PID v_l only"]
    for name in ("analysis-fixed", "analysis-variable"):
        claim = T.claim_pid_separation_not_converging(T.run_scenario(cond.apply(name)))
        assert claim.holds, name


def test_analysis_values_quote_the_conditions_the_thesis_prints_for_4_5_1():
    # thesis 4.5.1: c = 0.1 m, u_l = (2, 1), sigma_d = 1.5 m, phi_d = 2 pi/3 (120 deg);
    # gains lambda = 1, k = 7; kp, ki, kd = 2, 4, 0.2; k1, k2, k3 = 10, 2, 1
    v = T.analysis_values("analysis-fixed")
    stated = {"c": 0.1, "vl": 2.0, "wl": 1.0, "sigma-d": 1.5, "phi-d-deg": 120.0, "lam": 1.0,
              "k": 7.0, "kp": 2.0, "ki": 4.0, "kd": 0.2, "k1": 10.0, "k2": 2.0, "k3": 1.0}
    for key, value in stated.items():
        assert v[key] == pytest.approx(value), key
    # the S path starts with the leader's first segment
    seg = fl.load_scenario("analysis-variable").leader.motion.segments()
    w = T.analysis_values("analysis-variable")
    assert (w["vl"], w["wl"]) == (seg[0, 1], seg[0, 2])
    with pytest.raises(fl.ParameterError, match="ISM, PID and BS"):
        T.analysis_values("line-ism")


def test_claim_verdict_sentences_follow_the_matrix():
    def check(holds):
        return T.ClaimCheck("x", holds, {})

    matrix = {"a": {"k": check(True)}, "b": {"k": check(False)}, "c": {"k": check(True)}}
    assert T.claim_verdicts(matrix, "k") == {"holds": ["a", "c"], "fails": ["b"]}
    assert T.claim_verdict_markdown(matrix, "k") == "holds under *a*, *c*; fails under *b*"
    assert T.claim_verdict_markdown({"a": {"k": check(True)}}, "k") == \
        "holds under every condition (1)"
    assert T.claim_verdict_markdown({"a": {"k": check(False)}}, "k").startswith("holds under no")
    with pytest.raises(fl.ParameterError, match="key must be one of"):
        T.claim_verdicts(matrix, "nope")


def test_variant_effect_reads_the_records():
    recs = [{"variant": v, "table": t, "controller": c, "log_error": e}
            for v, t, c, e in (("book", "4.2", "PID", 0.5), ("axle", "4.2", "PID", 0.2),
                               ("book", "4.2", "ISM", 1.0), ("axle", "4.2", "ISM", 2.0),
                               ("book", "4.3", "BS", 0.3), ("axle", "4.3", "BS", None),
                               ("book", "4.4", "BS", 0.1), ("axle", "4.4", "BS", 0.1))]
    eff = T.variant_effect(recs, "axle")
    assert eff == {"helps": ["4.2 PID"], "spoils": ["4.2 ISM", "4.3 BS"], "same": ["4.4 BS"],
                   "best": ["4.2 PID", "4.4 BS"]}
    with pytest.raises(fl.ParameterError, match="not in the records"):
        T.variant_effect(recs, "nope")
    # a change within the margin (decades) is no change
    near = [dict(r, log_error=r["log_error"] + 0.005) if r["variant"] == "axle"
            and r["log_error"] is not None else r for r in recs]
    assert "4.4 BS" in T.variant_effect(near, "axle")["same"]
    assert "4.4 BS" in T.variant_effect(near, "axle", margin=0.001)["spoils"]


def test_ratio_spread_is_the_worst_factor_either_way():
    assert T.ratio_spread([0.8, 1.1]) == pytest.approx(1.25)
    assert T.ratio_spread([2.0, None, 0.9]) == pytest.approx(2.0)
    assert T.ratio_spread([1.0]) == 1.0
    assert T.ratio_spread([]) is None and T.ratio_spread([0.0, 1.0]) is None
