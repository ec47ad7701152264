"""Driving the lab robot, and grading a student's controller (thesis §3.2, App. C).

A *controller* is a plain function that gets a :class:`RobotSource` and
drives it: ``turn``, ``drive`` and ``scan``, each returning what the robot
measured. The lab robot does not do exactly what it is told: on a given
floor it turns and drives a fixed fraction too far or too short
(:class:`LabConditions`, drawn per seed), while its gyro and encoder
measure what really happened. A controller that checks its measurements and
corrects itself — *closes the loop* — gets where it meant to go; one that
only commands does not.

The graders run a controller on :class:`LabRobot` (the simulator, in the
same process) or, with ``link=True``, on the virtual robot over a pty through
:class:`~msslam_teach.io.serial_robot.SerialRobot`, for fixed seeds, and
score it by the robot's true path:

- :func:`grade_square` — drive a square and come back to the start;
- :func:`grade_joist_follow` — follow a floor joist (App. C: a line that is
  already in the floor) with the capacitive joist sensor;
- :func:`grade_exploration` — drive until the IR scans have shown ``n``
  distinct corners, reported in world coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from msslam_teach.io.source import RobotSource
from msslam_teach.sim.robot import Simulator
from msslam_teach.simconfig import NoiseConfig, SimConfig
from msslam_teach.world.builtin import load_map
from msslam_teach.world.geometry import wrap_angle


@dataclass(frozen=True)
class LabConditions:
    """How the lab robot misbehaves.

    Parameters
    ----------
    turn_gain_sigma : float
        Spread of the turn gain: each seed's robot turns ``1 + N(0, σ)``
        times the command (wheel slip on this floor). Default 0.08.
    drive_gain_sigma : float
        The same for distance (a wheel diameter a little off). Default 0.04.
    turn_slip_sigma : float
        Random extra turn per TURN command, rad (on top of the gain).
    encoder_sigma : float
        Encoder error per 5 in (the lab's encoder is better than the thesis'
        simulated 1.0 in).
    gyro_sigma : float
        Gyro error per turn, rad (thesis §3.3.1: 0.005).
    """

    turn_gain_sigma: float = 0.08
    drive_gain_sigma: float = 0.04
    turn_slip_sigma: float = 0.005
    encoder_sigma: float = 0.2
    gyro_sigma: float = 0.005

    def __post_init__(self):
        for name in ("turn_gain_sigma", "drive_gain_sigma", "turn_slip_sigma", "encoder_sigma", "gyro_sigma"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 0.5:
                raise ValueError(f"LabConditions.{name} must be 0..0.5, got {v!r}")

    def gains(self, seed: int) -> tuple[float, float]:
        """``(turn_gain, drive_gain)`` of seed ``seed``'s robot, kept within 0.75..1.25."""
        rng = np.random.default_rng([int(seed), 2015])
        g = 1.0 + rng.normal(0.0, [self.turn_gain_sigma, self.drive_gain_sigma])
        return tuple(float(v) for v in np.clip(g, 0.75, 1.25))

    def sim_config(self) -> SimConfig:
        noise = NoiseConfig(encoder_sigma=self.encoder_sigma, gyro_sigma=self.gyro_sigma, turn_slip_sigma=self.turn_slip_sigma)
        return SimConfig(noise=noise)


class LabRobot(RobotSource):
    """The simulated lab robot: the simulator with per-seed turn and drive gains.

    Parameters
    ----------
    world : WorldMap or str
    start : (3,) array, optional
        Start pose ``[x, y, theta]``; the map's start by default.
    seed : int
    conditions : LabConditions, optional

    Notes
    -----
    ``turn(a)`` makes the true robot turn ``turn_gain * a`` (plus slip) and
    returns the gyro's measurement of that; ``drive`` likewise with the
    encoder. The step counter advances with each ``scan``.
    """

    def __init__(self, world="default", start=None, seed: int = 0, conditions: LabConditions | None = None):
        world = load_map(world) if isinstance(world, str) else world
        if start is not None:
            world = replace(world, start=np.asarray(start, dtype=float))
        self.world = world
        self.conditions = conditions or LabConditions()
        self.turn_gain, self.drive_gain = self.conditions.gains(seed)
        self.sim = Simulator(world, self.conditions.sim_config(), seed=seed)

    def turn(self, angle: float) -> float:
        return self.sim.turn(float(angle) * self.turn_gain)

    def drive(self, distance: float) -> float:
        return self.sim.drive(float(distance) * self.drive_gain)

    def scan(self):
        return self.sim.scan()

    def true_pose(self):
        return self.sim.true_pose()


