"""Multi-sensor FastSLAM (thesis Ch. 6: §6.1, Figs. 6.1–6.3, App. C.2).

The filter is the conventional FastSLAM loop with the sensor side opened up
(Fig. 6.2: predict, calculate weights, resample; Fig. 6.3 in detail):

1. **predict** every particle from the control and the motion noise
   (thesis Alg. 9, :func:`~msslam_teach.localization.motion.predict_with_heading`);
2. for every reading in the scan, the **sensor algorithm** for its type
   returns one weight per particle, NaN for no opinion; the algorithm was
   created the first time such a reading arrived (lazy initialization,
   App. C.2) — a reading no algorithm handles is reported once and ignored;
3. the weights are **fused** by the chosen rule with the central per-sensor
   weight table (:mod:`msslam_teach.localization.fusion`, the one fusion
   module of every filter; the thesis sums with the table, the rule
   ``weighted``);
4. each sensor **trains** its map (the IR landmarks already did while
   weighing);
5. the weights pass the **weight filter** between resamplings (eq. 5.4, or
   the IIR low-pass with ``memory < 1``) and the particles are **resampled**
   every step, every k steps, or when the effective sample size drops;
   every sensor copies its per-particle state by the same index;
6. the **estimate** is the weighted mean of the particles, or the thesis'
   centroid of the heaviest of 3 k-means clusters (or the best particle,
   the mean).

Switching sensors is the sensor list alone (thesis §6.3: "only 1 line of
code"): the filter uses whatever readings arrive among the sensors it was
told to use.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from msslam_teach import checks, seeds
from msslam_teach.io.types import Control, Scan
from msslam_teach.localization.estimates import ESTIMATORS, extract_estimate
from msslam_teach.localization.fusion import NORMALIZE, RULES, check_weights, fuse_log
from msslam_teach.localization.motion import MotionNoise, predict_with_heading
from msslam_teach.localization.particles import ParticleSet, ResamplingPolicy, filter_weights, get_resampler
from msslam_teach.sensing.registry import get_sensor, is_sensor
from msslam_teach.slam.landmarks import LandmarkConfig
from msslam_teach.slam.sensors import SlamSensor, make_algorithm

THESIS_SENSOR_WEIGHTS = {"ir": 1.0, "joist": 1.0, "light": 1.0, "compass": 1.0}

DEFAULT_ESTIMATE = "weighted_mean"
"""The filter's default estimate. The thesis reports the centroid of the
heaviest of 3 k-means clusters; on a cloud with one mode that centroid is
the middle of one third of the cloud, so it carries part of the cloud's
spread into the estimate. Over 20 seeds at the thesis' settings the
weighted mean has the lower mean MSE on every row of Table 6.1 and both
after-failure rows of Table C.2 (geometric mean of the eight rows 14.8
in² against 19.4 for k-means, 15.2 for ``kmeans_merged``), and every
Table 6.1 comparison keeps its sign; the kidnapped robot is still
recovered on 20 of 20 seeds. ``estimate="kmeans"`` is the thesis' rule."""


