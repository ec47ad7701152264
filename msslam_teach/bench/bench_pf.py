"""Particle-filter step time against the number of particles (issue: particle filters).

A vectorized filter's step is a fixed cost (corner extraction from the IR
scan, a k-means call, Python overhead) plus a part linear in the number of
particles. A Python loop over particles would make the step 100 times
slower from 10² to 10⁴ particles; here the ratios show how far from that we
are. Steps are replayed from one recorded simulated run, so every particle
count sees the same readings.

``step_100_in_numpy_calls`` divides the 100-particle step's CPU time by
that of one tiny NumPy call timed alongside it (:func:`numpy_call_seconds`):
a measure of how much work the step is that does not move with the
machine's speed, for comparing figures taken on different days.

The machine is shared and noisy, so the particle counts take turns: each
round replays the steps once at every count (the 100-particle filter several
times, its replay being short), and the figures are the median and the best
over the rounds. The ratios are taken round by round (two counts timed
moments apart see the same load) and their median is reported. The
100-particle figure also comes as CPU time, which leaves out the waits for
a core that other work on the machine causes.
"""

from __future__ import annotations

import time

import numpy as np

from msslam_teach.io.types import SENSORS, Control
from msslam_teach.localization.pf import make_pf
from msslam_teach.sim.robot import Simulator
from msslam_teach.simconfig import SimConfig
from msslam_teach.world.builtin import builtin_map

COUNTS = (100, 1_000, 10_000, 100_000)


def recorded_steps(n_steps: int, seed: int = 0):
    """``n_steps`` (control, scan) pairs of the default route with every sensor on."""
    world = builtin_map("default")
    sim = Simulator(world, SimConfig(sensors=SENSORS), seed=seed)
    out = []
    for turn, drive in sim.planned_controls()[:n_steps]:
        c = Control(sim.turn(turn), sim.drive(drive), turn, drive)
        out.append((c, sim.scan()))
    return world, out


def replay_times(n_particles: int, steps, world, seed: int = 0, sensors=SENSORS, **options) -> tuple:
    """Mean wall-clock and CPU seconds of one ``step`` + ``estimate`` over one replay of ``steps``.

    The CPU time (``time.process_time``) leaves out the time the process
    waited for a core, so it varies less on a busy machine.
    """
    pf = make_pf(world, world.start, sensors, np.random.default_rng(seed), particles=n_particles, **options)
    t0, c0 = time.perf_counter(), time.process_time()
    for control, scan in steps:
        pf.step(control, scan)
        pf.estimate()
    return (time.perf_counter() - t0) / len(steps), (time.process_time() - c0) / len(steps)


def replay_seconds(n_particles: int, steps, world, seed: int = 0, sensors=SENSORS, **options) -> float:
    """Mean wall-clock seconds of one ``step`` + ``estimate`` over one replay of ``steps``."""
    return replay_times(n_particles, steps, world, seed, sensors, **options)[0]


def step_seconds(n_particles: int, steps, world, repeat: int = 3, sensors=SENSORS, **options) -> float:
    """Median over ``repeat`` replays (after one warm-up) of the mean time of one ``step`` + ``estimate``."""
    replay_seconds(n_particles, steps, world, 0, sensors, **options)
    return float(np.median([replay_seconds(n_particles, steps, world, r + 1, sensors, **options) for r in range(repeat)]))


def numpy_call_seconds(calls: int = 2000) -> float:
    """Mean seconds of one tiny NumPy call (``np.add`` on 100 elements into a given array).

    A yardstick for the machine: a 100-particle step is mostly a few
    hundred such calls, so the step time divided by this one says how much
    work the step is, whatever the machine's speed or load at the moment.
    """
    a, b, out = np.ones(100), np.ones(100), np.empty(100)
    add = np.add
    t0 = time.process_time()
    for _ in range(calls):
        add(a, b, out=out)
    return (time.process_time() - t0) / calls


def interleaved(steps, world, rounds: int, small_repeat: int, counts=COUNTS) -> dict:
    """``{n: (rounds,) array}`` of step seconds, the counts taking turns round by round.

    The smallest count is replayed ``small_repeat`` times per round (the
    round's figure is its median); every replay starts a new filter with the
    round's seed, so all counts see the same random numbers in a round.
    """
    for n in counts:  # warm up every code path once
        replay_seconds(n, steps, world, 0)
    out = {n: [] for n in counts}
    small = min(counts)
    for r in range(rounds):
        for n in counts:
            if n == small:
                out[n].append(float(np.median([replay_seconds(n, steps, world, r + 1) for _ in range(small_repeat)])))
            else:
                out[n].append(replay_seconds(n, steps, world, r + 1))
    return {n: np.asarray(v) for n, v in out.items()}


def run(quick: bool = False) -> dict:
    world, steps = recorded_steps(6 if quick else 16)
    rounds, small_repeat = (2, 3) if quick else (5, 9)
    t = interleaved(steps, world, rounds, small_repeat)
    med = {n: float(np.median(v)) for n, v in t.items()}
    best = {n: float(v.min()) for n, v in t.items()}
    # a longer run of the 100-particle filter alone for its steps per second
    both, yardstick = [], []
    for r in range(10 if quick else 60):
        both.append(replay_times(100, steps, world, r))
        yardstick.append(numpy_call_seconds())
    both = np.asarray(both)
    t100, cpu100 = both[:, 0], both[:, 1]
    call = float(np.median(yardstick))
    repeat = 2 if quick else 9
    t_mean = step_seconds(100, steps, world, repeat=repeat, estimate="weighted_mean")
    t_no_ir = step_seconds(100, steps, world, repeat=repeat, sensors=("joist", "light", "compass", "gyro", "encoder"))
    # the fixed per-step cost that does not depend on the particles: corner extraction
    ir = make_pf(world, world.start, ("ir",), np.random.default_rng(0)).models["ir"]
    readings = [scan.get("ir") for _, scan in steps]
    corner_times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for reading in readings:
            ir.corners(reading)
        corner_times.append((time.perf_counter() - t0) / len(readings))
    t_corners = float(np.median(corner_times))
    r42 = t[10_000] / t[100]
    r54 = t[100_000] / t[10_000]
    return {
        "sensors": "ir,joist,light,compass (+ gyro, encoder in the prediction)",
        "steps_replayed": len(steps),
        "rounds": rounds,
        "step_seconds": {str(n): med[n] for n in COUNTS},
        "step_seconds_best": {str(n): best[n] for n in COUNTS},
        "steps_per_second_100": float(1.0 / np.median(t100)),
        "steps_per_second_100_best": float(1.0 / t100.min()),
        "steps_per_second_100_cpu_time": float(1.0 / np.median(cpu100)),
        "numpy_call_seconds": call,
        "step_100_in_numpy_calls": float(np.median(cpu100)) / call,
        "steps_per_second_100_weighted_mean_estimate": 1.0 / t_mean,
        "steps_per_second_100_without_ir": 1.0 / t_no_ir,
        "ir_corner_extraction_seconds": t_corners,
        "share_of_100_particle_step_in_corner_extraction": t_corners / float(np.median(t100)),
        "ratio_1e4_over_1e2": float(np.median(r42)),
        "ratio_1e5_over_1e4": float(np.median(r54)),
        "ratio_1e4_over_1e2_of_medians": med[10_000] / med[100],
        "ratio_1e5_over_1e4_of_medians": med[100_000] / med[10_000],
        "goals": {"ratio_1e4_over_1e2_below": 20.0, "ratio_1e5_over_1e4_at_most": 12.0, "steps_per_second_100_above": 1000.0},
    }
