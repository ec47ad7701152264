"""Kidnapped robot: detection and recovery (thesis App. C.2)."""

from dataclasses import dataclass

import numpy as np
import pytest

from msslam_teach.experiments.simulate import simulate_run
from msslam_teach.experiments.sweep import sweep
from msslam_teach.localization.kidnap import (
    DetectorConfig,
    FeatureMissConfig,
    FeatureMissDetector,
    LikelihoodRatioConfig,
    LikelihoodRatioDetector,
    cloud_likelihood,
    recovery_steps,
)
from msslam_teach.metrics import position_errors

KIDNAP = (32, 48)  # mid-route (64 steps): carried from the top leg to the right leg


@dataclass(frozen=True)
class KidnapTrial:
    kidnap: tuple = KIDNAP

    def __call__(self, seed):
        r = simulate_run("default", "all", seed, "pf", kidnap=self.kidnap)
        e = position_errors(r.estimates, r.truth)
        out = recovery_steps(e, self.kidnap[0], r.extras["algorithm"].kidnap_alarms, tolerance=5.0, hold=3)
        return {k: (-1 if v is None else v) for k, v in out.items()}


def test_kidnapping_detected_and_recovered_on_16_of_20_seeds():
    res = sweep(KidnapTrial(), range(20))
    det = res.values("detection_delay")
    rec = res.values("reconverge_delay")
    ok = (det >= 0) & (det <= 5) & (rec >= 0) & (rec <= 15)
    assert ok.sum() >= 16, (det, rec)
    assert res.values("false_alarms").sum() == 0


def test_detector_needs_consecutive_low_steps():
    d = LikelihoodRatioDetector(LikelihoodRatioConfig(threshold=0.7, patience=3, quiet=2, sensor_threshold=1.0))
    healthy = {"ir": 0.6, "light": 0.8}
    assert not any(d.update(healthy) for _ in range(10))
    low = {"ir": 0.05, "light": 0.1}
    # two low steps, one healthy, two low: never three in a row
    seq = [low, low, healthy, low, low]
    assert not any(d.update(s) for s in seq)
    d2 = LikelihoodRatioDetector(LikelihoodRatioConfig(threshold=0.7, patience=3, quiet=0, sensor_threshold=1.0))
    for _ in range(5):
        d2.update(healthy)
    assert [d2.update(low) for _ in range(3)] == [False, False, True]
    assert d2.baseline["ir"] == pytest.approx(0.6)  # low steps never lower the baseline


def test_detector_veto_and_ignored_sensors():
    d = LikelihoodRatioDetector(LikelihoodRatioConfig(threshold=0.7, patience=2, quiet=0, sensor_threshold=0.9))
    for _ in range(5):
        d.update({"ir": 0.6, "joist": 1.0, "light": 0.7, "compass": 0.9})
    # joist and light agree by chance, IR finds the cloud impossible: geometric mean 0.31, a drop of 0.69 < 0.7,
    # but IR's own drop is 0.97 > 0.9
    lost = {"ir": 0.02, "joist": 1.0, "light": 0.7, "compass": 0.01}
    assert d.update(lost) is False and d.update(lost) is True
    assert d.ratio == pytest.approx((0.02 / 0.6 * 1.0 * 1.0) ** (1 / 3)) and d.evidence == pytest.approx(1 - d.ratio)
    assert "compass" not in d.baseline
    # NaN scores (no opinion) neither count nor raise
    assert d.update({"ir": float("nan")}) is False and np.isnan(d.ratio)


def test_cloud_likelihood_and_recovery_steps():
    w = np.array([0.5, 0.5, 0.0])
    assert cloud_likelihood(w, [1.0, 0.2, 9.0]) == pytest.approx(0.6)
    assert cloud_likelihood(w, [np.nan, 0.2, 1.0]) == pytest.approx(0.2)
    assert np.isnan(cloud_likelihood(w, [np.nan] * 3))
    errors = np.r_[np.ones(10), np.full(4, 30.0), np.ones(6)]
    out = recovery_steps(errors, 10, [3, 12], tolerance=5.0, hold=3)
    assert out == {"detection_delay": 2, "false_alarms": 1, "reconverge_delay": 4}
    assert recovery_steps(np.full(20, 30.0), 10, [])["reconverge_delay"] is None


