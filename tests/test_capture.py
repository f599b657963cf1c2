"""interactive.capture: the function's output is captured in the kernel and becomes the Output
widget's state (issue 14: no client round trip while a cell runs)."""
import pytest

from formation_lib.interactive.capture import capture_outputs, panel

W = pytest.importorskip("ipywidgets")


def talker(x=1):
    print("first", x)
    print("second")
    if x < 0:
        raise ValueError("x must be >= 0")
    return None


def test_capture_keeps_order_and_merges_consecutive_prints():
    out = capture_outputs(talker, x=2)
    assert out == [{"output_type": "stream", "name": "stdout", "text": "first 2\nsecond\n"}]


def test_capture_turns_an_exception_into_a_traceback_on_stderr():
    out = capture_outputs(talker, x=-1)
    assert [o["name"] for o in out] == ["stdout", "stderr"]
    assert "ValueError: x must be >= 0" in out[1]["text"]


def test_capture_shows_a_figure_left_open_and_closes_it():
    plt = pytest.importorskip("matplotlib.pyplot")

    def draw():
        plt.figure()
        plt.plot([0, 1])

    before = len(plt.get_fignums())
    capture_outputs(draw)
    assert len(plt.get_fignums()) == before


def test_capture_leaves_figures_opened_before_alone():
    """A figure another cell (or test) left open is not the panel's: not shown, not closed."""
    plt = pytest.importorskip("matplotlib.pyplot")
    earlier = plt.figure()
    try:
        out = capture_outputs(talker, x=2)
        assert out == [{"output_type": "stream", "name": "stdout", "text": "first 2\nsecond\n"}]
        assert plt.fignum_exists(earlier.number)
    finally:
        plt.close(earlier)


def test_panel_sets_the_output_state_and_updates_on_change():
    widget = panel(talker, x=W.IntSlider(value=1, min=-1, max=3))
    assert widget.out.outputs[0]["text"] == "first 1\nsecond\n"
    assert widget.out.msg_id == ""  # outputs never routed through the client
    widget.children[0].value = 3
    assert widget.out.outputs[0]["text"] == "first 3\nsecond\n"
    widget.children[0].value = -1
    assert "ValueError" in widget.out.outputs[-1]["text"]
