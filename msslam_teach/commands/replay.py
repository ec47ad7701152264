"""``msslam-teach replay``: run a method over a recorded log."""

from __future__ import annotations

import numpy as np

from msslam_teach.commands._common import add_json, emit
from msslam_teach.experiments.methods import get_method, method_names
from msslam_teach.experiments.runner import run as run_method
from msslam_teach.io.log import LogReplay

NAME = "replay"
HELP = "replay a recorded JSON Lines log through a method and score it"


def add_arguments(p):
    p.add_argument("log", help="a log written by simulate --log (or by the lab's serial robot)")
    p.add_argument("--method", default="deadreckoning", help=f"one of {', '.join(method_names())}")
    p.add_argument("--sensors", default=None, help="sensors the method may use (default: those the log was recorded with)")
    add_json(p)


def replay_log(path, method: str, sensors=None):
    """Replay ``path`` through ``method``; returns ``(RunResult, header)``."""
    from msslam_teach.experiments.simulate import parse_sensors

    source = LogReplay(path)
    world = source.world()
    header = source.header
    if sensors is None:
        sensors = tuple(header.get("sensors", ()))
    else:
        sensors = parse_sensors(sensors)
    seed = int(header.get("seed", 0))
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0].spawn(1)[0])
    algo = get_method(method)(world, world.start.copy(), sensors=sensors, rng=rng)
    return run_method(algo, source), header


def run(args) -> int:
    result, header = replay_log(args.log, args.method, args.sensors)
    out = {"config": {"command": "replay", "log": args.log, "method": args.method, "map": header.get("map", {}).get("name"), "seed": header.get("seed")}}
    out.update(result.metrics)
    emit(out, args.json, title=f"{args.method} replayed from {args.log}")
    return 0
