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
    good = e[int(start) :] < tolerance
    if good.size < hold:
        return None
    runs = np.lib.stride_tricks.sliding_window_view(good, hold).all(axis=1)
    hits = np.flatnonzero(runs)
    return None if hits.size == 0 else int(start) + int(hits[0])


def converged_step(errors, **kw):
    """The step (1-based, as a person counts them) at which the run converged, or None (see :func:`converged_index`)."""
    i = converged_index(errors, **kw)
    return None if i is None else i + 1


def kidnap_recovery(errors, kidnap_step: int, detections, tolerance: float = CONVERGENCE_TOLERANCE, hold: int = CONVERGENCE_HOLD) -> dict:
    """The one score of a kidnapped run, for every filter: when was it detected, when was the filter back on the robot?

    Convergence is searched from the kidnapping itself (:func:`converged_index`
    with ``start=kidnap_step``), not from the first alarm, so a filter that
    finds the robot again without raising an alarm (random injection) is
    scored the same way as one that is reset by its detector, and the delay
    does not depend on which detector ran.

    Parameters
    ----------
    errors : (T,) array
        Position error after each step (in); steps count from 0, like the
        simulator's ``step_index``.
    kidnap_step : int
        The simulator's kidnap step (the robot is moved at its start).
    detections : sequence of int
        Steps (from 0) at which the detector raised the alarm.
    tolerance, hold : float, int
        As for :func:`converged_index`.

    Returns
    -------
    dict
        ``detection_delay`` (steps from the kidnapping to the first alarm at
        or after it; None if none), ``false_alarms`` (alarms before it) and
        ``reconverge_delay`` (steps from the kidnapping to the first step
        that starts ``hold`` steps under ``tolerance``; None if never).
    """
    k = int(kidnap_step)
    if k < 0:
        raise ValueError(f"kidnap step must be a whole number >= 0, got {kidnap_step!r}")
    alarms = [int(s) for s in detections]
    after = [s for s in alarms if s >= k]
    t = converged_index(errors, start=k, tolerance=tolerance, hold=hold)
    return {
        "detection_delay": (after[0] - k) if after else None,
        "false_alarms": sum(1 for s in alarms if s < k),
        "reconverge_delay": None if t is None else t - k,
    }
