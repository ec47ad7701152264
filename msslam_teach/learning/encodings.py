"""How a position is fed to the joist network: four input encodings (thesis §4.2, §4.3.4).

* :class:`ContinuousEncoding` — x and y scaled to [0, 1]: 2 inputs.
* :class:`BinaryEncoding` — the 1-in cell index of x and of y written in
  binary, 7 bits each for a 100-in room: 14 inputs. The position is rounded
  down to its cell first, so the resolution is 1 in (§4.3.1).
* :class:`BinEncoding` — one-hot 1-in bins for x and for y: 200 inputs.
* :class:`Bin1DEncoding` — one-hot 1-in bins of the coordinate *across* the
  joists, ``u = x sin θ + y cos θ`` (the coordinate Alg. 3 tests), after
  turning the map by the joist angle θ (§4.3.4): 100 inputs for an
  axis-aligned 100-in room. θ is given, or estimated from the readings with
  :func:`estimate_joist_angle` (the line-tracking idea of §4.3.4).

Each encoding knows the room size, checks that every point lies inside it,
and returns a ``float32`` tensor of shape ``(N, width)``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
import torch

ENCODINGS = ("continuous", "binary", "bin", "bin1d")
_EDGE = 1e-9


def _size(size):
    try:
        w, h = (float(size[0]), float(size[1]))
    except (TypeError, IndexError, ValueError):
        raise ValueError(f"size must be (width, height) in inches, got {size!r}") from None
    if not (np.isfinite(w) and np.isfinite(h) and w > 0 and h > 0):
        raise ValueError(f"size must be two finite numbers > 0, got {size!r}")
    return w, h


def _cell(cell):
    if isinstance(cell, bool) or not isinstance(cell, (int, float)) or not np.isfinite(cell) or cell <= 0:
        raise ValueError(f"cell must be a bin size > 0 in, got {cell!r}")
    return float(cell)


class Encoding(ABC):
    """Base class: validates positions and turns them into network inputs.

    Parameters
    ----------
    size : (float, float)
        Room width and height (in); every encoded point must lie in
        ``[0, width] x [0, height]``.
    """

    name = "encoding"

    def __init__(self, size):
        self.size = _size(size)

    @property
    @abstractmethod
    def width(self) -> int:
        """Number of network inputs."""

    def check(self, xy) -> np.ndarray:
        """``xy`` as a validated (N, 2) float array inside the room."""
        xy = np.asarray(xy, dtype=float)
        if xy.ndim == 1 and xy.shape == (2,):
            xy = xy[None, :]
        if xy.ndim != 2 or xy.shape[1] != 2:
            raise ValueError(f"positions must be an (N, 2) array of [x, y], got shape {xy.shape}")
        if len(xy) == 0:
            raise ValueError("no positions to encode (an empty data set)")
        finite = np.isfinite(xy).all(axis=1)
        if not finite.all():
            bad = int(np.flatnonzero(~finite)[0])
            raise ValueError(f"position {bad} is {xy[bad].tolist()}, not finite")
        w, h = self.size
        inside = (xy[:, 0] >= -_EDGE) & (xy[:, 0] <= w + _EDGE) & (xy[:, 1] >= -_EDGE) & (xy[:, 1] <= h + _EDGE)
        if not inside.all():
            bad = int(np.flatnonzero(~inside)[0])
            raise ValueError(f"position {bad} {xy[bad].tolist()} lies outside the {w:g} x {h:g} in map this {self.name} encoding was built for")
        return xy

    @abstractmethod
    def encode_numpy(self, xy) -> np.ndarray:
        """The encoded inputs as an (N, width) float array."""

    def encode(self, xy) -> torch.Tensor:
        """Network inputs for positions ``xy`` (N, 2) in inches -> (N, width) float32 tensor."""
        return torch.from_numpy(np.ascontiguousarray(self.encode_numpy(self.check(xy)), dtype=np.float32))

    def describe(self) -> dict:
        return {"encoding": self.name, "width": self.width, "size": list(self.size)}

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in self.describe().items() if k != 'encoding')})"


class ContinuousEncoding(Encoding):
    """x / width and y / height: 2 inputs in [0, 1] (thesis §4.2, "continuous")."""

    name = "continuous"

    @property
    def width(self) -> int:
        return 2

    def encode_numpy(self, xy):
        return xy / np.array(self.size)


def _cells(v, cell, n):
    """1-in (or ``cell``) bin index of each value, the far edge folded into the last bin."""
    return np.clip(np.floor(v / cell + _EDGE).astype(np.int64), 0, n - 1)


class BinaryEncoding(Encoding):
    """The cell index of x and of y in binary, most significant bit first (thesis §4.2).

    Parameters
    ----------
    size : (float, float)
    bits : int or None
        Bits per axis; by default just enough for the number of cells
        (7 for 100 cells). Too few bits for the room is an error.
    cell : float
        Resolution (in) the position is rounded down to before encoding.
    """

    name = "binary"

    def __init__(self, size, bits=None, cell: float = 1.0):
        super().__init__(size)
        self.cell = _cell(cell)
        self.cells = tuple(int(math.ceil(s / self.cell - 1e-9)) for s in self.size)
        need = max(1, int(math.ceil(math.log2(max(self.cells)))))
        if bits is None:
            bits = need
        if isinstance(bits, bool) or not isinstance(bits, (int, np.integer)) or bits < 1:
            raise ValueError(f"bits must be a whole number >= 1, got {bits!r}")
        if 2 ** int(bits) < max(self.cells):
            raise ValueError(
                f"bits={bits} per axis can count only {2 ** int(bits)} cells, but the {self.size[0]:g} x {self.size[1]:g} in map has {max(self.cells)} cells of {self.cell:g} in along an axis; use bits >= {need}"
            )
        self.bits = int(bits)

    @property
    def width(self) -> int:
        return 2 * self.bits

    def encode_numpy(self, xy):
        shifts = np.arange(self.bits - 1, -1, -1)
        ix = _cells(xy[:, 0], self.cell, self.cells[0])
        iy = _cells(xy[:, 1], self.cell, self.cells[1])
        return np.concatenate([(ix[:, None] >> shifts) & 1, (iy[:, None] >> shifts) & 1], axis=1).astype(np.float32)

    def describe(self):
        return {**super().describe(), "bits": self.bits, "cell": self.cell}


class BinEncoding(Encoding):
    """One-hot bins of ``cell`` inches for x and for y (thesis §4.2, "bins"): 200 inputs for 100 x 100 in."""

    name = "bin"

    def __init__(self, size, cell: float = 1.0):
        super().__init__(size)
        self.cell = _cell(cell)
        self.cells = tuple(int(math.ceil(s / self.cell - 1e-9)) for s in self.size)

    @property
    def width(self) -> int:
        return self.cells[0] + self.cells[1]

    def encode_numpy(self, xy):
        out = np.zeros((len(xy), self.width), dtype=np.float32)
        rows = np.arange(len(xy))
        out[rows, _cells(xy[:, 0], self.cell, self.cells[0])] = 1.0
        out[rows, self.cells[0] + _cells(xy[:, 1], self.cell, self.cells[1])] = 1.0
        return out

    def describe(self):
        return {**super().describe(), "cell": self.cell}


class Bin1DEncoding(Encoding):
    """One-hot bins of the coordinate across the joists (thesis §4.3.4).

    ``u = x sin θ + y cos θ`` is the coordinate Alg. 3 takes modulo the joist
    period, so the joist map depends on ``u`` alone; binning ``u`` turns a
    2-D map into a 1-D one and lets every reading along a joist teach the
    same bin. The bins span the range of ``u`` over the room's corners.

    Parameters
    ----------
    size : (float, float)
    angle : float
        Joist angle θ (rad), as in :class:`~msslam_teach.world.JoistLayout`:
        0 means joists parallel to x.
    cell : float
        Bin size (in).
    """

    name = "bin1d"

    def __init__(self, size, angle: float = 0.0, cell: float = 1.0):
        super().__init__(size)
        if isinstance(angle, bool) or not isinstance(angle, (int, float, np.floating)) or not np.isfinite(angle):
            raise ValueError(f"angle must be a finite joist angle in rad, got {angle!r}")
        self.angle = float(angle)
        self.cell = _cell(cell)
        w, h = self.size
        corners = np.array([[0, 0], [w, 0], [0, h], [w, h]], dtype=float)
        u = self._across(corners)
        self.low = float(u.min())
        span = float(u.max() - u.min())
        self.bins = max(1, int(math.ceil(span / self.cell - 1e-9)))

    def _across(self, xy):
        return xy[:, 0] * math.sin(self.angle) + xy[:, 1] * math.cos(self.angle)

    @property
    def width(self) -> int:
        return self.bins

    def encode_numpy(self, xy):
        out = np.zeros((len(xy), self.bins), dtype=np.float32)
        out[np.arange(len(xy)), _cells(self._across(xy) - self.low, self.cell, self.bins)] = 1.0
        return out

    def describe(self):
        return {**super().describe(), "angle": self.angle, "cell": self.cell}


def make_encoding(name: str, size, angle: float | None = None, **options) -> Encoding:
    """An encoding by name: ``continuous``, ``binary``, ``bin`` or ``bin1d`` (needs ``angle``)."""
    if name == "continuous":
        return ContinuousEncoding(size, **options)
    if name == "binary":
        return BinaryEncoding(size, **options)
    if name == "bin":
        return BinEncoding(size, **options)
    if name == "bin1d":
        if angle is None:
            raise ValueError("the bin1d encoding needs the joist angle (given, or from estimate_joist_angle)")
        return Bin1DEncoding(size, angle=angle, **options)
    raise ValueError(f"unknown encoding {name!r}; expected one of {', '.join(ENCODINGS)}")


def joist_runs(readings, threshold: float = 0.5) -> list[np.ndarray]:
    """Runs of consecutive joist hits (``reading > threshold``) in time order, as index arrays."""
    hit = np.asarray(readings, dtype=float) > threshold
    if not hit.any():
        return []
    edges = np.diff(np.concatenate([[0], hit.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [np.arange(a, b) for a, b in zip(starts, stops)]


class NoJoistRunError(ValueError):
    """The path never follows a joist far enough to estimate the joists' angle from it."""

    def __init__(self, min_length: float, longest: float):
        self.min_length, self.longest = float(min_length), float(longest)
        super().__init__(
            f"no run of consecutive joist hits is at least min_length={min_length:g} in long (longest {longest:.3g} in): "
            "the path never follows a joist; give the joist angle instead"
        )


