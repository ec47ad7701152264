"""The magnetic anomaly over the floor of a room (for the downward magnetometer).

Indoors the Earth's field (about 54 µT in Waterloo, inclined 70° down,
thesis §2.2.1) is bent by steel: rebar and pipes under the floor, the legs of
furniture. Each piece is magnetized by the Earth's field and acts, seen from
a few inches above the floor, like a small vertical magnetic dipole buried
at some depth. A downward (z-axis) magnetometer minus the Earth's share,
``m_I = m_z - sin(W_I) W_F`` (thesis eq. 2.4, §2.2.2 "Ambient Magnetic
Fields"), then reads the *anomaly*: a smooth, fixed function of the
position, in microtesla, that does not depend on the heading.

The vertical field of a vertical dipole ``D`` inches below the sensor, at a
horizontal distance ``r``, is proportional to ``(2 D^2 - r^2) / (r^2 +
D^2)^(5/2)``: a peak right above it, zero at ``r = sqrt(2) D``, a shallow
ring of the opposite sign beyond, and a fall-off like ``r^-3``. Written with
the peak value ``A`` (µT),

    b(r) = A D^3 (2 D^2 - r^2) / (2 (r^2 + D^2)^(5/2)),   b(0) = A.

A room's field is the sum over its sources. :func:`field_for` places them
deterministically from the map's name (SHA-256 of the name seeds the draw),
so every run, process and machine sees the same field for ``default``,
``tight``, ``rotated`` or a map file, and the three built-in rooms get
different fields.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from msslam_teach import checks

SIGMA = 1.0
"""The magnetometer's noise, µT (a low-cost MEMS part after calibration; the
simulator and the models read ``noise.magnetic_sigma`` where a noise
setting has one)."""

SOURCES = 14
"""Shallow dipoles per room (plus a quarter as many deep, broad ones): enough
for several distinct bumps, few enough that much of the floor reads alike
(the ambiguity a scalar sensor lives with)."""


@dataclass(frozen=True, eq=False)
class MagneticField:
    """A sum of buried vertical dipoles: the anomaly ``b(x, y)`` in µT.

    Parameters
    ----------
    centres : (K, 2) array
        Where each source lies under the floor, inches.
    peaks : (K,) array
        Each source's anomaly right above it, µT (negative: magnetized the other way).
    depths : (K,) array
        Each source's depth below the sensor, inches (> 0).
    name : str
        The map the field belongs to.
    """

    centres: np.ndarray
    peaks: np.ndarray
    depths: np.ndarray
    name: str = ""

    def __post_init__(self):
        c = np.asarray(self.centres, dtype=float).reshape(-1, 2)
        a = np.asarray(self.peaks, dtype=float).reshape(-1)
        d = np.asarray(self.depths, dtype=float).reshape(-1)
        if not (len(c) == len(a) == len(d)):
            raise ValueError(f"magnetic field: {len(c)} centres, {len(a)} peaks and {len(d)} depths must match")
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(a)) and np.all(np.isfinite(d))) or np.any(d <= 0):
            raise ValueError("magnetic field: centres and peaks must be finite and depths finite and > 0 in")
        for key, v in (("centres", c), ("peaks", a), ("depths", d)):
            v.setflags(write=False)
            object.__setattr__(self, key, v)

    def value(self, x, y) -> np.ndarray:
        """The anomaly at points ``(x, y)`` (broadcast), µT."""
        x = np.asarray(x, dtype=float)[..., None]
        y = np.asarray(y, dtype=float)[..., None]
        r2 = (x - self.centres[:, 0]) ** 2 + (y - self.centres[:, 1]) ** 2
        d2 = self.depths**2
        b = self.peaks * self.depths**3 * (2.0 * d2 - r2) / (2.0 * (r2 + d2) ** 2.5)
        return b.sum(axis=-1)

    def on_grid(self, grid) -> np.ndarray:
        """The anomaly at the cell centres of a 2-D ``GridSpec``, ``(ny, nx)``."""
        gy, gx = np.meshgrid(grid.ys, grid.xs, indexing="ij")
        return self.value(gx, gy)


def _seed(name: str) -> int:
    return int.from_bytes(hashlib.sha256(f"magnetic-field:{name}".encode()).digest()[:8], "little")


@lru_cache(maxsize=32)
def _field(name: str, width: float, height: float, sources: int) -> MagneticField:
    rng = np.random.default_rng(_seed(name))
    centres = rng.uniform([5.0, 5.0], [width - 5.0, height - 5.0], size=(sources, 2))
    sign = np.where(rng.uniform(size=sources) < 0.75, 1.0, -1.0)  # most steel is magnetized along the Earth's field
    peaks = sign * rng.uniform(8.0, 30.0, size=sources)
    depths = rng.uniform(4.0, 9.0, size=sources)
    # a few deep, broad sources (the building's frame, a duct run) give the floor a gentle background
    deep = max(1, sources // 4)
    centres = np.vstack([centres, rng.uniform([0.0, 0.0], [width, height], size=(deep, 2))])
    peaks = np.concatenate([peaks, rng.choice([-1.0, 1.0], deep) * rng.uniform(3.0, 8.0, size=deep)])
    depths = np.concatenate([depths, rng.uniform(15.0, 30.0, size=deep)])
    return MagneticField(centres, peaks, depths, name=name)


def field_for(world, sources: int = SOURCES) -> MagneticField:
    """The room's anomaly field, the same every time for the same map name and size."""
    checks.whole("sources", sources, low=1)
    return _field(str(world.name), float(world.width), float(world.height), int(sources))


def magnetic_reading(pose, world, sigma: float, rng: np.random.Generator) -> float:
    """The simulated downward magnetometer at the true ``pose``: the anomaly plus N(0, sigma²) µT."""
    draw = rng.normal(0.0, 1.0)
    return float(field_for(world).value(pose[0], pose[1]) + sigma * draw)
