"""Prediction: moving every particle by the reported control (thesis Algs. 8, 9).

The motion model spreads the particles by the odometry's error, so that the
cloud covers where the robot may have gone (thesis Figs. 5.9, 5.12). Both
models move all particles in one array expression.

The thesis writes the noisy step as ``X + Rand(σ) × u × sin θ``; we read it,
as the simulator's encoder does, as a noisy distance
``d_i = u + ε_i, ε_i ~ N(0, σ_d² · u / L)`` with ``σ_d`` per movement
interval ``L`` (§3.3.1: 1 in per 5 in). The thesis' code uses compass
angles (``x`` with ``sin``); here θ is counter-clockwise from +x, so ``x``
moves with ``cos θ``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from msslam_teach import checks
from msslam_teach.io.types import Control
from msslam_teach.localization.particles import ParticleSet
from msslam_teach.world.geometry import wrap_angle


@dataclass(frozen=True)
class MotionNoise:
    """Noise the prediction assumes (thesis §3.3.1 defaults).

    Parameters
    ----------
    encoder_sigma : float
        Distance error per movement interval, inches (1.0 per 5 in).
    gyro_sigma : float
        Turn error per turn, radians (0.005).
    step_length : float
        The movement interval the encoder error refers to, inches (5).
    """

    encoder_sigma: float = 1.0
    gyro_sigma: float = 0.005
    step_length: float = 5.0

    def __post_init__(self):
        for name in ("encoder_sigma", "gyro_sigma"):
            checks.non_negative(f"motion noise {name}", getattr(self, name))
        checks.positive("motion noise step_length", self.step_length, unit="in")

    def distance_sigma(self, distance: float) -> float:
        """Standard deviation of a drive of ``distance`` inches."""
        return self.encoder_sigma * math.sqrt(abs(float(distance)) / self.step_length)  # sqrt is exactly rounded: np.sqrt's number


def _check_control(control: Control) -> tuple[float, float]:
    turn, drive = float(control.turn), float(control.drive)
    if not (math.isfinite(turn) and math.isfinite(drive)):
        raise ValueError(f"control must have a finite turn and drive, got turn={control.turn!r}, drive={control.drive!r}")
    return turn, drive


def predict_known_heading(particles: ParticleSet, control: Control, heading: float, noise: MotionNoise, rng: np.random.Generator) -> None:
    """Thesis Alg. 8: move every particle along the known heading ``θ_abs``.

    Each particle drives its own noisy distance ``d_i = u + ε_i`` along the
    shared heading; all headings are set to ``heading``. The cloud stretches
    along the direction of travel only (Fig. 5.9).

    Parameters
    ----------
    particles : ParticleSet
        Updated in place.
    control : Control
        ``control.drive`` is the encoder distance ``u`` (in).
    heading : float
        The known absolute heading ``θ_abs`` (rad).
    noise : MotionNoise
    rng : numpy.random.Generator
    """
    _, drive = _check_control(control)
    heading = checks.number("known heading (rad)", float(heading))
    d = drive + noise.distance_sigma(drive) * rng.standard_normal(particles.n)
    particles.theta[:] = wrap_angle(heading)
    particles.x += d * np.cos(heading)
    particles.y += d * np.sin(heading)


def predict_with_heading(particles: ParticleSet, control: Control, noise: MotionNoise, rng: np.random.Generator) -> None:
    """Thesis Alg. 9: turn by the gyro with its noise, then drive with the encoder's.

    ``θ_i ← θ_i + u_θ + N(0, σ_θ²)``; ``d_i = u_d + N(0, σ_d²)``;
    ``x_i ← x_i + d_i cos θ_i``, ``y_i ← y_i + d_i sin θ_i``. Heading errors
    bend the paths apart, so the cloud becomes a widening two-dimensional
    blob (Fig. 5.12).

    Parameters
    ----------
    particles : ParticleSet
        Updated in place.
    control : Control
        ``turn`` from the gyro (rad), ``drive`` from the encoder (in).
    noise : MotionNoise
    rng : numpy.random.Generator
    """
    turn, drive = _check_control(control)
    n = particles.n
    th = wrap_angle(particles.theta + turn + noise.gyro_sigma * rng.standard_normal(n))
    d = drive + noise.distance_sigma(drive) * rng.standard_normal(n)
    particles.theta[:] = th
    particles.x += d * np.cos(th)
    particles.y += d * np.sin(th)


def prediction_spread(start, controls, n: int, noise: MotionNoise, rng: np.random.Generator, heading_known: bool = False):
    """Run only the prediction from ``start`` over ``controls`` (Figs. 5.9, 5.12).

    Parameters
    ----------
    start : (3,) array
    controls : sequence of Control
    n : int
        Number of particles.
    noise : MotionNoise
    rng : numpy.random.Generator
    heading_known : bool
        Alg. 8 with the noise-free integrated heading if True, else Alg. 9.

    Returns
    -------
    list of ParticleSet
        The cloud after each control (copies), ``len(controls)`` of them.
    """
    p = ParticleSet.around(start, n, rng)
    heading = float(start[2])
    out = []
    for c in controls:
        if heading_known:
            heading += float(c.turn)
            predict_known_heading(p, c, heading, noise, rng)
        else:
            predict_with_heading(p, c, noise, rng)
        out.append(p.copy())
    return out


__all__ = ["MotionNoise", "predict_known_heading", "predict_with_heading", "prediction_spread"]
