"""The FastSLAM chapters' runs with the book's knobs (book chapters 7 and 8; thesis Ch. 6, App. C).

Every run goes through the one runner,
:func:`msslam_teach.experiments.runner.run_experiment`, and every seed sweep
through the one sweep, :func:`msslam_teach.experiments.sweep.sweep`. The
knobs are mapped onto the filter by :func:`msslam_teach.slam.book_runs.book_options`;
each run comes back as a :class:`~msslam_teach.slam.book_runs.BookRun` with
its per-step clouds (:class:`~msslam_teach.slam.book_runs.History`).
The figures are :mod:`msslam_teach.viz.slam_plots`, the panels
:mod:`msslam_teach.viz.slam_panels`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from msslam_teach.experiments.runner import run_experiment
from msslam_teach.experiments.simulate import simulate_run
from msslam_teach.experiments.sweep import sweep
from msslam_teach.slam.book_runs import (
    SLAM_SENSORS,
    BookRun,
    History,
    book_options,
    book_run,
    config_name,
    joist_leg,
    sensor_tuple,
    shifted_joists,
    track_errors,
)
from msslam_teach.slam.experiments import TABLES, SlamExperiment
from msslam_teach.world.builtin import load_map


def run_slam(
    sensors=SLAM_SENSORS,
    seed: int = 0,
    particles: int = 100,
    fusion: str = "product",
    sensor_weights: dict | None = None,
    ir_sigma: float = 1.0,
    encoder_sigma: float = 1.0,
    failures: dict | None = None,
    kidnap=None,
    kidnap_config=None,
    map="default",
    recorder=None,
    name: str | None = None,
    **options,
) -> BookRun:
    """Run the library's FastSLAM once on the simulated route (through :func:`~msslam_teach.experiments.runner.run_experiment`) and keep every step.

    Parameters
    ----------
    sensors : sequence of str or str
        Which sensors the filter uses (``"ir,joist"`` works too; ``()`` is
        the thesis' "no sensors" run).
    seed : int
    particles : int
        Number of particles (thesis: 100).
    fusion : str
        ``product`` (the library's default), ``sum`` (the thesis'),
        ``mean`` or ``median``.
    sensor_weights : dict, optional
        The central weight table ``{sensor: c_s}`` (thesis §6.1.2).
    ir_sigma, encoder_sigma : float
        The simulator's IR range noise (in) and encoder noise per 5-in step
        (in); the filter assumes the same (:func:`~msslam_teach.slam.book_runs.book_options`).
    failures : dict, optional
        ``{sensor: (first_step, last_step or None)}`` (App. C.3.2).
    kidnap : (step, route_step), optional
        Carry the robot off before ``step`` (App. C.3.3); a
        :class:`~msslam_teach.slam.robustness.KidnapMonitor` then runs.
    kidnap_config : LikelihoodRatioConfig, optional
    map : str or WorldMap
    recorder : Recorder, optional
        The store of the run's steps (e.g. ``Recorder(mode="movie")``; a fresh one per run).
    name : str, optional
        Label; by default from the sensors.
    options : dict
        More :class:`~msslam_teach.slam.fastslam.FastSLAMConfig` fields.

    Returns
    -------
    BookRun
    """
    sensors = sensor_tuple(sensors)
    noise, opts = book_options(ir_sigma, encoder_sigma, sensor_weights, **options)
    label = name or config_name(sensors)
    exp = SlamExperiment(label, label, sensors, failures=dict(failures or {}), kidnap=None if kidnap is None else tuple(kidnap))
    world = load_map(map)
    history = History(recorder)
    hooks = list(opts.pop("hooks", None) or []) + [history]
    run = run_experiment(
        exp, int(seed), particles=particles, fusion=fusion, map=world, noise=noise, recorder=history, kidnap_config=kidnap_config, hooks=hooks, **opts
    )
    return BookRun(
        label,
        sensors,
        int(seed),
        dict(run.metrics),
        run.estimates,
        run.truth,
        run.slam,
        run.monitor,
        history.kept("particles"),
        history.kept("landmarks"),
        dict(exp.failures),
        exp.kidnap,
        world,
        list(history.scans),
    )


def run_configurations(configs=None, seed: int = 0, **kw) -> dict:
    """One :func:`run_slam` per configuration of thesis Table 6.1, ``{name: BookRun}``.

    Parameters
    ----------
    configs : sequence of SlamExperiment, optional
        Default: the rows of Table 6.1 (``TABLES["6.1"]``).
    """
    rows = TABLES["6.1"] if configs is None else configs
    return {e.name: run_slam(e.sensors, seed=seed, name=e.name, failures=dict(e.failures), **kw) for e in rows}


def slam_run(
    sensors=SLAM_SENSORS,
    fusion: str = "product",
    ir_weight: float = 1.0,
    joist_weight: float = 1.0,
    light_weight: float = 1.0,
    ir_sigma: float = 1.0,
    encoder_sigma: float = 1.0,
    particles: int = 100,
    seed: int = 0,
    map="default",
) -> BookRun:
    """The run :func:`plot_slam` draws (same arguments), without drawing it."""
    return run_slam(
        sensors,
        seed=seed,
        particles=int(particles),
        fusion=fusion,
        sensor_weights={"ir": float(ir_weight), "joist": float(joist_weight), "light": float(light_weight)},
        ir_sigma=ir_sigma,
        encoder_sigma=encoder_sigma,
        map=map,
    )


def failure_runs(sensors=SLAM_SENSORS, fail_step: int = 32, recover_step: int | None = None, seed: int = 0, particles: int = 100, run_slam=run_slam) -> dict:
    """The runs :func:`plot_failure_run` draws (same arguments), ``{label: BookRun}``, without drawing them.

    ``run_slam`` may be a caching stand-in with the same signature (the twins share runs that way).
    """
    sensors = sensor_tuple(sensors)
    last = None if recover_step is None or recover_step < 0 else int(recover_step)
    if last is not None and last < int(fail_step):
        raise ValueError(f"recover_step ({recover_step!r}) must be >= fail_step ({fail_step!r}) or None")
    name = config_name(sensors)
    runs = {f"{name}, no failure": run_slam(sensors, seed=seed, particles=particles)}
    runs[f"{name}, IR fails at {fail_step}"] = run_slam(sensors, seed=seed, particles=particles, failures={"ir": (int(fail_step), None)})
    if last is not None:
        runs[f"{name}, IR fails at {fail_step}, back after {last}"] = run_slam(sensors, seed=seed, particles=particles, failures={"ir": (int(fail_step), last)})
    return runs


def kidnap_run(threshold: float = 0.6, consecutive: int = 2, rule: str = "product", map_feature_weight: float = 3.0, seed: int = 0, kidnap=(60, 28)) -> BookRun:
    """The run :func:`plot_kidnap_run` draws (same arguments), without drawing it."""
    from msslam_teach.localization.kidnap import FeatureMissConfig

    cfg = FeatureMissConfig(threshold=float(threshold), patience=int(consecutive), rule=rule, map_feature_weight=float(map_feature_weight))
    return run_slam(("ir", "joist", "light", "compass"), seed=seed, kidnap=tuple(kidnap), kidnap_config=cfg, name="kidnap")


def run_ekf_slam(seed: int = 0, map="default", **options) -> BookRun:
    """The library's EKF-SLAM (``--method ekf_slam``) on the IR corners of the simulated route, as a :class:`BookRun`."""
    world = load_map(map)
    result = simulate_run(world, ("ir",), int(seed), "ekf_slam", method_options=dict(options))
    run = book_run(result, "EKF-SLAM", world, ("ir",))
    run.seed = int(seed)
    return run


# -- following a joist (App. C.3.1) --------------------------------------------------------
def joist_following(seeds=range(5), sensors_list=(("joist",), SLAM_SENSORS), shift: float = 8.0, world="default", executor="serial"):
    """Cross-track error while driving along a joist, with the real joists and with them shifted off the route.

    For every seed and sensor list, runs the default room and the same
    room with its joists moved ``shift`` in (:func:`shifted_joists`), and
    averages |cross-track error| over the steps the robot drives along a
    joist in the real room (:func:`joist_leg`; the same steps in both).
    The seeds go through the one sweep (:func:`~msslam_teach.experiments.sweep.sweep`);
    ``executor`` is its (``"serial"``: in this process; None: a process pool).

    Returns
    -------
    pandas.DataFrame
        One row per sensor list and seed: ``sensors, seed, on_joist,
        shifted, difference`` (in; ``difference = on_joist - shifted``,
        negative: the joist helped).
    """
    import pandas as pd

    real = load_map(world)
    moved = shifted_joists(real, shift)
    records = []
    for sensors in sensors_list:
        result = sweep(JoistFollowingTask(tuple(sensors), real, moved), seeds, executor=executor, label=config_name(sensors))
        records += [
            {"sensors": config_name(sensors), "seed": int(row["seed"]), "on_joist": row["on_joist"], "shifted": row["shifted"], "difference": row["difference"]}
            for row in result.rows
        ]
    return pd.DataFrame.from_records(records)


@dataclass(frozen=True)
class JoistFollowingTask:
    """One seed of :func:`joist_following` for the one sweep: the mean |cross-track error| on the joist leg, real and shifted joists."""

    sensors: tuple
    real: object
    moved: object

    def __call__(self, seed: int) -> dict:
        a = run_slam(self.sensors, seed=int(seed), map=self.real)
        b = run_slam(self.sensors, seed=int(seed), map=self.moved)
        on = joist_leg(self.real, a.truth)
        if not on.any():
            raise ValueError("the route never drives along a joist of this map")
        ea = float(np.mean(np.abs(track_errors(a)[on, 1])))
        eb = float(np.mean(np.abs(track_errors(b)[on, 1])))
        return {"on_joist": ea, "shifted": eb, "difference": ea - eb}
