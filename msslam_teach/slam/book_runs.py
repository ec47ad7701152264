"""The FastSLAM chapters' runs as data: what a run keeps step by step, and what the chapters compute from it (book chapters 7 and 8).

Nothing here runs a filter (the runs are :mod:`msslam_teach.experiments.book_runs`,
through the one runner) or draws (:mod:`msslam_teach.viz.slam_plots`,
:mod:`msslam_teach.viz.slam_panels`). It holds:

* :class:`History`, the FastSLAM hook that keeps every particle cloud and
  landmark map in a recorder's history, and :class:`BookRun`, one run with
  everything the chapters plot;
* :func:`book_options`, the chapters' noise and weight knobs mapped onto the
  simulator's noise and the :class:`~msslam_teach.slam.fastslam.FastSLAMConfig`
  fields;
* :func:`flow`, the steps of thesis Fig. 6.3 as the filter runs them;
* the joist-following analysis of App. C.3.1 (:func:`shifted_joists`,
  :func:`track_errors`, :func:`joist_leg`), on
  :class:`~msslam_teach.world.joists.JoistLayout`.

Units are inches and radians; poses ``[x, y, theta]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from msslam_teach.io.record import Record
from msslam_teach.metrics import heading_errors, position_errors, trajectory_metrics
from msslam_teach.world.builtin import load_map

SLAM_SENSORS = ("ir", "joist", "light")
"""The sensors of thesis Table 6.1 (``ir`` is the thesis' distance sensor)."""


# -- a run, step by step ---------------------------------------------------------------
class History:
    """A FastSLAM hook that keeps the filter's state after every step in a recorder (thesis §3.1.3, the ``out`` module).

    It has the recorder's small surface (``add``, ``step``, ``finish``), so
    the runner can feed it (``estimate``, ``true_pose``) and the filter can
    report to it (``particles``, ``landmarks``), and it is also a FastSLAM
    hook (``attach``, ``__call__``). Everything goes into one store, the
    ``history`` of ``inner`` (a :class:`~msslam_teach.viz.recorder.Recorder`,
    whose visualizations then see it too) or, without one, of a plain
    :class:`~msslam_teach.io.record.Record`. At the end of every step it adds
    what the filter did not report itself: the ``landmarks`` ``(0, 2)`` of a
    run without IR, and the fused ``log_weights`` ``(P,)``; ``scans`` keeps
    every step's :class:`~msslam_teach.io.types.Scan`.

    Parameters
    ----------
    inner : Recorder, optional
        The store (give it fresh: one recorder per run); every ``add`` and
        ``step`` goes to it, so its ``MapView`` can draw the particle cloud.
        What it held before is not this run's: :meth:`kept` skips it.
    """

    def __init__(self, inner=None):
        self.inner = inner
        self.record = inner if inner is not None else Record()
        self._before = {kind: len(items) for kind, items in self.record.history.items()}
        self.slam = None
        self.scans: list = []
        self._this_step: set = set()

    @property
    def data(self):
        """The store's ``history``: ``{kind: [item per add]}``."""
        return self.record.history

    @property
    def steps(self) -> int:
        return self.record.steps

    def kept(self, kind: str) -> list:
        """The items of ``kind`` added since this history was made (a reused recorder's earlier items left out)."""
        return list(self.record.history.get(kind, [])[self._before.get(kind, 0) :])

    # the FastSLAM hook side
    def attach(self, slam) -> None:
        self.slam = slam

    def __call__(self, slam, control, scan) -> None:
        self.slam = slam
        self.scans.append(scan)

    # the recorder side
    def add(self, kind: str, data) -> None:
        self.record.add(kind, data)
        self._this_step.add(kind)

    def step(self) -> None:
        """End of a step: store what the filter did not report itself this step, then end the store's step."""
        slam = self.slam
        if slam is not None:
            if "particles" not in self._this_step:
                self.add("particles", slam.particles.poses)
            if "landmarks" not in self._this_step:
                ir = slam.sensors.get("ir")
                maps = getattr(ir, "maps", None)
                self.add("landmarks", maps.landmarks(int(np.argmax(slam.particles.log_w))) if maps is not None else np.zeros((0, 2)))
            self.add("log_weights", slam.particles.log_w.copy())
        self._this_step = set()
        self.record.step()

    def finish(self):
        return self.record.finish()


@dataclass
class BookRun:
    """One FastSLAM run with everything the chapters plot.

    Attributes
    ----------
    name : str
        A label (``"ir+joist"``).
    sensors : tuple of str
    seed : int
    metrics : dict
        The library's metrics (``mse``, ``max_error``, and for failures and
        kidnappings their extra keys).
    estimates, truth : (T, 3) arrays
    slam : FastSLAM
        The filter after the run (its sensors, particles, landmark maps).
    monitor : KidnapMonitor or None
    particles : list of (P, 3) arrays
        The particle cloud after every step.
    landmarks : list of (n, 2) arrays
        The heaviest particle's landmarks after every step (IR runs).
    scans : list of Scan
        The readings of every step.
    failures : dict
    kidnap : tuple or None
    world : WorldMap
    """

    name: str
    sensors: tuple
    seed: int
    metrics: dict
    estimates: np.ndarray
    truth: np.ndarray
    slam: object
    monitor: object = None
    particles: list = field(default_factory=list)
    landmarks: list = field(default_factory=list)
    failures: dict = field(default_factory=dict)
    kidnap: tuple | None = None
    world: object = None
    scans: list = field(default_factory=list)

    @property
    def errors(self) -> np.ndarray:
        """Position error after each step, in ``(T,)``."""
        return position_errors(self.estimates, self.truth)

    @property
    def heading_errors(self) -> np.ndarray:
        """Absolute heading error after each step, rad ``(T,)``."""
        return heading_errors(self.estimates, self.truth)


def sensor_tuple(sensors) -> tuple:
    """The sensor names as a tuple (``"ir,joist"`` works too; ``""`` and ``"none"`` are none), each checked."""
    if isinstance(sensors, str):
        sensors = () if sensors in ("", "none") else tuple(s.strip() for s in sensors.split(",") if s.strip())
    out = tuple(sensors)
    for s in out:
        if s not in ("ir", "joist", "light", "compass"):
            raise ValueError(f"unknown SLAM sensor {s!r}; expected some of ir, joist, light, compass")
    if len(set(out)) != len(out):
        raise ValueError(f"sensors lists a sensor twice: {out!r}")
    return out


def config_name(sensors) -> str:
    """``("ir", "joist")`` → ``"ir+joist"``; ``()`` → ``"none"``."""
    s = sensor_tuple(sensors)
    return "+".join(s) if s else "none"


def book_options(ir_sigma: float = 1.0, encoder_sigma: float = 1.0, sensor_weights: dict | None = None, **options):
    """The chapters' noise knobs mapped onto the simulator's noise and :class:`~msslam_teach.slam.fastslam.FastSLAMConfig` fields.

    The filter assumes the noise the simulated robot has: an encoder noise
    other than the default becomes the filter's motion noise, and an IR
    noise above 1 in raises the landmark range σ in proportion.

    Returns
    -------
    (NoiseConfig, dict)
        The simulator's noise and the FastSLAM options (``options`` with
        ``motion``, ``landmarks`` and ``sensor_weights`` set as above).
    """
    from msslam_teach.localization.motion import MotionNoise
    from msslam_teach.simconfig import NoiseConfig
    from msslam_teach.slam.landmarks import LandmarkConfig

    noise = NoiseConfig(ir_sigma=float(ir_sigma), encoder_sigma=float(encoder_sigma))
    opts = dict(options)
    if float(encoder_sigma) != MotionNoise().encoder_sigma:
        opts.setdefault("motion", MotionNoise(encoder_sigma=float(encoder_sigma)))
    if float(ir_sigma) > 1.0:
        base = LandmarkConfig()
        opts.setdefault("landmarks", LandmarkConfig(range_sigma=base.range_sigma * float(ir_sigma)))
    if sensor_weights is not None:
        opts["sensor_weights"] = dict(sensor_weights)
    return noise, opts


def book_run(result, name: str, world=None, sensors=()) -> BookRun:
    """A :class:`BookRun` from a runner ``RunResult`` (no per-step clouds), e.g. the runs of §6.3."""
    if result.truth is None:
        raise ValueError("book_run needs a run with the true poses (a simulated run)")
    return BookRun(
        name,
        tuple(sensors),
        -1,
        trajectory_metrics(result.estimates, result.truth),
        result.estimates,
        result.truth,
        result.extras.get("algorithm"),
        world=load_map(world) if world is not None else None,
    )


# -- the architecture (Figs. 6.1, 6.3) ---------------------------------------------------------
ESTIMATE_STEPS = {
    "weighted_mean": "estimate = weighted mean of the particles (the thesis: heaviest k-means cluster)",
    "mean": "estimate = unweighted mean of the particles",
    "best": "estimate = the heaviest particle",
    "kmeans": "estimate = centroid of the heaviest of 3 k-means clusters (the thesis' rule)",
    "kmeans_merged": "estimate = heaviest of 3 k-means clusters, close clusters merged",
}
"""How the flow of Fig. 6.3 reads each of the library's estimators (``FastSLAMConfig.estimate``)."""


def flow(config=None) -> tuple:
    """The steps of thesis Fig. 6.3 as the library runs them for ``config``: ``(who, what, code)`` rows.

    The estimate row is the one ``config.estimate`` (default: the filter's
    default, :data:`~msslam_teach.slam.fastslam.DEFAULT_ESTIMATE`) names,
    before or after the resampling as ``config.estimate_before_resampling``
    says, so the figure cannot drift from the code.
    """
    from msslam_teach.slam.fastslam import FastSLAMConfig

    cfg = FastSLAMConfig() if config is None else config
    if cfg.estimate not in ESTIMATE_STEPS:
        raise ValueError(f"no flow text for the estimate {cfg.estimate!r}; expected one of {', '.join(ESTIMATE_STEPS)}")
    rows = [
        ("robot", "robot moves (turn, drive)", "RobotSource.turn / drive"),
        ("robot", "robot scans all sensors (z)", "RobotSource.scan -> Scan"),
        ("core", "predict every particle from the control + noise (Alg. 9)", "FastSLAM.predict"),
        ("sensor", "each sensor with a reading: one log-weight per particle, NaN = no opinion", "SlamSensor.log_weight (created lazily)"),
        ("core", f"fuse the weights with the central weight table ({cfg.fusion} rule)", "fuse_log"),
        ("sensor", "each sensor trains its map", "SlamSensor.update"),
        ("core", "weight filter between resamplings (eq. 5.4)", "filter_weights"),
    ]
    resample = ("core", "resample; every sensor copies its per-particle state by the same index", "FastSLAM.resample")
    estimate = ("core", ESTIMATE_STEPS[cfg.estimate], f"extract_estimate({cfg.estimate!r})")
    rows += [estimate, resample] if cfg.estimate_before_resampling else [resample, estimate]
    return tuple(rows)


FLOW = flow()
"""The steps of thesis Fig. 6.3 with the filter's defaults: (who, what, the library code that does it)."""


def flow_table(config=None) -> str:
    """:func:`flow` as a Markdown table (the text of the right half of :func:`plot_architecture`)."""
    who = {"robot": "robot", "core": "core filter", "sensor": "sensor algorithm"}
    lines = ["| step | part | what happens | library code |", "|---|---|---|---|"]
    for k, (part, what, code) in enumerate(flow(config), 1):
        lines.append(f"| {k} | {who[part]} | {what} | `{code}` |")
    return "\n".join(lines)


# -- following a joist (App. C.3.1) --------------------------------------------------------
def shifted_joists(world="default", shift: float = 8.0):
    """The same room with its joists moved ``shift`` inches across their direction (a control for joist following)."""
    w = load_map(world)
    return replace(w, joists=w.joists.shifted(shift), name=f"{w.name} (joists shifted {shift:g} in)")


def track_errors(run: BookRun) -> np.ndarray:
    """The position error split along and across the robot's true heading, ``(T, 2)`` in.

    Column 0 is the along-track error (ahead positive), column 1 the
    cross-track error (left positive). On a leg that runs along a joist the
    joist sensor pins the cross-track error.
    """
    d = run.estimates[:, :2] - run.truth[:, :2]
    th = run.truth[:, 2]
    along = d[:, 0] * np.cos(th) + d[:, 1] * np.sin(th)
    across = -d[:, 0] * np.sin(th) + d[:, 1] * np.cos(th)
    return np.column_stack([along, across])


def joist_leg(world, truth, tol: float = 0.75) -> np.ndarray:
    """Which steps the robot drives along (on top of) a joist, ``(T,)`` bool.

    A step counts when the true heading is parallel to the joists (within
    0.1 rad, :meth:`~msslam_teach.world.joists.JoistLayout.parallel`) and the
    true position is over a joist widened by ``tol`` in
    (:meth:`~msslam_teach.world.joists.JoistLayout.near`).
    """
    j = load_map(world).joists
    truth = np.asarray(truth, dtype=float)
    return j.parallel(truth[:, 2]) & j.near(truth[:, 0], truth[:, 1], tol)
