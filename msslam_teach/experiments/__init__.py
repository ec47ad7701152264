"""Metrics, the runner, multi-seed sweeps and baselines."""

from msslam_teach.experiments.baselines import DeadReckoning
from msslam_teach.experiments.methods import METHODS, get_method, method_names
from msslam_teach.metrics import heading_errors, position_errors, trajectory_metrics
from msslam_teach.experiments.runner import RunResult, run
from msslam_teach.experiments.simulate import SimulationTask, parse_sensors, simulate_run
from msslam_teach.experiments.sweep import SweepResult, paired_difference, summarize, sweep

__all__ = [
    "METHODS",
    "DeadReckoning",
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
    "simulate_run",
    "summarize",
    "sweep",
    "trajectory_metrics",
]
