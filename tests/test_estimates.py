"""Estimate extraction (thesis §6.1.2)."""

import numpy as np
import pytest

from msslam_teach.localization.estimates import (
    best_particle,
    circular_mean,
    extract_estimate,
    kmeans_clusters,
    kmeans_pose,
    mean_pose,
    weighted_mean_pose,
)
from msslam_teach.localization.particles import ParticleSet


def two_clusters(rng, n_big=70, n_small=30):
    a = rng.normal([20.0, 20.0], 1.5, size=(n_big, 2))
    b = rng.normal([80.0, 70.0], 1.5, size=(n_small, 2))
    xy = np.vstack([a, b])
    theta = np.r_[np.full(n_big, 0.3), np.full(n_small, -2.0)]
    return ParticleSet(xy[:, 0], xy[:, 1], theta)


def test_mean_lands_between_clusters_kmeans_does_not():
    rng = np.random.default_rng(0)
    p = two_clusters(rng)
    m = mean_pose(p)
    assert np.hypot(m[0] - 20, m[1] - 20) > 10  # between the two groups
    k = kmeans_pose(p, rng=1, merge_distance=10.0)
    assert np.hypot(k[0] - 20, k[1] - 20) < 1.0
    assert abs(k[2] - 0.3) < 1e-9


def test_heaviest_cluster_wins_not_the_biggest():
    rng = np.random.default_rng(1)
    p = two_clusters(rng)
    p.log_w[70:] = 3.0  # the 30 small-cluster particles carry most weight
    k = kmeans_pose(p, rng=2, merge_distance=10.0)
    assert np.hypot(k[0] - 80, k[1] - 70) < 1.0
    w = weighted_mean_pose(p)
    assert np.hypot(w[0] - 80, w[1] - 70) < np.hypot(mean_pose(p)[0] - 80, mean_pose(p)[1] - 70)


def test_empty_clusters_dropped_and_deterministic():
    # only two distinct positions: k=3 must give at most 2 non-empty clusters
    p = ParticleSet(np.r_[np.zeros(5), np.full(5, 50.0)], np.zeros(10), np.zeros(10))
    labels, total = kmeans_clusters(p, 3, rng=0)
    assert total.size <= 3 and np.all(total > 0) and np.isclose(total.sum(), 1.0)
    assert labels.max() == total.size - 1
    rng = np.random.default_rng(7)
    q = ParticleSet.around([40, 40, 1.0], 500, rng, 5.0, 0.2)
    np.testing.assert_array_equal(kmeans_pose(q, rng=3), kmeans_pose(q, rng=3))


def test_thesis_kmeans_on_one_cloud_and_merging():
    rng = np.random.default_rng(2)
    q = ParticleSet.around([40, 40, 1.0], 2000, rng, 3.0, 0.05)
    thesis = kmeans_pose(q, rng=0)
    merged = kmeans_pose(q, rng=0, merge_distance=8.0)
    # the thesis estimate is one third of a single cloud: off-centre
    assert np.hypot(thesis[0] - 40, thesis[1] - 40) > 1.0
    assert np.hypot(merged[0] - 40, merged[1] - 40) < 0.3


def test_best_and_circular():
    p = ParticleSet([1, 2, 3], [4, 5, 6], [0.1, 0.2, 0.3], [-5.0, -1.0, -3.0])
    np.testing.assert_allclose(best_particle(p), [2, 5, 0.2])
    assert circular_mean([np.pi - 0.1, -np.pi + 0.1]) == pytest.approx(np.pi, abs=1e-9) or circular_mean([np.pi - 0.1, -np.pi + 0.1]) == pytest.approx(
        -np.pi, abs=1e-9
    )
    assert np.isfinite(circular_mean([0.0, np.pi]))


def test_all_estimators_finite_with_zero_weights():
    rng = np.random.default_rng(3)
    p = ParticleSet.around([10, 10, 0.0], 50, rng, 1.0, 0.1)
    p.log_w[:] = -np.inf
    for m in ("best", "mean", "weighted_mean", "kmeans", "kmeans_merged"):
        assert np.all(np.isfinite(extract_estimate(p, m, rng=0)))
    with pytest.raises(ValueError, match="unknown estimate method 'median'"):
        extract_estimate(p, "median")
    with pytest.raises(ValueError, match="k must be"):
        kmeans_clusters(p, 0)


def test_merged_estimate_ignores_negligible_strays_only():
    rng = np.random.default_rng(8)
    q = ParticleSet.around([40, 40, 0.5], 200, rng, 1.0, 0.02)
    q.x[0], q.y[0] = 95.0, 95.0  # a stray far away
    q.log_w[0] = -30.0  # weight ~1e-13 of the others
    est = kmeans_pose(q, rng=0, merge_distance=12.0)
    rest = ParticleSet(q.x[1:], q.y[1:], q.theta[1:])
    np.testing.assert_allclose(est, weighted_mean_pose(rest), atol=1e-9)
    q.log_w[0] = 0.0  # with a full share it counts: k-means gives it its own light cluster, which loses
    labels, total = kmeans_clusters(q, 3, rng=0)
    assert np.isclose(total.min(), 1 / 200) and labels[0] != labels[1]
    np.testing.assert_allclose(kmeans_pose(q, rng=0, merge_distance=12.0)[:2], weighted_mean_pose(rest)[:2], atol=0.2)
    assert weighted_mean_pose(q)[0] > weighted_mean_pose(rest)[0] + 0.2  # the plain weighted mean is pulled


def test_large_clouds_cluster_on_a_subsample_with_the_same_answer():
    rng = np.random.default_rng(9)
    n_big, n_small = 21_000, 9_000
    xy = np.vstack([rng.normal([20.0, 20.0], 1.5, (n_big, 2)), rng.normal([80.0, 70.0], 1.5, (n_small, 2))])
    p = ParticleSet(xy[:, 0], xy[:, 1], np.zeros(n_big + n_small))
    labels, total = kmeans_clusters(p, 3, rng=1, max_points=2000)
    assert labels.shape == (30_000,) and np.isclose(total.sum(), 1.0)
    # every particle of one group shares the label of its group's first particle's group
    assert len(set(labels[:n_big]) & set(labels[n_big:])) == 0
    est = kmeans_pose(p, rng=1, merge_distance=10.0)
    full = xy[:n_big].mean(axis=0)
    assert np.hypot(*(est[:2] - full)) < 0.05
    p.log_w[n_big:] = 2.0  # now the small group carries most weight
    est = kmeans_pose(p, rng=1, merge_distance=10.0)
    assert np.hypot(est[0] - 80, est[1] - 70) < 0.2
