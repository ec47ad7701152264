"""Gaussian filters: the Kalman filter, EKF localization and its consistency (book chapter *Gaussian filters*).

A Gaussian belief is two numbers in one dimension (a mean and a variance)
and a mean vector with a covariance matrix in several. The Bayes filter of
chapter 3 (thesis Alg. 1) keeps it Gaussian when the motion and the sensor
are linear with Gaussian noise: that is the Kalman filter (Kalman 1960;
Thrun, Burgard and Fox, *Probabilistic Robotics*, Table 3.1). Linearizing a
nonlinear model around the estimate gives the extended Kalman filter (EKF,
*Probabilistic Robotics* Table 3.3); with range-bearing readings of known
landmarks it localizes a robot (*Probabilistic Robotics* Table 7.2; thesis
§2.1.3.1 describes the EKF's flow, Fig. 2.1). This module holds, in the
order the chapter teaches them:

* the 1-D filter as arithmetic of Gaussians: :func:`gaussian_product` (the
  update is a product, whose mean is the precision-weighted mean),
  :func:`gaussian_convolution` (the prediction is a convolution),
  :func:`kf1d_predict`, :func:`kf1d_update`, :func:`run_kf1d` and the
  steady-state gain :func:`steady_state_1d`;
* the multivariate filter, :func:`kf_predict` and :func:`kf_update`
  (innovation, its covariance ``S``, the gain, the update in the Joseph form
  or the short form);
* EKF localization with known correspondences: the thesis' odometry motion
  model (turn, then drive; §3.3.1, Alg. 9) and its Jacobians
  (:func:`odometry_motion`, :func:`odometry_jacobians`), the range-bearing
  model and its Jacobian against the pose (:func:`range_bearing`), the
  filter :class:`EKFLocalization`, the runs it filters
  (:class:`LandmarkRuns`: simulated in the default room with its corners as
  landmarks by :func:`msslam_teach.experiments.kalman_runs.simulate_landmark_runs`)
  and :func:`run_ekf_localization`;
* consistency: :func:`nees` (also the NIS: the same quadratic form of the
  innovation), :func:`chi2_band` and :func:`consistency`.

Notation: ``Q`` is the motion (process) noise and ``R`` the measurement
noise, as in the thesis (§2.1.3.1: "the noise of the control input Q",
"noise of observation R") and in :mod:`msslam_teach.slam.ekf_slam`.
*Probabilistic Robotics* swaps the two letters.

Everything is vectorized over leading axes: one call filters a whole batch of
Monte Carlo runs (the time recursion is the only loop).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from msslam_teach.localization.motion import MotionNoise
from msslam_teach.world.geometry import wrap_angle


def _positive(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return arr


def _nonnegative(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
    return arr


# ---------------------------------------------------------------------------
# 1-D: the Kalman filter as a product and a convolution of Gaussians
# ---------------------------------------------------------------------------
def gaussian_pdf(x, mean, var):
    """The normal density ``N(x; mean, var)`` (broadcasting)."""
    var = _positive("var", var)
    x = np.asarray(x, dtype=float)
    return np.exp(-0.5 * (x - mean) ** 2 / var) / np.sqrt(2.0 * np.pi * var)


def gaussian_product(mean1, var1, mean2, var2):
    """The product of two Gaussian densities: a scaled Gaussian.

    ``N(x; m1, v1) N(x; m2, v2) = c N(x; m, v)`` with the precisions adding,
    ``1/v = 1/v1 + 1/v2``, the precision-weighted mean
    ``m = v (m1/v1 + m2/v2) = (v2 m1 + v1 m2) / (v1 + v2)`` and the scale
    ``c = N(m1; m2, v1 + v2)`` (completing the square in the exponent). It is
    the measurement update of the 1-D Kalman filter: prior times likelihood,
    normalized (book chapter *Gaussian filters*; *Probabilistic Robotics*
    Table 3.1 lines 4-6 in one dimension).

    Parameters
    ----------
    mean1, var1, mean2, var2 : float or array
        Means and variances (> 0), broadcast together.

    Returns
    -------
    mean, var, scale : arrays
    """
    v1, v2 = _positive("var1", var1), _positive("var2", var2)
    m1, m2 = np.asarray(mean1, dtype=float), np.asarray(mean2, dtype=float)
    total = v1 + v2
    mean = (v2 * m1 + v1 * m2) / total
    var = v1 * v2 / total
    scale = gaussian_pdf(m1, m2, total)
    return mean, var, scale


def gaussian_convolution(mean1, var1, mean2, var2):
    """The convolution of two Gaussians: means add, variances add.

    The density of ``a + b`` for independent ``a ~ N(m1, v1)`` and
    ``b ~ N(m2, v2)`` is ``N(m1 + m2, v1 + v2)``. It is the prediction of the
    1-D Kalman filter: the total-probability integral of thesis Alg. 1 line 3
    with a Gaussian motion kernel.

    Returns
    -------
    mean, var : arrays
    """
    v1, v2 = _nonnegative("var1", var1), _nonnegative("var2", var2)
    return np.asarray(mean1, dtype=float) + np.asarray(mean2, dtype=float), v1 + v2


def kf1d_predict(mean, var, move, motion_var):
    """1-D prediction: the belief moves by ``move`` and widens by ``motion_var``.

    Parameters
    ----------
    mean, var : float or array
        The belief before the move (in, in²).
    move : float or array
        The measured displacement ``u`` (in).
    motion_var : float or array
        Variance of the displacement's error (in²).

    Returns
    -------
    mean, var : arrays
    """
    return gaussian_convolution(mean, var, move, motion_var)


def kf1d_update(mean, var, z, meas_var):
    """1-D measurement update: ``K = var / (var + r)``, ``mean + K (z - mean)``, ``(1 - K) var``.

    The same numbers as :func:`gaussian_product` of the prior and the
    likelihood ``N(z; x, r)`` read as a function of ``x``, written with the
    gain (Kalman 1960; *Probabilistic Robotics* Table 3.1 lines 4-6).

    Parameters
    ----------
    mean, var : float or array
        The predicted belief.
    z : float or array
        The reading (NaN: no reading, the belief is returned unchanged and the gain is 0).
    meas_var : float or array
        The reading's variance ``r`` (> 0).

    Returns
    -------
    mean, var, gain : arrays
    """
    var = _nonnegative("var", var)
    r = _positive("meas_var", meas_var)
    mean = np.asarray(mean, dtype=float)
    z = np.asarray(z, dtype=float)
    gain = np.where(np.isnan(z), 0.0, var / (var + r))
    innovation = np.where(np.isnan(z), 0.0, z - mean)
    return mean + gain * innovation, (1.0 - gain) * var, gain


def steady_state_1d(motion_var, meas_var):
    """The gain a 1-D random-walk filter settles to, in closed form.

    With motion variance ``q`` and reading variance ``r`` every step, the
    predicted variance converges to the positive root of ``P² = q P + q r``
    (the fixed point of ``P ← P r / (P + r) + q``):
    ``P = (q + sqrt(q² + 4 q r)) / 2``.

    Returns
    -------
    prior_var, gain, posterior_var : arrays
        ``P``, ``K = P / (P + r)`` and ``(1 - K) P = K r``.
    """
    q = _nonnegative("motion_var", motion_var)
    r = _positive("meas_var", meas_var)
    prior = 0.5 * (q + np.sqrt(q * q + 4.0 * q * r))
    gain = prior / (prior + r)
    return prior, gain, gain * r


@dataclass
class KF1DRun:
    """A 1-D Kalman filter run, every array with the runs' leading axes and steps last.

    Attributes
    ----------
    prior_mean, prior_var : (..., T) arrays
        The belief after each prediction.
    mean, var : (..., T) arrays
        The belief after each update.
    gain : (..., T) array
        The Kalman gain of each update (0 where there was no reading).
    """

    prior_mean: np.ndarray
    prior_var: np.ndarray
    mean: np.ndarray
    var: np.ndarray
    gain: np.ndarray

    @property
    def sigma(self) -> np.ndarray:
        return np.sqrt(self.var)


def run_kf1d(moves, readings, motion_var, meas_var, mean0=0.0, var0=1.0) -> KF1DRun:
    """The 1-D Kalman filter over a sequence of moves and readings.

    Parameters
    ----------
    moves, readings : (..., T) arrays
        Measured displacement and position reading of each step (NaN: no
        reading that step). Leading axes are independent runs.
    motion_var, meas_var : float
        ``q`` and ``r``.
    mean0, var0 : float or (...,) array
        The initial belief.

    Returns
    -------
    KF1DRun
    """
    moves = np.asarray(moves, dtype=float)
    readings = np.asarray(readings, dtype=float)
    if moves.shape != readings.shape or moves.ndim < 1:
        raise ValueError(f"moves {moves.shape} and readings {readings.shape} must have one shape (..., T)")
    q = _nonnegative("motion_var", motion_var)
    r = _positive("meas_var", meas_var)
    mean = np.broadcast_to(np.asarray(mean0, dtype=float), moves.shape[:-1]).copy()
    var = np.broadcast_to(_nonnegative("var0", var0), moves.shape[:-1]).copy()
    out = {k: np.empty(moves.shape) for k in ("prior_mean", "prior_var", "mean", "var", "gain")}
    for t in range(moves.shape[-1]):
        mean, var = kf1d_predict(mean, var, moves[..., t], q)
        out["prior_mean"][..., t], out["prior_var"][..., t] = mean, var
        mean, var, gain = kf1d_update(mean, var, readings[..., t], r)
        out["mean"][..., t], out["var"][..., t], out["gain"][..., t] = mean, var, gain
    return KF1DRun(**out)


@dataclass
class LineRuns:
    """Simulated drives along a straight line: the 1-D filter's problem.

    Attributes
    ----------
    truth : (N, T) array
        True position after each step (in).
    moves : (N, T) array
        The encoder's displacement (in).
    readings : (N, T) array
        Position readings (in).
    start : float
        The true start (in).
    start_estimate : (N,) array
        The filter's initial mean for each run, drawn from ``N(start, initial_sigma²)``.
    encoder_sigma, reading_sigma, initial_sigma : float
    """

    truth: np.ndarray
    moves: np.ndarray
    readings: np.ndarray
    start: float
    start_estimate: np.ndarray
    encoder_sigma: float
    reading_sigma: float
    initial_sigma: float

    def filter(self, motion_var=None, meas_var=None) -> KF1DRun:
        """:func:`run_kf1d` on these runs, assuming the true noise unless told otherwise."""
        q = self.encoder_sigma**2 if motion_var is None else motion_var
        r = self.reading_sigma**2 if meas_var is None else meas_var
        return run_kf1d(self.moves, self.readings, q, r, self.start_estimate, self.initial_sigma**2)


def simulate_line(
    steps: int = 40,
    encoder_sigma: float = 1.0,
    reading_sigma: float = 1.0,
    runs: int = 1,
    seed: int = 0,
    step_length: float = 5.0,
    start: float = 0.0,
    initial_sigma: float = 2.0,
) -> LineRuns:
    """A robot driving a straight line in steps of ``step_length``, measuring its position each step.

    As in the thesis' simulator (§3.3.1) the robot moves exactly as
    commanded and its encoder errs: the measured move is
    ``step_length + N(0, encoder_sigma²)`` (one 5-in movement interval per
    step), so the encoder error is the filter's motion noise. The reading
    is the position plus ``N(0, reading_sigma²)`` (think of the IR range to
    the wall at the end of the line, σ 1 in in §3.3.2, turned into a
    position). The filter's initial belief is ``N(start_estimate, initial_sigma²)``
    with ``start_estimate`` drawn around the true start, so the filter is
    consistent from the first step.

    Returns
    -------
    LineRuns
    """
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f"steps must be a whole number >= 1, got {steps!r}")
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise ValueError(f"runs must be a whole number >= 1, got {runs!r}")
    _nonnegative("encoder_sigma", encoder_sigma)
    _nonnegative("reading_sigma", reading_sigma)
    _positive("initial_sigma", initial_sigma)
    rng = np.random.default_rng(seed)
    truth = start + step_length * np.arange(1, steps + 1, dtype=float)
    truth = np.broadcast_to(truth, (runs, steps)).copy()
    moves = step_length + encoder_sigma * rng.standard_normal((runs, steps))
    readings = truth + reading_sigma * rng.standard_normal((runs, steps))
    start_estimate = start + initial_sigma * rng.standard_normal(runs)
    return LineRuns(truth, moves, readings, float(start), start_estimate, float(encoder_sigma), float(reading_sigma), float(initial_sigma))


# ---------------------------------------------------------------------------
# The multivariate Kalman filter (Probabilistic Robotics, Table 3.1)
# ---------------------------------------------------------------------------
def _symmetric(a: np.ndarray) -> np.ndarray:
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def kf_predict(mean, cov, F, Q, u=None, B=None):
    """Prediction: ``mean ← F mean + B u``, ``cov ← F cov Fᵀ + Q`` (Table 3.1 lines 2-3).

    Parameters
    ----------
    mean : (..., n) array
    cov : (..., n, n) array
    F : (..., n, n) array
        The state transition (*Probabilistic Robotics*: ``A_t``).
    Q : (..., n, n) array
        Motion noise covariance (*Probabilistic Robotics*: ``R_t``).
    u : (..., k) array, optional
    B : (..., n, k) array, optional

    Returns
    -------
    mean, cov : arrays
    """
    mean = np.asarray(mean, dtype=float)
    F = np.asarray(F, dtype=float)
    new_mean = (F @ mean[..., None])[..., 0]
    if u is not None:
        if B is None:
            raise ValueError("kf_predict: a control u needs its matrix B")
        new_mean = new_mean + (np.asarray(B, dtype=float) @ np.asarray(u, dtype=float)[..., None])[..., 0]
    new_cov = F @ np.asarray(cov, dtype=float) @ np.swapaxes(F, -1, -2) + np.asarray(Q, dtype=float)
    return new_mean, _symmetric(new_cov)


@dataclass
class KalmanUpdate:
    """What one measurement update computed.

    Attributes
    ----------
    mean : (..., n) array
    cov : (..., n, n) array
    innovation : (..., m) array
        ``ν = z - ẑ`` (angles wrapped where asked).
    S : (..., m, m) array
        The innovation covariance ``H Σ̄ Hᵀ + R``.
    gain : (..., n, m) array
    nis : (...,) array
        Normalized innovation squared ``νᵀ S⁻¹ ν``.
    """

    mean: np.ndarray
    cov: np.ndarray
    innovation: np.ndarray
    S: np.ndarray
    gain: np.ndarray
    nis: np.ndarray


def kf_update(mean, cov, z, H, R, z_hat=None, angles=None, joseph: bool = True, gain=None) -> KalmanUpdate:
    """Measurement update (Table 3.1 lines 4-6; Table 3.3 lines 4-6 with ``z_hat = h(μ̄)``).

    ``ν = z - ẑ``, ``S = H Σ̄ Hᵀ + R``, ``K = Σ̄ Hᵀ S⁻¹``, ``μ = μ̄ + K ν``
    and, in the Joseph form, ``Σ = (I - K H) Σ̄ (I - K H)ᵀ + K R Kᵀ``. The
    short form ``(I - K H) Σ̄`` equals it only for the optimal gain and in
    exact arithmetic; the Joseph form is the covariance of the updated error
    for *any* gain and stays symmetric and positive semi-definite.

    Parameters
    ----------
    mean : (..., n) array
    cov : (..., n, n) array
    z : (..., m) array
    H : (..., m, n) array
        The measurement matrix (the Jacobian of ``h`` at ``μ̄`` for the EKF).
    R : (..., m, m) array
        Measurement noise covariance (*Probabilistic Robotics*: ``Q_t``).
    z_hat : (..., m) array, optional
        The expected measurement; ``H μ̄`` (the linear filter) if omitted.
    angles : sequence of int or bool mask, optional
        Components of ``z`` that are angles: their innovation is wrapped to [-π, π).
    joseph : bool
        Joseph form (default) or the short form of the covariance update.
    gain : (..., n, m) array, optional
        Use this gain instead of the optimal one (to compare the two forms).

    Returns
    -------
    KalmanUpdate
    """
    mean = np.asarray(mean, dtype=float)
    cov = np.asarray(cov, dtype=float)
    H = np.asarray(H, dtype=float)
    R = np.asarray(R, dtype=float)
    z = np.asarray(z, dtype=float)
    if z_hat is None:
        z_hat = (H @ mean[..., None])[..., 0]
    nu = z - np.asarray(z_hat, dtype=float)
    if angles is not None:
        mask = np.zeros(nu.shape[-1], dtype=bool)
        mask[np.asarray(angles)] = True
        nu = np.where(mask, wrap_angle(nu), nu)
    Ht = np.swapaxes(H, -1, -2)
    S = _symmetric(H @ cov @ Ht + R)
    PHt = cov @ Ht
    # one solve for both: S Kᵀ = H P (so K = P Hᵀ S⁻¹, S and P symmetric) and S⁻¹ ν for the NIS
    HP = np.swapaxes(PHt, -1, -2)
    lead = np.broadcast_shapes(HP.shape[:-2], nu.shape[:-1], S.shape[:-2])
    m, n = HP.shape[-2:]
    rhs = np.concatenate([np.broadcast_to(HP, lead + (m, n)), np.broadcast_to(nu[..., None], lead + (m, 1))], axis=-1)
    sol = np.linalg.solve(np.broadcast_to(S, lead + (m, m)), rhs)
    K = np.swapaxes(sol[..., :-1], -1, -2) if gain is None else np.asarray(gain, dtype=float)
    new_mean = mean + (K @ nu[..., None])[..., 0]
    ikh = np.eye(mean.shape[-1]) - K @ H
    if joseph:
        new_cov = ikh @ cov @ np.swapaxes(ikh, -1, -2) + K @ R @ np.swapaxes(K, -1, -2)
    else:
        new_cov = ikh @ cov
    nis = np.einsum("...i,...i->...", nu, sol[..., -1])
    return KalmanUpdate(new_mean, _symmetric(new_cov) if joseph else new_cov, nu, S, K, nis)


# ---------------------------------------------------------------------------
# EKF localization with known landmarks (Probabilistic Robotics, Tables 3.3, 7.2)
# ---------------------------------------------------------------------------
def odometry_motion(poses, turn, drive) -> np.ndarray:
    """The thesis' motion model ``g(x, u)``: turn by ``turn``, then drive ``drive`` (§3.3.1, Alg. 9).

    ``θ' = θ + u_θ``, ``x' = x + u_d cos θ'``, ``y' = y + u_d sin θ'``.

    Parameters
    ----------
    poses : (..., 3) array
        ``[x, y, theta]``.
    turn, drive : float or (...,) array
        The gyro's turn (rad) and the encoder's distance (in).

    Returns
    -------
    (..., 3) array
    """
    poses = np.asarray(poses, dtype=float)
    th = poses[..., 2] + turn
    d = np.asarray(drive, dtype=float)
    return np.stack(np.broadcast_arrays(poses[..., 0] + d * np.cos(th), poses[..., 1] + d * np.sin(th), wrap_angle(th)), axis=-1)


def odometry_jacobians(poses, turn, drive):
    """Jacobians of :func:`odometry_motion` against the pose (``G``) and the control (``V``).

    With ``θ' = θ + u_θ``::

        G = ∂g/∂(x, y, θ) = [[1, 0, -u_d sin θ'],      V = ∂g/∂(u_θ, u_d) = [[-u_d sin θ', cos θ'],
                             [0, 1,  u_d cos θ'],                             [ u_d cos θ', sin θ'],
                             [0, 0,  1         ]]                             [ 1,          0     ]]

    The prediction's covariance is ``G Σ Gᵀ + V M Vᵀ`` with ``M`` the
    control noise ``diag(σ_gyro², σ_d²)`` (*Probabilistic Robotics* Table 7.2,
    there for the velocity model; here for the thesis' odometry).

    Returns
    -------
    G : (..., 3, 3) array
    V : (..., 3, 2) array
    """
    poses = np.asarray(poses, dtype=float)
    th = poses[..., 2] + turn
    d = np.asarray(drive, dtype=float)
    th, d = np.broadcast_arrays(th, d)
    c, s = np.cos(th), np.sin(th)
    G = np.zeros(th.shape + (3, 3))
    G[..., 0, 0] = G[..., 1, 1] = G[..., 2, 2] = 1.0
    G[..., 0, 2] = -d * s
    G[..., 1, 2] = d * c
    V = np.zeros(th.shape + (3, 2))
    V[..., 0, 0] = -d * s
    V[..., 1, 0] = d * c
    V[..., 2, 0] = 1.0
    V[..., 0, 1] = c
    V[..., 1, 1] = s
    return G, V


def control_covariance(drive, motion: MotionNoise) -> np.ndarray:
    """``M = diag(σ_gyro², σ_d(drive)²)`` per step, ``(..., 2, 2)`` (§3.3.1: σ_d² = σ_enc² |d| / 5 in)."""
    d = np.asarray(drive, dtype=float)
    M = np.zeros(d.shape + (2, 2))
    M[..., 0, 0] = motion.gyro_sigma**2
    M[..., 1, 1] = motion.encoder_sigma**2 * np.abs(d) / motion.step_length
    return M


def range_bearing(poses, landmarks):
    """Expected range and bearing of landmarks, and their Jacobian against the pose.

    ``r = sqrt(Δx² + Δy²)``, ``φ = atan2(Δy, Δx) - θ`` with
    ``(Δx, Δy) = m - (x, y)`` and ``q = r²``::

        H = ∂(r, φ)/∂(x, y, θ) = [[-Δx / r, -Δy / r,  0],
                                  [ Δy / q, -Δx / q, -1]]

    The expected reading comes from the library's landmark model
    (:func:`msslam_teach.localization.range_bearing.predict_observation`, the one
    FastSLAM's landmark EKFs use); its Jacobian is against the landmark,
    which is minus this one's position columns.

    Parameters
    ----------
    poses : (..., 3) array
    landmarks : (L, 2) array, or (..., L, 2)

    Returns
    -------
    z_hat : (..., L, 2) array
        ``[range, bearing]``, the bearing relative to the heading, wrapped.
    H : (..., L, 2, 3) array
    """
    from msslam_teach.localization.range_bearing import predict_observation

    poses = np.asarray(poses, dtype=float)
    landmarks = np.asarray(landmarks, dtype=float)
    z_hat, H_landmark = predict_observation(poses[..., None, :], landmarks)
    H = np.zeros(H_landmark.shape[:-1] + (3,))
    H[..., :2] = -H_landmark
    H[..., 1, 2] = -1.0
    return z_hat, H


@dataclass(frozen=True)
class EKFLocalizationConfig:
    """What the EKF assumes about the robot and its sensor.

    Parameters
    ----------
    motion : MotionNoise
        Odometry noise (§3.3.1: 1 in per 5-in step, 0.005 rad per turn).
    range_sigma, bearing_sigma : float
        Landmark reading noise (in, rad); the defaults are those FastSLAM's
        landmark filters assume for an IR corner (:class:`~msslam_teach.slam.landmarks.LandmarkConfig`).
    initial_sigma : (3,) tuple
        Standard deviations of the initial belief (in, in, rad).
    joseph : bool
        Covariance update in the Joseph form.
    """

    motion: MotionNoise = MotionNoise()
    range_sigma: float = 1.5
    bearing_sigma: float = 0.04
    initial_sigma: tuple = (2.0, 2.0, 0.05)
    joseph: bool = True

    def __post_init__(self):
        for name in ("range_sigma", "bearing_sigma"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                raise ValueError(f"ekf_localization.{name} must be a finite number > 0, got {v!r}")
        s = np.asarray(self.initial_sigma, dtype=float)
        if s.shape != (3,) or not np.all(np.isfinite(s)) or np.any(s < 0):
            raise ValueError(f"ekf_localization.initial_sigma must be three finite numbers >= 0, got {self.initial_sigma!r}")

    @property
    def R(self) -> np.ndarray:
        """``diag(range_sigma², bearing_sigma²)``."""
        return np.diag([self.range_sigma**2, self.bearing_sigma**2])

    @property
    def initial_cov(self) -> np.ndarray:
        return np.diag(np.asarray(self.initial_sigma, dtype=float) ** 2)

    def scaled_R(self, factor: float) -> EKFLocalizationConfig:
        """The same filter assuming ``factor × R`` (``factor`` < 1: over-confident in its sensor)."""
        f = float(_positive("factor", factor))
        return replace(self, range_sigma=self.range_sigma * np.sqrt(f), bearing_sigma=self.bearing_sigma * np.sqrt(f))


class EKFLocalization:
    """EKF localization with known correspondences, for one run or a batch of runs.

    Each step predicts through the odometry model (:func:`odometry_jacobians`)
    and then updates with every landmark reading of the step at once: the
    readings are stacked into one measurement vector, and a landmark not
    read this step gets a zero row in ``H`` and a zero innovation, which
    leaves the estimate exactly as if it were absent. For a linear model
    this joint update equals *Probabilistic Robotics*' loop over features
    (Table 7.2); for the EKF the loop relinearizes after each
    feature, which in the chapter's runs moves the estimate by a few
    hundredths to a third of its standard deviation (tested).

    Parameters
    ----------
    landmarks : (L, 2) array
        Known landmark positions (in).
    start : (3,) or (B, 3) array
        The initial mean(s).
    config : EKFLocalizationConfig
    cov : (3, 3) or (B, 3, 3) array, optional
        The initial covariance; ``config.initial_cov`` by default.

    Attributes
    ----------
    mean : (B, 3) array
    cov : (B, 3, 3) array
    """

    def __init__(self, landmarks, start, config: EKFLocalizationConfig | None = None, cov=None):
        self.config = config or EKFLocalizationConfig()
        self.landmarks = np.asarray(landmarks, dtype=float).reshape(-1, 2)
        start = np.asarray(start, dtype=float)
        if start.shape[-1:] != (3,) or start.ndim > 2 or not np.all(np.isfinite(start)):
            raise ValueError(f"start must be a finite pose [x, y, theta] or a (B, 3) array of them, got shape {start.shape}")
        self.mean = np.atleast_2d(start).copy()
        B = self.mean.shape[0]
        cov = self.config.initial_cov if cov is None else np.asarray(cov, dtype=float)
        self.cov = np.broadcast_to(cov, (B, 3, 3)).copy()
        L = self.landmarks.shape[0]
        self._R = np.zeros((2 * L, 2 * L))
        self._R[np.arange(2 * L), np.arange(2 * L)] = np.tile([self.config.range_sigma**2, self.config.bearing_sigma**2], L)
        self._angles = np.tile([False, True], L)

    @property
    def batch(self) -> int:
        return self.mean.shape[0]

    def predict(self, turn, drive) -> None:
        """The prediction of Table 7.2, with the odometry model: ``μ̄ = g(μ, u)``, ``Σ̄ = G Σ Gᵀ + V M Vᵀ``."""
        turn = np.asarray(turn, dtype=float)
        drive = np.asarray(drive, dtype=float)
        if not (np.all(np.isfinite(turn)) and np.all(np.isfinite(drive))):
            raise ValueError(f"control must have a finite turn and drive, got turn={turn!r}, drive={drive!r}")
        G, V = odometry_jacobians(self.mean, turn, drive)
        M = control_covariance(np.broadcast_to(drive, (self.batch,)), self.config.motion)
        self.mean = odometry_motion(self.mean, turn, drive)
        self.cov = _symmetric(G @ self.cov @ np.swapaxes(G, -1, -2) + V @ M @ np.swapaxes(V, -1, -2))

    def update(self, z, seen):
        """The update of Table 7.2 (all its features at once) for the landmarks ``seen`` this step.

        Parameters
        ----------
        z : (B, L, 2) or (L, 2) array
            ``[range, bearing]`` of every landmark (any value where not seen).
        seen : (B, L) or (L,) bool array

        Returns
        -------
        nis : (B,) array
            ``νᵀ S⁻¹ ν`` of the step's stacked readings (0 with none).
        readings : (B,) int array
            Landmarks read; the NIS has ``2 × readings`` degrees of freedom.
        """
        B, L = self.batch, self.landmarks.shape[0]
        z = np.broadcast_to(np.asarray(z, dtype=float), (B, L, 2))
        seen = np.broadcast_to(np.asarray(seen, dtype=bool), (B, L))
        if not seen.any():
            return np.zeros(B), np.zeros(B, dtype=int)
        used = np.flatnonzero(seen.any(axis=0))  # landmarks no run sees add nothing: leave them out
        k = used.size
        z, seen = z[:, used], seen[:, used]
        z_hat, H = range_bearing(self.mean, self.landmarks[used])  # (B, k, 2), (B, k, 2, 3)
        keep = seen[..., None]
        z_used = np.where(keep, z, z_hat)  # unseen: zero innovation
        H = np.where(keep[..., None], H, 0.0)
        up = kf_update(
            self.mean,
            self.cov,
            z_used.reshape(B, 2 * k),
            H.reshape(B, 2 * k, 3),
            self._R[: 2 * k, : 2 * k],
            z_hat=z_hat.reshape(B, 2 * k),
            angles=self._angles[: 2 * k],
            joseph=self.config.joseph,
        )
        self.mean = up.mean
        self.mean[:, 2] = wrap_angle(self.mean[:, 2])
        self.cov = up.cov
        return up.nis, seen.sum(axis=1)

    def step(self, control, scan) -> None:
        """One step of a single run: predict from the control, update with the scan's ``landmarks`` reading.

        The reading's data are ``(K, 3)`` rows ``[range, bearing, landmark index]``
        (the convention of :mod:`msslam_teach.slam.point_world`).
        """
        self.predict(float(control.turn), float(control.drive))
        marks = scan.get("landmarks") if scan is not None else None
        if marks is None:
            return
        data = np.asarray(marks.data, dtype=float).reshape(-1, 3)
        ids = data[:, 2].astype(int)
        L = self.landmarks.shape[0]
        if ids.size and (ids.min() < 0 or ids.max() >= L):
            raise ValueError(f"landmark ids must be in 0..{L - 1}, got {ids.tolist()}")
        z = np.zeros((L, 2))
        seen = np.zeros(L, dtype=bool)
        z[ids] = data[:, :2]
        seen[ids] = True
        self.update(z, seen)

    def estimate(self) -> np.ndarray:
        """The mean pose: ``(3,)`` for a single run, ``(B, 3)`` for a batch."""
        return self.mean[0].copy() if self.batch == 1 else self.mean.copy()


@dataclass
class LandmarkRuns:
    """Simulated runs of the route with range-bearing readings of known landmarks.

    Attributes
    ----------
    landmarks : (L, 2) array
    truth : (N, T + 1, 3) array
        True pose at the start and after each step.
    turns, drives : (N, T) arrays
        The gyro's and the encoder's readings of each step.
    z : (N, T, L, 2) array
        ``[range, bearing]`` of every landmark after each step (noisy; meaningful where ``seen``).
    seen : (N, T, L) bool array
        Which landmarks were in view.
    start_estimate : (N, 3) array
        The filter's initial mean for each run, drawn from ``N(truth[:, 0], initial_cov)``.
    initial_cov : (3, 3) array
    range_sigma, bearing_sigma : float
        The true reading noise.
    noise : NoiseConfig
        The simulator's odometry noise.
    """

    landmarks: np.ndarray
    truth: np.ndarray
    turns: np.ndarray
    drives: np.ndarray
    z: np.ndarray
    seen: np.ndarray
    start_estimate: np.ndarray
    initial_cov: np.ndarray
    range_sigma: float
    bearing_sigma: float
    noise: object

    @property
    def runs(self) -> int:
        return self.truth.shape[0]

    @property
    def steps(self) -> int:
        return self.turns.shape[1]


def corner_landmarks(world="default", count: int | None = None) -> np.ndarray:
    """The map's corners as landmarks, ``count`` of them spread over the room.

    The corners are taken in an order that spreads any first few over the
    room (each next one the farthest from those already taken, starting from
    the corner nearest the route's start), so ``count=2`` or ``4`` still
    surround the route.
    """
    from msslam_teach.world.builtin import load_map

    world = load_map(world)
    corners = np.asarray(world.corners, dtype=float)
    n = len(corners)
    if count is None:
        count = n
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or not 1 <= count <= n:
        raise ValueError(f"count must be a whole number in 1..{n} (the map's corners), got {count!r}")
    order = [int(np.argmin(np.hypot(*(corners - world.start[:2]).T)))]
    while len(order) < count:
        d = np.min(np.hypot(corners[:, None, 0] - corners[None, order, 0], corners[:, None, 1] - corners[None, order, 1]), axis=1)
        d[order] = -1.0
        order.append(int(np.argmax(d)))
    return corners[order].copy()


def landmark_visibility(poses, landmarks, walls, max_range: float = 100.0, fov: float = np.pi, tolerance: float = 0.5) -> np.ndarray:
    """Which landmarks the scanner sees from each pose: in range, in the field of view, not hidden by a wall.

    Parameters
    ----------
    poses : (..., 3) array
    landmarks : (L, 2) array
    walls : (W, 4) array
    max_range : float
        In (§3.3.2: 100).
    fov : float
        Field of view centred on the heading, rad (§3.3.2: 180°).
    tolerance : float
        A wall nearer than the landmark by more than this hides it (the
        landmark itself is where walls meet), in.

    Returns
    -------
    (..., L) bool array
    """
    from msslam_teach.world.geometry import ray_cast

    poses = np.asarray(poses, dtype=float)
    z, _ = range_bearing(poses, landmarks)
    r, b = z[..., 0], z[..., 1]
    ok = (r <= max_range) & (np.abs(b) <= fov / 2)
    origins = np.broadcast_to(poses[..., None, :2], r.shape + (2,)).reshape(-1, 2)
    angles = (b + poses[..., None, 2]).reshape(-1)
    hit = ray_cast(origins, angles, walls).reshape(r.shape)
    return ok & (hit >= r - tolerance)


@dataclass
class EKFLocalizationResult:
    """Every run of :func:`run_ekf_localization`.

    Attributes
    ----------
    mean : (N, T + 1, 3) array
        The estimate at the start and after each step's update.
    cov : (N, T + 1, 3, 3) array
    error : (N, T + 1, 3) array
        ``mean - truth``, heading wrapped.
    nees : (N, T + 1) array
        ``eᵀ Σ⁻¹ e`` (3 degrees of freedom).
    nis : (N, T) array
        The NIS of each step's stacked readings.
    readings : (N, T) int array
        Landmarks read each step (the NIS has twice as many degrees of freedom).
    """

    mean: np.ndarray
    cov: np.ndarray
    error: np.ndarray
    nees: np.ndarray
    nis: np.ndarray
    readings: np.ndarray


def run_ekf_localization(runs: LandmarkRuns, config: EKFLocalizationConfig | None = None) -> EKFLocalizationResult:
    """Filter every run of ``runs`` at once (the runs are the batch axis).

    Parameters
    ----------
    runs : LandmarkRuns
    config : EKFLocalizationConfig, optional
        What the filter assumes. By default exactly what the runs were
        simulated with (the simulator's odometry noise, the true reading
        noise, the true initial spread): a filter that should be consistent.

    Returns
    -------
    EKFLocalizationResult
    """
    if config is None:
        n = runs.noise
        config = EKFLocalizationConfig(
            motion=MotionNoise(encoder_sigma=n.encoder_sigma, gyro_sigma=n.gyro_sigma),
            range_sigma=runs.range_sigma,
            bearing_sigma=runs.bearing_sigma,
            initial_sigma=tuple(np.sqrt(np.diag(runs.initial_cov))),
        )
    ekf = EKFLocalization(runs.landmarks, runs.start_estimate, config)
    N, T = runs.runs, runs.steps
    mean = np.empty((N, T + 1, 3))
    cov = np.empty((N, T + 1, 3, 3))
    nis = np.zeros((N, T))
    readings = np.zeros((N, T), dtype=int)
    mean[:, 0], cov[:, 0] = ekf.mean, ekf.cov
    for t in range(T):
        ekf.predict(runs.turns[:, t], runs.drives[:, t])
        nis[:, t], readings[:, t] = ekf.update(runs.z[:, t], runs.seen[:, t])
        mean[:, t + 1], cov[:, t + 1] = ekf.mean, ekf.cov
    error = mean - runs.truth
    error[..., 2] = wrap_angle(error[..., 2])
    return EKFLocalizationResult(mean, cov, error, nees(error, cov), nis, readings)


# ---------------------------------------------------------------------------
# Consistency: NEES, NIS and their chi-square bands
# ---------------------------------------------------------------------------
def nees(errors, covs) -> np.ndarray:
    """Normalized (estimation) error squared ``eᵀ Σ⁻¹ e`` (broadcasting over leading axes).

    For the state error ``e = x̂ - x`` and the filter's covariance it is the
    NEES; for the innovation ``ν`` and its ``S`` the same form is the NIS.
    When the filter is consistent (its errors are zero-mean Gaussian with the
    covariance it reports) it is chi-square distributed with ``d`` degrees of
    freedom (``d`` the dimension), mean ``d``.

    Parameters
    ----------
    errors : (..., d) array
    covs : (..., d, d) array

    Returns
    -------
    (...,) array
    """
    e = np.asarray(errors, dtype=float)
    return np.einsum("...i,...i->...", e, np.linalg.solve(np.asarray(covs, dtype=float), e[..., None])[..., 0])


def chi2_band(dof, count=1, level: float = 0.95):
    """Two-sided ``level`` band of the average of ``count`` independent chi-square(``dof``) values.

    The sum of ``count`` values has ``count × dof`` degrees of freedom, so the
    band of the average is ``chi2.ppf((1 - level) / 2, count·dof) / count``
    .. ``chi2.ppf((1 + level) / 2, count·dof) / count``.

    Parameters
    ----------
    dof : int or array
        Degrees of freedom of one value (3 for a pose's NEES, 2 per range-bearing reading's NIS).
    count : int or array
        How many values are averaged (runs, or readings).
    level : float

    Returns
    -------
    lo, hi : arrays
    """
    from scipy.stats import chi2

    if not 0.0 < float(level) < 1.0:
        raise ValueError(f"level must be between 0 and 1, got {level!r}")
    dof = _positive("dof", dof)
    count = _positive("count", count)
    alpha = 1.0 - float(level)
    return chi2.ppf(alpha / 2, count * dof) / count, chi2.ppf(1 - alpha / 2, count * dof) / count


@dataclass
class ConsistencyCheck:
    """An NEES or NIS test over Monte Carlo runs.

    Attributes
    ----------
    average : (T,) array
        The value averaged over runs (per degree-of-freedom unit of ``dof``) at each step.
    lo, hi : (T,) arrays
        Its two-sided band.
    inside : float
        Fraction of steps whose average is inside its band.
    overall, overall_lo, overall_hi : float
        The average over every run and step, and its band (treating the
        steps as independent, which they are not quite).
    dof : float
        Degrees of freedom of one value.
    """

    average: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    inside: float
    overall: float
    overall_lo: float
    overall_hi: float
    dof: float

    @property
    def above(self) -> float:
        """Fraction of steps above the band (the filter is over-confident there)."""
        return float(np.mean(self.average > self.hi))

    @property
    def below(self) -> float:
        """Fraction of steps below the band (the filter is too cautious there)."""
        return float(np.mean(self.average < self.lo))


def consistency(values, dof: float, counts=None, level: float = 0.95) -> ConsistencyCheck:
    """Average NEES or NIS over runs, step by step, against its chi-square band.

    Parameters
    ----------
    values : (N, T) array
        One value per run and step, each chi-square with ``dof × counts``
        degrees of freedom if the filter is consistent.
    dof : float
        Degrees of freedom per unit (3 for the NEES of a pose; 2 for the NIS
        per landmark read).
    counts : (N, T) array, optional
        Units in each value (landmarks read that step for the NIS); 1 by
        default. The average at a step is ``sum(values) / sum(counts)``.
    level : float

    Returns
    -------
    ConsistencyCheck
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 2:
        raise ValueError(f"values must be (runs, steps), got shape {values.shape}")
    counts = np.ones_like(values) if counts is None else np.asarray(counts, dtype=float)
    if counts.shape != values.shape:
        raise ValueError(f"counts {counts.shape} must match values {values.shape}")
    n = counts.sum(axis=0)
    use = n > 0
    avg = np.full(values.shape[1], np.nan)
    lo = np.full(values.shape[1], np.nan)
    hi = np.full(values.shape[1], np.nan)
    avg[use] = values[:, use].sum(axis=0) / n[use]
    lo[use], hi[use] = chi2_band(dof, n[use], level)
    total = n[use].sum()
    overall = float(values[:, use].sum() / total)
    olo, ohi = chi2_band(dof, total, level)
    inside = float(np.mean((avg[use] >= lo[use]) & (avg[use] <= hi[use])))
    return ConsistencyCheck(avg, lo, hi, inside, overall, float(olo), float(ohi), float(dof))
