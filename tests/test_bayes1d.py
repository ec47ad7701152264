"""The 1-D discrete Bayes filter (thesis Alg. 1) on a line over joists."""

import numpy as np
import pytest

from msslam_teach.localization.bayes1d import (
    Line,
    boards_line,
    joist_likelihood_1d,
    joist_line,
    motion_kernel_1d,
    predict_1d,
    run_bayes1d,
    simulate_line,
    update_1d,
)
from msslam_teach.localization.grid import ZeroPosteriorError
from msslam_teach.world.builtin import builtin_map


def test_predict_is_the_total_probability_sum():
    rng = np.random.default_rng(0)
    b = rng.uniform(size=30)
    b /= b.sum()
    shift, sigma = 3.4, 0.8
    k = motion_kernel_1d(shift, sigma)
    h = (k.size - 1) // 2
    # brute force: bel'(i) = sum_j p(i | j, u) bel(j)
    brute = np.array([sum(k[i - j + h] * b[j] for j in range(30) if 0 <= i - j + h < k.size) for i in range(30)])
    np.testing.assert_allclose(predict_1d(b, shift, sigma), brute, atol=1e-15)
    # the mean moves by the shift (mass kept away from the ends)
    c = np.zeros(60)
    c[20] = 1.0
    out = predict_1d(c, shift, sigma)
    assert out.sum() == pytest.approx(1.0)
    assert (out * np.arange(60)).sum() == pytest.approx(20 + shift, abs=0.05)
    assert np.sqrt((out * (np.arange(60) - 23.4) ** 2).sum()) == pytest.approx(sigma, abs=0.1)


def test_cyclic_corridor_wraps_mass():
    b = np.zeros(10)
    b[9] = 1.0
    out = predict_1d(b, 2.0, 0.0, cyclic=True)
    assert out[1] == 1.0
    assert predict_1d(b, 2.0, 0.0).sum() == 0.0  # driven off the end of an open line


def test_update_is_bayes_rule():
    b = np.array([0.25, 0.25, 0.5])
    lk = np.array([0.2, 0.6, 0.1])
    np.testing.assert_allclose(update_1d(b, lk), b * lk / (b * lk).sum())
    with pytest.raises(ZeroPosteriorError, match="zero everywhere"):
        update_1d(np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="likelihood has shape"):
        update_1d(b, np.ones(4))
    with pytest.raises(ValueError, match="joist reading must be a finite number, got nan"):
        joist_likelihood_1d(float("nan"), np.zeros(3))


def test_known_start_tracks_and_sensor_helps():
    line = joist_line(builtin_map("default").joists)
    prior = np.zeros(line.n)
    prior[5] = 1.0
    err_on, err_off = [], []
    for seed in range(5):
        run = simulate_line(line, 40, np.random.default_rng(seed), start=5.5, motion_sigma=1.0)
        err_on.append(run_bayes1d(line, run, 1.0, 0.25, True, prior=prior).errors(line).mean())
        err_off.append(run_bayes1d(line, run, 1.0, 0.25, False, prior=prior).errors(line).mean())
    assert np.mean(err_on) < 1.5
    assert np.mean(err_on) < 0.6 * np.mean(err_off)


def test_regular_joists_stay_ambiguous_irregular_boards_do_not():
    joists = joist_line(builtin_map("default").joists)  # period 18 in
    boards = boards_line([9, 25, 31, 52, 80])
    amb, fixed = 0, 0
    for seed in range(4):
        run = simulate_line(joists, 30, np.random.default_rng(seed), motion_sigma=0.5)
        b = run_bayes1d(joists, run, 0.5, 0.25).beliefs[-1]
        # two peaks one joist period apart hold most of the mass
        amb += np.sort(b)[-1] < 0.8 and np.max(b[np.abs(joists.positions - run.truth[-1]) > 12]) > 0.05
        run = simulate_line(boards, 30, np.random.default_rng(seed), motion_sigma=0.5)
        e = run_bayes1d(boards, run, 0.5, 0.25).errors(boards)
        fixed += e[-1] < 2.0
    assert amb >= 3 and fixed == 4


def test_same_seed_same_run_and_bad_inputs():
    line = boards_line([10, 40])
    a = simulate_line(line, 10, np.random.default_rng(3), sensor_sigma=0.2)
    b = simulate_line(line, 10, np.random.default_rng(3), sensor_sigma=0.2)
    np.testing.assert_array_equal(a.readings, b.readings)
    with pytest.raises(ValueError, match="start must be on the line"):
        simulate_line(line, 5, np.random.default_rng(0), start=200.0)
    with pytest.raises(ValueError, match="motion sigma must be a finite number >= 0 in, got -1"):
        predict_1d(np.ones(5), 1.0, -1.0)
    with pytest.raises(ValueError, match="a line needs a 1-D array of at least one cell"):
        Line(np.zeros(0))
