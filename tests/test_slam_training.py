"""Training the joist map during SLAM (thesis §6.3)."""

import numpy as np
import pytest

from msslam_teach.experiments.slam_training import train_joist_map_from_slam
from msslam_teach.learning import TrainConfig
from msslam_teach.slam.training import ParticleLog, draw_training_samples


def test_roulette_draw_is_proportional_to_weight():
    log = ParticleLog()
    poses = np.array([[10.0, 1.0, 0.0], [20.0, 2.0, 0.0], [30.0, 3.0, 0.0]])
    log.poses = [poses, poses]
    log.weights = [np.array([0.9, 0.1, 0.0]), np.array([0.5, 0.5, 0.0])]
    log.readings = [1.0, 0.0]
    log.steps = [0, 1]
    xy, readings, steps = draw_training_samples(log, 40000, np.random.default_rng(0))
    first = xy[:, 0] == 10.0
    # P(particle 0) = (0.9 + 0.5) / 2 = 0.7, particle 1: 0.3, particle 2 (weight 0): never
    assert abs(first.mean() - 0.7) < 0.01
    assert not np.any(xy[:, 0] == 30.0)
    # each sample carries the reading of its own step
    np.testing.assert_array_equal(readings, np.where(steps == 0, 1.0, 0.0))
    assert abs((steps == 0).mean() - 0.5) < 0.01
    with pytest.raises(ValueError, match="holds no step"):
        draw_training_samples(ParticleLog(), 10, np.random.default_rng(0))
    with pytest.raises(ValueError, match="training samples"):
        draw_training_samples(log, 0, np.random.default_rng(0))


def test_the_learned_map_comes_from_the_ir_only_run_and_is_used():
    res = train_joist_map_from_slam(0, samples=2000, train_config=TrainConfig(seed=0, max_epochs=150, threads=1))
    assert len(res.samples) == 2000
    # the training positions are SLAM estimates, close to where the robot really was
    err = np.hypot(*(res.samples.xy - res.samples.true_xy).T)
    assert np.median(err) < 6.0
    # line tracking along the bottom leg finds the joist direction (true angle 0)
    assert res.angle_estimated and min(abs(res.angle), abs(res.angle - np.pi)) < 0.1
    # the map has learned the joist the route's bottom leg follows (9 <= y < 11) and the gap above it
    pred = res.joist_map.predict(np.array([[50.0, 10.0], [50.0, 37.0]]))
    assert pred[0] > 0.3 and pred[1] < -0.3
    assert res.metrics["mse_learned"] != res.metrics["mse_ir_only"]  # the rerun used it
    assert set(res.metrics) >= {"mse_ir_only", "mse_learned", "map_accuracy", "map_balanced_accuracy", "epochs"}
    # 2-in joists every 18 in: "no joist anywhere" would agree on 8 cells of 9
    assert res.metrics["constant_map_accuracy"] == pytest.approx(16 / 18, abs=0.01)
    assert 0.5 < res.metrics["map_balanced_accuracy"] < 1.0


class _FakeSlam:
    """Just what a ParticleLog hook reads from the filter."""

    def __init__(self, poses, weights):
        from msslam_teach.localization.particles import ParticleSet

        self.particles = ParticleSet.from_poses(poses)
        self.particles.log_w = np.log(weights)
        self.resample_steps = []
        self.last_index = None
        self.steps = 0


