"""Edge values at the public functions: NaN, wrong shapes, numpy numbers (the API probe).

Each case failed before its fix: a NaN passed a ``<= 0`` check and came back as NaN, a
pose of two entries was a bare ``IndexError``, a numpy number in a scenario was "not a
number", a controller gain given as a numpy scalar reached ``Scenario.to_json`` as a
string, ...
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import formation_lib as fl
from formation_lib import geometry as geo
from formation_lib import kinematics as kin
from formation_lib import model

NAN = float("nan")
P_L, P_F = (0.0, 0.0, 0.0), (-1.0, 0.0, 0.0)


# --- geometry, model, kinematics: NaN and shapes -----------------------------------------

@pytest.mark.parametrize("call, field", [
    (lambda: geo.separation_bearing(P_L, P_F, NAN), "c"),
    (lambda: geo.separation_bearing(P_L, P_F, np.array([0.1, NAN])), "c"),
    (lambda: geo.separation_bearing(P_L, (NAN, 0.0, 0.0), 0.1), "follower_pose"),
    (lambda: geo.separation_bearing(P_L, P_F, 0.1, sigma_min=-1.0), "sigma_min"),
    (lambda: geo.separation_bearing(P_L, P_F, "0.1"), "c"),
    (lambda: geo.separation_bearing(P_L, P_F, None), "c"),
    (lambda: geo.desired_point(P_L, NAN, 0.0), "sigma_d"),
    (lambda: geo.desired_point(P_L, 1.0, math.inf), "phi_d"),
    (lambda: geo.desired_point((0.0, 0.0), 1.0, 0.0), "leader_pose"),
    (lambda: geo.formation_errors(P_L, P_F, 0.0, 0.0, 0.1), "sigma_d"),
    (lambda: geo.formation_errors(P_L, P_F, NAN, 0.0, 0.1), "sigma_d"),
    (lambda: geo.follower_frame_errors(P_L, P_F, 1.0, NAN, 0.1), "phi_d"),
    (lambda: geo.leader_frame_errors(P_L, P_F, -1.0, 0.0, 0.1), "sigma_d"),
    (lambda: geo.pose_from_separation_bearing(P_L, 0.0, 0.0, 0.0, 0.1), "sigma"),
    (lambda: geo.pose_from_separation_bearing(P_L, 1.0, 0.0, 0.0, NAN), "c"),
    (lambda: model.F_matrix(NAN, 0.0, 0.1), "sigma"),
    (lambda: model.F_inverse(1.0, 0.0, NAN), "c"),
    (lambda: model.F_matrix(1.0, 0.0, math.inf), "c"),
    (lambda: model.L_matrix(NAN, 0.0), "sigma"),
    (lambda: kin.front_point(P_L, np.array([0.1, 0.0])), "c"),
    (lambda: kin.front_point(P_L, np.array([NAN, 0.1])), "c"),
    (lambda: kin.front_point((0.0, 0.0), 0.1), "pose"),
    (lambda: kin.unicycle_rhs((0.0, 0.0), (1.0, 0.0)), "pose"),
    (lambda: kin.front_point_velocity(P_L, (1.0,), 0.1), "u"),
    (lambda: kin.front_point_velocity(P_L, (1.0, 0.0), NAN), "c"),
    (lambda: kin.velocity_map(0.0, NAN), "c"),
    (lambda: kin.inverse_velocity_map(0.0, NAN), "c"),
    (lambda: kin.exact_step(P_L, (1.0, 1.0), True), "dt"),
    (lambda: kin.exact_step(P_L, (1.0, 1.0), "0.1"), "dt"),
    (lambda: kin.exact_step(P_L, (1.0, 1.0), np.array([0.1, 0.2])), "dt"),
])
def test_a_bad_argument_is_refused_naming_it(call, field):
    with pytest.raises(ValueError) as info:  # ParameterError or SingularConfiguration
        call()
    assert isinstance(info.value, (fl.ParameterError, fl.SingularConfiguration))
    assert str(info.value).startswith(f"{field} must"), str(info.value)


def test_integrate_constant_of_no_times_is_no_poses():
    assert kin.integrate_constant(P_L, (1.0, 0.5), []).shape == (0, 3)
