"""Multi-sensor FastSLAM (thesis Ch. 6, App. C).

``fastslam`` the filter (§6.1, Figs. 6.1–6.3; its fusion rules are those
of every filter, :mod:`msslam_teach.localization.fusion`); ``landmarks`` the Rao-Blackwellized IR landmark EKFs (§6.2.1,
Alg. 2); ``sensors`` the sensor algorithms it owns; ``training`` learning
the joist map during SLAM (§6.3); ``robustness`` sensor failure and the
kidnapped robot (App. C); ``ekf_slam`` the EKF-SLAM baseline (§2.1.3.1);
``point_world`` the textbook point-landmark setting; ``experiments`` the
named configurations of Tables 6.1, C.1, C.2 and Figs. 6.4–6.13, C.3.
"""

from msslam_teach.localization.fusion import RULES, fuse, fuse_log
from msslam_teach.slam.fastslam import FastSLAM, FastSLAMConfig, make_fastslam
from msslam_teach.slam.landmarks import LandmarkConfig, LandmarkMaps

__all__ = ["FastSLAM", "FastSLAMConfig", "LandmarkConfig", "LandmarkMaps", "RULES", "fuse", "fuse_log", "make_fastslam"]
