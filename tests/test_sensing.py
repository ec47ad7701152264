"""Sensor models: corners, IR, joist, light, compass, gyro and the encoder ring."""

import numpy as np
import pytest

from msslam_teach.io.types import RangeScan, Reading
from msslam_teach.sensing import (
    CompassModel,
    EncoderRingModel,
    GridSpec,
    GyroHeadingModel,
    IRConfig,
    IRCornerModel,
    JoistModel,
    LightModel,
    encoder_reading,
    extract_corners,
    gyro_reading,
    models_for,
    to_world,
)
from msslam_teach.sim.sensors import ir_scan, light_bearing
from msslam_teach.simconfig import NoiseConfig
from msslam_teach.world.builtin import builtin_map

WORLD = builtin_map("default")
NOISE = NoiseConfig()
GRID = GridSpec.for_world(WORLD)


def _scan(pose, sigma=0.0, seed=0):
    return ir_scan(np.asarray(pose, float), WORLD, NOISE.with_(ir_sigma=sigma), np.random.default_rng(seed))


# -- corners -------------------------------------------------------------------


@pytest.mark.parametrize("method", ["window", "split_merge"])
def test_corners_found_where_the_walls_meet(method):
    pose = np.array([80.0, 15.0, np.deg2rad(-45.0)])  # looking at the room corner (100, 0)
    found = to_world(extract_corners(_scan(pose), method=method), pose)
    assert len(found) >= 1
    d = np.linalg.norm(found[:, None] - WORLD.corners[None], axis=-1).min(axis=1)
    assert np.all(d < 2.0), d
    assert np.min(np.hypot(found[:, 0] - 100.0, found[:, 1])) < 1.0


@pytest.mark.parametrize("method", ["window", "split_merge"])
def test_a_straight_wall_has_no_corner(method):
    # beams fanning onto the line x = 30 in front of the robot, no wall ends in view
    angles = np.deg2rad(np.arange(-40, 41, 1.0))
    scan = RangeScan(angles, 30.0 / np.cos(angles), 100.0)
    assert extract_corners(scan, method=method).shape == (0, 2)


@pytest.mark.parametrize("method", ["window", "split_merge"])
def test_a_square_corner_in_a_synthetic_scan(method):
    # walls x = 20 and y = 15 meet at (20, 15), seen from the origin
    angles = np.deg2rad(np.arange(0, 91.0, 1.0))
    r = np.minimum(20.0 / np.maximum(np.cos(angles), 1e-12), 15.0 / np.maximum(np.sin(angles), 1e-12))
    c = extract_corners(RangeScan(angles, r, 100.0), method=method)
    assert c.shape == (1, 2)
    assert np.hypot(*(c[0] - [20.0, 15.0])) < 1.0  # the window picks a sample: within about two beam spacings


@pytest.mark.parametrize("method", ["window", "split_merge"])
def test_a_range_jump_is_not_a_corner(method):
    # a near wall ends and a far wall continues behind it: a jump, not a bend
    angles = np.deg2rad(np.arange(-30, 31, 1.0))
    r = np.where(angles < 0, 20.0 / np.cos(angles), 60.0 / np.cos(angles))
    assert extract_corners(RangeScan(angles, r, 100.0), method=method).shape == (0, 2)


def test_split_merge_is_more_accurate_than_the_window_under_noise():
    # the thesis' sliding window against split and merge on the route's scans, IR sigma 1 in
    poses = [np.array([50.0, 50.0, a]) for a in np.linspace(-np.pi, np.pi, 12, endpoint=False)]
    errs = {"window": [], "split_merge": []}
    for i, pose in enumerate(poses):
        scan = _scan(pose, sigma=1.0, seed=i)
        for m in errs:
            found = to_world(extract_corners(scan, method=m), pose)
            if len(found):
                d = np.linalg.norm(found[:, None] - WORLD.corners[None], axis=-1).min(axis=1)
                errs[m].extend(d[d < 4].tolist())
    assert len(errs["split_merge"]) >= 5 and len(errs["window"]) >= 5
    assert np.mean(errs["split_merge"]) < np.mean(errs["window"])