@dataclass(frozen=True)
class FastSLAMConfig:
    """Settings of the multi-sensor FastSLAM filter, thesis defaults (§5.2.2, §6.1).

    Parameters
    ----------
    particles : int
        Number of particles (thesis: 100, "a reasonable trade-off").
    fusion : str
        ``product`` (default: Bayes' rule in log space), ``sum`` (the
        thesis' choice; with the central table it is ``weighted``),
        ``weighted``, ``mean`` or ``median``, as defined for every filter in
        :mod:`msslam_teach.localization.fusion`. Over 20 seeds the product
        beats the sum clearly on the thesis run (see the book's Table 6.1),
        so it is the default; the sum is one argument away.
    sensor_weights : dict
        The central per-sensor weight table ``{sensor: c_s}`` of the
        ``weighted`` and ``product`` rules; missing sensors weigh 1.
    normalize : str
        ``max``: scale each sensor's weights so its best particle scores 1
        before fusing (thesis §6.1.2, "resolved by normalizing"); ``none``.
    resampling : ResamplingPolicy
        Every step (thesis), every k steps with the weight filter, or by ESS.
    resampler : str
        ``systematic``, ``stratified``, ``residual`` or ``multinomial``.
    estimate : str
        ``weighted_mean`` (default), ``kmeans`` (the thesis: centroid of the
        heaviest of 3 clusters), ``kmeans_merged``, ``best``, ``mean``. The
        default was chosen by one criterion over every row of Tables 6.1
        and C.2 (the geometric mean of the rows' 20-seed mean MSEs; see
        :data:`DEFAULT_ESTIMATE`).
    motion : MotionNoise
        Noise the prediction assumes (§3.3.1: 1 in per 5 in, 0.005 rad).
    landmarks : LandmarkConfig
        The IR landmark filter (§6.2.1).
    corner_method : str
        IR corner extractor, ``split_merge`` (default: on the built-in room
        it finds more of the visible corners, more precisely, than the
        sliding window) or ``window`` (the thesis' angle test).
    start_sigma_xy, start_sigma_theta : float
        Spread of the particles around the known start, in and rad.
    estimate_before_resampling : bool
        Read the estimate off the weighted particles before resampling
        (resampling only adds noise), instead of after it as in thesis
        Fig. 6.3.
    """

    particles: int = 100
    fusion: str = "product"
    sensor_weights: dict = field(default_factory=lambda: dict(THESIS_SENSOR_WEIGHTS))
    normalize: str = "max"
    resampling: ResamplingPolicy = field(default_factory=ResamplingPolicy)
    resampler: str = "systematic"
    estimate: str = DEFAULT_ESTIMATE
    motion: MotionNoise = field(default_factory=MotionNoise)
    landmarks: LandmarkConfig = field(default_factory=LandmarkConfig)
    corner_method: str = "split_merge"
    start_sigma_xy: float = 0.0
    start_sigma_theta: float = 0.0
    estimate_before_resampling: bool = False

    def __post_init__(self):
        checks.whole("particles", self.particles, low=1)
        checks.one_of("fusion", self.fusion, RULES)
        checks.one_of("normalize", self.normalize, NORMALIZE)
        object.__setattr__(self, "sensor_weights", check_weights(self.sensor_weights))
        get_resampler(self.resampler)
        checks.one_of("estimate", self.estimate, ESTIMATORS)
        if not isinstance(self.resampling, ResamplingPolicy):
            raise ValueError(f"resampling must be a ResamplingPolicy, got {type(self.resampling).__name__}")
        if not isinstance(self.motion, MotionNoise):
            raise ValueError(f"motion must be a MotionNoise, got {type(self.motion).__name__}")
        if not isinstance(self.landmarks, LandmarkConfig):
            raise ValueError(f"landmarks must be a LandmarkConfig, got {type(self.landmarks).__name__}")
        for name in ("start_sigma_xy", "start_sigma_theta"):
            checks.non_negative(name, getattr(self, name))


