"""The light-beacon bearing model (thesis §5.1.3.3).

The sensor reports the bearing ``beta`` of the beacon relative to the
heading. With the heading ``theta`` known, the robot must lie on the line
that leaves the beacon in direction ``theta + beta + pi``; the thesis maps this
as an *extruded Gaussian* along that line, trimmed at the beacon, whose width
grows with the distance from the beacon (a bearing error makes a larger
sideways error farther away):

    s = (b - p) . u          distance along the line (u = direction robot → beacon)
    t = (p - b) . n          distance across it
    w(p) = floor + exp(-1/2 (t / (w0 + s tan(sigma)))^2)   for 0 <= s <= max_range,
    w(p) = floor                                            otherwise.

The same formula scores a pose with any heading, so the 3-D grid and the
particle filter use it unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from msslam_teach import checks
from msslam_teach.sensing._config import bearing, fraction, positive
from msslam_teach.sensing.base import SensorModel, as_generator, check_count, check_grid, check_poses, finite_number


def require_beacon(world) -> None:
    """ValueError unless ``world`` has a light beacon (FastSLAM's light algorithm needs one)."""
    if world.beacon is None:
        raise ValueError(f"the light sensor needs a beacon, but map {world.name!r} has none (set 'beacon' in the map file, or leave light out of --sensors)")


@dataclass(frozen=True)
class LightConfig:
    """Settings of the light probability map (§5.1.3.3).

    Parameters
    ----------
    sigma : float
        Bearing noise, rad (§3.3.2: 0.1).
    width0 : float
        Width of the Gaussian at the beacon, in.
    max_range : float
        The sensor's range, in (§3.3.2: 100); farther poses would see nothing.
    floor : float
        Likelihood kept everywhere, in [0, 1).
    """

    sigma: float = 0.1
    width0: float = 1.0
    max_range: float = 100.0
    floor: float = 0.02

    def __post_init__(self):
        checks.number("light.sigma", self.sigma, 0.0, np.pi / 2, low_open=True, high_open=True, unit="rad")
        positive("light.width0", self.width0)
        positive("light.max_range", self.max_range)
        fraction("light.floor", self.floor)


class LightModel(SensorModel):
    """Extruded Gaussian along the bearing line from the beacon (§5.1.3.3).

    Parameters
    ----------
    world : WorldMap
        Its ``beacon`` position; without a beacon the model has no opinion (NaN).
    config : LightConfig
    """

    sensor = "light"

    def __init__(self, world, config: LightConfig | None = None):
        self.world = world
        self.config = config or LightConfig()

    @classmethod
    def from_world(cls, world, noise=None, **overrides) -> LightModel:
        """The model with ``noise.light_sigma`` and ``noise.light_max_range``."""
        if noise is not None:
            overrides.setdefault("sigma", float(noise.light_sigma))
            overrides.setdefault("max_range", float(noise.light_max_range))
        return cls(world, LightConfig(**overrides))

    def bearing(self, reading) -> float:
        """The reading's bearing, checked: a finite angle in [-pi, pi]."""
        self._check_reading(reading)
        return bearing(reading.data, "light bearing")

    def weight(self, reading, poses) -> np.ndarray:
        """The extruded Gaussian at each pose, ``(P,)``; NaN without a beacon."""
        beta = self.bearing(reading)
        poses = check_poses(poses)
        if self.world.beacon is None:
            return np.full(len(poses), np.nan)
        cfg = self.config
        bx, by = self.world.beacon
        psi = poses[:, 2] + beta  # world direction robot -> beacon
        ux, uy = np.cos(psi), np.sin(psi)
        dx, dy = bx - poses[:, 0], by - poses[:, 1]
        s = dx * ux + dy * uy
        t = dy * ux - dx * uy  # = -dx uy + dy ux exactly (IEEE rounding is symmetric in sign)
        width = cfg.width0 + np.maximum(s, 0.0) * self._tan_sigma()
        g = np.exp(-0.5 * (t / width) ** 2)
        g = np.where((s >= 0) & (s <= cfg.max_range), g, 0.0)
        return cfg.floor + g

    def _tan_sigma(self):
        """``np.tan(config.sigma)``, computed once per config."""
        cached = getattr(self, "_tan_cache", None)
        if cached is None or cached[0] is not self.config:
            cached = self._tan_cache = (self.config, np.tan(self.config.sigma))
        return cached[1]

    def likelihood_grid(self, reading, grid, heading=None) -> np.ndarray:
        """The extruded Gaussian on ``grid``: the same formula as :meth:`weight`,
        broadcast as ``(headings, 1, 1) x (1, ny, nx)`` instead of listing
        every cell as a pose."""
        grid = check_grid(grid)
        self._check_heading(grid, heading)
        beta = self.bearing(reading)
        if self.world.beacon is None:
            return np.full(grid.shape, np.nan)
        cfg = self.config
        thetas = np.array([float(heading)]) if grid.n_theta == 0 else grid.thetas
        psi = (thetas + beta)[:, None, None]
        ux, uy = np.cos(psi), np.sin(psi)
        dx = (self.world.beacon[0] - grid.xs)[None, None, :]
        dy = (self.world.beacon[1] - grid.ys)[None, :, None]
        s = dx * ux + dy * uy
        t = -dx * uy + dy * ux
        width = cfg.width0 + np.maximum(s, 0.0) * np.tan(cfg.sigma)
        g = np.exp(-0.5 * (t / width) ** 2)
        g = np.where((s >= 0) & (s <= cfg.max_range), g, 0.0) + cfg.floor
        return g.reshape(grid.shape)

    def candidates(self, reading, n, rng, heading=None) -> np.ndarray:
        """Poses drawn along the extruded Gaussian: a distance from the beacon,
        a Gaussian sideways offset, kept inside the room.

        Heading ``heading`` if given, else uniform.
        """
        n = check_count(n)
        rng = as_generator(rng)
        beta = self.bearing(reading)
        w, h = self.world.width, self.world.height
        th = rng.uniform(-np.pi, np.pi, n) if heading is None else np.full(n, finite_number(heading, "heading"))
        if self.world.beacon is None:
            return np.column_stack([rng.uniform(0, w, n), rng.uniform(0, h, n), th])
        cfg = self.config
        out = np.empty((n, 2))
        todo = np.arange(n)
        reach = min(cfg.max_range, float(np.hypot(w, h)))
        for _ in range(50):  # rejection rounds, each over all remaining draws
            if todo.size == 0:
                break
            k = todo.size
            s = rng.uniform(0.0, reach, k)
            t = rng.normal(0.0, 1.0, k) * (cfg.width0 + s * np.tan(cfg.sigma))
            psi = th[todo] + beta
            x = self.world.beacon[0] - s * np.cos(psi) - t * np.sin(psi)
            y = self.world.beacon[1] - s * np.sin(psi) + t * np.cos(psi)
            out[todo] = np.column_stack([x, y])
            ok = (x >= 0) & (x <= w) & (y >= 0) & (y <= h)
            todo = todo[~ok]
        if todo.size:
            out[todo] = np.column_stack([rng.uniform(0, w, todo.size), rng.uniform(0, h, todo.size)])
        return np.column_stack([out, th])
