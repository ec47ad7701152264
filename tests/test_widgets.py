import ipywidgets as widgets
import matplotlib.pyplot as plt

from msslam_teach.viz.widgets import show_figure, static_interactive


def _fig(n):
    fig, ax = plt.subplots()
    ax.plot(range(n))
    return fig


def test_show_figure_replaces_the_output_with_one_png():
    out = widgets.Output()
    show_figure(out, _fig(3))
    show_figure(out, _fig(5))
    assert len(out.outputs) == 1
    data = out.outputs[0]["data"]
    assert "image/png" in data and len(data["image/png"]) > 1000


def test_static_interactive_redraws_on_change_without_capture():
    calls = []

    def draw(n=3, label="a"):
        calls.append((n, label))
        fig = _fig(n)
        fig.axes[0].set_title(label)
        return fig

    w = static_interactive(draw, n=widgets.IntSlider(value=3, min=1, max=9, continuous_update=False), label=widgets.Dropdown(options=["a", "b"]))
    assert calls == [(3, "a")] and w.kwargs == {"n": 3, "label": "a"}
    w.children[0].value = 7
    assert calls[-1] == (7, "a") and w.result.axes[0].lines[0].get_xdata().size == 7
    w.children[1].value = "b"
    assert w.kwargs == {"n": 7, "label": "b"} and w.result.axes[0].get_title() == "b"
    # the output widget holds exactly the latest figure, and nothing was captured by msg id
    assert len(w.out.outputs) == 1 and "image/png" in w.out.outputs[0]["data"]
    assert w.out.msg_id == ""


def test_static_interactive_takes_a_tuple_or_the_current_figure():
    w = static_interactive(lambda k=2: (_fig(k), "extra"), k=widgets.IntSlider(value=2, min=1, max=5))
    assert w.result.axes[0].lines[0].get_xdata().size == 2

    def draws_only(k=4):
        _fig(k)

    w2 = static_interactive(draws_only, k=widgets.IntSlider(value=4, min=1, max=5))
    assert w2.result.axes[0].lines[0].get_xdata().size == 4
