"""Multi-sensor FastSLAM (thesis Ch. 6, App. C): the filter, IR landmarks, sensors, robustness, EKF-SLAM."""

from msslam_teach.slam.fastslam import FastSLAM, FastSLAMConfig, make_fastslam
from msslam_teach.slam.fusion import RULES, fuse_log_weights, fuse_weights
from msslam_teach.slam.landmarks import LandmarkConfig, LandmarkMaps

__all__ = ["FastSLAM", "FastSLAMConfig", "LandmarkConfig", "LandmarkMaps", "RULES", "fuse_log_weights", "fuse_weights", "make_fastslam"]
