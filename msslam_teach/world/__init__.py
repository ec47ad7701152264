"""The robot's world: walls and corners, floor joists, a light beacon, a route."""

from msslam_teach.world.builtin import BUILTIN_MAPS, builtin_map, load_map
from msslam_teach.world.geometry import point_segment_distance, ray_cast, segments_intersect, wrap_angle
from msslam_teach.world.joists import JoistLayout
from msslam_teach.world.maps import WorldMap, load_map_file, map_from_dict, save_map_file

__all__ = [
    "BUILTIN_MAPS",
    "JoistLayout",
    "WorldMap",
    "builtin_map",
    "load_map",
    "load_map_file",
    "map_from_dict",
    "point_segment_distance",
    "ray_cast",
    "save_map_file",
    "segments_intersect",
    "wrap_angle",
]
