"""Kernel-free twins of chapters 1-4 and 9, and the in-place redraws behind their panels.

Building every twin in full is the book build's job (tests/test_book.py
checks the real pages); here each twin's grid is checked against what it
claims, and only the frames a check needs are drawn: the default setting and,
for every control, one other value of it.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from msslam_teach.viz import drift
from msslam_teach.viz import grid_panels as gp
from msslam_teach.viz import lab_panels as lp
from msslam_teach.viz import world_panel as wp
from msslam_teach.viz.plots import InPlaceCanvas, encode_frame, nice_bound
from msslam_teach.viz.twin import Frame, Twin

BUDGET = 4_000_000  # bytes a page may gain


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def _draw(twin: Twin, **change):
    """The frame(s) of one setting: the defaults with ``change`` applied."""
    values = {c.name: c.value for c in twin.settings}
    values.update(change)
    got = twin.draw(**twin.fixed, **values)
    return list(got) if twin.player is not None else [got]


def _pixels(frame: Frame) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(frame.png)).convert("RGB"))


def _check_twin(twin: Twin, grid: dict, frames_per_run: int = 1, words=()):
    """The twin offers exactly ``grid``; every control changes the picture; alt texts are specific; size fits."""
    assert {c.name: c.values for c in twin.settings} == grid
    runs = int(np.prod([len(v) for v in grid.values()]))
    assert len(twin.combinations()) == runs
    if twin.player is not None:
        assert len(twin.player.values) == frames_per_run
    base = _draw(twin)
    assert all(isinstance(f, Frame) and f.png[:8] == b"\x89PNG\r\n\x1a\n" for f in base)
    assert len(base) == frames_per_run
    drawn = list(base)
    for c in twin.settings:
        other = next(v for v in c.values if v != c.value)
        changed = _draw(twin, **{c.name: other})
        # the picture and its alt text follow every control
        assert [f.png for f in changed] != [f.png for f in base], f"{c.name} does not change the frames"
        assert any(a.alt != b.alt for a, b in zip(changed, base)), f"{c.name} does not change the alt texts"
        drawn += changed
    for f in drawn:
        assert len(f.alt) > 80 and (f.width, f.height) == _pixels(f).shape[1::-1]
    for w in words:
        assert any(w in f.alt for f in drawn), w
    # the page: every frame base64-encoded (4/3) plus the controls; estimated from the frames drawn
    mean = np.mean([len(f.png) for f in drawn])
    assert mean * runs * frames_per_run * 4 / 3 + 20_000 < BUDGET
    return base


def test_drift_twin():
    base = _check_twin(
        drift.drift_twin(),
        {"encoder_sigma": (0.0, 0.5, 1.0, 2.0), "gyro_sigma": (0.0, 0.005, 0.02, 0.05)},
        words=("encoder σ 1 in", "gyro σ 0.005 rad", "dashed blue"),
    )
    # no noise at all: the alt text says the runs end on the truth
    (still,) = _draw(drift.drift_twin(), encoder_sigma=0.0, gyro_sigma=0.0)
    assert "ending at 0.0 in on average" in still.alt and "ending at 0.0 in" not in base[0].alt


def test_world_twin_places_and_noise():
    twin = wp.world_twin()
    _check_twin(twin, {"place": tuple(wp.PLACES), "ir_sigma": (0.0, 1.0, 2.5, 5.0), "light_sigma": (0.1, 0.5)}, words=("facing 20°", "exactly on the walls"))
    (corner,) = _draw(twin, place="lower-left corner")
    assert "beacon is beyond the sensor's range" in corner.alt
    (box,) = _draw(twin, place="beside the box")
    assert "(85, 35) in, facing 180°" in box.alt


def test_bayes1d_twin_plays_each_run():
    twin = gp.bayes1d_twin()
    base = _check_twin(
        twin,
        {"floor": ("joists", "boards"), "sensor": tuple(gp.BAYES1D_SENSORS), "motion_sigma": (0.3, 1.5)},
        frames_per_run=len(gp.BAYES1D_STEPS),
        words=("irregular boards", "regular joists", "joist sensor off"),
    )
    # the player: one frame per step shown, all different, step 0 flat
    assert len({f.png for f in base}) == len(base)
    assert "step 0 of 40" in base[0].alt and "flat" in base[0].alt
    assert [f"step {k} of 40" in f.alt for k, f in zip(gp.BAYES1D_STEPS, base)] == [True] * len(base)
    # with a sharp sensor on the boards the belief has gathered near the truth by the last step
    assert "1 peak" in base[-1].alt
    assert twin.player.texts[-1] == "step 40"


def test_fusion_twin_rules_and_maps():
    twin = gp.fusion_twin()
    _check_twin(
        twin,
        {"place": tuple(gp.FUSION_PLACES), "rule": ("sum", "weighted", "product"), "joist": (False, True), "light": (False, True)},
        words=("weighted rule", "orange cross"),
    )
    (no_light,) = _draw(twin, light=False)
    assert "light switched off and blank" in no_light.alt and "of the ir, joist, encoder maps" in no_light.alt


def test_calibration_twin_in_full():
    twin = lp.calibration_twin()
    _check_twin(twin, {"offset": tuple(lp.CALIBRATION_OFFSETS), "turn_degrees": (90.0, 180.0, 270.0, 360.0), "noise": (0.0, 2.0, 8.0)}, words=("too short",))
    frames = twin.frames()
    assert len(frames) == 24 and len({f.alt for f in frames}) == 24
    # half a turn or more always fits; a quarter turn with a clean or 2-µT sensor is refused
    for combo, f in zip(twin.combinations(), frames):
        if combo["turn_degrees"] >= 180.0:
            assert "too short" not in f.alt and "fitted circle" in f.alt
        elif combo["noise"] <= 2.0:
            assert "too short" in f.alt
    html = twin.html()
    assert twin.size == len(html.encode()) < BUDGET
    assert html.count("data:image/png;base64,") == 24
    assert "turn ∈ {90°, 180°, 270°, 360°}" in twin.caption()


def test_link_twin_runs_its_sessions_side_by_side(monkeypatch):
    monkeypatch.setenv("MSSLAM_BOOK_BUILD", "1")
    lp._PREFETCHED.clear()
    twin = lp.link_twin(steps=2)
    # every setting's session ran while the twin was made, and is used once
    assert len(lp._PREFETCHED) == 9
    _check_twin(twin, {"drop": lp.LINK_DROPS, "corrupt": lp.LINK_CORRUPTS}, words=("6 commands",))
    assert len(lp._PREFETCHED) == 9 - 3  # the default and one other value of each control were drawn
    (clean,) = _draw(twin, drop=0.0, corrupt=0.0)
    assert "0 of them needing more than one try" in clean.alt and "exactly 1 time" in clean.alt
    lp._PREFETCHED.clear()


def test_movie_twin_of_the_recorder():
    from msslam_teach.experiments.simulate import simulate_run
    from msslam_teach.viz import ErrorView, MapView, Recorder
    from msslam_teach.world.builtin import builtin_map

    movie = Recorder(mode="movie", every=32, figsize=(3, 3))
    views = [movie.subscribe(MapView(builtin_map("default"))), movie.subscribe(ErrorView())]
    simulate_run("default", sensors=(), seed=3, method="deadreckoning", recorder=movie)
    plt.close("all")
    twin = movie.twin("drift", describe=lambda k: " ".join(v.describe(p) for v, p in zip(views, movie.frames[k])))
    frames = twin.frames()
    assert len(frames) == 2 and frames[0].png != frames[1].png
    assert "over the first 32 steps" in frames[0].alt and "over the first 64 steps" in frames[1].alt
    assert "position error against the step for the first 64 steps" in frames[1].alt


def test_in_place_redraw_matches_a_fresh_figure():
    # after any sequence of updates, the panel's picture is the one a new figure
    # shows for the last setting: nothing stale is left in the kept renders
    cases = [
        (lambda: drift.DriftFigure(), lambda f: f.update(0.0, 0.0, 3), lambda f: f.update(2.0, 0.05, 5)),
        (lambda: gp.Bayes1DFigure(), lambda f: f.update(0.3, 0.1, True, "joists", 30), lambda f: f.update(1.5, 0.4, False, "boards", 5)),
        (lambda: wp.WorldFigure(), lambda f: f.update([50, 55, 0.3], ("joist",)), lambda f: f.update([20, 80, -1.0], wp.PANEL_SENSORS, ir_sigma=3.0)),
        (lambda: lp.CalibrationFigure(), lambda f: f.update(turn_degrees=90.0), lambda f: f.update(30.0, -20.0, 360.0, 8.0)),
    ]
    for make, first, last in cases:
        moved = make()
        first(moved)
        moved.canvas.render()
        last(moved)
        fresh = make()
        last(fresh)
        a, b = moved.canvas.render().copy(), fresh.canvas.render()
        assert a.shape == b.shape and np.array_equal(a, b), type(moved).__name__


def test_in_place_canvas_layers():
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3, 2), dpi=50)
    ax = fig.subplots()
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 10)
    canvas = InPlaceCanvas(fig)
    (slow,) = ax.plot([1, 9], [1, 9], "-", lw=3)
    (fast,) = ax.plot([5], [5], "o", ms=8)
    canvas.moving(slow, layer=1)
    canvas.moving(fast, layer=2)
    canvas.render()
    assert canvas.full_renders == 1
    fast.set_data([2], [8])
    canvas.render()
    slow.set_data([1, 9], [9, 1])
    canvas.changed(1)
    img = canvas.render().copy()
    assert canvas.full_renders == 1  # the fixed part was never drawn again
    full = InPlaceCanvas(fig, blit=False)
    slow.set_animated(False)
    fast.set_animated(False)
    assert np.array_equal(img, full.render())
    with pytest.raises(ValueError, match="layer"):
        canvas.moving(slow, layer=0)
    # a frame encoded from the canvas is a palette PNG of the figure's size
    f = encode_frame(canvas, "a test frame")
    assert Image.open(io.BytesIO(f.png)).mode == "P" and (f.width, f.height) == (150, 100)


def test_nice_bound():
    assert [nice_bound(v) for v in (0.7, 1.0, 1.2, 2.2, 3.0, 6.0, 0.031, 140.0)] == [1.0, 1.0, 2.0, 2.5, 5.0, 10.0, 0.05, 200.0]


def test_in_process_twin_keeps_the_kernels_backend():
    # a twin drawn in the kernel must leave its backend alone: selecting Agg there
    # would leave the chapter's later figures unshown
    from msslam_teach.viz.plots import in_process_twin
    from msslam_teach.viz.twin import slider

    controls = [slider("noise", (0.0, 2.0))]
    matplotlib.use("svg")
    try:
        Twin(lp.draw_calibration_frame, controls, jobs=1).frames()
        assert matplotlib.get_backend().lower() == "svg"
        twin = in_process_twin(lp.draw_calibration_frame, controls)
        assert len(twin.frames()) == 2 and twin.jobs == 1
        assert matplotlib.get_backend().lower() == "svg"
    finally:
        matplotlib.use("Agg")
