"""One pose from a cloud of particles (thesis §6.1.2, "Estimate Extraction").

The thesis tried three ways and kept the last: the best particle (noisy, and
occasionally far off when a bad particle scores well), the mean (smooth, but
lands between two clusters that track two hypotheses; a weighted mean helps a
little), and k-means with 3 clusters, dropping empty clusters and reporting
the centroid of the cluster with the largest total weight.

Every function takes a :class:`~msslam_teach.localization.particles.ParticleSet`
and returns a ``(3,)`` array ``[x, y, theta]``; headings are averaged on the
circle (the mean of unit vectors), never as raw numbers.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.cluster.vq import kmeans2, vq

from msslam_teach import checks, seeds
from msslam_teach.localization.particles import ParticleSet, systematic_resample, weighted_sum


def circular_mean(angles, weights=None) -> float:
    """Weighted mean direction of ``angles`` (rad), from the mean unit vector.

    If the vectors cancel exactly (e.g. two opposite headings) the result is
    the direction of the first angle, so it is always finite.
    """
    a = np.asarray(angles, dtype=float)
    w = np.ones_like(a) if weights is None else np.asarray(weights, dtype=float)
    s = weighted_sum(w, np.sin(a))
    c = weighted_sum(w, np.cos(a))
    if abs(s) < 1e-12 and abs(c) < 1e-12:
        return float(a[0])
    return float(np.arctan2(s, c))


def best_particle(particles: ParticleSet) -> np.ndarray:
    """The pose of the particle with the largest weight (ties: the first)."""
    i = int(np.argmax(particles.log_w))
    return np.array([particles.x[i], particles.y[i], particles.theta[i]])


def mean_pose(particles: ParticleSet) -> np.ndarray:
    """The unweighted mean pose (circular mean heading)."""
    return np.array([particles.x.mean(), particles.y.mean(), circular_mean(particles.theta)])


def weighted_mean_pose(particles: ParticleSet, weights=None) -> np.ndarray:
    """The weighted mean pose, weights from the normalised log-weights.

    ``weights`` may pass in ``particles.weights()`` when the caller has it
    already (it is not checked).
    """
    w = particles.weights() if weights is None else weights
    return np.array([weighted_sum(w, particles.x), weighted_sum(w, particles.y), circular_mean(particles.theta, w)])


def kmeans_clusters(particles: ParticleSet, k: int = 3, rng=None, iterations: int = 10, max_points: int = 4000, weights=None):
    """Cluster the particle positions with SciPy's k-means (``kmeans2``, k-means++ start).

    Clouds larger than ``max_points`` are clustered on a weight-proportional
    (systematic) subsample of ``max_points`` particles; every particle then
    joins its nearest centroid (``scipy.cluster.vq.vq``). That keeps the cost
    linear in the number of particles with a small constant, and the
    centroids are those of the weighted cloud up to the subsample's noise.

    Parameters
    ----------
    particles : ParticleSet
    k : int
        Number of clusters (thesis: 3); fewer if there are fewer particles.
    rng : numpy.random.Generator or int, optional
        Seeds the k-means++ initialisation; same seed, same clusters.
    iterations : int
        k-means iterations.
    max_points : int
        Largest cloud clustered directly.
    weights : (P,) array, optional
        ``particles.weights()`` if the caller has it already (not checked).

    Returns
    -------
    labels : (P,) ndarray of int
        Cluster of each particle, relabelled ``0 .. K-1`` over the non-empty
        clusters only (empty clusters are dropped).
    total_weight : (K,) ndarray
        Sum of normalised weights of each kept cluster.
    """
    checks.whole("k", k, low=1, unit="clusters")
    rng = seeds.generator(rng)
    xy = particles.xy
    k = min(int(k), particles.n)
    w = particles.weights() if weights is None else weights
    if k == 1 or np.ptp(xy, axis=0).max() == 0.0:
        labels = np.zeros(particles.n, dtype=np.intp)
    else:
        with warnings.catch_warnings():
            # an empty cluster is expected (and dropped below), not a problem
            warnings.filterwarnings("ignore", message="One of the clusters is empty")
            # k-means++ divides by zero when there are fewer distinct points
            # than clusters; then start from random particles instead
            warnings.filterwarnings("error", category=RuntimeWarning)
            data = xy
            if particles.n > max_points:
                data = xy[systematic_resample(w, rng, max_points)]
            try:
                centroids, labels = kmeans2(data, k, iter=iterations, minit="++", rng=rng, check_finite=False)
            except (RuntimeWarning, ValueError):
                centroids, labels = kmeans2(data, k, iter=iterations, minit="points", rng=rng, check_finite=False)
        if data is not xy:
            labels, _ = vq(xy, centroids, check_finite=False)
    labels = np.asarray(labels, dtype=np.intp)
    counts = np.bincount(labels)
    used = np.flatnonzero(counts)  # drop the empty clusters, relabel 0 .. K-1
    remap = np.zeros(counts.size, dtype=np.intp)
    remap[used] = np.arange(used.size)
    labels = remap[labels]
    total = np.bincount(labels, weights=w, minlength=used.size)
    return labels, total


def kmeans_pose(particles: ParticleSet, k: int = 3, rng=None, merge_distance: float = 0.0, weights=None) -> np.ndarray:
    """Centroid of the heaviest of ``k`` k-means clusters (thesis §6.1.2, App. C.2).

    The thesis' choice: cluster the positions into 3 groups, drop empty ones,
    keep the group with the largest cumulative weight, report its centroid.
    The centroid here is the weighted mean of the cluster's members (equal
    to the plain centroid right after resampling, when weights are equal),
    with the circular mean of their headings.

    Parameters
    ----------
    particles : ParticleSet
    k : int
        Number of clusters (thesis: 3).
    rng : numpy.random.Generator or int, optional
        Seeds k-means; same seed, same estimate.
    merge_distance : float
        Clusters whose centroid lies within this many inches of the winning
        cluster's centroid join it (0, the thesis, merges nothing). k-means
        always splits one compact cloud into ``k`` pieces, so the thesis
        estimate sits a little off-centre of a unimodal cloud; merging close
        pieces removes that bias while two distant hypotheses stay apart.
        With merging on, particles of weight below ``1e-3 / P`` are left
        out (together they carry less than 0.1 % of the weight), and a
        cloud whose far tail is negligible is not clustered at all (see
        Notes).
    weights : (P,) array, optional
        ``particles.weights()`` if the caller has it already (not checked).

    Notes
    -----
    With merging on, k-means is skipped for a unimodal cloud and the
    weighted mean returned, which is what the merged k-means returns when
    all its clusters merge. Let ``d_i`` be each particle's distance from the
    weighted mean and the *far tail* the particles with ``d_i`` beyond half
    the merge distance. If there is no far tail, every cluster centroid lies
    within the merge distance of every other and the weighted mean is the
    merged k-means answer exactly. If the far tail's first moment
    ``T = Σ_far w_i d_i`` is at most :data:`TAIL_TOLERANCE` (0.1 in), the
    tail carries under 2 % of the weight and can move the weighted mean by
    at most ``T / (1 - Σ_far w_i)``: whether k-means would set those stray
    particles apart or not, the estimate changes by about a tenth of an inch,
    a fiftieth of the 5 in the filter counts as converged. Only a cloud with a
    real rival hypothesis (or a spread-out one, as after an unknown start or
    a kidnapping) is clustered. The filters give the estimate a random
    stream of its own, so whether k-means runs or not, the particles go on
    the same. This spares the k-means call on most of the steps that need
    one by the exact test alone (stray particles a few inches out), which
    at 10⁴ particles are most of the steps.
    """
    checks.non_negative("merge_distance", merge_distance, unit="in")
    w = particles.weights() if weights is None else weights
    if merge_distance > 0:
        # particles that together carry a negligible share of the weight (each
        # below 1e-3 / P) are left out: stray particles far from the cloud
        # would otherwise force a k-means call without moving the answer
        least = min(NEGLIGIBLE / particles.n, w.max())
        if w.min() < least:  # some are negligible (one reduction when none is)
            keep = w >= least
            particles = ParticleSet._trusted(particles.x[keep], particles.y[keep], particles.theta[keep], particles.log_w[keep])
            w = particles.weights()
        # Shortcut (see Notes): every cluster centroid is an average of its
        # members, so if all particles lie within r of the weighted mean, all
        # centroids lie within 2r of each other; with 2r <= merge_distance
        # every cluster merges into the winner and the answer is the weighted
        # mean itself. A far tail of first moment <= TAIL_TOLERANCE is let pass.
        mean = weighted_mean_pose(particles, w)
        dx, dy = particles.x - mean[0], particles.y - mean[1]
        r2 = dx * dx + dy * dy
        reach = 0.25 * merge_distance * merge_distance
        if not r2.max() > reach:  # no particle beyond half the merge distance
            return mean
        far = r2 > reach
        if weighted_sum(w[far], np.sqrt(r2[far])) <= TAIL_TOLERANCE:
            return mean
    labels, total = kmeans_clusters(particles, k, rng, weights=w)
    best = int(np.argmax(total))
    members = labels == best
    if merge_distance > 0 and total.size > 1:
        xy = particles.xy
        counts = np.bincount(labels, minlength=total.size).astype(float)
        cx = np.bincount(labels, weights=xy[:, 0], minlength=total.size) / counts
        cy = np.bincount(labels, weights=xy[:, 1], minlength=total.size) / counts
        near = np.hypot(cx - cx[best], cy - cy[best]) <= merge_distance
        members = near[labels]
    w = w[members]
    if not w.sum() > 0:
        w = np.ones(int(members.sum()))
    w = w / w.sum()
    return np.array(
        [
            weighted_sum(w, particles.x[members]),
            weighted_sum(w, particles.y[members]),
            circular_mean(particles.theta[members], w),
        ]
    )


NEGLIGIBLE = 1e-3
"""Particles with weight below ``NEGLIGIBLE / P`` are ignored by the merged estimate."""

TAIL_TOLERANCE = 0.1
"""Largest first moment ``Σ w_i d_i`` (in) of the far tail of a cloud that the
merged estimate still treats as one cluster (see :func:`kmeans_pose`)."""

MERGE_DISTANCE = 12.0
"""Merge distance (in) of the ``kmeans_merged`` estimator: about twice the
extent of a converged 100-particle cloud on the default map, well under the
distance between two rival hypotheses (a joist period is 18 in)."""

ESTIMATORS = {
    "best": best_particle,
    "mean": mean_pose,
    "weighted_mean": weighted_mean_pose,
    "kmeans": kmeans_pose,
    "kmeans_merged": lambda particles, rng=None: kmeans_pose(particles, rng=rng, merge_distance=MERGE_DISTANCE),
}
"""Estimate extractors by name."""


def extract_estimate(particles: ParticleSet, method: str = "kmeans", rng=None, weights=None) -> np.ndarray:
    """The pose estimate by ``method`` (``best``, ``mean``, ``weighted_mean``, ``kmeans``, ``kmeans_merged``).

    ``weights`` may pass in ``particles.weights()`` when the caller has it
    already (it is not checked).
    """
    if method not in ESTIMATORS:
        raise ValueError(f"unknown estimate method {method!r}; expected one of {', '.join(ESTIMATORS)}")
    if method == "kmeans":
        return kmeans_pose(particles, rng=rng, weights=weights)
    if method == "kmeans_merged":
        return kmeans_pose(particles, rng=rng, merge_distance=MERGE_DISTANCE, weights=weights)
    if method == "weighted_mean":
        return weighted_mean_pose(particles, weights)
    return ESTIMATORS[method](particles)


__all__ = ["circular_mean", "best_particle", "mean_pose", "weighted_mean_pose", "kmeans_clusters", "kmeans_pose", "ESTIMATORS", "extract_estimate"]