def test_paths_follow_each_particle_back_through_the_resamplings():
    from msslam_teach.io.types import Reading, Scan

    log = ParticleLog()
    slam = _FakeSlam(np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]]), np.array([0.2, 0.3, 0.5]))
    scan = Scan([Reading("joist", 0.0, 1.0)])
    slam.steps = 1
    log(slam, None, scan)
    # resampled after step 1: new particles are copies of old 2, 2, 0
    slam.resample_steps.append(1)
    slam.last_index = np.array([2, 2, 0])
    slam.particles = type(slam.particles).from_poses(np.array([[12.0, 0, 0], [22.0, 0, 0], [10.0, 0, 0]]))
    slam.steps = 2
    log(slam, None, Scan([Reading("joist", 1.0, 0.0)]))
    # and after step 2: copies of 1, 0, 0 (no further step stored)
    slam.resample_steps.append(2)
    slam.last_index = np.array([1, 0, 0])
    slam.particles = type(slam.particles).from_poses(np.array([[23.0, 0, 0], [13.0, 0, 0], [14.0, 0, 0]]))
    slam.particles.log_w = np.array([0.0, -np.inf, -np.inf])
    slam.steps = 3
    log(slam, None, Scan([Reading("joist", 2.0, 1.0)]))
    np.testing.assert_array_equal(log.parents[1], [2, 2, 0])
    np.testing.assert_array_equal(log.parents[2], [1, 0, 0])
    # last particle 0 came from step-2 particle 1, which came from step-1 particle 2
    np.testing.assert_array_equal(log.ancestors(), [[2, 2, 2], [1, 0, 0], [0, 1, 2]])
    xy, readings, steps = draw_training_samples(log, 3000, np.random.default_rng(1), draw="paths")
    # only last particle 0 has weight: its path is x = 2 (step 1), 22 (step 2), 23 (step 3)
    np.testing.assert_array_equal(np.unique(xy[:, 0]), [2.0, 22.0, 23.0])
    np.testing.assert_array_equal(xy[:, 0], np.array([2.0, 22.0, 23.0])[steps])
    np.testing.assert_array_equal(readings, np.array([1.0, 0.0, 1.0])[steps])
    assert abs((steps == 0).mean() - 1 / 3) < 0.03
    # the per-step roulette instead draws step 1's particles by step 1's weights
    xy_s, _r, steps_s = draw_training_samples(log, 3000, np.random.default_rng(1), draw="steps")
    assert abs(np.mean(xy_s[steps_s == 0, 0] == 2.0) - 0.5) < 0.05
    with pytest.raises(ValueError, match="draw must be"):
        draw_training_samples(log, 10, np.random.default_rng(0), draw="laps")


def test_a_log_that_missed_a_resampling_refuses_to_guess_the_paths():
    from msslam_teach.io.types import Reading, Scan

    log = ParticleLog()
    slam = _FakeSlam(np.zeros((2, 3)), np.array([0.5, 0.5]))
    slam.steps = 1
    log(slam, None, Scan([Reading("joist", 0.0, 1.0)]))
    slam.resample_steps += [1, 2]
    slam.last_index = np.array([1, 1])
    slam.steps = 3
    with pytest.raises(ValueError, match="missed a resampling"):
        log(slam, None, Scan([Reading("joist", 2.0, 1.0)]))


def test_paths_of_a_real_run_are_the_filter_s_lineage():
    from msslam_teach.experiments.slam_training import _slam_run
    from msslam_teach.simconfig import NoiseConfig
    from msslam_teach.slam.fastslam import FastSLAMConfig
    from msslam_teach.world.builtin import load_map

    world = load_map("default")
    log = ParticleLog()
    run = _slam_run(world, 3, ("ir",), FastSLAMConfig(), NoiseConfig(), hooks=[log])
    anc = log.ancestors()
    assert anc.shape == (64, 100)
    # resampling every step makes the paths coalesce: early steps have few distinct ancestors
    assert len(np.unique(anc[5])) < 10 < len(np.unique(anc[-2]))
    # each stored particle moved one 5-in step (± the motion noise, 1 in) from its parent;
    # measured from the particle with the same index instead, the step is off by the cloud's spread
    P = np.stack(log.poses)
    rows = np.arange(63)[:, None]
    from_parent = np.hypot(*(P[1:, :, :2] - P[rows, np.stack(log.parents[1:]), :2]).transpose(2, 0, 1))
    from_same_index = np.hypot(*(P[1:, :, :2] - P[:-1, :, :2]).transpose(2, 0, 1))
    rms = lambda d: float(np.sqrt(np.mean((d - 5.0) ** 2)))  # noqa: E731
    assert rms(from_parent) < 1.7 < 2.0 < rms(from_same_index)
    assert run.estimates.shape == (64, 3)


