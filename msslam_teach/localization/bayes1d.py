"""The discrete Bayes filter on a line (thesis Alg. 1), for teaching.

A robot drives along a straight line across floor joists, carrying the
capacitive joist sensor (thesis §4.1, §5.1.3.2). Its belief is a histogram
over 1-inch cells of the line. Each step is the two lines of Alg. 1:

* **predict** (line 3, ``bel_bar = ∫ p(x | u, x') bel(x') dx'``): the belief
  is convolved with a *motion kernel* — a Gaussian centred on the measured
  displacement, as wide as the odometry's error;
* **update** (line 4, ``bel = eta p(z | x) bel_bar``): the belief is multiplied
  by the likelihood of the joist reading at every cell and normalized.

It is the classic corridor-with-doors example, with joists for doors: a
regular joist pattern leaves the belief ambiguous by one joist period until
something breaks the symmetry (the end of the line, an irregular board).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import convolve1d

from msslam_teach.localization.grid import ZeroPosteriorError


@dataclass(frozen=True)
class Line:
    """Cells along a line of floor.

    Parameters
    ----------
    expected : (N,) array
        The joist reading expected at each cell (1 over a joist, 0 not).
    cell : float
        Cell size, inches.
    """

    expected: np.ndarray
    cell: float = 1.0

    def __post_init__(self):
        e = np.asarray(self.expected, dtype=float)
        if e.ndim != 1 or e.size == 0:
            raise ValueError(f"a line needs a 1-D array of at least one cell, got shape {e.shape}")
        if not np.all(np.isfinite(e)):
            raise ValueError("a line's expected readings must be finite")
        if not (np.isfinite(self.cell) and self.cell > 0):
            raise ValueError(f"line cell must be > 0 in, got {self.cell!r}")
        object.__setattr__(self, "expected", e)

    @property
    def n(self) -> int:
        return int(self.expected.size)

    @property
    def positions(self) -> np.ndarray:
        """Cell centres, inches from the start of the line."""
        return (np.arange(self.n) + 0.5) * self.cell

    def expected_at(self, position) -> np.ndarray:
        """Expected reading at positions (in), from the cell they fall in."""
        i = np.clip(np.floor(np.asarray(position, dtype=float) / self.cell).astype(int), 0, self.n - 1)
        return self.expected[i]


def joist_line(layout, length: float = 100.0, cell: float = 1.0, x: float = 10.0) -> Line:
    """The line ``x = const`` of a room, ``length`` inches along +y, over ``layout``'s joists."""
    if not (np.isfinite(length) and length > 0):
        raise ValueError(f"line length must be > 0 in, got {length!r}")
    n = int(np.ceil(length / cell - 1e-9))
    y = (np.arange(n) + 0.5) * cell
    return Line(layout.is_joist(np.full(n, x), y).astype(float), cell)


def boards_line(starts, width: float = 2.0, length: float = 100.0, cell: float = 1.0) -> Line:
    """A line with boards of ``width`` beginning at ``starts`` (in): an irregular floor."""
    n = int(np.ceil(length / cell - 1e-9))
    y = (np.arange(n) + 0.5) * cell
    s = np.asarray(starts, dtype=float).reshape(-1, 1)
    return Line(((y[None, :] >= s) & (y[None, :] < s + width)).any(axis=0).astype(float), cell)


def motion_kernel_1d(shift: float, sigma: float, cell: float = 1.0, truncate: float = 4.0) -> np.ndarray:
    """``K[j]``: probability of moving ``j - h`` cells (``h = (len - 1) / 2``).

    A Gaussian centred on ``shift`` inches with standard deviation ``sigma``
    inches, evaluated at whole cells out to ``truncate`` sigmas and normalized.
    ``sigma = 0`` puts all the mass on the nearest cell.
    """
    if not np.isfinite(shift):
        raise ValueError(f"motion shift must be a finite number of inches, got {shift!r}")
    if not (np.isfinite(sigma) and sigma >= 0):
        raise ValueError(f"motion sigma must be a finite number >= 0 in, got {sigma!r}")
    h = int(np.ceil((abs(shift) + truncate * sigma) / cell)) + 1
    off = np.arange(-h, h + 1) * cell
    if sigma == 0:
        k = np.zeros(off.size)
        k[int(np.argmin(np.abs(off - shift)))] = 1.0
        return k
    k = np.exp(-0.5 * ((off - shift) / sigma) ** 2)
    return k / k.sum()


def predict_1d(belief, shift: float, sigma: float, cell: float = 1.0, cyclic: bool = False) -> np.ndarray:
    """Alg. 1 line 3: convolve the belief with the motion kernel.

    Parameters
    ----------
    belief : (N,) array
    shift : float
        Measured displacement, inches (positive = along the line).
    sigma : float
        Odometry error of this move, inches.
    cyclic : bool
        A closed corridor: mass leaving one end enters the other. Otherwise
        mass driven off the line is lost (the update renormalizes).

    Returns
    -------
    (N,) ndarray
    """
    b = _check_belief(belief)
    k = motion_kernel_1d(shift, sigma, cell)
    # convolve1d: out[i] = sum_j k[j] b[i - (j - h)], i.e. mass moves by j - h cells
    return convolve1d(b, k, mode="wrap" if cyclic else "constant", cval=0.0)


