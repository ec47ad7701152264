"""``msslam-teach replay``: run a method over a recorded log.

A log from the simulator holds the true pose of every step, so the replay
is scored (MSE, RMSE, max error). A log recorded from a robot has no truth:
the replay then reports the estimated path (its length, steps and final
pose) and says that there is no error to report.
"""

from __future__ import annotations

from msslam_teach.commands._common import add_json, add_method, emit, json_keys

NAME = "replay"
HELP = "replay a recorded JSON Lines log through a method and score it (or, for a robot's log, summarise the path)"
EPILOG = json_keys(
    "config: command, log, method, map, seed, sensors (those the method used), source (simulator or the robot's link)",
    "with ground truth (a simulator's log): mse (in²), rmse (in), max_error (in), heading_error (rad), steps",
    "without (a robot's log): ground_truth false, steps, path_length (in), final_estimate {x (in), y (in), t (rad)}",
)


def add_arguments(p):
    p.add_argument("log", help="a log written by simulate --log or robot --log")
    add_method(p, "deadreckoning", "method to run over the log")
    p.add_argument("--sensors", default=None, help="sensors the method may use, among those the log has readings of (default: all of those)")
    add_json(p)


def replay_log(path, method: str, sensors=None):
    """Replay ``path`` through ``method``; returns ``(RunResult, header, sensors)``.

    Raises
    ------
    UserError
        For a log that cannot be read, or sensors the log has no readings of.
    """
    from msslam_teach import seeds
    from msslam_teach.commands._common import sensors_value
    from msslam_teach.errors import UserError, user_input
    from msslam_teach.experiments.methods import get_method
    from msslam_teach.experiments.runner import run as run_method
    from msslam_teach.io.log import LogReplay

    with user_input("log", path):
        source = LogReplay(path)
        world = source.world()
    header = source.header
    recorded = []
    for _control, scan, _truth in source._steps:
        for reading in scan:
            if reading.sensor not in recorded:
                recorded.append(reading.sensor)
    if sensors is None:
        sensors = tuple(s for s in header.get("sensors", recorded) if s in recorded)
    else:
        sensors = sensors_value(sensors) if isinstance(sensors, str) else tuple(sensors)
        missing = [s for s in sensors if s not in recorded]
        if missing:
            raise UserError(
                f"the log has no {', '.join(missing)} readings; it has readings of {', '.join(recorded) or 'no sensor'}", "--sensors", ",".join(sensors)
            )
    seed = int(header.get("seed", 0) or 0)
    rng = seeds.stream(seed, "method")
    with user_input("--method", method):
        algo = get_method(method)(world, world.start.copy(), sensors=sensors, rng=rng)
    return run_method(algo, source), header, sensors


def run(args) -> int:
    import numpy as np

    result, header, sensors = replay_log(args.log, args.method, args.sensors)
    config = {
        "command": "replay",
        "log": args.log,
        "method": args.method,
        "map": header.get("map", {}).get("name"),
        "seed": header.get("seed"),
        "sensors": list(sensors),
        "source": header.get("source", "simulator"),
    }
    out = {"config": config}
    if result.truth is not None:
        out.update(result.metrics)
        emit(out, args.json, title=f"{args.method} replayed from {args.log}")
        return 0
    est = result.estimates
    xy = np.vstack([np.asarray(header["map"]["start"], dtype=float)[:2], est[:, :2]]) if "map" in header else est[:, :2]
    out.update(
        {
            "ground_truth": False,
            "steps": int(len(est)),
            "path_length": float(np.sum(np.hypot(*np.diff(xy, axis=0).T))),
            "final_estimate": {k: float(v) for k, v in zip("xyt", est[-1])} if len(est) else None,
        }
    )
    if args.json:
        emit(out, True)
        return 0
    emit(out, False, title=f"{args.method} replayed from {args.log}: the estimated path")
    print(
        "this log has no ground truth (it was recorded from a robot), so there is no error to report; the figures above describe the path the method estimated"
    )
    return 0
