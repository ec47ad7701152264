"""Ray casting and simulation speed (issue: foundation)."""

from __future__ import annotations

import numpy as np

from msslam_teach.bench import timeit
from msslam_teach.experiments.baselines import DeadReckoning
from msslam_teach.experiments.runner import run as run_method
from msslam_teach.sim.robot import Simulator
from msslam_teach.simconfig import NoiseConfig, SimConfig
from msslam_teach.world.builtin import builtin_map
from msslam_teach.world.geometry import ray_cast


def run(quick: bool = False) -> dict:
    world = builtin_map("default")
    noise = NoiseConfig()
    angles = noise.beam_angles()
    pose = np.array([30.0, 50.0, 0.3])
    repeat = 3 if quick else 7
    number = 20 if quick else 200
    t_scan = timeit(lambda: ray_cast(pose[:2], pose[2] + angles, world.walls, noise.ir_max_range), repeat=repeat, number=number)

    def simulate():
        sim = Simulator(world, SimConfig(), seed=0)
        run_method(DeadReckoning(world.start), sim)

    t_sim = timeit(simulate, repeat=repeat, number=1 if quick else 3)
    steps = len(Simulator(world).planned_controls())
    return {
        "beams_per_scan": int(angles.size),
        "walls": int(len(world.walls)),
        "scan_seconds": t_scan,
        "scans_per_second": 1.0 / t_scan,
        "ray_casts_per_second": angles.size / t_scan,
        "route_steps": steps,
        "route_simulation_seconds": t_sim,
    }
