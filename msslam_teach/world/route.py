"""Turning a route of waypoints into 5-inch steps (thesis §3.3.1).

Each step is a turn followed by a straight drive. At a waypoint the robot
turns to face the next one; along a leg it drives in steps of the movement
interval (5 in), the last step of a leg taking whatever remains.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from msslam_teach.world.geometry import wrap_angle


@dataclass(frozen=True)
class RoutePlan:
    """The planned steps along a route.

    Attributes
    ----------
    turns, drives : (N,) arrays
        Requested turn (rad) and drive (in) of each step.
    poses : (N + 1, 3) array
        The pose before the first step and after each step, if every step
        is executed exactly.
    """

    turns: np.ndarray
    drives: np.ndarray
    poses: np.ndarray

    @property
    def steps(self) -> int:
        return len(self.turns)

    def controls(self) -> list[tuple[float, float]]:
        return list(zip(self.turns.tolist(), self.drives.tolist()))


def plan_route(route, start, step_length: float = 5.0) -> RoutePlan:
    """Plan the steps that follow ``route`` from the ``start`` pose.

    Parameters
    ----------
    route : (K, 2) array
        Waypoints, inches. The robot first drives from ``start`` to the first
        waypoint if they differ.
    start : (3,) array
        Start pose ``[x, y, theta]``.
    step_length : float
        Movement interval, inches (thesis §3.3.1: 5 in).

    Returns
    -------
    RoutePlan
    """
    if step_length <= 0:
        raise ValueError(f"step_length must be > 0 in, got {step_length!r}")
    pts = np.asarray(route, dtype=float)
    start = np.asarray(start, dtype=float)
    if np.hypot(*(pts[0] - start[:2])) > 1e-9:
        pts = np.vstack([start[:2], pts])
    heading = start[2]
    turns, drives, poses = [], [], [start.copy()]
    x, y = start[:2]
    for a, b in zip(pts[:-1], pts[1:]):
        leg = b - a
        length = float(np.hypot(*leg))
        if length < 1e-9:
            continue
        target = float(wrap_angle(np.arctan2(leg[1], leg[0])))
        n = int(np.ceil(length / step_length - 1e-9))
        pieces = np.full(n, step_length)
        pieces[-1] = length - step_length * (n - 1)
        turn = float(wrap_angle(target - heading))
        for i, d in enumerate(pieces):
            turns.append(turn if i == 0 else 0.0)
            drives.append(float(d))
            heading = target
            x, y = x + d * np.cos(heading), y + d * np.sin(heading)
            poses.append(np.array([x, y, heading]))
    return RoutePlan(np.asarray(turns), np.asarray(drives), np.asarray(poses))