class BudgetExceeded(RuntimeError):
    """The controller used more commands than the exercise allows."""


class TrackedRobot(RobotSource):
    """A robot that records its true pose after every command and enforces a budget.

    The grader keeps the truth; the controller only sees what the robot
    reports (``true_pose`` is hidden from it).
    """

    def __init__(self, robot: RobotSource, truth_of, budget: int):
        self._robot = robot
        self._truth_of = truth_of
        self.budget = int(budget)
        self.commands = 0
        self.path = [np.asarray(truth_of(), dtype=float)]
        self.scans = 0

    def _count(self):
        self.commands += 1
        if self.commands > self.budget:
            raise BudgetExceeded(f"the controller used more than its {self.budget} commands")

    def turn(self, angle):
        self._count()
        out = self._robot.turn(angle)
        self.path.append(np.asarray(self._truth_of(), dtype=float))
        return out

    def drive(self, distance):
        self._count()
        out = self._robot.drive(distance)
        self.path.append(np.asarray(self._truth_of(), dtype=float))
        return out

    def scan(self):
        self._count()
        self.scans += 1
        return self._robot.scan()

    def true_pose(self):
        return None


def _robot_for(seed, world, start, conditions, link):
    """A (robot, truth function, cleanup) for one graded run."""
    conditions = conditions or LabConditions()
    if not link:
        robot = LabRobot(world, start=start, seed=seed, conditions=conditions)
        return robot, robot.true_pose, lambda: None
    from msslam_teach.io.serial_robot import SerialRobot
    from msslam_teach.io.virtual_robot import VirtualRobot, VirtualRobotServer

    w = load_map(world) if isinstance(world, str) else world
    if start is not None:
        w = replace(w, start=np.asarray(start, dtype=float))
    turn_gain, drive_gain = conditions.gains(seed)
    vr = VirtualRobot(Simulator(w, conditions.sim_config(), seed=seed), turn_gain=turn_gain, drive_gain=drive_gain)
    server = VirtualRobotServer(vr, "pty")
    server.start()
    try:
        serial_robot = SerialRobot(server.url, timeout=0.5, retries=4, first_seq=1)
    except BaseException:
        server.stop()
        raise

    def cleanup():
        serial_robot.close()
        server.stop()

    return serial_robot, vr.sim.true_pose, cleanup


SQUARE_START = (50.0, 30.0, 0.0)


def grade_square(controller, seeds=(0, 1, 2), side: float = 30.0, link: bool = False, conditions=None, budget: int = 200) -> list[dict]:
    """Run ``controller(robot, side)`` — drive a square of ``side`` inches,
    counter-clockwise — and score the robot's true path, per seed.

    The robot starts at :data:`SQUARE_START` in the default room, facing +x.

    Returns
    -------
    list of dict, per seed
        ``error``: distance (in) between the true start and end positions
        (0 for a perfect square); ``corner_miss``: the largest, over the
        square's four corners, of the path's closest approach to that corner
        (in; a robot that never left scores ``side``); ``commands``.
    """
    x0, y0, _ = SQUARE_START
    corners = np.array([[x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side], [x0, y0]])
    out = []
    for seed in seeds:
        robot, truth, cleanup = _robot_for(seed, "default", SQUARE_START, conditions, link)
        try:
            tracked = TrackedRobot(robot, truth, budget)
            controller(tracked, side)
            path = np.asarray(tracked.path)
        finally:
            cleanup()
        d = np.hypot(path[:, None, 0] - corners[None, :, 0], path[:, None, 1] - corners[None, :, 1])
        # the start counts for the last corner only once the robot has been away
        away = np.flatnonzero(np.hypot(path[:, 0] - x0, path[:, 1] - y0) > side / 2)
        d[: (away[0] if away.size else len(path)), 3] = np.inf
        miss = d.min(axis=0)
        out.append(
            {
                "error": float(np.hypot(path[-1, 0] - x0, path[-1, 1] - y0)),
                "corner_miss": float(np.max(np.where(np.isfinite(miss), miss, side))),
                "commands": tracked.commands,
            }
        )
    return out


