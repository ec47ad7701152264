"""Joist-network training speed (issue: learning the joist map, thesis Ch. 4).

One training run as in thesis §4.3.1: bin encoding (200 inputs), 2,000
uniform perfect samples on the default map, at most 1,000 epochs with early
stopping (the thesis' setting, and the Must-show: under 20 s on two cores).
A second figure times a run forced to all 1,000 epochs (patience larger than
the limit), the worst case of the same training; ``quick`` forces 100.
Both record plain and balanced grid accuracy (the balanced one decides, see
:mod:`msslam_teach.learning.experiments`). A third times the Fig. 4.23 run
(1-D bins on noisy path data), which always trains the whole budget because
path experiments do not stop early
(:attr:`~msslam_teach.learning.experiments.JoistExperiment.stop_patience`);
``quick`` caps it at 100 epochs.
"""

from __future__ import annotations

import time

from msslam_teach.experiments.runner import run_experiment


def run(quick: bool = False) -> dict:
    t0 = time.perf_counter()
    r = run_experiment("4.7", seed=0)
    wall = time.perf_counter() - t0
    out = {
        "encoding": "bin",
        "samples": r.experiment.samples,
        "batch_size": r.experiment.batch_size,
        "early_stopped_seconds": r.train.seconds,
        "early_stopped_wall_seconds": wall,
        "early_stopped_epochs": r.train.epochs,
        "early_stopped_grid_accuracy": r.accuracy["grid"],
        "early_stopped_balanced_accuracy": r.accuracy["balanced"],
        "ms_per_epoch": 1000.0 * r.train.seconds / max(1, r.train.epochs),
    }
    epochs = 100 if quick else 1000
    cpu0 = time.process_time()
    full = run_experiment("4.7", seed=0, max_epochs=epochs, patience=epochs + 1)
    out[f"forced_{epochs}_epochs_seconds"] = full.train.seconds
    # CPU time of this process for the whole run (data, training, scoring): what the run costs
    # when other jobs share the cores and stretch its wall-clock time
    out[f"forced_{epochs}_epochs_cpu_seconds"] = time.process_time() - cpu0
    out["forced_epochs"] = full.train.epochs
    out["forced_ms_per_epoch"] = 1000.0 * full.train.seconds / max(1, full.train.epochs)
    out["forced_balanced_accuracy"] = full.accuracy["balanced"]
    cpu0 = time.process_time()
    path = run_experiment("4.23", seed=0, **({"max_epochs": 100} if quick else {}))
    out["path_1d_seconds"] = path.train.seconds
    out["path_1d_cpu_seconds"] = time.process_time() - cpu0
    out["path_1d_epochs"] = path.train.epochs
    out["path_1d_best_epoch"] = path.train.best_epoch
    out["path_1d_crossings_accuracy"] = path.accuracy["crossings"]
    return out
