"""The one registry of sensors: what a sensor name means to the simulator, the filters and the CLI.

A sensor is registered once, by name, with up to three *roles*:

``model(world, noise=None, **options) -> SensorModel``
    The sensor model on a known map (:class:`~msslam_teach.sensing.base.SensorModel`):
    the grid filter and the particle filter weigh readings with it, and
    FastSLAM uses it as a known map unless the sensor has a ``slam`` role.
    A ``SensorModel`` subclass may be given: its ``from_world`` is the
    factory (``cls(world)`` if it has none).
``simulate(pose, world, noise, rng) -> data or None``
    What the simulated robot reads at the true ``pose`` ``[x, y, theta]``
    (``noise`` is the :class:`~msslam_teach.simconfig.NoiseConfig`, ``rng``
    the sensor's own ``numpy.random.Generator``); ``None`` is no reading
    this step. The simulator wraps the data in a
    :class:`~msslam_teach.io.types.Reading` named after the sensor.
``slam(world, particles, options) -> SensorModel``
    FastSLAM's algorithm for a sensor whose map is learned per particle
    (``update``, ``resample``); ``options`` is FastSLAM's
    ``sensor_options`` dict (``options["noise"]``, ``options[name]``...).
    Without it FastSLAM uses the ``model`` as a known map.

and a ``check(world)`` that raises ``ValueError`` when the sensor cannot work
on a map (the light sensor without a beacon); FastSLAM calls it when it is
built. ``kind="scan"`` sensors report readings in the scan; ``kind="control"``
ones (gyro, encoder) report through the control and drive the prediction.

A role may be registered by a different module from the others (the
simulator's module registers the built-in sensors' ``simulate``, the SLAM
package their ``slam``), but each role only once unless ``replace=True``.

Sensors outside the package are found by :func:`load_plugins`, which runs
the first time the registry is asked for a sensor: every entry point of the
group ``msslam_teach.sensors`` (a module, imported, or a function, called
with no argument) and every module named in the environment variable
``MSSLAM_SENSOR_PLUGINS`` (comma-separated module names or ``.py`` files).
A plugin that cannot be loaded is a :class:`~msslam_teach.errors.UserError`.

Example (a complete plugin; ``book/07b`` and ``CONTRIBUTING.md`` say more)::

    import numpy as np
    from msslam_teach.sensing import SensorModel, check_poses, register_sensor

    class RangeToWall(SensorModel):
        sensor, needs_heading = "east_range", False
        def __init__(self, world, sigma=2.0):
            self.world, self.sigma = world, sigma
        def log_weight(self, reading, poses):
            x = check_poses(poses)[:, 0]
            return -0.5 * ((self.world.width - x - reading.data) / self.sigma) ** 2

    def east_range(pose, world, noise, rng):
        return world.width - pose[0] + rng.normal(0.0, 2.0)

    register_sensor("east_range", model=RangeToWall, simulate=east_range)
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from dataclasses import dataclass
from dataclasses import replace as _replace

from msslam_teach import checks
from msslam_teach.errors import UserError

ENTRY_POINT_GROUP = "msslam_teach.sensors"
"""The entry-point group a package registers its sensors under."""

PLUGIN_ENV = "MSSLAM_SENSOR_PLUGINS"
"""Environment variable: comma-separated modules (or ``.py`` files) that register sensors."""

KINDS = ("scan", "control")
ROLES = ("model", "simulate", "slam", "check")


@dataclass(frozen=True)
class SensorSpec:
    """A registered sensor: its name, kind and roles (see the module's docs)."""

    name: str
    kind: str = "scan"
    model: object = None
    simulate: object = None
    slam: object = None
    check: object = None

    def build_model(self, world, noise=None, **options):
        """The sensor model on ``world``; ``ValueError`` if the sensor has none."""
        if self.model is None:
            raise ValueError(f"sensor {self.name!r} has no model for the grid and particle filters (only {', '.join(self.roles()) or 'no roles'})")
        factory = self.model
        if isinstance(factory, type):
            factory = getattr(factory, "from_world", None) or (lambda world, noise=None, _cls=self.model, **kw: _cls(world, **kw))
        return factory(world, noise, **options)

    def roles(self) -> tuple:
        """The roles this sensor has, of ``model, simulate, slam, check``."""
        return tuple(r for r in ROLES if getattr(self, r) is not None)


_REGISTRY: dict[str, SensorSpec] = {}
_BUILTIN: set = set()
_plugins_loaded = False


def register_sensor(name: str, *, model=None, simulate=None, slam=None, check=None, kind: str = "scan", replace: bool = False) -> SensorSpec:
    """Register a sensor, or add roles to one already registered.

    Parameters
    ----------
    name : str
        The reading's sensor name (``Reading.sensor``, ``--sensors``):
        lower-case letters, digits and ``_``, starting with a letter.
    model, simulate, slam, check : callable, optional
        The roles (see the module's docs); at least one.
    kind : {"scan", "control"}
    replace : bool
        Replace roles the sensor already has (otherwise a ``ValueError``).

    Returns
    -------
    SensorSpec
        The sensor as registered now.
    """
    if not isinstance(name, str) or not name or not (name[0].isalpha() and name.isascii() and name.replace("_", "a").isalnum() and name == name.lower()):
        raise ValueError(f"sensor name must be lower-case letters, digits and _, starting with a letter, got {name!r}")
    if name in ("none", "all"):
        raise ValueError(f"sensor name {name!r} is taken by --sensors (none / all)")
    checks.one_of("sensor kind", kind, KINDS)
    given = {"model": model, "simulate": simulate, "slam": slam, "check": check}
    given = {k: v for k, v in given.items() if v is not None}
    if not given:
        raise ValueError(f"register_sensor({name!r}) needs at least one of model=, simulate=, slam=, check=")
    for role, fn in given.items():
        if not callable(fn):
            raise ValueError(f"sensor {name!r}: {role} must be callable, got {type(fn).__name__}")
    old = _REGISTRY.get(name)
    if old is None:
        spec = SensorSpec(name, kind, **given)
    else:
        if old.kind != kind and not replace:
            raise ValueError(f"sensor {name!r} is registered as a {old.kind} sensor, not {kind}")
        clash = [r for r in given if getattr(old, r) is not None and getattr(old, r) is not given[r]]
        if clash and not replace:
            raise ValueError(f"sensor {name!r} already has a {' and a '.join(clash)} role; pass replace=True to replace it")
        spec = _replace(old, kind=kind, **given)
    _REGISTRY[name] = spec
    return spec


def unregister_sensor(name: str) -> None:
    """Remove a sensor and all its roles (tests use it to clean up); a built-in one cannot be removed."""
    if name in _BUILTIN:
        raise ValueError(f"sensor {name!r} is built in and cannot be unregistered")
    _REGISTRY.pop(name, None)


def _mark_builtin(*names) -> None:
    _BUILTIN.update(names)


def is_builtin(name: str) -> bool:
    return name in _BUILTIN


def get_sensor(name: str) -> SensorSpec:
    """The registered sensor ``name``; ``ValueError`` listing the known ones."""
    load_plugins()
    spec = _REGISTRY.get(name)
    if spec is None:
        raise ValueError(f"unknown sensor {name!r}; expected one of {', '.join(_REGISTRY)}")
    return spec


def is_sensor(name: str) -> bool:
    load_plugins()
    return name in _REGISTRY


def sensor_names(kind: str | None = "scan", role: str | None = None) -> tuple:
    """Registered sensor names, in the order registered (built-ins first).

    ``kind`` ``"scan"`` (default), ``"control"`` or None for both; ``role``
    keeps only sensors with that role (``model``, ``simulate``, ``slam``).
    """
    load_plugins()
    if role is not None and role not in ROLES:
        raise ValueError(f"role must be one of {', '.join(ROLES)}, got {role!r}")
    return tuple(n for n, s in _REGISTRY.items() if (kind is None or s.kind == kind) and (role is None or getattr(s, role) is not None))


def scan_models(sensors) -> list:
    """The names in ``sensors`` that a grid or particle filter can weigh: scan sensors with a model.

    Control sensors (gyro, encoder) and sensors with no model (learned only
    in SLAM) are left out; a name that is not registered at all is a
    ``ValueError``.
    """
    out = []
    for name in sensors:
        spec = get_sensor(name)
        if spec.kind == "scan" and spec.model is not None:
            out.append(name)
    return out


def build_models(world, sensors, noise=None, options=None) -> dict:
    """``{name: model}`` for the named sensors, each ``spec.build_model(world, noise, **options[name])``."""
    options = dict(options or {})
    return {name: get_sensor(name).build_model(world, noise, **dict(options.get(name) or {})) for name in sensors}


# -- plugins ------------------------------------------------------------------------------
def _load_module(spec_text: str):
    if spec_text.endswith(".py") or os.sep in spec_text:
        path = os.path.abspath(spec_text)
        if not os.path.isfile(path):
            raise FileNotFoundError(f"no such file {path}")
        mod_name = "msslam_teach_plugin_" + os.path.splitext(os.path.basename(path))[0]
        if mod_name in sys.modules:
            return sys.modules[mod_name]
        spec = importlib.util.spec_from_file_location(mod_name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[mod_name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[mod_name]
            raise
        return module
    return importlib.import_module(spec_text)


def load_plugins(force: bool = False) -> list:
    """Load the sensor plugins once: the ``msslam_teach.sensors`` entry points and ``$MSSLAM_SENSOR_PLUGINS``.

    Returns the names of what was loaded (``[]`` when already done, unless
    ``force``). A plugin that cannot be loaded raises a
    :class:`~msslam_teach.errors.UserError` naming it and what was expected.
    """
    global _plugins_loaded
    if _plugins_loaded and not force:
        return []
    _plugins_loaded = True  # before loading: a plugin may query the registry
    loaded = []
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            obj = ep.load()
            if callable(obj) and not isinstance(obj, type(sys)):
                obj()
        except Exception as exc:
            _plugins_loaded = False
            raise UserError(
                f"the sensor plugin failed to load ({type(exc).__name__}: {exc}); expected an importable module or function that registers sensors",
                f"entry point {ENTRY_POINT_GROUP}",
                f"{ep.name} = {ep.value}",
            ) from exc
        loaded.append(ep.value)
    for text in [t.strip() for t in os.environ.get(PLUGIN_ENV, "").split(",")]:
        if not text:
            continue
        try:
            _load_module(text)
        except Exception as exc:
            _plugins_loaded = False
            raise UserError(
                f"the sensor plugin failed to import ({type(exc).__name__}: {exc}); expected an importable module name or .py file that registers sensors",
                PLUGIN_ENV,
                text,
            ) from exc
        loaded.append(text)
    return loaded


__all__ = [
    "ENTRY_POINT_GROUP",
    "PLUGIN_ENV",
    "SensorSpec",
    "build_models",
    "get_sensor",
    "is_builtin",
    "is_sensor",
    "load_plugins",
    "register_sensor",
    "scan_models",
    "sensor_names",
    "unregister_sensor",
]
