"""Does a particle filter's spread match its error? NEES against the cloud's covariance.

The Gaussian-filters chapter tests a Kalman filter's honesty with the
normalized estimation error squared (:func:`msslam_teach.localization.kalman.nees`)
against its chi-square band (:func:`~msslam_teach.localization.kalman.chi2_band`,
:func:`~msslam_teach.localization.kalman.consistency`). A particle filter
reports no covariance, but its cloud has one: the weighted covariance of the
particles about their weighted mean. If the cloud is an honest sample of the
posterior, the error of the estimate measured in that covariance,

    ε_t = e_tᵀ Σ_t⁻¹ e_t,   e_t = x̂_t − x_t (heading wrapped),

is chi-square with 3 degrees of freedom (2 for the position alone), and the
average over N independent runs lies in ``chi2_band(d, N)`` at 95% of the
steps. A cloud too narrow for its error (an over-confident filter: sample
impoverishment, a likelihood too sharp) puts the average above the band; one
too wide, below it.

This module computes that test from recorded clouds:

* :func:`cloud_covariance`: the weighted mean and covariance of clouds
  ``(..., P, 3)``, the heading's mean circular and its deviations wrapped;
* :func:`cloud_nees`: ε_t per step from estimates, truth and clouds;
* :class:`CloudRecorder`: a recorder that keeps only what the test needs
  (the filters hand it their particles after every step);
* :class:`CloudNeesTask`: a picklable ``seed -> metrics`` of one run of the
  particle filter (chapter 5) or FastSLAM (the Table 6.1 rows), for
  :func:`~msslam_teach.experiments.sweep.sweep`;
* :func:`nees_consistency`: a sweep's per-step NEES over seeds against the
  band, as a :class:`~msslam_teach.localization.kalman.ConsistencyCheck`.

The NIS of FastSLAM's landmark filter needs the innovations of each
matched observation, which :class:`msslam_teach.slam.landmarks.Observation`
does not return; it is not computed here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from msslam_teach.localization.kalman import ConsistencyCheck, consistency, nees
from msslam_teach.world.geometry import wrap_angle

POSE_DOF = 3
POSITION_DOF = 2


def _weights(poses: np.ndarray, weights) -> np.ndarray:
    if weights is None:
        return np.full(poses.shape[:-1], 1.0 / poses.shape[-2])
    w = np.asarray(weights, dtype=float)
    if w.shape != poses.shape[:-1]:
        raise ValueError(f"weights {w.shape} must match the clouds' particles {poses.shape[:-1]}")
    if np.any(~np.isfinite(w)) or np.any(w < 0):
        raise ValueError("weights must be finite and >= 0")
    total = w.sum(axis=-1, keepdims=True)
    if np.any(total <= 0):
        raise ValueError("every cloud needs a positive total weight")
    return w / total


def cloud_covariance(poses, weights=None):
    """Weighted mean pose and covariance of particle clouds.

    Parameters
    ----------
    poses : (..., P, 3) array
        ``[x, y, θ]`` of every particle of every cloud.
    weights : (..., P) array, optional
        Particle weights (normalised here); equal by default.

    Returns
    -------
    mean : (..., 3) array
        Weighted mean position and circular mean heading.
    cov : (..., 3, 3) array
        ``Σ w_i d_i d_iᵀ`` with ``d_i`` the particle's deviation from the
        mean, its heading part wrapped to (−π, π]: the spread the cloud
        stands for (no small-sample correction).
    """
    p = np.asarray(poses, dtype=float)
    if p.ndim < 2 or p.shape[-1] != 3:
        raise ValueError(f"poses must be (..., P, 3), got shape {p.shape}")
    if p.shape[-2] < 1:
        raise ValueError("a cloud needs at least one particle")
    w = _weights(p, weights)
    mean = np.empty(p.shape[:-2] + (3,))
    mean[..., :2] = np.einsum("...p,...pi->...i", w, p[..., :2])
    mean[..., 2] = np.arctan2(np.einsum("...p,...p->...", w, np.sin(p[..., 2])), np.einsum("...p,...p->...", w, np.cos(p[..., 2])))
    d = p - mean[..., None, :]
    d[..., 2] = wrap_angle(d[..., 2])
    cov = np.einsum("...p,...pi,...pj->...ij", w, d, d)
    return mean, cov


def cloud_nees(estimates, truth, poses, weights=None, position_only: bool = False) -> np.ndarray:
    """NEES of each estimate against its cloud's covariance (:func:`~msslam_teach.localization.kalman.nees`).

    Parameters
    ----------
    estimates, truth : (..., 3) arrays
        The filter's estimate and the true pose at each step.
    poses : (..., P, 3) array
        The cloud at each step (weights as for :func:`cloud_covariance`).
    position_only : bool
        Test ``(x, y)`` alone (2 degrees of freedom) instead of the pose (3).

    Returns
    -------
    (...,) array
        ε per step; ``inf`` where the cloud has collapsed (its covariance is
        singular: fewer distinct particles than the dimension needs), since
        any error at all is then infinitely many of its standard deviations.
    """
    est = np.asarray(estimates, dtype=float)
    tru = np.asarray(truth, dtype=float)
    if est.shape != tru.shape or est.shape[-1:] != (3,):
        raise ValueError(f"estimates {est.shape} and truth {tru.shape} must both be (..., 3)")
    _, cov = cloud_covariance(poses, weights)
    if cov.shape[:-2] != est.shape[:-1]:
        raise ValueError(f"clouds {np.shape(poses)} do not match estimates {est.shape}: one cloud per estimate")
    e = est - tru
    e[..., 2] = wrap_angle(e[..., 2])
    if position_only:
        e, cov = e[..., :2], cov[..., :2, :2]
    eig = np.linalg.eigvalsh(cov)
    collapsed = eig[..., 0] <= 1e-12 * np.maximum(1.0, eig[..., -1])
    safe = np.where(collapsed[..., None, None], np.eye(e.shape[-1]), cov)
    return np.where(collapsed, np.inf, nees(e, safe))


class CloudRecorder:
    """A recorder (the interface of :class:`msslam_teach.viz.recorder.Recorder`) that keeps the clouds and draws nothing.

    The particle filter and FastSLAM ``add("particles", poses)`` after each
    step, and :func:`~msslam_teach.experiments.runner.run` adds the
    ``estimate`` and ``true_pose``; everything else is ignored.
    """

    KEEP = ("particles", "estimate", "true_pose")

    def __init__(self):
        self.history = {k: [] for k in self.KEEP}
        self.steps = 0

    def add(self, kind: str, data) -> None:
        if kind in self.history:
            self.history[kind].append(np.array(data, dtype=float))

    def step(self) -> None:
        self.steps += 1

    def finish(self) -> None:
        return None

    def arrays(self):
        """``(clouds (T, P, 3), estimates (T, 3), truth (T, 3))``."""
        n = {k: len(v) for k, v in self.history.items()}
        if len(set(n.values())) != 1 or not n["particles"]:
            raise ValueError(f"the run recorded {n}: expected one cloud, estimate and true pose per step")
        return tuple(np.stack(self.history[k]) for k in self.KEEP)


@dataclass(frozen=True)
class CloudNeesTask:
    """Picklable ``seed -> metrics`` of one run with the NEES of its cloud at every step.

    ``method="slam"`` runs the FastSLAM experiment of
    :func:`msslam_teach.experiments.slam_runs.run_slam` (the run of Table
    6.1's row with these ``sensors``, the same seed giving the same MSE);
    ``method="pf"`` the particle filter of chapter 5 on the known map
    (:func:`~msslam_teach.experiments.simulate.simulate_run`, as
    ``SimulationTask(method="pf")``).

    The cloud is the one the filter keeps after each step (resampled: equal
    weights). FastSLAM's estimate is the mean of that cloud; the particle
    filter's is the weighted mean just before it resamples, of which the
    resampled cloud is a draw.

    Returns
    -------
    dict
        ``mse``, ``max_error`` (in², in); ``nees`` and ``nees_position``
        (lists, one value per step: pose and position); ``distinct``, the
        fewest distinct particles a cloud had.
    """

    method: str = "slam"
    sensors: tuple = ("ir", "joist", "light")
    failures: dict = field(default_factory=dict)
    map: str = "default"
    options: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.method not in ("slam", "pf"):
            raise ValueError(f"method must be 'slam' or 'pf', got {self.method!r}")

    def __call__(self, seed: int) -> dict:
        rec = CloudRecorder()
        if self.method == "slam":
            from msslam_teach.experiments.runner import run_experiment
            from msslam_teach.slam.experiments import SlamExperiment

            exp = SlamExperiment("nees", "NEES", tuple(self.sensors), failures=dict(self.failures))
            run = run_experiment(exp, int(seed), map=self.map, recorder=rec, **dict(self.options)).result
        else:
            from msslam_teach.experiments.simulate import simulate_run

            run = simulate_run(
                self.map,
                tuple(self.sensors),
                int(seed),
                "pf",
                failures=dict(self.failures),
                recorder=rec,
                method_options={**dict(self.options), "recorder": rec},
            )
        clouds, est, truth = rec.arrays()
        distinct = min(len(np.unique(c, axis=0)) for c in clouds)
        return {
            "mse": float(run.metrics["mse"]),
            "max_error": float(run.metrics["max_error"]),
            "nees": cloud_nees(est, truth, clouds).tolist(),
            "nees_position": cloud_nees(est, truth, clouds, position_only=True).tolist(),
            "distinct": float(distinct),
        }


def nees_consistency(rows, key: str = "nees", level: float = 0.95) -> ConsistencyCheck:
    """The per-step NEES of many runs (``rows[i][key]``, as :class:`CloudNeesTask` returns) against its chi-square band.

    The degrees of freedom follow the key (3 for ``nees``, 2 for
    ``nees_position``); the average at each step is over the runs, and its
    band is ``chi2_band(dof, runs)``.
    """
    dof = {"nees": POSE_DOF, "nees_position": POSITION_DOF}.get(key)
    if dof is None:
        raise ValueError(f"key must be 'nees' or 'nees_position', got {key!r}")
    lengths = sorted({len(r[key]) for r in rows})
    if len(lengths) != 1:
        raise ValueError(f"every run must have the same number of steps; got {lengths}")
    values = np.array([r[key] for r in rows], dtype=float)
    return consistency(values, dof, level=level)


__all__ = ["POSE_DOF", "POSITION_DOF", "CloudNeesTask", "CloudRecorder", "cloud_covariance", "cloud_nees", "nees_consistency"]
