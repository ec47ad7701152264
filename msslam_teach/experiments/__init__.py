"""The experiment layer: the one runner (named experiments, the main loop), the one sweep, simulated runs and baselines."""

from msslam_teach.experiments.baselines import DeadReckoning
from msslam_teach.experiments.methods import METHODS, get_method, method_names
from msslam_teach.experiments.runner import ExperimentTask, RunResult, run, run_experiment
from msslam_teach.experiments.simulate import SimulationTask, parse_sensors, simulate_run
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
