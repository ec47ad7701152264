import numpy as np
import pytest

from msslam_teach.experiments import simulate_run
from msslam_teach.viz import ErrorView, MapView, Recorder, Visualization, plot_map
from msslam_teach.world import builtin_map

WORLD = builtin_map("default")


class Counter(Visualization):
    kinds = ("estimate",)

    def __init__(self):
        super().__init__()
        self.draws = 0

    def draw(self, ax):
        self.draws += 1
        est = np.asarray(self.data["estimate"])
        if len(est):
            ax.plot(est[:, 0], est[:, 1])


def test_add_reaches_only_subscribed_kinds():
    rec = Recorder()
    c = rec.subscribe(Counter())
    rec.add("estimate", np.array([1.0, 2.0, 0.0]))
    rec.add("particles", np.zeros((5, 3)))
    assert len(c.data["estimate"]) == 1 and "particles" not in c.data
    assert len(rec.history["particles"]) == 1
    np.testing.assert_array_equal(rec.latest("estimate"), [1, 2, 0])


def test_added_arrays_are_copied():
    rec = Recorder()
    a = np.zeros(3)
    rec.add("estimate", a)
    a[0] = 5
    assert rec.latest("estimate")[0] == 0


def test_file_mode_writes_a_png_every_k_steps(tmp_path):
    rec = Recorder(mode="file", every=20, outdir=tmp_path)
    rec.subscribe(MapView(WORLD))
    simulate_run(recorder=rec)
    names = sorted(p.name for p in tmp_path.glob("*.png"))
    assert names == ["step_0020.png", "step_0040.png", "step_0060.png", "step_0064.png"]
    assert all(p.stat().st_size > 5000 for p in tmp_path.glob("*.png"))


def test_last_mode_draws_once_at_the_end():
    rec = Recorder(mode="last")
    c = rec.subscribe(Counter())
    simulate_run(recorder=rec)
    assert c.draws == 1 and len(c.data["estimate"]) == 64


def test_movie_mode_keeps_frames_and_animates():
    rec = Recorder(mode="movie", every=16)
    c = rec.subscribe(Counter())
    rec.subscribe(ErrorView())
    simulate_run(recorder=rec)
    assert len(rec.frames) == 4
    # each frame holds the data up to its step
    assert [len(f[0]["estimate"]) for f in rec.frames] == [16, 32, 48, 64]
    html = rec.animation().to_jshtml()
    assert "<img" in html or "img id" in html
    assert c.draws >= 4


def test_bad_modes():
    with pytest.raises(ValueError, match="mode"):
        Recorder(mode="cinema")
    with pytest.raises(ValueError, match="outdir"):
        Recorder(mode="file")
    with pytest.raises(ValueError, match="every"):
        Recorder(every=0)
    with pytest.raises(ValueError, match="movie"):
        Recorder(mode="last").animation()


def test_plot_map_draws_walls_corners_and_joists():
    import matplotlib.pyplot as plt

    ax = plot_map(WORLD)
    assert len(ax.lines) >= len(WORLD.walls)
    assert any(len(line.get_xdata()) == len(WORLD.corners) for line in ax.lines)
    assert ax.collections  # the joist shading
    plt.close(ax.figure)


def test_live_mode_redraws_every_k_steps(monkeypatch):
    import IPython.display

    shown = []

    class Handle:
        def update(self, fig):
            shown.append(("update", fig))

    def fake_display(fig, display_id=False):
        shown.append(("display", fig))
        return Handle()

    monkeypatch.setattr(IPython.display, "display", fake_display)
    rec = Recorder(mode="live", every=16)
    rec.subscribe(MapView(WORLD))
    simulate_run(recorder=rec)
    assert [kind for kind, _ in shown] == ["display", "update", "update", "update"]
