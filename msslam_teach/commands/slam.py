"""``msslam-teach slam``: one multi-sensor FastSLAM run (thesis Ch. 6, App. C).

The sensors are the only switch (thesis §6.3); ``--fail`` makes a sensor
stop producing readings (App. C.3.2); ``--kidnap STEP`` carries the robot
half the route ahead before that step and runs the kidnap monitor, which
needs the compass heading (App. C.2: the robot tracks its orientation with
a magnetometer). The compass is then added to the sensors, said on standard
error and recorded in the JSON (``config.added_sensors``), exactly as
``simulate --method slam --kidnap`` and ``localize --method slam --kidnap``
do.
"""

from __future__ import annotations

from msslam_teach.commands._common import (
    _as_type,
    add_exact_sensors,
    add_fail,
    add_json,
    add_kidnap,
    add_map,
    add_seed,
    add_sensors,
    count_value,
    emit,
    json_keys,
    note,
)

NAME = "slam"
HELP = "multi-sensor FastSLAM on a simulated route: error figures of one run (sensor failure, kidnapping)"
EPILOG = json_keys(
    "config: command, map, sensors (with added_sensors), failures, kidnap [step, route step], steps, seed, particles, fusion, estimate,",
    "        association, resampling",
    "mse (in²), rmse (in), max_error (in), heading_error (rad), steps",
    "with --fail: mse_before, max_before, mse_after, max_after (in², in) around the first failure",
    "kidnap (with --kidnap): detected, false_alarms, steps_to_detect, steps_to_converge (steps after the kidnapping), recovered,",
    "        detections (steps of the alarms), as in simulate and localize",
    "landmarks: IR corner landmarks in the best particle's map; ignored_sensors: sensors FastSLAM had no model for",
)

SLAM_OPTIONS = {"particles": "--particles", "fusion": "--fusion", "estimate": "--estimate", "association": "--association", "resampling": "--resampling"}


def add_slam_options(p):
    """The FastSLAM settings ``slam`` and ``table`` share."""
    p.add_argument(
        "--particles",
        type=_as_type(lambda t, o: count_value(t, o, 1, "a number of particles"), "--particles"),
        default=100,
        help="number of particles (default 100, the thesis')",
    )
    p.add_argument("--fusion", default=None, help="fusion rule: product (default), sum, weighted (the thesis' sum with its sensor table), mean, median")
    p.add_argument("--estimate", default="weighted_mean", help="estimate: weighted_mean (default), kmeans (the thesis'), kmeans_merged, best, mean")
    p.add_argument(
        "--resampling",
        default=None,
        help="when to resample: every (thesis, default), ess, ess:FRACTION, interval:STEPS[:MEMORY] (weight filter, eq. 5.4 / IIR)",
    )


def check_slam_options(particles, fusion, estimate, resampling, association="thresholds") -> dict:
    """Build the FastSLAM settings the user gave once, so a bad one is a one-line error naming its option before anything runs."""
    from msslam_teach.errors import user_input
    from msslam_teach.slam.experiments import DEFAULT_FUSION, parse_resampling
    from msslam_teach.slam.fastslam import FastSLAMConfig
    from msslam_teach.slam.landmarks import LandmarkConfig

    with user_input("--resampling", resampling):
        policy = parse_resampling(resampling)
    keys = {
        k: (opt, {"particles": particles, "fusion": fusion, "estimate": estimate, "association": association, "resampling": resampling}[k])
        for k, opt in SLAM_OPTIONS.items()
    }
    with user_input("--fusion/--estimate/--association", None, keys=keys):
        landmarks = LandmarkConfig(association=association)
        extra = {"resampling": policy} if policy is not None else {}
        FastSLAMConfig(particles=particles, fusion=fusion or DEFAULT_FUSION, estimate=estimate, landmarks=landmarks, **extra)
    out = {"estimate": estimate, "landmarks": landmarks}
    if policy is not None:
        out["resampling"] = policy
    return out


def add_arguments(p):
    add_map(p)
    add_sensors(p)
    add_seed(p)
    add_slam_options(p)
    p.add_argument("--association", default="thresholds", help="IR data association: thresholds (thesis), mahalanobis")
    add_fail(p)
    add_kidnap(p)
    add_exact_sensors(p)
    add_json(p)


def slam_run(
    map="default",
    sensors=("ir", "joist", "light"),
    seed=0,
    particles=100,
    fusion=None,
    estimate="weighted_mean",
    association="thresholds",
    failures=None,
    kidnap_step=None,
    resampling=None,
    exact_sensors=False,
    say=note,
):
    """Run FastSLAM once with command-line settings; returns ``(SlamRun, config dict)``."""
    from msslam_teach.commands._common import setup_run
    from msslam_teach.experiments.slam_runs import run_slam
    from msslam_teach.slam.experiments import DEFAULT_FUSION, SlamExperiment

    setup = setup_run(map, sensors, failures, kidnap_step, "slam", exact_sensors=exact_sensors)
    for text in setup.notes:
        say(text)
    extra = check_slam_options(particles, fusion, estimate, resampling, association)
    exp = SlamExperiment("cli", "command line", setup.sensors, failures=setup.failures, kidnap=setup.kidnap)
    run = run_slam(exp, seed, particles, fusion or DEFAULT_FUSION, setup.world, **extra)
    config = {
        "command": "slam",
        "map": setup.map,
        **setup.config(),
        "seed": seed,
        "particles": particles,
        "fusion": fusion or DEFAULT_FUSION,
        "estimate": estimate,
        "association": association,
        "resampling": resampling or "every",
    }
    return run, config


def run(args) -> int:
    import numpy as np

    slam_run_, config = slam_run(
        args.map,
        args.sensors,
        args.seed,
        args.particles,
        args.fusion,
        args.estimate,
        args.association,
        args.fail,
        args.kidnap,
        args.resampling,
        exact_sensors=args.exact_sensors,
    )
    from msslam_teach.commands._common import KIDNAP_KEYS, kidnap_report

    out = {"config": config}
    out.update({k: v for k, v in slam_run_.metrics.items() if k not in KIDNAP_KEYS})
    slam = slam_run_.slam
    ir = slam.sensors.get("ir")
    if ir is not None:
        out["landmarks"] = int(ir.maps.counts()[int(np.argmax(slam.particles.log_w))])
    if slam.ignored:
        out["ignored_sensors"] = list(slam.ignored)
    if slam_run_.monitor is not None:
        out["kidnap"] = kidnap_report(slam_run_.result, config["kidnap"], slam_run_.monitor.detections)
    emit(out, args.json, title=f"FastSLAM with {','.join(config['sensors']) or 'no sensors'} on map {config['map']}, seed {args.seed}")
    return 0
