"""The recorder (thesis §3.1.3), plain plotting functions and widget panels."""

from msslam_teach.viz.plots import ErrorView, MapView, plot_errors, plot_map, plot_particles, plot_paths, plot_pose, plot_scan
from msslam_teach.viz.recorder import MODES, Recorder, Visualization

__all__ = [
    "MODES",
    "ErrorView",
    "MapView",
    "Recorder",
    "Visualization",
    "plot_errors",
    "plot_map",
    "plot_particles",
    "plot_paths",
    "plot_pose",
    "plot_scan",
]
