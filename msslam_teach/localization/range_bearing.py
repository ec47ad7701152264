"""The range-bearing measurement model of a point landmark (thesis §6.2.1; Thrun et al., *Probabilistic Robotics*, §6.6).

One model for every filter that sees landmarks: EKF localization with known
corners (:mod:`msslam_teach.localization.kalman`), EKF-SLAM and FastSLAM's
per-particle landmark filters (:mod:`msslam_teach.slam.landmarks`). It sits
here, below both, so the localization layer does not reach up into SLAM.
"""

from __future__ import annotations

import numpy as np

from msslam_teach.world.geometry import wrap_angle


def predict_observation(poses: np.ndarray, means: np.ndarray):
    """Expected range-bearing of landmarks and the Jacobian w.r.t. the landmark.

    Parameters
    ----------
    poses : (..., 3) array
        ``[x, y, theta]``, broadcast against ``means``.
    means : (..., 2) array
        Landmark positions.

    Returns
    -------
    z_hat : (..., 2) array
        ``[range, bearing]``, bearing relative to the heading, wrapped.
    H : (..., 2, 2) array
        ``d z / d landmark`` = ``[[dx/r, dy/r], [-dy/q, dx/q]]``.
    """
    dx = means[..., 0] - poses[..., 0]
    dy = means[..., 1] - poses[..., 1]
    q = np.maximum(dx * dx + dy * dy, 1e-12)
    r = np.sqrt(q)
    z_hat = np.stack([r, wrap_angle(np.arctan2(dy, dx) - poses[..., 2])], axis=-1)
    H = np.empty(z_hat.shape[:-1] + (2, 2))
    H[..., 0, 0] = dx / r
    H[..., 0, 1] = dy / r
    H[..., 1, 0] = -dy / q
    H[..., 1, 1] = dx / q
    return z_hat, H


__all__ = ["predict_observation"]
