"""The data that flows from a robot to an algorithm (thesis §3.1.1–3.1.2).

A step is a :class:`Control` (what the robot reports it did) and a
:class:`Scan` (a tuple of :class:`Reading`). A sensor that is off, failed or
out of range simply has no reading in the scan.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

SENSORS = ("ir", "joist", "light", "compass", "gyro", "encoder")
"""Every sensor the simulator knows. ``gyro`` and ``encoder`` report through
:class:`Control`; the others report readings in the :class:`Scan`."""

SCAN_SENSORS = ("ir", "joist", "light", "compass")


@dataclass(frozen=True)
class RangeScan:
    """One sweep of the IR range scanner.

    Parameters
    ----------
    angles : (B,) array
        Beam directions relative to the robot's heading, radians.
    ranges : (B,) array
        Measured distances, inches; ``inf`` where the beam saw nothing
        within ``max_range``.
    max_range : float
        The scanner's maximum range, inches.
    """

    angles: np.ndarray
    ranges: np.ndarray
    max_range: float

    def __post_init__(self):
        angles = np.asarray(self.angles, dtype=float)
        ranges = np.asarray(self.ranges, dtype=float)
        if angles.shape != ranges.shape or angles.ndim != 1:
            raise ValueError(f"IR scan: angles {angles.shape} and ranges {ranges.shape} must be 1-D arrays of one length")
        object.__setattr__(self, "angles", angles)
        object.__setattr__(self, "ranges", ranges)

    def __eq__(self, other):
        return (
            isinstance(other, RangeScan)
            and self.max_range == other.max_range
            and np.array_equal(self.angles, other.angles)
            and np.array_equal(self.ranges, other.ranges)
        )

    __hash__ = None

    def endpoints(self, pose) -> np.ndarray:
        """World coordinates of the in-range beam end points from ``pose``."""
        x, y, th = pose
        ok = np.isfinite(self.ranges)
        a = th + self.angles[ok]
        r = self.ranges[ok]
        return np.column_stack([x + r * np.cos(a), y + r * np.sin(a)])


@dataclass(frozen=True)
class Reading:
    """One sensor reading: which sensor, when (s), and its data.

    ``data`` is a :class:`RangeScan` for ``ir``; a float for ``joist`` (1 over
    a joist, 0 not, plus noise when configured), ``light`` (bearing of the
    beacon relative to the heading, rad) and ``compass`` (absolute heading,
    rad).
    """

    sensor: str
    t: float
    data: Any


class Scan(tuple):
    """A tuple of :class:`Reading`, with lookup by sensor name."""

    def get(self, sensor: str):
        """The first reading of ``sensor``, or ``None`` if the scan has none."""
        for reading in self:
            if reading.sensor == sensor:
                return reading
        return None

    def sensors(self) -> tuple:
        return tuple(r.sensor for r in self)


@dataclass(frozen=True)
class Control:
    """What the robot reports it did in one step.

    Parameters
    ----------
    turn : float
        Turn measured by the gyro (rad); the requested turn if no gyro.
    drive : float
        Distance measured by the wheel encoder (in); the request if no encoder.
    turn_requested, drive_requested : float
        What was asked for.
    """

    turn: float
    drive: float
    turn_requested: float = 0.0
    drive_requested: float = 0.0