def test_bad_kidnap_config():
    for bad in (
        dict(threshold=0.0),
        dict(threshold=1.0),
        dict(patience=0),
        dict(patience=True),
        dict(quiet=-1),
        dict(smoothing=2.0),
        dict(keep=1.0),
        dict(sensor_threshold=0.0),
        dict(sensor_threshold=1.5),
    ):
        with pytest.raises(ValueError):
            LikelihoodRatioConfig(**bad)
    for bad in (dict(threshold=1.5), dict(patience=0), dict(quiet=2.5), dict(rule="max"), dict(surprise=0.0), dict(map_feature_weight=-1.0)):
        with pytest.raises(ValueError):
            FeatureMissConfig(**bad)
    with pytest.raises(ValueError, match="kidnap threshold must be a finite number in \\(0, 1\\), got 1.5"):
        FeatureMissConfig(threshold=1.5)
    with pytest.raises(ValueError, match="FeatureMissConfig"):
        FeatureMissDetector(LikelihoodRatioConfig())
    with pytest.raises(ValueError, match="LikelihoodRatioConfig"):
        LikelihoodRatioDetector(FeatureMissConfig())


def test_one_family_one_convention():
    """Both detectors share one config shape and fire when their evidence exceeds the threshold."""
    assert LikelihoodRatioConfig is LikelihoodRatioConfig and LikelihoodRatioDetector is LikelihoodRatioDetector  # the former names
    shared = ("threshold", "patience", "quiet")
    for cls in (LikelihoodRatioConfig, FeatureMissConfig):
        assert issubclass(cls, DetectorConfig)
        assert tuple(cls.__dataclass_fields__)[:3] == shared
    # feature-miss: evidence = missed / expected; 3 of 5 missed (0.6) is not above 0.6, 4 of 5 is
    f = FeatureMissDetector(FeatureMissConfig(threshold=0.6, patience=2, quiet=3))
    fired = [f.update(t, m, 5.0) for t, m in enumerate([3.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 0.0])]
    assert fired == [False, False, True, False, False, False, False, False]
    assert f.detections == [2] and f.evidence[:2] == [0.6, 0.8]
    # always above: fires every patience steps, then stays quiet for 3 (steps 2-4 and 7-9)
    f2 = FeatureMissDetector(FeatureMissConfig(threshold=0.6, patience=2, quiet=3))
    assert [f2.update(t, 4.0, 5.0) for t in range(11)] == [False, True, False, False, False, False, True, False, False, False, False]
    # nothing expected: NaN evidence, the streak is kept (one step above, a blind step, one above: fires)
    f3 = FeatureMissDetector(FeatureMissConfig(threshold=0.5, patience=2, quiet=0))
    assert [f3.update(0, 3.0, 4.0), f3.update(1, 0.0, 0.0), f3.update(2, 3.0, 4.0)] == [False, False, True]
    # likelihood ratio: the same direction, the drop 1 - ratio above the threshold
    for threshold, fires in ((0.7, False), (0.4, True)):
        d = LikelihoodRatioDetector(LikelihoodRatioConfig(threshold=threshold, patience=1, quiet=0, sensor_threshold=1.0))
        d.update({"ir": 1.0})
        assert d.update({"ir": 0.5}) is fires and d.evidence == pytest.approx(0.5)


def test_one_score_of_recovery_for_both_filters():
    """recovery_steps (particle filter) and kidnap_outcome (FastSLAM) are metrics.kidnap_recovery: the search starts at the kidnapping."""
    from msslam_teach.metrics import kidnap_recovery
    from msslam_teach.slam.robustness import kidnap_outcome

    truth = np.zeros((30, 3))
    errors = np.array([1.0] * 10 + [40.0, 40.0, 3.0, 2.0, 1.0, 30.0, 30.0] + [1.0] * 13)  # back on the robot at step 12, lost again at 15
    estimates = truth.copy()
    estimates[:, 0] = errors
    # the alarm comes at step 16, after the filter had found the robot at 12: both count from the kidnapping (10)
    s = kidnap_recovery(errors, 10, [4, 16])
    assert s == {"detection_delay": 6, "false_alarms": 1, "reconverge_delay": 2}
    assert recovery_steps(errors, 10, [4, 16]) == s
    o = kidnap_outcome(estimates, truth, 10, [4, 16])
    assert o["steps_to_detect"] == 6.0 and o["steps_to_converge"] == 2.0 and o["false_alarms"] == 1 and o["recovered"] is True
    # never alarmed: the delay back on the robot is still scored, but the run is not "recovered" for FastSLAM
    o = kidnap_outcome(estimates, truth, 10, [])
    assert o["detected"] is False and np.isnan(o["steps_to_detect"]) and o["steps_to_converge"] == 2.0 and o["recovered"] is False
    # a stricter hold skips the short visit: the first run of 5 good steps starts at 17
    assert kidnap_recovery(errors, 10, [], hold=5)["reconverge_delay"] == 7
    with pytest.raises(ValueError, match="kidnap step must be a whole number >= 0, got -1"):
        kidnap_recovery(errors, -1, [])
