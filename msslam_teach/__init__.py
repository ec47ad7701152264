"""msslam-teach: robot localization and multi-sensor SLAM, taught from
Oliver (2015), *Robot Localization Using Unconventional Sensors*.

The package is organised one room per idea (see the book's preface):

``world``        maps, walls, corners, floor joists, the light beacon, routes
``sim``          the simulated robot and its sensors (thesis §3.3)
``io``           robot sources: simulator, log replay (and the lab's serial robot)
``experiments``  metrics, the runner, multi-seed sweeps, baselines
``viz``          the recorder (thesis §3.1.3), plots and widget panels
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
