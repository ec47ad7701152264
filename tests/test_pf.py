"""The multi-sensor particle filter (thesis Alg. 7, §5.2.2)."""

from dataclasses import dataclass, field

import numpy as np
import pytest

from msslam_teach.experiments.simulate import SimulationTask, simulate_run
from msslam_teach.experiments.sweep import paired_difference, sweep
from msslam_teach.io.types import SENSORS, Control, Reading, Scan
from msslam_teach.localization.kidnap import recovery_steps
from msslam_teach.localization.particles import ParticleSet, ResamplingPolicy
from msslam_teach.localization.pf import ParticleFilter, PFConfig, make_pf
from msslam_teach.metrics import position_errors
from msslam_teach.sensing import models_for
from msslam_teach.world.builtin import builtin_map

WORLD = builtin_map("default")


@dataclass(frozen=True)
class Convergence:
    """seed -> steps until the error stays under 5 in for 3 steps (unknown start)."""

    options: dict = field(default_factory=dict)

    def __call__(self, seed):
        r = simulate_run("default", "all", seed, "pf", method_options=dict(self.options))
        e = position_errors(r.estimates, r.truth)
        rec = recovery_steps(e, 0, [], tolerance=5.0, hold=3)["reconverge_delay"]
        return {"steps": -1 if rec is None else rec, "alarms": len(r.extras["algorithm"].kidnap_alarms), "mse": r.metrics["mse"]}


def test_all_sensors_beat_ir_only_over_20_seeds():
    """Known start, default map, 100 particles: fusing every sensor lowers the MSE (thesis Fig. 5.11)."""
    seeds = range(20)
    ir = sweep(SimulationTask(sensors=("ir",), method="pf"), seeds)
    every = sweep(SimulationTask(sensors=SENSORS, method="pf"), seeds)
    none = sweep(SimulationTask(sensors=(), method="pf"), seeds)
    assert every.summary["mse"]["mean"] < ir.summary["mse"]["mean"]
    assert every.summary["mse"]["mean"] < 3.0
    diff = paired_difference(ir.values("mse"), every.values("mse"))
    assert diff["mean"] > 0
    assert none.summary["mse"]["mean"] > 5 * every.summary["mse"]["mean"]  # odometry alone drifts


def test_unknown_start_converges_within_20_steps():
    res = sweep(Convergence({"unknown_start": True}), range(20))
    steps = res.values("steps")
    converged = np.sum((steps >= 0) & (steps <= 20))
    assert converged >= 18, steps


def test_known_start_no_false_kidnap_alarms():
    res = sweep(Convergence({}), range(10))
    assert res.values("alarms").sum() <= 1
    assert np.all(res.values("steps") == 0)


def _controls_and_scans(n=6, seed=0):
    from msslam_teach.sim.robot import Simulator

    sim = Simulator(WORLD, seed=seed)
    out = []
    for turn, drive in sim.planned_controls()[:n]:
        c = Control(sim.turn(turn), sim.drive(drive), turn, drive)
        out.append((c, sim.scan()))
    return out


def test_same_seed_same_run_and_any_subset():
    a = simulate_run("default", "ir,light", 3, "pf")
    b = simulate_run("default", "ir,light", 3, "pf")
    np.testing.assert_array_equal(a.estimates, b.estimates)
    for sensors in ("joist", "light", "compass", "joist,compass"):
        r = simulate_run("default", sensors, 1, "pf", method_options={"particles": 50})
        assert np.all(np.isfinite(r.estimates))


@pytest.mark.parametrize("fusion", ["sum", "product", "mean", "median", "weighted"])
def test_all_sensors_abstaining_leaves_weights_unchanged(fusion):
    """Every sensor abstains (NaN): the documented fallback is weights unchanged, never NaN."""

    class Silent:
        sensor = "ir"

        def weight(self, reading, poses):
            return np.full(len(poses), np.nan)

    pf = ParticleFilter(
        WORLD,
        {"ir": Silent()},
        WORLD.start,
        PFConfig(particles=20, fusion=fusion, resampling=ResamplingPolicy("interval", interval=100)),
        np.random.default_rng(0),
    )
    pf.particles.log_w = np.log(np.linspace(0.1, 1.0, 20))
    before = pf.particles.weights().copy()
    scan = Scan([Reading("ir", 0.0, None)])
    pf.step(Control(0.0, 5.0), scan)
    np.testing.assert_allclose(pf.particles.weights(), before)
    assert np.all(np.isfinite(pf.estimate()))
    # and an empty scan (no readings at all)
    pf.step(Control(0.0, 5.0), Scan([]))
    np.testing.assert_allclose(pf.particles.weights(), before)


def test_bad_inputs_give_clear_errors():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="number of particles must be a whole number >= 1, got 0"):
        make_pf(WORLD, WORLD.start, ("ir",), rng, particles=0)
    with pytest.raises(ValueError, match="encoder_sigma must be a finite number >= 0, got -1"):
        make_pf(WORLD, WORLD.start, ("ir",), rng, encoder_sigma=-1.0)
    with pytest.raises(ValueError, match="unknown resampler 'bogus'"):
        make_pf(WORLD, WORLD.start, ("ir",), rng, resample="bogus")
    with pytest.raises(ValueError, match="fusion rule 'vote'"):
        make_pf(WORLD, WORLD.start, ("ir",), rng, fusion="vote")
    with pytest.raises(ValueError, match="does not take option"):
        make_pf(WORLD, WORLD.start, ("ir",), rng, colour="red")
    with pytest.raises(ValueError, match="rng must be a numpy.random.Generator, a seed .* got .seven."):
        make_pf(WORLD, WORLD.start, ("ir",), "seven")
    with pytest.raises(ValueError, match="injection"):
        PFConfig(injection=1.5)


