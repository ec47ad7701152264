"""The downward magnetometer: one scalar, the floor's magnetic anomaly (µT).

Two models, one registered sensor (``magnetic``). :class:`MagneticModel`
knows the field (grid and particle-filter localization): a reading ``z`` is
the anomaly ``b(x, y)`` plus Gaussian noise, so ``w = floor + (1 - floor)
exp(-(z - b)^2 / (2 sigma^2))``, the same at every heading.
:class:`LearnedMagneticMap` does not (FastSLAM): every particle keeps its
own coarse grid of cells, each with the count, running mean and sum of
squared deviations (Welford) of the readings taken there *at that particle's
pose*. A reading is scored by the cell's predictive normal density divided
by the density a never-read cell would give it (the prior N(0, prior^2) of
the whole floor), so a never-read cell has no opinion (NaN) and NaN means
exactly "as likely as before": fusion leaves the weight as it is.
"""

from __future__ import annotations

import numpy as np

from msslam_teach.sensing.base import SensorModel, check_poses, finite_number
from msslam_teach.sensing.registry import register_sensor
from msslam_teach.world.magnetic_field import SIGMA, field_for, magnetic_reading


class MagneticModel(SensorModel):
    """Known field: ``floor + (1 - floor) exp(-(z - b(x, y))^2 / (2 sigma^2))``, sigma in µT."""

    sensor, needs_heading = "magnetic", False

    def __init__(self, world, sigma: float = SIGMA, floor: float = 1e-3):
        self.world, self.field, self.sigma, self.floor = world, field_for(world), finite_number(sigma, "magnetic sigma"), finite_number(floor, "magnetic floor")

    @classmethod
    def from_world(cls, world, noise=None, **options):
        return cls(world, **{"sigma": getattr(noise, "magnetic_sigma", SIGMA), **options})

    def weight(self, reading, poses):
        self._check_reading(reading)
        z, p = finite_number(reading.data, "magnetic reading"), check_poses(poses)
        return self.floor + (1 - self.floor) * np.exp(-0.5 * ((z - self.field.value(p[:, 0], p[:, 1])) / self.sigma) ** 2)


class LearnedMagneticMap(SensorModel):
    """FastSLAM's field maps, one per particle: cells of ``cell`` in, each a running mean and variance."""

    sensor, needs_heading = "magnetic", False

    def __init__(self, world, particles: int, sigma: float = SIGMA, cell: float = 5.0, prior: float = 6.0, spread: float = 3.0):
        # s0: a new reading's variance before the cell has any, the noise plus the field's spread within a cell
        self.world, self.cell, self.prior, self.s0 = world, float(cell), float(prior), float(sigma) ** 2 + float(spread) ** 2
        self.nx, self.ny = int(np.ceil(world.width / cell)), int(np.ceil(world.height / cell))
        self.n, self.mean, self.m2 = (np.zeros((int(particles), self.nx * self.ny)) for _ in range(3))

    def cells(self, poses):
        p = check_poses(poses)
        if len(p) != len(self.n):
            raise ValueError(f"a learned magnetic map weighs its {len(self.n)} particles' poses, got {len(p)} poses")
        ix, iy = np.floor(p[:, :2] / self.cell).astype(int).T
        return np.arange(len(p)), np.clip(iy, 0, self.ny - 1) * self.nx + np.clip(ix, 0, self.nx - 1)

    def log_weight(self, reading, poses):
        self._check_reading(reading)
        z, (rows, c) = finite_number(reading.data, "magnetic reading"), self.cells(poses)
        n, mu = self.n[rows, c], self.mean[rows, c]
        var = (self.m2[rows, c] + self.s0) / (n + 1) * (1 + 1 / np.maximum(n, 1))  # as if one more reading had spread s0
        # log of N(z; mu, var) / N(z; 0, prior^2): a never-read cell (NaN) scores as the prior would
        return np.where(n > 0, -0.5 * ((z - mu) ** 2 / var - z**2 / self.prior**2 + np.log(var / self.prior**2)), np.nan)

    def update(self, reading, poses):
        z, (rows, c) = finite_number(reading.data, "magnetic reading"), self.cells(poses)
        self.n[rows, c] += 1
        delta = z - self.mean[rows, c]
        self.mean[rows, c] += delta / self.n[rows, c]
        self.m2[rows, c] += delta * (z - self.mean[rows, c])

    def resample(self, index):
        self.n, self.mean, self.m2 = self.n[index], self.mean[index], self.m2[index]

    def field(self, particle: int = 0) -> np.ndarray:
        """One particle's learned map, ``(ny, nx)`` µT, NaN where it never read."""
        return np.where(self.n[particle] > 0, self.mean[particle], np.nan).reshape(self.ny, self.nx)


def _slam(world, particles, options):
    return LearnedMagneticMap(world, particles, **{"sigma": getattr(options.get("noise"), "magnetic_sigma", SIGMA), **dict(options.get("magnetic") or {})})


def _simulate(pose, world, noise, rng):
    return magnetic_reading(pose, world, getattr(noise, "magnetic_sigma", SIGMA), rng)


register_sensor("magnetic", model=MagneticModel, simulate=_simulate, slam=_slam)
