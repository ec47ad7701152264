"""Grid (histogram) localization over the known map (thesis §5.1.1, Alg. 1).

The belief is a histogram over 1-inch cells — ``(ny, nx)`` with the heading
known (the thesis' first experiments, §5.1.3), or ``(n_theta, ny, nx)`` with
heading bins. Each step runs the two lines of the Bayes filter (Alg. 1):

* **predict** (line 3): the belief is convolved with the motion kernel — a
  Gaussian at the measured displacement, ``sigma`` along the motion from the
  encoder (§3.3.1) and across it from the heading error. With heading bins,
  every bin moves its own way: the kernels of all bins are convolved at once
  with ``scipy.signal.fftconvolve`` over the cell axes; the turn first
  shifts the belief round the heading axis (circularly) by the gyro's turn.
* **update** (line 4): the belief is multiplied by the fused sensor
  likelihood (:func:`~msslam_teach.localization.fusion.fuse`, the fusion
  module every filter shares — the thesis' sum, Alg. 5/6, or the product of
  proper Bayes) and normalized. A posterior
  that is zero everywhere is an error (:class:`ZeroPosteriorError`), never a
  silent division giving NaN.

With an unknown start the belief starts uniform: Markov localization
(§2.1.2.1). With ``memory=False`` the filter is the thesis' *complete
additive computation* on its own: no prior, the estimate is the arg-max of
this step's fused map (plus, when the encoder is used, the encoder ring
around the previous estimate, §5.2.1.1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import fftconvolve
from scipy.special import ndtr

from msslam_teach import checks
from msslam_teach.io.types import SCAN_SENSORS, Control, Scan
from msslam_teach.localization.fusion import ESTIMATORS, RULES, check_weights, dynamic_weights, fuse, fuse_log
from msslam_teach.sensing import GridSpec, models_for, scan_models
from msslam_teach.sensing.encoder import encoder_reading
from msslam_teach.world.geometry import wrap_angle


class ZeroPosteriorError(ValueError):
    """The prior times the likelihood is zero everywhere: the readings
    contradict every cell the belief allowed. Normalizing would give NaN."""


@dataclass(frozen=True)
class GridConfig:
    """Settings of the grid filter (thesis §5.1–5.2.1).

    Parameters
    ----------
    cell : float
        Cell size, in (1, §5.1.1).
    heading_bins : int
        0 for the 2-D grid with the heading known (integrated from the gyro),
        else the number of heading bins (36 = 10°).
    fusion : str
        How sensor maps are combined: ``product`` (Bayes), ``sum`` (Alg. 5),
        ``weighted`` (Alg. 6), ``mean``, ``median``.
    weights : dict
        Per-sensor weights for ``weighted`` / ``product`` (default 1 each).
    dynamic : bool
        Scale the weights each step by each map's sharpness (Alg. 6, dynamic).
    estimate : str
        ``argmax`` or ``weighted`` (neighbour-weighted arg-max, §5.2.1).
    unknown_start : bool
        Start from a uniform belief (Markov localization).
    start_sigma : float
        Known start: spread of the initial belief, in.
    memory : bool
        False: no prior, each step's belief is only its fused map (Alg. 5 alone).
    encoder_sigma, gyro_sigma, step_length : float
        Motion noise the prediction assumes (§3.3.1: 1 in per 5 in, 0.005 rad).
    across_sigma : float
        Smallest sideways spread of a step, in (heading error, cell size).
    truncate : float
        Motion kernels reach this many sigmas.
    uniform_mix : float
        Fraction of a uniform belief mixed into each prediction, in [0, 1):
        the chance that the robot was carried off (a kidnapping, App. C).
        0 by default; a little (1e-3) lets the filter recover.
    """

    cell: float = 1.0
    heading_bins: int = 0
    fusion: str = "product"
    weights: dict = field(default_factory=dict)
    dynamic: bool = False
    estimate: str = "weighted"
    unknown_start: bool = False
    start_sigma: float = 1.0
    memory: bool = True
    encoder_sigma: float = 1.0
    gyro_sigma: float = 0.005
    step_length: float = 5.0
    across_sigma: float = 0.4
    truncate: float = 4.0
    uniform_mix: float = 0.0

    def __post_init__(self):
        if self.fusion not in RULES:
            raise ValueError(f"grid fusion {self.fusion!r} is not known; expected one of {', '.join(RULES)}")
        if self.estimate not in ESTIMATORS:
            raise ValueError(f"grid estimate {self.estimate!r} is not known; expected one of {', '.join(ESTIMATORS)}")
        b = self.heading_bins
        if isinstance(b, bool) or not isinstance(b, (int, np.integer)) or b < 0 or b == 1 or b == 2:
            raise ValueError(f"grid heading_bins must be 0 (heading known) or a whole number >= 3, got {b!r}")
        for name in ("cell", "start_sigma", "step_length", "across_sigma", "truncate"):
            checks.positive(f"grid {name}", getattr(self, name))
        for name in ("encoder_sigma", "gyro_sigma"):
            checks.non_negative(f"grid {name}", getattr(self, name))
        checks.fraction("grid uniform_mix", self.uniform_mix, low_open=False)
        if not isinstance(self.weights, dict):
            raise ValueError(f"grid weights must be a dict {{sensor: weight}}, got {self.weights!r}")
        object.__setattr__(self, "weights", check_weights(self.weights))


# -- the two lines of Alg. 1 on a grid ------------------------------------


def motion_kernels(distance: float, thetas, cell: float, sigma_along: float, sigma_across: float, truncate: float = 4.0):
    """Motion kernels for a drive of ``distance`` in at each heading, ``(T, k, k)``.

    ``K[t, i, j]`` is the probability of moving by ``(j - h, i - h)`` cells
    (``h = (k - 1) / 2``) at heading ``thetas[t]``: a Gaussian centred on
    ``distance * (cos, sin)``, ``sigma_along`` along the heading and
    ``sigma_across`` across it, evaluated at the cell offsets out to
    ``truncate`` sigmas and normalized to sum to 1.
    """
    thetas = np.atleast_1d(np.asarray(thetas, dtype=float))
    smax = max(sigma_along, sigma_across)
    h = int(np.ceil((abs(distance) + truncate * smax) / cell))
    off = np.arange(-h, h + 1) * cell
    ox = off[None, None, :]
    oy = off[None, :, None]
    c, s = np.cos(thetas)[:, None, None], np.sin(thetas)[:, None, None]
    ex = ox - distance * c
    ey = oy - distance * s
    along = (ex * c + ey * s) / sigma_along
    across = (-ex * s + ey * c) / sigma_across
    k = np.exp(-0.5 * (along**2 + across**2))
    return k / k.sum(axis=(1, 2), keepdims=True)


def turn_kernel(turn: float, n_theta: int, sigma: float) -> np.ndarray:
    """Probability of a heading change of ``k`` bins, ``(n_theta,)``, for a
    turn of ``turn`` rad with Gaussian error ``sigma``: the Gaussian's mass
    over each bin (wrapped), so a tiny sigma rounds to the nearest bin."""
    d = 2 * np.pi / n_theta
    e = wrap_angle(np.arange(n_theta) * d - turn)
    s = max(float(sigma), 1e-9)
    p = ndtr((e + d / 2) / s) - ndtr((e - d / 2) / s)
    return p / p.sum()


def predict_grid(belief: np.ndarray, grid: GridSpec, control: Control, heading: float | None, config: GridConfig) -> np.ndarray:
    """Alg. 1 line 3 on a grid: turn (3-D), then convolve with the motion kernel.

    Parameters
    ----------
    belief : ndarray of ``grid.shape``
    control : Control
        The measured turn (rad) and drive (in).
    heading : float or None
        The known heading after the turn (2-D grid); ignored with heading bins.

    Returns
    -------
    ndarray of ``grid.shape``
        The predicted belief; mass carried off the grid is lost.
    """
    turn, drive = float(control.turn), float(control.drive)
    if not (np.isfinite(turn) and np.isfinite(drive)):
        raise ValueError(f"control must be finite, got turn={control.turn!r}, drive={control.drive!r}")
    b = belief
    sigma_along = max(config.encoder_sigma * np.sqrt(abs(drive) / config.step_length), 1e-3)
    if grid.n_theta:
        kt = turn_kernel(turn, grid.n_theta, config.gyro_sigma)
        if not np.isclose(kt.max(), 1.0):
            # circular convolution round the heading axis
            b = np.real(np.fft.ifft(np.fft.fft(b, axis=0) * np.fft.fft(kt)[:, None, None], axis=0))
        else:
            b = np.roll(b, int(np.argmax(kt)), axis=0)
        thetas = grid.thetas
        across = max(config.across_sigma, abs(drive) * grid.dtheta / np.sqrt(12.0))
    else:
        if heading is None:
            raise ValueError("a 2-D grid needs the known heading to predict")
        thetas = np.array([heading])
        across = max(config.across_sigma, abs(drive) * config.gyro_sigma)
        b = b[None]
    if drive != 0.0:
        k = motion_kernels(drive, thetas, grid.cell, sigma_along, across, config.truncate)
        b = fftconvolve(b, k, mode="same", axes=(1, 2))
        np.maximum(b, 0.0, out=b)  # FFT round-off
    return b if grid.n_theta else b[0]


def bayes_update(prior: np.ndarray, likelihood: np.ndarray) -> np.ndarray:
    """Alg. 1 line 4: ``posterior = eta * likelihood * prior``.

    Raises
    ------
    ZeroPosteriorError
        If the product is zero (or not finite) everywhere.
    """
    post = prior * likelihood
    total = float(np.sum(post))
    if not np.isfinite(total) or total <= 0:
        raise ZeroPosteriorError(f"posterior is zero everywhere (sum {total!r}): the readings rule out every cell the prior allowed")
    return post / total


# -- the filter --------------------------------------------------------------


class GridLocalizer:
    """Histogram filter over the map with fused sensor maps (thesis §5.1–5.2.1).

    Parameters
    ----------
    world : WorldMap
    start : (3,) array
        The start pose; with ``unknown_start`` only its heading is used on a
        2-D grid (the thesis assumes the heading known), nothing on a 3-D grid.
    sensors : sequence of str
        Sensors the filter may use (others in the scan are ignored): every
        registered scan sensor with a model (:mod:`msslam_teach.sensing.registry`;
        built in: ``ir, joist, light, compass``) gives a probability map; the
        encoder and gyro drive the prediction (and the encoder ring in the
        memoryless mode).
    config : GridConfig
    noise : NoiseConfig, optional
        The sensor noise the models assume (simulator defaults if None).
    models : dict, optional
        ``{sensor: SensorModel}`` to use instead of the defaults.
    recorder : Recorder, optional
        Receives ``grid_belief`` (the x-y marginal) each step.

    Attributes
    ----------
    belief : ndarray of ``grid.shape``
    collapses : list of int
        Steps at which the posterior was zero everywhere; the filter kept its
        prediction there (and, with ``unknown_start``, restarted uniform).
    """

    def __init__(self, world, start, sensors=SCAN_SENSORS, config: GridConfig | None = None, noise=None, models=None, recorder=None):
        self.world = world
        self.config = config or GridConfig()
        cfg = self.config
        self.grid = GridSpec.for_world(world, cfg.cell, cfg.heading_bins)
        self.sensors = tuple(sensors)
        use = scan_models(self.sensors)
        if models is None:
            models = models_for(world, use, noise)
        self.models = {s: models[s] for s in use if s in models}
        if cfg.heading_bins == 0:  # a heading-only sensor (the compass) says nothing about x, y
            self.models = {s: m for s, m in self.models.items() if getattr(m, "informs_position", True)}
        self.ring = None
        if not cfg.memory and "encoder" in self.sensors:
            self.ring = models_for(world, ["encoder"], noise)["encoder"]
        self.recorder = recorder
        start = np.asarray(start, dtype=float)
        self.heading = float(start[2])
        self.steps = 0
        self.collapses: list[int] = []
        self.last_maps: dict = {}
        self.last_fused = None
        self.belief = self.initial_belief(start)
        self._estimate = start.copy() if not cfg.unknown_start else self._belief_estimate()

    # -- belief -------------------------------------------------------------
    def initial_belief(self, start) -> np.ndarray:
        """Uniform (unknown start) or a Gaussian of ``start_sigma`` round the start."""
        g, cfg = self.grid, self.config
        if cfg.unknown_start:
            return np.full(g.shape, 1.0 / g.size)
        gy, gx = np.meshgrid(g.ys, g.xs, indexing="ij")
        b = np.exp(-0.5 * ((gx - start[0]) ** 2 + (gy - start[1]) ** 2) / cfg.start_sigma**2)
        if g.n_theta:
            bt = np.zeros(g.n_theta)
            bt[g.theta_index(start[2])] = 1.0
            b = bt[:, None, None] * b[None]
        return b / b.sum()

    def sensor_maps(self, scan: Scan) -> dict:
        """This step's probability map of every usable reading in ``scan``."""
        maps = {}
        heading = None if self.grid.n_theta else self.heading
        for name, model in self.models.items():
            reading = scan.get(name)
            if reading is None:
                continue
            maps[name] = model.likelihood_grid(reading, self.grid, heading=heading)
        return maps

    def fused_map(self, maps: dict) -> np.ndarray:
        """The fused likelihood of ``maps`` with this filter's rule and weights.

        A cell where no sensor has an opinion gets the likelihood 1, "no
        evidence", as in the particle filter. The product is scaled so that
        its largest cell is 1, so it cannot underflow.
        """
        cfg = self.config
        weights = dict(cfg.weights)
        if cfg.dynamic:
            weights = dynamic_weights(maps, base={k: weights.get(k, 1.0) for k in maps})
        maps = {k: m for k, m in maps.items() if not np.all(np.isnan(m))}
        if not maps:
            return np.ones(self.grid.shape)  # no sensor has an opinion: a flat likelihood
        if cfg.fusion == "product":
            lg = fuse_log(maps, "product", weights)
            lg = np.where(np.isnan(lg), 0.0, lg)
            top = np.max(lg)
            return np.exp(lg - (top if np.isfinite(top) else 0.0))
        fused = fuse(maps, cfg.fusion, weights)
        return np.where(np.isnan(fused), 1.0, fused)

    # -- step -----------------------------------------------------------------
    def predict(self, control: Control) -> None:
        self.heading = float(wrap_angle(self.heading + float(control.turn)))
        self.belief = predict_grid(self.belief, self.grid, control, self.heading, self.config)
        mix = self.config.uniform_mix
        if mix:
            total = float(self.belief.sum())
            self.belief = (1.0 - mix) * self.belief + mix * total / self.grid.size

    def update(self, scan: Scan, control: Control | None = None) -> None:
        maps = self.sensor_maps(scan)
        if self.ring is not None and control is not None:
            sigma = 1.0 if self.steps else self.config.start_sigma
            maps["encoder"] = self.ring.likelihood_grid(encoder_reading(abs(control.drive), self._estimate[:2], origin_sigma=sigma), self.grid)
        self.last_maps = maps
        fused = self.fused_map(maps)
        self.last_fused = fused
        if not self.config.memory:
            prior = np.ones(self.grid.shape)
        else:
            prior = self.belief
        try:
            self.belief = bayes_update(prior, fused)
        except ZeroPosteriorError:
            self.collapses.append(self.steps)
            if self.recorder is not None:
                self.recorder.add("grid_collapse", self.steps)
            if self.config.unknown_start or not self.config.memory:
                self.belief = np.full(self.grid.shape, 1.0 / self.grid.size)
            else:
                total = float(prior.sum())
                self.belief = prior / total if total > 0 else np.full(self.grid.shape, 1.0 / self.grid.size)

    def step(self, control: Control, scan: Scan) -> None:
        """One step of Alg. 1: predict with ``control``, update with ``scan``."""
        if self.config.memory:
            self.predict(control)
        else:
            self.heading = float(wrap_angle(self.heading + float(control.turn)))
        self.update(scan, control)
        self.steps += 1
        self._estimate = self._belief_estimate()
        if self.recorder is not None:
            self.recorder.add("grid_belief", self.marginal())

    def marginal(self) -> np.ndarray:
        """The x-y belief ``(ny, nx)`` (summed over headings on a 3-D grid)."""
        return self.belief.sum(axis=0) if self.grid.n_theta else self.belief

    def _belief_estimate(self) -> np.ndarray:
        est = ESTIMATORS[self.config.estimate](self.belief, self.grid)
        if self.grid.n_theta:
            return est
        return np.array([est[0], est[1], self.heading])

    def estimate(self) -> np.ndarray:
        """``[x, y, theta]`` from the belief (arg-max or neighbour-weighted arg-max)."""
        return self._estimate.copy()


_OPTIONS = {f for f in GridConfig.__dataclass_fields__}


def make_grid_localizer(world, start, sensors=SCAN_SENSORS, rng=None, recorder=None, noise=None, models=None, **options):
    """Factory for the method registry (``--method grid``).

    ``options`` are :class:`GridConfig` fields (``fusion``, ``heading_bins``,
    ``unknown_start``, ``estimate``, ``weights``, ``dynamic``, ``memory``, ...);
    any other name is a ``ValueError`` naming it.
    """
    unknown = sorted(set(options) - _OPTIONS)
    if unknown:
        raise ValueError(f"method grid does not take option '{unknown[0]}'; it takes {', '.join(sorted(_OPTIONS))}")
    if noise is not None:
        options.setdefault("encoder_sigma", float(noise.encoder_sigma))
        options.setdefault("gyro_sigma", float(noise.gyro_sigma))
    return GridLocalizer(world, start, sensors, GridConfig(**options), noise=noise, models=models, recorder=recorder)


__all__ = [
    "GridConfig",
    "GridLocalizer",
    "ZeroPosteriorError",
    "bayes_update",
    "make_grid_localizer",
    "motion_kernels",
    "predict_grid",
    "turn_kernel",
]
