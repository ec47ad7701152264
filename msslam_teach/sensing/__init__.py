"""Sensor algorithms: what each reading says about where the robot is.

The contract (shared by the grid filter, the particle filter and FastSLAM)
is :class:`SensorModel`: ``sensor`` names the readings a model handles, and
``log_weight(reading, poses)`` or ``weight(reading, poses)`` gives the
(log-)likelihood at poses ``(P, 3)`` ``[x, y, theta]``, NaN where the model
has no opinion; ``likelihood_grid(reading, grid, heading=None)`` gives the
thesis' probability map on a :class:`GridSpec` (``(ny, nx)``, or
``(n_theta, ny, nx)`` with heading bins; a 2-D grid needs the known
``heading``) and ``candidates(reading, n, rng, heading=None)`` poses drawn
from it; ``update`` and ``resample`` hold a map learned per particle in
FastSLAM. Every sensor is registered in one place,
:mod:`msslam_teach.sensing.registry` (:func:`register_sensor`): the filters,
the simulator and ``--sensors`` take their sensors from there, so a new
sensor plugs in by registering it.

Readings are :class:`~msslam_teach.io.types.Reading` objects (the encoder
ring and gyro heading models take :func:`encoder_reading` /
:func:`gyro_reading`, which carry the previous estimate); a bad reading (NaN
in a scan, a bearing outside [-pi, pi], a non-finite joist value) raises
``ValueError`` naming it. :func:`extract_corners` gives the robot-frame IR
corners (sliding window or split-and-merge, thesis §2.1.2.3);
:func:`models_for` builds the models for a list of sensor names.
"""

from msslam_teach.sensing import registry as _registry
from msslam_teach.sensing.base import GridSpec, SensorModel, check_poses
from msslam_teach.sensing.corners import extract_corners, to_world
from msslam_teach.sensing.encoder import EncoderConfig, EncoderRingModel, Travel, encoder_reading
from msslam_teach.sensing.heading import CompassModel, GyroHeadingModel, HeadingChange, HeadingConfig, gyro_reading
from msslam_teach.sensing.ir import IRConfig, IRCornerModel
from msslam_teach.sensing.joist import JoistConfig, JoistModel
from msslam_teach.sensing.light import LightConfig, LightModel, require_beacon
from msslam_teach.sensing.registry import (
    SensorSpec,
    build_models,
    get_sensor,
    is_sensor,
    load_plugins,
    register_sensor,
    scan_models,
    sensor_names,
    unregister_sensor,
)

# the built-in sensors' models; the simulator (msslam_teach.sim.sensors) and
# FastSLAM (msslam_teach.slam.sensors) register their other roles
register_sensor("ir", model=IRCornerModel)
register_sensor("joist", model=JoistModel)
register_sensor("light", model=LightModel, check=require_beacon)
register_sensor("compass", model=CompassModel)
register_sensor("gyro", model=GyroHeadingModel, kind="control")
register_sensor("encoder", model=EncoderRingModel, kind="control")
_registry._mark_builtin("ir", "joist", "light", "compass", "gyro", "encoder")

# the magnetometer (book chapter "Adding a sensor") registers its three roles in its own module
from msslam_teach.sensing import magnetic as _magnetic  # noqa: E402, F401


def models_for(world, sensors, noise=None, **options) -> dict:
    """``{name: model}`` for the named sensors, each built by its registered model factory.

    Parameters
    ----------
    world : WorldMap
    sensors : iterable of str
        Registered sensor names (built in: ``ir, joist, light, compass,
        encoder, gyro``).
    noise : NoiseConfig, optional
        The simulator's noise, to set each model's sigmas.
    options : dict
        ``{name: {field: value}}`` config overrides per sensor; ``learned=``
        for the joist model goes in ``options["joist"]``.
    """
    for name in sensors:
        if not is_sensor(name) or get_sensor(name).model is None:
            raise ValueError(f"no sensor model for {name!r}; expected some of {', '.join(sensor_names(None, 'model'))}")
    return build_models(world, sensors, noise, options)


__all__ = [
    "CompassModel",
    "EncoderConfig",
    "EncoderRingModel",
    "GridSpec",
    "GyroHeadingModel",
    "HeadingChange",
    "HeadingConfig",
    "IRConfig",
    "IRCornerModel",
    "JoistConfig",
    "JoistModel",
    "LightConfig",
    "LightModel",
    "SensorModel",
    "SensorSpec",
    "Travel",
    "build_models",
    "check_poses",
    "encoder_reading",
    "extract_corners",
    "get_sensor",
    "gyro_reading",
    "is_sensor",
    "load_plugins",
    "models_for",
    "register_sensor",
    "require_beacon",
    "scan_models",
    "sensor_names",
    "to_world",
    "unregister_sensor",
]
