"""World maps: walls, the corners they make, joists, a beacon, a route.

A :class:`WorldMap` is everything the simulator knows about a room (thesis
§3.3.3, Fig. 3.9). Map files are JSON with exactly the keys ``size``,
``walls``, ``joists``, ``beacon``, ``route``, ``start`` and optionally
``name``; every problem is reported as a ``ValueError`` naming the key and the
value.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from msslam_teach.world.geometry import point_segment_distance, segments_intersect
from msslam_teach.world.joists import JoistLayout

MAP_KEYS = ("name", "size", "walls", "joists", "beacon", "route", "start")
REQUIRED_KEYS = ("size", "walls", "joists", "route", "start")


def _corners_from_walls(walls: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Points where two walls meet at an angle (shared ends and T-junctions).

    An end of one wall that lies on another, non-parallel wall is a corner the
    IR scanner can see; a free end of a wall is not (it shows as a jump in
    range, not as a bend).
    """
    if len(walls) < 2:
        return np.zeros((0, 2))
    ends = np.concatenate([walls[:, 0:2], walls[:, 2:4]])  # (2W, 2)
    owner = np.concatenate([np.arange(len(walls))] * 2)
    direction = walls[:, 2:4] - walls[:, 0:2]
    direction = direction / np.linalg.norm(direction, axis=1, keepdims=True)
    # distance from every end to every wall, (2W, W)
    a = walls[None, :, 0:2]
    e = walls[None, :, 2:4] - a
    rel = ends[:, None, :] - a
    s = np.clip((rel * e).sum(-1) / (e**2).sum(-1), 0.0, 1.0)
    dist = np.linalg.norm(ends[:, None, :] - (a + s[..., None] * e), axis=-1)
    cross = np.abs(direction[owner][:, None, 0] * direction[None, :, 1] - direction[owner][:, None, 1] * direction[None, :, 0])
    touches = (dist < tol) & (cross > 1e-3)
    touches[np.arange(len(ends)), owner] = False
    corner_pts = ends[touches.any(axis=1)]
    if len(corner_pts) == 0:
        return np.zeros((0, 2))
    rounded = np.round(corner_pts / tol) * tol
    _, idx = np.unique(rounded, axis=0, return_index=True)
    return corner_pts[np.sort(idx)]


@dataclass(frozen=True)
class WorldMap:
    """A room for the robot (thesis §3.3.3).

    Parameters
    ----------
    size : (float, float)
        Width and height of the room, inches.
    walls : (W, 4) array
        Wall segments ``[x1, y1, x2, y2]``, inches.
    joists : JoistLayout
        The floor-joist pattern under the room.
    beacon : (2,) array or None
        Position of the light beacon, if there is one.
    route : (K, 2) array
        Waypoints the robot drives through, in order; a closed route ends
        where it starts.
    start : (3,) array
        Start pose ``[x, y, theta]``.
    name : str
        A label for plots and logs.
    """

    size: tuple
    walls: np.ndarray
    joists: JoistLayout
    beacon: np.ndarray | None
    route: np.ndarray
    start: np.ndarray
    name: str = "custom"
    corners: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        walls = np.asarray(self.walls, dtype=float)
        object.__setattr__(self, "walls", walls)
        object.__setattr__(self, "route", np.asarray(self.route, dtype=float))
        object.__setattr__(self, "start", np.asarray(self.start, dtype=float))
        if self.beacon is not None:
            object.__setattr__(self, "beacon", np.asarray(self.beacon, dtype=float))
        object.__setattr__(self, "size", (float(self.size[0]), float(self.size[1])))
        object.__setattr__(self, "corners", _corners_from_walls(walls))
        for arr in (walls, self.route, self.start):
            arr.setflags(write=False)
        self.corners.setflags(write=False)

    @property
    def width(self) -> float:
        return self.size[0]

    @property
    def height(self) -> float:
        return self.size[1]

    def contains(self, x, y):
        """Whether points lie inside the room's bounding box."""
        x = np.asarray(x)
        y = np.asarray(y)
        return (x >= 0) & (x <= self.width) & (y >= 0) & (y <= self.height)

    def clearance(self, points) -> np.ndarray:
        """Distance from each point to the nearest wall."""
        return point_segment_distance(points, self.walls)

    def to_dict(self) -> dict:
        """The map as the JSON-ready dictionary of the map file format."""
        return {
            "name": self.name,
            "size": list(self.size),
            "walls": self.walls.tolist(),
            "joists": self.joists.to_dict(),
            "beacon": None if self.beacon is None else self.beacon.tolist(),
            "route": self.route.tolist(),
            "start": self.start.tolist(),
        }


def _number(value, key):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise ValueError(f"map key '{key}': expected a finite number, got {value!r}")
    return float(value)


