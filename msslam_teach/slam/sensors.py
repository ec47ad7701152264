"""The sensor algorithms the FastSLAM filter owns (thesis §6.1, Fig. 6.1, §6.2).

Every algorithm keeps the one sensor contract,
:class:`~msslam_teach.sensing.base.SensorModel` (thesis §6.1: "providing a
weight estimate given a state estimate, and train its map"):

``log_weight(reading, poses) -> (P,)``
    log-likelihood of the reading at each particle's pose, NaN where the
    sensor has no opinion;
``update(reading, poses)``
    train the sensor's map (a no-op for a known map);
``resample(index)``
    keep particles ``index``: per-particle state is copied by fancy
    indexing, so no two particles ever share a map;
``likelihood_grid(reading, grid, heading)`` and ``candidates(...)``
    for sensors with a map of the whole room (the probability map used to
    recover a kidnapped robot, App. C.2).

The IR algorithm (:class:`IRLandmarkSensor`) is the Rao-Blackwellized
landmark filter of :mod:`msslam_teach.slam.landmarks`: it learns as it
weighs (thesis §6.1.1, "training is done while calculating the weight"), so
its :meth:`update` does nothing. The joist, light and compass algorithms
are the sensor models of :mod:`msslam_teach.sensing` on a known map (a
known joist model or a learned joist map, a known beacon, an absolute
heading), wrapped in :class:`ModelSensor`; their state is not per particle,
so :meth:`resample` has nothing to copy.

The algorithms come from the sensor registry
(:mod:`msslam_teach.sensing.registry`): :func:`make_algorithm` builds a
sensor's ``slam`` role if it has one, else its ``model`` as a known map.
This module registers the ``slam`` role of the built-in IR and joist
sensors (and of the point landmarks of the textbook setting); the filter
creates each algorithm lazily, the first time a reading of its type arrives
(App. C.2, "lazy initialization").
"""

from __future__ import annotations

from abc import abstractmethod

import numpy as np

from msslam_teach.io.types import RangeScan, Reading
from msslam_teach.sensing.base import SensorModel
from msslam_teach.sensing.registry import get_sensor, register_sensor
from msslam_teach.slam.landmarks import LandmarkConfig, LandmarkMaps, points_to_observations


class SlamSensor(SensorModel):
    """A FastSLAM sensor algorithm (thesis Fig. 6.1, the abstract sensor): the sensor
    contract (:class:`~msslam_teach.sensing.base.SensorModel`) with the
    log-likelihood written and, for a learned map, ``update`` and ``resample``."""

    name: str = ""
    has_map: bool = False
    """Whether :meth:`likelihood_grid` covers the whole room (known map)."""

    @property
    def sensor(self) -> str:
        return self.name

    @abstractmethod
    def log_weight(self, reading: Reading, poses: np.ndarray) -> np.ndarray:
        """Per-particle log-likelihood of ``reading`` at ``poses`` (P, 3); NaN = no opinion."""


class ModelSensor(SlamSensor):
    """A sensor with a known map: its weights come from a :mod:`msslam_teach.sensing` model.

    Parameters
    ----------
    model : SensorModel
        Anything with ``log_weight(reading, poses)``; ``likelihood_grid`` and
        ``candidates`` are passed through when it has them.
    name : str
        The reading's sensor name.
    """

    has_map = True

    def __init__(self, model, name: str):
        self.model = model
        self.name = name

    def log_weight(self, reading, poses):
        return np.asarray(self.model.log_weight(reading, poses), dtype=float)

    def likelihood_grid(self, reading, grid, heading=None):
        return self.model.likelihood_grid(reading, grid, heading=heading)

    def candidates(self, reading, n, rng, heading=None):
        return self.model.candidates(reading, n, rng, heading=heading)


