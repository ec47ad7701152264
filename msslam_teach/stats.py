"""Statistics over seeds: mean, median and a 95% confidence interval, paired differences.

The thesis reports single runs (Table 6.1); the book reports every figure
over seeds, with a Student-t interval for the mean and paired differences
when two configurations ran on the same seeds (the simulator's per-sensor
noise streams keep such pairs paired). :func:`msslam_teach.experiments.sweep.sweep`
produces the per-seed rows; these functions only summarize numbers, so
every layer may use them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def summarize(values, confidence: float = 0.95) -> dict:
    """Mean, median, standard deviation and a t-interval for the mean.

    Parameters
    ----------
    values : sequence of float
    confidence : float
        Coverage of the interval, 0.95 by default.

    Returns
    -------
    dict
        ``n, mean, median, std, ci_low, ci_high, min, max``. With one value
        the interval is that value.
    """
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ValueError("cannot summarize an empty list of values")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"values must be finite, got {x[~np.isfinite(x)][:3].tolist()}")
    mean = float(x.mean())
    if x.size > 1:
        from scipy import stats  # imported here: SciPy's statistics take a second to import

        sem = float(x.std(ddof=1) / np.sqrt(x.size))
        half = float(stats.t.ppf(0.5 + confidence / 2, x.size - 1) * sem)
        std = float(x.std(ddof=1))
    else:
        half, std = 0.0, 0.0
    return {
        "n": int(x.size),
        "mean": mean,
        "median": float(np.median(x)),
        "std": std,
        "ci_low": mean - half,
        "ci_high": mean + half,
        "min": float(x.min()),
        "max": float(x.max()),
    }


def paired_difference(a, b, confidence: float = 0.95) -> dict:
    """Summary of ``a - b`` over paired runs (same seeds), with a t-interval."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired samples differ in length: {a.size} vs {b.size}")
    out = summarize(a - b, confidence)
    if a.size > 1 and np.any(a != b):
        from scipy import stats

        out["p_value"] = float(stats.ttest_rel(a, b).pvalue)
    else:
        out["p_value"] = 1.0
    return out


@dataclass
class SweepResult:
    """Per-seed rows and a summary of each numeric metric."""

    seeds: list
    rows: list
    summary: dict = field(default_factory=dict)

    def values(self, metric: str) -> np.ndarray:
        return np.asarray([row[metric] for row in self.rows], dtype=float)

    def to_dict(self) -> dict:
        return {"seeds": list(self.seeds), "rows": self.rows, "summary": self.summary}


__all__ = ["summarize", "paired_difference", "SweepResult"]
