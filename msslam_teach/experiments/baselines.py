"""Dead reckoning: integrate the reported motion and ignore every sensor.

The floor under every other method: the row "no sensors" of thesis Table 6.1
is this error, spread over particles.
"""

from __future__ import annotations

import numpy as np

from msslam_teach.io.types import Control, Scan
from msslam_teach.world.geometry import wrap_angle


class DeadReckoning:
    """Pose from the controls alone (turn, then drive), from a known start.

    Parameters
    ----------
    start : (3,) array
        The start pose ``[x, y, theta]``.
    """

    def __init__(self, start, recorder=None):
        self._pose = np.array(start, dtype=float)
        self.recorder = recorder

    def step(self, control: Control, scan: Scan) -> None:
        th = float(wrap_angle(self._pose[2] + control.turn))
        self._pose = np.array([self._pose[0] + control.drive * np.cos(th), self._pose[1] + control.drive * np.sin(th), th])
        if self.recorder is not None:
            self.recorder.add("estimate", self._pose.copy())

    def estimate(self) -> np.ndarray:
        return self._pose.copy()


def make_deadreckoning(world, start, sensors=(), rng=None, recorder=None, **options):
    """Factory for the method registry (``--method deadreckoning``)."""
    if options:
        raise ValueError(f"deadreckoning takes no options, got {', '.join(sorted(options))}")
    return DeadReckoning(start, recorder=recorder)