def test_bad_scans_raise_naming_the_value():
    angles = np.deg2rad(np.arange(-5, 6, 1.0))
    r = np.full(angles.size, 30.0)
    r[3] = np.nan
    with pytest.raises(ValueError, match="range 3 is NaN"):
        extract_corners(RangeScan(angles, r, 100.0))
    r[3] = -1.0
    with pytest.raises(ValueError, match="range 3 is -1.0"):
        extract_corners(RangeScan(angles, r, 100.0))
    with pytest.raises(ValueError, match="corner method 'ransac'"):
        extract_corners(RangeScan(angles, np.full(angles.size, 30.0), 100.0), method="ransac")


# -- IR ----------------------------------------------------------------------


def test_ir_weight_prefers_the_true_pose():
    pose = np.array([45.0, 60.0, 0.0])
    model = IRCornerModel.from_world(WORLD, NOISE)
    reading = Reading("ir", 0.0, _scan(pose, sigma=1.0, seed=3))
    w = model.weight(reading, np.array([pose, pose + [10, 0, 0], pose + [0, -8, 0], pose + [0, 0, 0.4]]))
    assert w[0] > 3 * w[1:].max()


def test_ir_grid_fast_path_equals_weight_at_cell_centres():
    pose = np.array([45.0, 60.0, 0.0])
    reading = Reading("ir", 0.0, _scan(pose, sigma=1.0, seed=3))
    model = IRCornerModel(WORLD, IRConfig(truncate=12.0))
    fast = model.likelihood_grid(reading, GRID, heading=pose[2])
    slow = model.weight(reading, GRID.cell_poses(pose[2])).reshape(GRID.shape)
    np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-12)
    # and on a 3-D grid, the slice at a heading bin is the 2-D map at that heading
    g3 = GridSpec(nx=40, ny=30, x0=30.0, y0=40.0, n_theta=8)
    m3 = model.likelihood_grid(reading, g3)
    k = 4  # heading 0
    assert g3.thetas[k] == 0.0
    np.testing.assert_allclose(m3[k], model.likelihood_grid(reading, g3.planar(), heading=0.0), rtol=1e-12)
    np.testing.assert_allclose(m3.ravel(), model.weight(reading, g3.cell_poses()), rtol=1e-12, atol=1e-12)


def test_ir_without_corners_has_no_opinion():
    angles = np.deg2rad(np.arange(-40, 41, 1.0))
    reading = Reading("ir", 0.0, RangeScan(angles, 30.0 / np.cos(angles), 100.0))
    model = IRCornerModel.from_world(WORLD, NOISE)
    assert np.all(np.isnan(model.weight(reading, np.zeros((4, 3)))))
    assert np.all(np.isnan(model.likelihood_grid(reading, GRID, heading=0.0)))


def test_ir_candidates_cluster_at_the_true_pose():
    pose = np.array([45.0, 60.0, 0.0])
    model = IRCornerModel.from_world(WORLD, NOISE)
    reading = Reading("ir", 0.0, _scan(pose, sigma=1.0, seed=3))
    c = model.candidates(reading, 2000, np.random.default_rng(0), heading=0.0)
    assert c.shape == (2000, 3)
    near = np.hypot(c[:, 0] - pose[0], c[:, 1] - pose[1]) < 3.0
    # a random point of the room would be this close with probability ~0.3%;
    # the map's mass is spread over every (detected, map) corner pair, 1 in M of them right
    assert near.mean() > 0.01
    again = model.candidates(reading, 2000, np.random.default_rng(0), heading=0.0)
    np.testing.assert_array_equal(c, again)


def test_ir_rejects_the_wrong_reading_and_bad_poses():
    model = IRCornerModel.from_world(WORLD, NOISE)
    with pytest.raises(ValueError, match="'ir' readings, got a 'light'"):
        model.weight(Reading("light", 0.0, 0.1), np.zeros((1, 3)))
    reading = Reading("ir", 0.0, _scan([45.0, 60.0, 0.0]))
    with pytest.raises(ValueError, match=r"\(P, 3\)"):
        model.weight(reading, np.zeros((5, 2)))
    with pytest.raises(ValueError, match="needs the known heading"):
        model.likelihood_grid(reading, GRID)


