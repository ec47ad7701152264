"""A simulated 360° light-intensity scan (thesis App. A.1, Fig. A.2).

The thesis' robot turns a light-to-frequency sensor (a TSL235) on a servo
through a full circle and records the intensity at each angle. Here a room
holds one or two light sources (a lamp, a window); the sensor has a
cosine-power angular response, each source falls off with the square of its
distance, walls add a little diffuse light, and the reading gets Gaussian
noise. What matters for App. A is only that the scan is a fixed function of
the *world* bearing, so turning the robot shifts the scan circularly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from msslam_teach import checks, seeds
from msslam_teach.world.geometry import ray_cast


@dataclass(frozen=True)
class LightSource:
    """A light source: position (in) and power (intensity units × in²)."""

    x: float
    y: float
    power: float = 1000.0

    def __post_init__(self):
        checks.number("light source x", self.x)
        checks.number("light source y", self.y)
        checks.positive("light source power", self.power)


@dataclass(frozen=True)
class LightScanConfig:
    """How the scanning light sensor sees (App. A.1).

    Parameters
    ----------
    samples : int
        Readings per full turn of the servo (thesis: 360, one per degree).
    sharpness : float
        Exponent ``k`` of the sensor's angular response ``cos(φ)^k`` inside
        ±90° (larger = narrower field of view); 8 gives about ±25° half width.
    ambient : float
        Light from every direction (diffuse reflections), intensity units.
    noise_sigma : float
        Gaussian noise on each reading, intensity units (>= 0).
    reflectance : float
        How much of the light falling on a wall it scatters back towards
        the sensor (>= 0); only used when the room's walls are given.
    """

    samples: int = 360
    sharpness: float = 8.0
    ambient: float = 0.5
    noise_sigma: float = 0.05
    reflectance: float = 0.5

    def __post_init__(self):
        checks.whole("samples (readings per turn)", self.samples, low=8)
        for name in ("sharpness", "ambient", "noise_sigma", "reflectance"):
            checks.non_negative(f"light scan {name}", getattr(self, name))

    @property
    def angles(self) -> np.ndarray:
        """Sample directions relative to the heading, ``(samples,)`` rad, from 0 counter-clockwise."""
        return np.arange(self.samples) * (2.0 * np.pi / self.samples)


def default_sources(two: bool = True) -> tuple:
    """A lamp at the thesis beacon position (80, 80) and, if ``two``, a weaker window light low on the left wall."""
    lamp = LightSource(80.0, 80.0, 1500.0)
    return (lamp, LightSource(2.0, 30.0, 900.0)) if two else (lamp,)


def _direct(pose, directions, sources, sharpness, walls):
    """Light arriving straight from the sources, through the sensor's cos^k response."""
    total = np.zeros(directions.shape)
    for s in sources:
        dx, dy = s.x - pose[0], s.y - pose[1]
        dist2 = max(dx * dx + dy * dy, 1.0)
        if walls is not None:
            hit = ray_cast(np.asarray(pose[:2], dtype=float), [np.arctan2(dy, dx)], walls, max_range=np.sqrt(dist2) - 1e-6)
            if np.isfinite(hit[0]):
                continue
        c = np.cos(directions - np.arctan2(dy, dx))
        total = total + s.power / dist2 * np.clip(c, 0.0, None) ** sharpness
    return total


def _reflected(pose, directions, sources, config, walls, fine: int = 720):
    """Light the walls scatter back: each wall point seen along a direction
    glows in proportion to the light falling on it (``Σ power / d²``), seen
    through the sensor's angular response (a circular convolution)."""
    phi = np.arange(fine) * (2 * np.pi / fine)
    dist = ray_cast(np.asarray(pose[:2], dtype=float), phi, walls, max_range=np.inf)
    dist = np.where(np.isfinite(dist), dist, 0.0)
    px = pose[0] + dist * np.cos(phi)
    py = pose[1] + dist * np.sin(phi)
    glow = np.zeros(fine)
    for s in sources:
        glow += s.power / np.maximum((s.x - px) ** 2 + (s.y - py) ** 2, 1.0)
    kernel = np.clip(np.cos(phi), 0.0, None) ** config.sharpness
    kernel /= kernel.sum()
    seen = np.fft.ifft(np.fft.fft(glow) * np.fft.fft(kernel)).real * config.reflectance
    return np.interp(np.mod(directions, 2 * np.pi), np.r_[phi, 2 * np.pi], np.r_[seen, seen[0]])


def intensity(pose, directions, sources, config: LightScanConfig, walls=None) -> np.ndarray:
    """Noise-free intensity seen from ``pose`` looking along world ``directions``.

    The sum of three parts: ``ambient``; the sources themselves, each
    ``power / d²`` through the sensor's ``cos^k`` response; and, when the
    room's ``walls`` are given, the light the walls scatter back
    (``reflectance`` times the light falling on the wall point seen, which
    gives the scan texture all the way round, as in a real room).

    Parameters
    ----------
    pose : (3,) array
        ``[x, y, theta]`` (theta unused: ``directions`` are world angles).
    directions : (K,) array
        World-frame viewing directions, rad.
    sources : sequence of LightSource
    config : LightScanConfig
    walls : (W, 4) array, optional
        The room: hides sources behind walls and reflects light.

    Returns
    -------
    (K,) ndarray
    """
    directions = np.asarray(directions, dtype=float)
    pose = np.asarray(pose, dtype=float)
    total = config.ambient + _direct(pose, directions, sources, config.sharpness, walls)
    if walls is not None and config.reflectance > 0:
        total = total + _reflected(pose, directions, sources, config, walls)
    return total


def light_scan(pose, sources, config: LightScanConfig | None = None, rng: np.random.Generator | None = None, walls=None) -> np.ndarray:
    """One full 360° scan from ``pose``: intensity at ``config.angles`` relative to the heading.

    Parameters
    ----------
    pose : (3,) array
    sources : sequence of LightSource (one or two, or more)
    config : LightScanConfig, optional
    rng : numpy.random.Generator, optional
        The noise's stream when ``config.noise_sigma > 0`` (None: seed 0, the
        one default of :func:`msslam_teach.seeds.generator`; pass one generator to
        draw fresh noise call after call).
    walls : (W, 4) array, optional

    Returns
    -------
    (samples,) ndarray
        Sample ``k`` looks along ``theta + k * 2 pi / samples``.
    """
    config = config or LightScanConfig()
    if len(sources) == 0:
        raise ValueError("a light scan needs at least one light source")
    pose = np.asarray(pose, dtype=float)
    clean = intensity(pose, pose[2] + config.angles, sources, config, walls)
    if config.noise_sigma > 0:
        clean = clean + config.noise_sigma * seeds.generator(rng).standard_normal(clean.size)
    return clean


def light_reading(pose, sources, config: LightScanConfig | None = None, rng: np.random.Generator | None = None, walls=None) -> float:
    """One reading with the sensor pointing straight ahead (Alg. 10's ``SensorScan()``)."""
    config = config or LightScanConfig()
    pose = np.asarray(pose, dtype=float)
    value = float(intensity(pose, np.array([pose[2]]), sources, config, walls)[0])
    if config.noise_sigma > 0:
        value += config.noise_sigma * float(seeds.generator(rng).standard_normal())
    return value


__all__ = ["LightSource", "LightScanConfig", "default_sources", "intensity", "light_scan", "light_reading"]
