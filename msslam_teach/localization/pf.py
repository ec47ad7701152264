"""The multi-sensor particle filter (thesis Alg. 7, improved as in §5.2.2.1–5.2.2.3).

One step, as in thesis Fig. 6.2:

1. **Predict** every particle by the control: Alg. 9 (turn by the gyro with
   its noise, then drive with the encoder's) or Alg. 8 (a known heading).
2. **Weight** every particle by every sensor that has a reading: each
   sensor model's ``weight(reading, poses)`` gives the likelihood at the
   particles' own poses, so nothing is computed on the full map (the
   "Grid Calculation" improvement of §5.2.2.1) and every particle can have
   its own heading (§5.2.2.2). NaN abstains; a sensor with no reading is
   skipped; if no sensor has an opinion the weights stay as they were.
3. **Fuse** the sensors' likelihoods per particle with the fusion module
   every filter shares (:mod:`msslam_teach.localization.fusion`): the
   thesis' sum (Alg. 5), a weighted sum with a central weight table
   (Alg. 6), mean, median, or the product (proper Bayes, in the log domain).
4. **Accumulate** the weight between resamplings (eq. 5.4) and **resample**
   when the policy says so (every step, every k steps, or low ESS).
5. **Watch for a kidnapping** (App. C.2) and, on an alarm, **regenerate**
   particles from the fused probability map; optionally **inject** a few
   particles drawn from that map while the cloud is spread out (§5.2.2.1
   "Particle Generation").
6. **Estimate** the pose (§6.1.2): k-means over the particles by default.

Book chapter *Particle filters*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from msslam_teach import checks, seeds
from msslam_teach.localization.estimates import ESTIMATORS, circular_mean, extract_estimate
from msslam_teach.localization.fusion import RULES, check_weights, fuse, fuse_log
from msslam_teach.localization.kidnap import LikelihoodRatioConfig, LikelihoodRatioDetector, cloud_likelihood
from msslam_teach.localization.motion import MotionNoise, predict_known_heading, predict_with_heading
from msslam_teach.localization.particles import ParticleSet, ResamplingPolicy, check_count, filter_weights, get_resampler, weighted_sum
from msslam_teach.world.geometry import wrap_angle


@dataclass(frozen=True)
class PFConfig:
    """Settings of the particle filter, thesis defaults (§5.2.2, §6.1.2).

    Parameters
    ----------
    particles : int
        Number of particles (thesis: 100, "a reasonable trade-off").
    resampler : str
        ``systematic`` (default), ``stratified``, ``residual`` or ``multinomial``.
    resampling : ResamplingPolicy
        When to resample and the eq. 5.4 weight filter between resamplings
        (thesis: every step).
    fusion : str
        ``product`` (default, proper Bayes), ``sum`` (the thesis' choice,
        made "mainly because its simplicity for visualization", §6.1.2),
        ``weighted``, ``mean`` or ``median``. Measured on the default map
        (book chapter *Particle filters*): with the sum, adding the light,
        joist and compass to the IR *raises* the error, because a sum of
        likelihoods that each peak near 1 barely separates good particles
        from bad ones (the thesis' "0.6 vs 0.7" warning); with the product
        the weak sensors sharpen the IR instead.
    sensor_weights : dict
        The central weight table (``weighted`` and ``product`` rules); a
        missing sensor counts 1.
    motion : MotionNoise
        Noise of the prediction (§3.3.1: 1 in per 5 in, 0.005 rad).
    heading : str
        ``gyro`` (Alg. 9, each particle its own heading) or ``known``
        (Alg. 8, all particles on the integrated gyro heading).
    estimate : str
        ``kmeans_merged`` (default: the thesis' k-means, with clusters
        closer than 12 in merged into the winner), ``kmeans`` (thesis as
        written, which reports a third of a unimodal cloud and so sits off
        its centre), ``weighted_mean``, ``mean`` or ``best``. Taken from
        the weighted cloud before resampling.
    unknown_start : bool
        Spread the particles over the free space with any heading
        (§5.2.2.3) instead of around the start pose.
    start_sigma_xy, start_sigma_theta : float
        Spread around a known start, in and rad.
    injection : float
        Fraction of particles replaced each step by new ones while the
        cloud is spread out, in [0, 1) (§5.2.2.1, "Particle Generation").
    injection_source : str
        ``map`` (default): the new particles are drawn from the fused
        probability map; ``uniform``: scattered at random over the free
        space with any heading (plain random injection).
    injection_spread : float
        The cloud counts as spread out when the weighted RMS distance of
        the particles from their mean exceeds this (in).
    generation_cell : float
        Cell size of the probability map particles are drawn from (in).
    generation_fusion : str
        Fusion rule of that map. ``product`` by default: a sum puts most of
        the mass where only one sensor agrees (the light line, every joist).
    free_margin : float
        Free space = inside the room and at least this far from a wall (in).
    kidnap : LikelihoodRatioConfig or None
        Kidnap detection and recovery (App. C.2); None switches it off.
    """

    particles: int = 100
    resampler: str = "systematic"
    resampling: ResamplingPolicy = field(default_factory=ResamplingPolicy)
    fusion: str = "product"
    sensor_weights: dict = field(default_factory=dict)
    motion: MotionNoise = field(default_factory=MotionNoise)
    heading: str = "gyro"
    estimate: str = "kmeans_merged"
    unknown_start: bool = False
    start_sigma_xy: float = 0.5
    start_sigma_theta: float = 0.02
    injection: float = 0.0
    injection_source: str = "map"
    injection_spread: float = 10.0
    generation_cell: float = 2.0
    generation_fusion: str = "product"
    free_margin: float = 1.0
    kidnap: LikelihoodRatioConfig | None = field(default_factory=LikelihoodRatioConfig)

    def __post_init__(self):
        check_count(self.particles)
        get_resampler(self.resampler)
        if not isinstance(self.resampling, ResamplingPolicy):
            raise ValueError(f"resampling must be a ResamplingPolicy, got {type(self.resampling).__name__}")
        for name in ("fusion", "generation_fusion"):
            if getattr(self, name) not in RULES:
                raise ValueError(f"{name} rule {getattr(self, name)!r} is not known; expected one of {', '.join(RULES)}")
        object.__setattr__(self, "sensor_weights", check_weights(self.sensor_weights))
        if not isinstance(self.motion, MotionNoise):
            raise ValueError(f"motion must be a MotionNoise, got {type(self.motion).__name__}")
        checks.one_of("heading (gyro: Alg. 9, known: Alg. 8)", self.heading, ("gyro", "known"))
        if self.estimate not in ESTIMATORS:
            raise ValueError(f"estimate {self.estimate!r} is not known; expected one of {', '.join(ESTIMATORS)}")
        for name in ("start_sigma_xy", "start_sigma_theta", "free_margin"):
            checks.non_negative(name, getattr(self, name))
        for name in ("injection_spread", "generation_cell"):
            checks.positive(name, getattr(self, name))
        checks.fraction("injection", self.injection, low_open=False)
        checks.one_of("injection_source", self.injection_source, ("map", "uniform"))
        if self.kidnap is not None and not isinstance(self.kidnap, LikelihoodRatioConfig):
            raise ValueError(f"kidnap must be a LikelihoodRatioConfig or None, got {type(self.kidnap).__name__}")


def _spawn(rng: np.random.Generator) -> np.random.Generator:
    """An independent child of ``rng`` that leaves ``rng``'s own stream untouched."""
    try:
        return rng.spawn(1)[0]
    except (TypeError, AttributeError):  # a bit generator made without a SeedSequence
        return np.random.Generator(rng.bit_generator.jumped())


class ParticleFilter:
    """Multi-sensor particle-filter localization on a known map (thesis Alg. 7).

    Parameters
    ----------
    world : WorldMap
    models : dict of str -> SensorModel
        The sensor models, e.g. ``msslam_teach.sensing.models_for(world,
        ["ir", "joist", "light", "compass"])`` (any registered sensor, see
        :mod:`msslam_teach.sensing.registry`); the key is the reading's
        sensor name.
    start : (3,) array
        The start pose (used unless ``config.unknown_start``).
    config : PFConfig
    rng : numpy.random.Generator, seed or None
        The particles' stream (None: seed 0, :func:`msslam_teach.seeds.generator`).
    recorder : Recorder, optional
        Receives ``particles`` ``(P, 3)`` every step and ``kidnap`` (the
        step) on every alarm.

    Attributes
    ----------
    particles : ParticleSet
    step_count : int
        Steps done; the step being processed has index ``step_count`` (from 0,
        like the simulator).
    kidnap_alarms : list of int
        Steps at which a kidnapping was detected.
    ratios : list of float
        The kidnap detector's observed/expected ratio at every step (NaN
        when no counted sensor spoke or detection is off).
    last : dict
        Diagnostics of the last step: per-sensor likelihoods at the
        particles, ``ess``, ``resampled``, ``ratio``.
    """

    def __init__(self, world, models: dict, start, config: PFConfig | None = None, rng: np.random.Generator | None = None, recorder=None):
        rng = seeds.generator(rng)
        self.world = world
        self.config = config or PFConfig()
        self.rng = rng
        # the estimate's own stream (k-means' start), spawned without drawing from rng: whether
        # or not an estimator draws random numbers, the particles' stream stays the same
        self._estimate_rng = _spawn(rng)
        self.recorder = recorder
        self.models = dict(models)
        for name, m in self.models.items():
            if not callable(getattr(m, "weight", None)):
                raise ValueError(f"sensor model for {name!r} has no weight(reading, poses) method")
        self._resample = get_resampler(self.config.resampler)
        self.detector = LikelihoodRatioDetector(self.config.kidnap) if self.config.kidnap is not None else None
        self._free = self._free_cells(self.config.generation_cell)
        self.start = np.asarray(start, dtype=float)
        if self.start.shape != (3,) or not np.all(np.isfinite(self.start)):
            raise ValueError(f"start must be a finite pose [x, y, theta], got {start!r}")
        self.step_count = 0
        self.kidnap_alarms: list[int] = []
        self.ratios: list[float] = []
        self.last: dict = {}
        self._heading = float(self.start[2])  # Alg. 8's integrated heading
        self._estimate = None
        if self.config.unknown_start:
            self.particles = self.uniform_particles(self.config.particles)
        else:
            self.particles = ParticleSet.around(self.start, self.config.particles, rng, self.config.start_sigma_xy, self.config.start_sigma_theta)

    # -- free space and particle generation --------------------------------
    def _free_cells(self, cell: float) -> np.ndarray:
        """Centres ``(F, 2)`` of the cells of free space (in the room, ``free_margin`` from walls)."""
        w, h = self.world.width, self.world.height
        xs = np.arange(cell / 2, w, cell)
        ys = np.arange(cell / 2, h, cell)
        gx, gy = np.meshgrid(xs, ys)
        pts = np.column_stack([gx.ravel(), gy.ravel()])
        ok = self.world.clearance(pts) >= self.config.free_margin
        return pts[ok]

    def uniform_particles(self, n: int) -> ParticleSet:
        """``n`` particles spread evenly at random over the free space, any heading (§5.2.2.3)."""
        cell = self.config.generation_cell
        idx = self.rng.integers(0, len(self._free), n)
        xy = self._free[idx] + self.rng.uniform(-cell / 2, cell / 2, (n, 2))
        return ParticleSet(xy[:, 0], xy[:, 1], self.rng.uniform(-np.pi, np.pi, n))

    def probability_map(self, scan, headings=None, rule: str | None = None):
        """The fused probability map of ``scan`` over the free cells.

        Parameters
        ----------
        scan : Scan
        headings : float or (H,) array, optional
            Heading(s) to evaluate every cell at; by default
            :meth:`generation_headings`.
        rule : str, optional
            Fusion rule (default ``config.generation_fusion``).

        Returns
        -------
        cells : (H * F, 3) ndarray
            Free-cell poses ``[x, y, heading]``, heading by heading.
        fused : (H * F,) ndarray
            The fused likelihood of each pose (NaN if no sensor spoke).
        """
        if headings is None:
            headings, _ = self.generation_headings(scan)
        headings = np.atleast_1d(np.asarray(headings, dtype=float))
        f = len(self._free)
        cells = np.column_stack([np.tile(self._free, (headings.size, 1)), np.repeat(headings, f)])
        per = self._sensor_likelihoods(scan, cells, position_only=True)
        return cells, self._fuse_values(per, len(cells), rule or self.config.generation_fusion)

    def generation_headings(self, scan):
        """Headings to draw new particles at, and the spread to jitter them by (rad).

        The compass reading if there is one (its sigma); else the particles'
        mean heading if they agree on one (resultant length >= 0.9, their
        circular spread); else eight heading bins around the circle (half a
        bin), as after an unknown start without a compass.
        """
        r = scan.get("compass") if "compass" in self.models else None
        if r is not None:
            sigma = getattr(getattr(self.models["compass"], "config", None), "sigma", 0.05)
            return np.array([float(r.data)]), float(sigma)
        w = self.particles.weights()
        resultant = float(np.hypot(weighted_sum(w, np.cos(self.particles.theta)), weighted_sum(w, np.sin(self.particles.theta))))
        if resultant >= 0.9:
            # round-off can put the length of a mean of unit vectors a hair above 1
            # (all particles on one heading, as with Alg. 8): the spread is then 0
            spread = float(np.sqrt(-2.0 * np.log(resultant))) if resultant < 1.0 else 0.0
            return np.array([circular_mean(self.particles.theta, w)]), spread
        bins = 8
        return -np.pi + (np.arange(bins) + 0.5) * (2 * np.pi / bins), np.pi / bins

    def generate(self, scan, n: int) -> np.ndarray:
        """``n`` poses drawn from the fused probability map (§5.2.2.1, App. C.2).

        Cells (and headings, see :meth:`generation_headings`) are drawn with
        probability proportional to the fused likelihood, jittered inside
        the cell and by the heading spread. With no sensor speaking, the
        draws are uniform over the free space.

        Returns
        -------
        (n, 3) ndarray
        """
        n = check_count(n)
        headings, spread = self.generation_headings(scan)
        cells, fused = self.probability_map(scan, headings)
        p = np.where(np.isfinite(fused), np.maximum(fused, 0.0), 0.0)
        if not p.sum() > 0:
            p = np.ones_like(p)
        idx = self._resample(p, self.rng, n)
        self.rng.shuffle(idx)
        cell = self.config.generation_cell
        xy = cells[idx, :2] + self.rng.uniform(-cell / 2, cell / 2, (n, 2))
        if headings.size > 1:
            th = cells[idx, 2] + self.rng.uniform(-spread, spread, n)
        else:
            th = cells[idx, 2] + spread * self.rng.standard_normal(n)
        return np.column_stack([xy, wrap_angle(th)])

    # -- weighting ----------------------------------------------------------
    def _sensor_likelihoods(self, scan, poses, position_only: bool = False, complete: set | None = None) -> dict:
        """``{sensor: (P,) likelihoods}`` for every modelled sensor with a reading (NaN kept).

        ``complete``, if given, receives the names of the sensors that have
        an opinion at every pose (no NaN), so that the step need not look
        for NaN again.
        """
        out = {}
        n = len(poses)
        for name, model in self.models.items():
            if position_only and not getattr(model, "informs_position", True):
                continue  # a heading-only sensor (the compass) on a map of positions
            reading = scan.get(name)
            if reading is None:
                continue
            w = model.weight(reading, poses)
            if type(w) is not np.ndarray or w.dtype != np.float64:
                w = np.asarray(w, dtype=float)
            if w.shape != (n,):
                raise ValueError(f"sensor model {name!r} returned shape {w.shape} for {n} poses")
            low = w.min()
            if low == low:  # no NaN (a NaN makes the minimum NaN)
                if complete is not None:
                    complete.add(name)
            elif np.isnan(w).all():
                continue
            out[name] = w
        return out

    def _fuse_values(self, per: dict, n: int, rule: str) -> np.ndarray:
        """Fused likelihood per particle (:func:`~msslam_teach.localization.fusion.fuse`); NaN where no sensor has an opinion."""
        if not per:
            return np.full(n, np.nan)
        return fuse(per, rule, self.config.sensor_weights)

    def _log_likelihood(self, per: dict) -> np.ndarray:
        """Fused log-likelihood per particle (:func:`~msslam_teach.localization.fusion.fuse_log`), NaN where no sensor has an opinion."""
        if not per:
            return np.full(self.particles.n, np.nan)
        return fuse_log(per, self.config.fusion, self.config.sensor_weights)

    # -- the step -------------------------------------------------------------
    def step(self, control, scan) -> None:
        """Predict, weight, fuse, resample, watch for a kidnapping (one thesis step)."""
        cfg = self.config
        t = self.step_count
        p = self.particles
        # 1. predict (Alg. 9 or Alg. 8)
        if cfg.heading == "gyro":
            predict_with_heading(p, control, cfg.motion, self.rng)
        else:
            self._heading = float(wrap_angle(self._heading + float(control.turn)))
            predict_known_heading(p, control, self._heading, cfg.motion, self.rng)
        # 2. per-particle sensor likelihoods
        poses = p.poses
        complete: set = set()  # sensors with an opinion at every particle
        per = self._sensor_likelihoods(scan, poses, complete=complete)
        # 5a. kidnap detection on what the cloud expected
        ratio = float("nan")
        kidnapped = False
        if self.detector is not None:
            # after a resampling every log-weight is 0: the weights are 1/n (exp(0) = 1,
            # summed exactly to n), without the exponentials and the sum
            prior = p.weights() if p.log_w.any() else np.full(p.n, 1.0 / p.n)
            total = prior.sum()  # one cloud, several sensors: its total once
            counted = self.detector.config.sensors  # the detector ignores the other sensors' scores
            scores = {name: cloud_likelihood(prior, w, total, name in complete) for name, w in per.items() if name in counted}
            kidnapped = self.detector.update(scores)
            ratio = self.detector.ratio
        # 3-4. fuse and filter the weights (eq. 5.4); all abstain -> unchanged
        ll = self._log_likelihood(per)
        p.log_w = log_w = filter_weights(p.log_w, ll, resampled=False, memory=cfg.resampling.memory)
        top = log_w.max()
        if not (math.isfinite(top) or np.isfinite(log_w).any()):
            p.log_w = np.zeros(p.n)  # every particle impossible: start the weights afresh
        weights = p.weights()
        total = weights.sum()
        ess = float(total * total / weighted_sum(weights, weights))  # effective_sample_size, the weights known valid
        # the estimate comes from the weighted cloud, before resampling adds its noise
        self._estimate = None if kidnapped else extract_estimate(p, cfg.estimate, rng=self._estimate_rng, weights=weights)
        if kidnapped:
            self._recover(scan, t)
            resampled = True
        else:
            resampled = cfg.resampling.should_resample(t + 1, p)
            if resampled:
                self.particles = p = p.take(self._resample(weights, self.rng))
            if cfg.injection > 0 and self.spread() > cfg.injection_spread:
                k = int(round(cfg.injection * p.n))
                if k:
                    mask = np.zeros(p.n, dtype=bool)
                    mask[self.rng.choice(p.n, k, replace=False)] = True
                    new = self.generate(scan, k) if cfg.injection_source == "map" else self.uniform_particles(k).poses
                    p.replace(mask, new)
        self.step_count += 1
        self.ratios.append(ratio)
        self.last = {"likelihoods": per, "ess": ess, "resampled": resampled, "ratio": ratio, "kidnapped": kidnapped}
        if self.recorder is not None:
            self.recorder.add("particles", self.particles.poses)
            if kidnapped:
                self.recorder.add("kidnap", t)

    def _recover(self, scan, t: int) -> None:
        """Regenerate the particles from the probability map (App. C.2), keeping a few old ones."""
        p = self.particles
        keep = int(round(self.config.kidnap.keep * p.n))
        old = p.take(self._resample(p.weights(), self.rng, keep)) if keep else None
        new = self.generate(scan, p.n - keep)
        poses = new if old is None else np.vstack([old.poses, new])
        self.particles = ParticleSet.from_poses(poses)
        self.kidnap_alarms.append(t)
        self.detector.reset()

    # -- reading the state ---------------------------------------------------
    def spread(self) -> float:
        """Weighted RMS distance of the particles from their weighted mean (in)."""
        p = self.particles
        w = p.weights()
        mx, my = weighted_sum(w, p.x), weighted_sum(w, p.y)
        return float(np.sqrt(weighted_sum(w, (p.x - mx) ** 2 + (p.y - my) ** 2)))

    def estimate(self) -> np.ndarray:
        """The pose estimate ``[x, y, theta]`` by ``config.estimate`` (always finite)."""
        if self._estimate is None:
            self._estimate = extract_estimate(self.particles, self.config.estimate, rng=self._estimate_rng)
        return self._estimate.copy()


# ---------------------------------------------------------------------------
# the method registry's factory
# ---------------------------------------------------------------------------

_RESAMPLING_KEYS = ("interval", "ess_fraction", "memory")


def make_pf(world, start, sensors=("ir", "joist", "light"), rng=None, recorder=None, **options) -> ParticleFilter:
    """Factory for ``--method pf`` (the runner and ``msslam-teach localize``).

    Parameters
    ----------
    world : WorldMap
    start : (3,) array
    sensors : sequence of str
        Sensors the filter may use: every registered scan sensor with a
        model (built in: ``ir, joist, light, compass``) weights the
        particles; ``gyro`` and ``encoder`` drive the prediction.
    rng : numpy.random.Generator, seed or None (None: seed 0)
    recorder : Recorder, optional
    options : dict
        ``particles``, ``resample`` (resampler name) or ``resampler``,
        ``resampling`` (``every``, ``interval``, ``ess``), ``interval``,
        ``ess_fraction``, ``memory``, ``fusion``, ``sensor_weights``,
        ``encoder_sigma``, ``gyro_sigma``, ``heading``, ``estimate``,
        ``unknown_start``, ``injection``, ``injection_source``, ``kidnap`` (a LikelihoodRatioConfig, True,
        False/None to switch detection off, or a step number from the CLI,
        which leaves detection on), ``noise`` (the NoiseConfig the sensor
        models assume), ``model_options`` (per-sensor model overrides);
        the CLI's ``map``, ``sensors``, ``seed``, ``json`` and ``method``
        are accepted and ignored.
    """
    from msslam_teach.sensing import models_for, scan_models

    opts = dict(options)
    for ignored in ("map", "sensors", "seed", "json", "method"):
        opts.pop(ignored, None)
    rng = seeds.generator(rng)
    noise = opts.pop("noise", None)
    model_options = opts.pop("model_options", {}) or {}
    kw = {}
    if "particles" in opts:
        kw["particles"] = opts.pop("particles")
    for key in ("resample", "resampler"):
        if key in opts:
            value = opts.pop(key)
            if value is not None:
                kw["resampler"] = value
    mode = opts.pop("resampling", None)
    rs = {k: opts.pop(k) for k in _RESAMPLING_KEYS if k in opts}
    if mode is not None or rs:
        if mode is None:
            mode = "interval" if "interval" in rs else ("ess" if "ess_fraction" in rs else "every")
        kw["resampling"] = ResamplingPolicy(mode=mode, **rs)
    motion = {k: opts.pop(k) for k in ("encoder_sigma", "gyro_sigma") if k in opts}
    if motion:
        kw["motion"] = MotionNoise(**motion)
    if "kidnap" in opts:
        k = opts.pop("kidnap")
        if isinstance(k, LikelihoodRatioConfig):
            kw["kidnap"] = k
        elif k is False:
            kw["kidnap"] = None
        # None, True or a CLI step number: detection stays on with its defaults
    for key in (
        "fusion",
        "sensor_weights",
        "heading",
        "estimate",
        "unknown_start",
        "injection",
        "injection_source",
        "start_sigma_xy",
        "start_sigma_theta",
        "injection_spread",
        "generation_cell",
        "generation_fusion",
        "free_margin",
    ):
        if key in opts:
            kw[key] = opts.pop(key)
    if opts:
        raise ValueError(f"pf does not take option(s) {', '.join(sorted(opts))}")
    if kw.get("unknown_start") and "injection" not in kw:
        kw["injection"] = 0.1  # §5.2.2.1: draw some particles from the map until the cloud gathers
    config = PFConfig(**kw)
    names = scan_models(sensors)  # registered scan sensors with a model; gyro and encoder drive the prediction
    models = models_for(world, names, noise, **dict(model_options))
    return ParticleFilter(world, models, start, config, rng, recorder)


def with_config(pf_config: PFConfig, **changes) -> PFConfig:
    """A copy of ``pf_config`` with some fields changed (a convenience for sweeps)."""
    return replace(pf_config, **changes)


__all__ = ["PFConfig", "ParticleFilter", "make_pf", "with_config"]
