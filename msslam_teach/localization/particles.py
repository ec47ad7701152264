"""Particles, their weights, and resampling (thesis §5.2.2, §6.1.2, eq. 5.4).

A particle set is a *structure of arrays*: one NumPy array per state
variable (``x``, ``y``, ``theta``) and one for the log-weight, never a Python
object per particle. Weights live in the log domain throughout, so 10⁵
particles whose likelihoods are all far below the smallest double still
normalise to sensible weights (the largest log-weight is subtracted before
exponentiating).

Resamplers all have the signature ``(weights, rng, n=None) -> indices``:
they take (not necessarily normalised) non-negative weights and return the
indices of the particles to copy. Each is O(N) or O(N log N) through
``numpy.searchsorted``; none loops in Python over particles.

Book chapter *Particle filters*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import logsumexp

from msslam_teach import checks
from msslam_teach.world.geometry import wrap_angle

# ---------------------------------------------------------------------------
# the particle set
# ---------------------------------------------------------------------------


class ParticleSet:
    """Poses and log-weights of ``P`` particles as parallel arrays.

    Parameters
    ----------
    x, y : (P,) arrays
        Positions, inches.
    theta : (P,) array
        Headings, radians (counter-clockwise from +x), wrapped to [-pi, pi).
    log_w : (P,) array, optional
        Log-weights (natural log, unnormalised); zeros (equal weights) by
        default. ``-inf`` is a particle of weight zero; NaN is rejected.

    Notes
    -----
    Thesis §5.2.2: "each particle contains a unique state {x, y, θ, w}". Here
    the state of all particles is held column-wise so every filter step is a
    handful of array expressions.
    """

    __slots__ = ("x", "y", "theta", "log_w")

    def __init__(self, x, y, theta, log_w=None):
        x = np.array(x, dtype=float).ravel()
        y = np.array(y, dtype=float).ravel()
        theta = np.array(theta, dtype=float).ravel()
        if x.size == 0:
            raise ValueError("a particle set needs at least 1 particle, got 0")
        if y.shape != x.shape or theta.shape != x.shape:
            raise ValueError(f"x, y and theta must have one length, got {x.size}, {y.size}, {theta.size}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and np.all(np.isfinite(theta))):
            raise ValueError("particle poses must be finite numbers (no NaN or inf in x, y, theta)")
        if log_w is None:
            log_w = np.zeros_like(x)
        else:
            log_w = np.array(log_w, dtype=float).ravel()
            if log_w.shape != x.shape:
                raise ValueError(f"log_w must have one entry per particle ({x.size}), got {log_w.size}")
            if np.any(np.isnan(log_w)) or np.any(log_w == np.inf):
                raise ValueError("log_w must not contain NaN or +inf")
        self.x = x
        self.y = y
        self.theta = wrap_angle(theta)
        self.log_w = log_w

    # -- constructors ------------------------------------------------------
    @classmethod
    def from_poses(cls, poses, log_w=None) -> ParticleSet:
        """A set from a ``(P, 3)`` array of ``[x, y, theta]`` rows."""
        poses = np.asarray(poses, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 3:
            raise ValueError(f"poses must be a (P, 3) array of [x, y, theta], got shape {poses.shape}")
        return cls(poses[:, 0], poses[:, 1], poses[:, 2], log_w)

    @classmethod
    def around(cls, pose, n: int, rng: np.random.Generator, sigma_xy: float = 0.0, sigma_theta: float = 0.0) -> ParticleSet:
        """``n`` particles at ``pose`` with Gaussian spread (a known start).

        Parameters
        ----------
        pose : (3,) array
            ``[x, y, theta]``.
        n : int
            Number of particles, >= 1.
        rng : numpy.random.Generator
        sigma_xy, sigma_theta : float
            Standard deviation of the spread, inches and radians (>= 0).
        """
        n = check_count(n)
        checks.non_negative("sigma_xy", sigma_xy)
        checks.non_negative("sigma_theta", sigma_theta)
        pose = np.asarray(pose, dtype=float)
        if pose.shape != (3,):
            raise ValueError(f"pose must be [x, y, theta], got shape {pose.shape}")
        return cls(
            pose[0] + sigma_xy * rng.standard_normal(n),
            pose[1] + sigma_xy * rng.standard_normal(n),
            pose[2] + sigma_theta * rng.standard_normal(n),
        )

    # -- views -------------------------------------------------------------
    def __len__(self) -> int:
        return self.x.size

    @property
    def n(self) -> int:
        """Number of particles ``P``."""
        return self.x.size

    @property
    def poses(self) -> np.ndarray:
        """A ``(P, 3)`` array ``[x, y, theta]`` (a new array)."""
        out = np.empty((self.x.size, 3))  # cheaper than column_stack for a few hundred particles
        out[:, 0], out[:, 1], out[:, 2] = self.x, self.y, self.theta
        return out

    @property
    def xy(self) -> np.ndarray:
        """A ``(P, 2)`` array of positions (a new array)."""
        out = np.empty((self.x.size, 2))
        out[:, 0], out[:, 1] = self.x, self.y
        return out

    def weights(self) -> np.ndarray:
        """Normalised weights, ``(P,)``, summing to 1 (see :func:`normalized_weights`)."""
        return normalized_weights(self.log_w)

    def effective_sample_size(self) -> float:
        """Kish's effective sample size ``1 / Σ w²`` of the normalised weights."""
        return effective_sample_size(self.weights())

    @classmethod
    def _trusted(cls, x, y, theta, log_w) -> ParticleSet:
        """Wrap arrays already known to be valid (no checks: the hot path)."""
        out = cls.__new__(cls)
        out.x, out.y, out.theta, out.log_w = x, y, theta, log_w
        return out

    def copy(self) -> ParticleSet:
        return ParticleSet._trusted(self.x.copy(), self.y.copy(), self.theta.copy(), self.log_w.copy())

    def take(self, indices) -> ParticleSet:
        """The particles at ``indices`` (fancy indexing, so every copy is its own
        array element) with equal weights: the outcome of resampling."""
        idx = np.asarray(indices, dtype=np.intp)
        if idx.size == 0:
            raise ValueError("take needs at least 1 index, got 0")
        return ParticleSet._trusted(self.x[idx], self.y[idx], self.theta[idx], np.zeros(idx.size))

    def replace(self, mask, poses) -> None:
        """Overwrite the particles where ``mask`` is true with ``poses`` (``(k, 3)``),
        giving them the mean weight of the set (used for particle injection)."""
        mask = np.asarray(mask, dtype=bool)
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        if mask.shape != self.x.shape or poses.shape[0] != int(mask.sum()):
            raise ValueError(f"replace needs a (P,) mask and one pose per true entry; got mask {mask.shape}, {poses.shape[0]} poses")
        finite = np.isfinite(self.log_w)
        level = float(logsumexp(self.log_w[finite]) - np.log(self.n)) if finite.any() else 0.0
        self.x[mask] = poses[:, 0]
        self.y[mask] = poses[:, 1]
        self.theta[mask] = wrap_angle(poses[:, 2])
        self.log_w[mask] = level

    def __repr__(self) -> str:
        return f"ParticleSet(n={self.n}, ess={self.effective_sample_size():.1f})"


