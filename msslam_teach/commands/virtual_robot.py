"""``msslam-teach virtual-robot``: serve the robot link protocol from the simulator.

The lab's stand-in for the thesis robot (§3.2): ``SerialRobot`` (or a
terminal) on the printed pty path or ``socket://127.0.0.1:PORT`` behaves
as on the real robot, including a link that drops or damages frames when
asked to.
"""

from __future__ import annotations

import sys
import time

from msslam_teach.commands._common import add_map, add_seed

NAME = "virtual-robot"
HELP = "serve the robot link protocol from the simulator on a pty or a loopback TCP port"
EPILOG = (
    "prints the URL to connect to (a pty path or socket://127.0.0.1:PORT) on stdout, the rest on stderr;\n"
    "it takes no --json: it serves until interrupted or --duration ends"
)


def add_arguments(p):
    where = p.add_mutually_exclusive_group()
    where.add_argument("--pty", action="store_true", help="serve on a new pseudo-terminal and print its device path (the default)")
    where.add_argument("--socket", type=int, metavar="PORT", help="serve on 127.0.0.1:PORT (0 = any free port)")
    add_map(p)
    add_seed(p)
    p.add_argument("--drop", type=float, default=0.0, metavar="P", help="probability that a frame is lost (each direction)")
    p.add_argument("--corrupt", type=float, default=0.0, metavar="P", help="probability that a frame has one byte changed")
    p.add_argument("--delay", type=float, default=0.0, metavar="S", help="hold every reply line back by S seconds")
    p.add_argument("--delay-fraction", type=float, default=1.0, metavar="P", help="fraction of reply lines that --delay applies to")
    p.add_argument("--disconnect-at", type=int, default=None, metavar="STEP", help="stop answering once the robot has done STEP scans")
    p.add_argument("--fault-seed", type=int, default=0, help="seed of the fault stream")
    p.add_argument("--time-scale", type=float, default=0.0, metavar="X", help="wall seconds per simulated second of motion (0 = instant)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds (default: until interrupted)")


def run(args) -> int:
    from msslam_teach.errors import UserError, user_input
    from msslam_teach.io.virtual_robot import LinkFaults, VirtualRobot, VirtualRobotServer
    from msslam_teach.sim.robot import Simulator
    from msslam_teach.world.builtin import load_map

    if args.duration is not None and args.duration <= 0:
        raise UserError("expected a number of seconds > 0", "--duration", args.duration)
    keys = {
        "drop": ("--drop", args.drop),
        "corrupt": ("--corrupt", args.corrupt),
        "delay": ("--delay", args.delay),
        "delay_fraction": ("--delay-fraction", args.delay_fraction),
        "disconnect_at": ("--disconnect-at", args.disconnect_at),
        "time_scale": ("--time-scale", args.time_scale),
        "port": ("--socket", args.socket),
    }
    with user_input("--map", args.map):
        world = load_map(args.map)
    with user_input("--drop/--corrupt/--delay", None, keys=keys):
        faults = LinkFaults(
            drop=args.drop, corrupt=args.corrupt, delay=args.delay, delay_fraction=args.delay_fraction, disconnect_at=args.disconnect_at, seed=args.fault_seed
        )
        robot = VirtualRobot(Simulator(world, seed=args.seed), faults=faults, time_scale=args.time_scale)
        transport = "socket" if args.socket is not None else "pty"
        server = VirtualRobotServer(robot, transport, port=args.socket or 0)
    url = server.start()
    try:
        print(url, flush=True)
        sys.stderr.write(f"virtual robot on map {args.map}, seed {args.seed}: connect to {url} (Ctrl-C to stop)\n")
        end = None if args.duration is None else time.monotonic() + args.duration
        while end is None or time.monotonic() < end:
            time.sleep(0.1)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
        s = robot.stats
        sys.stderr.write(f"served {s['frames_in']} frames in, {s['frames_out']} out; executed {sum(robot.executions.values())} commands\n")
    return 0
