"""Simulated runs for EKF localization (book chapter *Gaussian filters*).

The filter (:mod:`msslam_teach.localization.kalman`) reads a
:class:`~msslam_teach.localization.kalman.LandmarkRuns`, whatever made it;
this module makes one by driving the simulator (:mod:`msslam_teach.sim`)
along a map's route and reading range and bearing to known landmarks, so
the filter does not depend on the simulator.
"""

from __future__ import annotations

import numpy as np

from msslam_teach import checks
from msslam_teach.localization.kalman import LandmarkRuns, corner_landmarks, landmark_visibility, range_bearing
from msslam_teach.sim.robot import Simulator
from msslam_teach.simconfig import NoiseConfig, SimConfig
from msslam_teach.world.builtin import load_map
from msslam_teach.world.geometry import wrap_angle


def simulate_landmark_runs(
    world="default",
    landmarks=None,
    runs: int = 20,
    seed: int = 0,
    noise=None,
    range_sigma: float = 1.5,
    bearing_sigma: float = 0.04,
    max_range: float = 100.0,
    fov: float = np.pi,
    initial_sigma=(2.0, 2.0, 0.05),
) -> LandmarkRuns:
    """Drive the map's route ``runs`` times and read range and bearing to known landmarks.

    The odometry comes from the simulator (:class:`msslam_teach.sim.robot.Simulator`,
    seeds ``seed .. seed + runs - 1``, thesis §3.3.1 noise by default): the
    robot follows its route exactly and the gyro and encoder report it with
    their errors. After each step every landmark in view
    (:func:`landmark_visibility`) is read with ``N(0, range_sigma²)`` and
    ``N(0, bearing_sigma²)`` noise, from a stream of its own per run.

    Parameters
    ----------
    world : str or WorldMap
    landmarks : (L, 2) array, optional
        The map's corners (:func:`corner_landmarks`) by default.
    runs, seed : int
    noise : NoiseConfig, optional
    range_sigma, bearing_sigma : float
    max_range, fov : float
    initial_sigma : (3,) sequence
        The spread of the filter's initial belief around the true start.

    Returns
    -------
    LandmarkRuns
    """
    world = load_map(world)
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise ValueError(f"runs must be a whole number >= 1, got {runs!r}")
    checks.positive("range_sigma", range_sigma)
    checks.positive("bearing_sigma", bearing_sigma)
    marks = corner_landmarks(world) if landmarks is None else np.asarray(landmarks, dtype=float).reshape(-1, 2)
    noise = noise or NoiseConfig()
    config = SimConfig(sensors=("gyro", "encoder"), noise=noise)
    cov0 = np.diag(np.asarray(initial_sigma, dtype=float) ** 2)
    truths, turns, drives, zs, starts = [], [], [], [], []
    for k in range(int(runs)):
        sim = Simulator(world, config, seed=int(seed) + k)
        plan = sim.planned_controls()
        poses = [sim.true_pose()]
        tk, dk = [], []
        for turn, drive in plan:
            tk.append(sim.turn(turn))
            dk.append(sim.drive(drive))
            poses.append(sim.true_pose())
        truths.append(poses)
        turns.append(tk)
        drives.append(dk)
        rng = np.random.default_rng([int(seed) + k, 2024])
        zs.append(rng.standard_normal((len(plan), len(marks), 2)))
        starts.append(poses[0] + np.sqrt(np.diag(cov0)) * rng.standard_normal(3))
    truth = np.asarray(truths)
    z_true, _ = range_bearing(truth[:, 1:], marks)
    eps = np.asarray(zs)
    z = z_true + eps * np.array([range_sigma, bearing_sigma])
    z[..., 1] = wrap_angle(z[..., 1])
    seen = landmark_visibility(truth[:, 1:], marks, world.walls, max_range=max_range, fov=fov)
    start_estimate = np.asarray(starts)
    start_estimate[:, 2] = wrap_angle(start_estimate[:, 2])
    return LandmarkRuns(marks, truth, np.asarray(turns), np.asarray(drives), z, seen, start_estimate, cov0, float(range_sigma), float(bearing_sigma), noise)
