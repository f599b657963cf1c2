"""simulate_batch's stacked member arrays (simulator._members) against one Formation each.

``_members`` builds the kernel arrays of a whole batch without one
:class:`~formation_lib.simulator.Formation` per member. The second method is the
per-member path it replaced: :meth:`Formation.from_scenario` of every member, stacked.
The two must agree bit for bit (``assert_array_equal`` and the same bytes), on every
built-in scenario, with gains, poses, geometry, ``c``, a model ``c``, realism tables,
sampling with noise and delay, obstacles and user-written laws varied between members.
A member that breaks the shared structure is refused with its index in the message.
"""

from __future__ import annotations

import numpy as np
import pytest

import formation_lib as fl
from formation_lib import simulator as S

NAMES = ("X0", "P", "SD", "PD", "C", "EXT", "NOISE")


def reference(scs):
    """The arrays as stacked from one Formation per member (the old path)."""
    forms = [S.Formation.from_scenario(s) for s in scs]
    n_noise = max(f.noise.shape[0] for f in forms)
    noise = np.zeros((len(forms), n_noise, len(forms[0].names), 3))
    for b, f in enumerate(forms):
        noise[b, :f.noise.shape[0]] = f.noise
    return (np.stack([f.poses for f in forms]), np.stack([f.params for f in forms]),
            np.stack([f.sigma_d for f in forms]), np.stack([f.phi_d for f in forms]),
            np.stack([f.c for f in forms]), np.stack([f.ext for f in forms]), noise)


def assert_same(scs):
    f0, *got = S._members(scs)
    want = reference(scs)
    ref0 = S.Formation.from_scenario(scs[0])
    assert f0.names == ref0.names
    np.testing.assert_array_equal(f0.parent, ref0.parent)
    np.testing.assert_array_equal(f0.kind, ref0.kind)
    for name, a, b in zip(NAMES, got, want):
        assert a.shape == b.shape and a.dtype == b.dtype, name
        assert a.tobytes() == b.tobytes(), name  # bits, -0.0 and NaN included


def variations(sc: fl.Scenario, n: int = 5, seed: int = 7) -> list[fl.Scenario]:
    """``n`` members of ``sc`` with each follower's gains, pose and geometry redrawn."""
    rng = np.random.default_rng(seed)
    out = [sc]
    for _ in range(n - 1):
        m = sc
        for f in sc.followers:
            ctrl = f.controller
            gains = {k: float(v) * rng.uniform(0.5, 1.5) for k, v in ctrl.spec().items()
                     if k in ("lam", "k", "kp", "ki", "kd", "k1", "k2", "k3")}
            x, y, th = f.pose
            m = m.with_follower(f.name, controller=ctrl.replace(**gains),
                                pose=[x + rng.normal(0, 0.1), y, th + rng.normal(0, 0.1)],
                                sigma_d=f.sigma_d * rng.uniform(0.9, 1.1),
                                phi_d=f.phi_d + rng.normal(0, 0.1))
        out.append(m)
    return out


@pytest.mark.parametrize("name", sorted(fl.builtin_scenarios()))
def test_members_equal_one_formation_each(name):
    sc = fl.load_scenario(name)
    assert_same([sc])
    assert_same(variations(sc))
    assert_same([sc] * 3)  # shared objects: the cached paths


def test_members_with_realism_and_geometry():
    sc = fl.load_scenario("analysis-fixed")
    scs = variations(sc, 4)
    scs[1] = scs[1].with_follower("ISM", limits={"v_max": 2.5, "omega_max": 3.0})
    scs[2] = scs[2].with_follower("PID", c_model=0.12, c=0.2,
                                  disturbance={"v_bias": 0.1, "v_amplitude": 0.05,
                                               "frequency": 1.0})
    scs[3] = scs[3].replace(c=0.15).with_follower("BS", controller=fl.Backstepping(
        k1=2.0, k2=3.0, k3=1.0, variant="printed"))
    assert_same(scs)


def test_members_sampled_with_noise_and_obstacles():
    sc = fl.load_scenario("analysis-fixed").replace(duration=1.0)
    data = sc.to_dict()
    data["sampling"] = {"rate": 50.0, "delay": 0.02}
    data["noise"] = {"position_std": 0.01, "heading_std": 0.01, "seed": 3}
    sampled = fl.scenario_from_dict(data)
    scs = variations(sampled, 3)
    scs[2] = scs[2].replace(noise=None)
    assert_same(scs)
    noise = S._members(scs)[-1]
    assert noise.shape[1] > 0 and np.any(noise[0] != 0) and not np.any(noise[2])
    data = sc.to_dict()
    data["obstacles"] = [{"center": [3.0, 1.0], "radius": 0.3}]
    assert_same(variations(fl.scenario_from_dict(data), 3))


def test_members_with_a_user_law():
    sc = fl.load_scenario("analysis-fixed").replace(duration=1.0)
    law = fl.FunctionLaw(lambda t, pf, pl, ul, zd, c, st: ((1.0, 0.0), ()), name="constant")
    assert_same([sc.with_follower("BS", controller=law), sc.with_follower("BS", controller=law)])


def test_members_in_another_file_order():
    """A chain listed backwards has the same topological order (the same batch); three
    followers of the leader listed backwards do not (refused, as by the old check)."""
    chain = fl.load_scenario("circle-bs").replace(duration=1.0)
    data = chain.to_dict()
    data["followers"] = data["followers"][::-1]
    assert_same([chain, fl.scenario_from_dict(data)])
    star = fl.load_scenario("analysis-fixed").replace(duration=1.0)
    data = star.to_dict()
    data["followers"] = data["followers"][::-1]
    with pytest.raises(fl.ScenarioError, match=r"same robots and leaders \(member 1, "):
        S._members([star, fl.scenario_from_dict(data)])


def test_a_member_that_differs_is_named():
    a = fl.load_scenario("analysis-fixed").replace(duration=1.0)
    b = a.with_follower("BS", controller=fl.PID())
    with pytest.raises(fl.ScenarioError, match=r"controller kinds \(member 2, "):
        fl.simulate_batch([a, a, b])
    with pytest.raises(fl.ScenarioError, match=r"dt.*\(member 1, .*dt 0.002 s"):
        fl.simulate_batch([a, a.replace(dt=0.002)])
    data = a.to_dict()
    data["followers"][2]["leader"] = "ISM"
    with pytest.raises(fl.ScenarioError, match=r"same robots and leaders \(member 1, "):
        fl.simulate_batch([a, fl.scenario_from_dict(data)])