class LearnedJoistLikelihood:
    """A joist reading scored against a *learned* map as a probability of a joist (thesis §6.3).

    The learned map's value ``v`` in [-1, 1] is a regression of the ±1
    readings on the position, so ``p = (v + 1) / 2`` estimates the chance
    that the place is over a joist. The reading ``z`` is then either a
    joist's (about 1) or a gap's (about 0) with the sensor's spread σ, and
    its likelihood is the mixture

        ``w = floor + (1 - floor) (p g(z - 1) + (1 - p) g(z))``,
        ``g(d) = exp(-d² / (2 σ²))``,

    which is eq. 5.3 exactly where the map is sure (``p`` 0 or 1) and has
    no opinion where it is not (``p = 1/2`` scores both readings alike):
    the map's own confidence (§6.1.2, "sensors can have their own map
    confidence") instead of one σ for the whole map.

    Parameters
    ----------
    model : JoistModel
        Gives ``expected(xy) = p`` from its learned map, and σ and the floor.
    """

    def __init__(self, model):
        if getattr(model, "learned", None) is None:
            raise ValueError("LearnedJoistLikelihood needs a JoistModel with a learned map")
        self.model = model
        self.world = model.world

    def weight(self, reading, poses) -> np.ndarray:
        """The mixture likelihood at each pose ``(P, 3)`` → ``(P,)``."""
        from msslam_teach.sensing.base import check_poses

        z = self.model.value(reading)
        p = self.model.expected(check_poses(poses)[:, :2])
        return self._mixture(z, p)

    def _mixture(self, z, p):
        cfg = self.model.config
        g1 = np.exp(-0.5 * ((z - 1.0) / cfg.sigma) ** 2)
        g0 = np.exp(-0.5 * (z / cfg.sigma) ** 2)
        return cfg.floor + (1.0 - cfg.floor) * (p * g1 + (1.0 - p) * g0)

    def log_weight(self, reading, poses) -> np.ndarray:
        return np.log(self.weight(reading, poses))

    def likelihood_grid(self, reading, grid, heading=None) -> np.ndarray:
        """The mixture on a grid's cell centres (every heading alike)."""
        from msslam_teach.sensing.base import check_grid

        grid = check_grid(grid)
        z = self.model.value(reading)
        planar = grid.planar()
        m = self._mixture(z, self.model.expected(planar.cell_poses(0.0)[:, :2])).reshape(planar.shape)
        return np.broadcast_to(m, grid.shape) if grid.n_theta else m


class IRLandmarkSensor(SlamSensor):
    """IR corners as Rao-Blackwellized landmarks (thesis §6.2.1, Alg. 2).

    Each step: extract the corners of the scan (:func:`~msslam_teach.sensing.corners.extract_corners`),
    turn them into range-bearing observations, and hand them to every
    particle's landmark map (:meth:`LandmarkMaps.observe`), which weighs the
    particle and updates its EKFs in one pass.

    Parameters
    ----------
    particles : int
    config : LandmarkConfig
    corner_method : str
        ``window`` (the thesis' sliding-window test) or ``split_merge``.
    corner_options : dict, optional
        Passed to ``extract_corners``.
    """

    def __init__(self, particles: int, config: LandmarkConfig | None = None, corner_method: str = "window", corner_options: dict | None = None):
        self.name = "ir"
        self.maps = LandmarkMaps(particles, config)
        self.corner_method = corner_method
        self.corner_options = dict(corner_options or {})
        self.last = None
        self.last_corners = np.zeros((0, 2))

    @property
    def config(self) -> LandmarkConfig:
        return self.maps.config

    def observations(self, reading: Reading) -> np.ndarray:
        """Range-bearing ``(K, 2)`` of the corners in an IR reading."""
        from msslam_teach.sensing.corners import extract_corners

        scan = reading.data
        if not isinstance(scan, RangeScan):
            raise ValueError(f"an 'ir' reading must hold a RangeScan, got {type(scan).__name__}")
        corners = extract_corners(scan, method=self.corner_method, **self.corner_options)
        self.last_corners = corners
        return points_to_observations(corners)

    def log_weight(self, reading, poses):
        z = self.observations(reading)
        obs = self.maps.observe(poses, z, scan=reading.data)
        self.last = obs
        if len(z) == 0:
            return np.full(len(poses), np.nan)
        return obs.log_likelihood

    def resample(self, index):
        self.maps.resample(index)

    def likelihood_grid(self, reading, grid, heading=None, particle: int = 0) -> np.ndarray:
        """The IR probability map of one particle's learned landmarks (thesis Alg. 4).

        Like the known-map IR model of Ch. 5, but the map corners are the
        landmarks particle ``particle`` has learned: every pair of a
        detected corner ``c_k`` and a landmark ``m_l`` puts a 2-D Gaussian
        (σ from the range and bearing noise at that range) on the robot
        position ``m_l - R(heading) c_k``; the map is their sum over the
        landmarks, averaged over the corners. NaN everywhere when the scan
        has no corner or the particle has no landmark.

        Parameters
        ----------
        reading : Reading
            An ``ir`` reading.
        grid : GridSpec
            A 2-D grid (cells ``(ny, nx)``).
        heading : float
            The known heading, rad.
        particle : int
            Whose map to use.
        """
        if heading is None:
            raise ValueError("IRLandmarkSensor.likelihood_grid needs the known heading (heading=...)")
        if getattr(grid, "n_theta", 0):
            raise ValueError("IRLandmarkSensor.likelihood_grid works on a 2-D grid (n_theta = 0)")
        z = self.observations(reading)
        marks = self.maps.landmarks(int(particle))
        if len(z) == 0 or len(marks) == 0:
            return np.full(grid.shape, np.nan)
        cfg = self.config
        c, s = np.cos(heading), np.sin(heading)
        pts = np.column_stack([z[:, 0] * np.cos(z[:, 1]), z[:, 0] * np.sin(z[:, 1])])
        offset = np.column_stack([c * pts[:, 0] - s * pts[:, 1], s * pts[:, 0] + c * pts[:, 1]])  # (K, 2)
        centres = marks[None, :, :] - offset[:, None, :]  # (K, L, 2): where the robot would be
        sigma = np.hypot(cfg.range_sigma, z[:, 0] * cfg.bearing_sigma)[:, None]  # (K, 1)
        gx = grid.xs[None, None, None, :]
        gy = grid.ys[None, None, :, None]
        ex = np.exp(-0.5 * ((gx - centres[..., 0, None, None]) / sigma[..., None, None]) ** 2)  # (K, L, 1, nx)
        ey = np.exp(-0.5 * ((gy - centres[..., 1, None, None]) / sigma[..., None, None]) ** 2)  # (K, L, ny, 1)
        return np.einsum("klix,klyi->yx", ex, ey) / len(z)

    def stats(self) -> dict:
        if self.last is None:
            return {}
        o = self.last
        return {"corners": int(len(self.last_corners)), "matched": o.matched, "new": o.new, "expected": o.expected, "missed": o.missed}


