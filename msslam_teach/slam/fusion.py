"""Fusing per-sensor particle weights into one (thesis §6.1.2, "Sensor Fusion").

Each sensor algorithm returns one weight per particle, NaN where it has no
opinion. The fusion rule turns the table of those weights into one
log-weight per particle:

``sum``     the thesis' choice, ``Σ_s c_s w_s`` ("mainly because its
            simplicity for visualization");
``mean``    ``Σ_s c_s w_s / Σ_s c_s`` over the sensors that have an opinion;
``median``  the (unweighted) median of ``c_s w_s``;
``product`` proper Bayes in log space, ``Σ_s c_s log w_s`` (the sensor
            weight is then an exponent that tempers a sensor).

``c_s`` is the central per-sensor weight table (§6.1.2: "a centralized
weighting map that scales each sensors weight by a fixed amount"). A NaN
abstains: it is left out of every rule. A particle on which every sensor
abstains gets NaN, which the weight filter treats as "no evidence".

The thesis points out that the scale of each sensor's weights matters to a
sum (one sensor's LOW may equal another's HIGH) and that normalising helps;
``normalize="max"`` divides each sensor's weights by their largest value
over the particles before fusing, so every sensor's best particle scores 1.
"""

from __future__ import annotations

import numpy as np

RULES = ("sum", "mean", "median", "product")
NORMALIZE = ("max", "none")


def check_sensor_weights(table) -> dict:
    """The central weight table as ``{sensor: float >= 0}``, or a ValueError naming the entry."""
    if table is None:
        return {}
    if not isinstance(table, dict):
        raise ValueError(f"sensor weights must be a dict {{sensor: weight}}, got {type(table).__name__}")
    out = {}
    for name, value in table.items():
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not np.isfinite(value) or value < 0:
            raise ValueError(f"sensor weight for {name!r} must be a finite number >= 0, got {value!r}")
        out[str(name)] = float(value)
    return out


def fuse_log_weights(log_weights: dict, rule: str = "sum", sensor_weights: dict | None = None, normalize: str = "max") -> np.ndarray:
    """Fuse per-sensor log-weights into one log-weight per particle.

    Parameters
    ----------
    log_weights : dict of str -> (P,) array
        ``log w_s`` of each sensor for each particle; NaN abstains, ``-inf``
        is weight 0.
    rule : str
        ``sum``, ``mean``, ``median`` or ``product`` (see the module docs).
    sensor_weights : dict, optional
        The central table ``c_s``; sensors not in it weigh 1.
    normalize : str
        ``max`` (each sensor's best particle scores 1 before fusing) or
        ``none``. Irrelevant to ``product``, where it only shifts all
        particles alike.

    Returns
    -------
    (P,) ndarray
        Fused log-weights; NaN for a particle on which every sensor
        abstained (and for every particle if ``log_weights`` is empty).
    """
    if rule not in RULES:
        raise ValueError(f"fusion rule must be one of {', '.join(RULES)}, got {rule!r}")
    if normalize not in NORMALIZE:
        raise ValueError(f"fusion normalize must be one of {', '.join(NORMALIZE)}, got {normalize!r}")
    table = check_sensor_weights(sensor_weights)
    if not log_weights:
        raise ValueError("fuse_log_weights needs at least one sensor's weights")
    names = list(log_weights)
    stack = np.vstack([np.asarray(log_weights[n], dtype=float).ravel() for n in names])  # (S, P)
    if np.any(stack == np.inf):
        bad = names[int(np.argwhere(stack == np.inf)[0, 0])]
        raise ValueError(f"sensor {bad!r} returned a weight of +inf; expected likelihoods >= 0 (log <= finite)")
    c = np.array([table.get(n, 1.0) for n in names])[:, None]
    has = ~np.isnan(stack)
    # drop sensors with weight 0 from the table: they abstain
    has &= c > 0
    if normalize == "max" and rule != "product":
        top = np.where(has, stack, -np.inf).max(axis=1, keepdims=True)
        top = np.where(np.isfinite(top), top, 0.0)
        stack = stack - top
    any_opinion = has.any(axis=0)
    if rule == "product":
        fused = np.where(has, c * stack, 0.0).sum(axis=0)
    else:
        with np.errstate(invalid="ignore"):
            lin = np.where(has, c * np.exp(stack), np.nan)
        if rule == "sum":
            val = np.nansum(lin, axis=0)
        elif rule == "mean":
            csum = np.where(has, c, 0.0).sum(axis=0)
            val = np.nansum(lin, axis=0) / np.where(csum > 0, csum, 1.0)
        else:
            with np.errstate(all="ignore"):
                import warnings

                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    val = np.nanmedian(lin, axis=0)
        with np.errstate(divide="ignore"):
            fused = np.log(np.where(any_opinion, val, 1.0))
    return np.where(any_opinion, fused, np.nan)


def fuse_weights(weights: dict, rule: str = "sum", sensor_weights: dict | None = None, normalize: str = "max") -> np.ndarray:
    """:func:`fuse_log_weights` for linear weights: returns fused *linear* weights.

    Parameters
    ----------
    weights : dict of str -> (P,) array
        Likelihoods ``w_s >= 0`` per sensor and particle, NaN abstains.

    Returns
    -------
    (P,) ndarray
        Fused weights (NaN where every sensor abstained). With
        ``normalize="max"`` the fused value of the sum rule lies in
        ``[0, Σ c_s]``.
    """
    logs = {}
    for name, w in weights.items():
        w = np.asarray(w, dtype=float)
        if np.any(w < 0):
            raise ValueError(f"sensor {name!r} returned a negative weight {w[w < 0][0]!r}; expected likelihoods >= 0 or NaN")
        with np.errstate(divide="ignore"):
            logs[name] = np.log(w)
    return np.exp(fuse_log_weights(logs, rule, sensor_weights, normalize))
