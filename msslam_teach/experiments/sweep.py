"""Many seeds, proper statistics: mean, median and a 95% confidence interval.

The thesis reports single runs (Table 6.1); the book reports every figure
over seeds, with a Student-t interval for the mean and paired differences
when two configurations ran on the same seeds (the simulator's per-sensor
noise streams keep such pairs paired).
"""

from __future__ import annotations

import os
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from scipy import stats
from tqdm.auto import tqdm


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


def default_executor(max_workers: int | None = None) -> Executor:
    """A process pool with one worker per core (2 on the course machines)."""
    return ProcessPoolExecutor(max_workers=max_workers or min(4, os.cpu_count() or 1))


def sweep(task, seeds, executor: Executor | str | None = None, progress: bool = False, metrics=None) -> SweepResult:
    """Run ``task(seed)`` for every seed and summarize the metrics.

    Parameters
    ----------
    task : callable
        ``task(seed) -> dict`` of metrics; must be picklable for a process
        pool (a module-level function or a dataclass instance with
        ``__call__``).
    seeds : iterable of int
    executor : concurrent.futures.Executor, "serial", or None
        Where to run: None makes a process pool (closed afterwards); any
        ``Executor`` you pass (a cluster's, say) is used and left open;
        ``"serial"`` runs in this process.
    progress : bool
        Show a tqdm bar.
    metrics : list of str, optional
        Which keys to summarize; by default every numeric one.
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("a sweep needs at least one seed")
    if executor == "serial":
        rows = [task(s) for s in tqdm(seeds, disable=not progress, desc="seeds")]
    else:
        own = executor is None
        pool = default_executor() if own else executor
        try:
            futures = [pool.submit(task, s) for s in seeds]
            rows = [f.result() for f in tqdm(futures, disable=not progress, desc="seeds")]
        finally:
            if own:
                pool.shutdown()
    for seed, row in zip(seeds, rows):
        row.setdefault("seed", seed)
    keys = metrics or [k for k, v in rows[0].items() if k != "seed" and isinstance(v, (int, float)) and not isinstance(v, bool)]
    summary = {k: summarize([row[k] for row in rows]) for k in keys}
    return SweepResult(seeds=seeds, rows=rows, summary=summary)
