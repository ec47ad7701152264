"""The textbook FastSLAM 1.0 setting: point landmarks with known correspondences.

A robot drives a loop among a few point landmarks and measures range and
bearing to those within range, each tagged with its landmark's id — the
setting of thesis Alg. 2 ("FastSLAM 1.0 with known correspondences") and of
the usual textbook examples (100 particles, 8 landmarks, a few hundred
steps). It exercises the landmark filter without corner extraction, so the
benchmark measures the filter alone, and FastSLAM and EKF-SLAM can be run
on identical data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from msslam_teach import checks, seeds
from msslam_teach.io.types import Control, Reading, Scan
from msslam_teach.world.geometry import wrap_angle


@dataclass
class PointWorld:
    """A simulated run among point landmarks.

    Attributes
    ----------
    landmarks : (N, 2) array
    truth : (T, 3) array
        True pose after each step.
    controls : list of Control
        Measured (noisy) turn and distance of each step.
    scans : list of Scan
        Each a ``landmarks`` reading with ``(K, 3)`` rows ``[range, bearing, id]``.
    start : (3,) array
    """

    landmarks: np.ndarray
    truth: np.ndarray
    controls: list
    scans: list
    start: np.ndarray


def point_world(
    steps: int = 500,
    landmarks: int = 8,
    rng=None,
    radius: float = 30.0,
    step_length: float = 1.0,
    max_range: float = 40.0,
    encoder_sigma: float = 0.1,
    gyro_sigma: float = 0.01,
    range_sigma: float = 0.5,
    bearing_sigma: float = 0.02,
) -> PointWorld:
    """Simulate a circular drive among ``landmarks`` point landmarks.

    Parameters
    ----------
    steps : int
        Number of steps.
    landmarks : int
        Landmarks, placed on a ring of ``1.4 * radius`` around the loop's centre.
    rng : numpy.random.Generator or int
    radius : float
        Radius of the robot's loop (in).
    step_length : float
        Distance per step (in).
    max_range : float
        Landmarks farther than this are not observed (in).
    encoder_sigma, gyro_sigma : float
        Odometry noise per step (in, rad).
    range_sigma, bearing_sigma : float
        Measurement noise (in, rad).
    """
    checks.whole("steps", steps, low=1)
    checks.whole("landmarks", landmarks, low=1)
    rng = seeds.generator(rng)
    ang = np.arange(landmarks) * 2 * np.pi / landmarks + 0.3
    marks = np.column_stack([1.4 * radius * np.cos(ang), 1.4 * radius * np.sin(ang)])
    turn = step_length / radius
    pose = np.array([radius, 0.0, np.pi / 2])
    start = pose.copy()
    truth, controls, scans = [], [], []
    for t in range(int(steps)):
        pose = np.array([pose[0] + step_length * np.cos(pose[2] + turn), pose[1] + step_length * np.sin(pose[2] + turn), wrap_angle(pose[2] + turn)])
        controls.append(Control(turn + gyro_sigma * rng.standard_normal(), step_length + encoder_sigma * rng.standard_normal(), turn, step_length))
        d = marks - pose[:2]
        r = np.hypot(d[:, 0], d[:, 1])
        b = wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - pose[2])
        seen = r < max_range
        z = np.column_stack([r + range_sigma * rng.standard_normal(r.size), b + bearing_sigma * rng.standard_normal(r.size), np.arange(landmarks)])[seen]
        scans.append(Scan((Reading("landmarks", float(t), z),)))
        truth.append(pose.copy())
    return PointWorld(marks, np.asarray(truth), controls, scans, start)


def run_point_world(world: PointWorld, method: str = "fastslam", particles: int = 100, rng=None, steps: int | None = None):
    """Run FastSLAM 1.0 (known correspondences) or EKF-SLAM on a :class:`PointWorld`.

    Returns
    -------
    estimates : (T, 3) array
    filter : FastSLAM or EKFSLAM
    """
    from msslam_teach.localization.motion import MotionNoise

    motion = MotionNoise(encoder_sigma=0.1, gyro_sigma=0.01, step_length=1.0)
    if method == "fastslam":
        from msslam_teach.slam.fastslam import FastSLAM, FastSLAMConfig
        from msslam_teach.slam.landmarks import LandmarkConfig

        cfg = FastSLAMConfig(
            particles=particles,
            estimate="weighted_mean",
            motion=motion,
            landmarks=LandmarkConfig(association="known", range_sigma=0.5, bearing_sigma=0.02, capacity=8, max_range=1e9),
        )
        algo = FastSLAM(None, world.start, cfg, sensors=("landmarks",), rng=seeds.generator(rng))
    elif method == "ekf":
        from msslam_teach.slam.ekf_slam import EKFSLAM, EKFSLAMConfig

        algo = EKFSLAM(world.start, EKFSLAMConfig(motion=motion, association="known", range_sigma=0.5, bearing_sigma=0.02))
    else:
        raise ValueError(f"method must be fastslam or ekf, got {method!r}")
    n = len(world.controls) if steps is None else int(steps)
    est = np.empty((n, 3))
    for t in range(n):
        algo.step(world.controls[t], world.scans[t])
        est[t] = algo.estimate()
    return est, algo
