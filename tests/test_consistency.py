"""NEES of a particle cloud: an honest cloud passes its chi-square band, an over-confident one fails, and the numbers are what they say."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from msslam_teach.experiments.consistency import CloudNeesTask, CloudRecorder, cloud_covariance, cloud_nees, nees_consistency

SIGMA = np.diag([2.0, 1.5, 0.08])  # in, in, rad: a pose uncertainty like the route's
COV = SIGMA @ np.array([[1.0, 0.4, 0.0], [0.4, 1.0, 0.3], [0.0, 0.3, 1.0]]) @ SIGMA


def _runs(shrink: float, runs: int = 200, steps: int = 30, particles: int = 200, seed: int = 0):
    """``runs`` × ``steps`` filters whose error is drawn from COV and whose cloud is drawn from ``shrink² COV`` about the estimate.

    The true heading sits next to ±π, so the cloud straddles the wrap.
    """
    rng = np.random.default_rng(seed)
    truth = np.zeros((runs, steps, 3))
    truth[..., 0] = rng.uniform(0, 100, (runs, steps))
    truth[..., 1] = rng.uniform(0, 100, (runs, steps))
    truth[..., 2] = np.pi - 0.01
    est = truth + rng.multivariate_normal(np.zeros(3), COV, (runs, steps))
    clouds = est[:, :, None, :] + shrink * rng.multivariate_normal(np.zeros(3), COV, (runs, steps, particles))
    wrap = lambda a: (a + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
    est[..., 2], clouds[..., 2] = wrap(est[..., 2]), wrap(clouds[..., 2])
    return est, truth, clouds


@pytest.fixture(scope="module")
def honest():
    est, truth, clouds = _runs(1.0)
    return {"nees": cloud_nees(est, truth, clouds), "nees_position": cloud_nees(est, truth, clouds, position_only=True)}


def test_a_consistent_gaussian_cloud_passes_its_band(honest):
    rows = [{"nees": n} for n in honest["nees"]]
    check = nees_consistency(rows)
    assert check.inside >= 0.85  # about 95% of the steps, less a little for the sample covariance of 200 particles
    assert check.overall_lo <= check.overall <= check.overall_hi
    assert abs(check.overall - 3.0) < 0.15
    pos = nees_consistency([{"nees_position": n} for n in honest["nees_position"]], key="nees_position")
    assert pos.dof == 2 and abs(pos.overall - 2.0) < 0.12 and pos.inside >= 0.85


def test_an_over_confident_cloud_fails():
    est, truth, clouds = _runs(0.5, runs=50)
    check = nees_consistency([{"nees": n} for n in cloud_nees(est, truth, clouds)])
    # a cloud half as wide in every direction: the NEES is about 4 times 3
    assert 10.0 < check.overall < 14.0
    assert check.inside == 0.0 and check.above == 1.0


def test_a_too_wide_cloud_falls_below():
    est, truth, clouds = _runs(2.0, runs=50)
    check = nees_consistency([{"nees": n} for n in cloud_nees(est, truth, clouds)])
    assert 0.6 < check.overall < 0.9 and check.below > 0.9


def test_the_heading_wraps():
    # a cloud straddling ±π is narrow, not 2π wide; its mean heading is π, not 0
    poses = np.array([[0.0, 0.0, np.pi - 0.1], [1.0, 0.0, -np.pi + 0.1], [0.0, 1.0, np.pi - 0.05], [1.0, 1.0, -np.pi + 0.05]])
    mean, cov = cloud_covariance(poses)
    assert abs(abs(mean[2]) - np.pi) < 1e-12
    assert cov[2, 2] == pytest.approx(np.mean([0.1**2, 0.1**2, 0.05**2, 0.05**2]))


def test_numbers_recomputed_independently():
    rng = np.random.default_rng(3)
    poses = rng.normal([10.0, 20.0, 0.5], [1.0, 2.0, 0.1], (7, 3))
    w = rng.uniform(0.1, 1.0, 7)
    est, truth = np.array([10.3, 19.0, 0.45]), np.array([9.8, 21.0, 0.52])
    mean, cov = cloud_covariance(poses, w)
    wn = w / w.sum()
    m = np.array([np.sum(wn * poses[:, 0]), np.sum(wn * poses[:, 1]), np.arctan2(np.sum(wn * np.sin(poses[:, 2])), np.sum(wn * np.cos(poses[:, 2])))])
    dev = poses - m
    c = sum(wn[i] * np.outer(dev[i], dev[i]) for i in range(7))
    assert np.allclose(mean, m) and np.allclose(cov, c)
    assert np.allclose(cov, np.cov(poses.T, aweights=w, bias=True))  # no wrap needed this far from ±π
    e = est - truth
    assert cloud_nees(est, truth, poses, w) == pytest.approx(e @ np.linalg.inv(c) @ e)
    assert cloud_nees(est, truth, poses, w, position_only=True) == pytest.approx(e[:2] @ np.linalg.inv(c[:2, :2]) @ e[:2])
    # the band of an average of 20 runs' chi-square(3) values
    check = nees_consistency([{"nees": [1.0, 3.0, 50.0]} for _ in range(20)])  # below, inside, above [2.14, 4.04]
    lo, hi = chi2.ppf(0.025, 60) / 20, chi2.ppf(0.975, 60) / 20
    assert np.allclose(check.lo, lo) and np.allclose(check.hi, hi)
    assert check.inside == check.above == check.below == pytest.approx(1 / 3)


def test_a_collapsed_cloud_is_infinitely_over_confident():
    poses = np.tile([5.0, 5.0, 0.0], (10, 1))
    assert cloud_nees(np.array([5.1, 5.0, 0.0]), np.zeros(3) + [5.0, 5.0, 0.0], poses) == np.inf
    # three distinct particles span a plane of the 3-D pose: still singular
    poses[:3] += [[1, 0, 0], [0, 1, 0], [0, 0, 0]]
    assert cloud_nees(np.array([5.1, 5.0, 0.0]), np.array([5.0, 5.0, 0.0]), poses) == np.inf
    assert np.isfinite(cloud_nees(np.array([5.1, 5.0, 0.0]), np.array([5.0, 5.0, 0.0]), poses, position_only=True))


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="weights"):
        cloud_covariance(np.zeros((4, 3)), np.ones(3))
    with pytest.raises(ValueError, match="positive total"):
        cloud_covariance(np.zeros((4, 3)), np.zeros(4))
    with pytest.raises(ValueError, match=r"\(\.\.\., P, 3\)"):
        cloud_covariance(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="one cloud per estimate"):
        cloud_nees(np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((4, 10, 3)))
    with pytest.raises(ValueError, match="method"):
        CloudNeesTask(method="ekf")
    with pytest.raises(ValueError, match="same number of steps"):
        nees_consistency([{"nees": [1.0, 2.0]}, {"nees": [1.0]}])
    with pytest.raises(ValueError, match="key"):
        nees_consistency([{"nees": [1.0]}], key="nis")
    with pytest.raises(ValueError, match="expected one cloud"):
        CloudRecorder().arrays()


def test_the_tasks_run_the_tables_runs():
    """The FastSLAM task is Table 6.1's run of the same sensors and seed; the particle filter's is SimulationTask's."""
    from msslam_teach.experiments.runner import ExperimentTask
    from msslam_teach.experiments.simulate import SimulationTask
    from msslam_teach.slam.experiments import get_table

    distance = next(e for e in get_table("6.1") if e.name == "distance")
    slam = CloudNeesTask("slam", distance.sensors)(4)
    assert slam["mse"] == ExperimentTask(distance)(4)["mse"]
    pf = CloudNeesTask("pf", ("ir", "joist", "light"))(4)
    assert pf["mse"] == SimulationTask(sensors=("ir", "joist", "light"), method="pf")(4)["mse"]
    for r in (slam, pf):
        n = np.array(r["nees"])
        assert n.shape == (64,) and np.all(n > 0)
        assert np.all(np.array(r["nees_position"]) <= n + 1e-9)  # dropping a dimension cannot raise eᵀΣ⁻¹e
        assert 1 <= r["distinct"] <= 100


