from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from scipy import stats

from msslam_teach.experiments import (
    DeadReckoning,
    SimulationTask,
    get_method,
    paired_difference,
    parse_sensors,
    position_errors,
    run,
    simulate_run,
    summarize,
    sweep,
    trajectory_metrics,
)
from msslam_teach.io.types import Control, Scan
from msslam_teach.sim import SimConfig, Simulator
from msslam_teach.world import builtin_map


def test_trajectory_metrics_by_hand():
    truth = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.5]], dtype=float)
    est = np.array([[0, 3, 0], [1, 4, 0.1], [2, 0, 0.5]], dtype=float)
    m = trajectory_metrics(est, truth)
    assert m["mse"] == pytest.approx((9 + 16 + 0) / 3)
    assert m["rmse"] == pytest.approx(np.sqrt(25 / 3))
    assert m["max_error"] == pytest.approx(4.0)
    assert m["heading_error"] == pytest.approx(0.1 / 3)
    assert m["steps"] == 3
    with pytest.raises(ValueError, match="steps"):
        position_errors(est[:2], truth)


def test_dead_reckoning_integrates_turn_then_drive():
    dr = DeadReckoning([0.0, 0.0, 0.0])
    dr.step(Control(turn=np.pi / 2, drive=5.0), Scan())
    dr.step(Control(turn=-np.pi / 2, drive=2.0), Scan())
    np.testing.assert_allclose(dr.estimate(), [2.0, 5.0, 0.0], atol=1e-12)


def test_dead_reckoning_error_grows_like_a_random_walk():
    # with the §3.3 noise, the final error over many seeds grows with route length
    rows = [simulate_run(seed=s).metrics for s in range(12)]
    mse = np.array([r["mse"] for r in rows])
    assert 5 < mse.mean() < 200
    # exact sensors: no error at all
    from msslam_teach.sim import NoiseConfig

    exact = simulate_run(noise=NoiseConfig(encoder_sigma=0, gyro_sigma=0)).metrics
    assert exact["max_error"] < 1e-9


def test_runner_uses_the_source_plan_and_reports_truth():
    world = builtin_map("default")
    sim = Simulator(world, SimConfig(), seed=0)
    res = run(DeadReckoning(world.start), sim, max_steps=10)
    assert res.estimates.shape == (10, 3) and res.truth.shape == (10, 3)
    assert len(res.controls) == 10 and res.metrics["steps"] == 10
    assert res.controls[0].drive_requested == 5.0


def test_summarize_matches_scipy_t_interval():
    x = np.array([3.0, 5.0, 4.0, 8.0, 6.5])
    s = summarize(x)
    lo, hi = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
    assert s["ci_low"] == pytest.approx(lo) and s["ci_high"] == pytest.approx(hi)
    assert s["median"] == 5.0 and s["n"] == 5
    one = summarize([2.0])
    assert one["ci_low"] == one["ci_high"] == 2.0
    with pytest.raises(ValueError):
        summarize([])
    with pytest.raises(ValueError, match="finite"):
        summarize([1.0, float("nan")])


def test_paired_difference_detects_a_consistent_gap():
    rng = np.random.default_rng(0)
    base = rng.normal(10, 5, 20)
    d = paired_difference(base + 1.0 + rng.normal(0, 0.1, 20), base)
    assert d["ci_low"] > 0.8 and d["ci_high"] < 1.2 and d["p_value"] < 1e-6


def test_sweep_serial_threads_and_processes_agree():
    task = SimulationTask(sensors=("ir",))
    seeds = [0, 1, 2, 3]
    serial = sweep(task, seeds, executor="serial")
    with ThreadPoolExecutor(2) as pool:
        threaded = sweep(task, seeds, executor=pool)
    procs = sweep(task, seeds)  # default: a process pool
    np.testing.assert_array_equal(serial.values("mse"), threaded.values("mse"))
    np.testing.assert_array_equal(serial.values("mse"), procs.values("mse"))
    assert serial.summary["mse"]["n"] == 4
    assert serial.summary["mse"]["mean"] == pytest.approx(serial.values("mse").mean())
    assert [r["seed"] for r in serial.rows] == seeds
    with pytest.raises(ValueError, match="seed"):
        sweep(task, [])


def test_parse_sensors_and_methods():
    assert parse_sensors("ir,joist") == ("ir", "joist")
    assert parse_sensors("none") == ()
    assert "compass" in parse_sensors("all")
    with pytest.raises(ValueError, match="sonar"):
        parse_sensors("ir,sonar")
    with pytest.raises(ValueError, match="unknown method"):
        get_method("nope")
    with pytest.raises(ValueError, match="no options"):
        get_method("deadreckoning")(None, [0, 0, 0], colour=1)
