"""Numbers and figures for the derivations of chapter *Particle filters*.

The chapter derives importance sampling, the effective sample size,
Augmented MCL and KLD-sampling; the functions here let its cells check each
result on the chapter's own runs:

* :func:`run_with_weights` runs the localization filter over the route and
  keeps, for every step, the importance weights *before* resampling (the
  filter itself resamples inside ``step`` and keeps only their effective
  sample size), the cloud after the step and the cloud's likelihood of the
  step's readings (Augmented MCL's ``w_avg``);
* :func:`augmented_mcl` is the ``w_slow`` / ``w_fast`` recursion of
  *Probabilistic Robotics* Table 8.3 on a sequence of ``w_avg``;
* :func:`kld_bound`, :func:`occupied_bins` and :func:`kld_sample_size`
  are Fox's bound on the number of particles (KLD-sampling) and the way
  KLD-sampling uses it while it draws;
* :func:`copy_counts` and :func:`systematic_variance` measure and compute the
  spread of the resamplers' copy counts;
* :func:`steps_to_underflow` is how many steps a product of likelihoods
  survives in double precision.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import norm

from msslam_teach import seeds
from msslam_teach.io.types import SENSORS, Control
from msslam_teach.localization.particles import RESAMPLERS, effective_sample_size, filter_weights, normalized_weights
from msslam_teach.localization.pf import make_pf
from msslam_teach.sim.robot import Simulator
from msslam_teach.simconfig import SimConfig
from msslam_teach.world.builtin import load_map

POSITION_SENSORS = ("ir", "joist", "light")
"""The sensors whose readings say where the robot is (the kidnap detector's)."""


def run_with_weights(seed: int = 3, sensors=SENSORS, particles: int = 100, kidnap=None, map="default", **options) -> dict:
    """Run the particle filter over the route, keeping each step's importance weights.

    The filter and the simulator are built as ``pf_panels.cloud_history``
    builds them, so seed ``k`` here is the chapter's seed ``k``.

    Returns
    -------
    dict
        ``weights``: list of ``(N,)`` normalised weights per step, taken
        before resampling; ``ess``: ``(T,)`` the filter's own effective
        sample size per step; ``w_avg``: ``(T,)`` the cloud's likelihood of
        the step's readings of :data:`POSITION_SENSORS` (the prior-weighted
        mean of the product of their likelihoods, NaN if none spoke);
        ``clouds``: list of ``(N, 3)`` poses after each step; ``truth``
        ``(T, 3)``; ``alarms``: the filter's kidnap alarms; ``pf``: the filter.
    """
    world = load_map(map)
    sim = Simulator(world, SimConfig(sensors=tuple(sensors) + tuple(s for s in ("gyro", "encoder") if s not in sensors), kidnap=kidnap), seed=seed)
    rng = seeds.stream(seed, "method")
    pf = make_pf(world, world.start, tuple(sensors), rng, particles=particles, **options)
    weights, ess, w_avg, clouds, truth = [], [], [], [], []
    for turn, drive in sim.planned_controls():
        control = Control(sim.turn(turn), sim.drive(drive), turn, drive)
        scan = sim.scan()
        log_prior = pf.particles.log_w.copy()
        prior = normalized_weights(log_prior)
        pf.step(control, scan)
        per = pf.last["likelihoods"]
        log_lik = pf._log_likelihood(per)  # the filter's own fusion of the sensors
        log_w = filter_weights(log_prior, log_lik, resampled=False, memory=pf.config.resampling.memory)
        weights.append(normalized_weights(log_w))
        ess.append(pf.last["ess"])
        spoke = [np.where(np.isnan(per[s]), 1.0, per[s]) for s in POSITION_SENSORS if s in per and not np.all(np.isnan(per[s]))]
        w_avg.append(float(np.dot(prior, np.prod(spoke, axis=0))) if spoke else float("nan"))
        clouds.append(pf.particles.poses)
        truth.append(sim.true_pose())
    return {
        "weights": weights,
        "ess": np.asarray(ess),
        "w_avg": np.asarray(w_avg),
        "clouds": clouds,
        "truth": np.asarray(truth),
        "alarms": list(pf.kidnap_alarms),
        "pf": pf,
    }


def ess_of(weights) -> float:
    """``1 / Σ w²`` of the normalised ``weights`` (the chapter's eq.)."""
    w = np.asarray(weights, dtype=float)
    w = w / w.sum()
    return float(1.0 / np.sum(w * w))


def augmented_mcl(w_avg, alpha_slow: float = 0.05, alpha_fast: float = 0.5) -> dict:
    """The ``w_slow`` / ``w_fast`` averages of Augmented MCL (*Probabilistic Robotics* Table 8.3).

    ``w_slow += alpha_slow (w_avg - w_slow)``, ``w_fast += alpha_fast (w_avg -
    w_fast)``, both started at the first ``w_avg``; the probability of
    replacing a particle by a random one is ``max(0, 1 - w_fast / w_slow)``.
    NaN entries (no reading) leave both averages as they are.

    Returns
    -------
    dict of (T,) arrays: ``slow``, ``fast``, ``inject``.
    """
    if not 0 <= alpha_slow < alpha_fast <= 1:
        raise ValueError(f"Augmented MCL needs 0 <= alpha_slow < alpha_fast <= 1, got {alpha_slow!r} and {alpha_fast!r}")
    w_avg = np.asarray(w_avg, dtype=float)
    slow = np.empty(w_avg.size)
    fast = np.empty(w_avg.size)
    s = f = None
    for t, w in enumerate(w_avg):  # one number per step: a recursion over time, not over particles
        if np.isfinite(w):
            s = w if s is None else s + alpha_slow * (w - s)
            f = w if f is None else f + alpha_fast * (w - f)
        slow[t] = np.nan if s is None else s
        fast[t] = np.nan if f is None else f
    with np.errstate(divide="ignore", invalid="ignore"):
        inject = np.maximum(0.0, 1.0 - fast / slow)
    return {"slow": slow, "fast": fast, "inject": np.where(np.isfinite(inject), inject, 0.0)}


def kld_bound(k, epsilon: float = 0.05, delta: float = 0.01):
    """Fox's bound on the number of particles for ``k`` occupied bins.

    With ``n`` samples of a distribution over ``k`` bins, the Kullback-Leibler
    divergence between their histogram and the true bin probabilities is below
    ``epsilon`` with probability ``1 - delta`` once

    ``n >= (k - 1) / (2 epsilon) * (1 - 2 / (9 (k - 1)) + sqrt(2 / (9 (k - 1))) z)^3``

    (``z`` the upper ``1 - delta`` quantile of the standard normal; the
    Wilson-Hilferty approximation of the chi-square quantile with ``k - 1``
    degrees of freedom, over ``2 epsilon``). One bin needs one particle.
    """
    if not (0 < epsilon and 0 < delta < 1):
        raise ValueError(f"KLD bound needs epsilon > 0 and delta in (0, 1), got {epsilon!r} and {delta!r}")
    k = np.asarray(k, dtype=float)
    z = norm.ppf(1.0 - delta)
    km1 = np.maximum(k - 1.0, 1e-12)
    a = 2.0 / (9.0 * km1)
    n = km1 / (2.0 * epsilon) * (1.0 - a + np.sqrt(a) * z) ** 3
    return np.where(k <= 1, 1.0, n)


def bin_keys(poses, cell: float = 5.0, heading_bin: float = math.radians(10.0)) -> np.ndarray:
    """One integer per pose naming its bin (``cell`` inches by ``cell`` inches by ``heading_bin`` radians)."""
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    ix = np.floor(p[:, 0] / cell).astype(np.int64)
    iy = np.floor(p[:, 1] / cell).astype(np.int64)
    it = np.floor((np.mod(p[:, 2] + math.pi, 2 * math.pi)) / heading_bin).astype(np.int64)
    return (ix + 4096) * 8192 * 4096 + (iy + 4096) * 4096 + it


def occupied_bins(poses, cell: float = 5.0, heading_bin: float = math.radians(10.0)) -> int:
    """How many bins a set of poses occupies."""
    return int(np.unique(bin_keys(poses, cell, heading_bin)).size)


def kld_sample_size(samples, epsilon: float = 0.05, delta: float = 0.01, cell: float = 5.0, heading_bin: float = math.radians(10.0)) -> dict:
    """KLD-sampling on a stream of samples: draw until ``n`` reaches the bound of the bins seen so far.

    ``samples``: ``(M, 3)`` poses in the order they would be drawn (M large
    enough). Returns ``n`` (the number KLD-sampling stops at, or None if
    ``M`` was too few), ``k`` (the occupied bins then) and ``bound`` (the
    bound for that ``k``).
    """
    keys = bin_keys(samples, cell, heading_bin)
    _, first = np.unique(keys, return_index=True)
    new = np.zeros(keys.size, dtype=np.int64)
    new[first] = 1
    k = np.cumsum(new)  # bins seen after 1, 2, ... samples
    n = np.arange(1, keys.size + 1)
    ok = n >= kld_bound(k, epsilon, delta)
    ok[0] = False  # one sample says nothing about the spread
    if not ok.any():
        return {"n": None, "k": int(k[-1]), "bound": float(kld_bound(k[-1], epsilon, delta))}
    i = int(np.argmax(ok))
    return {"n": int(n[i]), "k": int(k[i]), "bound": float(kld_bound(k[i], epsilon, delta))}


def copy_counts(weights, resampler: str, draws: int, rng) -> np.ndarray:
    """``(draws, N)``: how many copies each particle gets in each of ``draws`` resamplings."""
    fn = RESAMPLERS[resampler]
    w = np.asarray(weights, dtype=float)
    n = w.size
    idx = np.stack([fn(w, rng) for _ in range(draws)])  # one resampling per draw (each is vectorized over particles)
    return (idx[:, :, None] == np.arange(n)).sum(axis=1)


def systematic_variance(weights, g) -> float:
    """Exact variance of ``Σ_i count_i g_i / N`` under systematic resampling.

    The copy counts are a step function of the one offset ``U`` in [0, 1);
    they change only where ``U`` crosses ``frac(N c_i)`` (``c`` the
    cumulative weights), so the variance is a finite sum over those pieces.
    """
    w = np.asarray(weights, dtype=float)
    w = w / w.sum()
    g = np.asarray(g, dtype=float)
    n = w.size
    edges = np.concatenate([[0.0], np.cumsum(w)])
    cuts = np.unique(np.concatenate([[0.0, 1.0], np.mod(n * edges, 1.0)]))
    lo, hi = cuts[:-1], cuts[1:]
    keep = hi - lo > 1e-12
    mid, length = ((lo + hi) / 2)[keep], (hi - lo)[keep]
    cdf = np.cumsum(w)
    cdf[-1] = 1.0
    pointers = (np.arange(n)[None, :] + mid[:, None]) / n
    idx = np.minimum(np.searchsorted(cdf, pointers, side="right"), n - 1)
    values = g[idx].sum(axis=1) / n
    mean = float(np.dot(length, values))
    return float(np.dot(length, (values - mean) ** 2))


def multinomial_variance(weights, g) -> float:
    """Exact variance of ``Σ_i count_i g_i / N`` under multinomial resampling: ``Var_w(g) / N``."""
    w = np.asarray(weights, dtype=float)
    w = w / w.sum()
    g = np.asarray(g, dtype=float)
    m = float(np.dot(w, g))
    return float((np.dot(w, g * g) - m * m) / w.size)


def steps_to_underflow(likelihood: float = 1e-3, sensors: int = 4, subnormal: bool = True) -> int:
    """Steps until a product of ``sensors`` likelihoods of ``likelihood`` a step underflows a double.

    Counted by multiplying in float64 until the product is 0 (``subnormal``)
    or below the smallest normal double; the formula ``log(tiny) / (sensors
    log(likelihood))`` gives the same count.
    """
    if not 0 < likelihood < 1 or sensors < 1:
        raise ValueError(f"need a likelihood in (0, 1) and at least one sensor, got {likelihood!r} and {sensors!r}")
    floor = 0.0 if subnormal else np.finfo(float).tiny
    p, t = 1.0, 0
    while p > floor:  # a few dozen multiplications
        for _ in range(sensors):
            p *= likelihood
        t += 1
    return t


def cloud_nees(clouds, truth) -> np.ndarray:
    """``(T,)`` NEES of each step's cloud: its mean's error against the covariance of its spread.

    ``clouds``: ``(T, N, 3)`` equally weighted poses (after resampling);
    ``truth``: ``(T, 3)``. Headings are averaged on the circle and their
    errors wrapped, so a cloud astride ±π is handled.
    """
    c = np.asarray(clouds, dtype=float)
    truth = np.asarray(truth, dtype=float)
    mean = c.mean(axis=1)
    mean[:, 2] = np.angle(np.exp(1j * c[:, :, 2]).mean(axis=1))
    d = c - mean[:, None, :]
    d[..., 2] = np.angle(np.exp(1j * d[..., 2]))
    cov = np.einsum("tni,tnj->tij", d, d) / (c.shape[1] - 1) + np.diag([1e-9, 1e-9, 1e-12])
    e = mean - truth
    e[:, 2] = np.angle(np.exp(1j * e[:, 2]))
    return np.einsum("ti,ti->t", e, np.linalg.solve(cov, e[..., None])[..., 0])


__all__ = [
    "run_with_weights",
    "ess_of",
    "augmented_mcl",
    "kld_bound",
    "occupied_bins",
    "kld_sample_size",
    "copy_counts",
    "systematic_variance",
    "multinomial_variance",
    "steps_to_underflow",
    "effective_sample_size",
    "cloud_nees",
]
