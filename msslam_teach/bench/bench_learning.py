"""Joist-network training speed (issue: learning the joist map, thesis Ch. 4).

One training run as in thesis §4.3.1: bin encoding (200 inputs), 2,000
uniform perfect samples on the default map, at most 1,000 epochs with early
stopping. A second figure times a run forced to all 1,000 epochs (patience
larger than the limit), the worst case of the same training.
"""

from __future__ import annotations

import time

from msslam_teach.learning.experiments import run_experiment


def run(quick: bool = False) -> dict:
    t0 = time.perf_counter()
    r = run_experiment("4.7", seed=0)
    wall = time.perf_counter() - t0
    out = {
        "encoding": "bin",
        "samples": r.experiment.samples,
        "bin_run_seconds": r.train.seconds,
        "bin_run_wall_seconds": wall,
        "bin_run_epochs": r.train.epochs,
        "bin_run_grid_accuracy": r.accuracy["grid"],
        "seconds_per_epoch": r.train.seconds / max(1, r.train.epochs),
    }
    epochs = 100 if quick else 1000
    full = run_experiment("4.7", seed=0, max_epochs=epochs, patience=epochs + 1)
    out[f"bin_{epochs}_epochs_seconds"] = full.train.seconds
    out["full_run_epochs"] = full.train.epochs
    return out
