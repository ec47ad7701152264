"""EKF-SLAM, the unimodal baseline (thesis §2.1.3.1)."""

import numpy as np
import pytest

from msslam_teach.experiments.simulate import simulate_run
from msslam_teach.io.types import Control, Scan
from msslam_teach.slam.ekf_slam import EKFSLAM, EKFSLAMConfig, two_hypothesis_case
from msslam_teach.slam.point_world import point_world, run_point_world


def test_prediction_integrates_the_controls_and_grows_the_covariance():
    ekf = EKFSLAM([0.0, 0.0, 0.0])
    traces = []
    for _ in range(4):
        ekf.step(Control(np.pi / 2, 5.0), Scan())
        traces.append(np.trace(ekf.sigma))
    np.testing.assert_allclose(ekf.estimate(), [0.0, 0.0, 0.0], atol=1e-9)  # a square brings it home
    assert all(b > a for a, b in zip(traces, traces[1:]))


def test_known_correspondences_keep_both_filters_on_the_loop():
    """Over 8 worlds, both filters stay within 2 in RMS of the true path on a 150-step loop.

    One world is not enough to bound FastSLAM: with the full Gaussian weight its RMS
    error ranges from 0.4 to 3.4 in over these worlds (mean 1.6; EKF-SLAM's mean 1.1).
    """
    rms = {"ekf": [], "fastslam": []}
    for seed in range(3, 11):
        world = point_world(150, 8, rng=seed)
        for method, particles in (("ekf", 0), ("fastslam", 100)):
            est, algo = run_point_world(world, method, particles)
            err = np.hypot(*(est[:, :2] - world.truth[:, :2]).T)
            rms[method].append(np.sqrt(np.mean(err**2)))
        marks = algo.sensors["landmarks"].maps.landmarks(0)
        assert len(marks) == 8
    for method, values in rms.items():
        assert np.mean(values) < 2.0, (method, values)
        assert np.max(values) < 4.0, (method, values)


def test_ekf_map_has_cross_covariances_between_landmarks():
    world = point_world(60, 8, rng=4)
    _, ekf = run_point_world(world, "ekf")
    n = (ekf.mu.size - 3) // 2
    assert n >= 3
    cross = ekf.sigma[3:5, 5:7]
    assert np.abs(cross).max() > 1e-4  # landmarks are correlated through the pose, unlike FastSLAM's
    np.testing.assert_allclose(ekf.sigma, ekf.sigma.T, atol=1e-9)
    assert np.all(np.linalg.eigvalsh(ekf.sigma) > -1e-9)


def test_ekf_slam_on_ir_corners_beats_dead_reckoning():
    ekf = simulate_run("default", ("ir",), 0, "ekf_slam")
    none = simulate_run("default", (), 0, "deadreckoning")
    assert ekf.metrics["mse"] < 0.5 * none.metrics["mse"]
    assert len(ekf.extras["algorithm"].landmarks) >= 5


def test_two_hypotheses_particles_hold_both_and_a_gaussian_cannot():
    c = two_hypothesis_case(rng=0)
    # the particles keep two clusters, one on each joist
    assert c["mode_mass"].min() > 0.25 and c["mode_mass"].sum() > 0.7
    # the reading's Jacobian is zero: the EKF update changes nothing
    assert c["ekf_jacobian"] == 0.0 and c["ekf_mean"] == pytest.approx(c["prior_mean"][1]) and c["ekf_sigma"] == pytest.approx(8.0)
    # the best single Gaussian sits between the joists, where the robot cannot be
    lo, hi = c["modes"]
    assert lo + 3 < c["gaussian_mean"] < hi - 3
    assert c["density_at_gaussian_mean"] < 0.2 * c["density_at_truth"]


def test_bad_config_is_named():
    with pytest.raises(ValueError, match="new_gate"):
        EKFSLAMConfig(gate=30.0, new_gate=10.0)
    with pytest.raises(ValueError, match="start"):
        EKFSLAM([0.0, np.nan, 0.0])
