"""Shortcuts the particle filter takes for speed (benchmark ``bench_pf``), held to what they promise.

* The merged k-means estimate skips k-means for a unimodal cloud whose far
  tail is negligible (``estimates.TAIL_TOLERANCE``): the answer is then the
  weighted mean, within the documented bound of what k-means gives.
* A cloud with a rival hypothesis is still clustered.
* Particle generation copes with every particle on one heading (the mean
  resultant length rounding a hair above 1).
"""

import numpy as np
import pytest

from msslam_teach.io.types import Reading, Scan
from msslam_teach.localization import estimates as E
from msslam_teach.localization.estimates import MERGE_DISTANCE, TAIL_TOLERANCE, extract_estimate, weighted_mean_pose
from msslam_teach.localization.particles import ParticleSet, weighted_sum
from msslam_teach.localization.pf import make_pf
from msslam_teach.world.builtin import builtin_map


def _cloud_with_strays(seed, n=100, stray_weight=0.1, stray_distance=15.0, n_strays=3):
    rng = np.random.default_rng(seed)
    xy = rng.normal([50.0, 40.0], 1.2, size=(n, 2))
    ang = rng.uniform(-np.pi, np.pi, n_strays)
    xy[:n_strays] = np.array([50.0, 40.0]) + stray_distance * np.column_stack([np.cos(ang), np.sin(ang)])
    log_w = rng.normal(0.0, 0.2, n)
    log_w[:n_strays] = np.log(stray_weight)  # light, but above the negligible level (1e-3 / P)
    return ParticleSet(xy[:, 0], xy[:, 1], rng.normal(0.5, 0.02, n), log_w)


def _tail(p):
    w = p.weights()
    m = weighted_mean_pose(p, w)
    d = np.hypot(p.x - m[0], p.y - m[1])
    far = d > MERGE_DISTANCE / 2
    return weighted_sum(w[far], d[far]), float(w[far].sum())


@pytest.mark.parametrize("seed", range(6))
def test_negligible_tail_skips_kmeans_and_stays_within_the_bound(seed, monkeypatch):
    p = _cloud_with_strays(seed)
    tail, w_far = _tail(p)
    assert 0 < tail <= TAIL_TOLERANCE  # strays beyond the exact shortcut's reach, yet light
    calls = []
    real = E.kmeans_clusters
    monkeypatch.setattr(E, "kmeans_clusters", lambda *a, **k: calls.append(1) or real(*a, **k))
    gated = extract_estimate(p, "kmeans_merged", rng=np.random.default_rng(seed))
    assert calls == []  # no k-means call
    np.testing.assert_allclose(gated, weighted_mean_pose(p), rtol=0, atol=1e-12)
    # what k-means itself says (the gate switched off): within T / (1 - W_far)
    monkeypatch.setattr(E, "TAIL_TOLERANCE", -1.0)
    clustered = extract_estimate(p, "kmeans_merged", rng=np.random.default_rng(seed))
    assert calls == [1]
    gap = float(np.hypot(*(gated[:2] - clustered[:2])))
    assert gap <= tail / (1 - w_far) + 1e-9
    assert abs(gated[2] - clustered[2]) < 0.01


def test_a_rival_hypothesis_is_still_clustered():
    """30 % of the weight 18 in away (a joist period): k-means runs and the heavier cluster wins."""
    rng = np.random.default_rng(3)
    a = rng.normal([30.0, 30.0], 1.0, size=(70, 2))
    b = rng.normal([48.0, 30.0], 1.0, size=(30, 2))
    xy = np.vstack([a, b])
    p = ParticleSet(xy[:, 0], xy[:, 1], np.zeros(100))
    tail, _ = _tail(p)
    assert tail > TAIL_TOLERANCE
    est = extract_estimate(p, "kmeans_merged", rng=np.random.default_rng(0))
    assert np.hypot(est[0] - 30.0, est[1] - 30.0) < 0.5
    mean = weighted_mean_pose(p)
    assert np.hypot(mean[0] - 30.0, mean[1] - 30.0) > 4.0  # the weighted mean would sit between them


def test_generation_with_every_particle_on_one_heading():
    """All particles on one heading (Alg. 8): the mean resultant length can round above 1."""
    world = builtin_map("default")
    pf = make_pf(world, world.start, ("ir", "joist", "light"), np.random.default_rng(0), particles=100, heading="known")
    w = pf.particles.weights()

    def resultant(theta):
        t = np.full(pf.particles.n, theta)
        return float(np.hypot(weighted_sum(w, np.cos(t)), weighted_sum(w, np.sin(t))))

    # a heading where the length of the mean unit vector of 100 equal headings rounds above 1
    # (which headings do depends on the summation's rounding; many of them do)
    theta = next(t for t in np.arange(-3.0, 3.0, 0.01) if resultant(t) > 1.0)
    pf.particles.theta[:] = theta
    headings, spread = pf.generation_headings(Scan(()))
    assert spread == 0.0 and headings.shape == (1,) and abs(headings[0] - theta) < 1e-12
    poses = pf.generate(Scan((Reading("joist", 0.0, 1.0),)), 50)
    assert np.all(np.isfinite(poses)) and np.allclose(poses[:, 2], theta)


def test_cloud_likelihood_given_the_total_and_no_nan_is_the_same_number():
    """The filter scores one cloud against several sensors: the weight total and the
    NaN check it already has give the very same score as looking again."""
    from msslam_teach.localization.kidnap import cloud_likelihood

    rng = np.random.default_rng(3)
    w = rng.random(257)
    w /= w.sum()
    lk = rng.random(257) * 0.7 + 0.02
    plain = cloud_likelihood(w, lk)
    assert plain == cloud_likelihood(w, lk, w.sum(), True) == cloud_likelihood(w, lk, total=w.sum())
    assert plain == pytest.approx(float(np.sum(w * lk)), rel=1e-12)
    holes = lk.copy()
    holes[::3] = np.nan  # a sensor with no opinion at some particles is still masked
    ok = ~np.isnan(holes)
    assert cloud_likelihood(w, holes, w.sum()) == pytest.approx(float(np.sum(w[ok] * holes[ok]) / w[ok].sum()), rel=1e-12)
