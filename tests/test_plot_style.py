"""One style table for the matplotlib figures and the live plots (accessibility issue, item 4).

Colour is never the only cue: the leader and the three controllers differ by line style and
marker too, the colours keep a 3:1 contrast on white (WCAG 1.4.11, graphics), and the live
plots read the same table from ``book/_static/fl-style.mjs``.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

from formation_lib import plotting  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ROLES = ("leader", "ISM", "PID", "BS")


def relative_luminance(hex_color: str) -> float:
    """WCAG 2.1 relative luminance of an sRGB colour ``#RRGGBB``."""
    rgb = [int(hex_color[i:i + 2], 16) / 255.0 for i in (1, 3, 5)]
    lin = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in rgb]
    return 0.2126 * lin[0] + 0.7152 * lin[1] + 0.0722 * lin[2]


def contrast_on_white(hex_color: str) -> float:
    return (1.0 + 0.05) / (relative_luminance(hex_color) + 0.05)


def test_contrast_formula_against_known_values():
    # black on white is 21:1, white on white 1:1 (WCAG's definition)
    assert contrast_on_white("#000000") == pytest.approx(21.0)
    assert contrast_on_white("#FFFFFF") == pytest.approx(1.0)


def test_roles_differ_by_more_than_colour():
    styles = [plotting.robot_style(r) for r in ROLES]
    assert len({s["color"] for s in styles}) == len(ROLES)
    assert len({tuple(s["dashes"]) for s in styles}) == len(ROLES), "line styles must differ"
    assert len({s["marker"] for s in styles}) == len(ROLES), "markers must differ"


@pytest.mark.parametrize("index", range(8))
def test_every_colour_has_graphics_contrast(index):
    for role in ROLES:
        assert contrast_on_white(plotting.robot_style(role)["color"]) >= 3.0, role
    c = plotting.robot_style(f"follower{index}", index)["color"]
    assert contrast_on_white(c) >= 3.0, c


def test_controller_colours_are_okabe_ito():
    palette = set(plotting.OKABE_ITO.values())
    assert all(plotting.robot_style(r)["color"] in palette for r in ROLES)


def test_live_plots_module_is_current():
    committed = (ROOT / "book" / "_static" / "fl-style.mjs").read_text(encoding="utf-8")
    assert committed == plotting.style_module_js(), (
        "book/_static/fl-style.mjs is stale: run "
        "`python -c 'import formation_lib.plotting as p; p.write_style_module()'`")


def test_figures_use_the_styles():
    import formation_lib as fl

    sc = fl.load_scenario("analysis-fixed")
    res = fl.simulate(sc.replace(duration=1.0))
    fig = plotting.plot_errors(res)
    lines = {ln.get_label(): ln for ln in fig.axes[1].get_lines() if not
             ln.get_label().startswith("_")}
    for name, line in lines.items():
        k = list(res.followers).index(name)
        st = plotting.robot_style(name, k)
        assert matplotlib.colors.to_hex(line.get_color()).lower() == st["color"].lower()
        assert line.get_marker() == st["marker"]
    matplotlib.pyplot.close(fig)
