"""Fusing sensor probability maps (thesis §5.2.1, Algs. 5 and 6).

The thesis' *complete additive computation* (Alg. 5) sums the probability
maps of every sensor; Alg. 6 multiplies each map by a confidence weight
first. Proper Bayes would instead *multiply* the likelihoods of independent
readings; :func:`fuse` offers both (and the mean and median), so the book can
show where they agree — every sensor peaks at the robot — and where they do
not: a sum keeps the places where only *some* sensors agree, a product keeps
only the places where *all* do, and one overconfident wrong sensor vetoes the
truth in a product but only adds a bump to a sum.

Conventions: maps are arrays of one shape (a grid's ``shape``); a map that is
entirely NaN is a sensor with no opinion and is skipped, and a NaN cell
abstains in that cell. Weights come from a per-sensor table
(:data:`STATIC_WEIGHTS`, Alg. 6's static weights) or are computed per step
from how informative each map is (:func:`dynamic_weights`).
"""

from __future__ import annotations

import numpy as np

RULES = ("sum", "weighted", "mean", "median", "product")

STATIC_WEIGHTS = {"ir": 1.0, "joist": 0.5, "light": 1.0, "encoder": 1.0, "compass": 1.0, "gyro": 1.0}
"""Alg. 6's static table: how much each sensor's map counts in a weighted sum.

The joist map is half-weighted: it only halves the search space (thesis
§5.1.3.2) and is true at every joist alike, so on its own it says little."""


def check_weights(weights, names) -> dict:
    """Weights for ``names`` from a table (missing names get 1); ``ValueError`` on a weight < 0."""
    weights = {} if weights is None else dict(weights)
    out = {}
    for name in names:
        w = weights.get(name, 1.0)
        if isinstance(w, bool) or not isinstance(w, (int, float, np.floating, np.integer)) or not np.isfinite(w):
            raise ValueError(f"weight of sensor '{name}' must be a finite number >= 0, got {w!r}")
        if w < 0:
            raise ValueError(f"weight of sensor '{name}' must be >= 0, got {w!r}")
        out[name] = float(w)
    return out


def _stack(maps: dict):
    """The maps that have an opinion, stacked ``(S, ...)``, and their names."""
    if not isinstance(maps, dict):
        raise ValueError(f"maps must be a dict {{sensor: array}}, got {type(maps).__name__}")
    names, arrays, shape = [], [], None
    for name, m in maps.items():
        a = np.asarray(m, dtype=float)
        if shape is None:
            shape = a.shape
        elif a.shape != shape:
            raise ValueError(f"map of sensor '{name}' has shape {a.shape}, the others {shape}")
        if a.size == 0:
            raise ValueError(f"map of sensor '{name}' has zero cells")
        if np.all(np.isnan(a)):
            continue  # no opinion
        if np.any(a[~np.isnan(a)] < 0):
            raise ValueError(f"map of sensor '{name}' has negative likelihoods (min {np.nanmin(a)!r}); likelihoods must be >= 0")
        if np.any(np.isinf(a)):
            raise ValueError(f"map of sensor '{name}' has infinite likelihoods")
        names.append(name)
        arrays.append(a)
    return names, arrays, shape


