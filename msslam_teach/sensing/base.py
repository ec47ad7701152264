"""The common surface of every sensor algorithm, and the cell grid they map onto.

A sensor algorithm answers one question in three shapes (thesis §5.1.2,
eq. 5.1, ``P(z | X, M)``):

* :meth:`SensorModel.weight` — the likelihood of a reading at each of ``P``
  poses (what a particle filter needs, thesis §5.2.2.1 "Grid Calculation");
* :meth:`SensorModel.likelihood_grid` — the same on every cell of a grid, the
  thesis' *probability map* (Algs. 4–6);
* :meth:`SensorModel.candidates` — poses drawn from that map (particle
  generation for an unknown start or a kidnapping).

:class:`GridSpec` describes the grid: 1-inch cells over the room by default,
optionally with heading bins for the 3-D grid. Arrays on a grid are indexed
``[iy, ix]`` (2-D) or ``[itheta, iy, ix]`` (3-D), so ``imshow(origin="lower")``
draws them the right way up.
"""

from __future__ import annotations

from abc import ABC
from dataclasses import dataclass

import numpy as np

from msslam_teach import checks, seeds
from msslam_teach.io.types import Reading


@dataclass(frozen=True)
class GridSpec:
    """A regular grid of cells over the room, optionally with heading bins.

    Parameters
    ----------
    nx, ny : int
        Number of cells along x and y (each >= 1).
    cell : float
        Cell size, inches (the thesis uses 1-inch cells, §5.1.1).
    x0, y0 : float
        Position of the grid's lower-left corner, inches.
    n_theta : int
        Heading bins; 0 means a 2-D (x, y) grid with the heading known.
        Bin ``k`` is centred on ``-pi + k * 2 pi / n_theta``.
    """

    nx: int
    ny: int
    cell: float = 1.0
    x0: float = 0.0
    y0: float = 0.0
    n_theta: int = 0

    def __post_init__(self):
        for name in ("nx", "ny"):
            checks.whole(f"grid {name}", getattr(self, name), low=1, unit="cells")
        checks.whole("grid n_theta (0 = no heading bins)", self.n_theta, low=0)
        for name in ("cell", "x0", "y0"):
            checks.number(f"grid {name}", getattr(self, name))
        if self.cell <= 0:
            raise ValueError(f"grid cell must be > 0 in, got {self.cell!r}")
        object.__setattr__(self, "nx", int(self.nx))
        object.__setattr__(self, "ny", int(self.ny))
        object.__setattr__(self, "n_theta", int(self.n_theta))
        object.__setattr__(self, "cell", float(self.cell))

    @classmethod
    def for_world(cls, world, cell: float = 1.0, n_theta: int = 0) -> GridSpec:
        """Cells of ``cell`` inches covering the room of ``world`` (100 x 100 at 1 in)."""
        checks.positive("grid cell", cell, unit="in")
        nx = int(np.ceil(world.width / cell - 1e-9))
        ny = int(np.ceil(world.height / cell - 1e-9))
        return cls(nx=nx, ny=ny, cell=float(cell), n_theta=n_theta)

    @property
    def shape(self) -> tuple:
        """``(ny, nx)`` or ``(n_theta, ny, nx)``."""
        return (self.ny, self.nx) if self.n_theta == 0 else (self.n_theta, self.ny, self.nx)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    @property
    def xs(self) -> np.ndarray:
        """Cell-centre x coordinates, ``(nx,)``."""
        return self.x0 + (np.arange(self.nx) + 0.5) * self.cell

    @property
    def ys(self) -> np.ndarray:
        """Cell-centre y coordinates, ``(ny,)``."""
        return self.y0 + (np.arange(self.ny) + 0.5) * self.cell

    @property
    def thetas(self) -> np.ndarray:
        """Heading-bin centres, ``(n_theta,)`` (empty for a 2-D grid)."""
        if self.n_theta == 0:
            return np.zeros(0)
        return -np.pi + np.arange(self.n_theta) * (2.0 * np.pi / self.n_theta)

    @property
    def dtheta(self) -> float:
        return 2.0 * np.pi / self.n_theta if self.n_theta else 0.0

    @property
    def extent(self) -> tuple:
        """``(xmin, xmax, ymin, ymax)`` for ``imshow``."""
        return (self.x0, self.x0 + self.nx * self.cell, self.y0, self.y0 + self.ny * self.cell)

    def with_theta(self, n_theta: int) -> GridSpec:
        return GridSpec(self.nx, self.ny, self.cell, self.x0, self.y0, n_theta)

    def planar(self) -> GridSpec:
        """The same cells without heading bins."""
        return self.with_theta(0)

    def cell_poses(self, heading: float | None = None) -> np.ndarray:
        """Every cell as a pose, ``(size, 3)``, in C order of :attr:`shape`.

        For a 2-D grid the heading column is ``heading`` (NaN if None); for a
        3-D grid it is the bin centre and ``heading`` is ignored.
        """
        if self.n_theta == 0:
            gy, gx = np.meshgrid(self.ys, self.xs, indexing="ij")
            th = np.full(gx.size, np.nan if heading is None else float(heading))
            return np.column_stack([gx.ravel(), gy.ravel(), th])
        gt, gy, gx = np.meshgrid(self.thetas, self.ys, self.xs, indexing="ij")
        return np.column_stack([gx.ravel(), gy.ravel(), gt.ravel()])

    def index_of(self, x, y):
        """Cell indices ``(ix, iy)`` containing points (clipped to the grid)."""
        ix = np.clip(np.floor((np.asarray(x, dtype=float) - self.x0) / self.cell).astype(int), 0, self.nx - 1)
        iy = np.clip(np.floor((np.asarray(y, dtype=float) - self.y0) / self.cell).astype(int), 0, self.ny - 1)
        return ix, iy

    def theta_index(self, theta):
        """Index of the heading bin nearest to ``theta``."""
        if self.n_theta == 0:
            raise ValueError("a 2-D grid has no heading bins (n_theta = 0)")
        k = np.round((np.asarray(theta, dtype=float) + np.pi) / self.dtheta).astype(int)
        return np.mod(k, self.n_theta)