def check_count(n) -> int:
    """``n`` as an int >= 1, or a ValueError naming it."""
    return checks.whole("number of particles", n, low=1)


# ---------------------------------------------------------------------------
# weights
# ---------------------------------------------------------------------------


def normalized_weights(log_w) -> np.ndarray:
    """Normalised weights from log-weights, safe against underflow.

    Parameters
    ----------
    log_w : (P,) array
        Unnormalised natural-log weights; ``-inf`` means weight zero.

    Returns
    -------
    (P,) ndarray
        Non-negative weights summing to 1. If every weight is zero (all
        ``-inf``) the documented fallback is uniform weights: the filter has
        learned nothing that ranks the particles.

    Raises
    ------
    ValueError
        If ``log_w`` is empty or contains NaN or +inf.
    """
    log_w = np.asarray(log_w, dtype=float)
    if log_w.size == 0:
        raise ValueError("log-weights must not be empty")
    top = log_w.max()  # NaN if any is NaN, +inf if any is +inf: one check for both
    if not top < np.inf:
        raise ValueError("log-weights must not contain NaN or +inf")
    if top == -np.inf:
        return np.full(log_w.size, 1.0 / log_w.size)
    w = np.exp(log_w) if top == 0.0 else np.exp(log_w - top)  # x - 0 is x: the filter keeps its top at 0
    w /= w.sum()
    return w


_DOT_MAX = 4096
"""Longest vectors :func:`weighted_sum` hands to BLAS (``numpy.dot``)."""


