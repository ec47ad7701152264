"""Fusing what several sensors say, one module for every filter (thesis §5.2.1, §6.1.2).

The grid filter fuses probability maps (one value per cell, Algs. 5 and 6),
the particle filter and FastSLAM fuse one likelihood per particle; all
three call :func:`fuse` or :func:`fuse_log` here, and the rules are written
once, in :func:`combine`, so a rule means the same thing in every filter. Each sensor ``s`` gives a likelihood ``l_s`` per cell
or particle (NaN where it has no opinion), and the per-sensor weight table
gives ``c_s`` (a missing sensor weighs 1):

============  ==========================================================
``product``   proper Bayes for independent readings, ``prod_s l_s^c_s``,
              computed in log space as ``sum_s c_s log l_s`` (a weight is
              an exponent that tempers a sensor).
``sum``       the thesis' *complete additive computation* (Alg. 5),
              ``sum_s l_s``; the table is not used.
``weighted``  Alg. 6 and the thesis' FastSLAM sum with its "centralized
              weighting map" (§6.1.2), ``sum_s c_s l_s``.
``mean``      ``sum_s l_s / n``, ``n`` the sensors with an opinion there:
              unweighted, as the sum is (the weighted version is
              ``weighted``).
``median``    the median of the ``l_s`` with an opinion; unweighted.
============  ==========================================================

The table enters ``weighted`` and ``product`` only; under those two rules a
sensor of weight 0 is switched off: it abstains everywhere. A NaN abstains
in its cell or particle under every rule; where every sensor abstains the
fused value is NaN, and each filter reads NaN as "no evidence" (the
particle keeps its weight, the grid cell gets a likelihood of 1, as a
product over no sensor would give).

``normalize="max"`` divides each sensor's values by their largest one before
fusing, so every sensor's best cell or particle scores 1: the thesis' cure
for sensors whose scales differ (§6.1.2, one sensor's LOW may be another's
HIGH). It changes nothing but a constant factor under ``product``, and is
skipped there. FastSLAM normalizes by default; the grid and the particle
filter do not.

The book shows where the rules agree (every sensor peaks at the robot) and
where they do not: a sum keeps the places where only *some* sensors agree, a
product only the places where *all* do, and one overconfident wrong sensor
vetoes the truth in a product but only adds a bump to a sum. Weights for
the grid come from a static table (:data:`STATIC_WEIGHTS`, Alg. 6) or are
computed per step from how informative each map is (:func:`dynamic_weights`).
"""

from __future__ import annotations

import warnings

import numpy as np

RULES = ("sum", "weighted", "mean", "median", "product")
"""The fusion rules, the same in the grid filter, the particle filter and FastSLAM."""

NORMALIZE = ("max", "none")
"""What happens to each sensor's values before fusing: nothing, or divide by their largest."""

TABLE_RULES = ("weighted", "product")
"""The rules that use the per-sensor weight table."""

STATIC_WEIGHTS = {"ir": 1.0, "joist": 0.5, "light": 1.0, "encoder": 1.0, "compass": 1.0, "gyro": 1.0}
"""Alg. 6's static table: how much each sensor's map counts in a weighted sum.

The joist map is half-weighted: it only halves the search space (thesis
§5.1.3.2) and is true at every joist alike, so on its own it says little."""


def check_weights(weights, names=None) -> dict:
    """A per-sensor weight table as ``{sensor: float >= 0}``; ``ValueError`` naming a bad entry.

    ``None`` is the empty table (every sensor weighs 1). With ``names``, the
    table is returned for those sensors, a missing one weighing 1.
    """
    if weights is None:
        weights = {}
    if not isinstance(weights, dict):
        raise ValueError(f"sensor weights must be a dict {{sensor: weight}}, got {type(weights).__name__}")
    out = {}
    for name, w in weights.items():
        if isinstance(w, bool) or not isinstance(w, (int, float, np.floating, np.integer)) or not np.isfinite(w):
            raise ValueError(f"weight of sensor '{name}' must be a finite number >= 0, got {w!r}")
        if w < 0:
            raise ValueError(f"weight of sensor '{name}' must be >= 0, got {w!r}")
        out[str(name)] = float(w)
    if names is None:
        return out
    return {str(n): out.get(str(n), 1.0) for n in names}


