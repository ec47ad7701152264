"""The simulated robot: a RobotSource with the thesis' noise (§3.1.1, §3.3).

The true robot executes each command (exactly by default, like the thesis'
route-following robot, or with actuation slip if configured) and its
sensors report what happened with their noise. Every random draw comes from
a per-sensor stream spawned from one seed, so the same seed gives the same
run bit for bit, and switching one sensor off leaves the others' noise as it
was (paired comparisons over seeds stay paired).
"""

from __future__ import annotations

import numpy as np

from msslam_teach import seeds
from msslam_teach.io.source import RobotSource
from msslam_teach.io.types import SENSORS, Reading, Scan
from msslam_teach.sim import sensors as simsensors
from msslam_teach.simconfig import SimConfig
from msslam_teach.world.geometry import wrap_angle
from msslam_teach.world.maps import WorldMap
from msslam_teach.world.route import plan_route

_STREAMS = SENSORS + ("drive_slip", "turn_slip")


class Simulator(RobotSource):
    """A simulated robot in ``world``.

    Parameters
    ----------
    world : WorldMap
    config : SimConfig
    seed : int or numpy.random.SeedSequence
        All noise is drawn from streams spawned from this seed.

    Notes
    -----
    A step is ``turn``, ``drive``, ``scan``; the step counter advances with
    each scan. Failures and the kidnapping in ``config`` are applied by step.
    """

    def __init__(self, world: WorldMap, config: SimConfig | None = None, seed=0):
        self.world = world
        self.config = config or SimConfig()
        self.seed = seed
        # stream i is child (i,) of the seed, as SeedSequence(seed).spawn(len(_STREAMS))[i] would be
        self._rng = {name: np.random.default_rng(seeds.child(seed, (i,))) for i, name in enumerate(_STREAMS)}
        # sensors registered from outside (msslam_teach.sensing.registry): their own simulate and stream
        self._extra = {s: simsensors.registered_simulator(s) for s in self.config.sensors if s not in SENSORS}
        self._rng.update({s: simsensors.sensor_stream(seed, s) for s in self._extra})
        self._pose = np.array(world.start, dtype=float)
        self.step_index = 0
        self.kidnapped_at = None
        self._plan = plan_route(world.route, world.start, self.config.step_length)

    # -- the route ------------------------------------------------------
    def planned_controls(self):
        """The route's (turn, drive) requests, with the kidnap's jump applied."""
        controls = self._plan.controls()
        if self.config.kidnap is None:
            return controls
        step, target = self.config.kidnap
        if step >= len(controls) or target >= len(controls):
            raise ValueError(f"kidnap {self.config.kidnap!r} is past the route's {len(controls)} steps")
        after = list(controls[target:])
        # the robot arrives facing the way the route faced there; the first
        # turn after the jump is the one the route had at that step
        return controls[:step] + after

    # -- RobotSource ----------------------------------------------------
    def _active(self, sensor: str) -> bool:
        return sensor in self.config.sensors and not self.config.failed(sensor, self.step_index)

    def _maybe_kidnap(self):
        kid = self.config.kidnap
        if kid is not None and self.kidnapped_at is None and self.step_index == kid[0]:
            target = kid[1]
            # pose the route has *before* step `target`: position after target-1
            self._pose = self._plan.poses[target].copy()
            self.kidnapped_at = self.step_index

    def turn(self, angle: float) -> float:
        angle = float(angle)
        if not np.isfinite(angle):
            raise ValueError(f"turn angle must be a finite number of radians, got {angle!r}")
        self._maybe_kidnap()
        noise = self.config.noise
        slip = self._rng["turn_slip"].normal(0.0, noise.turn_slip_sigma)
        true_turn = angle + slip
        self._pose[2] = wrap_angle(self._pose[2] + true_turn)
        draw = self._rng["gyro"].normal(0.0, noise.gyro_sigma)
        if self._active("gyro"):
            return float(true_turn + draw)
        return angle

    def drive(self, distance: float) -> float:
        distance = float(distance)
        if not np.isfinite(distance):
            raise ValueError(f"drive distance must be a finite number of inches, got {distance!r}")
        noise = self.config.noise
        scale = np.sqrt(abs(distance) / self.config.step_length)
        slip = self._rng["drive_slip"].normal(0.0, noise.drive_slip_sigma) * scale
        true_d = distance + slip
        self._pose[0] += true_d * np.cos(self._pose[2])
        self._pose[1] += true_d * np.sin(self._pose[2])
        draw = self._rng["encoder"].normal(0.0, noise.encoder_sigma) * scale
        if self._active("encoder"):
            return float(true_d + draw)
        return distance

    def scan(self) -> Scan:
        world, noise, pose = self.world, self.config.noise, self._pose
        t = self.step_index * self.config.dt
        readings = []
        # draw for every simulated sensor each step, used or not, so the
        # streams stay aligned whatever is switched off
        ir = simsensors.ir_scan(pose, world, noise, self._rng["ir"])
        joist = simsensors.joist_reading(pose, world, noise, self._rng["joist"])
        light = simsensors.light_bearing(pose, world, noise, self._rng["light"])
        compass = simsensors.compass_heading(pose, world, noise, self._rng["compass"])
        extra = [(name, simulate(pose.copy(), world, noise, self._rng[name])) for name, simulate in self._extra.items()]
        for name, data in (("ir", ir), ("joist", joist), ("light", light), ("compass", compass), *extra):
            if data is not None and self._active(name):
                readings.append(Reading(name, t, data))
        self.step_index += 1
        return Scan(readings)

    def true_pose(self) -> np.ndarray:
        return self._pose.copy()
