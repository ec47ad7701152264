"""Measuring a turn with a light sensor (thesis App. A, eq. A.1, Alg. 10).

Two ideas from the appendix:

1. **Turn from two scans.** A 360° light scan before and one after turning
   in place are the same circular signal, shifted by the turn. The shift
   that makes them match best is the peak of their cross-covariance
   (eq. A.1, the mean-removed cross-correlation).
2. **Tracking a turn as it happens** (Alg. 10). Scan once to get a light
   map; then, pointing the sensor ahead and turning at a fixed commanded
   rate, run a one-dimensional particle filter over "how far have I turned":
   predict by the commanded increment plus noise, weight each hypothesis by
   how well the light map at that angle matches the current reading,
   resample, and read the estimate off the particle density. Stop when the
   estimate reaches the wanted turn.

The tracker only filters readings it is given; the simulated turn that
feeds it (Alg. 10 run on the simulated light sensor) is
:func:`msslam_teach.experiments.light_turn.track_turn`.

Book appendix *Turning with a light sensor*.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from msslam_teach import checks, seeds
from msslam_teach.localization.estimates import circular_mean
from msslam_teach.localization.particles import check_count, get_resampler, normalized_weights
from msslam_teach.world.geometry import wrap_angle


def _signal(x, name) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 1 or a.size < 2:
        raise ValueError(f"{name} must be a 1-D scan of at least 2 readings, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must contain only finite intensities")
    return a


def cross_covariance(x, y, circular: bool = True):
    """Cross-covariance ``c_xy(m) = E{(x(n+m) - μx)(y(n) - μy)}`` (thesis eq. A.1).

    Parameters
    ----------
    x, y : (N,) arrays
        Two scans of equal length.
    circular : bool
        True (a 360° scan wraps around): lags ``0 .. N-1`` with ``x``
        indexed modulo ``N``, computed with the FFT. False: the linear
        version of the thesis' Fig. A.3 (MATLAB ``xcov``), lags
        ``-(N-1) .. N-1`` (``2N - 1`` values), each sum divided by ``N``.

    Returns
    -------
    lags : ndarray of int
    c : ndarray
    """
    x = _signal(x, "x")
    y = _signal(y, "y")
    if x.size != y.size:
        raise ValueError(f"scans must have one length, got {x.size} and {y.size}")
    n = x.size
    xc, yc = x - x.mean(), y - y.mean()
    if circular:
        c = np.fft.ifft(np.fft.fft(xc) * np.conj(np.fft.fft(yc))).real / n
        return np.arange(n), c
    full = np.correlate(xc, yc, mode="full") / n  # full[k] = sum_n xc[n + k - (N-1)] yc[n]
    return np.arange(-(n - 1), n), full


def turn_from_scans(before, after) -> float:
    """The turn (rad, counter-clockwise positive, in [-pi, pi)) between two 360° scans.

    If the robot turned by ``Δ``, the scan after is the scan before read
    ``Δ`` further on: ``after(φ) = before(φ + Δ)``, so the circular
    cross-covariance of ``before`` with ``after`` peaks at lag
    ``Δ / (2π / N)``. The peak is refined to a fraction of a sample with a
    parabola through it and its neighbours.

    Parameters
    ----------
    before, after : (N,) arrays
        Scans with sample ``k`` looking along ``heading + 2πk/N``.
    """
    lags, c = cross_covariance(before, after, circular=True)
    n = c.size
    k = int(np.argmax(c))
    left, mid, right = c[(k - 1) % n], c[k], c[(k + 1) % n]
    denom = left - 2 * mid + right
    frac = 0.5 * (left - right) / denom if denom < 0 else 0.0
    return float(wrap_angle((k + frac) * 2.0 * np.pi / n))


def _interp_circular(table: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Linear interpolation of a 360° table (sample k at 2πk/N) at ``angles``."""
    n = table.size
    pos = np.mod(angles, 2 * np.pi) * (n / (2 * np.pi))
    i0 = np.floor(pos).astype(np.intp) % n
    frac = pos - np.floor(pos)
    return (1 - frac) * table[i0] + frac * table[(i0 + 1) % n]


