"""Training data for the learned joist map (thesis §4.1, Alg. 3).

The robot's capacitive sensor reports 1 over a floor joist and 0 elsewhere
(thesis Alg. 3), optionally with Gaussian sensor noise; the position it
records with each reading may carry Gaussian position noise (thesis §4.3.3:
σ = 1.0 in for position, 0.5 for the sensor; §4.3.4 uses 0.5 and 0.2). The
network's target is the reading moved to the thesis' output scale,
``2 * reading - 1``: +1 for a joist, -1 for none (§4.2).

Samples are drawn uniformly over the room (§4.3.1) or along a robot path
(§4.3.3.1): the built-in route of a map, a lawn-mower sweep, or any list of
waypoints. The data are split into training, validation and test sets (§4.1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from msslam_teach import seeds
from msslam_teach.world.builtin import load_map
from msslam_teach.world.joists import JoistLayout
from msslam_teach.world.maps import WorldMap
from msslam_teach.world.route import plan_route

PATH_KINDS = ("route", "lawnmower")


def _sigma(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


def _count(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a whole number >= 1 (an empty data set cannot be learned), got {value!r}")
    return int(value)


@dataclass(frozen=True)
class JoistSamples:
    """Joist readings with the positions recorded for them.

    Attributes
    ----------
    xy : (N, 2) array
        Recorded positions (in): the true positions plus position noise,
        clipped into the room (a position estimate outside the room is
        clamped to its edge).
    true_xy : (N, 2) array
        Where the readings were really taken (in).
    readings : (N,) array
        Sensor values: 1 over a joist, 0 elsewhere, plus sensor noise.
    size : (float, float)
        Room width and height (in).
    ordered : bool
        True when the samples follow a path in time order (needed by the
        line-tracking angle estimate, :func:`~msslam_teach.learning.encodings.estimate_joist_angle`).
    """

    xy: np.ndarray
    true_xy: np.ndarray
    readings: np.ndarray
    size: tuple
    ordered: bool = False

    def __post_init__(self):
        xy = np.asarray(self.xy, dtype=float)
        true_xy = np.asarray(self.true_xy, dtype=float)
        readings = np.asarray(self.readings, dtype=float)
        if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) == 0:
            raise ValueError(f"samples.xy must be a non-empty (N, 2) array of positions, got shape {xy.shape}")
        if true_xy.shape != xy.shape:
            raise ValueError(f"samples.true_xy must have the shape of xy {xy.shape}, got {true_xy.shape}")
        if readings.shape != (len(xy),):
            raise ValueError(f"samples.readings must be ({len(xy)},), got shape {readings.shape}")
        for name, arr in (("xy", xy), ("true_xy", true_xy), ("readings", readings)):
            if not np.all(np.isfinite(arr)):
                bad = int(np.flatnonzero(~np.isfinite(arr.reshape(len(arr), -1)).any(axis=1))[0])
                raise ValueError(f"samples.{name}[{bad}] is not finite ({arr[bad]!r}); every sample needs a finite value")
        for arr in (xy, true_xy, readings):
            arr.setflags(write=False)
        object.__setattr__(self, "xy", xy)
        object.__setattr__(self, "true_xy", true_xy)
        object.__setattr__(self, "readings", readings)
        object.__setattr__(self, "size", (float(self.size[0]), float(self.size[1])))

    def __len__(self) -> int:
        return len(self.xy)

    @property
    def targets(self) -> np.ndarray:
        """Network targets on the thesis' scale: ``2 * reading - 1`` (+1 joist, -1 none)."""
        return 2.0 * self.readings - 1.0

    def subset(self, index) -> JoistSamples:
        """The samples at ``index`` (an index array or boolean mask)."""
        index = np.asarray(index)
        return JoistSamples(self.xy[index], self.true_xy[index], self.readings[index], self.size, ordered=False)


def _world(world) -> WorldMap:
    return load_map(world)


def readings_at(layout: JoistLayout, xy, sensor_noise: float, rng: np.random.Generator) -> np.ndarray:
    """Joist sensor values at true positions ``xy`` (N, 2): Alg. 3 plus N(0, σ²) noise."""
    xy = np.asarray(xy, dtype=float)
    clean = layout.is_joist(xy[:, 0], xy[:, 1]).astype(float)
    return clean + sensor_noise * rng.standard_normal(len(xy))


def _record(world: WorldMap, true_xy, pos_noise, sensor_noise, rng, ordered) -> JoistSamples:
    readings = readings_at(world.joists, true_xy, sensor_noise, rng)
    noisy = true_xy + pos_noise * rng.standard_normal(true_xy.shape)
    noisy = np.clip(noisy, 0.0, np.array(world.size))
    return JoistSamples(noisy, true_xy, readings, world.size, ordered=ordered)


def uniform_samples(world, n: int = 2000, rng=None, pos_noise: float = 0.0, sensor_noise: float = 0.0) -> JoistSamples:
    """``n`` readings at points drawn uniformly over the room (thesis §4.3.1).

    Parameters
    ----------
    world : WorldMap or str
        The room (``default``, ``tight``, ``rotated`` or a map file).
    n : int
        Number of samples (thesis: 2,000).
    rng : numpy.random.Generator or int
    pos_noise, sensor_noise : float
        Standard deviations of the position noise (in) and sensor noise.
    """
    world = _world(world)
    n = _count("n", n)
    pos_noise, sensor_noise = _sigma("pos_noise", pos_noise), _sigma("sensor_noise", sensor_noise)
    rng = seeds.generator(rng)
    true_xy = rng.uniform(0.0, 1.0, size=(n, 2)) * np.array(world.size)
    return _record(world, true_xy, pos_noise, sensor_noise, rng, ordered=False)


