"""Running the SLAM experiments: one seed, a thesis table over many seeds, the kidnap and failure trials (Table 6.1, C.1, C.2; Figs. 6.4–6.13, C.2, C.3).

The experiments themselves (rows, the thesis' numbers, how their knobs map
onto FastSLAM, how a run is scored) are configuration in
:mod:`msslam_teach.slam.experiments`. Here :func:`run_slam` runs one on one
seed (what :func:`msslam_teach.experiments.run_experiment` calls for a
:class:`~msslam_teach.slam.experiments.SlamExperiment`), and every
many-seed function is the one sweep
(:func:`msslam_teach.experiments.sweep.sweep`) over an
:class:`~msslam_teach.experiments.runner.ExperimentTask`. :func:`table`
reports per row the mean, median and 95% confidence interval of each metric
next to the thesis' number, plus paired differences between rows over the
same seeds (the simulator draws every sensor's noise from its own stream, so
"distance" and "distance + joist" on seed 7 see the same IR noise and the
same odometry).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from msslam_teach import checks
from msslam_teach.experiments.runner import ExperimentTask
from msslam_teach.experiments.simulate import SimulationTask, simulate_run
from msslam_teach.experiments.slam_training import (
    DEVELOPMENT_DESIGNS,
    DEVELOPMENT_RECORD,
    DEVELOPMENT_SEEDS,
    FIG613_RECORD,
    FIG613_SEEDS,
    RerunComparison,
    _comparison_tables,
    development_task,
    fig613_task,
)
from msslam_teach.experiments.sweep import default_executor, paired_difference, summarize, sweep
from msslam_teach.experiments.sweep import seed_list as sweep_seeds
from msslam_teach.localization.kidnap import FeatureMissConfig
from msslam_teach.simconfig import NoiseConfig
from msslam_teach.slam.experiments import (
    COMPARISONS,
    DEFAULT_FUSION,
    FAIL_STEP,
    KIDNAP,
    SlamExperiment,
    fastslam_options,
    get_table,
    score_run,
)
from msslam_teach.slam.fastslam import DEFAULT_ESTIMATE


@dataclass
class SlamRun:
    """One seed of one experiment: the run, its metrics, and the filter."""

    experiment: SlamExperiment
    seed: int
    result: object
    metrics: dict
    slam: object
    monitor: object = None

    @property
    def estimates(self) -> np.ndarray:
        return self.result.estimates

    @property
    def truth(self) -> np.ndarray:
        return self.result.truth


def run_slam(
    experiment: SlamExperiment,
    seed: int = 0,
    particles: int = 100,
    fusion: str = DEFAULT_FUSION,
    map="default",
    noise: NoiseConfig | None = None,
    recorder=None,
    progress: bool = False,
    kidnap_config: FeatureMissConfig | None = None,
    hooks=None,
    **options,
) -> SlamRun:
    """Run one experiment on one seed.

    Parameters
    ----------
    experiment : SlamExperiment
    seed : int
    particles : int
        Number of particles (thesis: 100).
    fusion : str
        Fusion rule (default product; ``sum`` is the thesis').
    map : str or WorldMap
    noise : NoiseConfig, optional
        The simulator's noise (§3.3 by default); the sensor models take
        their sigmas from it.
    recorder : Recorder, optional
    kidnap_config : FeatureMissConfig, optional
        Settings of the kidnap monitor (experiments with ``kidnap`` only).
    hooks : list, optional
        Extra FastSLAM hooks.
    options : dict
        More :class:`FastSLAMConfig` fields (override the experiment's).

    Returns
    -------
    SlamRun
        ``metrics`` has ``mse``, ``rmse``, ``max_error``, ``steps``, and for
        a failure ``mse_before`` ... ``max_after``, for a kidnapping
        ``detected``, ``steps_to_detect``, ``steps_to_converge``, ``recovered``.
    """
    noise = noise or NoiseConfig()
    opts, monitor = fastslam_options(experiment, particles, fusion, noise, recorder, kidnap_config, hooks, **options)
    result = simulate_run(
        map,
        experiment.sensors,
        seed,
        "slam",
        noise=noise,
        failures=dict(experiment.failures),
        kidnap=experiment.kidnap,
        recorder=recorder,
        progress=progress,
        method_options=opts,
    )
    metrics = score_run(experiment, result.estimates, result.truth, result.metrics, monitor)
    return SlamRun(experiment, int(seed), result, metrics, result.extras["algorithm"], monitor)


def _task(experiment, particles, fusion, map="default", noise=None, options=None) -> ExperimentTask:
    opts = {"particles": int(particles), "fusion": fusion, "map": map, "noise": noise or NoiseConfig()}
    opts.update(options or {})
    return ExperimentTask(experiment, opts)


def table(
    name: str,
    seeds=20,
    particles: int = 100,
    fusion: str = DEFAULT_FUSION,
    map="default",
    noise: NoiseConfig | None = None,
    executor=None,
    progress: bool = False,
    **options,
) -> dict:
    """Reproduce thesis table ``name`` over many seeds.

    Parameters
    ----------
    name : str
        ``6.1``, ``C.1`` or ``C.2``.
    seeds : int or sequence of int
        ``20`` means seeds 0..19.
    particles, fusion, map, noise, options
        As for :func:`run_slam`.
    executor : Executor, "serial" or None
        Passed to :func:`~msslam_teach.experiments.sweep.sweep` (None: a
        process pool with one worker per core).
    progress : bool
        tqdm bars.

    Returns
    -------
    dict
        ``config``; ``rows``: per experiment its ``label``, ``sensors``,
        ``thesis`` figures, ``summary`` (per metric: n, mean, median, std,
        ci_low, ci_high, min, max) and per-seed ``values``;
        ``comparisons``: paired differences ``a - b`` of the MSE (and the
        after-failure MSE for C.2), each with mean, CI and p-value.
    """
    rows_def = get_table(name)
    seed_list = sweep_seeds(seeds)  # checked against MAX_SEEDS before any list is built
    if not seed_list:
        raise ValueError("table needs at least one seed")
    checks.whole("particles", particles, low=1)
    noise = noise or NoiseConfig()
    own_pool = executor is None
    if own_pool:
        executor = default_executor()
    out_rows = {}
    try:
        for exp in rows_def:
            task = _task(exp, particles, fusion, map, noise, dict(options))
            res = sweep(task, seed_list, executor=executor, progress=progress, label=f"{name} {exp.name}")
            metric_keys = [k for k in res.summary if k != "steps"]
            out_rows[exp.name] = {
                "label": exp.label,
                "sensors": list(exp.sensors),
                "failures": {k: list(v) for k, v in exp.failures.items()},
                "thesis": dict(exp.thesis),
                "summary": {k: res.summary[k] for k in metric_keys},
                "values": {k: res.values(k).tolist() for k in metric_keys},
            }
    finally:
        if own_pool:
            executor.shutdown()
    comparisons = []
    metric = "mse_after" if name == "C.2" else "mse"
    for a, b in COMPARISONS[name]:
        if a in out_rows and b in out_rows:
            d = paired_difference(out_rows[a]["values"][metric], out_rows[b]["values"][metric])
            va, vb = np.mean(out_rows[a]["values"][metric]), np.mean(out_rows[b]["values"][metric])
            d.update({"a": a, "b": b, "metric": metric, "ratio": float(vb / va) if va > 0 else float("inf")})
            comparisons.append(d)
    return {
        "config": {
            "table": name,
            "seeds": seed_list,
            "particles": int(particles),
            "fusion": fusion,
            "map": map if isinstance(map, str) else getattr(map, "name", "custom"),
            "estimate": options.get("estimate", DEFAULT_ESTIMATE),
            "failure_step": FAIL_STEP if name == "C.2" else None,
        },
        "rows": out_rows,
        "comparisons": comparisons,
    }


def kidnap_trials(
    seeds=20,
    particles: int = 100,
    fusion: str = DEFAULT_FUSION,
    kidnap=KIDNAP,
    kidnap_config: FeatureMissConfig | None = None,
    executor=None,
    progress: bool = False,
    **options,
) -> dict:
    """Fig. C.3 over many seeds: how often is the kidnapping detected and recovered from?

    Returns
    -------
    dict
        ``detected``, ``recovered``, ``false_alarms`` (counts over seeds),
        summaries of ``steps_to_detect`` and ``steps_to_converge`` over the
        recovered seeds, and the per-seed rows.
    """
    seed_list = sweep_seeds(seeds)  # checked against MAX_SEEDS before any list is built
    exp = SlamExperiment("kidnap", "Kidnapped robot, all fused sensors", ("ir", "joist", "light", "compass"), kidnap=tuple(kidnap), figure="C.3")
    opts = dict(options)
    if kidnap_config is not None:
        opts["kidnap_config"] = kidnap_config
    task = _task(exp, particles, fusion, options=opts)
    res = sweep(task, seed_list, executor=executor, progress=progress, metrics=["mse", "max_error", "detected", "recovered", "false_alarms"])
    rows = res.rows
    rec = [r for r in rows if r["recovered"]]
    out = {
        "config": {
            "kidnap": list(kidnap),
            "seeds": seed_list,
            "particles": int(particles),
            "fusion": fusion,
            "resampling": getattr(options.get("resampling"), "mode", "every"),
        },
        "seeds": len(rows),
        "detected": int(sum(bool(r["detected"]) for r in rows)),
        "recovered": int(len(rec)),
        "false_alarms": int(sum(int(r["false_alarms"]) for r in rows)),
        "rows": rows,
    }
    if rec:
        out["steps_to_detect"] = summarize([r["steps_to_detect"] for r in rec])
        out["steps_to_converge"] = summarize([r["steps_to_converge"] for r in rec])
    return out


def ekf_comparison(seeds=10, executor=None, progress: bool = False, **fastslam) -> dict:
    """FastSLAM against EKF-SLAM on the same IR corners and the same seeds (thesis Ch. 6, "Why FastSLAM?").

    Returns
    -------
    dict
        ``fastslam`` and ``ekf_slam`` summaries of MSE and max error, the
        per-seed MSEs, and the paired difference ``fastslam - ekf_slam``.
    """
    seed_list = sweep_seeds(seeds)  # checked against MAX_SEEDS before any list is built
    fs = sweep(
        SimulationTask(sensors=("ir",), method="slam", method_options=dict(fastslam)),
        seed_list,
        executor=executor,
        progress=progress,
        metrics=["mse", "max_error"],
    )
    ekf = sweep(SimulationTask(sensors=("ir",), method="ekf_slam"), seed_list, executor=executor, progress=progress, metrics=["mse", "max_error"])
    return {
        "seeds": seed_list,
        "fastslam": fs.summary,
        "ekf_slam": ekf.summary,
        "values": {"fastslam": fs.values("mse").tolist(), "ekf_slam": ekf.values("mse").tolist()},
        "fastslam_minus_ekf": paired_difference(fs.values("mse"), ekf.values("mse")),
    }


def failure_sweep(
    fail_steps=(16, 24, 32, 40), seeds=20, particles: int = 100, fusion: str = DEFAULT_FUSION, executor=None, progress: bool = False, **options
) -> dict:
    """Table C.2 for several failure steps: how much do joist and light save, depending on when the IR fails?

    Returns
    -------
    dict
        Per failure step: ``distance`` and ``all`` summaries of ``mse_after``,
        their ratio of means and of medians, and the paired difference.
    """
    seed_list = sweep_seeds(seeds)  # checked against MAX_SEEDS before any list is built
    out = {}
    for step in fail_steps:
        rows = {}
        for name, sensors in (("distance", ("ir",)), ("all", ("ir", "joist", "light"))):
            exp = SlamExperiment(name, name, sensors, failures={"ir": (int(step), None)})
            rows[name] = sweep(
                _task(exp, particles, fusion, options=dict(options)),
                seed_list,
                executor=executor,
                progress=progress,
                metrics=["mse_before", "mse_after", "max_after"],
            )
        d, a = rows["distance"].values("mse_after"), rows["all"].values("mse_after")
        out[int(step)] = {
            "distance": rows["distance"].summary["mse_after"],
            "all": rows["all"].summary["mse_after"],
            "ratio_of_means": float(d.mean() / a.mean()),
            "ratio_of_medians": float(np.median(d) / np.median(a)),
            "all_minus_distance": paired_difference(a, d),
        }
    return out


def compare_rerun_designs(
    seeds=DEVELOPMENT_SEEDS, designs=DEVELOPMENT_DESIGNS, drives=("new",), true_map: bool = True, executor=None, progress: bool = False, **task_options
) -> dict:
    """The §6.3 development table: each rerun design's MSE against IR only's, paired by seed.

    Chapter 7 chooses the learned map's floor with it on
    :data:`DEVELOPMENT_SEEDS` (a second drive, ``drives=("new",)``); the
    results page runs the chosen design on the reported seeds for both
    drives (Fig. 6.13).

    Parameters
    ----------
    seeds : int or sequence of int
        ``20`` means 0..19.
    designs : sequence of RerunDesign
    drives : sequence of str
        ``new`` and/or ``same`` (see :func:`train_joist_map_from_slam`);
        one training serves all of them.
    true_map : bool
        Also run IR with the true joist map, for scale.
    executor : Executor, "serial" or None
        As for :func:`~msslam_teach.experiments.sweep.sweep` (None: a
        process pool, one worker per core). A seed takes about half a
        minute on one core, most of it the network's 1,000 epochs.
    task_options
        More :class:`RerunComparison` fields (``map``, ``max_epochs``, ...).

    Returns
    -------
    dict
        ``seeds``; ``map``: summaries of the learned maps' metrics;
        ``tables``: per drive ``ir_only`` (summary of its MSE) and ``rows``,
        the true map's first, then one per design in order, each with
        ``key``, ``label``, ``design`` (None for the true map),
        ``default``, ``mse`` (summary), ``difference`` (the paired
        difference rerun − IR only, with its 95% interval and p-value),
        ``differences`` (per seed), ``better`` (seeds where the rerun's MSE
        is below IR only's) and ``n``; and ``best``, the key of the learned
        design with the lowest mean difference.
    """
    seed_list = list(range(int(seeds))) if isinstance(seeds, (int, np.integer)) else [int(s) for s in seeds]
    if not seed_list:
        raise ValueError("compare_rerun_designs needs at least one seed")
    task = RerunComparison(designs=tuple(designs), drives=tuple(drives), true_map=bool(true_map), **task_options)
    res = sweep(task, seed_list, executor=executor, progress=progress)
    return _comparison_tables(task, res.seeds, res.rows)


def record_development_runs(path=DEVELOPMENT_RECORD, seeds=DEVELOPMENT_SEEDS, executor=None, progress: bool = True):
    """Run :func:`development_task` on ``seeds`` and write every seed's row to ``path`` (JSON).

    ``python -m msslam_teach.experiments.slam_runs`` does this for the library's
    record. Returns the path.
    """
    task = development_task()
    res = sweep(task, list(seeds), executor=executor, progress=progress)
    record = {
        "what": "chapter 7 (§6.3) development runs: RerunComparison per seed, MSE in in²",
        "designs": [d.key for d in task.designs],
        "drives": list(task.drives),
        "seeds": list(res.seeds),
        "rows": res.rows,
    }
    Path(path).write_text(json.dumps(record, indent=1) + "\n")
    return Path(path)


def _library_commit() -> dict:
    """The library's git commit and its uncommitted files (empty outside a git checkout)."""
    import subprocess

    here = Path(__file__).resolve().parents[1]

    def git(*args):
        try:
            return subprocess.run(["git", *args], cwd=here, capture_output=True, text=True, check=True).stdout.rstrip("\n")
        except (OSError, subprocess.CalledProcessError):
            return ""

    dirty = [line[3:] for line in git("status", "--porcelain", "--", ".").splitlines() if line[3:].endswith(".py")]
    return {"commit": git("rev-parse", "HEAD"), "uncommitted": dirty}


def record_fig613_runs(path=FIG613_RECORD, seeds=FIG613_SEEDS, executor=None, progress: bool = True):
    """Run :func:`~msslam_teach.experiments.slam_training.fig613_task` on ``seeds`` and write every seed's row to ``path`` (JSON),
    with the library commit it ran at. Returns the path."""
    task = fig613_task()
    library = _library_commit()  # when the runs start
    res = sweep(task, list(seeds), executor=executor, progress=progress, label="Fig. 6.13")
    record = {
        "what": "chapter 7 Fig. 6.13 runs on the reported seeds: RerunComparison per seed, MSE in in²",
        "designs": [d.key for d in task.designs],
        "drives": list(task.drives),
        "seeds": list(res.seeds),
        **library,
        "rows": res.rows,
    }
    Path(path).write_text(json.dumps(record, indent=1) + "\n")
    return Path(path)


if __name__ == "__main__":  # python -m msslam_teach.experiments.slam_runs [PATH]: rerecord chapter 7's development runs
    import sys

    print(record_development_runs(sys.argv[1] if len(sys.argv) > 1 else DEVELOPMENT_RECORD))