def test_laps_add_readings_and_the_first_lap_is_the_one_lap_run():
    from msslam_teach.slam.training import repeat_route
    from msslam_teach.world.builtin import load_map

    world = load_map("default")
    assert repeat_route(world, 1) is world
    two = repeat_route(world, 2)
    assert len(two.route) == 2 * len(world.route) - 1 and np.allclose(two.route[-1], world.route[0])
    cfg = TrainConfig(seed=1, max_epochs=30, threads=1)
    one = train_joist_map_from_slam(1, samples=500, train_config=cfg)
    laps = train_joist_map_from_slam(1, samples=500, train_config=cfg, laps=2)
    assert len(laps.ir_only.estimates) == 2 * len(one.ir_only.estimates) == 128
    # the first lap is the same run (same seed, causal filter): the IR-only figure does not move
    assert laps.metrics["mse_ir_only"] == one.metrics["mse_ir_only"]
    np.testing.assert_array_equal(laps.ir_only.estimates[:64], one.ir_only.estimates)
    # the robot retraced the same route: the training draws come from the same 64 true positions
    assert laps.samples.xy.shape == (500, 2)
    assert np.allclose(laps.ir_only.truth[64:], one.ir_only.truth)
    with pytest.raises(ValueError, match="laps must be"):
        train_joist_map_from_slam(1, samples=10, train_config=cfg, laps=0)


def test_a_new_drive_compares_on_fresh_noise_and_the_same_drive_reuses_the_training_noise():
    from msslam_teach.slam.training import new_drive_seed

    cfg = TrainConfig(seed=2, max_epochs=30, threads=1)
    same = train_joist_map_from_slam(2, samples=400, train_config=cfg)
    new = train_joist_map_from_slam(2, samples=400, train_config=cfg, drive="new")
    # same drive: the comparison is the training drive itself
    assert same.compared is same.ir_only
    assert same.metrics["mse_ir_only"] == same.metrics["mse_training_drive"]
    # the training half is identical either way (same seed, same draw, same network)
    np.testing.assert_array_equal(new.ir_only.estimates, same.ir_only.estimates)
    np.testing.assert_array_equal(new.samples.xy, same.samples.xy)
    assert new.metrics["mse_training_drive"] == same.metrics["mse_training_drive"]
    # the new drive retraces the route with other encoder noise: same truth, other estimates
    assert new.compared is not new.ir_only
    np.testing.assert_allclose(new.compared.truth, same.ir_only.truth)
    assert not np.allclose(new.compared.estimates, same.ir_only.estimates)
    assert new.metrics["mse_ir_only"] != new.metrics["mse_training_drive"]
    # and the learned-map rerun drives with the new drive's noise: its first step's
    # odometry matches the new IR-only run, not the training drive
    assert new_drive_seed(2) != 2 and new_drive_seed(2) == new_drive_seed(2)
    assert not np.allclose(new.with_map.estimates[:3], same.with_map.estimates[:3])
    with pytest.raises(ValueError, match="drive must be one of same, new"):
        train_joist_map_from_slam(2, samples=10, train_config=cfg, drive="tomorrow")