def _check(values, rule, normalize, log_input):
    """The sensors with an opinion somewhere: ``(names, arrays, full, shape)``, ``full[i]`` when sensor ``i`` has no NaN.

    One reduction per sensor (the hot path of the particle filter): the
    minimum of likelihoods (NaN and negatives show in it), the maximum of
    log-likelihoods (NaN and ``+inf``); an infinite likelihood is caught on
    the fused result (:func:`_infinite`).
    """
    if rule not in RULES:
        raise ValueError(f"fusion rule {rule!r} is not known; expected one of {', '.join(RULES)}")
    if normalize not in NORMALIZE:
        raise ValueError(f"fusion normalize {normalize!r} is not known; expected one of {', '.join(NORMALIZE)}")
    if not isinstance(values, dict):
        raise ValueError(f"fusion needs a dict {{sensor: array}}, got {type(values).__name__}")
    if not values:
        raise ValueError("fusion needs at least one sensor's values")
    names, arrays, full, shape = [], [], [], None
    for name, v in values.items():
        a = v if type(v) is np.ndarray and v.dtype == np.float64 else np.asarray(v, dtype=float)
        if shape is None:
            shape = a.shape
        elif a.shape != shape:
            raise ValueError(f"map of sensor '{name}' has shape {a.shape}, the others {shape}")
        if a.size == 0:
            raise ValueError(f"map of sensor '{name}' has zero cells")
        edge = a.max() if log_input else a.min()
        complete = edge == edge  # False: some NaN
        if not complete:
            if np.isnan(a).all():
                continue  # no opinion anywhere
            edge = np.nanmax(a) if log_input else np.nanmin(a)
        if log_input and edge == np.inf:
            raise ValueError(f"map of sensor '{name}' has infinite log-likelihoods; expected likelihoods >= 0 (log <= finite)")
        if not log_input and edge < 0:
            raise ValueError(f"map of sensor '{name}' has negative likelihoods (min {edge!r}); likelihoods must be >= 0")
        names.append(str(name))
        arrays.append(a)
        full.append(bool(complete))
    return names, arrays, full, shape


def _infinite(values, log_input, top) -> None:
    """``ValueError`` naming the sensor with an infinite likelihood, when the fused result's ``top`` is ``+inf``."""
    if top == np.inf and not log_input:
        for name, v in values.items():
            if np.any(np.asarray(v, dtype=float) == np.inf):
                raise ValueError(f"map of sensor '{name}' has infinite likelihoods; expected likelihoods >= 0 (log <= finite)")


