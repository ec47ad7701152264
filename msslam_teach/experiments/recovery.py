"""Finding the robot over many seeds: the unknown start and the kidnapped robot of the particle filter.

Thesis §5.2.2.3 (Figs. 5.13–5.15) starts the particle filter of Ch. 5 with no
idea where the robot is; App. C.3.3 (Fig. C.3) carries the robot off without
telling the filter. The thesis shows one run of each. Here each is a
picklable ``seed -> metrics`` task for :func:`~msslam_teach.experiments.sweep.sweep`
and a function that runs it over seeds and counts:

* :func:`unknown_start_trials`: after how many steps the filter is on the
  robot (:func:`~msslam_teach.metrics.converged_index`: within
  5 in for 3 steps in a row), and on how many seeds within 20 steps;
* :func:`kidnap_trials`: whether and when the kidnap detector fires
  (:class:`~msslam_teach.localization.kidnap.LikelihoodRatioDetector`), false alarms
  before the jump, and how many steps after the jump the filter is back on
  the robot (:func:`~msslam_teach.metrics.kidnap_recovery`, the score
  FastSLAM's kidnapping shares).

Book chapter *Particle filters*; FastSLAM's kidnapped robot (Fig. C.3) is
:func:`msslam_teach.experiments.slam_runs.kidnap_trials`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from msslam_teach.experiments.simulate import simulate_run
from msslam_teach.experiments.sweep import summarize, sweep
from msslam_teach.metrics import CONVERGENCE_HOLD, CONVERGENCE_TOLERANCE, CONVERGENCE_WITHIN, converged_index, kidnap_recovery, position_errors

PF_KIDNAP = (32, 48)
"""Book chapter 5's kidnapping: before step 32 the robot is carried to where the route has it at step 48."""


@dataclass(frozen=True)
class UnknownStartTask:
    """``seed -> metrics`` of the particle filter started with no idea where the robot is (§5.2.2.3).

    The filter spreads its particles over the free space and draws a tenth
    of them from the fused probability map while the cloud is spread out
    (``make_pf``'s default with ``unknown_start``).

    Returns
    -------
    dict
        ``steps_to_converge`` (0-based step of convergence, -1 if never),
        ``converged`` (1.0 or 0.0), ``alarms`` (kidnap alarms raised), ``mse``.
    """

    sensors: str = "all"
    map: str = "default"
    options: dict = field(default_factory=dict)

    def __call__(self, seed: int) -> dict:
        r = simulate_run(self.map, self.sensors, int(seed), "pf", method_options={"unknown_start": True, **dict(self.options)})
        t = converged_index(position_errors(r.estimates, r.truth))
        return {
            "steps_to_converge": -1.0 if t is None else float(t),
            "converged": float(t is not None),
            "alarms": float(len(r.extras["algorithm"].kidnap_alarms)),
            "mse": float(r.metrics["mse"]),
        }


@dataclass(frozen=True)
class KidnapTask:
    """``seed -> metrics`` of the particle filter when the robot is kidnapped (App. C.3.3).

    ``kidnap = (step, route_step)``: before ``step`` the simulator carries
    the robot to where the route has it at ``route_step``.

    Returns
    -------
    dict
        ``detected`` (1.0 or 0.0), ``steps_to_detect`` (from the jump; -1 if
        never), ``false_alarms`` (alarms before the jump), ``recovered``
        (1.0 or 0.0) and ``steps_to_recover`` (from the jump to being back on
        the robot; -1 if never).
    """

    kidnap: tuple = PF_KIDNAP
    sensors: str = "all"
    map: str = "default"
    options: dict = field(default_factory=dict)

    def __post_init__(self):
        k = tuple(self.kidnap)
        if len(k) != 2 or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1 for v in k):
            raise ValueError(f"kidnap must be (step, route_step), two whole numbers >= 1, got {self.kidnap!r}")

    def __call__(self, seed: int) -> dict:
        step = int(self.kidnap[0])
        r = simulate_run(self.map, self.sensors, int(seed), "pf", kidnap=tuple(self.kidnap), method_options=dict(self.options))
        out = kidnap_recovery(
            position_errors(r.estimates, r.truth), step, r.extras["algorithm"].kidnap_alarms, tolerance=CONVERGENCE_TOLERANCE, hold=CONVERGENCE_HOLD
        )
        detect, back = out["detection_delay"], out["reconverge_delay"]
        return {
            "detected": float(detect is not None),
            "steps_to_detect": -1.0 if detect is None else float(detect),
            "false_alarms": float(out["false_alarms"]),
            "recovered": float(back is not None),
            "steps_to_recover": -1.0 if back is None else float(back),
        }


