"""The robot lab (thesis §2.2.1, §3.2): sensor calibration and controllers for the lab's robot."""

from msslam_teach.lab.calibration import (
    CircleFit,
    fit_circle,
    gyro_bias,
    hard_iron_offset,
    magnetometer_heading,
    simulate_gyro_rates,
    simulate_magnetometer_rotation,
)

__all__ = [
    "CircleFit",
    "fit_circle",
    "gyro_bias",
    "hard_iron_offset",
    "magnetometer_heading",
    "simulate_gyro_rates",
    "simulate_magnetometer_rotation",
]
