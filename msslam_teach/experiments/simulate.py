"""One simulated run from plain settings, and the same as a sweep task.

``simulate_run`` is what ``msslam-teach simulate`` and the book call: build the
map, the simulator and the method, run the route, optionally log it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from msslam_teach import seeds
from msslam_teach.experiments.methods import get_method
from msslam_teach.io.log import LogWriter
from msslam_teach.io.loop import RunResult, run
from msslam_teach.io.types import SENSORS
from msslam_teach.sim.robot import Simulator
from msslam_teach.simconfig import NoiseConfig, SimConfig
from msslam_teach.world.builtin import load_map


def parse_sensors(spec) -> tuple:
    """``"ir,joist,light"`` → ``("ir", "joist", "light")``; ``"none"`` → ``()``; ``"all"`` → every sensor.

    An empty string is refused: "no sensors" is written ``none``.
    """
    if isinstance(spec, (list, tuple)):
        names = [str(s) for s in spec]
    else:
        spec = str(spec).strip()
        if spec == "none":
            return ()
        if spec == "all":
            return SENSORS
        if not spec:
            raise ValueError("--sensors '': expected a comma list of sensors, or none / all (write none for no sensors)")
        names = [s.strip() for s in spec.split(",")]
        if "" in names:
            raise ValueError(f"--sensors {spec!r}: an empty name between commas; expected a comma list such as ir,joist,light")
    from msslam_teach.sensing.registry import is_sensor, sensor_names

    for s in names:
        if s not in SENSORS and not is_sensor(s):  # a sensor a plugin registered (msslam_teach.sensing.registry)
            known = SENSORS + tuple(n for n in sensor_names() if n not in SENSORS)
            raise ValueError(f"unknown sensor {s!r} in --sensors; expected a comma list of {', '.join(known)}, or none / all")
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


@dataclass
class PreparedRun:
    """A simulated run set up and checked, not yet stepped (see :func:`prepare_run`)."""

    world: object
    sensors: tuple
    config: SimConfig
    simulator: Simulator
    algorithm: object
    seed: int

    def log_header(self) -> dict:
        return {"map": self.world.to_dict(), "config": self.config.to_dict(), "seed": int(self.seed), "sensors": list(self.sensors)}


def prepare_run(
    map="default",
    sensors=("ir", "joist", "light"),
    seed=0,
    method="deadreckoning",
    noise: NoiseConfig | None = None,
    failures=None,
    kidnap=None,
    method_options=None,
) -> PreparedRun:
    """Build the map, the simulator and the method of a run, checking every setting; no step is run.

    A ``ValueError`` from here is about the settings; the command line
    reports it as the user's (see :func:`msslam_teach.errors.user_input`),
    while one from running the steps is a bug.
    """
    world = load_map(map)
    sensors = parse_sensors(sensors)
    config = SimConfig(sensors=simulation_sensors(sensors), noise=noise or NoiseConfig(), failures=failures or {}, kidnap=kidnap)
    sim = Simulator(world, config, seed=seed)
    rng = seeds.stream(seed, "method")
    algo = get_method(method)(world, world.start.copy(), sensors=sensors, rng=rng, **(method_options or {}))
    return PreparedRun(world, sensors, config, sim, algo, int(seed))


def run_prepared(prepared: PreparedRun, log_path=None, recorder=None, progress=False) -> RunResult:
    """Step a :func:`prepare_run` run over its route; ``extras["algorithm"]`` is the method's object."""
    log = None
    if log_path is not None:
        log = LogWriter(log_path, header=prepared.log_header())
    try:
        result = run(prepared.algorithm, prepared.simulator, log=log, recorder=recorder, progress=progress)
    finally:
        if log is not None:
            log.close()
    result.extras["algorithm"] = prepared.algorithm
    return result


def simulate_run(
    map="default",
    sensors=("ir", "joist", "light"),
    seed=0,
    method="deadreckoning",
    noise: NoiseConfig | None = None,
    failures=None,
    kidnap=None,
    log_path=None,
    recorder=None,
    progress=False,
    method_options=None,
) -> RunResult:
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
    prepared = prepare_run(map, sensors, seed, method, noise, failures, kidnap, method_options)
    return run_prepared(prepared, log_path=log_path, recorder=recorder, progress=progress)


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
