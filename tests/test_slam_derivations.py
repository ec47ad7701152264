"""The numbers and the loop-closure experiment behind chapter 7's derivations (msslam_teach.viz.slam_derivations)."""

from __future__ import annotations

import numpy as np
import pytest

from msslam_teach.experiments import book_runs as br
from msslam_teach.viz import slam_derivations as sd


@pytest.fixture(scope="module")
def closing():
    return sd.loop_closure_runs(seed=1)


def test_joist_hits_of_a_lap():
    """19 of the lap's 64 readings hit a joist: 17 on the bottom leg's joist, 2 at crossings (y = 45 on both vertical legs)."""
    hits = sd.joist_hits(br.run_slam(("joist",), seed=0))
    assert hits["readings"] == 64
    assert (hits["hits"], hits["along"], hits["crossing"]) == (19, 17, 2)
    assert np.allclose(np.sort(hits["crossing_at"][:, 0]), [10.0, 90.0]) and np.allclose(hits["crossing_at"][:, 1], 45.0)


def test_joist_hits_needs_joist_readings():
    with pytest.raises(ValueError, match="no joist readings"):
        sd.joist_hits(br.run_slam(("ir",), seed=0))


def test_loop_closure_is_on_lap_two_at_an_early_corner(closing):
    c, lap = closing["closure"], closing["lap_steps"]
    assert lap == 64 and closing["run"].truth.shape[0] == 128
    assert c["step"] >= lap and c["first_seen"] < 16 and c["corner"] in c["early_corners"]
    sightings = sd.corner_sightings(closing["run"])
    assert c["corner"] in sightings[c["step"]] and c["corner"] in sightings[c["first_seen"]]
    assert not any(c["corner"] in s for s in sightings[lap : c["step"]])


def test_forgetting_changes_nothing_before_the_lap_ends(closing):
    lap = closing["lap_steps"]
    assert closing["removed"] > 0
    assert np.array_equal(closing["run"].estimates[:lap], closing["forgot"].estimates[:lap])
    assert not np.array_equal(closing["run"].estimates[lap:], closing["forgot"].estimates[lap:])


def test_closure_window_on_seed_1(closing):
    """On seed 1 the kept map is the better one right after the closure, in error and in the cloud's spread."""
    w = sd.closure_window(closing)
    t = closing["closure"]["step"]
    assert np.isclose(w["kept_error"], np.mean(closing["error"][t : t + 12]))
    assert w["kept_error"] < w["forgot_error"] and w["kept_spread"] < w["forgot_spread"]
    assert w["min_error_after"] < w["error_at_closure"] and t <= w["min_error_step"] < t + 12


def test_forget_landmarks_wipes_only_near_points_and_only_at_its_step():
    from msslam_teach.slam.landmarks import LandmarkConfig, LandmarkMaps

    class Slam:
        steps = 3
        sensors = {}

    maps = LandmarkMaps(2, LandmarkConfig())
    maps.mean[:, 0], maps.mean[:, 1] = [10.0, 10.0], [50.0, 50.0]
    maps.valid[:, :2] = True
    Slam.sensors = {"ir": type("IR", (), {"maps": maps})()}
    hook = sd.ForgetLandmarks([[11.0, 9.0]], after_step=4, radius=3.0)
    hook(Slam, None, None)
    assert maps.valid[:, :2].all() and hook.removed == 0
    Slam.steps = 4
    hook(Slam, None, None)
    assert hook.removed == 2 and not maps.valid[:, 0].any() and maps.valid[:, 1].all()


def test_bad_arguments():
    run = br.run_slam(("ir",), seed=0)
    with pytest.raises(ValueError, match="early"):
        sd.find_loop_closure(run, lap_steps=64, early=0)
    assert sd.find_loop_closure(run, lap_steps=64) is None  # one lap: nothing after it
    with pytest.raises(ValueError, match="laps"):
        sd.loop_closure_runs(seed=0, laps=1)