class PointLandmarkSensor(IRLandmarkSensor):
    """Range-bearing observations of point landmarks with known ids (the textbook setting).

    The reading's data is a ``(K, 3)`` array ``[range, bearing, id]``; with
    ``association="known"`` the ids are the correspondences of thesis Alg. 2,
    otherwise they are ignored and the landmarks associated by distance.
    """

    def __init__(self, particles: int, config: LandmarkConfig | None = None, name: str = "landmarks"):
        self.name = name
        self.maps = LandmarkMaps(particles, config)
        self.last = None
        self.last_corners = np.zeros((0, 2))

    def log_weight(self, reading, poses):
        data = np.asarray(reading.data, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(data)):
            raise ValueError("point-landmark observations must be finite [range, bearing, id] rows")
        ids = data[:, 2].astype(np.intp) if self.config.association == "known" else None
        obs = self.maps.observe(poses, data[:, :2], ids=ids)
        self.last = obs
        if len(data) == 0:
            return np.full(len(poses), np.nan)
        return obs.log_likelihood


# -- factories -------------------------------------------------------------------
def make_ir(world, particles: int, options: dict) -> SlamSensor:
    return IRLandmarkSensor(particles, options.get("landmarks"), options.get("corner_method", "window"), options.get("corner_options"))


JOIST_LIKELIHOODS = ("gaussian", "mixture")


def make_joist(world, particles: int, options: dict) -> SlamSensor:
    """The joist sensor with the known model (eq. 5.3), or with ``options["joist_map"]``:
    a learned map with ``predict(xy)`` in [-1, 1] (thesis §6.3).

    ``options["joist_likelihood"]`` scores a reading against a learned map:
    ``gaussian`` (eq. 5.3 around the expected reading ``(v + 1) / 2``, with
    ``options["joist"]["sigma"]``) or ``mixture``
    (:class:`LearnedJoistLikelihood`: the map's value as the chance of a
    joist). A known map is eq. 5.3 either way."""
    from msslam_teach.sensing.joist import JoistModel

    model = JoistModel.from_world(world, options.get("noise"), learned=options.get("joist_map"), **dict(options.get("joist") or {}))
    rule = options.get("joist_likelihood", "gaussian")
    if rule not in JOIST_LIKELIHOODS:
        raise ValueError(f"joist_likelihood must be one of {', '.join(JOIST_LIKELIHOODS)}, got {rule!r}")
    if rule == "mixture" and model.learned is not None:
        return ModelSensor(LearnedJoistLikelihood(model), "joist")
    return ModelSensor(model, "joist")


def make_known_map(name: str, world, options: dict) -> SlamSensor:
    """A registered sensor's model on a known map, as a FastSLAM algorithm.

    The model is built by its registered factory with ``options["noise"]``
    and the overrides ``options[name]`` (e.g. ``options["light"]``), after
    its ``check(world)`` (the light sensor needs a beacon)."""
    spec = get_sensor(name)
    if spec.check is not None:
        spec.check(world)  # e.g. the light sensor needs a beacon
    return ModelSensor(spec.build_model(world, options.get("noise"), **dict(options.get(name) or {})), name)


def make_landmarks(world, particles: int, options: dict) -> SlamSensor:
    return PointLandmarkSensor(particles, options.get("landmarks"))


def make_algorithm(name: str, world, particles: int, options: dict):
    """FastSLAM's algorithm for readings of ``name``: the registered ``slam`` role, else the ``model``
    as a known map; None when the sensor is not registered or has neither."""
    from msslam_teach.sensing.registry import is_sensor

    if not is_sensor(name):
        return None
    spec = get_sensor(name)
    if spec.kind != "scan":
        return None
    if spec.slam is not None:
        return spec.slam(world, particles, options)
    if spec.model is not None:
        return make_known_map(name, world, options)
    return None


register_sensor("ir", slam=make_ir)
register_sensor("joist", slam=make_joist)
register_sensor("landmarks", slam=make_landmarks)
