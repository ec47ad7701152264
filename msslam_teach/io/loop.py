"""The thesis' main loop (§3.1): drive any algorithm over any RobotSource.

The loop is the plumbing: it sends the requested controls to the source,
hands what actually happened and the scan to the algorithm, and keeps the
estimates and, where the source knows it, the truth. It sits beside the
:class:`~msslam_teach.io.source.RobotSource` contract, below every filter,
so a filter's own experiments (FastSLAM training its joist map) can drive
it too; :mod:`msslam_teach.experiments.runner` names it for the book.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from msslam_teach.io.types import Control
from msslam_teach.metrics import trajectory_metrics


@dataclass
class RunResult:
    """The outcome of one run.

    Attributes
    ----------
    estimates : (T, 3) array
        The algorithm's estimate after each step.
    truth : (T, 3) array or None
        The true pose after each step, if the source knows it.
    controls : list of Control
    metrics : dict
        :func:`trajectory_metrics` of the run (empty without truth).
    """

    estimates: np.ndarray
    truth: np.ndarray | None
    controls: list = field(default_factory=list)
    metrics: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)


def run(algorithm, source, controls=None, log=None, recorder=None, progress: bool = False, max_steps: int | None = None) -> RunResult:
    """Run ``algorithm`` on ``source`` for every requested control.

    Parameters
    ----------
    algorithm : object with ``step(control, scan)`` and ``estimate()``
    source : RobotSource
    controls : list of (turn, drive), optional
        The requests; by default the source's :meth:`planned_controls`.
    log : LogWriter, optional
        Every step is written to it as it happens.
    recorder : Recorder, optional
        Receives ``estimate`` after each step; drawn at the end.
    progress : bool
        Show a tqdm progress bar.
    max_steps : int, optional
        Stop after this many steps.
    """
    if controls is None:
        controls = source.planned_controls()
        if controls is None:
            raise ValueError("the source has no planned route: pass controls=[(turn, drive), ...]")
    controls = list(controls)
    if max_steps is not None:
        controls = controls[:max_steps]
    estimates, truths, done = [], [], []
    if progress:
        from tqdm.auto import tqdm  # imported only when asked for: it costs a tenth of a second

        controls = tqdm(controls, desc="steps", leave=False)
    for turn_req, drive_req in controls:
        turn = source.turn(turn_req)
        drive = source.drive(drive_req)
        scan = source.scan()
        control = Control(turn=turn, drive=drive, turn_requested=turn_req, drive_requested=drive_req)
        truth = source.true_pose()
        if log is not None:
            log.write_step(control, scan, truth)
        algorithm.step(control, scan)
        est = np.asarray(algorithm.estimate(), dtype=float)
        estimates.append(est)
        done.append(control)
        if truth is not None:
            truths.append(truth)
        if recorder is not None:
            recorder.add("estimate", est)
            if truth is not None:
                recorder.add("true_pose", truth)
            recorder.step()
    est = np.asarray(estimates).reshape(-1, 3)
    truth_arr = np.asarray(truths).reshape(-1, 3) if len(truths) == len(estimates) and truths else None
    metrics = trajectory_metrics(est, truth_arr) if truth_arr is not None else {}
    if recorder is not None:
        recorder.finish()
    return RunResult(estimates=est, truth=truth_arr, controls=done, metrics=metrics)


__all__ = ["RunResult", "run"]
