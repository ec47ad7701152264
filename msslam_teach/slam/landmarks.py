"""IR landmarks, Rao-Blackwellized: one 2-D EKF per particle and landmark (thesis §6.2.1, Alg. 2).

Every particle carries its own map of point landmarks (the corners the IR
scanner sees). Given the particle's pose the landmarks are independent, so
each one is a tiny Kalman filter: a mean ``(2,)`` and a covariance ``(2, 2)``
(thesis §2.1.3.2: "a simple 2x2 which is trivial to solve"). This module
keeps all of them in padded arrays with a leading particle axis,

``mean``   ``(P, L, 2)``  landmark positions, inches (world frame)
``cov``    ``(P, L, 2, 2)`` their covariances, in²
``valid``  ``(P, L)``     which slots hold a landmark
``seen``   ``(P, L)``     how often the landmark was observed
``missed`` ``(P, L)``     how often it should have been seen but was not

and does every step for all particles and all landmarks at once with
batched 2 x 2 algebra (closed-form inverse and determinant); there is no
Python loop over particles or landmarks. Resampling copies the arrays by
fancy indexing, so no two particles ever share a map.

Observations are ``(range, bearing)`` pairs relative to the robot (bearing
counter-clockwise from the heading). Data association is one of

``"thresholds"``
    the thesis' two thresholds (§6.2.1): the nearest landmark (Euclidean,
    world frame) is a match below ``match_distance``; the observation is a
    new landmark when the nearest is farther than ``new_distance``; between
    the two it is ignored;
``"mahalanobis"``
    maximum likelihood with a chi-square gate (Nieto et al. 2003, which the
    thesis cites): the landmark with the smallest Mahalanobis distance of
    the innovation is a match below ``gate``; a new landmark above
    ``new_gate``;
``"known"``
    known correspondences (thesis Alg. 2): every observation carries its
    landmark's index.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from msslam_teach import checks
from msslam_teach.localization.range_bearing import predict_observation
from msslam_teach.world.geometry import wrap_angle

ASSOCIATIONS = ("thresholds", "mahalanobis", "known")


# -- batched 2 x 2 algebra ---------------------------------------------------
def det2(a: np.ndarray) -> np.ndarray:
    """Determinants of a stack of 2 x 2 matrices ``(..., 2, 2)``."""
    return a[..., 0, 0] * a[..., 1, 1] - a[..., 0, 1] * a[..., 1, 0]


def inv2(a: np.ndarray) -> np.ndarray:
    """Inverses of a stack of 2 x 2 matrices ``(..., 2, 2)`` in closed form.

    Raises
    ------
    ValueError
        If any matrix is singular (determinant 0).
    """
    d = det2(a)
    if np.any(d == 0):
        raise ValueError("inv2: a 2 x 2 matrix in the stack is singular")
    out = np.empty_like(a)
    out[..., 0, 0] = a[..., 1, 1]
    out[..., 1, 1] = a[..., 0, 0]
    out[..., 0, 1] = -a[..., 0, 1]
    out[..., 1, 0] = -a[..., 1, 0]
    return out / d[..., None, None]


def matmul2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for stacks of 2 x 2 matrices (broadcasting leading axes), written out."""
    a00, a01, a10, a11 = a[..., 0, 0], a[..., 0, 1], a[..., 1, 0], a[..., 1, 1]
    b00, b01, b10, b11 = b[..., 0, 0], b[..., 0, 1], b[..., 1, 0], b[..., 1, 1]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0, 0] = a00 * b00 + a01 * b10
    out[..., 0, 1] = a00 * b01 + a01 * b11
    out[..., 1, 0] = a10 * b00 + a11 * b10
    out[..., 1, 1] = a10 * b01 + a11 * b11
    return out


