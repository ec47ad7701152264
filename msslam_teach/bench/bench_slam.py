"""Multi-sensor FastSLAM speed (issue: FastSLAM).

* ``thesis_run_seconds``: the thesis run — default map, 100 particles, IR +
  joist + light, the whole 64-step route, simulation included (goal: under
  2 s, so ``msslam-teach table 6.1 --seeds 20`` takes about a minute on 2
  cores).
* ``point_world_*``: the textbook FastSLAM 1.0 setting — 100 particles, 8
  point landmarks with known correspondences, 500 steps — and EKF-SLAM on
  the same data.
* ``step_ms_100`` / ``step_ms_1000`` and their ratio: the per-step cost at
  1,000 particles against 100 in the same setting (a loop over particles
  would cost 10x; the goal is well under that).
"""

from __future__ import annotations

import time

import numpy as np

from msslam_teach.bench import timeit


def _per_step(world, particles, steps):
    from msslam_teach.slam.point_world import run_point_world

    t0 = time.perf_counter()
    run_point_world(world, "fastslam", particles, steps=steps)
    return (time.perf_counter() - t0) / steps


def run(quick: bool = False) -> dict:
    from msslam_teach.experiments.simulate import simulate_run
    from msslam_teach.slam.point_world import point_world, run_point_world

    repeat = 2 if quick else 5
    t_thesis = timeit(lambda: simulate_run("default", ("ir", "joist", "light"), 0, "slam"), repeat=repeat)
    steps = 100 if quick else 500
    world = point_world(steps, 8, rng=0)
    t0 = time.perf_counter()
    est, _ = run_point_world(world, "fastslam", 100)
    t_fs = time.perf_counter() - t0
    rmse_fs = float(np.sqrt(np.mean(np.sum((est[:, :2] - world.truth[:, :2]) ** 2, axis=1))))
    t0 = time.perf_counter()
    est_e, _ = run_point_world(world, "ekf")
    t_ekf = time.perf_counter() - t0
    rmse_ekf = float(np.sqrt(np.mean(np.sum((est_e[:, :2] - world.truth[:, :2]) ** 2, axis=1))))
    # per-step cost, medians of alternating repetitions so load changes hit both alike
    n = 50 if quick else 150
    small, large = [], []
    for _ in range(repeat):
        small.append(_per_step(world, 100, n))
        large.append(_per_step(world, 1000, n))
    s100, s1000 = float(np.median(small)), float(np.median(large))
    return {
        "thesis_run_seconds": t_thesis,
        "thesis_run_steps": 64,
        "point_world_steps": steps,
        "point_world_landmarks": 8,
        "point_world_fastslam_seconds": t_fs,
        "point_world_fastslam_rmse": rmse_fs,
        "point_world_ekf_seconds": t_ekf,
        "point_world_ekf_rmse": rmse_ekf,
        "step_ms_100": 1e3 * s100,
        "step_ms_1000": 1e3 * s1000,
        "step_ratio_1000_over_100": s1000 / s100,
    }
