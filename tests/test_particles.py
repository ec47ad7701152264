"""Particles, weights and resamplers (thesis §5.2.2, eq. 5.4)."""

import numpy as np
import pytest

from msslam_teach.localization.particles import (
    RESAMPLERS,
    ParticleSet,
    ResamplingPolicy,
    effective_sample_size,
    filter_weights,
    get_resampler,
    normalized_weights,
    residual_resample,
    systematic_resample,
)

WEIGHTS = np.array([0.02, 0.3, 0.005, 0.175, 0.25, 0.0, 0.15, 0.1])


@pytest.mark.parametrize("name", sorted(RESAMPLERS))
def test_expected_copies_match_n_times_w(name):
    """Over many draws the mean number of copies of particle i is N*w_i."""
    resample = RESAMPLERS[name]
    rng = np.random.default_rng(42)
    n = WEIGHTS.size
    draws = 4000
    counts = np.zeros((draws, n))
    for d in range(draws):
        counts[d] = np.bincount(resample(WEIGHTS, rng), minlength=n)
    expected = n * WEIGHTS / WEIGHTS.sum()
    mean = counts.mean(axis=0)
    # standard error of a mean count is at most sqrt(N w (1-w) / draws)
    se = np.sqrt(np.maximum(expected * (1 - WEIGHTS), 1e-12) / draws)
    assert np.all(np.abs(mean - expected) < 5 * se + 1e-9), (name, mean, expected)
    assert np.all(counts.sum(axis=1) == n)
    assert np.all(counts[:, 5] == 0)  # weight 0 is never copied


def test_low_variance_resamplers_copy_floor_or_ceil():
    rng = np.random.default_rng(1)
    expected = WEIGHTS.size * WEIGHTS
    for _ in range(500):
        counts = np.bincount(systematic_resample(WEIGHTS, rng), minlength=WEIGHTS.size)
        assert np.all(counts >= np.floor(expected)) and np.all(counts <= np.ceil(expected))


def test_residual_deterministic_part_is_exact():
    w = np.array([0.5, 0.26, 0.14, 0.1])
    n = 10
    rng = np.random.default_rng(3)
    for _ in range(200):
        idx = residual_resample(w, rng, n)
        assert idx.size == n
        # the first sum(floor(n w)) = 9 entries are exactly the floor copies, in order
        np.testing.assert_array_equal(idx[:9], [0, 0, 0, 0, 0, 1, 1, 2, 3])
        counts = np.bincount(idx, minlength=4)
        assert np.all(counts >= [5, 2, 1, 1])
    # the last copy is drawn from the residuals (0, 0.6, 0.4, 0): particle 1
    # gets it with probability 0.6 (drawing from the original weights gives 0.26,
    # and particles 0 and 3 could get it)
    last = np.array([residual_resample(w, rng, n)[9] for _ in range(4000)])
    assert abs(np.mean(last == 1) - 0.6) < 0.04
    assert np.all((last == 1) | (last == 2))


def test_resample_n_and_exact_weights():
    rng = np.random.default_rng(0)
    for f in RESAMPLERS.values():
        idx = f(np.array([0.0, 1.0, 0.0]), rng, 7)
        assert idx.shape == (7,) and np.all(idx == 1)


@pytest.mark.parametrize("bad", [[], [np.nan, 1.0], [-0.1, 1.0], [0.0, 0.0], [[0.5, 0.5]]])
def test_resamplers_reject_bad_weights(bad):
    rng = np.random.default_rng(0)
    for f in RESAMPLERS.values():
        with pytest.raises(ValueError, match="weights"):
            f(np.array(bad, dtype=float), rng)
    with pytest.raises(ValueError, match="n"):
        RESAMPLERS["systematic"]([1.0], rng, 0)
    with pytest.raises(ValueError, match="unknown resampler 'bogus'"):
        get_resampler("bogus")