def weighted_sum(weights, values) -> float:
    """``Σ w_i v_i``, in one thread.

    ``numpy.dot`` is the cheapest call for short vectors (about a third of
    ``einsum``'s cost at 100 particles, where the call overhead is all there
    is), but BLAS splits long vectors over threads, which on a busy machine
    with few cores can cost a hundred times more than the sum itself (a
    10⁵-particle ``dot`` measured 20 µs at best and 15 ms at worst).
    Vectors longer than :data:`_DOT_MAX` therefore go to ``einsum``, which
    stays in one thread.
    """
    if len(weights) <= _DOT_MAX:
        return float(np.dot(weights, values))
    return float(np.einsum("i,i->", weights, values))


def effective_sample_size(weights) -> float:
    """Kish's effective sample size ``(Σ w)² / Σ w²`` (= ``1 / Σ w²`` if normalised).

    It is ``P`` for equal weights and 1 when one particle carries all the
    weight; resampling when it drops below a fraction of ``P`` is the usual
    dynamic interval (thesis §6.1.2, "dynamic interval").
    """
    w = _check_weights(weights)
    s = w.sum()
    return float(s * s / weighted_sum(w, w))


def _check_weights(weights) -> np.ndarray:
    w = np.asarray(weights, dtype=float)
    if w.ndim != 1 or w.size == 0:
        raise ValueError(f"weights must be a non-empty 1-D array, got shape {w.shape}")
    if w.min() >= 0 and 0 < w.sum() < np.inf:  # the usual case, in two reductions (NaN fails them)
        return w
    if not np.all(np.isfinite(w)):
        raise ValueError("weights must be finite (no NaN or inf); use log-weights and normalized_weights for tiny likelihoods")
    if np.any(w < 0):
        raise ValueError(f"weights must be >= 0, got minimum {w.min()!r}")
    if not w.sum() > 0:
        raise ValueError("weights sum to 0: at least one particle needs a positive weight")
    return w


def _cdf(w: np.ndarray) -> np.ndarray:
    cdf = np.cumsum(w)
    cdf /= cdf[-1]
    cdf[-1] = 1.0  # guard the last bin against round-off
    return cdf


def _count(n, size) -> int:
    if n is None:
        return size
    return checks.whole("resample count n", n, low=1)


