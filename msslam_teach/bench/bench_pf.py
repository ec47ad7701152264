"""Particle-filter step time against the number of particles (issue: particle filters).

A vectorized filter's step is a fixed cost (corner extraction from the IR
scan, a k-means call, Python overhead) plus a part linear in the number of
particles. A Python loop over particles would make the step 100 times
slower from 10² to 10⁴ particles; here the ratios show how far from that we
are. Steps are replayed from one recorded simulated run, so every particle
count sees the same readings.
"""

from __future__ import annotations

import time

import numpy as np

from msslam_teach.io.types import SENSORS, Control
from msslam_teach.localization.pf import make_pf
from msslam_teach.sim.config import SimConfig
from msslam_teach.sim.robot import Simulator
from msslam_teach.world.builtin import builtin_map


def recorded_steps(n_steps: int, seed: int = 0):
    """``n_steps`` (control, scan) pairs of the default route with every sensor on."""
    world = builtin_map("default")
    sim = Simulator(world, SimConfig(sensors=SENSORS), seed=seed)
    out = []
    for turn, drive in sim.planned_controls()[:n_steps]:
        c = Control(sim.turn(turn), sim.drive(drive), turn, drive)
        out.append((c, sim.scan()))
    return world, out


def step_seconds(n_particles: int, steps, world, repeat: int = 3, sensors=SENSORS, **options) -> float:
    """Median over ``repeat`` rounds of the mean time of one ``step`` + ``estimate``."""
    times = []
    for r in range(repeat + 1):  # the first round warms up
        pf = make_pf(world, world.start, sensors, np.random.default_rng(r), particles=n_particles, **options)
        t0 = time.perf_counter()
        for control, scan in steps:
            pf.step(control, scan)
            pf.estimate()
        if r:
            times.append((time.perf_counter() - t0) / len(steps))
    return float(np.median(times))


def run(quick: bool = False) -> dict:
    world, steps = recorded_steps(6 if quick else 16)
    counts = (100, 1_000, 10_000, 100_000)
    repeat = 1 if quick else 3
    # every particle count replays the same steps
    t = {n: step_seconds(n, steps, world, repeat=repeat) for n in counts}
    t_mean = step_seconds(100, steps, world, repeat=repeat, estimate="weighted_mean")
    t_no_ir = step_seconds(100, steps, world, repeat=repeat, sensors=("joist", "light", "compass", "gyro", "encoder"))
    # the fixed per-step cost that does not depend on the particles: corner extraction
    ir = make_pf(world, world.start, ("ir",), np.random.default_rng(0)).models["ir"]
    readings = [scan.get("ir") for _, scan in steps]
    t0 = time.perf_counter()
    for _ in range(repeat):
        for reading in readings:
            ir.corners(reading)
    t_corners = (time.perf_counter() - t0) / (repeat * len(readings))
    return {
        "sensors": "ir,joist,light,compass (+ gyro, encoder in the prediction)",
        "step_seconds": {str(n): t[n] for n in counts},
        "steps_per_second_100": 1.0 / t[100],
        "steps_per_second_100_weighted_mean_estimate": 1.0 / t_mean,
        "steps_per_second_100_without_ir": 1.0 / t_no_ir,
        "ir_corner_extraction_seconds": t_corners,
        "share_of_100_particle_step_in_corner_extraction": t_corners / t[100],
        "ratio_1e4_over_1e2": t[10_000] / t[100],
        "ratio_1e5_over_1e4": t[100_000] / t[10_000],
        "goals": {"ratio_1e4_over_1e2_below": 20.0, "ratio_1e5_over_1e4_at_most": 12.0, "steps_per_second_100_above": 1000.0},
    }
