"""The §6.3 experiment: learning the joist map during simulated SLAM runs (thesis Figs. 6.10–6.13, book chapter 7).

The method's parts (the particle log, the roulette draw, the learned map's
options) are in :mod:`msslam_teach.slam.training`; this module drives the
simulator (:mod:`msslam_teach.sim`) through the whole experiment: the
IR-only run that collects the data, the training, the reruns with the
learned map (:func:`train_joist_map_from_slam`); the picklable sweep tasks
(:class:`TrainingTask`, :class:`RerunComparison`); the rerun designs chosen
on development seeds; and chapter 7's tables from the recorded runs
(:func:`development_table`, :func:`fig613_table`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from msslam_teach import seeds
from msslam_teach.io.loop import run as run_method
from msslam_teach.metrics import trajectory_metrics
from msslam_teach.sim.robot import Simulator
from msslam_teach.simconfig import NoiseConfig, SimConfig
from msslam_teach.slam.fastslam import FastSLAMConfig, make_fastslam
from msslam_teach.slam.training import (
    TRAINING_DRIVES,
    ParticleLog,
    TrainingResult,
    check_training_options,
    draw_training_samples,
    learned_map_options,
    new_drive_seed,
    repeat_route,
)
from msslam_teach.world.builtin import load_map


def _slam_run(world, seed, sensors, config, noise, sensor_options=None, hooks=None):
    """One simulated run where the robot carries ``ir`` and ``joist`` and the filter uses ``sensors``."""
    sim = Simulator(world, SimConfig(sensors=("ir", "joist", "gyro", "encoder"), noise=noise), seed=seed)
    rng = seeds.stream(seed, "method")
    opts = dict(sensor_options or {})
    opts.setdefault("noise", noise)
    slam = make_fastslam(world, world.start.copy(), sensors=sensors, rng=rng, config=config, sensor_options=opts, hooks=hooks or [])
    result = run_method(slam, sim)
    result.extras["algorithm"] = slam
    return result


def train_joist_map_from_slam(
    seed: int = 0,
    map="default",
    particles: int = 100,
    samples: int = 2000,
    angle: float | None = None,
    train_config=None,
    noise: NoiseConfig | None = None,
    fusion: str = "product",
    learned_sigma: float = 0.5,
    draw: str = "steps",
    likelihood: str = "mixture",
    laps: int = 1,
    drive: str = "same",
    positions: str = "drawn",
    learned_floor: float = 0.25,
    progress: bool = False,
) -> TrainingResult:
    """The whole of thesis §6.3 for one seed: IR-only SLAM → roulette draw → 1-D bin network → rerun.

    Parameters
    ----------
    seed : int
        Seeds the simulation (both runs see the same noise), the draw and
        the network.
    map : str or WorldMap
    particles : int
    samples : int
        Training-set size (thesis: 2,000).
    angle : float, optional
        Joist angle for the 1-D bin encoding (rad); by default estimated
        by line tracking along the IR-only run's estimated path (§4.3.4).
    train_config : TrainConfig, optional
        Network training settings (``msslam_teach.learning``); by default
        seeded with ``seed`` and, as for every path-data figure of Ch. 4,
        trained for the whole epoch budget, keeping the best validation
        epoch (``JoistExperiment.stop_patience``).
    noise : NoiseConfig, optional
    fusion : str
        Fusion rule of the rerun.
    learned_sigma : float
        Spread of a joist reading around the learned map's expected value
        in the rerun with ``likelihood="gaussian"``. The learned map is
        blurred by the SLAM position error its data carry (its values
        between joists are not 0 or 1), so it is trusted less than the
        exact model (σ 0.25): the thesis' "sensors can have their own map
        confidence" (§6.1.2). 0.5, the noisy joist sensor's σ of Ch. 4.
    draw : str
        How the training set is drawn (:func:`draw_training_samples`):
        ``steps``, the thesis' roulette over every step's particles, or
        ``paths``, along the last step's particles' own paths.
    likelihood : str
        How the rerun scores a joist reading against the learned map
        (:func:`~msslam_teach.slam.sensors.make_joist`): ``mixture`` (the
        default: the network's output, a regression of the ±1 readings on
        the position, read as the chance of a joist there, and the reading
        scored as a joist's or a gap's with the sensor's own σ;
        ``learned_sigma`` unused), or ``gaussian`` (eq. 5.3 around the
        expected reading with σ ``learned_sigma``, the earlier default).
    learned_floor : float
        Likelihood kept everywhere in the rerun's joist weights (the floor
        of eq. 5.3), in [0, 1): no reading can cut a particle's weight by
        more than ``1 / learned_floor``. The known map keeps 0.05, because
        a reading rarely disagrees with the true joists. A learned map is
        often wrong by itself: its joists sit where the training drive's
        SLAM believed it was (about 3 in off across the joists, the
        ``sample_error_across`` metric, against 2-in joists), and a joist
        the training readings missed is not in it at all. So a reading
        that disagrees with it says less about the particle than about the
        map, and 0.25 lets one such reading take at most a factor 4 from a
        particle. Chosen on development seeds 100–119 among 0.05–0.6 (see
        chapter 7); 0.05 with ``likelihood="gaussian"`` is the earlier
        design.
    laps : int
        Laps of the route the IR-only run drives to collect the training
        data (1: the thesis' one lap). Its first lap is the IR-only run of
        the comparison (same seed, same noise: the filter is causal, so its
        first-lap estimates are the one-lap run's), and the rerun with the
        learned map drives one lap; more laps only add readings, taken
        at the same true positions (the robot retraces the route).
    drive : str
        Which drive the learned map is tried on. ``same`` (the thesis' "the
        same simulation was re-run"): the rerun sees the very noise of the
        drive that collected the data, and the IR-only run it is compared
        with is that drive. ``new``: the map is used on a second drive of
        the route with noise of its own (a robot that learned its floor
        yesterday), and the comparison is IR only against IR + learned map
        on that second drive, both with the same noise. On the same drive
        the map's error and the filter's error are the same error, so the
        map can only confirm where the IR-only filter already believed it
        was; on a new drive its error is independent of the filter's.
    positions : str
        Where the drawn training samples are placed. ``drawn`` (the
        thesis): at the drawn particle's position. ``true``: the same draw
        (the same readings, the same number of each), but every sample
        placed where the robot really was at its step — a map learned
        without any SLAM position error, to measure how much of the map's
        weakness that error causes (a diagnostic: a real robot cannot know
        its true path).
    progress : bool
        tqdm bar while training.

    Returns
    -------
    TrainingResult
        Its ``metrics`` also hold ``sample_error_across`` (root mean square,
        in, of the training positions' error across the joists, the
        direction the 1-D map resolves), ``angle_error`` (rad, the
        estimated joist angle against the true one, folded to
        [0, π/2]); every value is a finite number, so a sweep can
        summarise them.
    """
    from msslam_teach.learning import Bin1DEncoding, JoistSamples, TrainConfig, estimate_joist_angle, fit_joist_map

    world = load_map(map)
    check_training_options(draw, likelihood, learned_sigma, learned_floor, laps, drive, positions)
    noise = noise or NoiseConfig()
    config = FastSLAMConfig(particles=particles, fusion=fusion)
    log = ParticleLog("joist")
    ir_only = _slam_run(repeat_route(world, int(laps)), seed, ("ir",), config, noise, hooks=[log])
    draw_rng = seeds.stream(seed, "slam_training_draws")
    xy, readings, steps = draw_training_samples(log, samples, draw_rng, draw)
    high = np.nextafter(np.asarray(world.size), 0.0)
    true_xy = np.clip(ir_only.truth[steps, :2], 0.0, high)
    xy = true_xy.copy() if positions == "true" else np.clip(xy, 0.0, high)
    data = JoistSamples(xy=xy, true_xy=true_xy, readings=readings, size=world.size)
    estimated = angle is None
    if estimated:
        path = np.clip(ir_only.estimates[np.asarray(log.steps), :2], 0.0, np.nextafter(np.asarray(world.size), 0.0))
        angle, _info = estimate_joist_angle(path, np.asarray(log.readings))
    encoding = Bin1DEncoding(world.size, angle=float(angle))
    if train_config is None:
        # path data: the whole epoch budget, keeping the best validation epoch (the rule of
        # JoistExperiment.stop_patience, Ch. 4 path figures)
        train_config = TrainConfig(seed=int(seed), patience=TrainConfig().max_epochs)
    joist_map, train, _split = fit_joist_map(data, encoding, train_config, progress=progress)
    rerun_options = learned_map_options(joist_map, world.size, likelihood, learned_floor, learned_sigma)
    if drive == "same":
        test_seed, compared = seed, ir_only
    else:
        test_seed = new_drive_seed(seed)
        compared = _slam_run(world, test_seed, ("ir",), config, noise)
    with_map = _slam_run(world, test_seed, ("ir", "joist"), config, noise, sensor_options=rerun_options)
    from msslam_teach.learning.learned_map import grid_centres

    centres, shape = grid_centres(world.size)
    truth_map = world.joists.is_joist(centres[:, 0], centres[:, 1])
    from msslam_teach.learning.experiments import balanced_accuracy, constant_map_accuracy

    predicted = joist_map.predict(centres)
    accuracy = float(np.mean((predicted > 0) == truth_map))
    lap = len(with_map.estimates)
    if not np.allclose(compared.truth[:lap], with_map.truth):
        raise ValueError("the multi-lap run's first lap does not retrace the one-lap route")
    m0, m1 = trajectory_metrics(compared.estimates[:lap], compared.truth[:lap]), trajectory_metrics(with_map.estimates, with_map.truth)
    metrics = {
        "mse_ir_only": m0["mse"],
        "max_ir_only": m0["max_error"],
        "mse_learned": m1["mse"],
        "max_learned": m1["max_error"],
        "map_accuracy": accuracy,
        "map_balanced_accuracy": balanced_accuracy(predicted, truth_map),
        "constant_map_accuracy": constant_map_accuracy(truth_map),
        "angle": float(angle),
        "training_seconds": float(train.seconds),
        "epochs": int(train.epochs),
        "mse_training_drive": trajectory_metrics(ir_only.estimates[:lap], ir_only.truth[:lap])["mse"],
        "sample_error_across": float(np.sqrt(np.mean((world.joists.across(*data.xy.T) - world.joists.across(*data.true_xy.T)) ** 2))),
        "angle_error": float(abs((float(angle) - world.joists.angle + np.pi / 2) % np.pi - np.pi / 2)),
    }
    return TrainingResult(ir_only, data, joist_map, train, float(angle), estimated, with_map, metrics, compared)


@dataclass(frozen=True)
class TrainingTask:
    """Picklable ``seed -> metrics`` of :func:`train_joist_map_from_slam` for a sweep."""

    map: str = "default"
    particles: int = 100
    samples: int = 2000
    max_epochs: int = 1000
    draw: str = "steps"
    learned_sigma: float = 0.5
    likelihood: str = "mixture"
    laps: int = 1
    drive: str = "same"
    positions: str = "drawn"
    learned_floor: float = 0.25

    def __post_init__(self):
        check_training_options(self.draw, self.likelihood, self.learned_sigma, self.learned_floor, self.laps, self.drive, self.positions)

    def __call__(self, seed: int) -> dict:
        from msslam_teach.learning import TrainConfig

        # path data: the whole budget, the best validation epoch kept (as train_joist_map_from_slam's default)
        config = TrainConfig(seed=int(seed), max_epochs=self.max_epochs, patience=self.max_epochs, threads=1)
        res = train_joist_map_from_slam(
            seed,
            self.map,
            self.particles,
            self.samples,
            train_config=config,
            learned_sigma=self.learned_sigma,
            draw=self.draw,
            likelihood=self.likelihood,
            laps=self.laps,
            drive=self.drive,
            positions=self.positions,
            learned_floor=self.learned_floor,
        )
        return dict(res.metrics)


# --- how the rerun reads the learned map, chosen on development seeds (§6.3, book chapter 7) --------------

DEVELOPMENT_SEEDS = tuple(range(100, 120))
"""The seeds the rerun's design (:func:`train_joist_map_from_slam`'s ``likelihood`` and
``learned_floor``) was chosen on. The seeds reported for Fig. 6.13 (from 0) were not looked at
until the design was fixed."""

FLOOR_CANDIDATES = (0.05, 0.1, 0.25, 0.4, 0.6)
"""The floors of the mixture likelihood compared on :data:`DEVELOPMENT_SEEDS`."""


@dataclass(frozen=True)
class RerunDesign:
    """How the rerun scores a joist reading against the learned map (§6.3).

    Parameters
    ----------
    likelihood : str
        ``mixture`` or ``gaussian`` (see :func:`train_joist_map_from_slam`).
    learned_floor : float
        The floor of the joist weights, in [0, 1).
    learned_sigma : float
        σ of ``gaussian`` (unused by ``mixture``).
    """

    likelihood: str = "mixture"
    learned_floor: float = 0.25
    learned_sigma: float = 0.5

    def __post_init__(self):
        check_training_options("steps", self.likelihood, self.learned_sigma, self.learned_floor, 1, "same", "drawn")

    @property
    def key(self) -> str:
        """``mixture:0.25`` or ``gaussian:0.05:0.5``: the design's name in a :class:`RerunComparison` row."""
        tail = "" if self.likelihood == "mixture" else f":{self.learned_sigma:g}"
        return f"{self.likelihood}:{self.learned_floor:g}{tail}"

    @property
    def label(self) -> str:
        if self.likelihood == "mixture":
            return f"mixture, floor {self.learned_floor:g}"
        return f"eq. 5.3 around the map, σ {self.learned_sigma:g}, floor {self.learned_floor:g}"

    @property
    def is_default(self) -> bool:
        """Whether this is :func:`train_joist_map_from_slam`'s default design."""
        import inspect

        p = inspect.signature(train_joist_map_from_slam).parameters
        if self.likelihood != p["likelihood"].default or self.learned_floor != p["learned_floor"].default:
            return False
        return self.likelihood == "mixture" or self.learned_sigma == p["learned_sigma"].default


DEVELOPMENT_DESIGNS = (RerunDesign("gaussian", 0.05, 0.5),) + tuple(RerunDesign("mixture", f) for f in FLOOR_CANDIDATES)
"""The designs compared on the development seeds: the earlier default (eq. 5.3 around the
map's expected reading, σ 0.5, the true map's floor 0.05), then the mixture at every floor of
:data:`FLOOR_CANDIDATES`."""


@dataclass(frozen=True)
class RerunComparison:
    """Picklable ``seed -> MSEs`` of several rerun designs on one learned map (§6.3).

    A seed trains one map (the IR-only drive and the network: the costly
    part, as :class:`TrainingTask`), then reruns, for each drive of
    ``drives``, IR only, IR with the *true* joist map (for scale), and IR
    with the learned map read by every design of ``designs``. All of them
    see that drive's noise, so their MSEs are paired.

    Returns
    -------
    dict
        ``"{drive}/ir_only"``, ``"{drive}/true_map"`` (with ``true_map``) and
        ``"{drive}/{design.key}"``: the MSE (in²) of one lap; and the learned
        map's ``map_balanced_accuracy``, ``sample_error_across`` (in),
        ``angle_error`` (rad) and ``mse_training_drive`` (in²).
    """

    designs: tuple = (RerunDesign(),)
    drives: tuple = ("new",)
    true_map: bool = True
    map: str = "default"
    particles: int = 100
    samples: int = 2000
    max_epochs: int = 1000
    draw: str = "steps"
    laps: int = 1
    positions: str = "drawn"

    def __post_init__(self):
        if not self.designs or not all(isinstance(d, RerunDesign) for d in self.designs):
            raise ValueError(f"designs must be a non-empty sequence of RerunDesign, got {self.designs!r}")
        if not self.drives or len(set(self.drives)) != len(self.drives):
            raise ValueError(f"drives must name each of {', '.join(TRAINING_DRIVES)} at most once, got {self.drives!r}")
        for drive in self.drives:
            first = self.designs[0]
            check_training_options(self.draw, first.likelihood, first.learned_sigma, first.learned_floor, self.laps, drive, self.positions)

    def __call__(self, seed: int) -> dict:
        from msslam_teach.learning import TrainConfig

        first = self.designs[0]
        config = TrainConfig(seed=int(seed), max_epochs=self.max_epochs, patience=self.max_epochs, threads=1)  # as TrainingTask
        res = train_joist_map_from_slam(
            seed,
            self.map,
            self.particles,
            self.samples,
            train_config=config,
            learned_sigma=first.learned_sigma,
            draw=self.draw,
            likelihood=first.likelihood,
            laps=self.laps,
            drive=self.drives[0],
            positions=self.positions,
            learned_floor=first.learned_floor,
        )
        world = load_map(self.map)
        noise = NoiseConfig()
        slam_config = FastSLAMConfig(particles=self.particles, fusion="product")
        lap = len(res.with_map.estimates)

        def mse(run):
            return trajectory_metrics(run.estimates[:lap], run.truth[:lap])["mse"]

        out = {k: float(res.metrics[k]) for k in ("map_balanced_accuracy", "sample_error_across", "angle_error", "mse_training_drive")}
        for drive in self.drives:
            test_seed = int(seed) if drive == "same" else new_drive_seed(seed)
            if drive == self.drives[0]:
                compared = res.compared
            elif drive == "same":
                compared = res.ir_only
            else:
                compared = _slam_run(world, test_seed, ("ir",), slam_config, noise)
            out[f"{drive}/ir_only"] = mse(compared)
            if self.true_map:
                out[f"{drive}/true_map"] = mse(_slam_run(world, test_seed, ("ir", "joist"), slam_config, noise))
            for i, design in enumerate(self.designs):
                if i == 0 and drive == self.drives[0]:
                    run = res.with_map
                else:
                    options = learned_map_options(res.joist_map, world.size, design.likelihood, design.learned_floor, design.learned_sigma)
                    run = _slam_run(world, test_seed, ("ir", "joist"), slam_config, noise, sensor_options=options)
                out[f"{drive}/{design.key}"] = mse(run)
        return out


def _comparison_tables(task: RerunComparison, seed_list, rows) -> dict:
    """:func:`compare_rerun_designs`' tables from the per-seed rows of ``task``."""
    from msslam_teach.stats import SweepResult, paired_difference, summarize

    res = SweepResult(seeds=list(seed_list), rows=list(rows))
    tables = {}
    for drive in task.drives:
        base = res.values(f"{drive}/ir_only")
        entries = ([("true_map", "IR + the true joist map", None)] if task.true_map else []) + [(d.key, d.label, d) for d in task.designs]
        table_rows = []
        for key, label, design in entries:
            v = res.values(f"{drive}/{key}")
            table_rows.append(
                {
                    "key": key,
                    "label": label,
                    "design": design,
                    "default": bool(design is not None and design.is_default),
                    "mse": summarize(v),
                    "difference": paired_difference(v, base),
                    "differences": (v - base).tolist(),
                    "better": int(np.sum(v < base)),
                    "n": len(v),
                }
            )
        learned = [r for r in table_rows if r["design"] is not None]
        tables[drive] = {
            "ir_only": summarize(base),
            "ir_only_values": base.tolist(),
            "rows": table_rows,
            "best": min(learned, key=lambda r: r["difference"]["mean"])["key"],
        }
    map_keys = ("map_balanced_accuracy", "sample_error_across", "angle_error", "mse_training_drive")
    return {"seeds": list(seed_list), "map": {k: summarize(res.values(k)) for k in map_keys}, "tables": tables}


# The development runs behind chapter 7's floor choice: 20 seeds of a 1,000-epoch network each,
# about five CPU-minutes, too long for every book build. They are recorded by
# msslam_teach.experiments.slam_runs.record_development_runs (per seed, every MSE), the chapter's table is computed from the record
# by development_table, and the test suite reruns one seed and checks it gives the recorded row.
DEVELOPMENT_RECORD = Path(__file__).with_name("development_runs.json")


def development_task() -> RerunComparison:
    """The :class:`RerunComparison` of chapter 7's development table (every candidate, a second drive)."""
    return RerunComparison(designs=DEVELOPMENT_DESIGNS, drives=("new",), true_map=True)


def development_table(path=DEVELOPMENT_RECORD) -> dict:
    """Chapter 7's development table from the recorded runs (as :func:`compare_rerun_designs` returns it)."""
    import json

    record = json.loads(Path(path).read_text())
    task = development_task()
    if record["designs"] != [d.key for d in task.designs] or record["drives"] != list(task.drives):
        raise ValueError(f"{path}: recorded for designs {record['designs']}, the library's are {[d.key for d in task.designs]}; rerun record_development_runs")
    out = _comparison_tables(task, record["seeds"], record["rows"])
    out["record"] = str(path)
    return out


# The reported seeds of Fig. 6.13 (chapter 7's last table): the default design and the earlier one on
# seeds 0-9, on a second drive and on the drive that collected the data, with the true map for scale.
# About half a minute a seed of training, too long for every build: recorded by
# msslam_teach.experiments.slam_runs.record_fig613_runs, the chapter's table computed from the record by
# fig613_table, and the test suite reruns one seed and checks it gives the recorded row.
FIG613_SEEDS = tuple(range(10))
"""The seeds chapter 7 reports Fig. 6.13 on (not looked at until the design was fixed on
:data:`DEVELOPMENT_SEEDS`)."""
FIG613_RECORD = Path(__file__).with_name("test_seed_runs.json")


def fig613_task() -> RerunComparison:
    """The :class:`RerunComparison` of chapter 7's Fig. 6.13 table: the library's default design, then
    the earlier one (eq. 5.3 around the map, σ 0.5, floor 0.05), on a new and on the same drive."""
    return RerunComparison(designs=(RerunDesign(), RerunDesign("gaussian", 0.05, 0.5)), drives=("new", "same"), true_map=True)


def fig613_table(path=FIG613_RECORD) -> dict:
    """Chapter 7's Fig. 6.13 table from the recorded runs.

    Returns
    -------
    dict
        As :func:`compare_rerun_designs` (``seeds``, ``map``, ``tables``),
        each table row also with ``ratio``: the geometric mean over seeds of
        the rerun's MSE over IR only's, with its 95% interval (a t-interval
        on the log ratios, taken back with exp); ``rows`` (the record's
        per-seed rows), ``commit`` (the library's when it was recorded) and
        ``record``.
    """
    import json

    from msslam_teach.stats import summarize

    record = json.loads(Path(path).read_text())
    task = fig613_task()
    if record["designs"] != [d.key for d in task.designs] or record["drives"] != list(task.drives):
        raise ValueError(
            f"{path}: recorded for designs {record['designs']} and drives {record['drives']}, the library's are "
            f"{[d.key for d in task.designs]} and {list(task.drives)}; rerun record_fig613_runs"
        )
    out = _comparison_tables(task, record["seeds"], record["rows"])
    for drive, table in out["tables"].items():
        base = np.asarray(table["ir_only_values"])
        for row in table["rows"]:
            logs = summarize(np.log(np.asarray([r[f"{drive}/{row['key']}"] for r in record["rows"]]) / base))
            row["ratio"] = {k: float(np.exp(logs[k])) for k in ("mean", "ci_low", "ci_high")}
    out.update(rows=record["rows"], commit=record["commit"], record=str(path))
    return out
