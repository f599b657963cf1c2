"""Directed rounding for "at least" and "at most" (issue 19: a bound printed by the
nearest rounding can be false, "at least 1.29 m" of 1.285 m)."""

import math

import pytest

from formation_lib.interactive.display import lower_bound, upper_bound


@pytest.mark.parametrize("x", [1.2850339, 0.2345964, 3.0001, -1.2850339, 1e-3 + 3e-7])
@pytest.mark.parametrize("decimals", [0, 2, 3])
def test_bounds_enclose_the_value_within_one_step(x, decimals):
    lo, hi = lower_bound(x, decimals), upper_bound(x, decimals)
    step = 10.0 ** -decimals
    assert lo <= x <= hi
    assert x - lo < step + 1e-12 and hi - x < step + 1e-12
    assert math.isclose(hi - lo, step, rel_tol=1e-9)


def test_the_direction_is_what_nearest_rounding_gets_wrong():
    # nearest rounding turns 1.285 into 1.29 (above the value: false "at least")
    assert f"{1.2850339:.2f}" == "1.29"
    assert lower_bound(1.2850339, 2) == 1.28
    # and 0.0014 into 1e-03 (below the value: false "no more than")
    assert f"{0.0014138:.0e}" == "1e-03"
    assert upper_bound(0.0014138, 3) == 0.002


def test_a_value_on_a_step_is_refused_not_guessed():
    with pytest.raises(ValueError, match="last bit"):
        lower_bound(1.28, 2)
    with pytest.raises(ValueError, match="decimals"):
        upper_bound(1.0, -1)
    with pytest.raises(ValueError, match="not finite"):
        lower_bound(math.nan, 2)


@pytest.mark.parametrize("x, spec", [(1.007487299737352, ".1f"), (0.6611341249209434, ".2f"),
                                     (8.768963538836466e-08, ".0e"), (-0.0004, ".3f"),
                                     (2.026287986222352, ".3g")])
def test_glue_shown_stores_what_the_text_prints(monkeypatch, x, spec):
    from formation_lib.interactive import display

    glued = {}
    monkeypatch.setattr(display, "_glue", lambda key, value: glued.__setitem__(key, value))
    shown = display.glue_shown("k", x, spec)
    assert glued == {"k": shown}
    # the page formats the glued figure with the same spec: the same text as the value,
    # and the same text after a change in the sixth digit
    assert format(shown, spec) == display.stable_format(x, spec)
    assert display.glue_shown("k", x * (1 + 5e-7), spec) == shown


def test_glue_shown_refuses_a_value_at_a_rounding_boundary_and_an_unknown_spec(monkeypatch):
    from formation_lib.interactive import display

    monkeypatch.setattr(display, "_glue", lambda key, value: None)
    with pytest.raises(ValueError, match="rounding boundary"):
        display.glue_shown("k", 1.2850000001, ".2f")
    # by default a move of 1e-5 relative must keep the digits: 3e-6 above a boundary is
    # too close (runs with actuator limits have moved by 1.2e-6 with the kernel's last bits)
    with pytest.raises(ValueError, match="rounding boundary"):
        display.glue_shown("k", 1.285 * (1 + 3e-6), ".2f")
    assert display.glue_shown("k", 1.285 * (1 + 3e-6), ".2f", rtol=1e-6) == 1.29
    with pytest.raises(ValueError, match="spec"):
        display.glue_shown("k", 0.5, ".1%")
