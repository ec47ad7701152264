"""Sensor algorithms: what each reading says about where the robot is.

API (shared by the grid filter, the particle filter and FastSLAM): every
model is a :class:`SensorModel` built from the map and the simulator's noise,
``Model.from_world(world, noise)``, with ``sensor`` naming the reading it
handles and four methods, all vectorized over poses: ``weight(reading,
poses)`` → ``(P,)`` non-negative likelihoods for poses ``(P, 3)`` ``[x, y,
theta]`` (NaN where the model has no opinion); ``log_weight(reading, poses)``;
``likelihood_grid(reading, grid, heading=None)`` → the thesis' probability
map on a :class:`GridSpec` (``(ny, nx)``, or ``(n_theta, ny, nx)`` with
heading bins; a 2-D grid needs the known ``heading``); and
``candidates(reading, n, rng, heading=None)`` → ``(n, 3)`` poses drawn from
that map. Readings are :class:`~msslam_teach.io.types.Reading` objects (the
encoder ring and gyro heading models take :func:`encoder_reading` /
:func:`gyro_reading`, which carry the previous estimate); a bad reading (NaN
in a scan, a bearing outside [-pi, pi], a non-finite joist value) raises
``ValueError`` naming it. :func:`extract_corners` gives the robot-frame IR
corners (sliding window or split-and-merge, thesis §2.1.2.3);
:func:`models_for` builds the models for a list of sensor names.
"""

from msslam_teach.sensing.base import GridSpec, SensorModel
from msslam_teach.sensing.corners import extract_corners, to_world
from msslam_teach.sensing.encoder import EncoderConfig, EncoderRingModel, Travel, encoder_reading
from msslam_teach.sensing.heading import CompassModel, GyroHeadingModel, HeadingChange, HeadingConfig, gyro_reading
from msslam_teach.sensing.ir import IRConfig, IRCornerModel
from msslam_teach.sensing.joist import JoistConfig, JoistModel
from msslam_teach.sensing.light import LightConfig, LightModel

MODEL_CLASSES = {
    "ir": IRCornerModel,
    "joist": JoistModel,
    "light": LightModel,
    "compass": CompassModel,
    "encoder": EncoderRingModel,
    "gyro": GyroHeadingModel,
}


def models_for(world, sensors, noise=None, **options) -> dict:
    """``{name: model}`` for the named sensors, each ``Model.from_world(world, noise)``.

    Parameters
    ----------
    world : WorldMap
    sensors : iterable of str
        Names from ``ir, joist, light, compass, encoder, gyro``.
    noise : NoiseConfig, optional
        The simulator's noise, to set each model's sigmas.
    options : dict
        ``{name: {field: value}}`` config overrides per sensor; ``learned=``
        for the joist model goes in ``options["joist"]``.
    """
    out = {}
    for name in sensors:
        if name not in MODEL_CLASSES:
            raise ValueError(f"no sensor model for {name!r}; expected some of {', '.join(MODEL_CLASSES)}")
        out[name] = MODEL_CLASSES[name].from_world(world, noise, **dict(options.get(name, {})))
    return out


__all__ = [
    "MODEL_CLASSES",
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
    "Travel",
    "encoder_reading",
    "extract_corners",
    "gyro_reading",
    "models_for",
    "to_world",
]
