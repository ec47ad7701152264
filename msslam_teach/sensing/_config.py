"""Small validation helpers for the sensor-model configs."""

from __future__ import annotations

import numpy as np

from msslam_teach import checks


def positive(name: str, value, allow_zero: bool = False) -> float:
    """A finite number > 0 (>= 0 with ``allow_zero``): :func:`msslam_teach.checks.positive`."""
    return checks.non_negative(name, value) if allow_zero else checks.positive(name, value)


def fraction(name: str, value) -> float:
    """A number in [0, 1)."""
    return checks.fraction(name, value, low_open=False)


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