def matvec2(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a @ v`` for stacks of 2 x 2 matrices and 2-vectors."""
    out = np.empty(np.broadcast_shapes(a.shape[:-1], v.shape))
    out[..., 0] = a[..., 0, 0] * v[..., 0] + a[..., 0, 1] * v[..., 1]
    out[..., 1] = a[..., 1, 0] * v[..., 0] + a[..., 1, 1] * v[..., 1]
    return out


def quadratic2(v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``v^T a v`` for stacks of 2-vectors and 2 x 2 matrices."""
    v0, v1 = v[..., 0], v[..., 1]
    return a[..., 0, 0] * v0 * v0 + (a[..., 0, 1] + a[..., 1, 0]) * v0 * v1 + a[..., 1, 1] * v1 * v1


def transpose2(a: np.ndarray) -> np.ndarray:
    return np.swapaxes(a, -1, -2)


# -- measurement model: predict_observation, shared with EKF localization ----------


def observation_to_world(poses: np.ndarray, z: np.ndarray) -> np.ndarray:
    """World position of range-bearing observations ``z (..., 2)`` seen from ``poses (..., 3)``."""
    a = poses[..., 2] + z[..., 1]
    return np.stack([poses[..., 0] + z[..., 0] * np.cos(a), poses[..., 1] + z[..., 0] * np.sin(a)], axis=-1)


def points_to_observations(points) -> np.ndarray:
    """Robot-frame points ``(K, 2)`` (x ahead, y left) → ``(K, 2)`` ``[range, bearing]``."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.column_stack([np.hypot(pts[:, 0], pts[:, 1]), np.arctan2(pts[:, 1], pts[:, 0])])


def initial_covariance(poses: np.ndarray, z: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Covariance of a new landmark, ``G R G^T`` with ``G = d landmark / d z`` (..., 2, 2)."""
    a = poses[..., 2] + z[..., 1]
    r = z[..., 0]
    G = np.empty(a.shape + (2, 2))
    G[..., 0, 0] = np.cos(a)
    G[..., 0, 1] = -r * np.sin(a)
    G[..., 1, 0] = np.sin(a)
    G[..., 1, 1] = r * np.cos(a)
    return matmul2(matmul2(G, R), transpose2(G))


@dataclass(frozen=True)
class LandmarkConfig:
    """Settings of the IR landmark filter (thesis §6.2.1).

    Parameters
    ----------
    range_sigma : float
        Standard deviation of a corner's measured range, in. The IR beams
        have σ = 1 in (§3.3.2); a corner fitted from several beams is a
        little worse, so 1.5 by default.
    bearing_sigma : float
        Standard deviation of a corner's bearing, rad (beam spacing 1°
        plus the corner fit: 0.04).
    association : str
        ``thresholds`` (the thesis), ``mahalanobis`` or ``known``.
    match_distance, new_distance : float
        The thesis' two thresholds, in: a match below the first, a new
        landmark beyond the second (``thresholds`` association).
    gate, new_gate : float
        Squared Mahalanobis distances for a match and for a new landmark
        (``mahalanobis`` association; 9.21 is the 99% point of chi²(2)).
    new_log_likelihood : float
        Log-likelihood an observation contributes when the particle's map
        does not explain it (a new or ignored feature); by default the
        log density of a match at the gate's edge to a landmark known
        exactly, ``-gate/2 - log|2 pi R|/2``, so that explaining an
        observation well beats not at all.
    max_range : float
        Landmarks beyond this range are neither used nor expected, in.
    fov : float
        Field of view in which landmarks are expected, rad (centred).
    edge_margin : float
        Landmarks within this angle of the field of view's edge or this
        many inches of ``max_range`` are not expected (corners are hard to
        extract at the edge of a scan), rad / in (the same number is used
        for both: 0.15 rad and 15 in by default, see ``range_margin``).
    range_margin : float
        See ``edge_margin``; inches.
    occlusion_tolerance : float
        A landmark is expected only if the scan's beam toward it reaches at
        least its predicted range minus this, in (otherwise a wall hides it).
    removal_margin : int
        A landmark is removed once it was missed ``removal_margin`` more
        times than it was seen (the thesis' observed vs expected count).
    capacity : int
        Initial landmark slots per particle; the arrays grow as needed.
    """

    range_sigma: float = 1.5
    bearing_sigma: float = 0.04
    association: str = "thresholds"
    match_distance: float = 5.0
    new_distance: float = 8.0
    gate: float = 9.21
    new_gate: float = 25.0
    new_log_likelihood: float | None = None
    max_range: float = 100.0
    fov: float = float(np.pi)
    edge_margin: float = 0.15
    range_margin: float = 15.0
    occlusion_tolerance: float = 4.0
    removal_margin: int = 3
    capacity: int = 16

    def __post_init__(self):
        for name in ("range_sigma", "bearing_sigma", "match_distance", "new_distance", "gate", "new_gate", "max_range", "fov"):
            checks.positive(f"landmarks.{name}", getattr(self, name))
        for name in ("edge_margin", "range_margin", "occlusion_tolerance"):
            checks.non_negative(f"landmarks.{name}", getattr(self, name))
        checks.one_of("landmarks.association", self.association, ASSOCIATIONS)
        if self.new_distance < self.match_distance:
            raise ValueError(f"landmarks.new_distance ({self.new_distance!r}) must be >= match_distance ({self.match_distance!r})")
        if self.new_gate < self.gate:
            raise ValueError(f"landmarks.new_gate ({self.new_gate!r}) must be >= gate ({self.gate!r})")
        if self.new_log_likelihood is not None and (isinstance(self.new_log_likelihood, bool) or not np.isfinite(self.new_log_likelihood)):
            raise ValueError(f"landmarks.new_log_likelihood must be a finite number (a log density), got {self.new_log_likelihood!r}")
        if int(self.removal_margin) < 1:
            raise ValueError(f"landmarks.removal_margin must be >= 1, got {self.removal_margin!r}")
        if int(self.capacity) < 1:
            raise ValueError(f"landmarks.capacity must be >= 1, got {self.capacity!r}")

    @property
    def R(self) -> np.ndarray:
        """Measurement covariance ``diag(range_sigma², bearing_sigma²)``."""
        return np.diag([self.range_sigma**2, self.bearing_sigma**2])

    @property
    def unexplained_log_likelihood(self) -> float:
        """Log density given to an observation no landmark of the particle explains.

        By default, the density of a match at the gate's edge (squared
        Mahalanobis distance ``gate``) to a landmark known exactly (S = R):
        ``-gate/2 - log|2 pi R|/2``, so that a good match beats no match.
        """
        if self.new_log_likelihood is not None:
            return float(self.new_log_likelihood)
        return float(-0.5 * self.gate - 0.5 * np.log((2.0 * np.pi) ** 2 * np.linalg.det(self.R)))


@dataclass
class Observation:
    """What one step of the landmark filter found, per particle.

    Attributes
    ----------
    log_likelihood : (P,) array
        Log weight of each particle (sum over the step's observations).
    matched : (P,) int array
        Observations matched to a landmark of the particle's map.
    new : (P,) int array
        Observations that became new landmarks.
    expected : (P,) int array
        Landmarks the particle expected to see this step.
    missed : (P,) int array
        Expected landmarks no observation matched.
    removed : (P,) int array
        Landmarks dropped by the observed-vs-missed count.
    """

    log_likelihood: np.ndarray
    matched: np.ndarray
    new: np.ndarray
    expected: np.ndarray
    missed: np.ndarray
    removed: np.ndarray


class LandmarkMaps:
    """Every particle's landmark map, as padded arrays with a validity mask.

    Parameters
    ----------
    particles : int
        Number of particles ``P`` (>= 1).
    config : LandmarkConfig
    """

    def __init__(self, particles: int, config: LandmarkConfig | None = None):
        if isinstance(particles, bool) or not isinstance(particles, (int, np.integer)) or particles < 1:
            raise ValueError(f"LandmarkMaps needs at least 1 particle, got {particles!r}")
        self.config = config or LandmarkConfig()
        P, L = int(particles), int(self.config.capacity)
        self.mean = np.zeros((P, L, 2))
        self.cov = np.tile(np.eye(2), (P, L, 1, 1))
        self.valid = np.zeros((P, L), dtype=bool)
        self.seen = np.zeros((P, L), dtype=np.int32)
        self.missed = np.zeros((P, L), dtype=np.int32)

    # -- bookkeeping ---------------------------------------------------------
    @property
    def particles(self) -> int:
        return self.mean.shape[0]

    @property
    def capacity(self) -> int:
        return self.mean.shape[1]

    def counts(self) -> np.ndarray:
        """Number of landmarks in each particle's map, ``(P,)``."""
        return self.valid.sum(axis=1)

    def resample(self, index) -> None:
        """Keep particles ``index`` (``(P',)`` ints): every array is copied by fancy indexing.

        Fancy indexing always makes new arrays, so two particles that were
        drawn from the same parent own separate copies of its map.
        """
        index = np.asarray(index, dtype=np.intp)
        if index.ndim != 1 or index.size == 0 or index.min() < 0 or index.max() >= self.particles:
            raise ValueError(f"resample index must be a non-empty 1-D array of particle numbers in [0, {self.particles}), got shape {index.shape}")
        self.mean = self.mean[index]
        self.cov = self.cov[index]
        self.valid = self.valid[index]
        self.seen = self.seen[index]
        self.missed = self.missed[index]

    def copy_map(self, source: int, targets=None) -> None:
        """Give particles ``targets`` (default: all) a copy of particle ``source``'s map."""
        targets = np.arange(self.particles) if targets is None else np.asarray(targets, dtype=np.intp)
        for name in ("mean", "cov", "valid", "seen", "missed"):
            arr = getattr(self, name)
            arr[targets] = arr[source]

    def landmarks(self, particle: int) -> np.ndarray:
        """The ``(n, 2)`` landmark means of one particle (for plots)."""
        return self.mean[particle][self.valid[particle]].copy()

    def _grow(self, needed: int) -> None:
        P, L = self.valid.shape
        new_l = max(2 * L, L + needed)
        pad = new_l - L
        self.mean = np.concatenate([self.mean, np.zeros((P, pad, 2))], axis=1)
        self.cov = np.concatenate([self.cov, np.tile(np.eye(2), (P, pad, 1, 1))], axis=1)
        self.valid = np.concatenate([self.valid, np.zeros((P, pad), dtype=bool)], axis=1)
        self.seen = np.concatenate([self.seen, np.zeros((P, pad), dtype=np.int32)], axis=1)
        self.missed = np.concatenate([self.missed, np.zeros((P, pad), dtype=np.int32)], axis=1)

    # -- one step -----------------------------------------------------------
    def associate(self, poses: np.ndarray, z: np.ndarray, ids=None):
        """Data association for every particle at once.

        Parameters
        ----------
        poses : (P, 3) array
        z : (K, 2) array
            ``[range, bearing]`` observations.
        ids : (K,) int array, optional
            Known landmark indices (``association="known"``).

        Returns
        -------
        match : (P, K) int array
            The landmark slot each observation updates, or -1.
        new : (P, K) bool array
            Observations that start a new landmark.
        """
        cfg = self.config
        P, K = poses.shape[0], z.shape[0]
        if cfg.association == "known":
            if ids is None:
                raise ValueError("association 'known' needs the landmark ids of the observations")
            ids = np.asarray(ids, dtype=np.intp)
            if ids.shape != (K,) or (K and ids.min() < 0):
                raise ValueError(f"ids must be {K} landmark indices >= 0, got {ids!r}")
            if K and ids.max() >= self.capacity:
                self._grow(int(ids.max()) + 1 - self.capacity)
            idx = np.broadcast_to(ids, (P, K))
            known = np.take_along_axis(self.valid, idx, axis=1)
            return np.where(known, idx, -1), ~known
        L = self.capacity
        if not self.valid.any():
            return np.full((P, K), -1), np.ones((P, K), dtype=bool)
        if cfg.association == "thresholds":
            obs_w = observation_to_world(poses[:, None, :], z[None, :, :])  # (P, K, 2)
            diff = obs_w[:, :, None, :] - self.mean[:, None, :, :]  # (P, K, L, 2)
            cost = np.hypot(diff[..., 0], diff[..., 1])
            match_lim, new_lim = cfg.match_distance, cfg.new_distance
        else:
            z_hat, H = predict_observation(poses[:, None, :], self.mean)  # (P, L, 2), (P, L, 2, 2)
            S = matmul2(matmul2(H, self.cov), transpose2(H)) + cfg.R
            Si = inv2(S)
            nu = z[None, :, None, :] - z_hat[:, None, :, :]  # (P, K, L, 2)
            nu[..., 1] = wrap_angle(nu[..., 1])
            cost = quadratic2(nu, Si[:, None, :, :, :])
            match_lim, new_lim = cfg.gate, cfg.new_gate
        cost = np.where(self.valid[:, None, :], cost, np.inf)
        choice = cost.argmin(axis=2)  # (P, K)
        best = np.take_along_axis(cost, choice[..., None], axis=2)[..., 0]
        want = best < match_lim
        # one observation per landmark: of those that chose the same slot, the closest wins
        claims = np.where(want[..., None] & (choice[..., None] == np.arange(L)), best[..., None], np.inf)  # (P, K, L)
        winner = claims.argmin(axis=1)  # (P, L)
        keep = want & (np.take_along_axis(winner, choice, axis=1) == np.arange(K)[None, :])
        match = np.where(keep, choice, -1)
        new = best > new_lim
        return match, new

    def expected_visible(self, poses: np.ndarray, scan=None) -> np.ndarray:
        """Which landmarks each particle expects the scanner to see, ``(P, L)`` bool.

        A landmark is expected inside the field of view (less ``edge_margin``),
        within ``max_range`` (less ``range_margin``), and, when the scan is
        given, not hidden: the beam nearest its bearing reaches at least its
        predicted range minus ``occlusion_tolerance``.
        """
        cfg = self.config
        z_hat, _ = predict_observation(poses[:, None, :], self.mean)
        r, b = z_hat[..., 0], z_hat[..., 1]
        ok = self.valid & (r < cfg.max_range - cfg.range_margin) & (np.abs(b) < cfg.fov / 2 - cfg.edge_margin)
        if scan is not None and len(scan.angles):
            order = np.argsort(scan.angles)
            angles = scan.angles[order]
            pos = np.clip(np.searchsorted(angles, b), 1, len(angles) - 1)
            nearer = np.where(np.abs(angles[pos - 1] - b) < np.abs(angles[pos] - b), pos - 1, pos)
            beam = scan.ranges[order][nearer]
            ok &= beam >= r - cfg.occlusion_tolerance
        return ok

    def observe(self, poses, z, scan=None, ids=None, update: bool = True) -> Observation:
        """Weight every particle by the observations, then update its map (thesis Alg. 2).

        For each particle: associate; the weight is the product over the
        observations of the Gaussian innovation likelihood
        ``exp(-0.5 nu^T S^-1 nu)`` under the *previous* landmark estimate
        (Alg. 2 line 9), with ``exp(new_log_likelihood)`` for an observation
        the map does not explain; matched landmarks get the EKF update
        (line 8); new ones are initialized with ``G R G^T`` (line 6);
        unobserved landmarks stay as they are (line 11), except that a
        landmark expected but not seen counts a miss and is removed when its
        misses exceed its sightings by ``removal_margin``.

        Parameters
        ----------
        poses : (P, 3) array
            Particle poses after the prediction.
        z : (K, 2) array
            ``[range, bearing]`` of the observed landmarks (K may be 0).
        scan : RangeScan, optional
            The scan the observations came from (for the occlusion test).
        ids : (K,) int array, optional
            Known correspondences.
        update : bool
            Apply the map update (False: only compute the weights).

        Returns
        -------
        Observation
        """
        cfg = self.config
        poses = np.asarray(poses, dtype=float)
        z = np.asarray(z, dtype=float).reshape(-1, 2)
        P = self.particles
        if poses.shape != (P, 3):
            raise ValueError(f"poses must be ({P}, 3), got {poses.shape}")
        if not np.all(np.isfinite(z)):
            raise ValueError("landmark observations contain NaN or inf ranges/bearings")
        z = z[z[:, 0] <= cfg.max_range] if ids is None else z
        K = z.shape[0]
        expected = self.expected_visible(poses, scan)
        zero = np.zeros(P, dtype=int)
        if K == 0:
            if update:
                self.missed += expected
                removed = self._remove()
            else:
                removed = zero
            n_exp = expected.sum(axis=1)
            return Observation(np.zeros(P), zero, zero, n_exp, n_exp, removed)
        match, new = self.associate(poses, z, ids)
        matched = match >= 0
        slot = np.where(matched, match, 0)
        mu = np.take_along_axis(self.mean, slot[..., None], axis=1)  # (P, K, 2)
        sig = self.cov[np.arange(P)[:, None], slot]  # (P, K, 2, 2)
        z_hat, H = predict_observation(poses[:, None, :], mu)
        S = matmul2(matmul2(H, sig), transpose2(H)) + cfg.R
        Si = inv2(S)
        nu = z[None, :, :] - z_hat
        nu[..., 1] = wrap_angle(nu[..., 1])
        d2 = quadratic2(nu, Si)
        # the full Gaussian density N(nu; 0, S): S = H Sigma H^T + R differs per
        # particle, so its normaliser |2 pi S|^(-1/2) is not a common factor
        # (FastSLAM 1.0, Montemerlo et al. 2002; Probabilistic Robotics, Table 13.1)
        log_norm = -0.5 * np.log((2.0 * np.pi) ** 2 * det2(S))
        ll = np.where(matched, log_norm - 0.5 * d2, cfg.unexplained_log_likelihood).sum(axis=1)
        # a slot is "seen" this step if an observation matched it
        seen_now = np.zeros_like(self.valid)
        pp, kk = np.nonzero(matched)
        seen_now[pp, match[pp, kk]] = True
        missed_now = expected & ~seen_now
        out = Observation(ll, matched.sum(axis=1), np.zeros(P, dtype=int), expected.sum(axis=1), missed_now.sum(axis=1), zero)
        if not update:
            out.new = new.sum(axis=1)
            return out
        # EKF update of the matched landmarks (Alg. 2 line 8), batched
        if pp.size:
            Hm, Sm, sm, num = H[pp, kk], Si[pp, kk], sig[pp, kk], nu[pp, kk]
            gain = matmul2(matmul2(sm, transpose2(Hm)), Sm)  # (M, 2, 2)
            ll_ = match[pp, kk]
            self.mean[pp, ll_] = mu[pp, kk] + matvec2(gain, num)
            ikh = np.eye(2) - matmul2(gain, Hm)
            new_cov = matmul2(ikh, sm)
            self.cov[pp, ll_] = 0.5 * (new_cov + transpose2(new_cov))
        self.seen += seen_now
        self.missed += missed_now
        removed = self._remove()
        # new landmarks (Alg. 2 line 6)
        n_new = self._add(poses, z, new, ids)
        out.new = n_new
        out.removed = removed
        return out

    def _remove(self) -> np.ndarray:
        drop = self.valid & (self.missed >= self.seen + int(self.config.removal_margin))
        self.valid &= ~drop
        return drop.sum(axis=1)

    def _add(self, poses, z, new, ids) -> np.ndarray:
        P, K = new.shape
        if not new.any():
            return np.zeros(P, dtype=int)
        if ids is not None:
            pp, kk = np.nonzero(new)
            slots = np.asarray(ids, dtype=np.intp)[kk]
        else:
            need = int(new.sum(axis=1).max())
            free = int((~self.valid).sum(axis=1).min())
            if need > free:
                self._grow(need - free)
            rank = np.cumsum(new, axis=1) - 1  # (P, K): which free slot each new obs takes
            free_order = np.argsort(self.valid, axis=1, kind="stable")  # free slots first, ascending
            pp, kk = np.nonzero(new)
            slots = free_order[pp, rank[pp, kk]]
        self.mean[pp, slots] = observation_to_world(poses[pp], z[kk])
        self.cov[pp, slots] = initial_covariance(poses[pp], z[kk], self.config.R)
        self.valid[pp, slots] = True
        self.seen[pp, slots] = 1
        self.missed[pp, slots] = 0
        return new.sum(axis=1)
