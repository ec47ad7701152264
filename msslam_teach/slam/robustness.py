"""Robustness: sensor failure and the kidnapped robot (thesis App. C.2, C.3).

**Sensor failure.** A failed sensor simply stops producing readings (the
simulator's ``SimConfig(failures={"ir": (40, None)})``); the filter fuses
whatever still arrives and resumes with the sensor's map, kept by every
particle, if it comes back. Nothing in the filter has to change; what this
module adds is scoring a run before and after the failure (thesis Table C.2).

**Kidnapped robot.** The robot is carried somewhere else without telling
the filter. :class:`KidnapMonitor`, a FastSLAM hook, detects it with the
thesis' feature ratio (App. C.2: "monitored the ratio between observed
features and expected observed features ... a count can ensure consecutive
trials are all above a threshold"): every step it counts, averaged over the
predicted particles,

* the IR landmarks each particle expected to see (in view, not occluded)
  and those it missed, and
* one expected feature per known-map sensor (the joist under the robot, the
  beacon's bearing, the compass heading), missed where the particle's
  likelihood for the reading is below ``surprise``,

and declares a kidnapping when the missed fraction stays above
``threshold`` for ``patience`` steps: the feature-miss member of the
kidnap-detector family (:mod:`msslam_teach.localization.kidnap`, one
convention for all: a kidnapping is evidence above a threshold, settings
:class:`~msslam_teach.localization.kidnap.FeatureMissConfig`). It then recovers as the thesis
does: new particles are drawn in proportion to the combined probability
map of the joist and light sensors (their ``likelihood_grid`` at the
compass heading, summed as in Alg. 5), and every new particle keeps a copy
of the best particle's IR landmark map, which is in world coordinates and
still right.
"""

from __future__ import annotations

import numpy as np

from msslam_teach import seeds
from msslam_teach.localization.kidnap import FeatureMissConfig, FeatureMissDetector
from msslam_teach.metrics import kidnap_recovery, position_errors


# -- sensor failure ----------------------------------------------------------------
def failure_metrics(estimates, truth, first_step: int) -> dict:
    """MSE and max error before and after a failure at step ``first_step`` (thesis Table C.2).

    Parameters
    ----------
    estimates, truth : (T, 3) arrays
    first_step : int
        Index of the first step without the failed sensor (``SimConfig``
        counts steps from 0, as the estimates are indexed).

    Returns
    -------
    dict
        ``mse_before, max_before, mse_after, max_after`` (in², in).
    """
    err = position_errors(estimates, truth)
    first_step = int(first_step)
    if not 0 < first_step < err.size:
        raise ValueError(f"failure step {first_step} must split the run's {err.size} steps (1 .. {err.size - 1})")
    before, after = err[:first_step], err[first_step:]
    return {
        "mse_before": float(np.mean(before**2)),
        "max_before": float(before.max()),
        "mse_after": float(np.mean(after**2)),
        "max_after": float(after.max()),
    }


# -- kidnapping ------------------------------------------------------------------------
def feature_ratio(slam, surprise: float = 0.1, known_sensors=("joist", "light", "compass"), map_feature_weight: float = 1.0):
    """Missed and expected features of the last step, averaged over the particles.

    Returns
    -------
    missed, expected : float
        Mean over the (predicted) particles of the number of features each
        expected and missed: IR landmarks in view, plus ``map_feature_weight``
        per known-map reading, missed where the likelihood at the particle
        is below ``surprise``.
    """
    P = slam.particles.n
    missed = np.zeros(P)
    expected = np.zeros(P)
    ir = slam.sensors.get("ir")
    if ir is not None and getattr(ir, "last", None) is not None and "ir" in slam.last_weights:
        expected += ir.last.expected
        missed += ir.last.missed
    for name in known_sensors:
        lw = slam.last_weights.get(name)
        if lw is None:
            continue
        have = ~np.isnan(lw)
        expected += map_feature_weight * have
        with np.errstate(invalid="ignore"):
            missed += map_feature_weight * (have & (np.exp(lw) < surprise))
    return float(missed.mean()), float(expected.mean())


def recovery_map(slam, scan, grid=None, rule: str = "sum", heading: float | None = None, sensors=("joist", "light")):
    """The combined joist + light probability map for re-seeding the particles (App. C.2).

    Parameters
    ----------
    slam : FastSLAM
    scan : Scan
        The current readings.
    grid : GridSpec, optional
        1-inch cells over the room by default.
    rule : str
        ``sum`` (Alg. 5) or ``product``.
    heading : float, optional
        The heading the maps assume; the compass reading if there is one,
        else the filter's estimate.
    sensors : tuple of str
        Whose maps to combine: the thesis' joist and light; adding ``ir``
        includes the IR probability map of the heaviest particle's learned
        landmarks (any sensor with a probability map can join, App. C.2).

    Returns
    -------
    (ny, nx) ndarray or None
        None if no sensor with a known map has a reading.
    """
    from msslam_teach.sensing.base import GridSpec

    grid = grid or GridSpec.for_world(slam.world)
    if heading is None:
        heading = _heading(slam, scan)
    maps = []
    for name in sensors:
        reading = scan.get(name)
        algo = slam.sensors.get(name)
        if reading is None or algo is None or not hasattr(algo, "likelihood_grid"):
            continue
        if hasattr(algo, "maps"):  # a learned landmark map: the heaviest particle's
            m = algo.likelihood_grid(reading, grid, heading=heading, particle=int(np.argmax(slam.particles.log_w)))
        else:
            m = algo.likelihood_grid(reading, grid, heading=heading)
        m = np.asarray(m, dtype=float)
        if np.all(np.isnan(m)):
            continue
        maps.append(np.nan_to_num(m, nan=0.0))
    if not maps:
        return None
    if rule == "sum":
        return np.sum(maps, axis=0)
    return np.prod(maps, axis=0)