def combine(values: dict, rule: str, weights=None, normalize: str = "none", log_input: bool = False):
    """The five rules, written once: every filter's fusion comes through here (via :func:`fuse` and :func:`fuse_log`).

    Returns
    -------
    value : ndarray
        The fused value: ``sum_s c_s log l_s`` for ``product`` (log space),
        the sum, weighted sum, mean or median of the likelihoods otherwise.
    is_log : bool
        True for ``product``.
    opinion : bool ndarray or None
        Where some sensor has an opinion (None: everywhere). Elsewhere
        ``value`` means nothing; :func:`fuse` and :func:`fuse_log` put NaN there.
    """
    names, arrays, full, shape = _check(values, rule, normalize, log_input)
    if rule in TABLE_RULES and weights:
        table = check_weights(weights, names)
        keep = [i for i, n in enumerate(names) if table[n] > 0]  # weight 0: switched off
        names, arrays, full = [names[i] for i in keep], [arrays[i] for i in keep], [full[i] for i in keep]
    else:
        table = dict.fromkeys(names, 1.0)
    if not arrays:
        return np.full(shape, np.nan), rule == "product", np.zeros(shape, dtype=bool)
    if rule == "product":
        out, opinion, everywhere = None, None, False
        with np.errstate(divide="ignore", invalid="ignore"):
            for name, a, complete in zip(names, arrays, full):  # a handful of sensors, each over every cell or particle
                la = a if log_input else np.log(a)
                c = table[name]
                if complete:
                    term = la if c == 1.0 else la * c
                    everywhere = True
                else:
                    ok = ~np.isnan(a)
                    term = np.where(ok, la * c, 0.0)
                    opinion = ok if opinion is None else opinion | ok
                if out is None:
                    out = term + 0.0  # a new array (0 + x, as a sum started at 0 would give)
                else:
                    out += term
        return out, True, None if everywhere else opinion
    stack = np.stack(arrays)  # (S, ...)
    has = ~np.isnan(stack)
    if log_input:
        if normalize == "max":
            top = np.where(has, stack, -np.inf).max(axis=tuple(range(1, stack.ndim)), keepdims=True)
            stack = stack - np.where(np.isfinite(top), top, 0.0)
        with np.errstate(invalid="ignore"):
            lin = np.where(has, np.exp(stack), np.nan)
    elif normalize == "max":
        top = np.where(has, stack, -np.inf).max(axis=tuple(range(1, stack.ndim)), keepdims=True)
        lin = stack / np.where(top > 0, top, 1.0)
    else:
        lin = stack
    if rule == "weighted":
        lin = lin * np.array([table[n] for n in names]).reshape((-1,) + (1,) * len(shape))
    opinion = None if all(full) else has.any(axis=0)
    if rule in ("sum", "weighted"):
        val = np.nansum(lin, axis=0)
    elif rule == "mean":
        count = has.sum(axis=0)
        val = np.nansum(lin, axis=0) / np.where(count > 0, count, 1)
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns
            val = np.nanmedian(lin, axis=0)
    return val, False, opinion


def fuse(values: dict, rule: str = "product", weights=None, normalize: str = "none", log_input: bool = False) -> np.ndarray:
    """Fuse per-sensor likelihoods into one likelihood per cell or particle.

    Parameters
    ----------
    values : dict of str -> ndarray
        One array per sensor, all of one shape: a probability map on a grid
        or one value per particle. Likelihoods ``>= 0`` (or log-likelihoods
        with ``log_input``); NaN abstains, and a sensor that is NaN
        everywhere is left out.
    rule : {"product", "sum", "weighted", "mean", "median"}
        See the module's table.
    weights : dict of str -> float, optional
        The per-sensor table ``c_s`` for ``weighted`` and ``product``
        (missing sensors weigh 1; weight 0 switches a sensor off).
    normalize : {"none", "max"}
        Divide each sensor's values by their largest before fusing.
    log_input : bool
        ``values`` are log-likelihoods (FastSLAM's sensors give those).

    Returns
    -------
    ndarray
        The fused likelihood, NaN where no sensor has an opinion. A
        likelihood counts only up to a constant factor; the ``product`` is
        returned scaled so that its largest value is 1 (it cannot
        underflow), the other rules as they are.

    Raises
    ------
    ValueError
        An unknown rule, a negative weight or likelihood, arrays of
        different shapes, an array of zero cells, no sensor at all.
    """
    val, is_log, opinion = combine(values, rule, weights, normalize, log_input)
    top = val.max() if opinion is None else np.max(val, where=opinion, initial=-np.inf)
    _infinite(values, log_input, top)
    if is_log:  # the product: scaled so that its largest value is 1, so it cannot underflow
        val = np.exp(val - (top if np.isfinite(top) else 0.0))
    return val if opinion is None else np.where(opinion, val, np.nan)


def fuse_log(values: dict, rule: str = "product", weights=None, normalize: str = "none", log_input: bool = False) -> np.ndarray:
    """:func:`fuse`, returning the fused *log*-likelihood (``-inf`` where it is 0, NaN where no sensor spoke).

    The ``product`` never leaves log space, so it cannot underflow however
    many sharp sensors are multiplied.
    """
    val, is_log, opinion = combine(values, rule, weights, normalize, log_input)
    if not log_input:
        _infinite(values, log_input, val.max() if opinion is None else np.max(val, where=opinion, initial=-np.inf))
    if not is_log:
        with np.errstate(divide="ignore"):
            val = np.log(val if opinion is None else np.where(opinion, val, 1.0))
    return val if opinion is None else np.where(opinion, val, np.nan)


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
