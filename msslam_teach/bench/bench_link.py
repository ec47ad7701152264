"""Robot link speed and reliability (issue: the robot lab).

Round-trip times of PING, TURN, DRIVE and SCAN through ``SerialRobot`` to the
virtual robot over a pty and over a loopback socket, and the retries a
5%-drop, 5%-corrupt link costs over a 100-command session (1 PING + 33
steps of TURN, DRIVE, SCAN), with every command checked to run exactly once.
"""

from __future__ import annotations

import numpy as np

from msslam_teach.experiments.baselines import DeadReckoning
from msslam_teach.experiments.runner import run as run_method
from msslam_teach.io.serial_robot import SerialRobot
from msslam_teach.io.virtual_robot import LinkFaults, VirtualRobot, VirtualRobotServer
from msslam_teach.sim.robot import Simulator
from msslam_teach.world.builtin import load_map
from msslam_teach.world.route import plan_route


def _session(world, transport, faults, steps, timeout):
    vr = VirtualRobot(Simulator(world, seed=0), faults=faults)
    with VirtualRobotServer(vr, transport) as server:
        with SerialRobot(server.url, timeout=timeout, retries=12, first_seq=1) as robot:
            controls = plan_route(world.route, world.start).controls()[:steps]
            run_method(DeadReckoning(world.start), robot, controls=controls)
            ex = robot.exchanges
            stats = dict(robot.stats)
    rtt = {}
    for name in ("PING", "TURN", "DRIVE", "SCAN"):
        r = np.array([e["rtt_ms"] for e in ex if e["cmd"] == name])
        rtt[name] = float(np.median(r))
    return rtt, stats, vr, ex


def run(quick: bool = False) -> dict:
    world = load_map("default")
    out = {}
    for transport in ("pty", "socket"):
        rtt, _, _, _ = _session(world, transport, LinkFaults(), 16 if quick else 64, 0.5)
        for name, v in rtt.items():
            out[f"{transport}_{name.lower()}_rtt_ms_median"] = v
    rtt, stats, vr, ex = _session(world, "pty", LinkFaults(drop=0.05, corrupt=0.05, seed=7), 33, 0.15)
    out["lossy_commands"] = stats["commands"]
    out["lossy_retries"] = stats.get("retries", 0)
    out["lossy_timeouts"] = stats.get("timeouts", 0)
    out["lossy_max_tries"] = int(max(e["tries"] for e in ex))
    out["lossy_executed_once"] = bool(set(vr.executions.values()) == {1} and len(vr.executions) == stats["commands"])
    out["lossy_scan_rtt_ms_median"] = rtt["SCAN"]
    return out