def check_poses(poses) -> np.ndarray:
    """``poses`` as a float ``(P, 3)`` array, or ``ValueError`` naming the problem."""
    arr = np.asarray(poses, dtype=float)
    if arr.ndim == 1 and arr.shape[0] == 3:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"poses must be a (P, 3) array of [x, y, theta], got shape {arr.shape}")
    return arr


def check_grid(grid) -> GridSpec:
    if not isinstance(grid, GridSpec):
        raise ValueError(f"grid must be a GridSpec, got {type(grid).__name__}")
    return grid


def finite_number(value, what: str) -> float:
    """``value`` as a float, or ``ValueError`` naming ``what`` when it is not a finite number."""
    if isinstance(value, bool):
        raise ValueError(f"{what} must be a finite number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a finite number, got {value!r}") from None
    if not np.isfinite(v):
        raise ValueError(f"{what} must be a finite number, got {value!r}")
    return v


class SensorModel(ABC):  # noqa: B024 - ABC for the subclasses' abstract methods; a model writes weight or log_weight
    """The sensor contract: what every filter asks of a sensor (thesis §5.1.2, §6.1, Fig. 6.1).

    A sensor answers one question, ``P(z | X, M)`` (eq. 5.1): how likely is
    this reading if the robot is at this pose? The grid filter, the particle
    filter and FastSLAM all ask it the same way, so a new sensor is written
    once and plugs into all three by registering it
    (:func:`~msslam_teach.sensing.registry.register_sensor`), with no change
    to any filter (thesis §6.3: switching sensors is "only 1 line of code").

    **Write** (all vectorized over the poses, no Python loop over them):

    * :attr:`sensor`: the name of the readings it handles
      (:class:`~msslam_teach.io.types.Reading` ``.sensor``);
    * :meth:`log_weight` *or* :meth:`weight`, one of the two: the
      (log-)likelihood of a reading at each of ``P`` poses ``(P, 3)``
      ``[x, y, theta]`` → ``(P,)``; **NaN where the sensor has no opinion**
      (a never-visited cell of a learned map, a scan with no corner). The
      other method follows. Likelihoods need not be normalized, but the
      scale of one sensor against another matters to the sum rules
      (:mod:`msslam_teach.localization.fusion`);
    * a ``from_world(world, noise=None, **options)`` class method (or an
      ``__init__(world, **options)``) that builds it for a map.

    **Optionally override**:

    * :meth:`likelihood_grid`: the probability map on a
      :class:`GridSpec` (default: :meth:`weight` at every cell centre);
      override when the map can be built faster than cell by cell;
    * :meth:`candidates`: poses drawn from that map (particle generation);
    * :attr:`needs_heading` (False when the likelihood does not depend on
      the heading) and :attr:`informs_position` (False for a heading-only
      sensor such as the compass: a 2-D grid and the particle filter's map
      of free cells leave it out);
    * for a map learned *per particle* in FastSLAM: :meth:`update` (train
      the map from the reading at the particles' poses, after the weights
      are taken) and :meth:`resample` (keep particles ``index``: copy the
      per-particle state by fancy indexing, so no two particles share a
      map); :meth:`stats` for the recorder. A known map needs neither.

    The filters fuse the sensors' likelihoods with one module
    (:mod:`msslam_teach.localization.fusion`): NaN abstains under every
    rule. A bad reading (NaN data, a bearing outside [-pi, pi]) raises
    ``ValueError`` naming it.

    Attributes
    ----------
    sensor : str
        The :class:`~msslam_teach.io.types.Reading` name this model handles.
    world : WorldMap
        The room (map features, size).
    """

    sensor: str = ""
    world = None

    needs_heading: bool = True
    """Whether the map on a 2-D grid depends on the (known) heading."""

    informs_position: bool = True
    """Whether the likelihood depends on the position (False: heading only)."""

    # -- the likelihood: write one of the two --------------------------------
    def weight(self, reading: Reading, poses) -> np.ndarray:
        """Likelihood of ``reading`` at each pose.

        Parameters
        ----------
        reading : Reading
        poses : (P, 3) array
            ``[x, y, theta]``, inches and radians.

        Returns
        -------
        (P,) ndarray
            Non-negative likelihoods; NaN where the sensor has no opinion.
            By default ``exp`` of :meth:`log_weight`.
        """
        if type(self).log_weight is SensorModel.log_weight:
            raise NotImplementedError(f"{type(self).__name__} must define weight(reading, poses) or log_weight(reading, poses)")
        return np.exp(self.log_weight(reading, poses))

    def log_weight(self, reading: Reading, poses) -> np.ndarray:
        """``log`` of :meth:`weight` (``-inf`` where the weight is 0, NaN kept), ``(P,)``."""
        if type(self).weight is SensorModel.weight:
            raise NotImplementedError(f"{type(self).__name__} must define weight(reading, poses) or log_weight(reading, poses)")
        w = self.weight(reading, poses)
        with np.errstate(divide="ignore"):
            return np.log(w)

    def likelihood_grid(self, reading: Reading, grid: GridSpec, heading: float | None = None) -> np.ndarray:
        """The probability map of ``reading`` on ``grid`` (thesis Algs. 4–6).

        Parameters
        ----------
        reading : Reading
        grid : GridSpec
        heading : float, optional
            The known heading (rad) for a 2-D grid; ignored by a 3-D grid,
            whose cells carry their own heading.

        Returns
        -------
        ndarray of ``grid.shape``
            Non-negative; NaN where the sensor has no opinion.
        """
        grid = check_grid(grid)
        self._check_heading(grid, heading)
        poses = grid.cell_poses(heading)
        return np.asarray(self.weight(reading, poses), dtype=float).reshape(grid.shape)

    def candidates(self, reading: Reading, n: int, rng: np.random.Generator, heading: float | None = None) -> np.ndarray:
        """``n`` poses drawn from the sensor's probability map.

        The default draws cells of the 1-inch map at ``heading`` (uniform
        headings if None, for sensors that do not depend on it) with
        probability proportional to the likelihood, jittered uniformly
        inside the cell.

        Returns
        -------
        (n, 3) ndarray
        """
        n = check_count(n)
        rng = as_generator(rng)
        grid = GridSpec.for_world(self.world)
        th = rng.uniform(-np.pi, np.pi, n) if heading is None else np.full(n, float(heading))
        probs = self.likelihood_grid(reading, grid, heading=0.0 if heading is None else heading).ravel()
        return np.column_stack([*_draw_cells(grid, probs, n, rng), th])

    # -- per-particle state (FastSLAM; nothing for a known map) ---------------
    def update(self, reading: Reading, poses) -> None:  # noqa: B027 - a known map has nothing to train
        """Train the sensor's map from ``reading`` at the particles' ``poses`` (nothing for a known map)."""

    def resample(self, index) -> None:  # noqa: B027 - nor per-particle state to copy
        """Keep particles ``index`` ``(P,)``: copy per-particle state by that index (nothing for a known map)."""

    def stats(self) -> dict:
        """What the last step saw, for the recorder and the kidnap detector."""
        return {}

    # -- helpers for subclasses -------------------------------------------
    def _check_reading(self, reading) -> None:
        if not isinstance(reading, Reading):
            raise ValueError(f"{type(self).__name__} expects a Reading, got {type(reading).__name__}")
        if reading.sensor != self.sensor:
            raise ValueError(f"{type(self).__name__} handles '{self.sensor}' readings, got a '{reading.sensor}' reading")

    def _check_heading(self, grid: GridSpec, heading) -> None:
        if grid.n_theta == 0 and self.needs_heading and heading is None:
            raise ValueError(f"{type(self).__name__}.likelihood_grid on a 2-D grid needs the known heading (heading=...)")
        if heading is not None:
            finite_number(heading, "heading")


def check_count(n) -> int:
    return checks.whole("number of candidates", n, low=0)


def as_generator(rng) -> np.random.Generator:
    """``rng`` as a Generator: :func:`msslam_teach.seeds.generator` (None: seed 0; a bad type: ValueError)."""
    return seeds.generator(rng)


def _draw_cells(grid: GridSpec, probs: np.ndarray, n: int, rng: np.random.Generator):
    """Draw ``n`` points from a 2-D cell map with probability ∝ ``probs``."""
    p = np.where(np.isfinite(probs), np.maximum(probs, 0.0), 0.0)
    total = p.sum()
    if total <= 0:
        p = np.ones_like(p)
        total = p.sum()
    idx = rng.choice(p.size, size=n, p=p / total)
    iy, ix = np.unravel_index(idx, (grid.ny, grid.nx))
    x = grid.x0 + (ix + rng.uniform(0, 1, n)) * grid.cell
    y = grid.y0 + (iy + rng.uniform(0, 1, n)) * grid.cell
    return x, y
