"""Light-based turn measurement (thesis App. A, eq. A.1, Alg. 10)."""

import numpy as np
import pytest

from msslam_teach.experiments.light_turn import track_turn
from msslam_teach.localization.light_turn import TurnTracker, TurnTrackerConfig, cross_covariance, turn_from_scans
from msslam_teach.sim.light_scan import LightScanConfig, LightSource, default_sources, light_scan
from msslam_teach.world.builtin import builtin_map

WALLS = builtin_map("default").walls
POSE = np.array([40.0, 50.0, 0.3])


def test_cross_covariance_matches_definition():
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=16), rng.normal(size=16)
    lags, c = cross_covariance(x, y)
    xc, yc = x - x.mean(), y - y.mean()
    for m in (0, 3, 11):
        assert c[m] == pytest.approx(np.mean(np.roll(xc, -m) * yc))
    lags_l, c_l = cross_covariance(x, y, circular=False)
    assert lags_l.size == 31 and lags_l[0] == -15
    assert c_l[lags_l == 2][0] == pytest.approx(np.sum(xc[2:] * yc[:-2]) / 16)


@pytest.mark.parametrize("two", [False, True])
def test_72_degree_turn_from_two_scans(two):
    """The thesis' Fig. A.3 turn: 72° recovered within 5° (one and two sources)."""
    rng = np.random.default_rng(1)
    src = default_sources(two)
    before = light_scan(POSE, src, rng=rng, walls=WALLS)
    after = light_scan(POSE + [0, 0, np.deg2rad(72.0)], src, rng=rng, walls=WALLS)
    est = np.rad2deg(turn_from_scans(before, after))
    assert abs(est - 72.0) < 5.0
    assert abs(np.rad2deg(turn_from_scans(after, before)) + 72.0) < 5.0
    # the thesis' reading of the linear cross-covariance: peak at lag 360-72 of a 720-long plot
    lags, c = cross_covariance(before, after, circular=False)
    peak = lags[np.argmax(c)]
    assert min(abs(peak - 72), abs(peak + 288)) <= 5


def test_alg10_tracker_beats_dead_reckoning_on_72_degrees():
    errs, dr = [], []
    for seed in range(12):
        r = track_turn(np.deg2rad(72.0), POSE, default_sources(), slip_sigma=0.15, rng=np.random.default_rng(seed), walls=WALLS)
        errs.append(abs(np.rad2deg(r["true_turn"] - r["estimate"])))
        dr.append(abs(np.rad2deg(r["true_turn"] - r["commanded"])))
        assert abs(np.rad2deg(r["true_turn"]) - 72.0) < 8.0
    assert max(errs) < 5.0  # every simulated 72° turn tracked within 5°
    assert np.mean(errs) < 0.7 * np.mean(dr)


def test_tracker_reproducible_and_bad_inputs():
    a = track_turn(1.0, POSE, default_sources(False), rng=np.random.default_rng(4), walls=WALLS)
    b = track_turn(1.0, POSE, default_sources(False), rng=np.random.default_rng(4), walls=WALLS)
    assert a["estimate"] == b["estimate"] and a["steps"] == b["steps"]
    with pytest.raises(ValueError, match="target turn"):
        track_turn(-1.0, POSE, default_sources(), rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="turn_sigma"):
        TurnTrackerConfig(turn_sigma=-0.1)
    with pytest.raises(ValueError, match="number of particles"):
        TurnTrackerConfig(particles=0)
    with pytest.raises(ValueError, match="at least one light source"):
        light_scan(POSE, ())
    with pytest.raises(ValueError, match="power"):
        LightSource(1.0, 2.0, -5.0)
    with pytest.raises(ValueError, match="noise_sigma"):
        LightScanConfig(noise_sigma=-1.0)
    t = TurnTracker(np.ones(360), rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="finite"):
        t.step(0.1, np.nan)