def test_log_weights_never_underflow():
    rng = np.random.default_rng(0)
    log_w = -1e5 + rng.normal(0, 3, size=100_000)  # exp() of these is 0.0
    assert np.all(np.exp(log_w) == 0.0)
    w = normalized_weights(log_w)
    assert np.isclose(w.sum(), 1.0) and np.all(np.isfinite(w))
    assert np.argmax(w) == np.argmax(log_w)
    idx = systematic_resample(w, rng)
    assert idx.size == log_w.size
    # all zero weights: documented uniform fallback
    np.testing.assert_allclose(normalized_weights(np.full(4, -np.inf)), 0.25)
    with pytest.raises(ValueError, match="NaN"):
        normalized_weights([0.0, np.nan])


def test_effective_sample_size():
    assert effective_sample_size(np.ones(50)) == pytest.approx(50)
    assert effective_sample_size(np.r_[1.0, np.zeros(9)]) == pytest.approx(1)
    assert effective_sample_size([3.0, 1.0]) == pytest.approx(16 / 10)


def test_particle_set_basics_and_errors():
    rng = np.random.default_rng(5)
    p = ParticleSet.around([10.0, 20.0, 0.5], 1000, rng, sigma_xy=2.0, sigma_theta=0.1)
    assert p.n == 1000 and p.poses.shape == (1000, 3)
    assert abs(p.x.mean() - 10) < 0.3 and abs(p.y.std() - 2) < 0.2
    q = p.take(np.array([3, 3, 7]))
    q.x[0] += 1.0
    assert q.x[1] == p.x[3] and q.x[0] != p.x[3]  # copies are independent
    with pytest.raises(ValueError, match="at least 1 particle, got 0"):
        ParticleSet([], [], [])
    with pytest.raises(ValueError, match="whole number >= 1, got 0"):
        ParticleSet.around([0, 0, 0], 0, rng)
    with pytest.raises(ValueError, match="sigma_xy"):
        ParticleSet.around([0, 0, 0], 5, rng, sigma_xy=-1.0)
    with pytest.raises(ValueError, match="finite"):
        ParticleSet([np.nan], [0], [0])


def test_weight_filter_eq_5_4():
    prev = np.log(np.array([0.5, 0.25, 0.25]))
    lik = np.log(np.array([0.1, 0.8, 0.4]))
    out = filter_weights(prev, lik, resampled=False)
    np.testing.assert_allclose(normalized_weights(out), np.array([0.05, 0.2, 0.1]) / 0.35)
    # right after a resampling: w_{t-1} = 1
    np.testing.assert_allclose(normalized_weights(filter_weights(prev, lik, resampled=True)), np.array([0.1, 0.8, 0.4]) / 1.3)
    # NaN (no evidence) leaves weights unchanged
    np.testing.assert_allclose(normalized_weights(filter_weights(prev, np.full(3, np.nan), False)), [0.5, 0.25, 0.25])
    # memory < 1 forgets: equal weights come back geometrically
    half = filter_weights(prev, np.zeros(3), False, memory=0.5)
    np.testing.assert_allclose(normalized_weights(half), np.sqrt([0.5, 0.25, 0.25]) / np.sqrt([0.5, 0.25, 0.25]).sum())


def test_resampling_policy():
    p = ParticleSet(np.zeros(10), np.zeros(10), np.zeros(10), np.r_[0.0, np.full(9, -50.0)])
    assert ResamplingPolicy("every").should_resample(3, p)
    pol = ResamplingPolicy("interval", interval=4)
    assert [pol.should_resample(s, p) for s in range(1, 9)] == [False, False, False, True] * 2
    assert ResamplingPolicy("ess", ess_fraction=0.5).should_resample(1, p)
    assert not ResamplingPolicy("ess", ess_fraction=0.5).should_resample(1, ParticleSet(np.zeros(10), np.zeros(10), np.zeros(10)))
    for bad in (dict(mode="sometimes"), dict(interval=0), dict(ess_fraction=0.0), dict(memory=1.5)):
        with pytest.raises(ValueError):
            ResamplingPolicy(**bad)