def _lookup(cdf: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Index ``i`` with ``cdf[i-1] <= u < cdf[i]`` for each ``u`` in [0, 1)."""
    return np.minimum(np.searchsorted(cdf, u, side="right"), cdf.size - 1)


# ---------------------------------------------------------------------------
# resamplers: (weights, rng, n=None) -> indices
# ---------------------------------------------------------------------------


def multinomial_resample(weights, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """Draw ``n`` indices independently with probability proportional to ``weights``.

    The textbook resampler ("selecting new particles proportional to their
    weight", thesis §6.1.2): ``n`` uniform numbers looked up in the
    cumulative weights, O(N + n log N).

    Parameters
    ----------
    weights : (N,) array
        Non-negative weights, not necessarily normalised.
    rng : numpy.random.Generator
    n : int, optional
        How many to draw (default ``N``).

    Returns
    -------
    (n,) ndarray of int
    """
    w = _check_weights(weights)
    n = _count(n, w.size)
    return _lookup(_cdf(w), rng.random(n))


def stratified_resample(weights, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """One uniform draw in each of ``n`` equal strata of [0, 1).

    ``u_k = (k + U_k) / n`` with independent ``U_k``: lower variance than
    multinomial, still unbiased (expected copies ``n w_i``).
    """
    w = _check_weights(weights)
    n = _count(n, w.size)
    u = (np.arange(n) + rng.random(n)) / n
    return _lookup(_cdf(w), u)


def systematic_resample(weights, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """One uniform offset shared by ``n`` evenly spaced pointers.

    ``u_k = (k + U) / n`` with a single ``U``: every particle gets
    ``floor(n w_i)`` or ``ceil(n w_i)`` copies, the lowest-variance of the four.
    """
    w = _check_weights(weights)
    n = _count(n, w.size)
    u = (np.arange(n) + rng.random()) / n
    return _lookup(_cdf(w), u)


def residual_resample(weights, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """Deterministic ``floor(n w_i)`` copies, the rest drawn from the residuals.

    With normalised weights ``w``, particle ``i`` first gets
    ``c_i = floor(n w_i)`` copies for certain; the remaining
    ``R = n - Σ c_i`` indices are drawn multinomially with probabilities
    proportional to the residuals ``n w_i - c_i``. (A common mistake draws
    the remainder from the original weights, which over-copies the heavy
    particles; the test suite checks the expected counts.)

    Returns
    -------
    (n,) ndarray of int
        The deterministic copies first (in particle order), then the drawn ones.
    """
    w = _check_weights(weights)
    n = _count(n, w.size)
    scaled = n * (w / w.sum())
    copies = np.floor(scaled).astype(np.intp)
    fixed = np.repeat(np.arange(w.size), copies)
    rest = n - fixed.size
    if rest <= 0:
        return fixed[:n]
    residual = np.maximum(scaled - copies, 0.0)
    drawn = _lookup(_cdf(residual), rng.random(rest))
    return np.concatenate([fixed, drawn])


RESAMPLERS = {
    "multinomial": multinomial_resample,
    "stratified": stratified_resample,
    "systematic": systematic_resample,
    "residual": residual_resample,
}
"""Resamplers by name (the ``--resample`` choices)."""


def get_resampler(name: str):
    """The resampler called ``name``; ValueError listing the choices otherwise."""
    if name not in RESAMPLERS:
        raise ValueError(f"unknown resampler {name!r}; expected one of {', '.join(RESAMPLERS)}")
    return RESAMPLERS[name]


# ---------------------------------------------------------------------------
# when to resample, and the weight filter between resamplings
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ResamplingPolicy:
    """When to resample (thesis §6.1.2: each step, fixed interval, or dynamic).

    Parameters
    ----------
    mode : str
        ``"every"`` (each step, the thesis default), ``"interval"`` (every
        ``interval`` steps) or ``"ess"`` (when the effective sample size
        falls below ``ess_fraction * P``).
    interval : int
        Steps between resamplings in ``"interval"`` mode, >= 1.
    ess_fraction : float
        Threshold of ``"ess"`` mode, in (0, 1].
    memory : float
        Weight-filter memory ``a`` in (0, 1] between resamplings:
        ``log w_t = a log w_{t-1} + log P(z_t | X_t)``. ``a = 1`` is thesis
        eq. 5.4 exactly (the product of the likelihoods since the last
        resampling); ``a < 1`` is the "simple IIR low-pass filter" the thesis
        mentions, which forgets old evidence geometrically.
    """

    mode: str = "every"
    interval: int = 1
    ess_fraction: float = 0.5
    memory: float = 1.0

    def __post_init__(self):
        checks.one_of("resampling mode", self.mode, ("every", "interval", "ess"))
        checks.whole("resampling interval", self.interval, low=1, unit="steps")
        checks.fraction("ess_fraction", self.ess_fraction, high_open=False)
        checks.fraction("weight-filter memory", self.memory, high_open=False)

    def should_resample(self, step: int, particles: ParticleSet) -> bool:
        """Whether to resample after step number ``step`` (counted from 1)."""
        if self.mode == "every":
            return True
        if self.mode == "interval":
            return step % self.interval == 0
        return particles.effective_sample_size() < self.ess_fraction * particles.n


def filter_weights(log_w_prev, log_likelihood, resampled: bool, memory: float = 1.0) -> np.ndarray:
    """The weight update filter of thesis eq. 5.4, in the log domain.

    ``w_t = 1`` right after a resampling, else ``w_t = P(z_t | X_t) w_{t-1}``;
    here ``log w_t = 0`` or ``memory * log w_{t-1} + log P(z_t | X_t)``.

    Parameters
    ----------
    log_w_prev : (P,) array
        Log-weights before this step.
    log_likelihood : (P,) array
        ``log P(z_t | X_t)`` per particle; NaN means "no evidence" and leaves
        the weight as it was (all NaN → weights unchanged).
    resampled : bool
        Whether the particles were resampled since ``log_w_prev``.
    memory : float
        See :class:`ResamplingPolicy`.

    Returns
    -------
    (P,) ndarray
        The new log-weights (shifted so the largest is 0, to stay in range).
    """
    prev = np.asarray(log_w_prev, dtype=float)
    if resampled:
        prev = np.zeros(prev.shape)
    elif memory != 1.0:
        prev = memory * prev
    ll = np.asarray(log_likelihood, dtype=float)
    if ll.shape != prev.shape:
        raise ValueError(f"log_likelihood has shape {ll.shape}, expected {prev.shape}")
    out = prev + ll
    top = out.max()
    if top != top:  # NaN: some particle has no evidence and keeps its weight
        out = prev + np.where(np.isnan(ll), 0.0, ll)
        top = out.max()
    if math.isfinite(top):
        out -= top
    return out


__all__ = [
    "ParticleSet",
    "check_count",
    "normalized_weights",
    "effective_sample_size",
    "weighted_sum",
    "multinomial_resample",
    "stratified_resample",
    "systematic_resample",
    "residual_resample",
    "RESAMPLERS",
    "get_resampler",
    "ResamplingPolicy",
    "filter_weights",
]
