"""Robot sources (thesis §3.1.1): the contract, the data types, logs."""

from msslam_teach.io.log import LogError, LogReplay, LogWriter, read_log
from msslam_teach.io.source import RobotSource
from msslam_teach.io.types import SCAN_SENSORS, SENSORS, Control, RangeScan, Reading, Scan

__all__ = [
    "SCAN_SENSORS",
    "SENSORS",
    "Control",
    "LogError",
    "LogReplay",
    "LogWriter",
    "RangeScan",
    "Reading",
    "RobotSource",
    "Scan",
    "read_log",
]
