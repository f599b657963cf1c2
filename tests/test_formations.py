"""Formation builders and string-stability helpers.

Expected values come from geometry and from the control laws at ``t = 0``:

* a slot's ``(sigma_d, phi_d)`` is the polar form of (slot - leader's axle centre),
  the axle ``c`` behind the leader's slot when the formation moves straight;
* a follower placed in its slot, heading like the leader, has zero errors;
  backstepping and the corrected PID feed the leader's motion forward, so on a
  straight line such a formation is an equilibrium (errors stay at rounding level);
* backstepping at ``t = 0`` in a column whose head is ``dy`` off its slot: the head
  commands ``omega_1 = -k2 dy / c`` (``y_fe = -dy``, every other error 0), and each
  robot behind it, in formation with its leader (``alpha = 0``, ``phi_d = pi``),
  commands ``omega_k = sigma_d omega_{k-1} cos(pi) / c = -(sigma_d / c) omega_{k-1}``:
  the angular velocity is amplified ``sigma_d / c`` times per link.
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np
import pytest

import formation_lib as fl
from formation_lib.errors import ParameterError
from formation_lib.studies import formations as fm

BS = fl.Backstepping(k1=10.0, k2=2.0, k3=1.0)
PID = fl.PID(kp=2.0, ki=4.0, kd=0.2)
ISM = fl.IntegralSlidingMode(lam=1.0, k=7.0, epsilon=0.01)
BUILDERS = [fm.line_abreast, fm.wedge, fm.column, fm.tree]


def test_slot_geometry_column_and_line():
    c, s = 0.1, 0.6
    sd, pd = fm.slot_geometry([(-s, 0.0), (-2 * s, 0.0)], [-1, 0], c)
    # head: from the root's axle (origin) to (-s, 0); second: from the head's axle (-s - c, 0)
    np.testing.assert_allclose(sd, [s, s - c])
    np.testing.assert_allclose(pd, [math.pi, math.pi])
    sd, pd = fm.slot_geometry([(0.0, s), (0.0, 2 * s)], [-1, 0], c)
    np.testing.assert_allclose(sd, [s, math.hypot(c, s)])
    np.testing.assert_allclose(pd, [math.pi / 2, math.atan2(s, c)])


def test_slot_geometry_rejects_bad_topology_and_singular_slot():
    with pytest.raises(fl.ParameterError, match="parents"):
        fm.slot_geometry([(0, 1), (0, 2)], [-1, 1], 0.1)
    with pytest.raises(fl.ParameterError, match="sigma_d = 0"):
        fm.slot_geometry([(0.0, 0.0)], [-1], 0.1)


@pytest.mark.parametrize("builder", BUILDERS, ids=lambda b: b.__name__)
@pytest.mark.parametrize("n", [1, 2, 7, 12, 20])
def test_builders_start_in_formation_with_distinct_slots(builder, n):
    sc = builder(n, BS, spacing=0.6, duration=0.01)
    assert len(sc.followers) == n
    r = fl.simulate(sc)
    np.testing.assert_allclose(r.e_sigma[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(r.e_phi[0], 0.0, atol=1e-12)
    fp = np.array([r[f].front_point[0] for f in r.robots])
    gaps = [np.linalg.norm(a - b) for a, b in combinations(fp, 2)]
    # slots are at least 0.6 apart except the wedge's arms (rows 2 s sin(a) apart at least)
    low = 0.6 * (min(1.0, 2 * math.sin(math.radians(35))) if builder is fm.wedge else 1.0)
    assert min(gaps) >= low - 1e-9


@pytest.mark.parametrize("builder", BUILDERS, ids=lambda b: b.__name__)
@pytest.mark.parametrize("ctrl", [BS, PID], ids=["BS", "PID"])
def test_formation_is_an_equilibrium_on_a_line(builder, ctrl):
    r = fl.simulate(builder(10, ctrl, duration=3.0, dt=0.002))
    assert np.max(np.abs(r.e_sigma)) < 1e-9
    assert np.max(np.abs(r.e_phi)) < 1e-9
    assert np.max(fm.position_errors(r)) < 1e-9


def test_line_abreast_star_slots_and_chain_topology():
    sc = fm.line_abreast(4, BS, spacing=0.5)
    for f, (sd, pd) in zip(sc.followers, [(0.5, 1), (0.5, -1), (1.0, 1), (1.0, -1)]):
        assert f.leader == "leader"
        assert f.sigma_d == pytest.approx(sd)
        assert f.phi_d == pytest.approx(pd * math.pi / 2)
    ch = fm.line_abreast(4, BS, spacing=0.5, topology="chain")
    assert [f.leader for f in ch.followers] == ["leader", "leader", "F1", "F2"]
    assert ch.followers[2].sigma_d == pytest.approx(math.hypot(0.1, 0.5))


def test_wedge_arms_and_tree_parents():
    a = math.radians(30)
    sc = fm.wedge(4, BS, spacing=1.0, half_angle=a)
    assert [f.leader for f in sc.followers] == ["leader", "leader", "F1", "F2"]
    assert sc.followers[0].phi_d == pytest.approx(math.pi - a)
    assert sc.followers[1].phi_d == pytest.approx(-(math.pi - a))
    t = fm.tree(6, BS, branching=2)
    assert [f.leader for f in t.followers] == ["leader", "leader", "F1", "F1", "F2", "F2"]
    assert fm.chain_of(t, "F5") == ("leader", "F2", "F5")


def test_chain_of_and_column_topologies():
    sc = fm.column(4, BS)
    assert fm.chain_of(sc, "F4") == ("leader", "F1", "F2", "F3", "F4")
    star = fm.column(4, BS, topology="star")
    assert all(f.leader == "leader" for f in star.followers)
    np.testing.assert_allclose([f.sigma_d for f in star.followers], [0.6, 1.2, 1.8, 2.4])


def test_position_error_law_of_cosines():
    sc = fm.wedge(6, PID, offset=(-0.3, 0.2, 0.3), duration=2.0)
    r = fl.simulate(sc)
    err = fm.position_errors(r)
    sd = np.array([f.sigma_d for f in (sc.follower(n) for n in r.followers)])
    pd = np.array([f.phi_d for f in (sc.follower(n) for n in r.followers)])
    expected = np.sqrt(np.maximum(r.sigma ** 2 + sd ** 2 - 2 * r.sigma * sd * np.cos(r.phi - pd),
                                  0.0))
    np.testing.assert_allclose(err, expected, atol=1e-9)
    peaks = fm.peak_errors(r)
    np.testing.assert_allclose(peaks, err.max(axis=0))
    assert np.all(fm.peak_errors(r, t_start=1.0) <= peaks)


def test_backstepping_column_amplifies_omega_by_sigma_d_over_c():
    n, s, c, dy, k2 = 8, 0.6, 0.1, 0.3, 2.0
    offsets = np.zeros((n, 3))
    offsets[:, 1] = dy
    sc = fm.column(n, BS, spacing=s, c=c, offsets=offsets, duration=0.002, dt=0.002)
    r = fl.simulate(sc)
    w1 = -k2 * dy / c
    expected = w1 * (-(s - c) / c) ** np.arange(n)
    np.testing.assert_allclose(r.inputs[0, 1:, 1], expected, rtol=1e-9)
    np.testing.assert_allclose(r.inputs[0, 1:, 0], 1.0, rtol=1e-9)


def test_chain_response_star_keeps_the_error_at_the_head():
    cr = fm.chain_response(BS, n_followers=5, head_offset=(0.0, 0.2), topology="star",
                           duration=3.0)
    assert cr.peaks[0] == pytest.approx(0.2, rel=1e-9)
    assert np.max(cr.peaks[1:]) < 1e-9


def test_chain_response_only_the_head_starts_off():
    cr = fm.chain_response(BS, n_followers=4, head_offset=(0.0, 0.1), duration=1.0,
                           extra={"limits": {"omega_max": 6.0}})
    np.testing.assert_allclose(cr.errors[0], [0.1, 0, 0, 0], atol=1e-12)
    assert cr.names == ("F1", "F2", "F3", "F4")
    np.testing.assert_allclose(cr.ratios, cr.peaks[1:] / cr.peaks[:-1])
    assert np.all(cr.peak_omega <= 6.0 + 1e-12)


def test_amplification_and_bad_inputs():
    np.testing.assert_allclose(fm.amplification([1.0, 0.5, 0.25]), [0.5, 0.5])
    with pytest.raises(fl.ParameterError):
        fm.amplification([0.0, 1.0])
    with pytest.raises(fl.ParameterError, match="n_followers"):
        fm.column(0, BS)
    with pytest.raises(fl.ParameterError, match="spacing"):
        fm.line_abreast(3, BS, spacing=-1.0)
    with pytest.raises(fl.ParameterError, match="half_angle"):
        fm.wedge(3, BS, half_angle=2.0)
    with pytest.raises(fl.ParameterError, match="topology"):
        fm.column(3, BS, topology="ring")
    with pytest.raises(fl.ParameterError, match="controller"):
        fm.column(3, [BS, BS])


def test_jitter_is_seeded():
    a = fm.tree(5, ISM, jitter=(0.05, 0.1), seed=3)
    b = fm.tree(5, ISM, jitter=(0.05, 0.1), seed=3)
    c = fm.tree(5, ISM, jitter=(0.05, 0.1), seed=4)
    assert a.to_dict() == b.to_dict()
    assert a.to_dict() != c.to_dict()


def test_chain_trend_words_at_their_boundaries():
    from formation_lib.studies.formations import chain_trend
    assert chain_trend([1.0, 1.21, 1.39, 1.41]) == "grows"      # the first equal to the head
    assert chain_trend([1.0, 1.0]) == "changes"                 # nothing grows or shrinks
    assert chain_trend([0.7, 0.47, 0.31]) == "shrinks"
    assert chain_trend([0.7, 0.7]) == "changes"                 # one step equal: not shrinking
    assert chain_trend([1.2, 1.1]) == "changes"
    with pytest.raises(ParameterError, match="peaks"):
        chain_trend([])