def _number_list(value, key, length=None):
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"map key '{key}': expected a list of numbers, got {value!r}")
    if length is not None and len(value) != length:
        raise ValueError(f"map key '{key}': expected {length} numbers, got {len(value)} ({value!r})")
    return [_number(v, key) for v in value]


def map_from_dict(data: dict) -> WorldMap:
    """Build and validate a :class:`WorldMap` from a map-file dictionary.

    Raises
    ------
    ValueError
        Naming the offending key and value: unknown or missing keys, numbers
        that are not finite, walls of zero length, a start outside the room,
        a route leg through a wall, a beacon outside the room.
    """
    if not isinstance(data, dict):
        raise ValueError(f"a map must be a JSON object, got {type(data).__name__}")
    unknown = sorted(set(data) - set(MAP_KEYS))
    if unknown:
        raise ValueError(f"map key '{unknown[0]}' is not known; expected one of {', '.join(MAP_KEYS)}")
    for key in REQUIRED_KEYS:
        if key not in data:
            raise ValueError(f"map key '{key}' is missing")
    w, h = _number_list(data["size"], "size", 2)
    if w <= 0 or h <= 0:
        raise ValueError(f"map key 'size': width and height must be > 0, got {data['size']!r}")
    if not isinstance(data["walls"], list) or not data["walls"]:
        raise ValueError(f"map key 'walls': expected a non-empty list of [x1, y1, x2, y2], got {data['walls']!r}")
    walls = []
    for i, wall in enumerate(data["walls"]):
        seg = _number_list(wall, f"walls[{i}]", 4)
        if seg[0] == seg[2] and seg[1] == seg[3]:
            raise ValueError(f"map key 'walls[{i}]': a wall needs two different end points, got {wall!r}")
        walls.append(seg)
    joists_raw = data["joists"]
    if not isinstance(joists_raw, dict):
        raise ValueError(f"map key 'joists': expected an object with spacing, width, offset, angle, got {joists_raw!r}")
    jkeys = {"spacing", "width", "offset", "angle"}
    extra = sorted(set(joists_raw) - jkeys)
    if extra:
        raise ValueError(f"map key 'joists.{extra[0]}' is not known; expected spacing, width, offset, angle")
    try:
        joists = JoistLayout(**{k: joists_raw[k] for k in joists_raw})
    except ValueError as exc:
        raise ValueError(f"map key '{exc}'") from None
    beacon = data.get("beacon")
    if beacon is not None:
        beacon = _number_list(beacon, "beacon", 2)
        if not (0 <= beacon[0] <= w and 0 <= beacon[1] <= h):
            raise ValueError(f"map key 'beacon': {beacon!r} lies outside the {w:g} x {h:g} room")
    if not isinstance(data["route"], list) or len(data["route"]) < 2:
        raise ValueError(f"map key 'route': expected at least two [x, y] waypoints, got {data['route']!r}")
    route = [_number_list(p, f"route[{i}]", 2) for i, p in enumerate(data["route"])]
    start = _number_list(data["start"], "start", 3)
    if not (0 < start[0] < w and 0 < start[1] < h):
        raise ValueError(f"map key 'start': ({start[0]:g}, {start[1]:g}) lies outside the {w:g} x {h:g} room")
    for i, p in enumerate(route):
        if not (0 < p[0] < w and 0 < p[1] < h):
            raise ValueError(f"map key 'route[{i}]': {p!r} lies outside the {w:g} x {h:g} room")
    walls_arr = np.asarray(walls)
    for i in range(len(route) - 1):
        if segments_intersect(route[i], route[i + 1], walls_arr):
            raise ValueError(f"map key 'route': the leg from route[{i}] {route[i]!r} to route[{i + 1}] {route[i + 1]!r} crosses a wall")
    name = data.get("name", "custom")
    if not isinstance(name, str):
        raise ValueError(f"map key 'name': expected a string, got {name!r}")
    return WorldMap(size=(w, h), walls=walls_arr, joists=joists, beacon=beacon, route=np.asarray(route), start=np.asarray(start), name=name)


def load_map_file(path) -> WorldMap:
    """Read and validate a JSON map file.

    Raises
    ------
    ValueError
        If the file is missing, is not JSON, or fails validation; the message
        names the file.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"map file '{path}' does not exist (use default, tight, rotated or a JSON map file)")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"map file '{path}' is not valid JSON: {exc.msg} at line {exc.lineno}") from None
    try:
        return map_from_dict(data)
    except ValueError as exc:
        raise ValueError(f"map file '{path}': {exc}") from None


def save_map_file(world: WorldMap, path) -> None:
    """Write ``world`` as a JSON map file that :func:`load_map_file` reads back."""
    Path(path).write_text(json.dumps(world.to_dict(), indent=2) + "\n")
