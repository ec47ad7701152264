"""Kidnapped robot: detection and recovery (thesis App. C.2)."""

from dataclasses import dataclass

import numpy as np
import pytest

from msslam_teach.experiments.metrics import position_errors
from msslam_teach.experiments.simulate import simulate_run
from msslam_teach.experiments.sweep import sweep
from msslam_teach.localization.kidnap import KidnapConfig, KidnapDetector, cloud_likelihood, recovery_steps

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
    d = KidnapDetector(KidnapConfig(threshold=0.3, patience=3, warmup=2, veto=0.0))
    healthy = {"ir": 0.6, "light": 0.8}
    assert not any(d.update(healthy) for _ in range(10))
    low = {"ir": 0.05, "light": 0.1}
    # two low steps, one healthy, two low: never three in a row
    seq = [low, low, healthy, low, low]
    assert not any(d.update(s) for s in seq)
    d2 = KidnapDetector(KidnapConfig(threshold=0.3, patience=3, warmup=0, veto=0.0))
    for _ in range(5):
        d2.update(healthy)
    assert [d2.update(low) for _ in range(3)] == [False, False, True]
    assert d2.baseline["ir"] == pytest.approx(0.6)  # low steps never lower the baseline


def test_detector_veto_and_ignored_sensors():
    d = KidnapDetector(KidnapConfig(threshold=0.3, patience=2, warmup=0, veto=0.1))
    for _ in range(5):
        d.update({"ir": 0.6, "joist": 1.0, "light": 0.7, "compass": 0.9})
    # joist and light agree by chance, IR finds the cloud impossible: geometric mean 0.31 > 0.3
    lost = {"ir": 0.02, "joist": 1.0, "light": 0.7, "compass": 0.01}
    assert d.update(lost) is False and d.update(lost) is True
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
    for bad in (dict(threshold=0.0), dict(patience=0), dict(smoothing=2.0), dict(keep=1.0), dict(veto=-0.5)):
        with pytest.raises(ValueError):
            KidnapConfig(**bad)
