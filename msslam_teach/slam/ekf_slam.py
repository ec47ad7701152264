"""EKF-SLAM, the baseline FastSLAM replaced (thesis §2.1.3.1, Fig. 2.1).

One Gaussian over everything: the state is the robot pose and every
landmark, ``[x, y, θ, m1x, m1y, ..., mNx, mNy]``, with one full covariance
matrix. Each step (Fig. 2.1) the robot **moves** and the pose is
**predicted** through the motion model's Jacobian; the scan's corners are
**associated** to landmarks (nearest by Mahalanobis distance of the
innovation, gated by chi-square, or by known ids) and each match is an
**update** of the whole state; unmatched corners far from every landmark
are **added** to the map with their cross-covariances.

It uses the same IR corners as FastSLAM, so the two can be compared as the
thesis did ("The FastSLAM algorithm performed better and was much simpler
to tune", Ch. 6). And it is unimodal: :func:`two_hypothesis_case` builds
the thesis' own example (§2.1.3.1) of a reading that means "one of two
places" — a joist under the robot when the prior spans two joists — which
a particle filter holds as two clusters and a single Gaussian cannot.

The updates are one observation at a time (each is a rank-2 correction of
an ``n x n`` covariance); EKF-SLAM is ``O(n²)`` per observation in the
number of landmarks, against FastSLAM's ``O(P log n)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from msslam_teach import checks, seeds
from msslam_teach.io.types import Control, RangeScan, Scan
from msslam_teach.localization.motion import MotionNoise
from msslam_teach.slam.landmarks import points_to_observations
from msslam_teach.world.geometry import wrap_angle


@dataclass(frozen=True)
class EKFSLAMConfig:
    """Settings of EKF-SLAM.

    Parameters
    ----------
    motion : MotionNoise
        Odometry noise (§3.3.1).
    range_sigma, bearing_sigma : float
        Corner measurement noise (in, rad), as for FastSLAM's landmarks.
    gate : float
        Squared Mahalanobis distance below which a corner matches a landmark.
    new_gate : float
        Above this (to every landmark) a corner becomes a new landmark.
    association : str
        ``mahalanobis`` or ``known`` (readings carry landmark ids).
    corner_method : str
        IR corner extractor.
    max_range : float
        Corners beyond this range are not used, in.
    """

    motion: MotionNoise = MotionNoise()
    range_sigma: float = 1.5
    bearing_sigma: float = 0.04
    gate: float = 9.21
    new_gate: float = 25.0
    association: str = "mahalanobis"
    corner_method: str = "split_merge"
    max_range: float = 100.0

    def __post_init__(self):
        for name in ("range_sigma", "bearing_sigma", "gate", "new_gate", "max_range"):
            checks.positive(f"ekf_slam.{name}", getattr(self, name))
        if self.new_gate < self.gate:
            raise ValueError(f"ekf_slam.new_gate ({self.new_gate!r}) must be >= gate ({self.gate!r})")
        checks.one_of("ekf_slam.association", self.association, ("mahalanobis", "known"))

    @property
    def R(self) -> np.ndarray:
        return np.diag([self.range_sigma**2, self.bearing_sigma**2])


class EKFSLAM:
    """EKF-SLAM over IR corners (or point landmarks with ids).

    Parameters
    ----------
    start : (3,) array
        Known start pose (its covariance starts at zero, as FastSLAM's
        particles start at one point).
    config : EKFSLAMConfig

    Attributes
    ----------
    mu : (3 + 2N,) array
    sigma : (3 + 2N, 3 + 2N) array
    ids : list of int
        Known-correspondence id of each landmark (``known`` association).
    """

    def __init__(self, start, config: EKFSLAMConfig | None = None, recorder=None):
        self.config = config or EKFSLAMConfig()
        start = np.asarray(start, dtype=float)
        if start.shape != (3,) or not np.all(np.isfinite(start)):
            raise ValueError(f"start must be a finite pose [x, y, theta], got {start!r}")
        self.mu = start.copy()
        self.sigma = np.zeros((3, 3))
        self.ids: list = []
        self.recorder = recorder

    @property
    def landmarks(self) -> np.ndarray:
        """The ``(N, 2)`` landmark means."""
        return self.mu[3:].reshape(-1, 2).copy()

    def estimate(self) -> np.ndarray:
        return self.mu[:3].copy()

    # -- Fig. 2.1: predict, update, map ----------------------------------------
    def predict(self, control: Control) -> None:
        """Turn then drive, through the motion Jacobian (pose block and its cross terms)."""
        turn, d = float(control.turn), float(control.drive)
        if not (np.isfinite(turn) and np.isfinite(d)):
            raise ValueError(f"control must have a finite turn and drive, got {control!r}")
        th = float(wrap_angle(self.mu[2] + turn))
        c, s = np.cos(th), np.sin(th)
        self.mu[:3] = [self.mu[0] + d * c, self.mu[1] + d * s, th]
        G = np.array([[1.0, 0.0, -d * s], [0.0, 1.0, d * c], [0.0, 0.0, 1.0]])
        # noise in (turn, distance) mapped to the pose
        V = np.array([[-d * s, c], [d * c, s], [1.0, 0.0]])
        M = np.diag([self.config.motion.gyro_sigma**2, self.config.motion.distance_sigma(d) ** 2])
        S = self.sigma
        S[:3, :] = G @ S[:3, :]
        S[:, :3] = S[:, :3] @ G.T
        S[:3, :3] += V @ M @ V.T

    def _observe_one(self, j: int):
        """Expected observation of landmark ``j`` and its Jacobian against the whole state."""
        n = self.mu.size
        lx, ly = self.mu[3 + 2 * j], self.mu[4 + 2 * j]
        dx, dy = lx - self.mu[0], ly - self.mu[1]
        q = max(dx * dx + dy * dy, 1e-12)
        r = np.sqrt(q)
        zh = np.array([r, wrap_angle(np.arctan2(dy, dx) - self.mu[2])])
        H = np.zeros((2, n))
        H[:, :3] = [[-dx / r, -dy / r, 0.0], [dy / q, -dx / q, -1.0]]
        H[:, 3 + 2 * j : 5 + 2 * j] = [[dx / r, dy / r], [-dy / q, dx / q]]
        return zh, H

    def _update(self, z, zh, H) -> None:
        S = H @ self.sigma @ H.T + self.config.R
        K = self.sigma @ H.T @ np.linalg.inv(S)
        nu = z - zh
        nu[1] = wrap_angle(nu[1])
        self.mu = self.mu + K @ nu
        self.mu[2] = wrap_angle(self.mu[2])
        ikh = np.eye(self.mu.size) - K @ H
        self.sigma = ikh @ self.sigma @ ikh.T + K @ self.config.R @ K.T  # Joseph form

    def _add(self, z, ident=None) -> None:
        x, y, th = self.mu[:3]
        r, b = z
        a = th + b
        m = np.array([x + r * np.cos(a), y + r * np.sin(a)])
        Gx = np.array([[1.0, 0.0, -r * np.sin(a)], [0.0, 1.0, r * np.cos(a)]])
        Gz = np.array([[np.cos(a), -r * np.sin(a)], [np.sin(a), r * np.cos(a)]])
        n = self.mu.size
        cross = Gx @ self.sigma[:3, :]  # (2, n)
        block = Gx @ self.sigma[:3, :3] @ Gx.T + Gz @ self.config.R @ Gz.T
        S = np.zeros((n + 2, n + 2))
        S[:n, :n] = self.sigma
        S[n:, :n] = cross
        S[:n, n:] = cross.T
        S[n:, n:] = block
        self.sigma = S
        self.mu = np.concatenate([self.mu, m])
        self.ids.append(ident)

    def associate(self, z) -> tuple:
        """Nearest landmark by Mahalanobis distance: ``(index or -1, d²)``."""
        N = (self.mu.size - 3) // 2
        best, best_d2 = -1, np.inf
        for j in range(N):  # one small loop over landmarks: EKF-SLAM is O(N) per association anyway
            zh, H = self._observe_one(j)
            S = H @ self.sigma @ H.T + self.config.R
            nu = z - zh
            nu[1] = wrap_angle(nu[1])
            d2 = float(nu @ np.linalg.solve(S, nu))
            if d2 < best_d2:
                best, best_d2 = j, d2
        return best, best_d2

    def observe(self, z: np.ndarray, ids=None) -> None:
        """Update the state with range-bearing observations ``(K, 2)`` one by one."""
        cfg = self.config
        for k, zk in enumerate(np.asarray(z, dtype=float).reshape(-1, 2)):
            if cfg.association == "known":
                if ids is None:
                    raise ValueError("association 'known' needs landmark ids")
                ident = int(ids[k])
                if ident in self.ids:
                    j = self.ids.index(ident)
                    zh, H = self._observe_one(j)
                    self._update(zk, zh, H)
                else:
                    self._add(zk, ident)
                continue
            j, d2 = self.associate(zk)
            if j >= 0 and d2 < cfg.gate:
                zh, H = self._observe_one(j)
                self._update(zk, zh, H)
            elif j < 0 or d2 > cfg.new_gate:
                self._add(zk)

    def step(self, control: Control, scan: Scan) -> None:
        """Predict from the control, then update with the scan's corners (or point landmarks)."""
        self.predict(control)
        reading = scan.get("ir") if isinstance(scan, Scan) else None
        if reading is not None:
            from msslam_teach.sensing.corners import extract_corners

            if not isinstance(reading.data, RangeScan):
                raise ValueError(f"an 'ir' reading must hold a RangeScan, got {type(reading.data).__name__}")
            z = points_to_observations(extract_corners(reading.data, method=self.config.corner_method))
            self.observe(z[z[:, 0] <= self.config.max_range])
        marks = scan.get("landmarks") if isinstance(scan, Scan) else None
        if marks is not None:
            data = np.asarray(marks.data, dtype=float).reshape(-1, 3)
            self.observe(data[:, :2], ids=data[:, 2].astype(int))
        if self.recorder is not None:
            self.recorder.add("landmarks", self.landmarks)


