"""The experiment layer: the one runner (named experiments, the main loop), the one sweep, simulated runs and baselines."""

from msslam_teach.experiments.baselines import DeadReckoning
from msslam_teach.experiments.methods import METHODS, get_method, method_names
from msslam_teach.experiments.runner import ExperimentTask, RunResult, run, run_experiment
from msslam_teach.experiments.sweep import SweepResult, paired_difference, summarize, sweep
from msslam_teach.metrics import heading_errors, position_errors, trajectory_metrics

__all__ = [
    "METHODS",
    "DeadReckoning",
    "ExperimentTask",
    "RunResult",
    "SimulationTask",
    "SweepResult",
    "get_method",
    "heading_errors",
    "method_names",
    "paired_difference",
    "parse_sensors",
    "position_errors",
    "run",
    "run_experiment",
    "simulate_run",
    "summarize",
    "sweep",
    "trajectory_metrics",
]

_LAZY = {"SimulationTask", "parse_sensors", "simulate_run"}
"""Names of :mod:`msslam_teach.experiments.simulate`, imported on first use: it imports the simulator
and with it every sensor model, which the command line's parser (``experiments.methods``) must not."""


def __getattr__(name):
    if name in _LAZY:
        from msslam_teach.experiments import simulate

        return getattr(simulate, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
