"""``msslam-teach slam``: one multi-sensor FastSLAM run (thesis Ch. 6, App. C).

The sensors are the only switch (thesis §6.3); ``--fail`` makes a sensor
stop producing readings (App. C.3.2); ``--kidnap STEP`` carries the robot
half the route ahead before that step and runs the kidnap monitor, which
uses the compass heading (App. C.2: the robot tracks its orientation with a
magnetometer), so the compass is added to the sensors.
"""

from __future__ import annotations

from msslam_teach.commands._common import add_json, add_map, add_seed, emit, parse_failures

NAME = "slam"
HELP = "multi-sensor FastSLAM on a simulated route: error figures of one run (sensor failure, kidnapping)"


def add_arguments(p):
    add_map(p)
    p.add_argument("--sensors", default="ir,joist,light", help="none, or a comma list of ir, joist, light, compass (default ir,joist,light)")
    add_seed(p)
    p.add_argument("--particles", type=int, default=100, help="number of particles (default 100, the thesis')")
    p.add_argument("--fusion", default=None, help="fusion rule: product (default), sum (the thesis'), mean, median")
    p.add_argument("--estimate", default="weighted_mean", help="estimate: weighted_mean (default), kmeans (the thesis'), kmeans_merged, best, mean")
    p.add_argument("--association", default="thresholds", help="IR data association: thresholds (thesis), mahalanobis")
    p.add_argument("--resampling", default=None, help="when to resample: every (thesis, default), ess, ess:FRACTION, interval:STEPS[:MEMORY] (weight filter, eq. 5.4 / IIR)")
    p.add_argument("--fail", action="append", metavar="SENSOR@STEP", help="make a sensor fail from a step (ir@40) or for a window (ir@40-60)")
    p.add_argument("--kidnap", type=int, metavar="STEP", help="carry the robot half the route ahead before this step and detect/recover")
    add_json(p)


def slam_run(map="default", sensors="ir,joist,light", seed=0, particles=100, fusion=None, estimate="weighted_mean", association="thresholds",
             failures=None, kidnap_step=None, resampling=None):
    """Run FastSLAM once with command-line settings; returns ``(SlamRun, config dict)``."""
    from msslam_teach.commands.localize import kidnap_for
    from msslam_teach.experiments.simulate import parse_sensors
    from msslam_teach.slam.experiments import DEFAULT_FUSION, SlamExperiment, parse_resampling, run_experiment
    from msslam_teach.slam.landmarks import LandmarkConfig

    names = parse_sensors(sensors)
    for s in names:
        if s in ("gyro", "encoder"):
            raise ValueError(f"--sensors {s}: gyro and encoder feed the prediction on every run; list ir, joist, light, compass or none")
    kidnap = kidnap_for(map, kidnap_step)
    if kidnap is not None and "compass" not in names:
        names = names + ("compass",)
    failures = dict(failures or {})
    for s in failures:
        if s not in names:
            raise ValueError(f"--fail {s}@...: {s} is not among the sensors ({','.join(names) or 'none'})")
    exp = SlamExperiment("cli", "command line", names, failures=failures, kidnap=kidnap)
    extra = {}
    policy = parse_resampling(resampling)
    if policy is not None:
        extra["resampling"] = policy
    run = run_experiment(exp, seed, particles, fusion or DEFAULT_FUSION, map, estimate=estimate, landmarks=LandmarkConfig(association=association), **extra)
    config = {"command": "slam", "map": map if isinstance(map, str) else "custom", "sensors": list(names), "seed": seed, "particles": particles,
              "fusion": fusion or DEFAULT_FUSION, "estimate": estimate, "association": association,
              "failures": {k: list(v) for k, v in failures.items()}, "kidnap": None if kidnap is None else list(kidnap),
              "resampling": resampling or "every"}
    return run, config


def run(args) -> int:
    slam_run_, config = slam_run(args.map, args.sensors, args.seed, args.particles, args.fusion, args.estimate, args.association,
                                 parse_failures(args.fail), args.kidnap, args.resampling)
    out = {"config": config}
    out.update(slam_run_.metrics)
    slam = slam_run_.slam
    ir = slam.sensors.get("ir")
    if ir is not None:
        import numpy as np

        out["landmarks"] = int(ir.maps.counts()[int(np.argmax(slam.particles.log_w))])
    if slam.ignored:
        out["ignored_sensors"] = list(slam.ignored)
    if slam_run_.monitor is not None:
        out["detections"] = list(slam_run_.monitor.detections)
    emit(out, args.json, title=f"FastSLAM with {','.join(config['sensors']) or 'no sensors'} on map {args.map}, seed {args.seed}")
    return 0