def open_loop_square(robot: RobotSource, side: float) -> None:
    """The naive square: four times drive ``side``, turn 90°, trusting the motors."""
    for _ in range(4):
        robot.drive(side)
        robot.turn(np.pi / 2)


JOIST_START = (5.0, 10.0, 0.12)
"""On the joist at y = 9..11 of the default room, heading 7° off its direction."""


def grade_joist_follow(controller, seeds=(0, 1, 2), budget: int = 240, link: bool = False, conditions=None) -> list[dict]:
    """Run ``controller(robot, budget)`` from :data:`JOIST_START` and score how
    well the robot followed the joist at y = 9..11 in (along +x).

    Returns
    -------
    list of dict, per seed
        ``progress``: how far (in) the robot got along the joist (x at the
        end minus x at the start); ``on_joist``: fraction of its recorded
        true positions within 3 in of the joist's centre line (y = 10);
        ``commands``: commands used.
    """
    out = []
    for seed in seeds:
        robot, truth, cleanup = _robot_for(seed, "default", JOIST_START, conditions, link)
        try:
            tracked = TrackedRobot(robot, truth, budget)
            try:
                controller(tracked, budget)
            except BudgetExceeded:
                pass  # the run ends when the budget does
            path = np.asarray(tracked.path)
        finally:
            cleanup()
        out.append(
            {
                "progress": float(path[-1, 0] - path[0, 0]),
                "on_joist": float(np.mean(np.abs(path[:, 1] - 10.0) <= 3.0)),
                "commands": min(tracked.commands, tracked.budget),
            }
        )
    return out


def grade_exploration(
    controller, n_corners: int = 5, seeds=(0, 1), tolerance: float = 8.0, budget: int = 400, link: bool = False, conditions=None
) -> list[dict]:
    """Run ``controller(robot, world, n_corners)`` in the default room and check
    the corners it reports.

    The controller gets the map only for its start pose and route (it must not
    read ``world.corners``) and returns a ``(K, 2)`` array of corner positions
    in world coordinates, estimated from what it measured.

    Returns
    -------
    list of dict, per seed
        ``reported``: K; ``matched``: how many *distinct* true corners lie
        within ``tolerance`` in of a reported corner; ``false``: reported
        corners with no true corner within ``tolerance``; ``scans``: SCANs used.
    """
    world = load_map("default")
    out = []
    for seed in seeds:
        robot, truth, cleanup = _robot_for(seed, world, None, conditions, link)
        try:
            tracked = TrackedRobot(robot, truth, budget)
            found = np.asarray(controller(tracked, world, int(n_corners)), dtype=float).reshape(-1, 2)
        finally:
            cleanup()
        d = np.hypot(found[:, None, 0] - world.corners[None, :, 0], found[:, None, 1] - world.corners[None, :, 1])
        near = d <= tolerance
        out.append(
            {
                "reported": int(len(found)),
                "matched": int(near.any(axis=0).sum()),
                "false": int((~near.any(axis=1)).sum()),
                "scans": tracked.scans,
            }
        )
    return out


def heading_error(a, b) -> float:
    """|a - b| wrapped to [0, π]."""
    return float(abs(wrap_angle(a - b)))
