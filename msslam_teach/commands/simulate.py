"""``msslam-teach simulate``: run the simulator over a map's route."""

from __future__ import annotations

from msslam_teach.commands._common import add_json, add_map, add_seed, add_sensors, emit, parse_failures
from msslam_teach.experiments.methods import method_names
from msslam_teach.experiments.simulate import parse_sensors, simulate_run

NAME = "simulate"
HELP = "simulate the route of a map, optionally log it, and score a method on it"


def add_arguments(p):
    add_map(p)
    add_sensors(p)
    add_seed(p)
    p.add_argument("--method", default="deadreckoning", help=f"method to score on the run ({', '.join(method_names())})")
    p.add_argument("--log", metavar="FILE", help="write the run to this JSON Lines log")
    p.add_argument("--fail", action="append", metavar="SENSOR@STEP", help="make a sensor fail from a step (ir@40) or for a window (ir@40-60)")
    p.add_argument("--kidnap", type=int, metavar="STEP", help="carry the robot to the far side of the route before this step")
    add_json(p)


def run(args) -> int:
    sensors = parse_sensors(args.sensors)
    result = simulate_run(args.map, sensors, args.seed, args.method, failures=parse_failures(args.fail), kidnap=_kidnap(args), log_path=args.log)
    out = {"config": {"command": "simulate", "map": args.map, "sensors": list(sensors), "seed": args.seed, "method": args.method, "log": args.log}}
    out.update(result.metrics)
    emit(out, args.json, title=f"{args.method} on map {args.map}, seed {args.seed}")
    return 0


def _kidnap(args):
    if args.kidnap is None:
        return None
    from msslam_teach.sim.route import plan_route
    from msslam_teach.world.builtin import load_map

    world = load_map(args.map)
    n = plan_route(world.route, world.start).steps
    if not 1 <= args.kidnap < n:
        raise ValueError(f"--kidnap {args.kidnap}: expected a step between 1 and {n - 1} of this route")
    return (args.kidnap, (args.kidnap + n // 2) % n)