# -- joist -------------------------------------------------------------------


def test_joist_map_marks_the_joists_and_is_cached_per_value():
    model = JoistModel.from_world(WORLD, NOISE)
    on = model.likelihood_grid(Reading("joist", 0.0, 1.0), GRID)
    off = model.likelihood_grid(Reading("joist", 0.0, 0.0), GRID)
    truth = WORLD.joists.is_joist(*np.meshgrid(GRID.xs, GRID.ys))
    assert on[truth].min() > 0.99 and on[~truth].max() < 0.06
    assert off[~truth].min() > 0.99 and off[truth].max() < 0.06
    assert model.likelihood_grid(Reading("joist", 1.0, 1.0), GRID) is on
    g3 = GRID.with_theta(6)
    m3 = model.likelihood_grid(Reading("joist", 0.0, 1.0), g3)
    assert m3.shape == (6, 100, 100)
    np.testing.assert_array_equal(m3[5], on)


def test_joist_uses_a_learned_map():
    class Stripes:  # a "learned" map that puts joists where x < 50
        def predict(self, xy):
            return np.where(np.asarray(xy)[:, 0] < 50, 1.0, -1.0)

    model = JoistModel.from_world(WORLD, NOISE, learned=Stripes())
    w = model.weight(Reading("joist", 0.0, 1.0), np.array([[10.0, 3.0, 0.0], [80.0, 10.0, 0.0]]))
    assert w[0] > 0.99 and w[1] < 0.06  # (80, 10) is over a true joist, but not in the learned map


def test_joist_bad_reading_raises():
    model = JoistModel.from_world(WORLD, NOISE)
    with pytest.raises(ValueError, match="joist reading must be a finite number, got nan"):
        model.weight(Reading("joist", 0.0, float("nan")), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="joist reading"):
        model.likelihood_grid(Reading("joist", 0.0, "high"), GRID)


# -- light -------------------------------------------------------------------


def test_light_map_is_a_trimmed_widening_line():
    pose = np.array([40.0, 40.0, 0.3])
    model = LightModel.from_world(WORLD, NOISE)
    beta = float(np.arctan2(80 - 40, 80 - 40) - 0.3)  # exact bearing of the beacon
    m = model.likelihood_grid(Reading("light", 0.0, beta), GRID, heading=pose[2])
    ix, iy = GRID.index_of(40.0, 40.0)
    assert m[iy, ix] > 0.95  # on the line
    ix, iy = GRID.index_of(90.0, 90.0)
    assert m[iy, ix] == pytest.approx(model.config.floor)  # beyond the beacon: trimmed
    ix, iy = GRID.index_of(20.0, 60.0)
    assert m[iy, ix] < 0.05  # 28 in off the line, 57 in from the beacon: over 4 widths
    # width grows with distance: at 10 in off the line, a far point is likelier than a near one
    u = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4)])
    n = np.array([-u[1], u[0]])
    near = np.array([80, 80]) - 20 * u + 3 * n
    far = np.array([80, 80]) - 100 * u + 3 * n
    w = model.weight(Reading("light", 0.0, beta), np.array([[*near, 0.3], [*far, 0.3]]))
    assert w[1] > w[0]
    np.testing.assert_allclose(m.ravel(), model.weight(Reading("light", 0.0, beta), GRID.cell_poses(0.3)), rtol=1e-12)


def test_light_bad_bearing_and_no_beacon():
    model = LightModel.from_world(WORLD, NOISE)
    with pytest.raises(ValueError, match=r"light bearing must be an angle in \[-pi, pi\] rad, got 4.0"):
        model.weight(Reading("light", 0.0, 4.0), np.zeros((1, 3)))
    from dataclasses import replace

    dark = replace(WORLD, beacon=None)
    assert np.all(np.isnan(LightModel.from_world(dark, NOISE).weight(Reading("light", 0.0, 0.1), np.zeros((2, 3)))))


