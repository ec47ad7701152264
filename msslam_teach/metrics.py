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


CONVERGENCE_TOLERANCE = 5.0
"""Position error (in) under which a filter is on the robot."""
CONVERGENCE_HOLD = 3
"""Steps in a row the error must stay under :data:`CONVERGENCE_TOLERANCE`."""
CONVERGENCE_WITHIN = 20
"""Steps an unknown start may take to count as converged in the book's and the CLI's counts."""


def converged_index(errors, start: int = 0, tolerance: float = CONVERGENCE_TOLERANCE, hold: int = CONVERGENCE_HOLD):
    """The one definition of convergence used by the book, the command line and the bench.

    A filter has converged at step ``t`` (0-based, like the estimates) when
    its position error is below ``tolerance`` at ``t`` and the ``hold - 1``
    steps after it; a run that ends sooner cannot show it. This returns the
    first such ``t >= start``, or None.

    Parameters
    ----------
    errors : (T,) array
        Position error after each step, in.
    start : int
        The first step that may count (a kidnapping's step, say).
    tolerance : float
    hold : int
    """
    e = np.asarray(errors, dtype=float)
    if hold < 1:
        raise ValueError(f"hold must be >= 1 step, got {hold!r}")
    good = e[int(start):] < tolerance
    if good.size < hold:
        return None
    runs = np.lib.stride_tricks.sliding_window_view(good, hold).all(axis=1)
    hits = np.flatnonzero(runs)
    return None if hits.size == 0 else int(start) + int(hits[0])


def converged_step(errors, **kw):
    """The step (1-based, as a person counts them) at which the run converged, or None (see :func:`converged_index`)."""
    i = converged_index(errors, **kw)
    return None if i is None else i + 1