class FastSLAM:
    """The multi-sensor FastSLAM filter of thesis Ch. 6.

    Parameters
    ----------
    world : WorldMap
        The room: its size, and the known maps the joist and light
        algorithms use (the IR algorithm never looks at the walls).
    start : (3,) array
        The known start pose.
    config : FastSLAMConfig
    sensors : sequence of str, optional
        Which reading types to use (e.g. ``("ir", "joist")``); ``None``
        uses every type that has an algorithm. Readings of other sensors
        are skipped.
    rng : numpy.random.Generator or int
    recorder : Recorder, optional
        Receives ``particles``, ``landmarks``, ``weights`` and ``message``.
    sensor_options : dict, optional
        Passed to the sensor factories (e.g. ``joist_map`` for a learned
        joist map, ``joist_config``, ``light_config``).
    algorithms : dict, optional
        Extra or replacement factories ``{sensor: factory(world, P, options)}``;
        every other sensor's algorithm comes from the sensor registry
        (:func:`~msslam_teach.slam.sensors.make_algorithm`).

    Attributes
    ----------
    particles : ParticleSet
    sensors : dict of str -> SlamSensor
        The algorithms created so far, in order of first appearance.
    ignored : list of str
        Reading types that no algorithm handles (reported once each).
    resample_steps : list of int
        Steps (counted from 1) after which the particles were resampled.
    last_index : (P,) int array or None
        The index of the last resampling: new particle ``j`` is a copy of
        old particle ``last_index[j]`` (its parent; following the parents
        back gives each particle's path, the FastSLAM path posterior).
    """

    def __init__(
        self,
        world,
        start,
        config: FastSLAMConfig | None = None,
        sensors=None,
        rng=None,
        recorder=None,
        sensor_options: dict | None = None,
        algorithms: dict | None = None,
    ):
        self.world = world
        self.config = config or FastSLAMConfig()
        self.rng = seeds.generator(rng)  # a Generator as it is, a seed through it, None as seed 0 (the one default)
        self._estimate_rng = np.random.default_rng(self.rng.integers(2**63))
        self.recorder = recorder
        self.factories = dict(algorithms or {})
        self.allowed = None if sensors is None else tuple(sensors)
        self.sensor_options = dict(sensor_options or {})
        self.sensor_options.setdefault("landmarks", self.config.landmarks)
        self.sensor_options.setdefault("corner_method", self.config.corner_method)
        start = np.asarray(start, dtype=float)
        if start.shape != (3,) or not np.all(np.isfinite(start)):
            raise ValueError(f"start must be a finite pose [x, y, theta], got {start!r}")
        self.start = start
        self.particles = ParticleSet.around(start, int(self.config.particles), self.rng, self.config.start_sigma_xy, self.config.start_sigma_theta)
        self.sensors: dict[str, SlamSensor] = {}
        self.ignored: list[str] = []
        self.messages: list[str] = []
        self.hooks: list = []
        self.steps = 0
        self._resampled = True
        self._estimate = start.copy()
        self.last_weights: dict = {}
        self.last_fused = None
        self.resample_steps: list[int] = []
        self.last_index = None
        self.resampler = get_resampler(self.config.resampler)
        # a sensor in the list whose algorithm cannot work on this map is an
        # error now, not at its first reading (e.g. light without a beacon)
        for name in self.allowed or ():
            if name not in self.factories and is_sensor(name) and get_sensor(name).check is not None:
                get_sensor(name).check(world)

    # -- sensors -----------------------------------------------------------
    def _report(self, text: str) -> None:
        self.messages.append(text)
        warnings.warn(text, RuntimeWarning, stacklevel=3)
        if self.recorder is not None:
            self.recorder.add("message", text)

    def _sensor(self, name: str) -> SlamSensor | None:
        """The algorithm for readings of ``name``, created on first use (App. C.2)."""
        algo = self.sensors.get(name)
        if algo is not None:
            return algo
        if name in self.ignored:
            return None
        factory = self.factories.get(name)
        algo = (
            make_algorithm(name, self.world, self.particles.n, self.sensor_options)
            if factory is None
            else factory(self.world, self.particles.n, self.sensor_options)
        )
        if algo is None:
            self.ignored.append(name)
            self._report(f"FastSLAM: no sensor algorithm handles '{name}' readings; they are ignored")
            return None
        self.sensors[name] = algo
        return algo

    def _uses(self, name: str) -> bool:
        return self.allowed is None or name in self.allowed

    # -- one step ------------------------------------------------------------
    def predict(self, control: Control) -> None:
        """Move every particle by the control with the motion noise (Alg. 9)."""
        predict_with_heading(self.particles, control, self.config.motion, self.rng)

    def weigh(self, scan: Scan) -> dict:
        """Every used sensor's log-weights for the current particles, ``{sensor: (P,)}``."""
        poses = self.particles.poses
        table = {}
        for reading in scan:
            if not self._uses(reading.sensor) or reading.sensor in table:
                continue
            algo = self._sensor(reading.sensor)
            if algo is None:
                continue
            lw = np.asarray(algo.log_weight(reading, poses), dtype=float)
            if lw.shape != (self.particles.n,):
                raise ValueError(f"sensor algorithm '{reading.sensor}' returned weights of shape {lw.shape}, expected ({self.particles.n},)")
            table[reading.sensor] = lw
        return table

    def step(self, control: Control, scan: Scan) -> None:
        """One FastSLAM step: predict, weigh, fuse, train, resample, estimate (Fig. 6.3)."""
        if not isinstance(scan, Scan):
            scan = Scan(scan)
        self.steps += 1
        self.predict(control)
        table = self.weigh(scan)
        self.last_weights = table
        fused = (
            fuse_log(table, self.config.fusion, self.config.sensor_weights, self.config.normalize, log_input=True)
            if table
            else np.full(self.particles.n, np.nan)
        )
        self.last_fused = fused
        poses = self.particles.poses
        for reading in scan:
            algo = self.sensors.get(reading.sensor)
            if algo is not None and self._uses(reading.sensor):
                algo.update(reading, poses)
        self.particles.log_w = filter_weights(self.particles.log_w, fused, self._resampled, self.config.resampling.memory)
        for hook in self.hooks:
            hook(self, control, scan)
        self._resampled = False
        if self.config.estimate_before_resampling:
            self._estimate = extract_estimate(self.particles, self.config.estimate, rng=self._estimate_rng)
        if self.config.resampling.should_resample(self.steps, self.particles):
            self.resample()
        if not self.config.estimate_before_resampling:
            self._estimate = extract_estimate(self.particles, self.config.estimate, rng=self._estimate_rng)
        if self.recorder is not None:
            self.recorder.add("particles", self.particles.poses)
            ir = self.sensors.get("ir")
            if ir is not None and hasattr(ir, "maps"):
                self.recorder.add("landmarks", ir.maps.landmarks(int(np.argmax(self.particles.log_w))))

    def resample(self) -> np.ndarray:
        """Resample by the weights; every sensor copies its per-particle state by the same index."""
        idx = self.resampler(self.particles.weights(), self.rng)
        self.particles = self.particles.take(idx)
        for algo in self.sensors.values():
            algo.resample(idx)
        self._resampled = True
        self.resample_steps.append(self.steps)
        self.last_index = idx
        return idx

    def reinitialize(self, poses, keep_map_of: int | None = None) -> None:
        """Replace every particle by ``poses`` ``(P, 3)`` with equal weights (kidnap recovery).

        Each sensor with per-particle maps gives every new particle a copy of
        the map of old particle ``keep_map_of`` (default: the heaviest), so
        the world-frame map learned so far is kept.
        """
        poses = np.asarray(poses, dtype=float)
        if poses.shape != (self.particles.n, 3):
            raise ValueError(f"reinitialize needs ({self.particles.n}, 3) poses, got {poses.shape}")
        src = int(np.argmax(self.particles.log_w)) if keep_map_of is None else int(keep_map_of)
        for algo in self.sensors.values():
            maps = getattr(algo, "maps", None)
            if maps is not None:
                maps.copy_map(src)
        self.particles = ParticleSet.from_poses(poses)
        self._resampled = True

    def estimate(self) -> np.ndarray:
        """The pose estimate after the last step (the start before the first)."""
        return self._estimate.copy()


def make_fastslam(world, start, sensors=(), rng=None, recorder=None, **options):
    """Factory for the method registry (``--method slam``).

    Options are :class:`FastSLAMConfig` fields (or ``config=``), plus
    ``sensor_options``, ``algorithms`` and ``hooks``: callables
    ``hook(slam, control, scan)`` run every step after the weights are
    computed and before resampling (the training recorder and the kidnap
    monitor of :mod:`msslam_teach.slam.robustness` are hooks).
    ``sensors=()`` (no sensors) gives prediction only, the thesis' "no
    sensors" run.
    """
    sensor_options = options.pop("sensor_options", None)
    algorithms = options.pop("algorithms", None)
    hooks = list(options.pop("hooks", None) or [])
    config = options.pop("config", None)
    if config is None:
        config = FastSLAMConfig(**options)
    elif options:
        raise ValueError(f"pass either config= or FastSLAMConfig fields, not both ({', '.join(sorted(options))})")
    slam = FastSLAM(world, start, config, sensors=tuple(sensors), rng=rng, recorder=recorder, sensor_options=sensor_options, algorithms=algorithms)
    for hook in hooks:
        if hasattr(hook, "attach"):
            hook.attach(slam)
        slam.hooks.append(hook)
    return slam