def test_light_candidates_fall_near_the_true_position():
    pose = np.array([30.0, 50.0, 0.2])
    model = LightModel.from_world(WORLD, NOISE)
    b = light_bearing(pose, WORLD, NOISE.with_(light_sigma=0.0), np.random.default_rng(0))
    c = model.candidates(Reading("light", 0.0, b), 500, np.random.default_rng(1), heading=pose[2])
    assert np.all((c[:, :2] >= 0) & (c[:, :2] <= 100))
    # every candidate lies on (or near) the bearing line through the true position
    w = model.weight(Reading("light", 0.0, b), c)
    assert np.median(w) > 0.5


# -- headings and the encoder ---------------------------------------------------


def test_compass_scores_headings_only():
    model = CompassModel.from_world(WORLD, NOISE)
    r = Reading("compass", 0.0, 1.0)
    assert np.all(np.isnan(model.likelihood_grid(r, GRID)))
    g3 = GRID.with_theta(36)
    m = model.likelihood_grid(r, g3)
    assert int(np.argmax(m[:, 50, 50])) == int(g3.theta_index(1.0))
    w = model.weight(r, np.array([[0, 0, 1.0], [0, 0, 1.2], [50, 50, -2.0]]))
    assert w[0] > w[1] > w[2]
    with pytest.raises(ValueError, match="compass heading must be an angle"):
        model.weight(Reading("compass", 0.0, 7.0), np.zeros((1, 3)))


def test_gyro_heading_likelihood():
    model = GyroHeadingModel.from_world(WORLD, NOISE.with_(gyro_sigma=0.05))
    r = gyro_reading(previous=3.0, turn=0.5)  # predicts 3.5 -> wraps to 3.5 - 2 pi
    w = model.weight(r, np.array([[0, 0, 3.5 - 2 * np.pi], [0, 0, 3.0]]))
    assert w[0] > 0.99 and w[1] < 0.05


def test_encoder_ring():
    model = EncoderRingModel.from_world(WORLD, NOISE)
    r = encoder_reading(20.0, (50.0, 50.0), origin_sigma=0.5)
    m = model.likelihood_grid(r, GRID)
    d = np.hypot(*np.meshgrid(GRID.xs - 50, GRID.ys - 50))
    assert m[np.abs(d - 20) < 0.5].min() > 0.9
    assert m[np.abs(d - 20) > 10].max() < 1e-4
    c = model.candidates(r, 1000, np.random.default_rng(0))
    assert abs(np.median(np.hypot(c[:, 0] - 50, c[:, 1] - 50)) - 20) < 0.5
    with pytest.raises(ValueError, match="encoder distance must be >= 0 in, got -3.0"):
        model.weight(encoder_reading(-3.0, (0, 0)), np.zeros((1, 3)))


def test_models_for_and_the_grid_spec():
    ms = models_for(WORLD, ["ir", "joist", "light", "compass", "encoder", "gyro"], NOISE)
    assert {m.sensor for m in ms.values()} == set(ms)
    assert ms["light"].config.sigma == NOISE.light_sigma
    with pytest.raises(ValueError, match="no sensor model for 'sonar'"):
        models_for(WORLD, ["sonar"])
    with pytest.raises(ValueError, match="grid nx must be a whole number of cells >= 1, got 0"):
        GridSpec(nx=0, ny=10)
    with pytest.raises(ValueError, match="grid cell must be > 0"):
        GridSpec(nx=3, ny=3, cell=0.0)
    assert GRID.shape == (100, 100) and GRID.with_theta(36).shape == (36, 100, 100)


def test_log_weight_matches_weight():
    model = LightModel.from_world(WORLD, NOISE)
    poses = np.array([[30.0, 50.0, 0.2], [90.0, 95.0, 0.0]])
    r = Reading("light", 0.0, 0.5)
    np.testing.assert_allclose(model.log_weight(r, poses), np.log(model.weight(r, poses)))