def fuse(maps: dict, rule: str = "sum", weights=None) -> np.ndarray:
    """Fuse sensor probability maps into one (thesis Algs. 5, 6).

    Parameters
    ----------
    maps : dict of str -> ndarray
        One probability map per sensor, all of one shape.
    rule : {"sum", "weighted", "mean", "median", "product"}
        ``sum``: Alg. 5, ``M = sum_S M_S``. ``weighted``: Alg. 6,
        ``M = sum_S w_S M_S``. ``mean`` / ``median``: cell-wise over sensors.
        ``product``: proper Bayes, ``M ∝ prod_S M_S^{w_S}`` computed in log
        space and scaled so its largest cell is 1 (so it cannot underflow).
    weights : dict of str -> float, optional
        Per-sensor weights (``weighted`` and ``product``; default 1 each).

    Returns
    -------
    ndarray
        The fused map. With no sensor having an opinion: all ones for
        ``product`` (a uniform likelihood), zeros for the sums.

    Raises
    ------
    ValueError
        An unknown rule, a negative weight or likelihood, maps of different
        shapes, a map of zero cells.
    """
    if rule not in RULES:
        raise ValueError(f"fusion rule {rule!r} is not known; expected one of {', '.join(RULES)}")
    names, arrays, shape = _stack(maps)
    w = check_weights(weights, list(maps))
    if shape is None:
        raise ValueError("fuse needs at least one map")
    if not arrays:
        return np.ones(shape) if rule == "product" else np.zeros(shape)
    if rule == "product":
        lg = fuse_log(maps, weights)
        return np.exp(lg - _safe_max(lg))
    stack = np.stack(arrays)
    if rule in ("sum", "weighted"):
        ws = np.array([w[n] if rule == "weighted" else 1.0 for n in names]).reshape((-1,) + (1,) * len(shape))
        return np.nansum(stack * ws, axis=0)
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            out = np.nanmean(stack, axis=0) if rule == "mean" else np.nanmedian(stack, axis=0)
    return np.nan_to_num(out, nan=0.0)


def _safe_max(a):
    m = np.max(a)
    return m if np.isfinite(m) else 0.0


