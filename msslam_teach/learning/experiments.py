"""Named experiments, one per figure of thesis Ch. 4 (Figs. 4.5–4.23).

Each :class:`JoistExperiment` says which encoding learns which map from
which data; :func:`run_joist` draws the data, trains the network and
scores the learned map against the true one (Alg. 3) by sign agreement
(run it by name with :func:`msslam_teach.experiments.run_experiment`,
``run_experiment("4.7", seed=0)``, the runner every experiment shares):

* ``grid`` — plain sign agreement over every 1-in cell of the room;
* ``balanced`` — the mean of the accuracy on joist cells and on no-joist
  cells, over every cell: the **decision metric** (:data:`DECISION_METRIC`);
* ``covered`` — over the cells within ``cover_radius`` of a sample;
* ``crossings`` — for path data, over the cells within ``crossing_radius``
  of where the path runs over a joist.

Why ``balanced`` decides: joists are a small part of the floor (2 in of every
18-in period on the default map, Alg. 3), so a constant "no joist anywhere"
map already agrees with the truth on most cells.
:func:`constant_map_accuracy` computes that score; on such a map plain
agreement cannot tell a network that learned nothing from one that learned a
little, while any constant map has a balanced accuracy of exactly 50%.
:attr:`JoistRun.baseline` and every summary report both figures of the best
constant map beside the network's.

Every figure has a default seed. Over many seeds, use the library's one
sweep: ``sweep(ExperimentTask("4.7"), range(5))``
(:mod:`msslam_teach.experiments.sweep`), which summarizes
:attr:`JoistRun.metrics`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.spatial import cKDTree

from msslam_teach import checks
from msslam_teach.learning.data import PATH_KINDS, JoistSamples, make_samples
from msslam_teach.learning.encodings import ENCODINGS, estimate_joist_angle, make_encoding
from msslam_teach.learning.learned_map import LearnedJoistMap, fit_joist_map, grid_centres
from msslam_teach.learning.network import OPTIMIZERS, TrainConfig, TrainResult
from msslam_teach.world.builtin import BUILTIN_MAPS, load_map

ACCURACIES = ("grid", "balanced", "covered", "crossings")
#: The accuracy the Must-show decisions use: plain agreement rewards a constant map (see the module docstring).
DECISION_METRIC = "balanced"


@dataclass(frozen=True)
class JoistExperiment:
    """One joist-learning experiment (thesis §4.3).

    Parameters
    ----------
    figure : str
        The thesis figure it reproduces (``"4.7"``), or a label.
    encoding : str
        ``continuous``, ``binary``, ``bin`` or ``bin1d``.
    map : str
        ``default`` (16/2), ``tight`` (9/1) or ``rotated`` (12/2 at 45°).
    data : str
        ``random`` (uniform, §4.3.1) or ``path`` (along a robot path, §4.3.3).
    samples : int
        Number of readings (thesis: 2,000).
    pos_noise, sensor_noise : float
        Standard deviations of position noise (in) and sensor noise.
    path : str
        For path data: ``route`` (the map's route) or ``lawnmower``.
    angle : str
        For ``bin1d``: ``given`` (the map's true joist angle) or
        ``estimate`` (line tracking on the readings, §4.3.4).
    optimizer, learning_rate, batch_size, max_epochs :
        Training settings (see :class:`~msslam_teach.learning.network.TrainConfig`).
    patience : int or None
        Early-stopping patience in epochs; None (the default) picks it from
        the data, see :attr:`stop_patience`: 200 (``TrainConfig``'s) for
        random data, the whole ``max_epochs`` budget for path data.
    seed : int
        Default seed (data, split and network initialisation).
    cover_radius, crossing_radius : float
        Radii (in) of the ``covered`` and ``crossings`` masks.
    note : str
        What the thesis found.
    """

    figure: str = "custom"
    encoding: str = "bin"
    map: str = "default"
    data: str = "random"
    samples: int = 2000
    pos_noise: float = 0.0
    sensor_noise: float = 0.0
    path: str = "route"
    angle: str = "given"
    optimizer: str = "sgd"
    learning_rate: float | None = None
    batch_size: int = 64
    max_epochs: int = 1000
    patience: int | None = None
    seed: int = 0
    cover_radius: float = 2.0
    crossing_radius: float = 3.0
    note: str = ""

    def __post_init__(self):
        checks.one_of("experiment.encoding", self.encoding, ENCODINGS)
        if self.map not in BUILTIN_MAPS and not str(self.map).endswith(".json"):
            raise ValueError(f"experiment.map must be one of {', '.join(BUILTIN_MAPS)} or a .json map file, got {self.map!r}")
        checks.one_of("experiment.data", self.data, ("random", "path"))
        checks.one_of("experiment.path", self.path, PATH_KINDS)
        checks.one_of("experiment.angle", self.angle, ("given", "estimate"))
        checks.one_of("experiment.optimizer", self.optimizer, OPTIMIZERS)
        checks.whole("experiment.samples (training, validation and test each need one)", self.samples, low=3)
        for name in ("pos_noise", "sensor_noise", "cover_radius", "crossing_radius"):
            checks.non_negative(f"experiment.{name}", getattr(self, name))
        self.train_config()  # validates the training fields

    @property
    def stop_patience(self) -> int:
        """The patience training uses: the given one, else one chosen by the kind of data.

        Random data (2,000 readings spread over the room, §4.3.1) keep
        ``TrainConfig``'s 200 epochs. Path data (§4.3.3) train the whole
        ``max_epochs`` budget and keep the weights of the best validation
        epoch: the readings bunch along the path and carry position and
        sensor noise, so the validation error (on 15% of them: 300 of
        2,000) falls to the noise floor within a few epochs and then only
        jitters about it. A network that cannot fit single readings, like
        the 1-D bins of Fig. 4.23, goes on shaping the joist edges for
        hundreds of epochs without the validation error showing it, and a
        200-epoch window stopped it at epoch 204 with the weights of epoch 4
        (seed 0: 84% near the crossings, 90% with the whole budget). A
        network that overfits, like 2-D bins on the same data, still keeps
        its early best epoch: its validation error rises afterwards, which
        is what early stopping is for.
        """
        if self.patience is not None:
            return self.patience  # TrainConfig checks it
        return self.max_epochs if self.data == "path" else TrainConfig().patience

    def train_config(self, seed: int | None = None) -> TrainConfig:
        return TrainConfig(
            optimizer=self.optimizer,
            learning_rate=self.learning_rate,
            batch_size=self.batch_size,
            max_epochs=self.max_epochs,
            patience=self.stop_patience,
            seed=int(self.seed if seed is None else seed),
        )

    def to_dict(self) -> dict:
        """The fields, with ``patience`` resolved to the :attr:`stop_patience` in use."""
        d = asdict(self)
        d["patience"] = self.stop_patience
        return d


def _fig(figure, encoding, map="default", data="random", note="", **kw):
    return JoistExperiment(figure=figure, encoding=encoding, map=map, data=data, note=note, **kw)


EXPERIMENTS: dict[str, JoistExperiment] = {
    "4.5": _fig("4.5", "continuous", note="does not learn the pattern"),
    "4.6": _fig("4.6", "binary", note="map recreated near flawlessly; ran all 1,000 epochs"),
    "4.7": _fig("4.7", "bin", note="map reproduced, in fewer epochs than binary"),
    "4.9": _fig("4.9", "binary", "tight", note="converged on the 9/1 map too"),
    "4.10": _fig("4.10", "bin", "tight", note="no difficulty converging"),
    "4.12": _fig("4.12", "binary", "rotated", seed=1, note="best run: general pattern learned, gaps in the joists"),
    "4.13": _fig("4.13", "binary", "rotated", seed=0, note="another run: pattern much less prominent"),
    "4.14": _fig("4.14", "bin", "rotated", note="poor: the general pattern is not learned"),
    "4.16": _fig("4.16", "binary", data="path", note="joists visible but noisy; one joist much too wide"),
    "4.17": _fig("4.17", "bin", data="path", note="crossed joists pronounced; uncrossed ones missing"),
    "4.19": _fig("4.19", "bin", data="path", pos_noise=1.0, note="bands visible, limited convergence"),
    "4.21": _fig("4.21", "bin", data="path", sensor_noise=0.5, note="bands visible, little convergence"),
    "4.23": _fig("4.23", "bin1d", data="path", pos_noise=0.5, sensor_noise=0.2, angle="estimate", note="crossed joists found; uncrossed joist missing"),
    # not a thesis figure: the 4.23 noise on the rotated map, lawn-mower data, angle given
    "4.23-rotated": _fig(
        "4.23-rotated",
        "bin1d",
        "rotated",
        data="path",
        path="lawnmower",
        pos_noise=0.5,
        sensor_noise=0.2,
        note="(book) 1-D bins on the rotated map: what §4.3.4 proposes them for",
    ),
}


def experiment_names() -> list[str]:
    return list(EXPERIMENTS)


def get_experiment(spec, **overrides) -> JoistExperiment:
    """A named experiment (``"4.23"``) or a :class:`JoistExperiment`, with fields replaced."""
    if isinstance(spec, JoistExperiment):
        exp = spec
    else:
        key = str(spec).removeprefix("fig").removeprefix("Fig. ").strip()
        if key not in EXPERIMENTS:
            raise ValueError(f"unknown joist experiment {spec!r}; expected one of {', '.join(EXPERIMENTS)}")
        exp = EXPERIMENTS[key]
    return replace(exp, **overrides) if overrides else exp


@dataclass
class JoistRun:
    """Everything one experiment produced.

    Attributes
    ----------
    experiment : JoistExperiment
    seed : int
    samples : JoistSamples
    learned : LearnedJoistMap
    train : TrainResult
        Holds the learning curve ``train.curve`` (E, 3): train/val/test MSE.
    predicted : (ny, nx) array
        The learned map on the 1-in grid, in [-1, 1] (thesis Fig. 4.xa).
    truth : (ny, nx) bool array
        The true joist map (Alg. 3).
    masks : dict of (ny, nx) bool arrays
        ``covered`` and, for path data, ``crossings``.
    accuracy : dict
        ``grid``, ``balanced``, ``covered`` and ``crossings`` (None without
        path data) as fractions; ``balanced`` is the decision metric.
    angle : float or None
        The joist angle used by ``bin1d`` (rad); ``angle_info`` describes
        its estimate.
    """

    experiment: JoistExperiment
    seed: int
    samples: JoistSamples
    learned: LearnedJoistMap
    train: TrainResult
    split: object
    predicted: np.ndarray
    truth: np.ndarray
    masks: dict
    accuracy: dict
    angle: float | None
    angle_info: dict | None

    @property
    def curve(self) -> np.ndarray:
        return self.train.curve

    @property
    def baseline(self) -> dict:
        """``grid`` and ``balanced`` accuracy of the best constant map (no learning at all) on this room."""
        return {"grid": constant_map_accuracy(self.truth), "balanced": 0.5}

    def summary(self) -> dict:
        """JSON-ready figures: accuracies (``balanced`` decides), the constant-map baseline, epochs, time, angle."""
        return {
            "figure": self.experiment.figure,
            "seed": self.seed,
            "accuracy": dict(self.accuracy),
            "decision_metric": DECISION_METRIC,
            "baseline": self.baseline,
            "epochs": self.train.epochs,
            "best_epoch": self.train.best_epoch,
            "stopped_early": self.train.stopped_early,
            "train_seconds": self.train.seconds,
            "final_errors": dict(zip(("train", "val", "test"), self.train.curve[self.train.best_epoch].tolist())),
            "angle": self.angle,
            "angle_info": self.angle_info,
        }

    @property
    def metrics(self) -> dict:
        """The run's figures as one flat row, for a sweep: ``accuracy_<name>`` (``crossings`` only with
        path data), ``baseline_grid``, ``baseline_balanced``, ``epochs``, ``best_epoch``,
        ``train_seconds``, and ``stopped_early`` (a bool, not summarized)."""
        out = {f"accuracy_{k}": float(v) for k, v in self.accuracy.items() if v is not None}
        out.update({f"baseline_{k}": float(v) for k, v in self.baseline.items()})
        out.update(
            {
                "epochs": int(self.train.epochs),
                "best_epoch": int(self.train.best_epoch),
                "train_seconds": float(self.train.seconds),
                "stopped_early": bool(self.train.stopped_early),
            }
        )
        return out


def sign_accuracy(predicted, truth, mask=None) -> float | None:
    """Fraction of cells where ``predicted > 0`` agrees with ``truth`` (optionally within ``mask``)."""
    pred = np.asarray(predicted) > 0
    truth = np.asarray(truth, dtype=bool)
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if not mask.any():
            return None
        pred, truth = pred[mask], truth[mask]
    return float(np.mean(pred == truth))


def balanced_accuracy(predicted, truth) -> float:
    """Mean of the accuracy on joist cells and on no-joist cells."""
    pred = np.asarray(predicted) > 0
    truth = np.asarray(truth, dtype=bool)
    parts = [np.mean(pred[truth]) if truth.any() else np.nan, np.mean(~pred[~truth]) if (~truth).any() else np.nan]
    return float(np.nanmean(parts))


def constant_map_accuracy(truth) -> float:
    """Plain grid accuracy of the best constant map: the larger of the joist and no-joist fractions of ``truth``.

    A map that says "no joist" everywhere scores the no-joist fraction; its
    balanced accuracy is 0.5 whatever the room.
    """
    frac = float(np.mean(np.asarray(truth, dtype=bool)))
    return max(frac, 1.0 - frac)


def near_mask(points, size, radius: float, cell: float = 1.0) -> np.ndarray:
    """Cells whose centre lies within ``radius`` of any of ``points`` (M, 2): ``(ny, nx)`` bool."""
    centres, shape = grid_centres(size, cell)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) == 0:
        return np.zeros(shape, dtype=bool)
    dist, _ = cKDTree(points).query(centres, k=1, distance_upper_bound=radius + 1e-9)
    return np.isfinite(dist).reshape(shape)


def joist_crossings(samples: JoistSamples, layout, follow_length: float = 10.0) -> np.ndarray:
    """True positions (M, 2) where the samples' path crosses a joist.

    The samples are taken in path order; each run of consecutive samples over
    a joist is one passage. A passage shorter than ``follow_length`` (in,
    end to end) is a crossing; a longer one follows the joist (like the
    route's bottom leg) and is left out, because along a followed joist the
    question is no longer whether the network finds the joist's edges.
    """
    on = layout.is_joist(samples.true_xy[:, 0], samples.true_xy[:, 1])
    keep = np.zeros(len(on), dtype=bool)
    edges = np.diff(np.concatenate([[0], on.astype(np.int8), [0]]))
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
        pts = samples.true_xy[a:b]
        if np.hypot(*(pts.max(axis=0) - pts.min(axis=0))) < follow_length:
            keep[a:b] = True
    return samples.true_xy[keep]


def run_joist(spec="4.7", seed: int | None = None, progress: bool = False, **overrides) -> JoistRun:
    """Draw the data, train the network, score the learned map.

    Parameters
    ----------
    spec : str or JoistExperiment
        A figure name from :data:`EXPERIMENTS` (``"4.5"`` ... ``"4.23"``).
    seed : int or None
        Seeds the data, the split and the network (default: the
        experiment's). The data depend only on the data fields and the
        seed, so two encodings run with one seed learn from the same data.
    progress : bool
        A tqdm bar over epochs.
    **overrides
        Fields of :class:`JoistExperiment` to change (``encoding="bin"``).
    """
    exp = get_experiment(spec, **overrides)
    seed = int(exp.seed if seed is None else seed)
    checks.whole("seed", seed, low=0)
    world = load_map(exp.map)
    samples = make_samples(world, exp.data, exp.samples, np.random.default_rng([seed, 0]), exp.pos_noise, exp.sensor_noise, path=exp.path)
    angle, angle_info = None, None
    if exp.encoding == "bin1d":
        if exp.angle == "given":
            angle, angle_info = float(world.joists.angle), {"source": "given"}
        else:
            if not samples.ordered:
                raise ValueError("estimating the joist angle by line tracking needs path data (readings in time order); use angle='given' with random data")
            angle, info = estimate_joist_angle(samples.xy, samples.readings)
            angle_info = {"source": "line tracking", **info, "error_deg": float(np.rad2deg(_angle_error(angle, world.joists.angle)))}
    encoding = make_encoding(exp.encoding, world.size, angle=angle)
    learned, result, split = fit_joist_map(samples, encoding, exp.train_config(seed), split_seed=np.random.default_rng([seed, 1]), progress=progress)
    predicted = learned.grid()
    centres, shape = grid_centres(world.size)
    truth = world.joists.is_joist(centres[:, 0], centres[:, 1]).reshape(shape)
    masks = {"covered": near_mask(samples.xy, world.size, exp.cover_radius)}
    if exp.data == "path":
        masks["crossings"] = near_mask(joist_crossings(samples, world.joists), world.size, exp.crossing_radius)
    accuracy = {
        "grid": sign_accuracy(predicted, truth),
        "balanced": balanced_accuracy(predicted, truth),
        "covered": sign_accuracy(predicted, truth, masks["covered"]),
        "crossings": sign_accuracy(predicted, truth, masks["crossings"]) if "crossings" in masks else None,
    }
    return JoistRun(exp, seed, samples, learned, result, split, predicted, truth, masks, accuracy, angle, angle_info)


def _angle_error(a, b) -> float:
    """Smallest difference between two joist angles, modulo π (rad)."""
    d = np.mod(a - b, np.pi)
    return float(min(d, np.pi - d))
