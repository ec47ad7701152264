"""The simulated robot and its sensors (thesis §3.3)."""

from msslam_teach.sim.config import NoiseConfig, SimConfig
from msslam_teach.sim.robot import Simulator
from msslam_teach.sim.route import RoutePlan, plan_route
from msslam_teach.sim.sensors import compass_heading, ir_scan, joist_reading, light_bearing

__all__ = [
    "NoiseConfig",
    "RoutePlan",
    "SimConfig",
    "Simulator",
    "compass_heading",
    "ir_scan",
    "joist_reading",
    "light_bearing",
    "plan_route",
]
