"""Sensor failure and the kidnapped robot (thesis App. C)."""

import numpy as np
import pytest

from msslam_teach.experiments import run_experiment
from msslam_teach.experiments.simulate import simulate_run
from msslam_teach.localization.kidnap import FeatureMissConfig
from msslam_teach.slam.experiments import FIGURES, KIDNAP
from msslam_teach.slam.robustness import failure_metrics, kidnap_outcome


def test_failure_metrics_by_hand():
    truth = np.zeros((4, 3))
    est = np.array([[1.0, 0, 0], [0, 2.0, 0], [3.0, 0, 0], [0, 4.0, 0]])
    m = failure_metrics(est, truth, 2)
    assert m == {"mse_before": 2.5, "max_before": 2.0, "mse_after": 12.5, "max_after": 4.0}
    with pytest.raises(ValueError, match="failure step"):
        failure_metrics(est, truth, 4)


def test_filter_coasts_through_a_failure_and_resumes_with_its_map():
    seen = []

    def hook(slam, control, scan):
        ir = slam.sensors.get("ir")
        seen.append(("ir" in slam.last_weights, 0 if ir is None else int(ir.maps.counts().max())))

    simulate_run("default", ("ir", "joist"), 1, "slam", failures={"ir": (20, 35)}, method_options={"hooks": [hook]})
    used = np.array([s[0] for s in seen])
    counts = np.array([s[1] for s in seen])
    assert not used[20:36].any()  # no IR weights while it is down
    assert used[36:].any()  # and back afterwards
    assert counts[20] > 0 and counts[36] >= counts[19]  # the landmarks survived the outage
    assert np.all(counts[20:36] == counts[20])  # and nothing was learned meanwhile


def test_kidnapping_is_detected_and_recovered_from():
    exp = FIGURES["C.3"]
    for seed in (0, 1):
        run = run_experiment(exp, seed)
        m = run.metrics
        assert m["detected"] and m["false_alarms"] == 0
        assert m["steps_to_detect"] <= 3
        assert m["recovered"] and m["steps_to_converge"] <= 10
        err = np.hypot(*(run.estimates[-10:, :2] - run.truth[-10:, :2]).T)
        assert err.max() < 8.0


def test_without_recovery_the_filter_stays_lost():
    run = run_experiment(FIGURES["C.3"], 0, kidnap_config=FeatureMissConfig(recover=False))
    assert run.metrics["detected"]
    err = np.hypot(*(run.estimates[KIDNAP[0] + 5 :, :2] - run.truth[KIDNAP[0] + 5 :, :2]).T)
    assert np.median(err) > 20.0


def test_a_failed_sensor_does_not_look_like_a_kidnapping():
    """When the IR stops, its landmarks leave the feature count (not counted as missed)."""
    from msslam_teach.slam.experiments import FAIL_STEP, SlamExperiment
    from msslam_teach.slam.robustness import KidnapMonitor, feature_ratio

    expected = []

    def count(slam, control, scan):
        expected.append(feature_ratio(slam, map_feature_weight=3.0)[1])

    sensors = ("ir", "joist", "light", "compass")
    failed = SlamExperiment("fail", "IR fails, no kidnapping", sensors, failures={"ir": (FAIL_STEP, None)})
    for seed in (13, 14):  # the two seeds whose ratio comes closest to the threshold after the failure
        monitor = KidnapMonitor(FeatureMissConfig(recover=False))
        expected.clear()
        run_experiment(failed, seed, hooks=[monitor, count])
        ratios = np.array(monitor.ratios)
        assert monitor.detections == []
        assert np.all(ratios[FAIL_STEP:] < 0.7)
        # after the failure only joist, light and compass are expected, 3 features each
        np.testing.assert_allclose(expected[FAIL_STEP:], 9.0)
        assert max(expected[:FAIL_STEP]) > 9.0  # the IR landmarks counted while the IR worked


def test_kidnap_outcome_by_hand():
    truth = np.zeros((10, 3))
    est = np.zeros((10, 3))
    est[4:7, 0] = 50.0  # lost from step 4, back at step 7
    o = kidnap_outcome(est, truth, 4, [2, 5], tolerance=5.0, hold=3)
    assert o["false_alarms"] == 1 and o["detected"] and o["steps_to_detect"] == 1.0
    assert o["steps_to_converge"] == 3.0 and o["recovered"]
    o = kidnap_outcome(est, truth, 4, [])
    assert not o["detected"] and o["steps_to_converge"] == 3.0 and not o["recovered"]  # searched from the kidnapping, alarm or not


def test_kidnap_config_is_validated():
    with pytest.raises(ValueError, match="threshold"):
        FeatureMissConfig(threshold=1.5)
    with pytest.raises(ValueError, match="patience"):
        FeatureMissConfig(patience=0)
    with pytest.raises(ValueError, match="rule"):
        FeatureMissConfig(rule="max")


def test_failure_sweep_compares_the_configurations_at_each_failure_step():
    from msslam_teach.experiments.slam_runs import failure_sweep

    out = failure_sweep(fail_steps=(24,), seeds=[0, 1], executor="serial", particles=50)
    row = out[24]
    assert row["distance"]["n"] == 2 and row["all"]["n"] == 2
    assert row["ratio_of_means"] == pytest.approx(row["distance"]["mean"] / row["all"]["mean"])
    assert row["ratio_of_means"] > 1.5  # joist and light keep the fused run on track
