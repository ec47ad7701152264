"""Simulated sensors (thesis §3.3.2), each a pure function of the true pose.

Each function takes the true pose, the world, the noise settings and a
``numpy.random.Generator`` and returns the sensor's data, or ``None`` when the
sensor has nothing to report (the beacon out of range). They are the
``simulate`` role of the built-in sensors in the sensor registry
(:func:`~msslam_teach.sensing.registry.register_sensor`); a sensor from
outside registers its own, and the simulator draws it from
:func:`sensor_stream`.
"""

from __future__ import annotations

import zlib

import numpy as np

from msslam_teach import seeds
from msslam_teach.io.types import RangeScan
from msslam_teach.sensing.registry import _mark_builtin, get_sensor, register_sensor, sensor_names
from msslam_teach.simconfig import NoiseConfig
from msslam_teach.world.geometry import ray_cast, wrap_angle
from msslam_teach.world.maps import WorldMap


def ir_scan(pose, world: WorldMap, noise: NoiseConfig, rng: np.random.Generator) -> RangeScan:
    """An IR range scan: ray cast every beam, add Gaussian noise (σ = ``ir_sigma``).

    Beams that hit nothing within ``ir_max_range`` are ``inf`` (out of
    range), never clipped to the maximum.
    """
    angles = noise.beam_angles()
    true = ray_cast(pose[:2], pose[2] + angles, world.walls, max_range=noise.ir_max_range)
    draws = rng.normal(0.0, noise.ir_sigma, size=angles.size)
    ranges = np.where(np.isfinite(true), np.maximum(true + draws, 0.0), np.inf)
    return RangeScan(angles=angles, ranges=ranges, max_range=noise.ir_max_range)


def joist_reading(pose, world: WorldMap, noise: NoiseConfig, rng: np.random.Generator) -> float:
    """The capacitive joist sensor: 1 over a joist, 0 elsewhere, plus noise (thesis Alg. 3)."""
    value = float(world.joists.is_joist(pose[0], pose[1]))
    draw = rng.normal(0.0, 1.0)
    return value + noise.joist_sigma * draw


def light_bearing(pose, world: WorldMap, noise: NoiseConfig, rng: np.random.Generator) -> float | None:
    """Bearing of the beacon relative to the heading (rad), or None out of range."""
    draw = rng.normal(0.0, noise.light_sigma)
    if world.beacon is None:
        return None
    dx, dy = world.beacon[0] - pose[0], world.beacon[1] - pose[1]
    if np.hypot(dx, dy) > noise.light_max_range:
        return None
    return float(wrap_angle(np.arctan2(dy, dx) - pose[2] + draw))


def compass_heading(pose, world: WorldMap, noise: NoiseConfig, rng: np.random.Generator) -> float:
    """Absolute heading with Gaussian noise, biased inside the interference rectangle."""
    heading = pose[2] + rng.normal(0.0, noise.compass_sigma)
    if noise.compass_interference is not None:
        x0, y0, x1, y1, bias = noise.compass_interference
        if x0 <= pose[0] <= x1 and y0 <= pose[1] <= y1:
            heading += bias
    return float(wrap_angle(heading))


register_sensor("ir", simulate=ir_scan)
register_sensor("joist", simulate=joist_reading)
register_sensor("light", simulate=light_bearing)
register_sensor("compass", simulate=compass_heading)
_mark_builtin("ir", "joist", "light", "compass")
BUILTIN_SCAN = ("ir", "joist", "light", "compass")
"""The simulator's own scan sensors, each drawn every step from its stream."""


def sensor_stream(seed, name: str) -> np.random.Generator:
    """The noise stream of a registered (not built-in) sensor ``name`` for a run of ``seed``.

    A child of ``SeedSequence(seed)`` keyed by the name (CRC-32, offset past
    the built-in streams' indices): the same seed gives the same readings
    whatever other sensors are on, so paired comparisons with and without
    the sensor stay paired.
    """
    return np.random.default_rng(seeds.child(seed, ((1 << 32) + zlib.crc32(name.encode("utf-8")),)))


def registered_simulator(name: str):
    """The ``simulate(pose, world, noise, rng)`` registered for scan sensor ``name``; ValueError if none."""
    spec = get_sensor(name)
    if spec.kind != "scan" or spec.simulate is None:
        raise ValueError(
            f"the simulator cannot produce {name!r} readings: no simulate role is registered for it "
            f"(simulated sensors: {', '.join(sensor_names('scan', 'simulate'))})"
        )
    return spec.simulate
