"""Corner extraction from an IR range scan (thesis §2.1.2.3).

Two extractors, both returning corners as robot-frame points ``(K, 2)``
(x ahead, y to the left, inches):

``window`` — the sliding-window angle test. For every sample, the vectors to
the sample ``window`` places to its left and to its right make an angle
(eq. 2.1, ``arccos(v_i . v_j / |v_i| |v_j|)``): 180° on a straight wall,
about 90° at a square corner. Samples whose angle is below the threshold
(120°, thesis §2.1.2.3) are corner candidates; the *inward search* then keeps,
from each run of neighbouring candidates, the one sample with the sharpest
angle. Computed for all beams at once.

``split_merge`` — split and merge line extraction: a run of samples is split
at the sample farthest from the chord between its ends until every sample is
within ``split_distance`` of its line; neighbouring lines that are nearly
collinear are merged again; a corner is where two neighbouring lines meet at
an angle sharper than the threshold, placed at the intersection of their
least-squares fits.

Either way the scan is first cut into *runs* of consecutive in-range beams
without a jump in range, so the free end of a wall seen against a far wall
(a range jump, not a bend) is never taken for a corner.
"""

from __future__ import annotations

import math

import numpy as np

from msslam_teach import checks
from msslam_teach.io.types import RangeScan

METHODS = ("window", "split_merge")


def check_scan(scan) -> RangeScan:
    """Validate an IR scan: a :class:`RangeScan` with no NaN and no negative range."""
    if not isinstance(scan, RangeScan):
        raise ValueError(f"an IR reading must hold a RangeScan, got {type(scan).__name__}")
    r = scan.ranges
    if (r >= 0).all() and np.isfinite(scan.angles).all():  # the usual case: inf passes, NaN and < 0 do not
        return scan
    if np.isnan(r).any():
        i = int(np.flatnonzero(np.isnan(r))[0])
        raise ValueError(f"IR scan range {i} is NaN; expected a distance in inches or inf (out of range)")
    if (r < 0).any():
        i = int(np.flatnonzero(r < 0)[0])
        raise ValueError(f"IR scan range {i} is {float(r[i])!r}; expected a distance >= 0 in or inf")
    if not np.all(np.isfinite(scan.angles)):
        i = int(np.flatnonzero(~np.isfinite(scan.angles))[0])
        raise ValueError(f"IR scan beam angle {i} is {float(scan.angles[i])!r}; expected a finite angle in radians")
    return scan


def scan_points(scan: RangeScan):
    """Robot-frame end points of in-range beams and the run each belongs to.

    Returns
    -------
    points : (N, 2) ndarray
    run : (N,) int ndarray
        Run label: consecutive beams with a finite range and no range jump.
    """
    x, y, run = _scan_xy(scan)
    return np.column_stack([x, y]), run


def _scan_xy(scan: RangeScan):
    """:func:`scan_points` as separate ``x``, ``y`` arrays (no stacking)."""
    ok = np.isfinite(scan.ranges)
    every = ok.all()
    a = scan.angles if every else scan.angles[ok]
    r = scan.ranges if every else scan.ranges[ok]
    x, y = r * np.cos(a), r * np.sin(a)
    if len(x) == 0:
        return x, y, np.zeros(0, dtype=int)
    step = np.hypot(x[1:] - x[:-1], y[1:] - y[:-1])
    spacing = a[1:] - a[:-1]
    np.abs(spacing, out=spacing)
    # a jump: far more than the beam spacing and the range noise explain
    limit = np.minimum(r[:-1], r[1:])
    limit *= 4.0
    limit *= spacing
    np.maximum(limit, 4.0, out=limit)
    jump = step > limit
    if not every:  # a run also ends where out-of-range beams were left out
        beam = ok.nonzero()[0]
        jump |= (beam[1:] - beam[:-1]) > 1
    run = np.zeros(len(x), dtype=np.intp)
    np.cumsum(jump, out=run[1:])
    return x, y, run


