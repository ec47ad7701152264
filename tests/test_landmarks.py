"""The Rao-Blackwellized landmark filter: batched 2x2 EKFs, association, management, no shared maps."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from msslam_teach.io.types import RangeScan
from msslam_teach.slam.landmarks import (
    LandmarkConfig,
    LandmarkMaps,
    det2,
    initial_covariance,
    inv2,
    observation_to_world,
    points_to_observations,
    predict_observation,
)


def rb(pose, point):
    """Range and bearing of a world point from a pose (test oracle)."""
    dx, dy = point[0] - pose[0], point[1] - pose[1]
    b = np.arctan2(dy, dx) - pose[2]
    return np.array([np.hypot(dx, dy), (b + np.pi) % (2 * np.pi) - np.pi])


def test_batched_2x2_algebra_matches_numpy():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(7, 5, 2, 2)) + 3 * np.eye(2)
    np.testing.assert_allclose(det2(a), np.linalg.det(a), rtol=1e-12)
    np.testing.assert_allclose(inv2(a), np.linalg.inv(a), rtol=1e-10)
    with pytest.raises(ValueError, match="singular"):
        inv2(np.zeros((2, 2)))


def test_measurement_jacobian_matches_finite_differences():
    pose = np.array([3.0, -2.0, 0.7])
    m = np.array([20.0, 11.0])
    _, H = predict_observation(pose, m)
    eps = 1e-6
    num = np.column_stack([(rb(pose, m + eps * e) - rb(pose, m - eps * e)) / (2 * eps) for e in np.eye(2)])
    np.testing.assert_allclose(H, num, atol=1e-7)
    z = rb(pose, m)
    np.testing.assert_allclose(observation_to_world(pose, z), m, atol=1e-12)
    np.testing.assert_allclose(points_to_observations([[3.0, 4.0]]), [[5.0, np.arctan2(4, 3)]])


def test_ekf_update_equals_a_per_particle_textbook_update():
    """The batched FastSLAM 1.0 update (Alg. 2) against a plain loop over particles."""
    cfg = LandmarkConfig(association="known", capacity=2)
    P = 4
    maps = LandmarkMaps(P, cfg)
    rng = np.random.default_rng(1)
    poses = np.column_stack([rng.normal(0, 1, P), rng.normal(0, 1, P), rng.normal(0, 0.1, P)])
    z0 = np.array([[30.0, 0.3], [25.0, -0.6]])
    maps.observe(poses, z0, ids=[0, 1])
    mean0, cov0 = maps.mean.copy(), maps.cov.copy()
    z1 = np.array([[31.0, 0.28], [24.5, -0.58]])
    poses1 = poses + np.array([0.5, -0.3, 0.01])
    obs = maps.observe(poses1, z1, ids=[0, 1])
    R = cfg.R
    for p in range(P):
        ll = 0.0
        for k in range(2):
            mu, sig = mean0[p, k], cov0[p, k]
            zh, H = predict_observation(poses1[p], mu)
            S = H @ sig @ H.T + R
            nu = z1[k] - zh
            nu[1] = (nu[1] + np.pi) % (2 * np.pi) - np.pi
            K = sig @ H.T @ np.linalg.inv(S)
            np.testing.assert_allclose(maps.mean[p, k], mu + K @ nu, rtol=1e-10)
            np.testing.assert_allclose(maps.cov[p, k], (np.eye(2) - K @ H) @ sig, rtol=1e-8, atol=1e-12)
            ll += multivariate_normal(mean=np.zeros(2), cov=S).logpdf(nu)  # the full density, normaliser included
        assert obs.log_likelihood[p] == pytest.approx(ll, rel=1e-10)
    # a new landmark's covariance is G R G^T
    np.testing.assert_allclose(cov0[0, 0], initial_covariance(poses[0], z0[0], R), rtol=1e-12)


def test_weight_prefers_the_particle_whose_map_is_sure():
    """Same innovation, different landmark covariance: |2 pi S|^(-1/2) is not a common factor.

    Both particles predict the observation exactly (innovation 0), so the
    unnormalised weight exp(-nu S^-1 nu / 2) would tie them at 1; the density
    favours the particle whose landmark estimate is tighter, by the ratio of
    sqrt(det S).
    """
    cfg = LandmarkConfig(association="known", capacity=1)
    maps = LandmarkMaps(2, cfg)
    poses = np.zeros((2, 3))
    z = np.array([[30.0, 0.2]])
    maps.observe(poses, z, ids=[0])
    maps.cov[1, 0] *= 9.0  # particle 1 is far less sure of the landmark
    obs = maps.observe(poses, z, ids=[0], update=False)
    S = []
    for p in range(2):
        _, H = predict_observation(poses[p], maps.mean[p, 0])
        S.append(H @ maps.cov[p, 0] @ H.T + cfg.R)
    ratio = np.exp(obs.log_likelihood[0] - obs.log_likelihood[1])
    assert ratio == pytest.approx(np.sqrt(np.linalg.det(S[1]) / np.linalg.det(S[0])), rel=1e-9)
    assert ratio > 2.0
    # an unexplained observation scores as a match at the gate's edge to an exactly known landmark
    edge = multivariate_normal(mean=np.zeros(2), cov=cfg.R).logpdf([np.sqrt(cfg.gate) * cfg.range_sigma, 0.0])
    assert cfg.unexplained_log_likelihood == pytest.approx(edge, rel=1e-12)


def test_repeated_observations_converge_on_the_landmark():
    cfg = LandmarkConfig(association="known", capacity=1)
    maps = LandmarkMaps(3, cfg)
    rng = np.random.default_rng(2)
    truth = np.array([40.0, 25.0])
    poses = np.array([[0.0, 0.0, 0.0], [5.0, 5.0, 0.5], [10.0, -5.0, 1.0]])
    for _ in range(200):
        z = np.array([rb(poses[0], truth)]) + rng.normal(0, [cfg.range_sigma, cfg.bearing_sigma], size=(1, 2))
        # all three particles see the same reading from the first pose
        maps.observe(np.repeat(poses[:1], 3, axis=0), z, ids=[0])
    err = np.hypot(*(maps.mean[:, 0] - truth).T)
    assert err.max() < 0.5
    first = initial_covariance(poses[0], rb(poses[0], truth), cfg.R)
    assert np.trace(maps.cov[0, 0]) < 0.02 * np.trace(first)


def test_threshold_association_match_new_and_ignore():
    cfg = LandmarkConfig(match_distance=3.0, new_distance=8.0, capacity=4)
    maps = LandmarkMaps(1, cfg)
    pose = np.array([[0.0, 0.0, 0.0]])
    maps.observe(pose, np.array([rb(pose[0], [30.0, 0.0])]))
    assert maps.counts()[0] == 1
    near, middle, far = rb(pose[0], [31.5, 0.0]), rb(pose[0], [35.0, 0.0]), rb(pose[0], [30.0, 20.0])
    match, new = maps.associate(pose, np.array([near, middle, far]))
    assert match.tolist() == [[0, -1, -1]]
    assert new.tolist() == [[False, False, True]]


def test_two_observations_never_update_one_landmark():
    maps = LandmarkMaps(1, LandmarkConfig(match_distance=5.0, new_distance=8.0))
    pose = np.array([[0.0, 0.0, 0.0]])
    maps.observe(pose, np.array([rb(pose[0], [30.0, 0.0])]))
    match, _ = maps.associate(pose, np.array([rb(pose[0], [31.0, 0.0]), rb(pose[0], [30.2, 0.0])]))
    assert match.tolist() == [[-1, 0]]  # the closer observation wins the landmark


def test_mahalanobis_gate_uses_the_covariance():
    cfg = LandmarkConfig(association="mahalanobis", gate=9.21, new_gate=25.0)
    maps = LandmarkMaps(1, cfg)
    pose = np.array([[0.0, 0.0, 0.0]])
    maps.observe(pose, np.array([[40.0, 0.0]]))
    # 1.5 sigma off in range and bearing: d2 about 2*2.25/2 -> a match; 6 sigma off in bearing: new
    match, new = maps.associate(pose, np.array([[40.0 + 1.5 * cfg.range_sigma, 0.0], [40.0, 6 * cfg.bearing_sigma * 1.5]]))
    assert match[0, 0] == 0 and not new[0, 0]
    assert match[0, 1] == -1 and new[0, 1]


def test_landmark_missed_too_often_is_removed():
    cfg = LandmarkConfig(removal_margin=3)
    maps = LandmarkMaps(2, cfg)
    poses = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    maps.observe(poses, np.array([[30.0, 0.1]]))  # seen once
    scan = RangeScan(np.array([-0.5, 0.0, 0.1, 0.5]), np.full(4, 80.0), 100.0)  # the beams reach past it: it should be seen
    removed, expected = [], []
    for _ in range(5):
        obs = maps.observe(poses, np.zeros((0, 2)), scan=scan)
        removed.append(int(obs.removed[0]))
        expected.append(int(obs.expected[0]))
    # removed once misses (4) reach sightings (1) + margin (3); then nothing is left to expect
    assert removed == [0, 0, 0, 1, 0]
    assert expected == [1, 1, 1, 1, 0]
    assert maps.counts().tolist() == [0, 0]


def test_occluded_landmark_is_not_expected():
    maps = LandmarkMaps(1, LandmarkConfig())
    pose = np.array([[0.0, 0.0, 0.0]])
    maps.observe(pose, np.array([[50.0, 0.0]]))
    wall = RangeScan(np.array([-0.1, 0.0, 0.1]), np.full(3, 20.0), 100.0)  # a wall at 20 in hides it
    open_ = RangeScan(np.array([-0.1, 0.0, 0.1]), np.full(3, 90.0), 100.0)
    assert not maps.expected_visible(pose, wall)[0, 0]
    assert maps.expected_visible(pose, open_)[0, 0]
    behind = np.array([[0.0, 0.0, np.pi]])
    assert not maps.expected_visible(behind, open_)[0, 0]


def test_capacity_grows_when_a_particle_runs_out_of_slots():
    maps = LandmarkMaps(2, LandmarkConfig(capacity=2))
    poses = np.zeros((2, 3))
    z = np.array([[20.0, -1.0], [30.0, 0.0], [40.0, 1.0]])
    obs = maps.observe(poses, z)
    assert maps.capacity >= 3 and obs.new.tolist() == [3, 3]
    np.testing.assert_allclose(maps.landmarks(1), observation_to_world(poses[1], z))


def test_resampled_duplicates_own_separate_maps():
    """The bug of a popular reference: copies of a particle share one landmark array."""
    maps = LandmarkMaps(3, LandmarkConfig())
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    maps.observe(poses, np.array([[30.0, 0.2], [25.0, -0.4]]))
    maps.resample(np.array([0, 0, 2]))
    before = maps.mean[1].copy(), maps.cov[1].copy(), maps.valid[1].copy(), maps.seen[1].copy()
    maps.mean[0, 0] += 100.0
    maps.cov[0, 0] *= 7.0
    maps.valid[0, 1] = False
    maps.seen[0, 0] = 99
    np.testing.assert_array_equal(maps.mean[1], before[0])
    np.testing.assert_array_equal(maps.cov[1], before[1])
    np.testing.assert_array_equal(maps.valid[1], before[2])
    np.testing.assert_array_equal(maps.seen[1], before[3])
    # and an EKF update of one copy leaves the other alone
    updated = maps.mean[0, 1].copy()
    maps.observe(np.array([[0.0, 0.0, 0.0], [50.0, 50.0, 0.0], [50.0, 50.0, 0.0]]), np.array([[26.0, -0.38]]))
    assert not np.array_equal(maps.mean[0, 1], updated)  # particle 0's EKF moved its landmark
    np.testing.assert_array_equal(maps.mean[1, :2], before[0][:2])  # its twin's did not move


def test_bad_inputs_are_named():
    with pytest.raises(ValueError, match="at least 1 particle"):
        LandmarkMaps(0)
    with pytest.raises(ValueError, match="association"):
        LandmarkConfig(association="nearest")
    with pytest.raises(ValueError, match="new_distance"):
        LandmarkConfig(match_distance=9.0, new_distance=4.0)
    maps = LandmarkMaps(2)
    with pytest.raises(ValueError, match="NaN"):
        maps.observe(np.zeros((2, 3)), np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match=r"\(2, 3\)"):
        maps.observe(np.zeros((3, 3)), np.zeros((0, 2)))
    with pytest.raises(ValueError, match="resample index"):
        maps.resample(np.array([0, 5]))
