"""One simulated run from plain settings, and the same as a sweep task.

``simulate_run`` is what ``msslam-teach simulate`` and the book call: build the
map, the simulator and the method, run the route, optionally log it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from msslam_teach.experiments.methods import get_method
from msslam_teach.experiments.runner import RunResult, run
from msslam_teach.io.log import LogWriter
from msslam_teach.io.types import SENSORS
from msslam_teach.sim.config import NoiseConfig, SimConfig
from msslam_teach.sim.robot import Simulator
from msslam_teach.world.builtin import load_map


def parse_sensors(spec) -> tuple:
    """``"ir,joist,light"`` → ``("ir", "joist", "light")``; ``"none"`` → ``()``; ``"all"`` → every sensor."""
    if isinstance(spec, (list, tuple)):
        names = [str(s) for s in spec]
    else:
        spec = str(spec).strip()
        if spec in ("", "none"):
            return ()
        if spec == "all":
            return SENSORS
        names = [s.strip() for s in spec.split(",") if s.strip()]
    for s in names:
        if s not in SENSORS:
            raise ValueError(f"unknown sensor {s!r} in --sensors; expected a comma list of {', '.join(SENSORS)}, or none / all")
    if len(set(names)) != len(names):
        raise ValueError(f"--sensors lists a sensor twice: {','.join(names)}")
    return tuple(names)


def simulation_sensors(sensors) -> tuple:
    """The simulated sensors for a run: the requested ones plus gyro and encoder,
    which every robot has (they feed the controls, thesis §3.3.1)."""
    out = list(sensors)
    for s in ("gyro", "encoder"):
        if s not in out:
            out.append(s)
    return tuple(out)


def simulate_run(map="default", sensors=("ir", "joist", "light"), seed=0, method="deadreckoning", noise: NoiseConfig | None = None,
                 failures=None, kidnap=None, log_path=None, recorder=None, progress=False, method_options=None) -> RunResult:
    """Simulate the map's route and run ``method`` on it.

    Parameters
    ----------
    map : str or WorldMap
        ``default``, ``tight``, ``rotated`` or a JSON map file.
    sensors : sequence of str
        Sensors the method may use; the robot always has gyro and encoder.
    seed : int
    method : str
        A name from :mod:`msslam_teach.experiments.methods`.
    noise : NoiseConfig, optional
    failures, kidnap : see :class:`SimConfig`
    log_path : path, optional
        Write the run to this JSON Lines log.
    """
    world = load_map(map)
    sensors = parse_sensors(sensors)
    config = SimConfig(sensors=simulation_sensors(sensors), noise=noise or NoiseConfig(), failures=failures or {}, kidnap=kidnap)
    sim = Simulator(world, config, seed=seed)
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0].spawn(1)[0])
    algo = get_method(method)(world, world.start.copy(), sensors=sensors, rng=rng, **(method_options or {}))
    log = None
    if log_path is not None:
        log = LogWriter(log_path, header={"map": world.to_dict(), "config": config.to_dict(), "seed": int(seed), "sensors": list(sensors)})
    try:
        result = run(algo, sim, log=log, recorder=recorder, progress=progress)
    finally:
        if log is not None:
            log.close()
    result.extras["algorithm"] = algo
    return result


@dataclass(frozen=True)
class SimulationTask:
    """A picklable ``seed -> metrics`` task for :func:`~msslam_teach.experiments.sweep.sweep`."""

    map: str = "default"
    sensors: tuple = ("ir", "joist", "light")
    method: str = "deadreckoning"
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    failures: dict = field(default_factory=dict)
    kidnap: tuple | None = None
    method_options: dict = field(default_factory=dict)

    def __call__(self, seed: int) -> dict:
        result = simulate_run(self.map, self.sensors, seed, self.method, self.noise, self.failures, self.kidnap, method_options=dict(self.method_options))
        return dict(result.metrics)