def test_the_rerun_scores_the_learned_map_as_a_chance_of_a_joist_with_a_high_floor():
    from msslam_teach.io.types import Reading
    from msslam_teach.slam.sensors import LearnedJoistLikelihood

    cfg = TrainConfig(seed=4, max_epochs=30, threads=1)
    res = train_joist_map_from_slam(4, samples=400, train_config=cfg, drive="new")
    joist = res.with_map.extras["algorithm"].sensors["joist"]
    assert isinstance(joist.model, LearnedJoistLikelihood)  # the default is the mixture
    assert joist.model.model.config.floor == 0.25
    # every metric is a finite number (a sweep summarises them all)
    assert all(np.isfinite(v) for v in res.metrics.values())
    # the floor bounds what one reading can do: over the room no weight drops below 0.25,
    # and a joist reading is likelier where the map expects a joist than where it does not
    xy = np.stack(np.meshgrid(np.linspace(0, 99, 40), np.linspace(0, 99, 40)), -1).reshape(-1, 2)
    poses = np.column_stack([xy, np.zeros(len(xy))])
    for z in (0.0, 1.0):
        w = joist.weight(Reading("joist", 0.0, z), poses)
        assert w.min() >= 0.25 - 1e-12 and w.max() <= 1.0 + 1e-12
    p = joist.model.model.expected(xy)
    w1 = joist.weight(Reading("joist", 0.0, 1.0), poses)
    assert w1[np.argmax(p)] > w1[np.argmin(p)]
    np.testing.assert_allclose(w1, 0.25 + 0.75 * (p + (1 - p) * np.exp(-0.5 / joist.model.model.config.sigma**2)))
    # the earlier design is one argument away: eq. 5.3 around the expected reading, σ 0.5, floor 0.05
    old = train_joist_map_from_slam(4, samples=400, train_config=cfg, drive="new", likelihood="gaussian", learned_floor=0.05)
    cfg_old = old.with_map.extras["algorithm"].sensors["joist"].model.config
    assert (cfg_old.sigma, cfg_old.floor) == (0.5, 0.05) and not isinstance(old.with_map.extras["algorithm"].sensors["joist"].model, LearnedJoistLikelihood)
    # same training half, other rerun
    np.testing.assert_array_equal(old.samples.xy, res.samples.xy)
    assert old.metrics["mse_learned"] != res.metrics["mse_learned"]
    for bad, match in (
        ({"learned_floor": 1.0}, "learned_floor must be a number in"),
        ({"learned_floor": -0.1}, "learned_floor"),
        ({"learned_sigma": 0.0}, "learned_sigma must be a number > 0"),
        ({"likelihood": "cauchy"}, "likelihood must be one of"),
        ({"positions": "guessed"}, "positions must be one of drawn, true"),
    ):
        with pytest.raises(ValueError, match=match):
            train_joist_map_from_slam(4, samples=10, train_config=cfg, **bad)


def test_true_positions_remove_only_the_slam_error_of_the_training_set():
    cfg = TrainConfig(seed=5, max_epochs=30, threads=1)
    drawn = train_joist_map_from_slam(5, samples=600, train_config=cfg)
    true = train_joist_map_from_slam(5, samples=600, train_config=cfg, positions="true", angle=np.pi - 0.05)
    # the same draw: the same readings from the same steps, now where the robot really was
    np.testing.assert_array_equal(true.samples.readings, drawn.samples.readings)
    np.testing.assert_array_equal(true.samples.true_xy, drawn.samples.true_xy)
    np.testing.assert_array_equal(true.samples.xy, true.samples.true_xy)
    assert true.metrics["sample_error_across"] == 0.0
    # joists along x: the error across them is the y error of the drawn positions (a few inches)
    dy = drawn.samples.xy[:, 1] - drawn.samples.true_xy[:, 1]
    assert drawn.metrics["sample_error_across"] == pytest.approx(np.sqrt(np.mean(dy**2)))
    assert 1.0 < drawn.metrics["sample_error_across"] < 8.0
    # a given angle of π - 0.05 is 0.05 from the true 0 (joist directions are axes, not arrows)
    assert not true.angle_estimated and true.metrics["angle_error"] == pytest.approx(0.05)
    assert drawn.angle_estimated and drawn.metrics["angle_error"] == pytest.approx(abs(drawn.angle if drawn.angle < 1 else drawn.angle - np.pi))
    with pytest.raises(ValueError, match="positions must be one of"):
        from msslam_teach.experiments.slam_training import TrainingTask

        TrainingTask(positions="guessed")


def test_a_training_task_with_a_bad_option_fails_when_it_is_made():
    """A sweep with a bad §6.3 option fails at once, naming the option, not in a worker after a SLAM run."""
    from msslam_teach.experiments.slam_training import TrainingTask

    for bad, match in (
        ({"draw": "roulette"}, "draw must be one of steps, paths"),
        ({"laps": 0}, "laps must be a whole number >= 1"),
        ({"drive": "old"}, "drive must be one of same, new"),
        ({"learned_floor": 1.5}, "learned_floor must be"),
    ):
        with pytest.raises(ValueError, match=match):
            TrainingTask(**bad)
    assert TrainingTask(draw="paths", laps=2).laps == 2
