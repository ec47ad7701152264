"""Learning the joist map during SLAM (thesis §6.3, Figs. 6.10–6.13).

The thesis' last experiment needs no prior joist map at all:

1. run FastSLAM with the IR sensor only, and at every step store every
   particle's pose and weight together with the joist reading, which is
   recorded but not used (Fig. 6.10);
2. draw the training set from those stored particles with probability
   proportional to their weight (the thesis' roulette selection, 2,000
   samples, Fig. 6.11) — here one library draw, ``Generator.choice(p=...)``;
3. train the 1-D bin network of Ch. 4 on them (Fig. 6.12), the joist angle
   found by line tracking along the estimated path where it follows a
   joist (§4.3.4), or given;
4. run the same simulation again with the IR sensor and the learned joist
   map (Fig. 6.13), or drive the route a second time with it
   (``drive="new"``). The rerun reads the network's output as the chance
   of a joist (``likelihood="mixture"``) with a high floor
   (``learned_floor``), because the learned map is itself uncertain.

This module holds the method's parts (the particle log, the draw, the
learned map's options, the checks of the options). The experiment that
drives the simulator through all four steps,
:func:`~msslam_teach.experiments.slam_training.train_joist_map_from_slam`,
its sweep tasks and the recorded tables of chapter 7 live in
:mod:`msslam_teach.experiments.slam_training`: this module does not depend
on the simulator.

Every step's weights are normalised to sum 1 before the draw, so each step
holds the same share of the training set and only the particles within a
step compete (the thesis' draw over raw weights is the same when every
step's weights sum alike).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from msslam_teach import checks


class ParticleLog:
    """A FastSLAM hook that stores every particle's pose and weight with a reading (§6.3).

    It also keeps each stored particle's parent in the step stored before
    (through the filter's resampling indices, :attr:`FastSLAM.last_index`),
    so that every particle of the last step can be followed back along its
    own path: a FastSLAM particle is a whole path, and its path is a sample
    of the path posterior given *all* readings (the smoothed path), while
    the particles of one step alone only know the readings up to that step.

    Parameters
    ----------
    sensor : str
        The reading stored beside the particles (``joist``), used by the
        filter or not.

    Attributes
    ----------
    poses : list of (P, 3) arrays
    weights : list of (P,) arrays
        Normalised weights of the step (after this step's evidence, before
        resampling).
    readings : list of float
        The sensor's reading at each stored step.
    steps : list of int
        0-based step numbers stored (steps without a reading are skipped).
    parents : list of (P,) int arrays
        ``parents[k][j]``: which particle of stored step ``k - 1`` particle
        ``j`` of stored step ``k`` descends from (``parents[0]`` is the
        identity).
    """

    def __init__(self, sensor: str = "joist"):
        self.sensor = sensor
        self.poses: list = []
        self.weights: list = []
        self.readings: list = []
        self.steps: list = []
        self.parents: list = []
        self._link = None  # current particle -> particle of the last stored step
        self._seen = 0  # resamplings of the filter already folded into _link

    def _follow_resampling(self, slam) -> None:
        done = len(slam.resample_steps)
        if self._link is not None and done > self._seen:
            if done - self._seen > 1 or slam.last_index is None:
                raise ValueError("ParticleLog must be a hook of the filter from its first step (it missed a resampling)")
            self._link = self._link[slam.last_index]
        self._seen = done

    def __call__(self, slam, control, scan) -> None:
        self._follow_resampling(slam)
        reading = scan.get(self.sensor)
        if reading is None:
            return
        P = slam.particles.n
        if self._link is not None and len(self._link) != P:
            raise ValueError(f"the filter's particle count changed from {len(self._link)} to {P}; a ParticleLog cannot follow it")
        self.parents.append(np.arange(P) if self._link is None else self._link.copy())
        self._link = np.arange(P)
        self.poses.append(slam.particles.poses)
        self.weights.append(slam.particles.weights())
        self.readings.append(float(reading.data))
        self.steps.append(slam.steps - 1)

    def __len__(self) -> int:
        return len(self.steps)

    def ancestors(self) -> np.ndarray:
        """``(T, P)``: the particle of each stored step that particle ``j`` of the last one descends from.

        Row ``T - 1`` is ``0 .. P-1``; row ``t`` is row ``t + 1`` mapped
        through ``parents[t + 1]``. Column ``j`` is the path of the last
        step's particle ``j``.
        """
        if len(self) == 0:
            raise ValueError(f"the particle log holds no step with a '{self.sensor}' reading")
        T, P = len(self), len(self.parents[-1])
        out = np.empty((T, P), dtype=np.intp)
        out[-1] = np.arange(P)
        for t in range(T - 2, -1, -1):  # one vectorised lookup per step
            out[t] = self.parents[t + 1][out[t + 1]]
        return out


DRAWS = ("steps", "paths")


def draw_training_samples(log: ParticleLog, n: int, rng: np.random.Generator, draw: str = "steps"):
    """Draw ``n`` (pose, reading) pairs with probability proportional to particle weight.

    Parameters
    ----------
    log : ParticleLog
    n : int
        Training-set size (thesis: 2,000).
    rng : numpy.random.Generator
    draw : str
        ``steps`` (the thesis' roulette over the particles of every step,
        each step's weights normalised so every step holds the same share):
        a sample at step ``t`` is where a particle was after the readings
        up to ``t``. ``paths``: first a step (uniformly, the same share) and
        a particle *of the last step* by its weight, then the pose that
        particle's own path had at that step (:meth:`ParticleLog.ancestors`)
        — a draw from the path posterior given the whole run, which has
        seen the loop close when it places the early steps.

    Returns
    -------
    xy : (n, 2) array
        Positions of the drawn particles.
    readings : (n,) array
        The joist reading of the step each came from.
    steps : (n,) int array
        The step of each sample.
    """
    checks.whole("number of training samples", n, low=1)
    checks.one_of("draw", draw, DRAWS)
    if len(log) == 0:
        raise ValueError(f"the particle log holds no step with a '{log.sensor}' reading to learn from")
    poses = np.stack(log.poses)  # (T, P, 3)
    w = np.stack(log.weights)  # (T, P)
    T, P = w.shape
    if draw == "steps":
        w = w / w.sum(axis=1, keepdims=True)
        flat = rng.choice(T * P, size=int(n), p=(w / T).ravel())
        t, p = np.divmod(flat, P)
    else:
        last = w[-1] / w[-1].sum()
        t = rng.integers(0, T, size=int(n))
        p = log.ancestors()[t, rng.choice(P, size=int(n), p=last)]
    return poses[t, p, :2].copy(), np.asarray(log.readings)[t], np.asarray(log.steps)[t]


@dataclass
class TrainingResult:
    """Everything of §6.3 for one seed.

    Attributes
    ----------
    ir_only : RunResult
        The IR-only run that collected the data (Fig. 6.10).
    samples : JoistSamples
        The drawn training set (Fig. 6.11); ``true_xy`` is where the robot
        really was at each sample's step.
    joist_map : LearnedJoistMap
        The trained 1-D bin network (Fig. 6.12a).
    train : TrainResult
        Its learning curve (Fig. 6.12b).
    angle : float
        Joist angle used by the 1-D encoding (rad).
    angle_estimated : bool
    with_map : RunResult
        The rerun with IR and the learned map (Fig. 6.13).
    metrics : dict
        ``mse_ir_only``, ``mse_learned``, ``max_ir_only``, ``max_learned``
        (IR only is the ``compared`` run, the one with the same noise as
        the rerun), ``mse_training_drive`` (the IR-only drive that
        collected the data),
        ``map_accuracy`` (sign agreement with the true joist map over the
        room's 1-in cells), ``map_balanced_accuracy`` (the mean of the
        agreement on joist cells and on gap cells: 0.5 for a constant map),
        ``constant_map_accuracy`` (what "no joist anywhere" scores as
        ``map_accuracy``: the room's gap fraction), ``training_seconds``,
        ``epochs``.
    """

    ir_only: object
    samples: object
    joist_map: object
    train: object
    angle: float
    angle_estimated: bool
    with_map: object
    metrics: dict = field(default_factory=dict)
    compared: object = None
    """The IR-only run the rerun is compared with: ``ir_only`` itself
    (``drive="same"``), or an IR-only run of the second drive (``new``)."""


class RoomClippedMap:
    """A learned joist map that answers for particles outside the room too.

    The network's encodings reject positions outside the map they were
    built for, but a particle may stray a little past a wall; this adapter
    clamps positions to the room before asking the map (the map's edge
    value is the best guess out there).
    """

    def __init__(self, joist_map, size):
        self.joist_map = joist_map
        self.high = np.nextafter(np.asarray(size, dtype=float), 0.0)

    def predict(self, xy) -> np.ndarray:
        return self.joist_map.predict(np.clip(np.asarray(xy, dtype=float), 0.0, self.high))


TRAINING_DRIVES = ("same", "new")


def learned_map_options(joist_map, size, likelihood: str = "mixture", learned_floor: float = 0.25, learned_sigma: float = 0.5) -> dict:
    """The rerun's sensor options for a learned joist map (§6.3, Fig. 6.13).

    The map answers for particles past a wall too (:class:`RoomClippedMap`);
    ``likelihood``, ``learned_floor`` and ``learned_sigma`` are those of
    :func:`train_joist_map_from_slam` (``learned_sigma`` only counts for
    ``gaussian``).
    """
    options = {"joist_map": RoomClippedMap(joist_map, size), "joist_likelihood": likelihood}
    options["joist"] = {"floor": float(learned_floor)} | ({} if likelihood == "mixture" else {"sigma": float(learned_sigma)})
    return options


def new_drive_seed(seed: int) -> int:
    """The simulator seed of the second drive for ``seed`` (``drive="new"``): a
    child of ``seed``'s seed sequence, so it shares no random stream with
    the drive that collected the data."""
    return int(np.random.SeedSequence(int(seed)).spawn(4)[3].generate_state(1, dtype=np.uint32)[0])


def repeat_route(world, laps: int):
    """``world`` with its closed route driven ``laps`` times (the same waypoints again from the start)."""
    from dataclasses import replace

    if laps == 1:
        return world
    route = np.asarray(world.route, dtype=float)
    if np.hypot(*(route[-1] - route[0])) > 1e-9:
        raise ValueError(f"map {world.name!r}: only a closed route (last waypoint = first) can be driven in laps")
    return replace(world, route=np.vstack([route] + [route[1:]] * (laps - 1)))


TRAINING_POSITIONS = ("drawn", "true")


def check_training_options(draw, likelihood, learned_sigma, learned_floor, laps, drive, positions) -> None:
    """The §6.3 options, checked before any run (ValueError naming the bad one).

    :func:`train_joist_map_from_slam` and :class:`TrainingTask` both call it,
    so a sweep with a bad option fails when the task is made, not in a
    worker after the first IR-only run.
    """
    from msslam_teach.slam.sensors import JOIST_LIKELIHOODS

    for name, value, allowed in (
        ("draw", draw, DRAWS),
        ("likelihood", likelihood, JOIST_LIKELIHOODS),
        ("drive", drive, TRAINING_DRIVES),
        ("positions", positions, TRAINING_POSITIONS),
    ):
        checks.one_of(name, value, allowed)
    checks.whole("laps", laps, low=1)
    for name, value, ok, want in (
        ("learned_sigma", learned_sigma, lambda v: v > 0, "a number > 0"),
        ("learned_floor", learned_floor, lambda v: 0 <= v < 1, "a number in [0, 1)"),
    ):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or not np.isfinite(value) or not ok(value):
            raise ValueError(f"{name} must be {want}, got {value!r}")
