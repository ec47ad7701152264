"""Simulator settings with the thesis defaults (§3.3): the noise of every sensor and of the motion, and what a simulated drive carries and suffers.

Plain configuration: the filters read the noise figures from it (a filter
assumes what the robot was simulated with), so it sits below them and does
not import the simulator (:mod:`msslam_teach.sim`), one source of readings
among others (the robot, a log)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from msslam_teach import checks
from msslam_teach.io.types import SENSORS


def _registered(name) -> bool:
    """A scan sensor registered from outside the simulator's own (msslam_teach.sensing.registry)."""
    from msslam_teach.sensing.registry import get_sensor, is_sensor

    return is_sensor(name) and get_sensor(name).kind == "scan"


def _known() -> tuple:
    from msslam_teach.sensing.registry import sensor_names

    return SENSORS + tuple(n for n in sensor_names("scan") if n not in SENSORS)


def _check(name, value, low=0.0, low_open=False):
    return checks.number(name, value, low=None if low == -np.inf else low, low_open=low_open)


@dataclass(frozen=True)
class NoiseConfig:
    """Sensor and motion noise, thesis §3.3 defaults.

    Parameters
    ----------
    encoder_sigma : float
        Wheel-encoder error per 5-in movement interval, in (§3.3.1: 1.0).
        A drive of ``d`` inches gets ``encoder_sigma * sqrt(d / 5)``.
    gyro_sigma : float
        Gyro error per turn command (one per step), rad (§3.3.1: 0.005).
    ir_sigma : float
        IR range noise, in (§3.3.2: 1.0).
    ir_beam_spacing : float
        Angle between IR beams, rad (§3.3.2: 1°).
    ir_fov : float
        IR field of view centred on the heading, rad (§3.3.2: 180°).
    ir_max_range : float
        IR maximum range, in (§3.3.2: 100).
    joist_sigma : float
        Gaussian noise on the joist reading (0 = ideal, §3.3.2; Ch. 4 uses
        0.5 and 0.2).
    light_sigma : float
        Light-bearing noise, rad (§3.3.2: 0.1).
    light_max_range : float
        Light sensor range, in (§3.3.2: 100).
    compass_sigma : float
        Compass heading noise, rad (not in the thesis' runs; 0.05 here).
    compass_interference : tuple or None
        ``(xmin, ymin, xmax, ymax, bias)``: inside this rectangle the
        compass reads ``bias`` radians off (steel in the floor, a motor).
    drive_slip_sigma, turn_slip_sigma : float
        Actuation error of the true robot (in per 5 in, rad per turn). The
        thesis robot follows its route exactly and only its sensors err, so
        both default to 0; the lab's virtual robot can set them.
    """

    encoder_sigma: float = 1.0
    gyro_sigma: float = 0.005
    ir_sigma: float = 1.0
    ir_beam_spacing: float = float(np.deg2rad(1.0))
    ir_fov: float = float(np.pi)
    ir_max_range: float = 100.0
    joist_sigma: float = 0.0
    light_sigma: float = 0.1
    light_max_range: float = 100.0
    compass_sigma: float = 0.05
    compass_interference: tuple | None = None
    drive_slip_sigma: float = 0.0
    turn_slip_sigma: float = 0.0

    def __post_init__(self):
        for name in ("encoder_sigma", "gyro_sigma", "ir_sigma", "joist_sigma", "light_sigma", "compass_sigma", "drive_slip_sigma", "turn_slip_sigma"):
            _check(f"noise.{name}", getattr(self, name))
        for name in ("ir_beam_spacing", "ir_max_range", "light_max_range"):
            _check(f"noise.{name}", getattr(self, name), low_open=True)
        checks.number("noise.ir_fov", self.ir_fov, low=0.0, high=2 * np.pi + 1e-9, low_open=True, unit="rad")
        if self.compass_interference is not None:
            ci = tuple(self.compass_interference)
            if len(ci) != 5:
                raise ValueError(f"noise.compass_interference must be (xmin, ymin, xmax, ymax, bias), got {self.compass_interference!r}")
            for v in ci:
                _check("noise.compass_interference", v, low=-np.inf)
            object.__setattr__(self, "compass_interference", ci)

    def beam_angles(self) -> np.ndarray:
        """IR beam directions relative to the heading: centred, ``ir_beam_spacing`` apart."""
        n = max(1, int(round(self.ir_fov / self.ir_beam_spacing)))
        return (np.arange(n) - (n - 1) / 2.0) * self.ir_beam_spacing

    def with_(self, **changes) -> NoiseConfig:
        data = asdict(self)
        data.update(changes)
        return NoiseConfig(**data)


