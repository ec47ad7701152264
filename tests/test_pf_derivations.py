"""The numbers chapter 5's derivations check: importance weights, N_eff, Augmented MCL, KLD-sampling, resampler variance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from msslam_teach.localization.particles import systematic_resample
from msslam_teach.viz import pf_derivations as pfd


@pytest.fixture(scope="module")
def tracking():
    return pfd.run_with_weights(seed=3)


def test_weights_before_resampling_give_the_filters_own_ess(tracking):
    w = tracking["weights"]
    assert len(w) == len(tracking["ess"]) == len(tracking["clouds"]) == tracking["truth"].shape[0] > 50
    for wt in w:
        assert wt.shape == (100,) and abs(wt.sum() - 1) < 1e-12 and wt.min() >= 0
    ess = np.array([pfd.ess_of(wt) for wt in w])
    assert np.abs(ess - tracking["ess"]).max() < 1e-9
    # the weights are uneven (a weighting step), so N_eff is below N at every step but never below 1
    assert np.all((ess >= 1) & (ess < 100))
    assert np.isfinite(tracking["w_avg"]).all() and (tracking["w_avg"] > 0).all()


def test_ess_extremes():
    assert pfd.ess_of(np.ones(7)) == pytest.approx(7)
    assert pfd.ess_of([0, 0, 3.0, 0]) == pytest.approx(1)
    assert pfd.ess_of([0.5, 0.25, 0.125, 0.125]) == pytest.approx(1 / 0.34375)


def test_augmented_mcl_injects_after_a_drop_only():
    w_avg = np.r_[np.full(20, 0.5), np.full(5, 0.005), np.full(10, 0.5)]
    out = pfd.augmented_mcl(w_avg, alpha_slow=0.05, alpha_fast=0.5)
    assert np.all(out["inject"][:20] == 0)
    # one step after the drop w_fast is about half of w_slow: inject about half
    expected_fast = 0.5 + 0.5 * (0.005 - 0.5)
    expected_slow = 0.5 + 0.05 * (0.005 - 0.5)
    assert out["inject"][20] == pytest.approx(1 - expected_fast / expected_slow)
    assert out["inject"][24] > 0.9
    assert out["inject"][-1] < 0.05
    # NaN (no reading) keeps both averages
    out2 = pfd.augmented_mcl(np.r_[0.5, np.nan, 0.5])
    assert out2["slow"][1] == 0.5 and out2["fast"][1] == 0.5
    with pytest.raises(ValueError, match="alpha_slow"):
        pfd.augmented_mcl(w_avg, alpha_slow=0.5, alpha_fast=0.1)


def test_kld_bound_is_the_chi_square_quantile_over_two_epsilon():
    assert float(pfd.kld_bound(1)) == 1.0
    for k in (2, 10, 50, 500):
        exact = chi2.ppf(0.99, k - 1) / (2 * 0.05)
        assert float(pfd.kld_bound(k, 0.05, 0.01)) == pytest.approx(exact, rel=0.03 if k > 2 else 0.15)
    assert np.all(np.diff(pfd.kld_bound(np.arange(2, 200))) > 0)
    with pytest.raises(ValueError, match="epsilon"):
        pfd.kld_bound(10, epsilon=0.0)


def test_kld_sampling_stops_at_the_bound_of_the_bins_it_has_seen():
    rng = np.random.default_rng(0)
    poses = np.column_stack([rng.uniform(0, 100, 50_000), rng.uniform(0, 100, 50_000), np.zeros(50_000)])
    got = pfd.kld_sample_size(poses)
    n, k = got["n"], got["k"]
    assert k == pfd.occupied_bins(poses[:n])
    assert n >= pfd.kld_bound(k) > n - 1
    # a narrow cloud needs far fewer
    narrow = np.column_stack([rng.normal(50, 2, 5000), rng.normal(50, 2, 5000), np.zeros(5000)])
    assert pfd.kld_sample_size(narrow)["n"] < n / 10
    assert pfd.kld_sample_size(poses[:5])["n"] is None


def test_systematic_variance_exact_against_draws():
    w, h = np.array([0.4, 0.1, 0.4, 0.1]), np.array([1.0, 0.0, 1.0, 0.0])
    assert pfd.systematic_variance(w, h) == pytest.approx(0.06)
    assert pfd.multinomial_variance(w, h) == pytest.approx(0.04)
    rng = np.random.default_rng(5)
    w2 = rng.random(9)
    h2 = rng.normal(size=9)
    est = [np.bincount(systematic_resample(w2, rng), minlength=9) @ h2 / 9 for _ in range(20_000)]
    assert np.var(est) == pytest.approx(pfd.systematic_variance(w2, h2), rel=0.05, abs=1e-4)


def test_copy_counts_sum_to_n_and_follow_the_weights():
    rng = np.random.default_rng(2)
    w = np.array([0.1, 0.6, 0.3])
    c = pfd.copy_counts(w, "multinomial", 3000, rng)
    assert c.shape == (3000, 3) and np.all(c.sum(axis=1) == 3)
    assert np.allclose(c.mean(axis=0), 3 * w, atol=0.06)


def test_steps_to_underflow():
    assert pfd.steps_to_underflow(1e-3, 4) == math.ceil(math.log(np.nextafter(0.0, 1.0)) / (4 * math.log(1e-3))) == 27
    assert pfd.steps_to_underflow(1e-3, 4, subnormal=False) == 26
    with pytest.raises(ValueError, match="likelihood"):
        pfd.steps_to_underflow(1.5)


def test_cloud_nees_against_a_direct_computation(tracking):
    clouds, truth = np.stack(tracking["clouds"][:5]), tracking["truth"][:5]
    got = pfd.cloud_nees(clouds, truth)
    for t in range(5):
        c = clouds[t]
        mean = c.mean(axis=0)
        mean[2] = np.angle(np.exp(1j * c[:, 2]).mean())
        d = c - mean
        d[:, 2] = np.angle(np.exp(1j * d[:, 2]))
        cov = np.cov(d.T) + np.diag([1e-9, 1e-9, 1e-12])
        e = mean - truth[t]
        e[2] = np.angle(np.exp(1j * e[2]))
        assert got[t] == pytest.approx(e @ np.linalg.solve(cov, e), rel=1e-9)
