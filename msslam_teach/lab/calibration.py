"""Calibrating the lab robot's gyro and magnetometer (thesis §2.2.1).

Two calibrations the thesis describes for low-cost MEMS sensors:

- **Gyro bias.** Hold the robot still and record the gyro's rate; the mean
  of that stationary baseline is a fixed offset, removed from every later
  sample before integrating (eq. 2.3, ``θ_t = ∫ θ_rate + θ_{t-1}``).
- **Magnetometer hard-iron offset.** Rotate the robot in place: the X–Y
  readings of a clean magnetometer then trace a circle about the origin; a
  static offset (iron on the robot, the motors) moves its centre. The
  least-squares circle through the readings gives the centre, which is
  subtracted from every sample before taking the heading.

Both must be redone each time the robot is powered (§2.2.1: the bias "is
not consistent"). The simulators here make data with known offsets, so the
calibration can be checked; the lab chapter runs them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from msslam_teach.world.geometry import wrap_angle


def _as_1d(name, values, min_len):
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1 or arr.size < min_len:
        raise ValueError(f"{name} must be a 1-D array of at least {min_len} samples, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite numbers; it has {np.count_nonzero(~np.isfinite(arr))} non-finite values")
    return arr


def gyro_bias(rates) -> tuple[float, float]:
    """Gyro bias from a stationary interval (thesis §2.2.1).

    Parameters
    ----------
    rates : (N,) array
        Gyro rate samples while the robot stands still, rad/s (N >= 2).

    Returns
    -------
    (bias, standard_error) : (float, float)
        The mean rate (subtract it from every later sample) and its
        standard error ``std / sqrt(N)``, rad/s.
    """
    r = _as_1d("rates", rates, 2)
    return float(r.mean()), float(r.std(ddof=1) / np.sqrt(r.size))


def simulate_gyro_rates(n: int, bias: float, sigma: float, rng: np.random.Generator, turn_rate: float = 0.0) -> np.ndarray:
    """``n`` gyro samples, rad/s: ``turn_rate + bias`` plus Gaussian noise ``sigma``."""
    if int(n) < 1:
        raise ValueError(f"n must be >= 1 samples, got {n!r}")
    if sigma < 0:
        raise ValueError(f"sigma must be >= 0 rad/s, got {sigma!r}")
    return turn_rate + bias + rng.normal(0.0, sigma, int(n))


@dataclass(frozen=True)
class CircleFit:
    """A least-squares circle: centre ``(cx, cy)``, ``radius``, RMS radial ``residual``,
    and the ``coverage`` (rad, 0..2π) of the points' directions about the centre."""

    cx: float
    cy: float
    radius: float
    residual: float
    coverage: float

    @property
    def center(self) -> np.ndarray:
        return np.array([self.cx, self.cy])


def fit_circle(x, y) -> CircleFit:
    """The algebraic least-squares circle through points ``(x, y)``.

    Writes the circle ``(x-a)² + (y-b)² = r²`` as the linear system
    ``2a·x + 2b·y + c = x² + y²`` with ``c = r² - a² - b²`` and solves it
    by least squares over all points at once (Kåsa's fit).

    Parameters
    ----------
    x, y : (N,) arrays
        N >= 3 points, not all on one line.

    Raises
    ------
    ValueError
        Fewer than 3 points, different lengths, or collinear points.
    """
    x = _as_1d("x", x, 3)
    y = _as_1d("y", y, 3)
    if x.shape != y.shape:
        raise ValueError(f"x and y must have one length, got {x.size} and {y.size}")
    A = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    rhs = x * x + y * y
    sol, _, rank, _ = np.linalg.lstsq(A, rhs, rcond=None)
    if rank < 3:
        raise ValueError("the points are collinear (or repeated): a circle needs points spread around it")
    a, b, c = sol
    r2 = c + a * a + b * b
    if r2 <= 0:
        raise ValueError("no real circle fits these points")
    r = float(np.sqrt(r2))
    dist = np.hypot(x - a, y - b)
    ang = np.sort(np.arctan2(y - b, x - a))
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
    coverage = float(2 * np.pi - gaps.max())
    return CircleFit(float(a), float(b), r, float(np.sqrt(np.mean((dist - r) ** 2))), coverage)


def hard_iron_offset(mx, my, min_coverage: float = np.pi) -> CircleFit:
    """Hard-iron offset of a 2-axis magnetometer from a rotation in place (thesis §2.2.1).

    Parameters
    ----------
    mx, my : (N,) arrays
        Magnetometer X and Y readings (any unit, e.g. µT) while the robot
        turns in place.
    min_coverage : float
        Smallest arc (rad) the readings must span about the fitted centre;
        a short arc pins the centre down badly. Default π (half a turn).

    Returns
    -------
    CircleFit
        ``center`` is the offset to subtract; ``radius`` the horizontal
        field strength.
    """
    fit = fit_circle(mx, my)
    if fit.coverage < min_coverage:
        raise ValueError(
            f"the rotation covers only {np.degrees(fit.coverage):.0f}° of the circle; turn at least "
            f"{np.degrees(min_coverage):.0f}° in place for a reliable offset"
        )
    return fit


def magnetometer_heading(mx, my, offset=(0.0, 0.0), north: float = np.pi / 2) -> np.ndarray:
    """Robot heading (rad, counter-clockwise from +x) from magnetometer X–Y readings.

    The field points at ``north`` (world angle, rad; +y by default) and is
    seen in the robot's frame at ``north - heading``, so
    ``heading = north - atan2(my - oy, mx - ox)``.
    """
    mx = np.asarray(mx, dtype=float)
    my = np.asarray(my, dtype=float)
    ox, oy = offset
    return wrap_angle(north - np.arctan2(my - oy, mx - ox))


def simulate_magnetometer_rotation(headings, field: float, offset, sigma: float, rng: np.random.Generator, north: float = np.pi / 2):
    """Magnetometer readings ``(mx, my)`` at ``headings`` (rad): the field
    (strength ``field``, pointing at ``north``) in the robot's frame, plus the
    hard-iron ``offset`` and Gaussian noise ``sigma``."""
    h = np.asarray(headings, dtype=float)
    if field <= 0:
        raise ValueError(f"field must be > 0, got {field!r}")
    if sigma < 0:
        raise ValueError(f"sigma must be >= 0, got {sigma!r}")
    seen = north - h
    mx = field * np.cos(seen) + offset[0] + rng.normal(0.0, sigma, h.size)
    my = field * np.sin(seen) + offset[1] + rng.normal(0.0, sigma, h.size)
    return mx, my
