"""The multi-sensor FastSLAM filter: architecture, fusion, resampling, bad input (thesis §6.1)."""

import warnings

import numpy as np
import pytest

from msslam_teach.experiments.simulate import simulate_run
from msslam_teach.io.types import Control, RangeScan, Reading, Scan
from msslam_teach.localization.particles import ResamplingPolicy
from msslam_teach.metrics import position_errors
from msslam_teach.sim import Simulator
from msslam_teach.simconfig import SimConfig
from msslam_teach.slam import FastSLAM, FastSLAMConfig, make_fastslam
from msslam_teach.world import builtin_map, map_from_dict

WORLD = builtin_map("default")


def first_steps(n=12, seed=0, sensors=("ir", "joist", "light", "gyro", "encoder")):
    sim = Simulator(WORLD, SimConfig(sensors=sensors), seed=seed)
    out = []
    for turn, drive in sim.planned_controls()[:n]:
        t = sim.turn(turn)
        d = sim.drive(drive)
        out.append((Control(t, d, turn, drive), sim.scan(), sim.true_pose()))
    return out


# -- fusion: the one module of every filter is tested in tests/test_fusion.py -----


# -- architecture -----------------------------------------------------------------
def test_sensor_algorithms_are_created_lazily_from_the_readings():
    slam = FastSLAM(WORLD, WORLD.start, FastSLAMConfig(particles=20), rng=0)
    assert slam.sensors == {}
    steps = first_steps(3, sensors=("joist", "gyro", "encoder"))
    for control, scan, _ in steps:
        slam.step(control, scan)
    assert list(slam.sensors) == ["joist"]
    # the IR algorithm appears with the first IR reading
    control, scan, _ = first_steps(4)[3]
    slam.step(control, scan)
    assert set(slam.sensors) == {"joist", "ir", "light"}


def test_the_sensor_list_alone_switches_sensors():
    for sensors in [(), ("ir",), ("joist", "light")]:
        slam = FastSLAM(WORLD, WORLD.start, FastSLAMConfig(particles=10), sensors=sensors, rng=1)
        for control, scan, _ in first_steps(6):
            slam.step(control, scan)
        assert set(slam.sensors) == set(sensors)


