"""Named SLAM experiments for the thesis' tables and figures (Table 6.1, C.1, C.2; Figs. 6.4–6.13, C.2, C.3).

Each :class:`SlamExperiment` is one row of a table (or one figure): which
sensors the filter uses, what fails or happens to the robot, and the
thesis' single-run figure beside it. This module is the configuration:
the rows, the thesis' numbers, how an experiment's knobs map onto the
filter (:func:`fastslam_options`) and how a run is scored
(:func:`score_run`). Running them is the experiment layer's:
``run_experiment(FIGURES["C.3"], seed=0)`` or ``run_experiment("C.3")``
(:func:`msslam_teach.experiments.run_experiment`) runs one seed, and
:func:`msslam_teach.experiments.slam_runs.table` a whole table over many
seeds with the one sweep.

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

from msslam_teach.localization.kidnap import FeatureMissConfig
from msslam_teach.simconfig import NoiseConfig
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
are :func:`msslam_teach.experiments.slam_training.train_joist_map_from_slam`."""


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


def fastslam_options(
    experiment: SlamExperiment,
    particles: int = 100,
    fusion: str = DEFAULT_FUSION,
    noise: NoiseConfig | None = None,
    recorder=None,
    kidnap_config: FeatureMissConfig | None = None,
    hooks=None,
    **options,
):
    """The FastSLAM settings of ``experiment``: ``(method_options, monitor)``.

    ``options`` are more :class:`~msslam_teach.slam.fastslam.FastSLAMConfig`
    fields (they override the experiment's); the sensor models take their
    sigmas from ``noise`` (§3.3 by default). A kidnapped experiment gets a
    :class:`~msslam_teach.slam.robustness.KidnapMonitor` (with
    ``kidnap_config``) among its hooks; ``monitor`` is it, or None.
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
    return opts, monitor


def score_run(experiment: SlamExperiment, estimates, truth, metrics: dict, monitor=None) -> dict:
    """A run's metrics: the trajectory's (``metrics``), and for a failure ``mse_before`` ... ``max_after``,
    for a kidnapping ``detected``, ``steps_to_detect``, ``steps_to_converge``, ``recovered``."""
    out = dict(metrics)
    if experiment.failures:  # the first failure's step splits the run (Table C.2 has one)
        first = next(iter(experiment.failures.values()))[0]
        out.update(failure_metrics(estimates, truth, first))
    if monitor is not None:
        out.update(kidnap_outcome(estimates, truth, experiment.kidnap[0], monitor.detections))
    return out
