"""Gaussian filters (msslam_teach.localization.kalman): the 1-D and linear Kalman filter, EKF localization, NEES/NIS."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from msslam_teach.experiments import kalman_runs
from msslam_teach.io.types import Control, Reading, Scan
from msslam_teach.localization import kalman
from msslam_teach.localization.motion import MotionNoise
from msslam_teach.world.geometry import wrap_angle


@pytest.fixture(scope="module")
def room_runs():
    return kalman_runs.simulate_landmark_runs(runs=60, seed=100)


# -- the 1-D filter is arithmetic of Gaussians ------------------------------------
def test_product_of_gaussians_is_the_normalized_pointwise_product():
    x = np.linspace(-40, 40, 160_001)
    dx = x[1] - x[0]
    rng = np.random.default_rng(1)
    for _ in range(10):
        m1, m2 = rng.uniform(-5, 5, 2)
        v1, v2 = rng.uniform(0.3, 9, 2)
        prod = kalman.gaussian_pdf(x, m1, v1) * kalman.gaussian_pdf(x, m2, v2)
        scale_num = prod.sum() * dx
        p = prod / scale_num
        mean_num = (x * p).sum() * dx
        var_num = ((x - mean_num) ** 2 * p).sum() * dx
        mean, var, scale = kalman.gaussian_product(m1, v1, m2, v2)
        assert mean == pytest.approx(mean_num, abs=1e-6)
        assert var == pytest.approx(var_num, rel=1e-6)
        assert scale == pytest.approx(scale_num, rel=1e-6)
        # the precision-weighted mean: precisions add
        assert 1 / var == pytest.approx(1 / v1 + 1 / v2)
        assert mean == pytest.approx((m1 / v1 + m2 / v2) * var)


def test_prediction_is_the_convolution_of_gaussians():
    x = np.linspace(-40, 40, 4_001)  # odd count: the grid's centre is exactly 0
    dx = x[1] - x[0]
    belief = kalman.gaussian_pdf(x, 3.0, 4.0)
    kernel = kalman.gaussian_pdf(x, 5.0, 1.5)  # the motion kernel: move 5 in, variance 1.5 in²
    pred = np.convolve(belief, kernel, mode="same") * dx  # pred[i] = sum_j belief[j] kernel(x_i - x_j)
    m = (x * pred).sum() / pred.sum()
    v = ((x - m) ** 2 * pred).sum() / pred.sum()
    mean, var = kalman.kf1d_predict(3.0, 4.0, 5.0, 1.5)
    assert (float(mean), float(var)) == pytest.approx((8.0, 5.5))
    assert m == pytest.approx(mean, abs=1e-6) and v == pytest.approx(var, rel=1e-6)
    assert pred.sum() * dx == pytest.approx(1.0, abs=1e-9)


def test_1d_update_is_the_product_with_the_likelihood():
    rng = np.random.default_rng(2)
    m, v, z, r = rng.uniform(-5, 5, 50), rng.uniform(0.1, 5, 50), rng.uniform(-5, 5, 50), rng.uniform(0.1, 5, 50)
    mean, var, gain = kalman.kf1d_update(m, v, z, r)
    pm, pv, _ = kalman.gaussian_product(m, v, z, r)
    assert np.allclose(mean, pm) and np.allclose(var, pv)
    assert np.allclose(gain, v / (v + r))
    # a missing reading leaves the belief alone
    mean, var, gain = kalman.kf1d_update(1.0, 2.0, np.nan, 1.0)
    assert (float(mean), float(var), float(gain)) == (1.0, 2.0, 0.0)


def test_gain_for_prior_sigma_2_and_reading_sigma_1():
    mean, var, gain = kalman.kf1d_update(10.0, 4.0, 12.0, 1.0)
    assert float(gain) == pytest.approx(0.8)
    assert float(mean) == pytest.approx(11.6)
    assert float(var) == pytest.approx(0.8)


def test_1d_filter_settles_to_the_closed_form_steady_state():
    line = kalman.simulate_line(60, encoder_sigma=1.0, reading_sigma=1.0, runs=3, seed=0)
    run = line.filter()
    prior, gain, post = kalman.steady_state_1d(1.0, 1.0)
    assert float(gain) == pytest.approx((np.sqrt(5) - 1) / 2)  # q = r: the golden ratio's inverse
    assert np.allclose(run.gain[:, -1], gain, atol=1e-9)
    assert np.allclose(run.var[:, -1], post, atol=1e-9)
    # the fixed point of P <- P r / (P + r) + q for other noise levels
    for q, r in [(0.25, 4.0), (4.0, 0.25), (1.0, 9.0)]:
        P, K, Pp = kalman.steady_state_1d(q, r)
        assert P == pytest.approx(P * r / (P + r) + q)
        assert Pp == pytest.approx((1 - K) * P)


def test_1d_filter_beats_its_readings_and_is_consistent():
    line = kalman.simulate_line(40, encoder_sigma=1.0, reading_sigma=2.0, runs=400, seed=3)
    run = line.filter()
    err = run.mean - line.truth
    assert np.sqrt(np.mean(err**2)) < 0.75 * np.sqrt(np.mean((line.readings - line.truth) ** 2))
    check = kalman.consistency(err**2 / run.var, dof=1)
    assert check.inside >= 0.85
    assert check.overall == pytest.approx(1.0, abs=0.05)
    # a filter that trusts its readings 10x too much is caught
    bad = line.filter(meas_var=0.4)
    assert kalman.consistency((bad.mean - line.truth) ** 2 / bad.var, dof=1).above > 0.9


def test_1d_filter_matches_the_matrix_filter():
    line = kalman.simulate_line(15, encoder_sigma=0.7, reading_sigma=1.3, runs=1, seed=5)
    run = line.filter()
    mean, cov = np.array([line.start_estimate[0]]), np.array([[line.initial_sigma**2]])
    for t in range(15):
        mean, cov = kalman.kf_predict(mean, cov, np.eye(1), [[0.49]], u=[line.moves[0, t]], B=np.eye(1))
        up = kalman.kf_update(mean, cov, [line.readings[0, t]], np.eye(1), [[1.69]])
        mean, cov = up.mean, up.cov
        assert mean[0] == pytest.approx(run.mean[0, t]) and cov[0, 0] == pytest.approx(run.var[0, t])


# -- the multivariate filter -----------------------------------------------------
def _random_spd(rng, n):
    a = rng.standard_normal((n, n))
    return a @ a.T + n * np.eye(n)


def test_update_equals_the_information_form():
    rng = np.random.default_rng(4)
    for _ in range(20):
        n, m = 4, 2
        P, R = _random_spd(rng, n), _random_spd(rng, m)
        mu, H, z = rng.standard_normal(n), rng.standard_normal((m, n)), rng.standard_normal(m)
        up = kalman.kf_update(mu, P, z, H, R)
        info = np.linalg.inv(P) + H.T @ np.linalg.inv(R) @ H
        cov = np.linalg.inv(info)
        mean = cov @ (np.linalg.solve(P, mu) + H.T @ np.linalg.solve(R, z))
        assert np.allclose(up.cov, cov) and np.allclose(up.mean, mean)
        assert np.allclose(up.S, H @ P @ H.T + R)
        assert up.nis == pytest.approx(up.innovation @ np.linalg.solve(up.S, up.innovation))
        short = kalman.kf_update(mu, P, z, H, R, joseph=False)
        assert np.allclose(short.cov, up.cov) and np.allclose(short.mean, up.mean)


def test_joseph_form_holds_for_a_suboptimal_gain_and_the_short_form_does_not():
    rng = np.random.default_rng(6)
    P = np.array([[4.0, 1.0], [1.0, 2.0]])
    H = np.array([[1.0, 0.0]])
    R = np.array([[1.0]])
    K_opt = kalman.kf_update(np.zeros(2), P, [0.0], H, R).gain
    K = 0.5 * K_opt  # e.g. a gain computed with the wrong R
    joseph = kalman.kf_update(np.zeros(2), P, [0.0], H, R, gain=K).cov
    short = kalman.kf_update(np.zeros(2), P, [0.0], H, R, gain=K, joseph=False).cov
    # Monte Carlo: x ~ N(0, P) true state, prior mean 0, z = Hx + v
    x = rng.multivariate_normal(np.zeros(2), P, size=200_000)
    z = x @ H.T + rng.normal(0, 1.0, (200_000, 1))
    err = (z @ K.T) - x  # updated mean K z minus the truth
    emp = np.cov(err.T)
    assert np.allclose(joseph, emp, rtol=0.03, atol=0.02)
    assert not np.allclose(short, emp, rtol=0.1, atol=0.1)


def test_batched_update_matches_one_at_a_time():
    rng = np.random.default_rng(7)
    P = np.stack([_random_spd(rng, 3) for _ in range(5)])
    mu, z = rng.standard_normal((5, 3)), rng.standard_normal((5, 2))
    H, R = rng.standard_normal((2, 3)), np.diag([0.5, 0.2])
    up = kalman.kf_update(mu, P, z, H, R)
    for b in range(5):
        one = kalman.kf_update(mu[b], P[b], z[b], H, R)
        assert np.allclose(one.mean, up.mean[b]) and np.allclose(one.cov, up.cov[b]) and one.nis == pytest.approx(up.nis[b])


def test_angle_innovations_are_wrapped():
    up = kalman.kf_update(np.array([0.0]), np.array([[0.01]]), [np.pi - 0.01], np.eye(1), [[0.01]], z_hat=[-np.pi + 0.01], angles=[0])
    assert up.innovation[0] == pytest.approx(-0.02)


# -- EKF localization: the models and their Jacobians --------------------------------
def _fd(f, x, eps=1e-6):
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        d = np.zeros_like(x)
        d[i] = eps
        hi, lo = f(x + d), f(x - d)
        diff = hi - lo
        cols.append(diff / (2 * eps))
    return np.stack(cols, axis=-1)


def test_range_bearing_jacobian_matches_finite_differences():
    rng = np.random.default_rng(8)
    marks = rng.uniform(0, 100, (5, 2))
    eps = 1e-6
    for _ in range(20):
        pose = np.array([*rng.uniform(5, 95, 2), rng.uniform(-np.pi, np.pi)])
        _, H = kalman.range_bearing(pose, marks)
        num = np.empty((5, 2, 3))
        for i in range(3):
            d = np.zeros(3)
            d[i] = eps
            hi, _ = kalman.range_bearing(pose + d, marks)
            lo, _ = kalman.range_bearing(pose - d, marks)
            diff = hi - lo
            diff[:, 1] = wrap_angle(diff[:, 1])  # a bearing near ±π wraps
            num[:, :, i] = diff / (2 * eps)
        assert np.allclose(H, num, atol=1e-5)
        assert np.allclose(H[:, 1, 2], -1.0)


def test_odometry_jacobians_match_finite_differences():
    rng = np.random.default_rng(9)
    for _ in range(20):
        pose = np.array([*rng.uniform(0, 100, 2), rng.uniform(-3, 3)])
        turn, drive = rng.uniform(-1.5, 1.5), rng.uniform(0, 6)
        G, V = kalman.odometry_jacobians(pose, turn, drive)

        def g_pose(p, pose=pose, turn=turn, drive=drive):
            out = kalman.odometry_motion(p, turn, drive)
            return np.array([out[0], out[1], pose[2] + turn + (p[2] - pose[2])])  # heading unwrapped

        def g_control(u, pose=pose):
            out = kalman.odometry_motion(pose, u[0], u[1])
            return np.array([out[0], out[1], pose[2] + u[0]])

        assert np.allclose(G, _fd(g_pose, pose), atol=1e-6)
        assert np.allclose(V, _fd(g_control, np.array([turn, drive])), atol=1e-6)


def test_models_agree_with_the_slam_library():
    from msslam_teach.slam.ekf_slam import EKFSLAM
    from msslam_teach.slam.landmarks import predict_observation

    rng = np.random.default_rng(10)
    marks = rng.uniform(0, 100, (4, 2))
    poses = np.column_stack([rng.uniform(0, 100, (6, 2)), rng.uniform(-3, 3, 6)])
    z, H = kalman.range_bearing(poses, marks)
    z_lib, H_landmark = predict_observation(poses[:, None, :], marks)
    assert np.allclose(z, z_lib)
    assert np.allclose(H[..., :2], -H_landmark)
    # EKF-SLAM's Jacobian against the pose (its first three columns)
    for p in poses[:3]:
        slam = EKFSLAM(p)
        slam.mu = np.concatenate([p, marks[2]])
        slam.sigma = np.zeros((5, 5))
        zh, Hs = slam._observe_one(0)
        zk, Hk = kalman.range_bearing(p, marks[2:3])
        assert np.allclose(zh, zk[0]) and np.allclose(Hs[:, :3], Hk[0])


def test_predict_and_update_agree_with_ekf_slam_when_the_landmark_is_known():
    """EKF-SLAM with a landmark of zero covariance is EKF localization with that landmark known."""
    from msslam_teach.slam.ekf_slam import EKFSLAM, EKFSLAMConfig

    motion = MotionNoise(encoder_sigma=1.0, gyro_sigma=0.005)
    start = np.array([10.0, 10.0, np.pi / 2])
    mark = np.array([[40.0, 70.0]])
    cfg = kalman.EKFLocalizationConfig(motion=motion, range_sigma=1.5, bearing_sigma=0.04, initial_sigma=(2.0, 2.0, 0.05))
    loc = kalman.EKFLocalization(mark, start, cfg)
    slam = EKFSLAM(start, EKFSLAMConfig(motion=motion, range_sigma=1.5, bearing_sigma=0.04, association="known"))
    slam.mu = np.concatenate([start, mark[0]])
    slam.sigma = np.zeros((5, 5))
    slam.sigma[:3, :3] = cfg.initial_cov
    rng = np.random.default_rng(11)
    for _ in range(6):
        turn, drive = rng.uniform(-0.3, 0.3), 5.0
        slam.predict(Control(turn, drive, turn, drive))
        loc.predict(turn, drive)
        assert np.allclose(slam.mu[:3], loc.mean[0]) and np.allclose(slam.sigma[:3, :3], loc.cov[0])
        zh, H = slam._observe_one(0)
        z = zh + rng.normal(0, [1.5, 0.04])
        slam._update(z, zh, H)
        loc.update(z[None], [True])
        assert np.allclose(slam.mu[:3], loc.mean[0]) and np.allclose(slam.sigma[:3, :3], loc.cov[0])
        assert np.allclose(slam.mu[3:], mark[0])  # a known landmark does not move


def test_joint_update_is_close_to_the_loop_over_features(room_runs):
    """The class docstring's claim: one stacked update vs Table 7.2's feature-by-feature loop,
    from the same predicted belief at every step of the room runs."""
    cfg = kalman.EKFLocalizationConfig()
    ekf = kalman.EKFLocalization(room_runs.landmarks, room_runs.start_estimate, cfg)
    gaps = []
    for t in range(room_runs.steps):
        ekf.predict(room_runs.turns[:, t], room_runs.drives[:, t])
        m, c = ekf.mean.copy(), ekf.cov.copy()
        ekf.update(room_runs.z[:, t], room_runs.seen[:, t])
        for j in range(len(room_runs.landmarks)):
            s = room_runs.seen[:, t, j]
            if s.any():
                zh, H = kalman.range_bearing(m[s], room_runs.landmarks[j : j + 1])
                up = kalman.kf_update(m[s], c[s], room_runs.z[s, t, j], H[:, 0], cfg.R, z_hat=zh[:, 0], angles=[1])
                m[s], c[s] = up.mean, up.cov
        d = m - ekf.mean
        d[:, 2] = wrap_angle(d[:, 2])
        gaps.append(np.max(np.abs(d) / np.sqrt(np.einsum("bii->bi", ekf.cov))))
    assert max(gaps) < 0.5 and np.median(gaps) < 0.15
    assert max(gaps) > 1e-6  # they do differ: the loop relinearizes


def test_visibility_respects_range_field_of_view_and_walls():
    from msslam_teach.world.builtin import builtin_map

    world = builtin_map("default")
    marks = np.array([[72.0, 42.0], [58.0, 42.0], [0.0, 0.0]])
    seen = kalman.landmark_visibility(np.array([50.0, 35.0, 0.0]), marks, world.walls)
    assert seen.tolist() == [False, True, False]  # behind the box; in view; behind the robot
    seen = kalman.landmark_visibility(np.array([50.0, 35.0, np.pi]), marks, world.walls)
    assert seen.tolist() == [False, False, True]
    assert not kalman.landmark_visibility(np.array([50.0, 35.0, np.pi]), marks, world.walls, max_range=50.0)[2]


def test_corner_landmarks_spread_over_the_room():
    four = kalman.corner_landmarks("default", 4)
    assert {tuple(p) for p in four} == {(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)}
    assert len(kalman.corner_landmarks("default")) == 11
    with pytest.raises(ValueError, match="count"):
        kalman.corner_landmarks("default", 12)


def test_simulated_runs_use_the_simulator_odometry():
    from msslam_teach.sim.robot import Simulator
    from msslam_teach.simconfig import NoiseConfig, SimConfig
    from msslam_teach.world.builtin import builtin_map

    runs = kalman_runs.simulate_landmark_runs(runs=2, seed=5)
    world = builtin_map("default")
    sim = Simulator(world, SimConfig(sensors=("gyro", "encoder"), noise=NoiseConfig()), seed=6)
    turns = []
    for turn, drive in sim.planned_controls():
        turns.append(sim.turn(turn))
        sim.drive(drive)
    assert np.array_equal(runs.turns[1], turns)
    assert np.allclose(runs.truth[1, -1], sim.true_pose())
    # readings are the true range-bearing plus the reading noise
    z_true, _ = kalman.range_bearing(runs.truth[:, 1:], runs.landmarks)
    res = (runs.z - z_true)[runs.seen]
    res[:, 1] = wrap_angle(res[:, 1])
    assert res[:, 0].std() == pytest.approx(1.5, rel=0.15) and res[:, 1].std() == pytest.approx(0.04, rel=0.15)


def test_step_with_a_scan_equals_the_batch_update():
    runs = kalman_runs.simulate_landmark_runs(runs=1, seed=3)
    batch = kalman.run_ekf_localization(runs)
    loc = kalman.EKFLocalization(runs.landmarks, runs.start_estimate[0], kalman.EKFLocalizationConfig())
    for t in range(runs.steps):
        ids = np.flatnonzero(runs.seen[0, t])
        data = np.column_stack([runs.z[0, t, ids], ids])
        loc.step(Control(runs.turns[0, t], runs.drives[0, t], 0.0, 0.0), Scan((Reading("landmarks", float(t), data),)))
    assert np.allclose(loc.estimate(), batch.mean[0, -1])
    with pytest.raises(ValueError, match="landmark ids"):
        loc.step(Control(0.0, 5.0, 0.0, 5.0), Scan((Reading("landmarks", 0.0, np.array([[10.0, 0.1, 99]])),)))


# -- consistency -----------------------------------------------------------------
def test_chi2_band_is_the_band_of_an_average():
    lo, hi = kalman.chi2_band(3, 1)
    assert (lo, hi) == pytest.approx((0.2158, 9.3484), abs=1e-3)  # the chi-square(3) table
    lo, hi = kalman.chi2_band(3, 50)
    assert lo == pytest.approx(chi2.ppf(0.025, 150) / 50) and hi == pytest.approx(chi2.ppf(0.975, 150) / 50)
    rng = np.random.default_rng(13)
    avg = rng.chisquare(3, (20_000, 50)).mean(axis=1)
    assert np.mean((avg >= lo) & (avg <= hi)) == pytest.approx(0.95, abs=0.01)
    with pytest.raises(ValueError, match="level"):
        kalman.chi2_band(3, 10, level=1.5)


def test_nees_of_a_gaussian_error_is_chi_square():
    rng = np.random.default_rng(14)
    P = _random_spd(rng, 3)
    e = rng.multivariate_normal(np.zeros(3), P, size=50_000)
    v = kalman.nees(e, P)
    assert v.mean() == pytest.approx(3.0, rel=0.03)
    assert np.mean(v > chi2.ppf(0.95, 3)) == pytest.approx(0.05, abs=0.005)


def test_consistent_ekf_nees_and_nis_fall_inside_their_bands(room_runs):
    res = kalman.run_ekf_localization(room_runs)
    nees = kalman.consistency(res.nees, 3)
    assert nees.inside >= 0.85
    assert nees.overall == pytest.approx(3.0, rel=0.1)
    nis = kalman.consistency(res.nis, 2, counts=res.readings)
    assert nis.inside >= 0.85
    assert nis.overall == pytest.approx(2.0, rel=0.1)
    err = np.hypot(res.error[..., 0], res.error[..., 1])
    assert err.mean() < 1.5  # the corners hold it to about an inch


def test_over_and_under_confident_ekfs_fall_outside(room_runs):
    base = kalman.EKFLocalizationConfig(range_sigma=1.5, bearing_sigma=0.04)
    over = kalman.run_ekf_localization(room_runs, base.scaled_R(0.1))
    check = kalman.consistency(over.nees, 3)
    assert check.above >= 0.8 and check.overall > check.overall_hi
    assert kalman.consistency(over.nis, 2, counts=over.readings).above >= 0.8
    under = kalman.run_ekf_localization(room_runs, base.scaled_R(10.0))
    check = kalman.consistency(under.nees, 3)
    assert check.below >= 0.8 and check.overall < check.overall_lo


def test_bad_input_is_a_value_error():
    with pytest.raises(ValueError, match="var1"):
        kalman.gaussian_product(0.0, -1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="meas_var"):
        kalman.kf1d_update(0.0, 1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="range_sigma"):
        kalman.EKFLocalizationConfig(range_sigma=0.0)
    with pytest.raises(ValueError, match="runs"):
        kalman_runs.simulate_landmark_runs(runs=0)
    with pytest.raises(ValueError, match="start"):
        kalman.EKFLocalization(np.zeros((1, 2)), [1.0, 2.0])
    with pytest.raises(ValueError, match="finite turn"):
        kalman.EKFLocalization(np.zeros((1, 2)), [1.0, 2.0, 0.0]).predict(np.nan, 5.0)
    with pytest.raises(ValueError, match="steps"):
        kalman.simulate_line(0)
