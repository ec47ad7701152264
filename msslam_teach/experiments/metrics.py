"""How far an estimate is from the truth (the figures of thesis Table 6.1)."""

from __future__ import annotations

import numpy as np

from msslam_teach.world.geometry import wrap_angle


def position_errors(estimates, truth) -> np.ndarray:
    """Euclidean position error at each step, inches.

    Parameters
    ----------
    estimates, truth : (T, 3) or (T, 2) arrays
    """
    est = np.asarray(estimates, dtype=float)
    tru = np.asarray(truth, dtype=float)
    if est.shape[0] != tru.shape[0]:
        raise ValueError(f"estimates have {est.shape[0]} steps but truth has {tru.shape[0]}")
    return np.hypot(est[:, 0] - tru[:, 0], est[:, 1] - tru[:, 1])


def heading_errors(estimates, truth) -> np.ndarray:
    """Absolute wrapped heading error at each step, radians."""
    est = np.asarray(estimates, dtype=float)
    tru = np.asarray(truth, dtype=float)
    return np.abs(wrap_angle(est[:, 2] - tru[:, 2]))


def trajectory_metrics(estimates, truth) -> dict:
    """MSE (in², mean of squared position error), RMSE (in), max error (in),
    mean heading error (rad) and the number of steps."""
    err = position_errors(estimates, truth)
    if err.size == 0:
        raise ValueError("cannot score an empty trajectory")
    mse = float(np.mean(err**2))
    out = {"mse": mse, "rmse": float(np.sqrt(mse)), "max_error": float(err.max()), "steps": int(err.size)}
    est = np.asarray(estimates)
    if est.shape[1] >= 3 and np.asarray(truth).shape[1] >= 3:
        out["heading_error"] = float(heading_errors(estimates, truth).mean())
    return out