@dataclass(frozen=True)
class TurnTrackerConfig:
    """Settings of the Alg. 10 turn tracker.

    Parameters
    ----------
    particles : int
        Number of turn hypotheses ``N``.
    turn_sigma : float
        Spread added per prediction, rad (the wheel slip ``σ`` of Alg. 10).
    light_sigma : float
        Assumed reading noise for the weight, intensity units.
    resampler : str
        A name from :data:`~msslam_teach.localization.particles.RESAMPLERS`.
    """

    particles: int = 500
    turn_sigma: float = float(np.deg2rad(1.0))
    light_sigma: float = 0.2
    resampler: str = "systematic"

    def __post_init__(self):
        check_count(self.particles)
        for name in ("turn_sigma", "light_sigma"):
            checks.positive(f"turn tracker {name}", getattr(self, name))
        get_resampler(self.resampler)


class TurnTracker:
    """The particle-filter turn tracker of thesis Alg. 10.

    Parameters
    ----------
    light_map : (M,) array
        The 360° scan taken before the turn (``Light_Map``), sample ``k``
        at ``2πk/M`` from the start heading.
    config : TurnTrackerConfig
    rng : numpy.random.Generator
    """

    def __init__(self, light_map, config: TurnTrackerConfig | None = None, rng: np.random.Generator | None = None):
        self.light_map = _signal(light_map, "light_map")
        self.config = config or TurnTrackerConfig()
        self.rng = rng = seeds.generator(rng)  # None: seed 0, the one default
        self._resample = get_resampler(self.config.resampler)
        # Alg. 10 line 5: P = zeros(N) + randn(N) σ
        self.turns = self.config.turn_sigma * rng.standard_normal(self.config.particles)

    def step(self, increment: float, reading: float) -> float:
        """Predict by the commanded ``increment`` (rad), weight by ``reading``, resample.

        Returns the new turn estimate (rad), Alg. 10 lines 9–12.
        """
        inc = float(increment)
        z = float(reading)
        if not (np.isfinite(inc) and np.isfinite(z)):
            raise ValueError(f"increment and reading must be finite, got {increment!r}, {reading!r}")
        cfg = self.config
        self.turns = self.turns + inc + cfg.turn_sigma * self.rng.standard_normal(self.turns.size)
        expected = _interp_circular(self.light_map, self.turns)
        log_w = -0.5 * ((z - expected) / cfg.light_sigma) ** 2
        w = normalized_weights(log_w)
        est = self._density_centre(w)
        self.turns = self.turns[self._resample(w, self.rng)]
        return est

    def _density_centre(self, w) -> float:
        """Centre of the densest group of hypotheses: the weighted circular mean of
        those within 30° of the heaviest histogram bin (Alg. 10 "Extract Density")."""
        bins = 72
        b = (np.mod(self.turns, 2 * np.pi) * (bins / (2 * np.pi))).astype(np.intp) % bins
        mass = np.bincount(b, weights=w, minlength=bins)
        # smooth circularly over ±2 bins so one heavy particle does not win
        smooth = sum(np.roll(mass, s) for s in range(-2, 3))
        peak = (np.argmax(smooth) + 0.5) * (2 * np.pi / bins)
        near = np.abs(wrap_angle(self.turns - peak)) < np.deg2rad(30)
        centre = circular_mean(self.turns[near], w[near])
        # keep the unwrapped turn near the particles' own (multi-turn) values
        ref = float(np.median(self.turns))
        return ref + float(wrap_angle(centre - ref))

    def estimate(self) -> float:
        """Current turn estimate (rad) from the equally weighted particles."""
        w = np.full(self.turns.size, 1.0 / self.turns.size)
        return self._density_centre(w)


__all__ = ["cross_covariance", "turn_from_scans", "TurnTrackerConfig", "TurnTracker"]
