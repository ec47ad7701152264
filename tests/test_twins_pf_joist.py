"""Kernel-free twins of the particle-filter, joist-network and light-turn chapters.

Each twin is drawn once per module (in this process, as outside the book
build) and checked as a reader would meet it: the controls offer what the
caption says, every control changes the figure, every frame says in words
what it shows, and the page stays within its budget. The joist twin is
drawn with 3 training epochs instead of 300 (the same grid and drawing,
sixteen tiny networks), which keeps this file fast.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from msslam_teach.viz import joist_panels as jp
from msslam_teach.viz import pf_panels as pp
from msslam_teach.viz.twin import Twin

PAGE_BUDGET = 4_000_000  # bytes a chapter's twins may add to its page


def _frames(twin: Twin):
    twin.frames()
    return twin


@pytest.fixture(scope="module")
def pf_twin():
    return _frames(pp.pf_twin())


@pytest.fixture(scope="module")
def unknown_twin():
    return _frames(pp.unknown_start_twin())


@pytest.fixture(scope="module")
def kidnap_twin():
    return _frames(pp.kidnap_twin())


@pytest.fixture(scope="module")
def light_twin():
    return _frames(pp.light_turn_twin())


@pytest.fixture(scope="module")
def joist_twin():
    return _frames(jp.joist_twin(max_epochs=3, random_patience=3))


def _png(twin, **values) -> bytes:
    return twin.frames()[twin.index(**values)].png


def _every_control_changes_the_figure(twin: Twin):
    base = {c.name: c.value for c in twin.settings}
    for c in twin.settings:
        seen = {_png(twin, **{**base, c.name: v}) for v in c.values}
        assert len(seen) == len(c.values), f"{twin.title}: {c.name} values {c.values} give {len(seen)} different figures"


def test_pf_twin_grid_frames_and_alt(pf_twin):
    names = [(c.name, c.kind, c.values) for c in pf_twin.controls]
    assert names == [("sensors", "select", pp.PF_TWIN_SENSORS), ("particles", "slider", (10, 100, 1000)), ("interval", "select", (1, 5))]
    assert len(pf_twin.frames()) == 4 * 3 * 2
    assert pf_twin.fixed["seed"] == 3
    _every_control_changes_the_figure(pf_twin)
    default = pf_twin.frames()[pf_twin.default_index]
    assert "100 particles" in default.alt and "IR, joist, light and compass" in default.alt and "resampled every step" in default.alt
    lost = pf_twin.frames()[pf_twin.index(sensors=pp.PANEL_SENSORS, particles=10, interval=1)].alt
    none = pf_twin.frames()[pf_twin.index(sensors=(), particles=100, interval=5)].alt
    assert "no sensor" in none and "every 5 steps" in none and "10 particles" in lost
    mse = [float(f.alt.split("mean squared error ")[1].split(" ")[0]) for f in pf_twin.frames()]
    assert len(set(mse)) > 12  # the alt text carries each run's own figure
    # no sensor drifts like dead reckoning; every sensor with 100 particles tracks the route (seed 3)
    assert mse[pf_twin.index(sensors=(), particles=100, interval=1)] > 10 * mse[pf_twin.default_index]
    caption = pf_twin.caption()
    assert "particles ∈ {10, 100, 1000}" in caption and "seed = 3" in caption and "(24 runs)" in caption


def test_unknown_start_twin_plays_both_injections(unknown_twin):
    player = unknown_twin.player
    assert player is not None and len(player.values) == 21 and player.texts[0] == "start"
    assert [c.values for c in unknown_twin.settings] == [("map", "uniform")]
    frames = unknown_twin.frames()
    assert len(frames) == 2 * 21
    # both runs start from the same scattered cloud, then go their own ways; each frame names its run, so the
    # drop-down changes the picture even at the start
    _every_control_changes_the_figure(unknown_twin)
    assert frames[0].alt.startswith("Before the first step") and "spread" in frames[0].alt
    step10_map = frames[unknown_twin.index(injection_source="map", frame=11)]
    step10_uniform = frames[unknown_twin.index(injection_source="uniform", frame=11)]
    assert step10_map.png != step10_uniform.png
    assert "After step 10" in step10_map.alt and "drawn from the probability map" in step10_map.alt and "scattered at random" in step10_uniform.alt
    assert len({f.png for f in frames[:21]}) == 21  # every step a new picture
    err = [float(f.alt.split("is ")[1].split(" in")[0]) for f in frames[:21]]
    assert err[0] > 10 and err[-1] < 5  # seed 1, from the map: found within the animation


def test_kidnap_twin_shows_the_jump_and_the_alarm(kidnap_twin):
    frames = kidnap_twin.frames()
    assert len(frames) == 19 and kidnap_twin.player.texts[0] == "28" and kidnap_twin.player.texts[-1] == "46"
    before, after = frames[0].alt, frames[-1].alt
    assert "the kidnapping comes at step 32" in before and "carried off at step 32" in after and "the alarm came at step" in after
    err = [float(f.alt.split("is ")[1].split(" in")[0]) for f in frames]
    assert err[0] < 5 and max(err[4:8]) > 20 and err[-1] < 5  # tracked, lost at the jump, found again
    assert len({f.png for f in frames}) == len(frames)


def test_light_turn_twin(light_twin):
    assert [(c.name, c.values) for c in light_twin.controls] == [
        ("two_sources", (False, True)),
        ("noise_sigma", (0.05, 0.2, 0.5)),
        ("slip_sigma", (0.0, 0.15, 0.4)),
    ]
    assert len(light_twin.frames()) == 18
    _every_control_changes_the_figure(light_twin)
    alt = light_twin.frames()[light_twin.default_index].alt
    assert "the lamp and the window" in alt and "72° turn" in alt and "peaking" in alt and "tracked (dashed blue)" in alt
    assert "the lamp only" in light_twin.frames()[light_twin.index(two_sources=False)].alt


def test_joist_twin_grid(joist_twin):
    assert [(c.name, c.values) for c in joist_twin.controls] == [
        ("encoding", ("continuous", "binary", "bin", "bin1d")),
        ("map", ("default", "rotated")),
        ("data", ("random", "path")),
    ]
    assert len(joist_twin.frames()) == 16
    _every_control_changes_the_figure(joist_twin)
    alt = joist_twin.frames()[joist_twin.index(encoding="bin1d", map="rotated", data="path")].alt
    assert "bin1d network" in alt and "rotated room" in alt and "along the route" in alt and "near the path's joist crossings" in alt and "3 epochs" in alt
    assert "max_epochs = 3" in joist_twin.caption()


def test_pages_stay_within_budget(pf_twin, unknown_twin, kidnap_twin, light_twin, joist_twin):
    chapter5 = pf_twin.size + unknown_twin.size + kidnap_twin.size
    assert chapter5 < PAGE_BUDGET, chapter5
    assert light_twin.size < PAGE_BUDGET and joist_twin.size < PAGE_BUDGET
    for twin in (pf_twin, unknown_twin, kidnap_twin, light_twin, joist_twin):
        html = twin.html()
        assert html.count("data:image/png;base64,") == len(twin.frames())
        assert all(len(f.alt) > 80 for f in twin.frames())


def test_blitted_redraw_matches_a_full_render():
    """The panels draw only what moves over a kept background; the picture must be the full render's."""
    hist = pp.cloud_history(seed=2, kidnap=(32, 48))
    world = hist["pf"].world
    fast, full = pp.CloudView(world, errors=True, blit=True), pp.CloudView(world, errors=True, blit=False)
    for k in (29, 35, 40):  # before the jump, at the alarm, found again
        a = fast.update(hist, k, "t") and fast.canvas.render().copy()
        b = full.update(hist, k, "t") and full.canvas.render().copy()
        assert a.shape == b.shape
        assert np.mean(np.any(a != b, axis=-1)) < 0.002, k
    fast, full = pp.PFRunView(world, blit=True), pp.PFRunView(world, blit=False)
    for n in (50, 500):
        run = pp.run_pf(seed=3, particles=n)
        fast.update(run, pp.PANEL_SENSORS, n, "systematic", 1)
        full.update(run, pp.PANEL_SENSORS, n, "systematic", 1)
        a, b = fast.canvas.render().copy(), full.canvas.render().copy()
        assert np.mean(np.any(a != b, axis=-1)) < 0.002, n


