"""Every control of every live panel carries its one-line meaning (issue 27, item 8).

The book's panels print each control's unit and meaning beside it (a tooltip never shows
on a phone); both come from ``panel_spec``. A control added without a line fails here.
"""

from __future__ import annotations

import pytest

import formation_lib as fl
from formation_lib.interactive.params import CONTROL_HELP, control_help, panel_spec

KINDS = ("ism", "pid", "backstepping")


@pytest.mark.parametrize("name", sorted(fl.builtin_scenarios()))
def test_every_control_has_a_one_line_meaning(name):
    sc = fl.load_scenario(name)
    for kind in {f.controller.spec_kind for f in sc.followers}:
        for c in panel_spec(sc, kind)["controls"]:
            assert c["help"], f"{name}/{kind}: control {c['key']} has no meaning"
            assert "\n" not in c["help"] and len(c["help"]) <= 110, c["help"]


def test_a_kind_dependent_meaning_is_the_kind_s_own():
    assert control_help("variant", "pid") != control_help("variant", "backstepping")
    assert "(3.40)" in control_help("variant", "backstepping")
    assert control_help("no such control", "ism") == ""
    assert all(isinstance(v, str) or set(v) <= set(KINDS) for v in CONTROL_HELP.values())
