"""Heading likelihoods: the compass and the gyro (for the 3-D grid).

Neither says anything about position; on a 2-D grid (heading known) their
map is NaN — no opinion — and the fusion skips them. On a 3-D grid, and for
particles, they score the heading:

* compass: ``w = floor + exp(-1/2 (wrap(z - theta) / sigma)^2)``, ``z`` the
  absolute heading read;
* gyro: the same around ``previous + turn``, the heading the previous
  estimate and the measured turn predict (a relative sensor, §5.1.2.2).
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass

import numpy as np

from msslam_teach.io.types import Reading
from msslam_teach.sensing._config import bearing, fraction, positive
from msslam_teach.sensing.base import GridSpec, SensorModel, as_generator, check_count, check_grid, check_poses, finite_number
from msslam_teach.world.geometry import wrap_angle


@dataclass(frozen=True)
class HeadingConfig:
    """Settings of a heading likelihood.

    Parameters
    ----------
    sigma : float
        Heading noise, rad.
    floor : float
        Likelihood kept everywhere, in [0, 1).
    """

    sigma: float = 0.05
    floor: float = 0.01

    def __post_init__(self):
        positive("heading.sigma", self.sigma)
        fraction("heading.floor", self.floor)


@dataclass(frozen=True)
class HeadingChange:
    """What the gyro tells a heading model: the previous heading and the turn since, rad."""

    previous: float
    turn: float


def gyro_reading(previous: float, turn: float, t: float = 0.0) -> Reading:
    """A ``gyro`` :class:`Reading` for :class:`GyroHeadingModel`."""
    return Reading("gyro", float(t), HeadingChange(float(previous), float(turn)))


class _HeadingModel(SensorModel):
    needs_heading = False
    informs_position = False  # a heading says nothing about x, y

    def __init__(self, world, config: HeadingConfig | None = None):
        self.world = world
        self.config = config or HeadingConfig()

    @abstractmethod
    def predicted_heading(self, reading) -> float:
        """The heading (rad) the reading says the robot has."""

    def weight(self, reading, poses) -> np.ndarray:
        """Heading likelihood at each pose, ``(P,)``."""
        mu = self.predicted_heading(reading)
        poses = check_poses(poses)
        err = wrap_angle(poses[:, 2] - mu)
        return self.config.floor + np.exp(-0.5 * (err / self.config.sigma) ** 2)

    def likelihood_grid(self, reading, grid: GridSpec, heading=None) -> np.ndarray:
        """NaN on a 2-D grid (no opinion on position); on a 3-D grid the
        heading likelihood of each bin, broadcast over the cells."""
        grid = check_grid(grid)
        mu = self.predicted_heading(reading)
        if grid.n_theta == 0:
            return np.full(grid.shape, np.nan)
        err = wrap_angle(grid.thetas - mu)
        w = self.config.floor + np.exp(-0.5 * (err / self.config.sigma) ** 2)
        return np.broadcast_to(w[:, None, None], grid.shape)

    def candidates(self, reading, n, rng, heading=None) -> np.ndarray:
        """Uniform positions in the room, headings drawn around the predicted one."""
        n = check_count(n)
        rng = as_generator(rng)
        mu = self.predicted_heading(reading)
        th = wrap_angle(mu + rng.normal(0.0, self.config.sigma, n))
        return np.column_stack([rng.uniform(0, self.world.width, n), rng.uniform(0, self.world.height, n), th])


class CompassModel(_HeadingModel):
    """Likelihood of an absolute heading reading (rad, in [-pi, pi])."""

    sensor = "compass"

    @classmethod
    def from_world(cls, world, noise=None, **overrides) -> CompassModel:
        if noise is not None:
            overrides.setdefault("sigma", float(noise.compass_sigma))
        return cls(world, HeadingConfig(**overrides))

    def predicted_heading(self, reading) -> float:
        self._check_reading(reading)
        return bearing(reading.data, "compass heading")


class GyroHeadingModel(_HeadingModel):
    """Heading likelihood around ``previous + turn`` (reading data a :class:`HeadingChange`)."""

    sensor = "gyro"

    @classmethod
    def from_world(cls, world, noise=None, **overrides) -> GyroHeadingModel:
        if noise is not None:
            overrides.setdefault("sigma", float(noise.gyro_sigma))
        return cls(world, HeadingConfig(**overrides))

    def predicted_heading(self, reading) -> float:
        self._check_reading(reading)
        d = reading.data
        if not isinstance(d, HeadingChange):
            raise ValueError(f"a gyro reading for the heading model must hold a HeadingChange, got {type(d).__name__}")
        prev = finite_number(d.previous, "gyro previous heading")
        turn = finite_number(d.turn, "gyro turn")
        return float(wrap_angle(prev + turn))