def _seeds(seeds) -> list:
    out = list(range(int(seeds))) if isinstance(seeds, (int, np.integer)) else [int(s) for s in seeds]
    if not out:
        raise ValueError("trials need at least one seed")
    return out


def _summary_of(rows, key, where):
    vals = [r[key] for r in rows if r[where]]
    return summarize(vals) if vals else None


def unknown_start_trials(seeds=20, within: int = CONVERGENCE_WITHIN, executor=None, progress: bool = False, **task) -> dict:
    """The unknown start over many seeds (Figs. 5.13–5.15).

    Parameters
    ----------
    seeds : int or sequence of int
        ``20`` means 0..19.
    within : int
        Steps a run may take to count as found (20, the thesis' Fig. 5.14).
    executor : Executor, "serial" or None
        As for :func:`~msslam_teach.experiments.sweep.sweep`.
    task : dict
        :class:`UnknownStartTask` fields.

    Returns
    -------
    dict
        ``seeds`` (count), ``within``, ``found_within`` (seeds converged by
        step ``within``), ``converged`` (seeds converged at all),
        ``steps_to_converge`` (summary over the converged seeds, steps
        counted from 1 as a person counts them), ``false_alarms`` (kidnap
        alarms raised, summed) and the per-seed ``rows``.
    """
    if isinstance(within, bool) or not isinstance(within, (int, np.integer)) or within < 1:
        raise ValueError(f"within must be a whole number of steps >= 1, got {within!r}")
    res = sweep(UnknownStartTask(**task), _seeds(seeds), executor=executor, progress=progress)
    rows = res.rows
    steps = np.array([r["steps_to_converge"] for r in rows])
    done = steps >= 0
    return {
        "seeds": len(rows),
        "within": int(within),
        "found_within": int(np.sum(done & (steps + 1 <= within))),
        "converged": int(done.sum()),
        "steps_to_converge": summarize(steps[done] + 1) if done.any() else None,
        "alarms": int(sum(r["alarms"] for r in rows)),
        "rows": rows,
    }


def kidnap_trials(seeds=20, kidnap=PF_KIDNAP, executor=None, progress: bool = False, **task) -> dict:
    """The particle filter's kidnapped robot over many seeds (App. C.3.3).

    Returns
    -------
    dict
        ``seeds``, ``kidnap``, ``detected``, ``recovered``, ``false_alarms``
        (counts over the seeds), ``steps_to_detect`` and ``steps_to_recover``
        (summaries over the seeds where it happened, in steps after the
        jump), and the per-seed ``rows``.
    """
    res = sweep(KidnapTask(tuple(kidnap), **task), _seeds(seeds), executor=executor, progress=progress)
    rows = res.rows
    return {
        "seeds": len(rows),
        "kidnap": list(kidnap),
        "detected": int(sum(r["detected"] for r in rows)),
        "recovered": int(sum(r["recovered"] for r in rows)),
        "false_alarms": int(sum(r["false_alarms"] for r in rows)),
        "steps_to_detect": _summary_of(rows, "steps_to_detect", "detected"),
        "steps_to_recover": _summary_of(rows, "steps_to_recover", "recovered"),
        "rows": rows,
    }


__all__ = ["PF_KIDNAP", "KidnapTask", "UnknownStartTask", "kidnap_trials", "unknown_start_trials"]