def window_angles(points: np.ndarray, run: np.ndarray, window: int):
    """Eq. 2.1 at every sample: the angle between the vectors to the samples
    ``window`` places either side (NaN where the window leaves the run)."""
    n = len(points)
    ang = np.full(n, np.nan)
    if n < 2 * window + 1:
        return ang
    i = np.arange(window, n - window)
    v1 = points[i - window] - points[i]
    v2 = points[i + window] - points[i]
    n1 = np.hypot(*v1.T)
    n2 = np.hypot(*v2.T)
    same = (run[i - window] == run[i]) & (run[i + window] == run[i])
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.einsum("ij,ij->i", v1, v2) / (n1 * n2)
    a = np.arccos(np.clip(cos, -1.0, 1.0))
    ang[i] = np.where(same & (n1 > 0) & (n2 > 0), a, np.nan)
    return ang


def smooth_points(points: np.ndarray, run: np.ndarray, half: int) -> np.ndarray:
    """Moving average of ``2 half + 1`` samples that never mixes two runs."""
    n = len(points)
    if half <= 0 or n == 0:
        return points
    i = np.arange(n)
    starts = np.concatenate([[0], np.flatnonzero(np.diff(run)) + 1])
    ends = np.append(starts[1:], n) - 1
    which = np.searchsorted(starts, i, side="right") - 1
    lo = np.maximum(i - half, starts[which])
    hi = np.minimum(i + half, ends[which])
    cs = np.vstack([np.zeros((1, 2)), np.cumsum(points, axis=0)])
    return (cs[hi + 1] - cs[lo]) / (hi - lo + 1)[:, None]


def _window_corners(points, run, window, threshold, min_arm, smooth):
    points = smooth_points(points, run, smooth)
    ang = window_angles(points, run, window)
    n = len(points)
    if n == 0:
        return np.zeros((0, 2))
    # arms must be long enough that range noise cannot fake a bend
    i = np.arange(n)
    lo = np.clip(i - window, 0, n - 1)
    hi = np.clip(i + window, 0, n - 1)
    arm = np.minimum(np.hypot(*(points[lo] - points).T), np.hypot(*(points[hi] - points).T))
    cand = np.isfinite(ang) & (ang < threshold) & (arm >= min_arm)
    if not cand.any():
        return np.zeros((0, 2))
    idx = np.flatnonzero(cand)
    # inward search: one corner per run of neighbouring candidates, at the sharpest angle
    starts = np.concatenate([[0], np.flatnonzero((np.diff(idx) > 1) | (np.diff(run[idx]) != 0)) + 1])
    groups = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, len(idx))))
    a = ang[idx]
    order = np.lexsort((a, groups))  # by group, then sharpest first
    first = order[np.concatenate([[0], np.flatnonzero(np.diff(groups[order])) + 1])]
    return points[idx[first]]


def _fit_line(p):
    """Total-least-squares line through points: (centroid, unit direction)."""
    c = p.mean(axis=0)
    q = p - c
    sxx, syy, sxy = q[:, 0] @ q[:, 0], q[:, 1] @ q[:, 1], q[:, 0] @ q[:, 1]
    # principal axis of the 2x2 scatter matrix, in closed form
    phi = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    return c, np.array([np.cos(phi), np.sin(phi)])


def _fit_lines(x, y, a, b):
    """:func:`_fit_line` for many index ranges ``[a_i, b_i]`` at once.

    Parameters
    ----------
    x, y : (N,) ndarray
        Point coordinates (in).
    a, b : sequence of int, length L
        First and last index of each range (inclusive; ranges may share ends).

    Returns
    -------
    cx, cy, dx, dy : (L,) ndarray
        Centroid and unit direction of each range's total-least-squares line.
    """
    a, b = np.asarray(a, dtype=np.intp), np.asarray(b, dtype=np.intp)
    n = b - a + 1
    seg = np.repeat(np.arange(len(a)), n)
    idx = np.arange(seg.size) + np.repeat(a - (np.cumsum(n) - n), n)  # the ranges' indices, concatenated
    px, py = x[idx], y[idx]
    # segment-wise sums by bincount (in sample order within each range)
    cx = np.bincount(seg, px) / n
    cy = np.bincount(seg, py) / n
    qx, qy = px - cx[seg], py - cy[seg]
    sxx, syy, sxy = np.bincount(seg, qx * qx), np.bincount(seg, qy * qy), np.bincount(seg, qx * qy)
    # principal axis of each 2x2 scatter matrix, in closed form
    phi = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    return cx, cy, np.cos(phi), np.sin(phi)