def lawnmower_path(world, lane_spacing: float = 12.0, margin: float = 5.0, along: str = "y") -> np.ndarray:
    """Waypoints of a back-and-forth sweep over the room, lanes ``lane_spacing`` apart.

    ``along="y"`` drives the lanes parallel to y (across the default map's
    joists, which run along x); ``along="x"`` parallel to x. Ignores the
    walls (a coverage pattern for the joist data, not a route the robot
    simulator can drive). Returns a (K, 2) array.
    """
    world = _world(world)
    lane_spacing, margin = float(lane_spacing), float(margin)
    w, h = world.size
    if not lane_spacing > 0 or not 0 <= margin < min(w, h) / 2:
        raise ValueError(f"lawnmower_path needs lane_spacing > 0 and 0 <= margin < {min(w, h) / 2:g}, got {lane_spacing!r}, {margin!r}")
    if along not in ("x", "y"):
        raise ValueError(f"lawnmower_path along must be 'x' or 'y', got {along!r}")
    long_side, short_side = (h, w) if along == "y" else (w, h)
    lanes = np.arange(margin, short_side - margin + 1e-9, lane_spacing)
    pts = []
    for i, c in enumerate(lanes):
        ends = (margin, long_side - margin) if i % 2 == 0 else (long_side - margin, margin)
        pts += [[c, ends[0]], [c, ends[1]]]
    pts = np.asarray(pts)
    return pts if along == "y" else pts[:, ::-1]


def points_along(waypoints, n: int) -> np.ndarray:
    """``n`` points evenly spaced by arc length along a polyline (K, 2) -> (n, 2)."""
    pts = np.asarray(waypoints, dtype=float)
    n = _count("n", n)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise ValueError(f"a path needs at least two (x, y) waypoints, got shape {pts.shape}")
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if cum[-1] <= 0:
        raise ValueError("a path needs waypoints that are not all the same point")
    s = np.linspace(0.0, cum[-1], n)
    return np.column_stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])])


def path_waypoints(world, path="route") -> np.ndarray:
    """The waypoints of a named path: ``route`` (the map's route, as planned
    in 5-in steps by :func:`~msslam_teach.world.route.plan_route`), ``lawnmower``,
    or a (K, 2) array of waypoints given directly."""
    world = _world(world)
    if isinstance(path, str):
        if path == "route":
            return plan_route(world.route, world.start).poses[:, :2]
        if path == "lawnmower":
            return lawnmower_path(world)
        raise ValueError(f"unknown path {path!r}; expected one of {', '.join(PATH_KINDS)} or an array of waypoints")
    pts = np.asarray(path, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise ValueError(f"path waypoints must be a (K >= 2, 2) array, got shape {pts.shape}")
    inside = world.contains(pts[:, 0], pts[:, 1])
    if not inside.all():
        bad = int(np.flatnonzero(~inside)[0])
        raise ValueError(f"path waypoint {pts[bad].tolist()} lies outside the {world.width:g} x {world.height:g} room")
    return pts


def path_samples(world, n: int = 2000, rng=None, path="route", pos_noise: float = 0.0, sensor_noise: float = 0.0) -> JoistSamples:
    """``n`` readings taken at even spacing while driving a path (thesis §4.3.3.1).

    The sensor samples much faster than the 5-in movement steps, so the
    readings lie densely along the path, in time order.

    Parameters
    ----------
    world : WorldMap or str
    n : int
    rng : numpy.random.Generator or int
    path : str or (K, 2) array
        ``route`` (the map's route), ``lawnmower``, or waypoints.
    pos_noise, sensor_noise : float
        Standard deviations (in, and sensor units).
    """
    world = _world(world)
    n = _count("n", n)
    pos_noise, sensor_noise = _sigma("pos_noise", pos_noise), _sigma("sensor_noise", sensor_noise)
    rng = seeds.generator(rng)
    true_xy = points_along(path_waypoints(world, path), n)
    return _record(world, true_xy, pos_noise, sensor_noise, rng, ordered=True)


def make_samples(world, data: str = "random", n: int = 2000, rng=None, pos_noise: float = 0.0, sensor_noise: float = 0.0, path="route") -> JoistSamples:
    """Uniform (``data="random"``) or path (``data="path"``) samples."""
    if data == "random":
        return uniform_samples(world, n, rng, pos_noise, sensor_noise)
    if data == "path":
        return path_samples(world, n, rng, path, pos_noise, sensor_noise)
    raise ValueError(f"unknown data {data!r}; expected random or path")


@dataclass(frozen=True)
class Split:
    """Index arrays of the training, validation and test sets (thesis §4.1)."""

    train: np.ndarray
    val: np.ndarray
    test: np.ndarray


def split_indices(n: int, rng=None, fractions=(0.7, 0.15, 0.15)) -> Split:
    """Shuffle ``n`` samples into training, validation and test sets.

    The default 70/15/15 split is the usual one of the toolbox the thesis
    used (§4.1 names the three sets, not their sizes). Each set gets at
    least one sample.
    """
    n = _count("n", n)
    f = np.asarray(fractions, dtype=float)
    if f.shape != (3,) or np.any(~np.isfinite(f)) or np.any(f <= 0) or abs(f.sum() - 1) > 1e-9:
        raise ValueError(f"fractions must be three positive numbers summing to 1, got {fractions!r}")
    if n < 3:
        raise ValueError(f"splitting into training, validation and test sets needs at least 3 samples, got {n}")
    order = seeds.generator(rng).permutation(n)
    n_val = max(1, int(round(f[1] * n)))
    n_test = max(1, int(round(f[2] * n)))
    n_train = n - n_val - n_test
    return Split(np.sort(order[:n_train]), np.sort(order[n_train : n_train + n_val]), np.sort(order[n_train + n_val :]))
