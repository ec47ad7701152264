"""Plane geometry used by the world and the sensors: angles and ray casting.

Everything here is vectorized: a ray cast takes every beam against every wall
in one broadcast, so a 180-beam scan against a map of a dozen walls is one
NumPy expression, never a Python loop over beams (book chapter *The simulated
world*).
"""

from __future__ import annotations

import numpy as np


def wrap_angle(angle):
    """Wrap angles to the interval [-pi, pi).

    Parameters
    ----------
    angle : float or array
        Angles in radians.

    Returns
    -------
    float or ndarray
        The same angles, wrapped.
    """
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def ray_cast(origin, angles, walls, max_range=np.inf):
    """Distance from ``origin`` along each of ``angles`` to the nearest wall.

    Solves ``origin + t * d = a + s * (b - a)`` for every beam and every wall
    at once, keeping hits with ``t > 0`` and ``0 <= s <= 1``.

    Parameters
    ----------
    origin : (2,) or (B, 2) array
        Ray start point(s), inches. One origin for all beams, or one per beam.
    angles : (B,) array
        World-frame beam directions, radians (counter-clockwise from +x).
    walls : (W, 4) array
        Wall segments ``[x1, y1, x2, y2]``.
    max_range : float
        Hits farther than this are reported as ``inf`` (out of range).

    Returns
    -------
    (B,) ndarray
        Distance to the first wall along each beam; ``inf`` where no wall is
        hit within ``max_range``.
    """
    angles = np.atleast_1d(np.asarray(angles, dtype=float))
    origin = np.asarray(origin, dtype=float)
    walls = np.asarray(walls, dtype=float).reshape(-1, 4)
    if origin.ndim == 1:
        origin = np.broadcast_to(origin, (angles.size, 2))
    dx = np.cos(angles)[:, None]  # (B, 1)
    dy = np.sin(angles)[:, None]
    ax, ay = walls[None, :, 0], walls[None, :, 1]  # (1, W)
    ex, ey = walls[None, :, 2] - ax, walls[None, :, 3] - ay
    ox, oy = origin[:, 0:1], origin[:, 1:2]  # (B, 1)
    denom = dx * ey - dy * ex  # cross(d, e)
    wx, wy = ax - ox, ay - oy
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (wx * ey - wy * ex) / denom
        s = (wx * dy - wy * dx) / denom
    hit = (np.abs(denom) > 1e-12) & (t > 1e-9) & (s >= -1e-9) & (s <= 1 + 1e-9)
    t = np.where(hit, t, np.inf)
    dist = t.min(axis=1)
    dist[dist > max_range] = np.inf
    return dist


def segments_intersect(p, q, walls):
    """Whether the segment p→q crosses any of ``walls``.

    Parameters
    ----------
    p, q : (2,) arrays
        Segment end points.
    walls : (W, 4) array
        Wall segments.

    Returns
    -------
    bool
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    length = float(np.hypot(*(q - p)))
    if length == 0.0:
        return False
    angle = np.arctan2(q[1] - p[1], q[0] - p[0])
    return bool(np.isfinite(ray_cast(p, [angle], walls, max_range=length))[0])


def point_segment_distance(points, walls):
    """Distance from each point to the nearest of ``walls``.

    Parameters
    ----------
    points : (N, 2) array
    walls : (W, 4) array

    Returns
    -------
    (N,) ndarray
    """
    points = np.atleast_2d(np.asarray(points, dtype=float))
    walls = np.asarray(walls, dtype=float).reshape(-1, 4)
    a = walls[None, :, 0:2]
    e = walls[None, :, 2:4] - walls[None, :, 0:2]
    rel = points[:, None, :] - a
    lens = np.maximum((e**2).sum(-1), 1e-12)
    s = np.clip((rel * e).sum(-1) / lens, 0.0, 1.0)
    closest = a + s[..., None] * e
    return np.sqrt(((points[:, None, :] - closest) ** 2).sum(-1)).min(axis=1)