def joist_likelihood_1d(reading: float, expected, sigma: float = 0.25, floor: float = 0.05) -> np.ndarray:
    """``p(z | x)`` of a joist reading at every cell: ``floor + (1 - floor) N(z; h(x), sigma)``
    peaking at 1 (the same model as :class:`~msslam_teach.sensing.joist.JoistModel`)."""
    if isinstance(reading, bool) or not np.isfinite(reading):
        raise ValueError(f"joist reading must be a finite number, got {reading!r}")
    if not (np.isfinite(sigma) and sigma > 0):
        raise ValueError(f"sensor sigma must be > 0, got {sigma!r}")
    if not (0 <= floor < 1):
        raise ValueError(f"likelihood floor must be in [0, 1), got {floor!r}")
    e = np.asarray(expected, dtype=float)
    return floor + (1.0 - floor) * np.exp(-0.5 * ((float(reading) - e) / sigma) ** 2)


def update_1d(belief, likelihood) -> np.ndarray:
    """Alg. 1 line 4: multiply by the likelihood and normalize.

    Raises
    ------
    ZeroPosteriorError
        If the product is zero everywhere (a reading the belief rules out).
    ValueError
        Negative or mismatched likelihoods.
    """
    b = _check_belief(belief)
    lk = np.asarray(likelihood, dtype=float)
    if lk.shape != b.shape:
        raise ValueError(f"likelihood has shape {lk.shape}, the belief {b.shape}")
    if np.any(~np.isfinite(lk)) or np.any(lk < 0):
        raise ValueError("likelihood must be finite and >= 0 in every cell")
    post = b * lk
    total = post.sum()
    if total <= 0:
        raise ZeroPosteriorError(f"posterior is zero everywhere (sum {float(total)!r}): the reading rules out every cell the belief allowed")
    return post / total


def _check_belief(belief) -> np.ndarray:
    b = np.asarray(belief, dtype=float)
    if b.ndim != 1 or b.size == 0:
        raise ValueError(f"belief must be a 1-D array of at least one cell, got shape {b.shape}")
    if np.any(~np.isfinite(b)) or np.any(b < 0):
        raise ValueError("belief must be finite and >= 0 in every cell")
    return b


@dataclass
class LineRun:
    """A simulated drive along a line and the filter's beliefs.

    Attributes
    ----------
    truth : (T,) array
        True position after each step, in.
    moves : (T,) array
        Measured displacement of each step (the odometry), in.
    readings : (T,) array
        Joist reading after each step.
    beliefs : (T + 1, N) array
        The belief before the first step and after each step.
    """

    truth: np.ndarray
    moves: np.ndarray
    readings: np.ndarray
    beliefs: np.ndarray | None = None

    def estimates(self, line: Line) -> np.ndarray:
        """Arg-max position after each step, in."""
        return line.positions[np.argmax(self.beliefs[1:], axis=1)]

    def errors(self, line: Line) -> np.ndarray:
        return np.abs(self.estimates(line) - self.truth)


def simulate_line(line: Line, steps: int, rng, start: float = 5.0, step: float = 2.0, motion_sigma: float = 0.5, sensor_sigma: float = 0.0) -> LineRun:
    """Drive ``steps`` moves of ``step`` in from ``start``, reporting noisy odometry
    (sigma ``motion_sigma`` in per move) and joist readings (noise ``sensor_sigma``).

    The robot stops at the end of the line. Same generator, same run.
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    length = line.n * line.cell
    if not 0 <= start < length:
        raise ValueError(f"start must be on the line [0, {length:g}) in, got {start!r}")
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f"steps must be a whole number >= 1, got {steps!r}")
    x = float(start)
    truth, moves, readings = [], [], []
    for _ in range(int(steps)):  # a handful of teaching steps
        true_step = min(step, length - 1e-6 - x)
        x += true_step
        moves.append(true_step + rng.normal(0.0, motion_sigma))
        truth.append(x)
        readings.append(float(line.expected_at(x)) + sensor_sigma * rng.normal())
    return LineRun(np.asarray(truth), np.asarray(moves), np.asarray(readings))


def run_bayes1d(
    line: Line, run: LineRun, motion_sigma: float = 0.5, sensor_sigma: float = 0.25, sensor_on: bool = True, prior=None, floor: float = 0.05
) -> LineRun:
    """Filter a :class:`LineRun` with Alg. 1; fills and returns ``run.beliefs``.

    Parameters
    ----------
    motion_sigma, sensor_sigma : float
        The noise the *filter* assumes (it may differ from the truth).
    sensor_on : bool
        False: predict only (the belief just spreads).
    prior : (N,) array, optional
        Initial belief; uniform (unknown start) by default.
    """
    b = np.full(line.n, 1.0 / line.n) if prior is None else _check_belief(prior) / np.sum(prior)
    out = [b]
    for move, z in zip(run.moves, run.readings):
        b = predict_1d(b, move, motion_sigma, line.cell)
        if sensor_on:
            b = update_1d(b, joist_likelihood_1d(z, line.expected, sensor_sigma, floor))
        else:
            b = b / b.sum()
        out.append(b)
    run.beliefs = np.asarray(out)
    return run
