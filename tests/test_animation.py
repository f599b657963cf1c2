"""Kernel-free players: frame counts, offline, deterministic."""

from __future__ import annotations

import base64
import io
import re

import numpy as np
import pytest
from PIL import Image

import formation_lib as fl
from formation_lib.interactive.animation import count_frames, formation_animation, gain_scrub

FRAME = re.compile(r'frames\[(\d+)\] = "data:image/png;base64,((?:[A-Za-z0-9+/=]|\\\n)+)"')


def short(name: str, duration: float = 1.0) -> fl.Scenario:
    return fl.load_scenario(name).replace(duration=duration)


def frames(text: str) -> list[Image.Image]:
    out = []
    for _, data in FRAME.findall(text):
        out.append(Image.open(io.BytesIO(base64.b64decode(data.replace("\\\n", "")))))
    return out


def declared_frames(text: str) -> int:
    return int(re.search(r"var frames = new Array\((\d+)\);", text).group(1))


@pytest.fixture(scope="module")
def scrub():
    return gain_scrub(short("line-bs"), "k1", [2.0, 10.0, 20.0], dpi=30, figsize=(6, 3))


def test_scrub_has_one_frame_per_value(scrub):
    assert count_frames(scrub) == 3 == declared_frames(scrub)
    imgs = frames(scrub)
    assert [im.size for im in imgs] == [(180, 90)] * 3


def test_scrub_frames_differ_with_the_gain(scrub):
    a, b, c = (np.asarray(im.convert("RGB")) for im in frames(scrub))
    assert not np.array_equal(a, b) and not np.array_equal(b, c)


def test_player_is_offline_and_deterministic(scrub):
    assert "http" not in scrub and "<link" not in scrub and "fa fa-" not in scrub
    again = gain_scrub(short("line-bs"), "k1", [2.0, 10.0, 20.0], dpi=30, figsize=(6, 3))
    assert again == scrub
    ids = set(re.findall(r"_anim_img([0-9a-f]{32})", scrub))
    assert len(ids) == 1
    assert f'name="state{ids.pop()}"' in scrub


def test_two_players_have_distinct_ids(scrub):
    other = gain_scrub(short("line-bs"), "k2", [1.0, 2.0], dpi=30, figsize=(6, 3))
    ids = [set(re.findall(r"_anim_img([0-9a-f]{32})", h)) for h in (scrub, other)]
    assert ids[0].isdisjoint(ids[1])


def test_scrub_over_a_dropdown_and_a_stopped_run():
    # The printed PID variant, and a start with sigma = 0 (stops at once): still a frame each.
    text = gain_scrub(short("line-pid"), "variant", ["corrected", "printed", "structural"],
                      dpi=30, figsize=(6, 3))
    assert count_frames(text) == 3
    sc = short("line-bs")
    text = gain_scrub(sc, "x0", [-0.8, -sc.c], base_values={"y0": 0.0, "theta0_deg": 0.0},
                      dpi=30, figsize=(6, 3))
    assert count_frames(text) == 2


def test_scrub_rejects_unknown_gains():
    with pytest.raises(fl.ParameterError, match="gain must be a panel value"):
        gain_scrub(short("line-bs"), "lambda", [1.0])
    with pytest.raises(fl.ParameterError, match="at least one value"):
        gain_scrub(short("line-bs"), "k1", [])


@pytest.mark.parametrize("n", [1, 5, 12])
def test_formation_animation_frame_count(n):
    r = fl.simulate(short("circle-ism"))
    text = formation_animation(r, n_frames=n, dpi=30, figsize=(4, 3))
    assert count_frames(text) == n == declared_frames(text)
    assert "http" not in text
    assert formation_animation(r, n_frames=n, dpi=30, figsize=(4, 3)) == text


def test_formation_animation_frames_never_exceed_samples():
    r = fl.simulate(fl.load_scenario("line-bs").replace(duration=0.005))
    assert len(r.t) == 6
    assert count_frames(formation_animation(r, n_frames=50, dpi=30, figsize=(4, 3))) == 6


def test_formation_animation_rejects_zero_frames():
    r = fl.simulate(short("circle-ism"))
    with pytest.raises(fl.ParameterError, match="n_frames"):
        formation_animation(r, n_frames=0)


def test_player_states_its_smallest_text():
    """data-min-text-px is the smallest font of the figure in frame pixels: size x dpi / 72
    (the page sizes the player from it, so that the text is at least 10 px)."""
    from matplotlib.animation import FuncAnimation
    from matplotlib.figure import Figure

    from formation_lib.interactive.animation import min_text_px, offline_jshtml

    fig = Figure(figsize=(3, 2), dpi=40)
    ax = fig.add_subplot()
    ax.set_title("t", fontsize=9.0)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.text(0.5, 0.5, "small", fontsize=6.0)
    ax.text(0.2, 0.2, "hidden", fontsize=2.0, visible=False)
    line, = ax.plot([0, 1], [0, 1])
    anim = FuncAnimation(fig, lambda i: (line,), frames=2)
    assert min_text_px(fig) == pytest.approx(6.0 * 40 / 72)
    text = offline_jshtml(anim, fps=1.0, name="t")
    got = float(re.search(r'<div class="animation" data-min-text-px="([\d.]+)"', text).group(1))
    assert got == pytest.approx(6.0 * 40 / 72, abs=0.005)


def test_formation_animation_states_its_legend_size():
    """The formation player's smallest text is its legend (matplotlib's "x-small": its
    scaling of the base font size), at the player's dpi."""
    import matplotlib as mpl
    from matplotlib.font_manager import font_scalings

    r = fl.simulate(short("circle-ism"))
    text = formation_animation(r, n_frames=2, dpi=30, figsize=(4, 3))
    got = float(re.search(r'data-min-text-px="([\d.]+)"', text).group(1))
    want = font_scalings["x-small"] * mpl.rcParams["font.size"] * 30 / 72
    assert got == pytest.approx(want, abs=0.005)