def _heading(slam, scan) -> float:
    compass = scan.get("compass")
    if compass is not None:
        return float(compass.data)
    return float(slam.estimate()[2])


def draw_from_map(prob, grid, n: int, rng: np.random.Generator, heading: float, heading_sigma: float) -> np.ndarray:
    """``n`` poses with positions drawn in proportion to ``prob`` (cells jittered uniformly)."""
    p = np.where(np.isfinite(prob), np.maximum(prob, 0.0), 0.0).ravel()
    if not p.sum() > 0:
        raise ValueError("the recovery probability map is zero everywhere: no cell to draw particles from")
    idx = rng.choice(p.size, size=n, p=p / p.sum())
    iy, ix = np.unravel_index(idx, (grid.ny, grid.nx))
    x = grid.x0 + (ix + rng.random(n)) * grid.cell
    y = grid.y0 + (iy + rng.random(n)) * grid.cell
    th = heading + heading_sigma * rng.standard_normal(n)
    return np.column_stack([x, y, th])


class KidnapMonitor:
    """Detect a kidnapping by the feature ratio and recover from the probability map.

    Use it as a FastSLAM hook: ``make_fastslam(..., hooks=[KidnapMonitor()])``
    or ``slam.hooks.append(monitor)``. The detection is a
    :class:`~msslam_teach.localization.kidnap.FeatureMissDetector`.

    Attributes
    ----------
    ratios : list of float
        Missed / expected features at each step (NaN when nothing was
        expected): the detector's evidence.
    detections : list of int
        Steps (0-based, like the estimates) at which a kidnapping was declared.
    """

    def __init__(self, config: FeatureMissConfig | None = None, rng=None):
        self.detector = FeatureMissDetector(config)
        self.config = self.detector.config
        self.rng = seeds.generator(rng)
        self.ratios = self.detector.evidence
        self.detections = self.detector.detections

    def attach(self, slam) -> None:
        """Share the filter's random stream (so the run stays one seed)."""
        self.rng = np.random.default_rng(slam.rng.integers(2**63))

    def __call__(self, slam, control, scan) -> None:
        missed, expected = feature_ratio(slam, self.config.surprise, map_feature_weight=self.config.map_feature_weight)
        if self.detector.update(slam.steps - 1, missed, expected) and self.config.recover:
            self.recover(slam, scan)

    def recover(self, slam, scan) -> bool:
        """Re-seed every particle from the combined probability map; False if no map sensor read."""
        from msslam_teach.sensing.base import GridSpec

        grid = GridSpec.for_world(slam.world)
        heading = _heading(slam, scan)
        prob = recovery_map(slam, scan, grid, self.config.rule, heading, self.config.map_sensors)
        if prob is None:
            return False
        poses = draw_from_map(prob, grid, slam.particles.n, self.rng, heading, self.config.heading_sigma)
        slam.reinitialize(poses)
        return True


def kidnap_outcome(estimates, truth, kidnap_step: int, detections, tolerance: float = 5.0, hold: int = 3) -> dict:
    """Score a kidnapped run: was it detected, and when did the estimate re-converge?

    Parameters
    ----------
    estimates, truth : (T, 3) arrays
    kidnap_step : int
        The step at which the robot was carried off (``SimConfig.kidnap[0]``).
    detections : list of int
        Steps at which the monitor declared a kidnapping.
    tolerance : float
        Re-converged means a position error below this, in.
    hold : int
        ... for ``hold`` steps in a row (:func:`~msslam_teach.metrics.converged_index`).

    Returns
    -------
    dict
        ``detected`` (bool: a detection at or after the kidnapping),
        ``false_alarms`` (detections before it), ``steps_to_detect``,
        ``steps_to_converge`` (from the kidnapping, searched from it whether or not
        it was detected: :func:`~msslam_teach.metrics.kidnap_recovery`; NaN if never),
        ``recovered`` (detected and re-converged).
    """
    s = kidnap_recovery(position_errors(estimates, truth), kidnap_step, detections, tolerance=tolerance, hold=hold)  # the one score
    detect, back = s["detection_delay"], s["reconverge_delay"]
    return {
        "detected": detect is not None,
        "false_alarms": int(s["false_alarms"]),
        "steps_to_detect": float("nan") if detect is None else float(detect),
        "steps_to_converge": float("nan") if back is None else float(back),
        "recovered": detect is not None and back is not None,
    }
