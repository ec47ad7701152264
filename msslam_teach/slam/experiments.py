"""Named SLAM experiments for the thesis' tables and figures (Table 6.1, C.1, C.2; Figs. 6.4–6.13, C.2, C.3).

Each :class:`SlamExperiment` is one row of a table (or one figure): which
sensors the filter uses, what fails or happens to the robot, and the
thesis' single-run figure beside it. :func:`run_experiment` runs one seed;
:func:`table` runs a whole table over many seeds with the sweep's process
pool, and reports per row the mean, median and 95% confidence interval of
each metric next to the thesis' number, plus paired differences between
rows over the same seeds.

The thesis reports one run per row; its numbers are stored in
:data:`THESIS`. Over seeds our rows are paired: the simulator draws every
sensor's noise from its own stream, so "distance" and "distance + joist"
on seed 7 see the same IR noise and the same odometry.

Defaults: 100 particles, the §3.3 noise, the weighted-mean estimate
(``estimate="kmeans"`` for the thesis' k-means rule), resampling every
step; fusion by the product rule (proper Bayes, see
:mod:`msslam_teach.localization.fusion`); pass ``fusion="sum"`` for the thesis'
sum.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from msslam_teach.experiments.simulate import simulate_run
from msslam_teach.experiments.sweep import paired_difference, summarize, sweep
from msslam_teach.experiments.sweep import seed_list as sweep_seeds
from msslam_teach.sim.config import NoiseConfig
from msslam_teach.slam.fastslam import DEFAULT_ESTIMATE
from msslam_teach.localization.kidnap import FeatureMissConfig
from msslam_teach.slam.robustness import KidnapMonitor, failure_metrics, kidnap_outcome

DEFAULT_FUSION = "product"
FAIL_STEP = 32
"""The step the distance sensor fails at in Table C.2: the middle of the 64-step route."""
KIDNAP = (60, 28)
"""Fig. C.3: before step 60 the robot is carried forward around the loop to
where the route has it at step 28 (half the route on, like ``--kidnap 60``)."""

THESIS = {
    "6.1": {
        "none": {"mse": 64.84, "max_error": 16.30},
        "distance": {"mse": 10.50, "max_error": 8.91},
        "joist": {"mse": 21.80, "max_error": 9.45},
        "distance+joist": {"mse": 8.68, "max_error": 9.60},
        "light": {"mse": 12.85, "max_error": 7.41},
        "all": {"mse": 6.83, "max_error": 6.50},
    },
    "C.1": {
        "none": {"mse": 55.14, "max_error": 16.32},
        "distance": {"mse": 16.19, "max_error": 8.4},
        "all": {"mse": 7.69, "max_error": 6.57},
    },
    "C.2": {
        "distance": {"mse_before": 7.97, "max_before": 7.46, "mse_after": 163.30, "max_after": 22.89},
        "all": {"mse_before": 8.27, "max_before": 6.86, "mse_after": 20.65, "max_after": 11.58},
    },
}
"""The thesis' single-run figures (in² and in), Tables 6.1, C.1 and C.2."""


@dataclass(frozen=True)
class SlamExperiment:
    """One configuration of the FastSLAM filter on the simulated route.

    Parameters
    ----------
    name : str
        Short key (``distance+joist``).
    label : str
        The thesis' row name ("Distance and Joist Sensors").
    sensors : tuple of str
        Sensors the filter uses (``ir`` is the thesis' "distance" sensor).
    thesis : dict
        The thesis' figure for each metric, if it reports one.
    failures : dict
        ``{sensor: (first, last)}`` failure windows (see ``SimConfig``).
    kidnap : tuple or None
        ``(step, route_step)``; with it a :class:`KidnapMonitor` runs.
    options : dict
        :class:`~msslam_teach.slam.fastslam.FastSLAMConfig` overrides.
    figure : str
        The thesis figure showing this run, if any.
    """

    name: str
    label: str
    sensors: tuple
    thesis: dict = field(default_factory=dict)
    failures: dict = field(default_factory=dict)
    kidnap: tuple | None = None
    options: dict = field(default_factory=dict)
    figure: str = ""


def _row(table, name, label, sensors, figure="", **kw):
    return SlamExperiment(name, label, tuple(sensors), dict(THESIS.get(table, {}).get(name, {})), figure=figure, **kw)


TABLES = {
    "6.1": (
        _row("6.1", "none", "No Sensors", (), "6.4"),
        _row("6.1", "distance", "Distance Sensor Only", ("ir",), "6.5"),
        _row("6.1", "joist", "Joist Sensor Only", ("joist",), "6.6"),
        _row("6.1", "distance+joist", "Distance and Joist Sensors", ("ir", "joist"), "6.7"),
        _row("6.1", "light", "Light Sensor Only", ("light",), "6.8"),
        _row("6.1", "all", "All Sensors", ("ir", "joist", "light"), "6.9"),
    ),
    "C.1": (
        _row("C.1", "none", "No Sensors", (), "C.1"),
        _row("C.1", "distance", "Distance Sensor Only", ("ir",), "C.1"),
        _row("C.1", "all", "All Sensors", ("ir", "joist", "light"), "C.1"),
    ),
    "C.2": (
        _row("C.2", "distance", "Distance Sensor Only", ("ir",), "C.2", failures={"ir": (FAIL_STEP, None)}),
        _row("C.2", "all", "All Sensors", ("ir", "joist", "light"), "C.2", failures={"ir": (FAIL_STEP, None)}),
    ),
}
"""The rows of each table, in the thesis' order."""