def _split(x, y, a, b, split_distance, min_points):
    """Recursive split of the run ``[a, b]`` (inclusive indices into ``x``, ``y``).

    Returns the pieces as sorted ``(first, last)`` index pairs; neighbouring
    pieces share their end sample. A run of a few hundred samples splits
    into a handful of pieces, so the cost is NumPy call overhead: each
    piece is tested with a few in-place array operations on a slice, its
    chord's ends read as Python floats.
    """
    stack, done = [(a, b)], []
    edge = min_points - 1  # candidate split samples: not within min_points of an end
    item_x, item_y = x.item, y.item
    while stack:
        a, b = stack.pop()
        if b - a + 1 < 2 * min_points:
            done.append((a, b))
            continue
        xa, ya = item_x(a), item_y(a)
        chx, chy = item_x(b) - xa, item_y(b) - ya
        length = math.hypot(chx, chy)
        lo, hi = a + edge, b - edge + 1
        # distances of the candidate samples only, from the chord a-b
        rx, ry = x[lo:hi] - xa, y[lo:hi] - ya
        if length < 1e-9:
            d = np.hypot(rx, ry)
            k = int(d.argmax())
            best = d.item(k)
        else:
            d = rx  # |cross product| with the chord, in place
            d *= chy
            ry *= chx
            d -= ry
            np.abs(d, out=d)
            # rounding is monotone, so the largest |cross| / length is the largest
            # distance: a piece that stays whole needs no division of the array
            best = d.item(int(d.argmax())) / length
            if best > split_distance:
                d /= length
                k = int(d.argmax())  # the first farthest sample, ties after rounding included
        if best > split_distance:
            k += lo
            stack.append((k, b))
            stack.append((a, k))
        else:
            done.append((a, b))
    return sorted(done)


_MERGE_COS = float(np.cos(np.deg2rad(10.0)))
"""Neighbouring lines closer than 10° to collinear are merged."""


def _sm_corners(x, y, run, threshold, split_distance, min_points, min_length):
    """Split and merge over every run of the points ``(x, y)`` (see the module docstring).

    The scan's few lines are handled as Python floats, and all first line
    fits are done at once (:func:`_fit_lines`): on a scan of a few hundred
    samples the cost is NumPy call overhead, not arithmetic.
    """
    n = len(x)
    if n == 0:
        return np.zeros((0, 2))
    cut = ((run[1:] != run[:-1]).nonzero()[0] + 1).tolist()
    pieces = []  # (first, last) over all runs, in scan order
    runs = []  # run number of each piece
    for r, (s, e) in enumerate(zip([0] + cut, cut + [n])):  # a few runs per scan
        if e - s < 2 * min_points:
            continue
        got = _split(x, y, s, e - 1, split_distance, min_points)
        pieces += got
        runs += [r] * len(got)
    if not pieces:
        return np.zeros((0, 2))
    item_x, item_y = x.item, y.item
    # a piece makes a line if it has enough samples and is long enough
    ok = [pb - pa + 1 >= min_points and math.hypot(item_x(pb) - item_x(pa), item_y(pb) - item_y(pa)) >= min_length for pa, pb in pieces]
    lines = [pc for pc, good in zip(pieces, ok) if good]
    fits = zip(*(f.tolist() for f in _fit_lines(x, y, *zip(*lines)))) if lines else iter(())
    corners = []
    # merge: neighbouring lines of a run that are nearly collinear become one
    merged, spans, owner = [], [], []
    for (pa, pb), r, good in zip(pieces, runs, ok):
        line = next(fits) if good else None
        if not good:
            merged.append(None)
        elif merged and owner[-1] == r and merged[-1] is not None and abs(merged[-1][2] * line[2] + merged[-1][3] * line[3]) > _MERGE_COS:
            a0 = spans[-1][0]
            c, d = _fit_line(np.column_stack([x[a0 : pb + 1], y[a0 : pb + 1]]))
            merged[-1] = (float(c[0]), float(c[1]), float(d[0]), float(d[1]))
            spans[-1] = (a0, pb)
            continue
        else:
            merged.append(tuple(line))
        spans.append((pa, pb))
        owner.append(r)
    for i in range(len(merged) - 1):
        l1, l2 = merged[i], merged[i + 1]
        if l1 is None or l2 is None or owner[i] != owner[i + 1]:
            continue
        c1x, c1y, d1x, d1y = l1
        c2x, c2y, d2x, d2y = l2
        # orient both directions away from the shared end
        e1x, e1y = item_x(spans[i][1]), item_y(spans[i][1])
        s2x, s2y = item_x(spans[i + 1][0]), item_y(spans[i + 1][0])
        if (e1x - c1x) * d1x + (e1y - c1y) * d1y > 0:
            d1x, d1y = -d1x, -d1y
        if (s2x - c2x) * d2x + (s2y - c2y) * d2y < 0:
            d2x, d2y = -d2x, -d2y
        # interior angle at the junction: 180° straight, 90° square
        interior = math.acos(min(1.0, max(-1.0, d1x * d2x + d1y * d2y)))
        if interior >= threshold:
            continue
        # the lines' intersection c1 + s d1 = c2 + t d2, by Cramer's rule
        det = d2x * d1y - d1x * d2y
        if abs(det) < 1e-6:
            corners.append((0.5 * (e1x + s2x), 0.5 * (e1y + s2y)))
            continue
        s = (d2x * (c2y - c1y) - d2y * (c2x - c1x)) / det
        corners.append((c1x + s * d1x, c1y + s * d1y))
    return np.array(corners, dtype=float).reshape(-1, 2)