def test_the_results_page_table_of_both_filters():
    """rp.nees_table: one row per Table 6.1 configuration and filter, the numbers of the checks it is given."""
    from msslam_teach.experiments import results as rp
    from msslam_teach.experiments import thesis_values as tv
    from msslam_teach.experiments.sweep import summarize

    honest = nees_consistency([{"nees": [3.0, 3.1, 2.9, 40.0]} for _ in range(20)])
    collapsed = nees_consistency([{"nees": [3.0, np.inf, 3.0, 3.0]} for _ in range(20)])
    pos = nees_consistency([{"nees_position": [2.0, 2.0, 2.0, 2.0]} for _ in range(20)], key="nees_position")
    cell = {"pose": honest, "position": pos, "mse": summarize([1.0, 2.0, 3.0]), "max_error": summarize([1.0, 2.0]), "distinct": summarize([10.0, 30.0, 20.0])}
    nees = {m: {k: dict(cell) for k in tv.TABLES["6.1"]} for m in rp.NEES_FILTERS}
    nees["slam"]["all"] = dict(cell, pose=collapsed)
    header, rows = rp.nees_table(nees)
    assert len(rows) == 2 * len(tv.TABLES["6.1"]) and all(len(r) == len(header) for r in rows)
    first = rows[0]
    assert first[:3] == [tv.TABLES["6.1"]["none"]["mse"].row, rp.NEES_FILTERS["pf"], "2.00 [−0.48, 4.48]"]
    assert first[3] == rp.fmt(np.mean([3.0, 3.1, 2.9, 40.0]), 2) and first[4] == "75%" and first[5] == "25%"
    assert first[6] == "2.00" and first[7] == "100%" and first[8] == "20"
    last = rows[-1]
    assert last[1] == rp.NEES_FILTERS["slam"] and last[3] == "∞" and last[4] == "75%" and last[5] == "25%"