def test_unknown_sensor_is_reported_once_and_ignored():
    slam = FastSLAM(WORLD, WORLD.start, FastSLAMConfig(particles=15), rng=2)
    ref = FastSLAM(WORLD, WORLD.start, FastSLAMConfig(particles=15), rng=2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for control, scan, _ in first_steps(5):
            slam.step(control, Scan(tuple(scan) + (Reading("sonar", 0.0, 42.0),)))
            ref.step(control, scan)
    sonar = [w for w in caught if "sonar" in str(w.message)]
    assert len(sonar) == 1 and slam.ignored == ["sonar"] and len(slam.messages) == 1
    # ignoring it changed nothing
    np.testing.assert_array_equal(slam.estimate(), ref.estimate())
    np.testing.assert_array_equal(slam.particles.poses, ref.particles.poses)


def test_bad_inputs_give_clear_errors():
    with pytest.raises(ValueError, match="particles must be a whole number >= 1"):
        FastSLAMConfig(particles=0)
    with pytest.raises(ValueError, match="fusion"):
        FastSLAMConfig(fusion="vote")
    no_beacon = WORLD.to_dict()
    no_beacon["beacon"] = None
    dark = map_from_dict(no_beacon)
    with pytest.raises(ValueError, match="beacon"):
        FastSLAM(dark, dark.start, sensors=("ir", "light"), rng=0)
    with pytest.raises(ValueError, match="beacon"):
        simulate_run(dark, ("light",), 0, "slam")
    slam = FastSLAM(WORLD, WORLD.start, FastSLAMConfig(particles=5), rng=0)
    angles = np.linspace(-1.5, 1.5, 50)
    ranges = np.full(50, 40.0)
    ranges[7] = np.nan
    bad = Scan((Reading("ir", 0.0, RangeScan(angles, ranges, 100.0)),))
    with pytest.raises(ValueError, match="NaN"):
        slam.step(Control(0.0, 5.0), bad)
    with pytest.raises(ValueError, match="rng must be a numpy.random.Generator, a seed .* got 2.5"):
        FastSLAM(WORLD, WORLD.start, rng=2.5)


def test_same_seed_same_run_and_different_seed_different_run():
    a = simulate_run("default", ("ir", "joist"), 3, "slam", method_options={"particles": 30})
    b = simulate_run("default", ("ir", "joist"), 3, "slam", method_options={"particles": 30})
    c = simulate_run("default", ("ir", "joist"), 4, "slam", method_options={"particles": 30})
    np.testing.assert_array_equal(a.estimates, b.estimates)
    assert not np.array_equal(a.estimates, c.estimates)


def test_no_generator_means_seed_zero():
    """FastSLAM follows the one default (msslam_teach.seeds.generator): rng=None runs as seed 0."""
    steps = first_steps(4)
    runs = [FastSLAM(WORLD, WORLD.start, FastSLAMConfig(particles=20), rng=r) for r in (None, 0, 1)]
    for control, scan, _ in steps:
        for f in runs:
            f.step(control, scan)
    a, b, c = (f.estimate() for f in runs)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_resampling_every_k_steps_and_by_ess():
    steps = first_steps(12)
    every3 = FastSLAM(WORLD, WORLD.start, FastSLAMConfig(particles=30, resampling=ResamplingPolicy("interval", interval=3)), rng=0)
    ess = FastSLAM(WORLD, WORLD.start, FastSLAMConfig(particles=30, resampling=ResamplingPolicy("ess", ess_fraction=0.3)), rng=0)
    lowpass = FastSLAM(WORLD, WORLD.start, FastSLAMConfig(particles=30, resampling=ResamplingPolicy("interval", interval=4, memory=0.5)), rng=0)
    for control, scan, _ in steps:
        every3.step(control, scan)
        ess.step(control, scan)
        lowpass.step(control, scan)
    assert every3.resample_steps == [3, 6, 9, 12]
    assert lowpass.resample_steps == [4, 8, 12]
    assert 0 < len(ess.resample_steps) < 12
    # between resamplings the weights accumulate (eq. 5.4), so they are not all equal
    control, scan, _ = first_steps(13)[12]
    every3.step(control, scan)
    assert np.ptp(every3.particles.log_w) > 0


def test_resampling_copies_every_sensor_state_by_index():
    slam = FastSLAM(WORLD, WORLD.start, FastSLAMConfig(particles=40), sensors=("ir",), rng=5)
    for control, scan, _ in first_steps(12):
        slam.step(control, scan)
    maps = slam.sensors["ir"].maps
    assert maps.counts().max() > 0
    old_mean = maps.mean.copy()
    slam.particles.log_w = np.linspace(0.0, -8.0, slam.particles.n)  # heavy particles get copies
    idx = slam.resample()
    np.testing.assert_array_equal(maps.mean, old_mean[idx])
    # duplicates own separate memory: change one copy, the other stays
    dup = np.flatnonzero(idx == np.bincount(idx).argmax())
    assert dup.size >= 2
    keep = maps.mean[dup[1]].copy()
    maps.mean[dup[0]] += 50.0
    np.testing.assert_array_equal(maps.mean[dup[1]], keep)
    assert not np.shares_memory(maps.mean, old_mean)


def test_no_sensors_is_prediction_only_and_spreads():
    slam = make_fastslam(WORLD, WORLD.start, sensors=(), rng=np.random.default_rng(0))
    spreads = []
    for control, scan, _ in first_steps(10):
        slam.step(control, scan)
        spreads.append(slam.particles.xy.std(axis=0).max())
    assert slam.sensors == {}
    assert spreads[-1] > 2 * spreads[1]


def test_all_sensors_track_the_route_better_than_none():
    """One seed of the thesis run (a statistical version is `msslam-teach table 6.1`)."""
    none = simulate_run("default", (), 0, "slam")
    fused = simulate_run("default", ("ir", "joist", "light"), 0, "slam")
    assert fused.metrics["mse"] < 10.0
    assert fused.metrics["mse"] < 0.3 * none.metrics["mse"]
    err = position_errors(fused.estimates, fused.truth)
    assert err.max() < 9.0
    # the IR map has found some of the room's corners
    slam = fused.extras["algorithm"]
    best = int(np.argmax(slam.particles.log_w))
    marks = slam.sensors["ir"].maps.landmarks(best)
    d = np.hypot(*(marks[:, None, :] - WORLD.corners[None]).transpose(2, 0, 1)).min(axis=1)
    assert (d < 4.0).sum() >= 5


def test_the_slam_panel_runs_the_book_run_and_a_zero_weight_switches_a_sensor_off():
    import matplotlib.pyplot as plt

    from msslam_teach.experiments.book_runs import slam_run
    from msslam_teach.viz.slam_panels import slam_panel

    run = slam_run(("joist", "light"), particles=30, seed=1)
    assert run.sensors == ("joist", "light") and len(run.particles) == run.estimates.shape[0]
    weak = slam_run(("light",), particles=30, seed=1, light_weight=0.0)
    # a weight of 0 in the table switches the light off: the run is prediction only
    assert weak.slam.last_weights.keys() == {"light"} and weak.metrics["mse"] != run.metrics["mse"]
    panel = slam_panel(particles=30, seed=1)
    assert panel.redraws == 1 and panel.run.sensors == ("ir", "joist", "light")
    panel.controls["ir"].value = False  # switch the IR off: the panel re-runs with joist + light
    assert panel.redraws == 2 and panel.run.sensors == ("joist", "light")
    np.testing.assert_array_equal(panel.run.estimates, run.estimates)
    assert panel.output.outputs[0]["data"]["image/png"]
    plt.close("all")


def test_recorder_sees_particles_and_landmarks_without_changing_the_run():
    from msslam_teach.experiments import run_experiment
    from msslam_teach.slam.experiments import FIGURES
    from msslam_teach.viz import MapView, Recorder

    rec = Recorder("movie", every=16)
    rec.subscribe(MapView(WORLD))
    with_rec = run_experiment(FIGURES["6.7"], 2, particles=40, recorder=rec)
    plain = run_experiment(FIGURES["6.7"], 2, particles=40)
    np.testing.assert_array_equal(with_rec.estimates, plain.estimates)
    assert len(rec.history["particles"]) == 64 and rec.history["particles"][-1].shape == (40, 3)
    assert len(rec.history["landmarks"]) == 64 and len(rec.frames) == 4


def test_learned_joist_mixture_likelihood_is_eq_5_3_where_the_map_is_sure():
    from msslam_teach.io.types import Reading
    from msslam_teach.sensing.base import GridSpec
    from msslam_teach.sensing.joist import JoistModel
    from msslam_teach.slam.sensors import LearnedJoistLikelihood, make_joist

    world = builtin_map("default")

    class Map:  # sure over the joist at 9 <= y < 11, undecided at y >= 50, sure of a gap elsewhere
        def predict(self, xy):
            y = np.asarray(xy)[:, 1]
            return np.where((y >= 9) & (y < 11), 1.0, np.where(y >= 50, 0.0, -1.0))

    poses = np.array([[40.0, 10.0, 0.0], [40.0, 20.0, 0.0], [40.0, 60.0, 0.0]])
    known = JoistModel(world)
    mix = make_joist(world, 5, {"joist_map": Map(), "joist_likelihood": "mixture"})
    assert isinstance(mix.model, LearnedJoistLikelihood)
    for z in (1.0, 0.0):
        r = Reading("joist", 0.0, z)
        w = np.exp(mix.log_weight(r, poses))
        np.testing.assert_allclose(w[:2], known.weight(r, poses[:2]))  # p = 1 and p = 0: eq. 5.3
        # p = 1/2: the average of the two, the same for either reading
        np.testing.assert_allclose(w[2], 0.05 + 0.95 * 0.5 * (1 + np.exp(-0.5 / 0.25**2)))
    grid = GridSpec.for_world(world)
    m = mix.likelihood_grid(Reading("joist", 0.0, 1.0), grid)
    assert m.shape == grid.shape and m[10, 40] == pytest.approx(1.0) and m[20, 40] == pytest.approx(0.05 + 0.95 * np.exp(-8.0))
    # the Gaussian rule stays the default; a known map ignores the choice
    assert not isinstance(make_joist(world, 5, {"joist_map": Map()}).model, LearnedJoistLikelihood)
    assert isinstance(make_joist(world, 5, {"joist_likelihood": "mixture"}).model, JoistModel)
    with pytest.raises(ValueError, match="joist_likelihood must be"):
        make_joist(world, 5, {"joist_likelihood": "bernoulli"})


def test_on_a_one_mode_cloud_the_default_estimate_is_its_centre_and_k_means_is_not():
    """Why the filter's default estimate is the weighted mean (DEFAULT_ESTIMATE)."""
    from msslam_teach.localization.estimates import extract_estimate
    from msslam_teach.localization.particles import ParticleSet
    from msslam_teach.slam.fastslam import DEFAULT_ESTIMATE

    assert FastSLAMConfig().estimate == DEFAULT_ESTIMATE == "weighted_mean"
    rng = np.random.default_rng(0)
    off = {"kmeans": [], "weighted_mean": []}
    for _ in range(30):
        cloud = ParticleSet.around(np.array([50.0, 50.0, 0.0]), 100, rng, 4.0, 0.02)
        for method in off:
            off[method].append(np.hypot(*(extract_estimate(cloud, method, rng=rng)[:2] - 50.0)))
    # the mean is off by its sampling error (4 in / sqrt(100) per axis); the
    # heaviest k-means third lies a good part of the spread away from the centre
    assert np.mean(off["weighted_mean"]) < 1.0
    assert np.mean(off["kmeans"]) > 2.5