COMPARISONS = {
    "6.1": (
        ("distance+joist", "distance"),
        ("all", "distance"),
        ("all", "distance+joist"),
        ("distance", "none"),
        ("joist", "none"),
        ("light", "none"),
        ("distance", "light"),
        ("light", "joist"),
    ),
    "C.1": (("distance", "none"), ("all", "distance")),
    "C.2": (("all", "distance"),),
}
"""Paired differences reported by :func:`table`: ``(a, b)`` is ``a - b`` in MSE
(negative: ``a`` is better) over the same seeds."""

FIGURES = {
    "6.4": TABLES["6.1"][0],
    "6.5": TABLES["6.1"][1],
    "6.6": TABLES["6.1"][2],
    "6.7": TABLES["6.1"][3],
    "6.8": TABLES["6.1"][4],
    "6.9": TABLES["6.1"][5],
    "C.2": TABLES["C.2"][1],
    "C.3": SlamExperiment("kidnap", "Kidnapped robot, all fused sensors", ("ir", "joist", "light", "compass"), kidnap=KIDNAP, figure="C.3"),
}
"""Single-run figures. Figs. 6.10–6.13 (training the joist map during SLAM)
are :func:`msslam_teach.slam.training.train_joist_map_from_slam`."""


def parse_resampling(spec):
    """``"every"``, ``"ess"``, ``"ess:0.3"``, ``"interval:3"`` or ``"interval:3:0.5"`` → a :class:`ResamplingPolicy`.

    The optional third part of ``interval`` is the weight filter's memory:
    1 (default) accumulates the likelihoods as thesis eq. 5.4, less than 1
    is the IIR low-pass of §6.1.2. None stays None.
    """
    from msslam_teach.localization.particles import ResamplingPolicy

    if spec is None or isinstance(spec, ResamplingPolicy):
        return spec
    mode, _, arg = str(spec).partition(":")
    try:
        if mode == "every" and not arg:
            return ResamplingPolicy("every")
        if mode == "ess":
            return ResamplingPolicy("ess", ess_fraction=float(arg) if arg else 0.5)
        if mode == "interval" and arg:
            steps, _, memory = arg.partition(":")
            return ResamplingPolicy("interval", interval=int(steps), memory=float(memory) if memory else 1.0)
    except ValueError as exc:
        raise ValueError(f"resampling {spec!r}: {exc}") from None
    raise ValueError(f"resampling {spec!r}: expected every, ess, ess:FRACTION, interval:STEPS or interval:STEPS:MEMORY")


def experiment_names() -> list:
    return sorted({e.name for rows in TABLES.values() for e in rows} | {"kidnap"})


def get_table(name: str) -> tuple:
    """The experiments of table ``name`` (``6.1``, ``C.1``, ``C.2``)."""
    if name not in TABLES:
        raise ValueError(f"unknown table {name!r}; expected one of {', '.join(TABLES)}")
    return TABLES[name]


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


def run_experiment(experiment: SlamExperiment, seed: int = 0, particles: int = 100, fusion: str = DEFAULT_FUSION, map="default",
                   noise: NoiseConfig | None = None, recorder=None, progress: bool = False, kidnap_config: FeatureMissConfig | None = None,
                   hooks=None, **options) -> SlamRun:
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
    opts = dict(experiment.options)
    opts.update(options)
    opts["particles"] = particles
    opts["fusion"] = fusion
    sensor_options = dict(opts.pop("sensor_options", {}) or {})
    sensor_options.setdefault("noise", noise)
    opts["sensor_options"] = sensor_options
    all_hooks = list(hooks or [])
    monitor = None
    if experiment.kidnap is not None:
        monitor = KidnapMonitor(kidnap_config)
        all_hooks.append(monitor)
    opts["hooks"] = all_hooks
    if recorder is not None:
        opts["recorder"] = recorder  # the filter adds particles and landmarks, the runner estimates and truth
    result = simulate_run(map, experiment.sensors, seed, "slam", noise=noise, failures=dict(experiment.failures), kidnap=experiment.kidnap,
                          recorder=recorder, progress=progress, method_options=opts)
    metrics = dict(result.metrics)
    for sensor, (first, _last) in experiment.failures.items():
        metrics.update(failure_metrics(result.estimates, result.truth, first))
        break
    if monitor is not None:
        metrics.update(kidnap_outcome(result.estimates, result.truth, experiment.kidnap[0], monitor.detections))
    return SlamRun(experiment, int(seed), result, metrics, result.extras["algorithm"], monitor)


