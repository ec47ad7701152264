"""The three built-in rooms: ``default``, ``tight`` and ``rotated``.

All three share one 100 x 100 in room (after thesis Fig. 3.9): an L-shaped
wall off the left side, a free-standing box right of centre and a V-shaped
wall left of centre, so the room has no symmetry and the IR scanner sees
corners from most of the route. The closed route (64 steps of 5 in) runs its
vertical legs straight across the joists and its bottom leg along the middle
of one joist, as thesis App. C uses for joist following. The maps differ only
in their joists (thesis §4.3.2): 16/2 (default), 9/1 (tight) and 12/2 at 45°
(rotated).
"""

from __future__ import annotations

import numpy as np

from msslam_teach.world.joists import JoistLayout
from msslam_teach.world.maps import WorldMap, load_map_file

_ROOM = 100.0

_WALLS = [
    # the room
    [0, 0, 100, 0],
    [100, 0, 100, 100],
    [100, 100, 0, 100],
    [0, 100, 0, 0],
    # L-shaped wall off the left side
    [0, 72, 25, 72],
    [25, 72, 25, 82],
    # free-standing box
    [58, 28, 72, 28],
    [72, 28, 72, 42],
    [72, 42, 58, 42],
    [58, 42, 58, 28],
    # V-shaped wall
    [20, 40, 30, 30],
    [30, 30, 40, 40],
]

# Bottom leg y = 10 runs along the joist band 9 <= y < 11 of the default map.
_ROUTE = [[10, 10], [10, 60], [45, 60], [45, 90], [90, 90], [90, 10], [10, 10]]
_START = [10.0, 10.0, np.pi / 2]
_BEACON = [80.0, 80.0]

_JOISTS = {
    "default": JoistLayout(spacing=16.0, width=2.0, offset=9.0, angle=0.0),
    "tight": JoistLayout(spacing=9.0, width=1.0, offset=0.0, angle=0.0),
    "rotated": JoistLayout(spacing=12.0, width=2.0, offset=0.0, angle=np.pi / 4),
}

BUILTIN_MAPS = tuple(_JOISTS)


def builtin_map(name: str) -> WorldMap:
    """One of the built-in rooms by name (``default``, ``tight``, ``rotated``)."""
    if name not in _JOISTS:
        raise ValueError(f"unknown built-in map {name!r}; expected one of {', '.join(BUILTIN_MAPS)}")
    return WorldMap(
        size=(_ROOM, _ROOM),
        walls=np.asarray(_WALLS, dtype=float),
        joists=_JOISTS[name],
        beacon=np.asarray(_BEACON),
        route=np.asarray(_ROUTE, dtype=float),
        start=np.asarray(_START),
        name=name,
    )


def load_map(spec) -> WorldMap:
    """A built-in map by name, a map file by path, or a :class:`WorldMap` as is."""
    if isinstance(spec, WorldMap):
        return spec
    spec = str(spec)
    if spec in _JOISTS:
        return builtin_map(spec)
    if not spec.endswith(".json"):
        raise ValueError(f"map {spec!r} is neither a built-in map ({', '.join(BUILTIN_MAPS)}) nor a .json map file")
    return load_map_file(spec)
