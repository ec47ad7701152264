"""The simulated robot and its sensors (thesis §3.3).

Its settings (:class:`~msslam_teach.simconfig.NoiseConfig`,
:class:`~msslam_teach.simconfig.SimConfig`) live in
:mod:`msslam_teach.simconfig` and the route geometry
(:func:`~msslam_teach.world.route.plan_route`) in
:mod:`msslam_teach.world.route`, below the filters, which read them without
depending on the simulator.
"""

from msslam_teach.sim.robot import Simulator
from msslam_teach.sim.sensors import compass_heading, ir_scan, joist_reading, light_bearing

__all__ = [
    "Simulator",
    "compass_heading",
    "ir_scan",
    "joist_reading",
    "light_bearing",
]
