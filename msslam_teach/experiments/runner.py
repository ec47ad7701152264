"""The one experiment runner: a named experiment on one seed, and the same as a sweep task.

Every experiment of the book is named by the thesis figure it reproduces,
one naming scheme for both kinds:

* Ch. 4's joist-learning figures (``"4.5"`` ... ``"4.23"``, ``"4.23-rotated"``):
  :class:`~msslam_teach.learning.experiments.JoistExperiment`, run by
  :func:`~msslam_teach.learning.experiments.run_joist`;
* Ch. 6's and App. C's FastSLAM figures (``"6.4"`` ... ``"6.9"``, ``"C.2"``,
  ``"C.3"``) and the table rows: :class:`~msslam_teach.slam.experiments.SlamExperiment`,
  run by :func:`~msslam_teach.experiments.slam_runs.run_slam`.

``run_experiment(experiment, seed, **options)`` runs either and returns its
run object, whose ``metrics`` is a flat dict of numbers;
:class:`ExperimentTask` is the picklable ``seed -> metrics`` that the one
sweep (:func:`msslam_teach.experiments.sweep.sweep`) runs over seeds.
Simulated runs of any registered method (``--method``) are
:func:`~msslam_teach.experiments.simulate.simulate_run` and its task
:class:`~msslam_teach.experiments.simulate.SimulationTask`.

:func:`run` (and :class:`RunResult`) is the thesis' main loop that drives
an algorithm over a robot source (:mod:`msslam_teach.io.loop`), named here
for the book.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from msslam_teach.io.loop import RunResult, run


def experiment_names() -> list:
    """Every named experiment: the Ch. 4 figures, then the FastSLAM figures."""
    from msslam_teach.learning.experiments import EXPERIMENTS
    from msslam_teach.slam.experiments import FIGURES

    return list(EXPERIMENTS) + list(FIGURES)


def get_experiment(experiment, **overrides):
    """The experiment named ``experiment`` (a figure: ``"4.7"``, ``"C.3"``), or ``experiment`` itself.

    ``overrides`` replace fields of a joist-learning experiment; a SLAM
    experiment takes its options when it is run instead.
    """
    from msslam_teach.learning.experiments import EXPERIMENTS, JoistExperiment
    from msslam_teach.learning.experiments import get_experiment as joist_experiment
    from msslam_teach.slam.experiments import FIGURES, SlamExperiment

    if isinstance(experiment, JoistExperiment) or (isinstance(experiment, str) and experiment.removeprefix("fig").removeprefix("Fig. ").strip() in EXPERIMENTS):
        return joist_experiment(experiment, **overrides)
    if isinstance(experiment, SlamExperiment) or (isinstance(experiment, str) and experiment in FIGURES):
        if overrides:
            raise ValueError(f"a SLAM experiment takes its options when it is run, not as fields: {', '.join(overrides)}")
        return FIGURES[experiment] if isinstance(experiment, str) else experiment
    raise ValueError(f"unknown experiment {experiment!r}; expected one of {', '.join(experiment_names())}")


def run_experiment(experiment, seed=None, progress: bool = False, **options):
    """Run ``experiment`` (an experiment or its figure name) on one seed.

    Parameters
    ----------
    experiment : str, JoistExperiment or SlamExperiment
    seed : int, optional
        The experiment's own default seed for a joist-learning figure, 0
        for a SLAM one.
    progress : bool
        tqdm bars.
    **options
        A joist-learning experiment's fields to change (``encoding="bin"``,
        ``max_epochs=200``); for a SLAM experiment what
        :func:`~msslam_teach.experiments.slam_runs.run_slam` takes
        (``particles``, ``fusion``, ``map``, ``noise``, ``recorder``,
        ``kidnap_config``, ``hooks`` and FastSLAM fields).

    Returns
    -------
    JoistRun or SlamRun
        Both have ``metrics``, a flat dict of the run's figures.
    """
    from msslam_teach.learning.experiments import JoistExperiment, run_joist

    if isinstance(experiment, JoistExperiment) or (isinstance(experiment, str) and not _is_slam_name(experiment)):
        return run_joist(get_experiment(experiment, **options), seed=seed, progress=progress)
    from msslam_teach.experiments.slam_runs import run_slam

    return run_slam(get_experiment(experiment), 0 if seed is None else seed, progress=progress, **options)


def _is_slam_name(name: str) -> bool:
    from msslam_teach.slam.experiments import FIGURES

    return name in FIGURES


@dataclass(frozen=True)
class ExperimentTask:
    """A picklable ``seed -> metrics`` of :func:`run_experiment` for the sweep's process pool.

    Booleans in the metrics (``detected``, ``recovered``) become 0.0 / 1.0
    so the sweep can summarize them as rates.
    """

    experiment: object
    options: dict = field(default_factory=dict)

    def __call__(self, seed: int) -> dict:
        result = run_experiment(self.experiment, seed, **dict(self.options))
        return {k: (float(v) if isinstance(v, (bool, np.bool_)) else v) for k, v in result.metrics.items()}


__all__ = ["ExperimentTask", "RunResult", "experiment_names", "get_experiment", "run", "run_experiment"]