@dataclass(frozen=True)
class SlamTask:
    """A picklable ``seed -> metrics`` task for the sweep's process pool."""

    experiment: SlamExperiment
    particles: int = 100
    fusion: str = DEFAULT_FUSION
    map: str = "default"
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    options: dict = field(default_factory=dict)

    def __call__(self, seed: int) -> dict:
        run = run_experiment(self.experiment, seed, self.particles, self.fusion, self.map, self.noise, **dict(self.options))
        return {k: (float(v) if isinstance(v, (bool, np.bool_)) else v) for k, v in run.metrics.items()}


def table(name: str, seeds=20, particles: int = 100, fusion: str = DEFAULT_FUSION, map="default", noise: NoiseConfig | None = None,
          executor=None, progress: bool = False, **options) -> dict:
    """Reproduce thesis table ``name`` over many seeds.

    Parameters
    ----------
    name : str
        ``6.1``, ``C.1`` or ``C.2``.
    seeds : int or sequence of int
        ``20`` means seeds 0..19.
    particles, fusion, map, noise, options
        As for :func:`run_experiment`.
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
    if isinstance(particles, bool) or not isinstance(particles, (int, np.integer)) or particles < 1:
        raise ValueError(f"particles must be a whole number >= 1, got {particles!r}")
    noise = noise or NoiseConfig()
    own_pool = executor is None
    if own_pool:
        from msslam_teach.experiments.sweep import default_executor

        executor = default_executor()
    out_rows = {}
    try:
        for exp in rows_def:
            task = SlamTask(exp, int(particles), fusion, map, noise, dict(options))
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
        "config": {"table": name, "seeds": seed_list, "particles": int(particles), "fusion": fusion, "map": map if isinstance(map, str) else getattr(map, "name", "custom"),
                   "estimate": options.get("estimate", DEFAULT_ESTIMATE), "failure_step": FAIL_STEP if name == "C.2" else None},
        "rows": out_rows,
        "comparisons": comparisons,
    }


def kidnap_trials(seeds=20, particles: int = 100, fusion: str = DEFAULT_FUSION, kidnap=KIDNAP, kidnap_config: FeatureMissConfig | None = None,
                  executor=None, progress: bool = False, **options) -> dict:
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
    task = SlamTask(exp, int(particles), fusion, options=opts)
    res = sweep(task, seed_list, executor=executor, progress=progress, metrics=["mse", "max_error", "detected", "recovered", "false_alarms"])
    rows = res.rows
    rec = [r for r in rows if r["recovered"]]
    out = {
        "config": {"kidnap": list(kidnap), "seeds": seed_list, "particles": int(particles), "fusion": fusion,
                   "resampling": getattr(options.get("resampling"), "mode", "every")},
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


@dataclass(frozen=True)
class MethodTask:
    """Picklable ``seed -> metrics`` of any registered method on the simulated route."""

    method: str
    sensors: tuple = ("ir",)
    map: str = "default"
    options: dict = field(default_factory=dict)

    def __call__(self, seed: int) -> dict:
        return dict(simulate_run(self.map, self.sensors, seed, self.method, method_options=dict(self.options)).metrics)


def ekf_comparison(seeds=10, executor=None, progress: bool = False, **fastslam_options) -> dict:
    """FastSLAM against EKF-SLAM on the same IR corners and the same seeds (thesis Ch. 6, "Why FastSLAM?").

    Returns
    -------
    dict
        ``fastslam`` and ``ekf_slam`` summaries of MSE and max error, the
        per-seed MSEs, and the paired difference ``fastslam - ekf_slam``.
    """
    seed_list = sweep_seeds(seeds)  # checked against MAX_SEEDS before any list is built
    fs = sweep(MethodTask("slam", ("ir",), options=dict(fastslam_options)), seed_list, executor=executor, progress=progress, metrics=["mse", "max_error"])
    ekf = sweep(MethodTask("ekf_slam", ("ir",)), seed_list, executor=executor, progress=progress, metrics=["mse", "max_error"])
    return {
        "seeds": seed_list,
        "fastslam": fs.summary,
        "ekf_slam": ekf.summary,
        "values": {"fastslam": fs.values("mse").tolist(), "ekf_slam": ekf.values("mse").tolist()},
        "fastslam_minus_ekf": paired_difference(fs.values("mse"), ekf.values("mse")),
    }


def failure_sweep(fail_steps=(16, 24, 32, 40), seeds=20, particles: int = 100, fusion: str = DEFAULT_FUSION, executor=None, progress: bool = False, **options) -> dict:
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
            rows[name] = sweep(SlamTask(exp, int(particles), fusion, options=dict(options)), seed_list, executor=executor, progress=progress,
                               metrics=["mse_before", "mse_after", "max_after"])
        d, a = rows["distance"].values("mse_after"), rows["all"].values("mse_after")
        out[int(step)] = {
            "distance": rows["distance"].summary["mse_after"],
            "all": rows["all"].summary["mse_after"],
            "ratio_of_means": float(d.mean() / a.mean()),
            "ratio_of_medians": float(np.median(d) / np.median(a)),
            "all_minus_distance": paired_difference(a, d),
        }
    return out
