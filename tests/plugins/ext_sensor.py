"""A sensor from outside the package, for the sensor-contract tests: a position fix.

An absolute (x, y) fix, as an ultrasonic or radio beacon system gives one,
with Gaussian noise of ``SIGMA`` inches and an optional bias ``EXT_FIX_BIAS``
(inches east, from the environment) so that a test can see the fix pull the
estimate. Every call of :meth:`PositionFix.weight` is counted; with
``EXT_FIX_COUNT_FILE`` set, the count is written there when the process
ends, so a test can check from outside that a command really weighed the
readings.

It knows the package only through its public sensor contract
(:class:`~msslam_teach.sensing.SensorModel`, :func:`~msslam_teach.sensing.register_sensor`).
"""

import atexit
import json
import os

import numpy as np

from msslam_teach.sensing import SensorModel, check_poses, register_sensor

NAME = "ext_fix"
SIGMA = 2.0
FLOOR = 1e-3
CALLS = {"weight": 0, "poses": 0}


class PositionFix(SensorModel):
    """``w = floor + (1 - floor) exp(-|p_xy - z|^2 / (2 sigma^2))``; the same at every heading."""

    sensor = NAME
    needs_heading = False

    def __init__(self, world, sigma: float = SIGMA):
        self.world, self.sigma = world, float(sigma)

    def weight(self, reading, poses):
        self._check_reading(reading)
        p = check_poses(poses)
        zx, zy = (float(v) for v in reading.data)
        CALLS["weight"] += 1
        CALLS["poses"] += len(p)
        d2 = (p[:, 0] - zx) ** 2 + (p[:, 1] - zy) ** 2
        return FLOOR + (1.0 - FLOOR) * np.exp(-0.5 * d2 / self.sigma**2)


def simulate(pose, world, noise, rng):
    """The fix at the true pose: ``(x + bias + e_x, y + e_y)``."""
    bias = float(os.environ.get("EXT_FIX_BIAS", "0"))
    e = rng.normal(0.0, SIGMA, 2)
    return (float(pose[0] + bias + e[0]), float(pose[1] + e[1]))


def _write_count():
    path = os.environ.get("EXT_FIX_COUNT_FILE")
    if path:
        with open(path, "w") as f:
            json.dump(CALLS, f)


atexit.register(_write_count)
register_sensor(NAME, model=PositionFix, simulate=simulate)
