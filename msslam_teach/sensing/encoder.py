"""The wheel-encoder ring (thesis §5.2.1.1, Fig. 5.6).

A relative sensor: it knows only that the robot moved ``d`` inches from the
previous estimate, in an unknown direction. Its probability map is a ring of
radius ``d`` around that point:

    w(p) = floor + exp(-1/2 ((|p_xy - o| - d) / sigma)^2),
    sigma^2 = (encoder_sigma sqrt(d / 5))^2 + origin_sigma^2,

where ``origin_sigma`` is how uncertain the previous estimate is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from msslam_teach.io.types import Reading
from msslam_teach.sensing._config import fraction, positive
from msslam_teach.sensing.base import SensorModel, as_generator, check_count, check_poses, finite_number


@dataclass(frozen=True)
class EncoderConfig:
    """Settings of the encoder ring.

    Parameters
    ----------
    sigma : float
        Encoder error per 5-in interval, in (§3.3.1: 1.0).
    step_length : float
        The interval ``sigma`` refers to, in (5).
    floor : float
        Likelihood kept everywhere, in [0, 1).
    """

    sigma: float = 1.0
    step_length: float = 5.0
    floor: float = 0.0

    def __post_init__(self):
        positive("encoder.sigma", self.sigma)
        positive("encoder.step_length", self.step_length)
        fraction("encoder.floor", self.floor)


@dataclass(frozen=True)
class Travel:
    """An encoder reading for the ring: distance driven (in) from ``origin`` (x, y),
    and how uncertain that origin is (in)."""

    distance: float
    origin: tuple
    origin_sigma: float = 1.0


def encoder_reading(distance: float, origin, origin_sigma: float = 1.0, t: float = 0.0) -> Reading:
    """An ``encoder`` :class:`Reading` for :class:`EncoderRingModel`."""
    o = np.asarray(origin, dtype=float).reshape(-1)[:2]
    return Reading("encoder", float(t), Travel(float(distance), (float(o[0]), float(o[1])), float(origin_sigma)))


class EncoderRingModel(SensorModel):
    """A ring at the travelled distance around the previous estimate (§5.2.1.1)."""

    sensor = "encoder"
    needs_heading = False

    def __init__(self, world, config: EncoderConfig | None = None):
        self.world = world
        self.config = config or EncoderConfig()

    @classmethod
    def from_world(cls, world, noise=None, **overrides) -> EncoderRingModel:
        if noise is not None:
            overrides.setdefault("sigma", float(noise.encoder_sigma))
        return cls(world, EncoderConfig(**overrides))

    def travel(self, reading):
        """``(distance, origin (2,), sigma)`` of a checked reading."""
        self._check_reading(reading)
        d = reading.data
        if not isinstance(d, Travel):
            raise ValueError(f"an encoder reading for the ring must hold a Travel (see encoder_reading), got {type(d).__name__}")
        dist = finite_number(d.distance, "encoder distance")
        if dist < 0:
            raise ValueError(f"encoder distance must be >= 0 in, got {dist!r}")
        ox = finite_number(d.origin[0], "encoder origin x")
        oy = finite_number(d.origin[1], "encoder origin y")
        osig = finite_number(d.origin_sigma, "encoder origin_sigma")
        if osig < 0:
            raise ValueError(f"encoder origin_sigma must be >= 0 in, got {osig!r}")
        cfg = self.config
        sigma = float(np.hypot(cfg.sigma * np.sqrt(dist / cfg.step_length), osig))
        sigma = max(sigma, 1e-3)
        return dist, np.array([ox, oy]), sigma

    def weight(self, reading, poses) -> np.ndarray:
        """The ring at each pose, ``(P,)``."""
        dist, o, sigma = self.travel(reading)
        poses = check_poses(poses)
        r = np.hypot(poses[:, 0] - o[0], poses[:, 1] - o[1])
        return self.config.floor + np.exp(-0.5 * ((r - dist) / sigma) ** 2)

    def candidates(self, reading, n, rng, heading=None) -> np.ndarray:
        """Poses on the ring: uniform direction, Gaussian radius."""
        n = check_count(n)
        rng = as_generator(rng)
        dist, o, sigma = self.travel(reading)
        a = rng.uniform(-np.pi, np.pi, n)
        r = np.abs(dist + rng.normal(0.0, sigma, n))
        th = rng.uniform(-np.pi, np.pi, n) if heading is None else np.full(n, finite_number(heading, "heading"))
        return np.column_stack([o[0] + r * np.cos(a), o[1] + r * np.sin(a), th])