def _image(output) -> str:
    return output.outputs[0]["data"]["image/png"]


def test_live_cloud_panels_step_and_switch():
    panel = pp.cloud_panel("unknown", seed=1, steps=6)
    assert panel.redraws == 1 and panel.controls["step"].max == 6
    first = _image(panel.output)
    panel.controls["step"].value = 6
    assert panel.redraws == 2 and _image(panel.output) != first
    shown = _image(panel.output)
    panel.controls["source"].value = "uniform"
    assert set(panel.runs) == {"map", "uniform"} and _image(panel.output) != shown
    kid = pp.cloud_panel("kidnap")
    kid.controls["step"].value = 8
    assert kid.result["kidnap"] == (32, 48) and kid.result["pf"].kidnap_alarms
    with pytest.raises(ValueError, match="kind"):
        pp.cloud_panel("teleport")


def test_live_pf_and_joist_panels_redraw_into_their_output():
    panel = pp.pf_panel(particles=60, seed=3)
    first = _image(panel.output)
    panel.controls["ir"].value = False
    assert _image(panel.output) != first and panel.result.metrics["mse"] > 0
    box = jp.joist_widget(max_epochs=3, patience=3)
    first = _image(box.output)
    box.controls["map"].value = "rotated"
    assert box.redraws == 2 and _image(box.output) != first and box.run.experiment.map == "rotated"


def test_redraw_cases_are_listed_for_the_bench():
    assert [name for name, _, _ in pp.REDRAW_CASES] == ["pf", "pf_unknown_start", "pf_kidnap", "light_turn"]
    assert [name for name, _, _ in jp.REDRAW_CASES] == ["joist_train_and_draw", "joist_draw_cached"]