def extract_corners(
    scan: RangeScan,
    method: str = "window",
    threshold: float = np.deg2rad(120.0),
    window: int = 10,
    min_arm: float = 3.0,
    smooth: int = 2,
    split_distance: float = 4.0,
    min_points: int = 5,
    min_length: float = 6.0,
) -> np.ndarray:
    """Corners seen in an IR scan, robot frame (thesis §2.1.2.3).

    Parameters
    ----------
    scan : RangeScan
        Beam angles relative to the heading, ranges in inches (``inf`` out of range).
    method : {"window", "split_merge"}
        The sliding-window angle test with inward search, or split and merge.
    threshold : float
        A bend sharper than this angle (rad) is a corner; 120° in the thesis.
    window : int
        Sliding window: samples from the middle sample to each end.
    min_arm : float
        Sliding window: both arms must be at least this long (in), so that
        range noise on nearly coincident samples cannot fake a bend.
    smooth : int
        Sliding window: average each sample with ``smooth`` neighbours either
        side (within its run) before the test; 0 is the plain thesis test.
    split_distance : float
        Split and merge: largest distance (in) of a sample from its line.
    min_points, min_length : int, float
        Split and merge: a line needs this many samples and this length (in).

    Returns
    -------
    (K, 2) ndarray
        Corner positions ``[x, y]`` in the robot frame, inches.

    Raises
    ------
    ValueError
        NaN or negative ranges, or an unknown method or bad parameter.
    """
    check_scan(scan)
    if method not in METHODS:
        raise ValueError(f"corner method {method!r} is not known; expected one of {', '.join(METHODS)}")
    checks.number("corner threshold", threshold, 0.0, np.pi, low_open=True, high_open=True, unit="rad")
    checks.whole("corner window", window, low=1, unit="samples")
    for name, v in (("min_arm", min_arm), ("split_distance", split_distance), ("min_length", min_length)):
        checks.non_negative(f"corner {name}", v, unit="in")
    checks.whole("corner min_points", min_points, low=2)
    if method == "window":
        points, run = scan_points(scan)
        return _window_corners(points, run, int(window), threshold, min_arm, int(smooth))
    x, y, run = _scan_xy(scan)
    return _sm_corners(x, y, run, threshold, split_distance, int(min_points), min_length)


def to_world(corners: np.ndarray, pose) -> np.ndarray:
    """Robot-frame corners ``(K, 2)`` to world coordinates from ``pose`` [x, y, theta]."""
    x, y, th = pose
    c, s = np.cos(th), np.sin(th)
    corners = np.asarray(corners, dtype=float).reshape(-1, 2)
    return np.column_stack([x + c * corners[:, 0] - s * corners[:, 1], y + s * corners[:, 0] + c * corners[:, 1]])