def fuse_log(maps: dict, weights=None) -> np.ndarray:
    """The product rule in log space: ``sum_S w_S log M_S`` (NaN abstains; ``-inf`` where a map is 0)."""
    names, arrays, shape = _stack(maps)
    w = check_weights(weights, list(maps))
    if shape is None:
        raise ValueError("fuse_log needs at least one map")
    out = np.zeros(shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        for name, a in zip(names, arrays):  # a handful of sensors
            if w[name] == 0:
                continue
            la = np.log(a) * w[name]
            out += np.where(np.isnan(a), 0.0, la)
    return out


def map_sharpness(m: np.ndarray) -> float:
    """How much a map says, in [0, 1]: ``1 - H(p) / log(N)`` for the map,
    less its smallest value, normalized to a distribution ``p`` over its
    ``N`` cells.

    The constant part of a map (a model's floor) says nothing about where the
    robot is, so it is removed first. A uniform map scores 0; a map
    concentrated on one cell scores 1. NaN (no opinion) scores 0.
    """
    a = np.asarray(m, dtype=float)
    if a.size == 0:
        raise ValueError("a map of zero cells has no sharpness")
    if np.all(np.isnan(a)) or a.size == 1:
        return 0.0
    a = np.where(np.isnan(a), np.nanmin(a), a)
    a = a - a.min()
    total = a.sum()
    if total <= 0:
        return 0.0
    p = a.ravel() / total
    nz = p[p > 0]
    h = float(-(nz * np.log(nz)).sum())
    return float(np.clip(1.0 - h / np.log(a.size), 0.0, 1.0))


def dynamic_weights(maps: dict, base=None, quality=None) -> dict:
    """Alg. 6's dynamic weights: ``w_S = base_S * quality_S * sharpness(M_S)``.

    Parameters
    ----------
    maps : dict of str -> ndarray
        This step's probability maps.
    base : dict, optional
        The static table (default :data:`STATIC_WEIGHTS`).
    quality : dict of str -> float in [0, 1], optional
        Confidence in each sensor's *map* (thesis §5.2.1.2: do the joists fit
        the model, is the beacon visible from here, how well trained is a
        learned map); default 1.

    Returns
    -------
    dict of str -> float
    """
    base = check_weights(STATIC_WEIGHTS if base is None else base, list(maps))
    q = check_weights(quality, list(maps))
    for name, v in q.items():
        if v > 1:
            raise ValueError(f"map quality of sensor '{name}' must be in [0, 1], got {v!r}")
    return {name: base[name] * q[name] * map_sharpness(m) for name, m in maps.items()}


def light_quality(world, max_range: float, grid) -> float:
    """Map quality of the light sensor: the fraction of the room's cells
    within ``max_range`` of the beacon (0 without a beacon)."""
    if world.beacon is None:
        return 0.0
    p = grid.planar().cell_poses(0.0)
    return float(np.mean(np.hypot(p[:, 0] - world.beacon[0], p[:, 1] - world.beacon[1]) <= max_range))


def joist_quality(model, grid) -> float:
    """Map quality of a joist model: how often its expected reading agrees
    with the true layout over the grid's cells (1 for the true layout; lower
    for a half-trained learned map)."""
    p = grid.planar().cell_poses(0.0)
    truth = model.world.joists.is_joist(p[:, 0], p[:, 1])
    return float(np.mean((model.expected(p[:, :2]) > 0.5) == truth))


def argmax_estimate(m: np.ndarray, grid) -> np.ndarray:
    """The cell with the largest value, as ``[x, y]`` (2-D) or ``[x, y, theta]`` (3-D).

    Raises
    ------
    ValueError
        If the map has no finite positive cell (nothing to pick).
    """
    a = _check_map(m, grid)
    k = int(np.argmax(a))
    return _cell_position(np.unravel_index(k, a.shape), grid)


def _check_map(m, grid):
    a = np.asarray(m, dtype=float)
    if a.shape != grid.shape:
        raise ValueError(f"map has shape {a.shape}, the grid {grid.shape}")
    a = np.where(np.isfinite(a), a, -np.inf)
    if not np.any(a > 0):
        raise ValueError("map has no cell with a positive value: there is no estimate to take")
    return a


def _cell_position(idx, grid):
    if grid.n_theta == 0:
        iy, ix = idx
        return np.array([grid.xs[ix], grid.ys[iy]])
    it, iy, ix = idx
    return np.array([grid.xs[ix], grid.ys[iy], grid.thetas[it]])


def weighted_argmax_estimate(m: np.ndarray, grid, radius: int = 2) -> np.ndarray:
    """Neighbour-weighted arg-max (thesis §5.2.1): the mean of the cells within
    ``radius`` cells of the arg-max, weighted by their values (headings on a
    3-D grid averaged on the circle, over all headings of those cells).

    It moves the estimate off the cell grid and ignores far-away outliers
    that a plain mean would average in.
    """
    if isinstance(radius, bool) or not isinstance(radius, (int, np.integer)) or radius < 0:
        raise ValueError(f"radius must be a whole number of cells >= 0, got {radius!r}")
    a = _check_map(m, grid)
    idx = np.unravel_index(int(np.argmax(a)), a.shape)
    iy, ix = idx[-2], idx[-1]
    y0, y1 = max(0, iy - radius), min(grid.ny, iy + radius + 1)
    x0, x1 = max(0, ix - radius), min(grid.nx, ix + radius + 1)
    patch = np.maximum(a[..., y0:y1, x0:x1], 0.0)
    if grid.n_theta:
        # neighbours in heading too, wrapping round
        it = idx[0]
        ks = np.arange(it - radius, it + radius + 1) % grid.n_theta
        patch = patch[ks]
    total = patch.sum()
    xy_w = patch.sum(axis=0) if grid.n_theta else patch
    x = float((xy_w.sum(axis=0) * grid.xs[x0:x1]).sum() / total)
    y = float((xy_w.sum(axis=1) * grid.ys[y0:y1]).sum() / total)
    if grid.n_theta == 0:
        return np.array([x, y])
    tw = patch.sum(axis=(1, 2))
    th = grid.thetas[ks]
    theta = float(np.arctan2((tw * np.sin(th)).sum(), (tw * np.cos(th)).sum()))
    return np.array([x, y, theta])


ESTIMATORS = {"argmax": argmax_estimate, "weighted": weighted_argmax_estimate}