@dataclass(frozen=True)
class SimConfig:
    """What the simulated robot carries and what happens to it.

    Parameters
    ----------
    sensors : tuple of str
        Active sensors, from ``ir, joist, light, compass, gyro, encoder``.
    noise : NoiseConfig
    failures : dict
        ``{sensor: (first_step, last_step or None)}``: the sensor produces no
        readings in that window of steps (inclusive; None = to the end).
    kidnap : tuple or None
        ``(step, route_step)``: before ``step`` the robot is carried, without
        any control reporting it, to where the route would have had it at
        ``route_step``; the route then continues from there (thesis App. C).
    step_length : float
        Movement interval, in (§3.3.1: 5).
    dt : float
        Seconds per step, for reading timestamps.
    """

    sensors: tuple = SENSORS
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    failures: dict = field(default_factory=dict)
    kidnap: tuple | None = None
    step_length: float = 5.0
    dt: float = 1.0

    def __post_init__(self):
        sensors = tuple(self.sensors)
        for s in sensors:
            if s not in SENSORS and not _registered(s):
                raise ValueError(f"unknown sensor {s!r}; expected some of {', '.join(_known())}")
        if len(set(sensors)) != len(sensors):
            raise ValueError(f"sensors lists a sensor twice: {sensors!r}")
        object.__setattr__(self, "sensors", sensors)
        fails = {}
        for s, window in dict(self.failures).items():
            if s not in SENSORS and not _registered(s):
                raise ValueError(f"failures names unknown sensor {s!r}; expected one of {', '.join(_known())}")
            if isinstance(window, (int, np.integer)):
                window = (int(window), None)
            first, last = window
            if int(first) < 0 or (last is not None and int(last) < int(first)):
                raise ValueError(f"failures[{s!r}] must be (first_step >= 0, last_step >= first_step or None), got {window!r}")
            fails[s] = (int(first), None if last is None else int(last))
        object.__setattr__(self, "failures", fails)
        if self.kidnap is not None:
            step, target = self.kidnap
            if int(step) < 1 or int(target) < 0:
                raise ValueError(f"kidnap must be (step >= 1, route_step >= 0), got {self.kidnap!r}")
            object.__setattr__(self, "kidnap", (int(step), int(target)))
        _check("step_length", self.step_length, low_open=True)
        _check("dt", self.dt, low_open=True)

    def failed(self, sensor: str, step: int) -> bool:
        window = self.failures.get(sensor)
        if window is None:
            return False
        first, last = window
        return step >= first and (last is None or step <= last)

    def to_dict(self) -> dict:
        noise = asdict(self.noise)
        return {
            "sensors": list(self.sensors),
            "noise": noise,
            "failures": {k: list(v) for k, v in self.failures.items()},
            "kidnap": None if self.kidnap is None else list(self.kidnap),
            "step_length": self.step_length,
            "dt": self.dt,
        }

    @classmethod
    def from_dict(cls, data: dict) -> SimConfig:
        noise = dict(data.get("noise", {}))
        if noise.get("compass_interference") is not None:
            noise["compass_interference"] = tuple(noise["compass_interference"])
        return cls(
            sensors=tuple(data.get("sensors", SENSORS)),
            noise=NoiseConfig(**noise),
            failures={k: tuple(v) for k, v in data.get("failures", {}).items()},
            kidnap=None if data.get("kidnap") is None else tuple(data["kidnap"]),
            step_length=data.get("step_length", 5.0),
            dt=data.get("dt", 1.0),
        )