def test_cli_options_are_accepted():
    pf = make_pf(
        WORLD,
        WORLD.start,
        SENSORS,
        np.random.default_rng(0),
        particles=30,
        resample="residual",
        unknown_start=False,
        kidnap=32,
        map="default",
        seed=0,
        json=True,
        method="pf",
    )
    assert pf.particles.n == 30 and pf.config.resampler == "residual" and pf.detector is not None
    pf = make_pf(WORLD, WORLD.start, SENSORS, np.random.default_rng(0), resampling="interval", interval=4)
    assert pf.config.resampling.interval == 4


def test_huge_cloud_tiny_likelihoods_no_underflow():
    """1e5 particles over the whole room: product likelihoods far below 1e-300 still normalise."""
    models = models_for(WORLD, ("ir", "joist", "light", "compass"))
    pf = ParticleFilter(WORLD, models, WORLD.start, PFConfig(particles=100_000, unknown_start=True, kidnap=None), np.random.default_rng(1))
    for c, scan in _controls_and_scans(3):
        pf.particles.log_w = pf.particles.log_w - 800.0  # exp() of every weight is 0.0
        pf.step(c, scan)
        assert np.all(np.isfinite(pf.estimate()))
    assert pf.particles.n == 100_000


def test_prediction_only_spreads_and_heading_known_mode():
    rng = np.random.default_rng(0)
    pf = make_pf(WORLD, WORLD.start, (), rng, heading="known")
    for c, scan in _controls_and_scans(8):
        pf.step(c, scan)
    assert np.allclose(pf.particles.theta, pf.particles.theta[0])  # Alg. 8: one shared heading
    assert pf.spread() > 1.0


def test_generation_follows_the_probability_map():
    """Particles drawn from the fused map land near the robot more often than uniform ones."""
    models = models_for(WORLD, ("ir", "joist", "light", "compass"))
    pf = ParticleFilter(WORLD, models, WORLD.start, PFConfig(particles=100), np.random.default_rng(2))
    steps = _controls_and_scans(6)
    from msslam_teach.sim.robot import Simulator

    sim = Simulator(WORLD, seed=0)
    for turn, drive in sim.planned_controls()[:6]:
        sim.turn(turn), sim.drive(drive), sim.scan()
    truth = sim.true_pose()
    draws = pf.generate(steps[-1][1], 2000)
    near = np.mean(np.hypot(draws[:, 0] - truth[0], draws[:, 1] - truth[1]) < 10)
    uniform = ParticleSet.from_poses(pf.uniform_particles(2000).poses)
    near_u = np.mean(np.hypot(uniform.x - truth[0], uniform.y - truth[1]) < 10)
    assert near > 3 * near_u


def test_generation_headings_without_a_compass():
    """No compass and an unknown start: new particles are drawn over heading bins, not one made-up heading."""
    models = models_for(WORLD, ("ir", "joist", "light"))
    pf = ParticleFilter(WORLD, models, WORLD.start, PFConfig(particles=200, unknown_start=True), np.random.default_rng(3))
    c, scan = _controls_and_scans(1)[0]
    headings, spread = pf.generation_headings(scan)
    assert headings.size == 8 and spread == pytest.approx(np.pi / 8)
    draws = pf.generate(scan, 4000)
    counts = np.bincount(((draws[:, 2] + np.pi) // (np.pi / 4)).astype(int) % 8, minlength=8)
    assert counts.max() > 2 * counts.min()  # the map prefers some headings over others
    # a known start: the particles agree on a heading, which is used
    known = ParticleFilter(WORLD, models, WORLD.start, PFConfig(particles=200), np.random.default_rng(3))
    h, s = known.generation_headings(scan)
    assert h.size == 1 and abs(h[0] - WORLD.start[2]) < 0.05 and s < 0.1


def test_map_injection_finds_the_robot_faster_than_uniform_injection():
    """§5.2.2.1: particles generated from the probability map beat random ones after an unknown start."""
    conv = {}
    for source in ("map", "uniform"):
        res = sweep(Convergence({"unknown_start": True, "injection_source": source, "kidnap": False}), range(8))
        steps = res.values("steps")
        conv[source] = np.where(steps < 0, 64, steps)
    assert conv["map"].mean() < conv["uniform"].mean()
    assert np.sum(conv["map"] <= 20) >= 7
    with pytest.raises(ValueError, match="injection_source"):
        PFConfig(injection_source="sky")


def test_no_generator_means_seed_zero():
    """The one default (msslam_teach.seeds.generator): rng=None draws as seed 0 does, an int as its seed."""
    a = make_pf(WORLD, WORLD.start, ("ir",), None, particles=50)
    b = make_pf(WORLD, WORLD.start, ("ir",), np.random.default_rng(0), particles=50)
    c = make_pf(WORLD, WORLD.start, ("ir",), 1, particles=50)
    assert np.array_equal(a.particles.poses, b.particles.poses)
    assert not np.array_equal(a.particles.poses, c.particles.poses)
