"""Prediction models (thesis Algs. 8 and 9)."""

import numpy as np
import pytest

from msslam_teach.io.types import Control
from msslam_teach.localization.motion import MotionNoise, predict_known_heading, predict_with_heading, prediction_spread
from msslam_teach.localization.particles import ParticleSet


def test_alg8_spreads_along_the_heading_only():
    rng = np.random.default_rng(0)
    p = ParticleSet.around([10.0, 10.0, 0.0], 20000, rng)
    heading = np.pi / 6
    for _ in range(4):
        predict_known_heading(p, Control(turn=0.0, drive=5.0), heading, MotionNoise(), rng)
    along = (p.x - 10) * np.cos(heading) + (p.y - 10) * np.sin(heading)
    across = -(p.x - 10) * np.sin(heading) + (p.y - 10) * np.cos(heading)
    assert abs(along.mean() - 20.0) < 0.05
    assert abs(along.std() - 2.0) < 0.05  # sqrt(4) * 1 in
    assert np.abs(across).max() < 1e-9
    assert np.all(p.theta == pytest.approx(heading))


def test_alg9_heading_noise_accumulates():
    rng = np.random.default_rng(1)
    noise = MotionNoise(encoder_sigma=0.5, gyro_sigma=0.02)
    p = ParticleSet.around([50.0, 50.0, 0.0], 20000, rng)
    for _ in range(9):
        predict_with_heading(p, Control(turn=0.1, drive=5.0), noise, rng)
    assert abs(np.mean(p.theta) - 0.9) < 0.002
    assert abs(np.std(p.theta) - 0.02 * 3) < 0.002
    # heading noise bends paths apart: a 2-D cloud, not a line
    assert np.std(p.x) > 0.3 and np.std(p.y) > 0.3


def test_prediction_spread_grows_and_is_reproducible():
    controls = [Control(turn=0.0, drive=5.0)] * 10
    a = prediction_spread([0, 0, 0], controls, 500, MotionNoise(), np.random.default_rng(3))
    b = prediction_spread([0, 0, 0], controls, 500, MotionNoise(), np.random.default_rng(3))
    np.testing.assert_array_equal(a[-1].poses, b[-1].poses)
    spreads = [s.x.std() for s in a]
    assert spreads[-1] > 2.5 * spreads[0]


def test_bad_noise_and_controls():
    with pytest.raises(ValueError, match="encoder_sigma must be a finite number >= 0, got -1"):
        MotionNoise(encoder_sigma=-1.0)
    with pytest.raises(ValueError, match="gyro_sigma"):
        MotionNoise(gyro_sigma=float("nan"))
    p = ParticleSet.around([0, 0, 0], 3, np.random.default_rng(0))
    with pytest.raises(ValueError, match="finite turn and drive"):
        predict_with_heading(p, Control(turn=np.nan, drive=5.0), MotionNoise(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="known heading"):
        predict_known_heading(p, Control(turn=0.0, drive=5.0), np.inf, MotionNoise(), np.random.default_rng(0))
