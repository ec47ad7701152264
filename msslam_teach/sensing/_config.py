"""Small validation helpers for the sensor-model configs."""

from __future__ import annotations

import numpy as np


def positive(name: str, value, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) or not np.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if (value < 0) if allow_zero else (value <= 0):
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return float(value)


def fraction(name: str, value) -> float:
    v = positive(name, value, allow_zero=True)
    if v >= 1:
        raise ValueError(f"{name} must be in [0, 1), got {value!r}")
    return v


def bearing(value, what: str) -> float:
    """A finite angle in [-pi, pi], or ``ValueError`` naming ``what``."""
    if isinstance(value, bool):
        raise ValueError(f"{what} must be an angle in [-pi, pi] rad, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be an angle in [-pi, pi] rad, got {value!r}") from None
    if not np.isfinite(v) or abs(v) > np.pi + 1e-9:
        raise ValueError(f"{what} must be an angle in [-pi, pi] rad, got {value!r}")
    return v
