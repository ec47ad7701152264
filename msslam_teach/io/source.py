"""The RobotSource contract (thesis §3.1.1).

Every source of robot data — the simulator, a log replay, a serial robot in
the lab — offers the same three operations. The argument is the request; the
return value is what actually happened, so an algorithm always works with
the real motion, never the wish.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from msslam_teach.io.types import Scan


class RobotSource(ABC):
    """Drive, turn and scan; return what really happened."""

    @abstractmethod
    def drive(self, distance: float) -> float:
        """Drive ``distance`` inches straight ahead; return the distance measured."""

    @abstractmethod
    def turn(self, angle: float) -> float:
        """Turn in place by ``angle`` radians (counter-clockwise); return the turn measured."""

    @abstractmethod
    def scan(self) -> Scan:
        """Read every active sensor once."""

    def true_pose(self) -> np.ndarray | None:
        """The ground-truth pose ``[x, y, theta]`` if the source knows it (a simulator or a log of one)."""
        return None

    def planned_controls(self) -> list[tuple[float, float]] | None:
        """The (turn, drive) requests this source expects to be given, if it has a plan."""
        return None

    def close(self) -> None:  # noqa: B027 (optional to override: most sources hold nothing)
        """Release whatever the source holds (files, ports)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
