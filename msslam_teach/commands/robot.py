"""``msslam-teach robot``: talk to the lab robot (or the virtual one) over its serial link.

``msslam-teach robot /dev/rfcomm0`` checks the link (PING, STATUS);
with ``--route`` the robot drives the map's route while dead reckoning
follows it, and ``--log`` records the run for ``msslam-teach replay``.
"""

from __future__ import annotations

from msslam_teach.commands._common import _as_type, add_json, add_map, count_value, emit, file_to_write, json_keys

NAME = "robot"
HELP = "check the link to a serial robot, or drive a map's route on it and log the run"
EPILOG = json_keys(
    "robot (its name), ping_ms (ms), status {motors, deadman_ms, uptime_ms, last_seq}, link {sent, commands, retries, ...}",
    "with --route: steps, final_estimate {x (in), y (in), t (rad)} of dead reckoning, round_trip_ms {median, max} (ms)",
)


def add_arguments(p):
    p.add_argument("port", help="serial port or URL: /dev/rfcomm0, /dev/ttyUSB0, a pty path, socket://127.0.0.1:PORT")
    p.add_argument("--baud", type=int, default=115200, help="baud rate (default 115200, the BlueSMiRF's)")
    p.add_argument("--timeout", type=float, default=1.0, help="seconds to wait for a reply before retrying (default 1)")
    p.add_argument(
        "--retries", type=_as_type(lambda t, o: count_value(t, o, 1, "a number of tries"), "--retries"), default=5, help="tries per command (default 5)"
    )
    p.add_argument("--route", action="store_true", help="drive the map's route")
    p.add_argument(
        "--steps",
        type=_as_type(lambda t, o: count_value(t, o, 1, "a number of steps"), "--steps"),
        default=None,
        help="drive only the first STEPS steps of the route",
    )
    add_map(p)
    p.add_argument("--log", metavar="FILE", type=file_to_write("--log"), help="record the run with --route (JSON Lines; replay it with msslam-teach replay)")
    add_json(p)


def run(args) -> int:
    import numpy as np

    from msslam_teach.errors import UserError, user_input
    from msslam_teach.experiments.baselines import DeadReckoning
    from msslam_teach.experiments.runner import run as run_method
    from msslam_teach.io.serial_robot import SerialRobot
    from msslam_teach.world.builtin import load_map
    from msslam_teach.world.route import plan_route

    if args.log and not args.route:
        raise UserError("a log records a drive: add --route", "--log", args.log)
    with user_input("--map", args.map):
        world = load_map(args.map) if args.route else None
    header = None if world is None else {"map": world.to_dict(), "sensors": ["ir", "joist", "light", "compass"]}
    with user_input(
        "port", args.port, keys={"timeout": ("--timeout", args.timeout), "baudrate": ("--baud", args.baud), "retries": ("--retries", args.retries)}
    ):
        robot = SerialRobot(args.port, baudrate=args.baud, timeout=args.timeout, retries=args.retries, log=args.log if args.route else None, log_header=header)
    with robot:
        out = {"robot": robot.name, "ping_ms": robot.ping() * 1000}
        out["status"] = robot.status()
        if args.route:
            plan = plan_route(world.route, world.start, 5.0).controls()
            result = run_method(DeadReckoning(world.start), robot, controls=plan, max_steps=args.steps)
            out["steps"] = len(result.estimates)
            out["final_estimate"] = {k: float(v) for k, v in zip("xyt", result.estimates[-1])}
            out["round_trip_ms"] = {"median": float(np.median(robot.round_trips) * 1000), "max": float(np.max(robot.round_trips) * 1000)}
        out["link"] = dict(robot.stats)
    emit(out, args.json, title=f"robot {out['robot']} on {args.port}")
    return 0
