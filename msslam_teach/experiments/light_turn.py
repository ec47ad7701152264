"""Alg. 10 run on the simulated robot: scan, then turn until the light tracker says so (thesis App. A.3).

The tracker (:class:`~msslam_teach.localization.light_turn.TurnTracker`)
filters the light readings it is given; this experiment makes them with the
simulated light sensor (:mod:`msslam_teach.sim.light_scan`) while the
simulated wheels slip.
"""

from __future__ import annotations

import numpy as np

from msslam_teach import checks, seeds
from msslam_teach.localization.light_turn import TurnTracker, TurnTrackerConfig
from msslam_teach.sim.light_scan import LightScanConfig, light_reading, light_scan


def track_turn(
    target: float,
    pose,
    sources,
    rate: float = float(np.deg2rad(3.0)),
    slip_sigma: float = 0.15,
    scan_config: LightScanConfig | None = None,
    config: TurnTrackerConfig | None = None,
    rng: np.random.Generator | None = None,
    max_steps: int = 1000,
    walls=None,
) -> dict:
    """Simulate Alg. 10: scan, then turn at a commanded rate until the tracker says ``target``.

    The true turn per interval is the commanded ``rate`` times
    ``1 + N(0, slip_sigma²)`` (wheel slip makes the rate inconsistent, App.
    A.3), so integrating the commands alone drifts.

    Parameters
    ----------
    target : float
        Wanted turn, rad (> 0, counter-clockwise).
    pose : (3,) array
        Where the robot turns in place.
    sources : sequence of LightSource
    rate : float
        Commanded turn per interval, rad.
    slip_sigma : float
        Relative slip of each interval.
    scan_config : LightScanConfig, optional
    config : TurnTrackerConfig, optional
    rng : numpy.random.Generator
    max_steps : int

    Returns
    -------
    dict
        ``true_turn`` and ``estimate`` (rad) when the tracker stopped,
        ``commanded`` (the turn the commands alone add up to), ``steps``,
        and the per-step ``history`` of ``(true, estimate)``.
    """
    rng = seeds.generator(rng)  # None: seed 0, the one default
    target = float(target)
    if not np.isfinite(target) or target <= 0:
        raise ValueError(f"target turn must be a finite angle > 0 rad, got {target!r}")
    checks.positive("turn rate (rad per interval)", rate)
    checks.non_negative("slip_sigma", slip_sigma)
    scan_config = scan_config or LightScanConfig()
    pose = np.asarray(pose, dtype=float)
    light_map = light_scan(pose, sources, scan_config, rng, walls)
    tracker = TurnTracker(light_map, config, rng)
    true, est, history = 0.0, 0.0, []
    steps = 0
    while est < target and steps < max_steps:
        true += rate * (1.0 + slip_sigma * rng.standard_normal())
        here = pose + np.array([0.0, 0.0, true])
        est = tracker.step(rate, light_reading(here, sources, scan_config, rng, walls))
        steps += 1
        history.append((true, est))
    return {"true_turn": true, "estimate": est, "commanded": steps * rate, "steps": steps, "history": np.asarray(history)}


__all__ = ["track_turn"]
