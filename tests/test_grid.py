"""Grid localization: exact against brute-force Bayes, tracking, convergence, bad inputs."""

import numpy as np
import pytest

from msslam_teach.experiments.simulate import simulate_run
from msslam_teach.io.types import Control, Reading, Scan
from msslam_teach.localization.fusion import fuse
from msslam_teach.localization.grid import (
    GridConfig,
    GridLocalizer,
    ZeroPosteriorError,
    bayes_update,
    make_grid_localizer,
    predict_grid,
    turn_kernel,
)
from msslam_teach.metrics import position_errors
from msslam_teach.sensing import GridSpec, IRConfig, IRCornerModel, JoistModel, LightModel
from msslam_teach.sim.sensors import ir_scan
from msslam_teach.simconfig import NoiseConfig
from msslam_teach.world.builtin import builtin_map
from msslam_teach.world.geometry import wrap_angle

WORLD = builtin_map("default")
NOISE = NoiseConfig()


def _brute_predict(belief, grid, drive, heading, sa, sc, truncate):
    """Alg. 1 line 3 by explicit sums over every (from, to) pair of cells."""
    h = int(np.ceil((abs(drive) + truncate * max(sa, sc)) / grid.cell))
    c, s = np.cos(heading), np.sin(heading)
    # the kernel's normalization: its sum over the (2h+1)^2 window
    offs = [(i, j) for i in range(-h, h + 1) for j in range(-h, h + 1)]

    def k(di, dj):
        ex, ey = dj * grid.cell - drive * c, di * grid.cell - drive * s
        a, b = (ex * c + ey * s) / sa, (-ex * s + ey * c) / sc
        return np.exp(-0.5 * (a * a + b * b))

    z = sum(k(i, j) for i, j in offs)
    out = np.zeros_like(belief)
    for iy in range(grid.ny):
        for ix in range(grid.nx):
            for jy in range(grid.ny):
                for jx in range(grid.nx):
                    di, dj = iy - jy, ix - jx
                    if abs(di) <= h and abs(dj) <= h:
                        out[iy, ix] += k(di, dj) / z * belief[jy, jx]
    return out


def test_grid_posterior_equals_brute_force_bayes():
    # a small 9 x 7 grid inside the room; two steps of predict + update with
    # joist, light and IR maps, each map evaluated cell by cell through weight()
    grid = GridSpec(nx=9, ny=7, cell=1.0, x0=40.0, y0=55.0)
    cfg = GridConfig(truncate=4.0, across_sigma=0.6, fusion="product")
    rng = np.random.default_rng(5)
    prior = rng.uniform(0.1, 1.0, grid.shape)
    prior /= prior.sum()
    models = {"joist": JoistModel.from_world(WORLD, NOISE), "light": LightModel.from_world(WORLD, NOISE), "ir": IRCornerModel(WORLD, IRConfig(truncate=40.0))}
    b_fast, b_slow = prior.copy(), prior.copy()
    heading = 0.3
    for step, pose in enumerate([np.array([44.0, 58.0, 0.3]), np.array([46.0, 59.0, 0.3])]):
        control = Control(turn=0.0, drive=2.3)
        readings = {
            "joist": Reading("joist", 0.0, float(WORLD.joists.is_joist(*pose[:2]))),
            "light": Reading("light", 0.0, float(wrap_angle(np.arctan2(80 - pose[1], 80 - pose[0]) - pose[2] + 0.05))),
            "ir": Reading("ir", 0.0, ir_scan(pose, WORLD, NOISE, np.random.default_rng(step))),
        }
        assert len(models["ir"].corners(readings["ir"])) > 0
        # the library: FFT prediction, fast maps, log-space product
        b_fast = predict_grid(b_fast, grid, control, heading, cfg)
        maps = {n: m.likelihood_grid(readings[n], grid, heading=heading) for n, m in models.items()}
        b_fast = bayes_update(b_fast, fuse(maps, "product"))
        # brute force: explicit sums, likelihoods cell by cell, plain products
        sa = cfg.encoder_sigma * np.sqrt(2.3 / 5.0)
        sc = max(cfg.across_sigma, 2.3 * cfg.gyro_sigma)
        b_slow = _brute_predict(b_slow, grid, 2.3, heading, sa, sc, cfg.truncate)
        lik = np.ones(grid.shape)
        for n, m in models.items():
            for iy in range(grid.ny):
                for ix in range(grid.nx):
                    lik[iy, ix] *= m.weight(readings[n], np.array([[grid.xs[ix], grid.ys[iy], heading]]))[0]
        b_slow = b_slow * lik
        b_slow /= b_slow.sum()
    np.testing.assert_allclose(b_fast, b_slow, rtol=0, atol=1e-9)
    assert b_slow.max() > 3 / grid.size  # the posterior is not flat: the test compares something


def test_three_d_prediction_moves_each_heading_its_own_way():
    grid = GridSpec(nx=30, ny=30, x0=0.0, y0=0.0, n_theta=4)  # headings -pi, -pi/2, 0, pi/2
    b = np.zeros(grid.shape)
    b[:, 15, 15] = 0.25
    out = predict_grid(b, grid, Control(turn=np.pi / 2, drive=5.0), None, GridConfig(heading_bins=4))
    # mass that faced -pi now faces -pi/2 and moved down 5 cells, and so on round
    centres = {}
    for k in range(4):
        iy, ix = np.unravel_index(np.argmax(out[k]), out[k].shape)
        centres[k] = (ix - 15, iy - 15)
    assert centres == {1: (0, -5), 2: (5, 0), 3: (0, 5), 0: (-5, 0)}
    np.testing.assert_allclose(out.sum(), 1.0, atol=1e-9)


