"""What the encodings can learn (thesis §4.3), on single seeds with shortened training.

The five-seed figures (mean and range) come from ``msslam-teach joist-nn
--figure F --seeds 5``; these tests keep each run to a few seconds by
capping epochs or patience, which only makes the positive claims harder.
"""

from __future__ import annotations

import numpy as np
import pytest

from msslam_teach.experiments import run_experiment


@pytest.mark.parametrize("encoding, epochs", [("bin", 60), ("binary", 150)])
def test_binary_and_bin_learn_the_default_map(encoding, epochs):
    r = run_experiment("4.7", seed=1, encoding=encoding, max_epochs=epochs, patience=30)
    assert r.accuracy["grid"] >= 0.97
    assert r.accuracy["balanced"] >= 0.9


def test_continuous_does_not_learn_the_pattern():
    r = run_experiment("4.5", seed=1, patience=40)
    # it settles on (nearly) "no joist anywhere": 89% of the cells, but half of the balanced score
    assert r.accuracy["balanced"] < 0.8
    assert r.accuracy["grid"] < 0.92


@pytest.mark.parametrize("encoding, epochs", [("bin", 60), ("binary", 300)])
def test_tight_map_is_learned(encoding, epochs):
    r = run_experiment("4.10", seed=0, encoding=encoding, max_epochs=epochs, patience=30)
    assert r.accuracy["grid"] >= 0.95


def test_bin_fails_on_the_rotated_map():
    r = run_experiment("4.14", seed=0, patience=40)
    assert r.accuracy["balanced"] < 0.65


def test_1d_bins_on_path_data_with_both_noises():
    # one seed of five, on a shortened patience; seed 0 with the whole budget is the next test
    r = run_experiment("4.23", seed=1, patience=60)
    assert abs(np.degrees(r.angle) % 180 - 90) > 89  # line tracking found θ ≈ 0 (mod 180°)
    assert r.accuracy["crossings"] >= 0.9
    # a 1-D map is the same along every joist: all columns of the grid agree
    assert np.allclose(r.predicted, r.predicted[:, :1])


def test_1d_bins_train_past_their_plateau_and_beat_2d_bins_on_fig_4_23_seed_0():
    # seed 0 is the run a 200-epoch patience stopped at epoch 204 with the weights of epoch 4
    # (84.0% near the crossings); path data now train the whole 1,000-epoch budget
    one = run_experiment("4.23", seed=0)
    assert one.train.epochs == 1000 and not one.train.stopped_early
    assert one.train.best_epoch > 200
    assert one.accuracy["crossings"] >= 0.9
    # 2-D bins keep an early epoch: their validation error rises afterwards (they fit the noise)
    two = run_experiment("4.23", seed=0, encoding="bin")
    assert two.train.best_epoch < 100
    assert two.curve[-1, 1] > two.curve[two.train.best_epoch, 1] + 0.05
    assert one.accuracy["crossings"] > two.accuracy["crossings"]


def test_1d_beats_2d_bins_on_the_rotated_map():
    one = run_experiment("4.23-rotated", seed=0, patience=30)
    two = run_experiment("4.23-rotated", seed=0, encoding="bin", patience=30)
    assert one.accuracy["crossings"] >= 0.9
    assert one.accuracy["crossings"] > two.accuracy["crossings"] + 0.2


def test_without_position_noise_1d_bins_beat_2d_bins_near_the_crossings():
    # with σ 0.5 in the few readings at each joist edge decide both encodings alike (level over 5 seeds);
    # with exact positions the 1-D bins get every crossing cell right and 2-D bins 98.4% (all 5 seeds,
    # full budget; the chapter's 1-D section)
    one = run_experiment("4.23", seed=0, pos_noise=0.0, patience=40)
    two = run_experiment("4.23", seed=0, pos_noise=0.0, encoding="bin", patience=40)
    assert one.accuracy["crossings"] >= 0.99
    assert one.accuracy["crossings"] > two.accuracy["crossings"]
    assert one.accuracy["balanced"] > two.accuracy["balanced"]
