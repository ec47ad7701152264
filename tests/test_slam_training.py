"""Training the joist map during SLAM (thesis §6.3)."""

import numpy as np
import pytest

from msslam_teach.learning import TrainConfig
from msslam_teach.slam.training import ParticleLog, draw_training_samples, train_joist_map_from_slam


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
    assert set(res.metrics) >= {"mse_ir_only", "mse_learned", "map_accuracy", "epochs"}