def estimate_joist_angle(xy, readings, threshold: float = 0.5, min_length: float = 10.0, max_gap: int = 2) -> tuple[float, dict]:
    """Estimate the joist angle by line tracking (thesis §4.3.4).

    When the robot follows a joist for a while, its consecutive joist hits
    lie along that joist. The longest run of consecutive hits (short gaps of
    up to ``max_gap`` misses, from sensor noise, are bridged) is fitted with
    a straight line by principal components; the joists run along that line.
    A run that only crosses a joist is as long as the joist is wide, so runs
    shorter than ``min_length`` are not trusted.

    Parameters
    ----------
    xy : (N, 2) array
        Recorded positions in time order (in).
    readings : (N,) array
        Sensor values (1 joist, 0 none, plus noise).
    threshold : float
        Readings above it count as joist hits.
    min_length : float
        Shortest run (end to end, in) accepted as following a joist.
    max_gap : int
        Longest stretch of misses inside a run that is bridged.

    Returns
    -------
    angle : float
        Joist angle θ in ``[0, π)`` (rad), in the convention of
        :class:`~msslam_teach.world.JoistLayout` (0: joists parallel to x).
    info : dict
        ``length`` of the tracked run (in), ``samples`` in it, ``spread``
        (rms distance of its points from the fitted line, in).

    Raises
    ------
    ValueError
        If no run of hits is at least ``min_length`` long: the path never
        follows a joist, so give the angle instead.
    """
    xy = np.asarray(xy, dtype=float)
    r = np.asarray(readings, dtype=float)
    if xy.ndim != 2 or xy.shape[1] != 2 or r.shape != (len(xy),) or len(xy) == 0:
        raise ValueError(f"estimate_joist_angle needs (N, 2) positions and (N,) readings, got {xy.shape} and {r.shape}")
    hit = r > threshold
    # bridge short gaps of misses between hits (sensor noise inside a joist)
    bridged = hit.copy()
    for run in joist_runs(~hit, 0.5):
        if len(run) <= max_gap and run[0] > 0 and run[-1] < len(r) - 1:
            bridged[run] = True
    best, best_len = None, -1.0
    for run in joist_runs(bridged.astype(float), 0.5):
        pts = xy[run][hit[run]]
        if len(pts) < 3:
            continue
        length = float(np.hypot(*(pts.max(axis=0) - pts.min(axis=0))))
        if length > best_len:
            best, best_len = pts, length
    if best is None or best_len < min_length:
        raise NoJoistRunError(min_length, max(best_len, 0.0))
    centred = best - best.mean(axis=0)
    _, s, vt = np.linalg.svd(centred, full_matrices=False)
    dx, dy = vt[0]
    # joists parallel to direction (dx, dy): across-coordinate normal is (sin θ, cos θ) ⟂ (dx, dy)
    angle = float(np.mod(np.arctan2(-dy, dx), np.pi))
    spread = float(s[1] / np.sqrt(len(best))) if len(s) > 1 else 0.0
    return angle, {"length": best_len, "samples": int(len(best)), "spread": spread}
