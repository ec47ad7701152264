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
from msslam_teach.sim import Simulator
from msslam_teach.simconfig import SimConfig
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
    from msslam_teach.simconfig import NoiseConfig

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


# -- the one runner, its naming scheme and its sweep task ----------------------------------------
def test_one_runner_runs_both_kinds_by_figure_name():
    from msslam_teach.experiments import ExperimentTask, run_experiment
    from msslam_teach.experiments.runner import experiment_names, get_experiment
    from msslam_teach.experiments.slam_runs import run_slam
    from msslam_teach.learning.experiments import JoistExperiment, run_joist
    from msslam_teach.slam.experiments import FIGURES, SlamExperiment

    names = experiment_names()
    assert "4.7" in names and "C.3" in names and len(names) == len(set(names))  # one scheme, no name twice
    assert isinstance(get_experiment("4.23"), JoistExperiment) and get_experiment("C.3") is FIGURES["C.3"]
    # a SLAM figure by name is its SlamExperiment's run, bit for bit
    by_name = run_experiment("6.5", seed=3, particles=20)
    direct = run_slam(FIGURES["6.5"], 3, particles=20)
    assert isinstance(by_name.experiment, SlamExperiment)
    np.testing.assert_array_equal(by_name.estimates, direct.estimates)
    assert by_name.metrics == direct.metrics and by_name.metrics["mse"] > 0
    # a joist figure: overrides are the experiment's fields
    small = dict(max_epochs=3, samples=300)
    j = run_experiment("4.7", seed=2, **small)
    assert j.experiment.max_epochs == 3 and j.seed == 2
    np.testing.assert_array_equal(j.predicted, run_joist("4.7", seed=2, **small).predicted)
    assert set(j.metrics) >= {"accuracy_grid", "accuracy_balanced", "accuracy_covered", "baseline_grid", "epochs"}
    assert "accuracy_crossings" not in j.metrics  # random data has no path to cross joists on
    assert j.metrics["accuracy_balanced"] == j.accuracy["balanced"]
    # the sweep task is the runner's metrics, booleans as rates
    task = ExperimentTask("C.3", {"particles": 20})
    row = task(0)
    assert isinstance(row["detected"], float) and row["detected"] in (0.0, 1.0)
    assert row["mse"] == run_experiment("C.3", seed=0, particles=20).metrics["mse"]
    with pytest.raises(ValueError, match="unknown experiment 'Z.9'; expected one of 4.5"):
        run_experiment("Z.9")
    with pytest.raises(ValueError, match="options when it is run"):
        get_experiment("C.3", particles=10)


def test_the_sweep_summarizes_the_runners_metrics():
    from msslam_teach.experiments import ExperimentTask

    res = sweep(ExperimentTask("4.7", {"max_epochs": 2, "samples": 300}), [0, 1], executor="serial")
    acc = res.values("accuracy_balanced")
    assert res.seeds == [0, 1] and acc.shape == (2,)
    assert res.summary["accuracy_balanced"]["mean"] == pytest.approx(acc.mean())
    assert res.summary["accuracy_balanced"]["min"] == acc.min() and res.rows[1]["seed"] == 1


# -- named seed streams and the one default generator; the checks' one message shape --------------
def test_named_streams_are_the_recipes_they_replace():
    from msslam_teach import seeds

    for s in (0, 7, 2**40):
        old = np.random.default_rng(np.random.SeedSequence(s).spawn(1)[0].spawn(1)[0]).random(4)
        np.testing.assert_array_equal(seeds.stream(s, "method").random(4), old)
        old = np.random.default_rng(np.random.SeedSequence(s).spawn(3)[2]).random(4)
        np.testing.assert_array_equal(seeds.stream(s, "slam_training_draws").random(4), old)
    assert not np.array_equal(seeds.stream(1, "method").random(3), seeds.stream(2, "method").random(3))
    g = np.random.default_rng(5)
    assert seeds.generator(g) is g
    np.testing.assert_array_equal(seeds.generator(None).random(3), np.random.default_rng(0).random(3))
    np.testing.assert_array_equal(seeds.generator(9).random(3), np.random.default_rng(9).random(3))
    with pytest.raises(ValueError, match="unknown random stream 'noise'"):
        seeds.stream(0, "noise")


def test_the_random_defaults_are_one_helper():
    """EKF-SLAM's two-hypothesis case, the point world and the kidnap monitor draw from seed 0 without a generator."""
    from msslam_teach.slam.ekf_slam import two_hypothesis_case
    from msslam_teach.slam.point_world import point_world
    from msslam_teach.slam.robustness import KidnapMonitor

    a, b = point_world(steps=20), point_world(steps=20, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(a.truth, b.truth)
    c = two_hypothesis_case(particles=200)
    d = two_hypothesis_case(particles=200, rng=np.random.default_rng(0))
    assert repr(c) == repr(d)
    assert KidnapMonitor().rng.random() == np.random.default_rng(0).random()


def test_checks_name_the_value_and_what_was_expected():
    from msslam_teach import checks

    assert checks.positive("sigma", 2) == 2.0 and isinstance(checks.whole("n", np.int64(3), low=1), int)
    assert checks.fraction("keep", 0.0, low_open=False) == 0.0 and checks.one_of("rule", "sum", ("sum", "product")) == "sum"
    cases = [
        (lambda: checks.positive("sigma", 0), "sigma must be a finite number > 0, got 0"),
        (lambda: checks.positive("sigma", float("nan")), "sigma must be a finite number > 0, got nan"),
        (lambda: checks.non_negative("delay", -1.0), "delay must be a finite number >= 0, got -1.0"),
        (lambda: checks.fraction("threshold", 1.0), r"threshold must be a finite number in \(0, 1\), got 1.0"),
        (lambda: checks.number("gain", 2.0, 0.5, 1.5), r"gain must be a finite number in \[0.5, 1.5\], got 2.0"),
        (lambda: checks.whole("particles", True, low=1), "particles must be a whole number >= 1, got True"),
        (lambda: checks.whole("particles", 2.0, low=1), "particles must be a whole number >= 1, got 2.0"),
        (lambda: checks.whole("beams", 99, 1, 50), "beams must be a whole number from 1 to 50, got 99"),
        (lambda: checks.one_of("rule", "max", ("sum", "product")), "rule must be one of sum, product, got 'max'"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError, match=f"^{message}$"):
            call()