def test_turn_kernel_rounds_small_noise_to_one_bin_and_spreads_large():
    k = turn_kernel(np.deg2rad(92.0), 36, 0.005)
    assert k[9] == pytest.approx(1.0)
    k = turn_kernel(0.0, 36, np.deg2rad(20.0))
    assert k[0] == k.max() and k[1] == pytest.approx(k[35]) and 0.1 < k[0] < 0.5
    assert k.sum() == pytest.approx(1.0)


def _errors(result):
    return position_errors(result.estimates, result.truth)


def test_known_start_all_sensors_tracks_the_route():
    for seed in (0, 1):
        r = simulate_run("default", ("ir", "joist", "light"), seed, "grid")
        assert r.metrics["rmse"] < 3.0, (seed, r.metrics)


def test_unknown_start_converges_within_20_steps():
    ok = 0
    for seed in range(10):
        r = simulate_run("default", ("ir", "joist", "light"), seed, "grid", method_options={"unknown_start": True})
        ok += bool(np.all(_errors(r)[19:] < 5.0))
    assert ok >= 9, ok


def test_dead_reckoning_grid_is_worse_than_with_sensors():
    none = [simulate_run("default", (), s, "grid").metrics["rmse"] for s in (0, 1, 2)]
    full = [simulate_run("default", ("ir", "joist", "light"), s, "grid").metrics["rmse"] for s in (0, 1, 2)]
    assert np.mean(full) < 0.6 * np.mean(none)


def test_three_d_grid_localizes_with_compass():
    r = simulate_run("default", ("ir", "joist", "light", "compass"), 0, "grid", method_options={"heading_bins": 36})
    assert r.metrics["rmse"] < 3.0
    assert r.metrics["heading_error"] < np.deg2rad(10)


def test_all_zero_posterior_is_reported_not_nan():
    with pytest.raises(ZeroPosteriorError, match="zero everywhere"):
        bayes_update(np.array([[0.5, 0.5], [0.0, 0.0]]), np.array([[0.0, 0.0], [1.0, 1.0]]))

    class Veto:  # a sensor that rules out every cell
        sensor = "joist"

        def likelihood_grid(self, reading, grid, heading=None):
            return np.zeros(grid.shape)

    loc = GridLocalizer(WORLD, WORLD.start, ("joist",), models={"joist": Veto()})
    before = loc.belief.copy()
    loc.step(Control(0.0, 0.0), Scan([Reading("joist", 0.0, 1.0)]))
    assert loc.collapses == [0]
    assert np.all(np.isfinite(loc.belief)) and loc.belief.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(loc.belief, before)
    assert np.all(np.isfinite(loc.estimate()))


def test_bad_grid_inputs_raise_naming_them():
    with pytest.raises(ValueError, match="grid fusion 'max'"):
        GridConfig(fusion="max")
    with pytest.raises(ValueError, match="grid cell must be a finite number > 0, got 0"):
        GridConfig(cell=0)
    with pytest.raises(ValueError, match="weight of sensor 'ir' must be >= 0, got -1"):
        GridConfig(weights={"ir": -1})
    with pytest.raises(ValueError, match="heading_bins"):
        GridConfig(heading_bins=2)
    with pytest.raises(ValueError, match="method grid does not take option 'particles'"):
        make_grid_localizer(WORLD, WORLD.start, particles=100)
    loc = GridLocalizer(WORLD, WORLD.start, ("joist",))
    with pytest.raises(ValueError, match="joist reading must be a finite number, got inf"):
        loc.step(Control(0.0, 5.0), Scan([Reading("joist", 0.0, float("inf"))]))
    with pytest.raises(ValueError, match="control must be finite"):
        loc.step(Control(float("nan"), 5.0), Scan([]))


def test_memoryless_additive_mode_with_the_encoder_ring():
    # thesis Alg. 5 on its own: each step's estimate is the arg-max of that step's summed map
    r = simulate_run("default", ("ir", "joist", "light", "encoder"), 0, "grid", method_options={"memory": False, "fusion": "sum"})
    e = _errors(r)
    assert np.median(e) < 5.0
    algo = r.extras["algorithm"]
    assert set(algo.last_maps) == {"ir", "joist", "light", "encoder"}


def test_kidnapped_robot_is_found_again_with_a_little_uniform_mass():
    # carried from route step 10 to step 42; heading bins and the compass let the
    # filter re-find the heading as well as the position
    errs = {}
    for mix in (1e-3, 0.0):
        r = simulate_run("default", ("ir", "joist", "light", "compass"), 0, "grid", kidnap=(10, 42), method_options={"heading_bins": 12, "uniform_mix": mix})
        errs[mix] = _errors(r)
    assert errs[1e-3][10] > 50 and errs[0.0][10] > 50  # the jump itself
    assert np.all(errs[1e-3][15:] < 5.0)  # found again within a few steps
    assert np.median(errs[0.0][15:]) > 30.0  # without it the belief never looks there