def make_ekf_slam(world, start, sensors=(), rng=None, recorder=None, **options):
    """Factory for the method registry (``--method ekf_slam``): uses the ``ir`` corners only."""
    config = options.pop("config", None) or EKFSLAMConfig(**options)
    return EKFSLAM(start, config, recorder=recorder)


# -- the case a single Gaussian cannot hold -----------------------------------------
def two_hypothesis_case(world=None, particles: int = 2000, prior_sigma: float = 8.0, rng=None) -> dict:
    """Thesis §2.1.3.1: "the robot is over a floor-joist" when the prior spans two joists.

    The robot stands on a joist (the default map's joist band at 27–29 in)
    and only knows its position to ``prior_sigma`` inches around a point
    halfway between two joists. The joist sensor reads 1.

    * **Particles** (the FastSLAM way) weigh the prior samples with the
      joist model and keep two clusters, one on each joist.
    * **EKF**: the reading's model ``is_joist(x, y)`` is a step function; its
      Jacobian is zero almost everywhere, so the update changes nothing —
      and even the best single Gaussian (the moment-matched one) centres
      between the joists, where the robot cannot be.

    Parameters
    ----------
    world : WorldMap, optional
        The default map if None.
    particles : int
    prior_sigma : float
        Standard deviation of the prior along y, in.
    rng : numpy.random.Generator or int

    Returns
    -------
    dict
        ``truth`` (the true pose), ``prior_mean``, ``particles`` (P, 3),
        ``weights`` (P,), ``modes`` (the two joist centres' y), ``mode_mass``
        (particle weight within 3 in of each), ``gaussian_mean``,
        ``gaussian_sigma`` (moment-matched), ``ekf_mean``, ``ekf_sigma``
        (after the linearized update: unchanged), ``density_at_gaussian_mean``
        and ``density_at_truth`` (of the particle posterior, per inch).
    """
    from msslam_teach.io.types import Reading
    from msslam_teach.sensing.joist import JoistModel
    from msslam_teach.world.builtin import builtin_map

    world = world or builtin_map("default")
    rng = seeds.generator(rng)
    lay = world.joists
    if lay.angle != 0.0:
        raise ValueError("two_hypothesis_case needs joists parallel to x (angle 0)")
    period = lay.period
    # two neighbouring joist centres around the middle of the room
    k = np.floor((world.height / 2 + lay.offset) / period)
    centres = np.array([k * period - lay.offset + lay.width / 2, (k + 1) * period - lay.offset + lay.width / 2])
    x = 50.0
    truth = np.array([x, centres[1], np.pi / 2])
    prior_mean = np.array([x, centres.mean(), np.pi / 2])
    ys = prior_mean[1] + prior_sigma * rng.standard_normal(particles)
    poses = np.column_stack([np.full(particles, x), ys, np.full(particles, np.pi / 2)])
    model = JoistModel(world)
    reading = Reading("joist", 0.0, 1.0)
    w = model.weight(reading, poses)
    w = w / w.sum()
    mass = np.array([w[np.abs(ys - c) < 3.0].sum() for c in centres])
    g_mean = float(np.dot(w, ys))
    g_sigma = float(np.sqrt(np.dot(w, (ys - g_mean) ** 2)))
    # EKF: h(y) = is_joist(x, y); the Jacobian by finite differences is 0 off the edges
    eps = 1e-3
    H = (float(lay.is_joist(x, prior_mean[1] + eps)) - float(lay.is_joist(x, prior_mean[1] - eps))) / (2 * eps)
    P = prior_sigma**2
    S = H * P * H + 0.25**2
    K = P * H / S
    innovation = 1.0 - float(lay.is_joist(x, prior_mean[1]))
    ekf_mean = float(prior_mean[1] + K * innovation)
    ekf_sigma = float(np.sqrt((1 - K * H) * P))
    # posterior density per inch from a weighted histogram
    bins = np.arange(prior_mean[1] - 4 * prior_sigma, prior_mean[1] + 4 * prior_sigma + 1.0, 1.0)
    dens, edges = np.histogram(ys, bins=bins, weights=w, density=False)

    def density(y):
        i = np.clip(np.searchsorted(edges, y) - 1, 0, dens.size - 1)
        return float(dens[i])

    return {
        "truth": truth,
        "prior_mean": prior_mean,
        "prior_sigma": float(prior_sigma),
        "particles": poses,
        "weights": w,
        "modes": centres,
        "mode_mass": mass,
        "gaussian_mean": g_mean,
        "gaussian_sigma": g_sigma,
        "ekf_mean": ekf_mean,
        "ekf_sigma": ekf_sigma,
        "ekf_jacobian": H,
        "density_at_gaussian_mean": density(g_mean),
        "density_at_truth": density(truth[1]),
    }
