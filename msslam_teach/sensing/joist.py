"""The capacitive joist sensor model (thesis §5.1.3.2, eq. 5.3).

The sensor reads about 1 over a joist and 0 between joists. The map of where
a reading is plausible compares it with the reading expected at each place:

    w(x, y) = floor + (1 - floor) exp(-1/2 ((z - h(x, y)) / sigma)^2),

where ``h`` is 1 over a joist and 0 elsewhere (eq. 5.3, through
:meth:`~msslam_teach.world.joists.JoistLayout.is_joist`), or the expected
reading of a *learned* joist map (chapter 6's network: any object with
``predict(xy) -> values in [-1, 1]``, mapped to ``(v + 1) / 2``). The thesis
notes the map only flips between two states for an ideal sensor, so it is
computed once per grid and per reading value and then looked up.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from msslam_teach import checks
from msslam_teach.sensing._config import fraction, positive
from msslam_teach.sensing.base import GridSpec, SensorModel, check_grid, check_poses, finite_number


@dataclass(frozen=True)
class JoistConfig:
    """Settings of the joist probability map (eq. 5.3).

    Parameters
    ----------
    sigma : float
        Spread of a reading around its expected value (1 / 0). The ideal
        sensor of the thesis still gets a small sigma so that a position one
        cell off a joist edge is unlikely, not impossible.
    floor : float
        Likelihood kept everywhere, in [0, 1).
    cache_size : int
        Grid maps kept per model (one per distinct reading value).
    """

    sigma: float = 0.25
    floor: float = 0.05
    cache_size: int = 16

    def __post_init__(self):
        positive("joist.sigma", self.sigma)
        fraction("joist.floor", self.floor)
        checks.whole("joist.cache_size", self.cache_size, low=1)


class JoistModel(SensorModel):
    """Plausibility of a joist reading at each pose (thesis eq. 5.3).

    Parameters
    ----------
    world : WorldMap
        Its ``joists`` layout is the true map.
    config : JoistConfig
    learned : object, optional
        A learned joist map with ``predict(xy) -> (N,)`` values in [-1, 1]
        (1 = joist) used instead of the true layout (thesis Ch. 4 / 6).
    """

    sensor = "joist"
    needs_heading = False

    def __init__(self, world, config: JoistConfig | None = None, learned=None):
        self.world = world
        self.config = config or JoistConfig()
        if learned is not None and not callable(getattr(learned, "predict", None)):
            raise ValueError(f"learned joist map must have a predict(xy) method, got {type(learned).__name__}")
        self.learned = learned
        self._expected_cache: dict = {}
        self._map_cache: OrderedDict = OrderedDict()

    @classmethod
    def from_world(cls, world, noise=None, learned=None, **overrides) -> JoistModel:
        """The model; a noisy sensor (``noise.joist_sigma`` > sigma) widens sigma."""
        cfg = JoistConfig(**overrides)
        if noise is not None and "sigma" not in overrides and noise.joist_sigma > cfg.sigma:
            cfg = JoistConfig(sigma=float(noise.joist_sigma), floor=cfg.floor, cache_size=cfg.cache_size)
        return cls(world, cfg, learned=learned)

    def value(self, reading) -> float:
        """The reading's value, checked: a finite number."""
        self._check_reading(reading)
        return finite_number(reading.data, "joist reading")

    def expected(self, xy) -> np.ndarray:
        """Expected reading ``h`` at points ``(N, 2)``: 1 over a joist, 0 not (or the learned map's)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if self.learned is None:
            return self.world.joists.is_joist(xy[:, 0], xy[:, 1]).astype(float)
        v = np.asarray(self.learned.predict(xy), dtype=float).reshape(-1)
        if v.shape[0] != xy.shape[0]:
            raise ValueError(f"learned joist map returned {v.shape[0]} values for {xy.shape[0]} points")
        return (np.clip(v, -1.0, 1.0) + 1.0) / 2.0

    def _likelihood(self, z: float, h: np.ndarray) -> np.ndarray:
        cfg = self.config
        return cfg.floor + (1.0 - cfg.floor) * np.exp(-0.5 * ((z - h) / cfg.sigma) ** 2)

    def weight(self, reading, poses) -> np.ndarray:
        """Eq. 5.3 plausibility at each pose, ``(P,)``."""
        z = self.value(reading)
        poses = check_poses(poses)
        return self._likelihood(z, self.expected(poses[:, :2]))

    def likelihood_grid(self, reading, grid: GridSpec, heading=None) -> np.ndarray:
        """The joist map on ``grid``, from a cache per reading value.

        The expected-reading map of the grid is computed once; each distinct
        reading value's map once after that. A 3-D grid gets the same 2-D map
        on every heading (a read-only broadcast view).
        """
        grid = check_grid(grid)
        z = self.value(reading)
        planar = grid.planar()
        key = (planar, round(z, 9))
        m = self._map_cache.get(key)
        if m is None:
            h = self._expected_cache.get(planar)
            if h is None:
                h = self.expected(planar.cell_poses(0.0)[:, :2]).reshape(planar.shape)
                self._expected_cache = {planar: h}
            m = self._likelihood(z, h)
            m.setflags(write=False)
            self._map_cache[key] = m
            while len(self._map_cache) > self.config.cache_size:
                self._map_cache.popitem(last=False)
        else:
            self._map_cache.move_to_end(key)
        if grid.n_theta:
            return np.broadcast_to(m, grid.shape)
        return m

    def forget(self) -> None:
        """Drop the cached maps (call after the learned map changed)."""
        self._expected_cache = {}
        self._map_cache.clear()
