"""Many seeds, proper statistics: mean, median and a 95% confidence interval.

The thesis reports single runs (Table 6.1); the book reports every figure
over seeds, with a Student-t interval for the mean and paired differences
when two configurations ran on the same seeds (the simulator's per-sensor
noise streams keep such pairs paired).

A sweep streams its seeds: it keeps only a few tasks in flight (twice the
workers), so memory does not grow with the number of seeds beyond the small
per-seed rows, and a tqdm bar on standard error counts the finished seeds.
The number of seeds one sweep may run is capped at :data:`MAX_SEEDS`,
checked here by :func:`check_seed_count` for the library and the command
line alike.

This is the library's one sweep: every many-seed figure (the PF and SLAM
tables, the joist-learning seeds, the kidnap trials) is ``sweep(task,
seeds)`` over a picklable ``seed -> metrics`` task, usually
:class:`~msslam_teach.experiments.runner.ExperimentTask` around a named
experiment. The statistics (:func:`summarize`, :func:`paired_difference`,
:class:`SweepResult`) live in :mod:`msslam_teach.stats`, below the filters,
and are named here too.
"""

from __future__ import annotations

import itertools
import os
from collections import deque
from concurrent.futures import Executor, ProcessPoolExecutor

import numpy as np

from msslam_teach.errors import UserError
from msslam_teach.stats import SweepResult, paired_difference, summarize

MAX_SEEDS = 10_000
"""The most seeds one sweep runs. Table 6.1 takes about 5 s of CPU per seed
(six configurations), so 10,000 seeds are already about a week of one core,
and a 95% interval over them is 22 times narrower than over 20 seeds; a
larger count is almost always a typing slip. Run more as several sweeps over
consecutive seed ranges."""


def check_seed_count(n, option: str = "--seeds") -> int:
    """``n`` as an int if it is a whole number from 1 to :data:`MAX_SEEDS`.

    Raises
    ------
    UserError
        Naming ``option``, the value and the allowed range.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise UserError(f"expected a whole number of seeds from 1 to {MAX_SEEDS:,}", option, repr(n))
    if not 1 <= int(n) <= MAX_SEEDS:
        hint = f" (run more as several sweeps of at most {MAX_SEEDS:,} seeds)" if n > MAX_SEEDS else ""
        raise UserError(f"expected a number of seeds from 1 to {MAX_SEEDS:,}{hint}", option, int(n))
    return int(n)


def seed_list(seeds, first: int = 0, option: str = "--seeds") -> list:
    """The seeds of a sweep: ``seeds`` as a count (``first .. first+seeds-1``) or as an iterable.

    An iterable is read lazily up to one seed past :data:`MAX_SEEDS`, so an
    endless or huge one fails at once instead of filling the memory.
    """
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        n = check_seed_count(seeds, option)
        if first < 0:
            raise UserError("expected a seed >= 0", "--seed", first)
        return list(range(int(first), int(first) + n))
    if isinstance(seeds, range) and len(seeds) > MAX_SEEDS:
        check_seed_count(len(seeds), option)
    head = list(itertools.islice(iter(seeds), MAX_SEEDS + 1))
    if not head:
        raise UserError("a sweep needs at least one seed", option, "(none)")
    check_seed_count(len(head), option)
    out = []
    for s in head:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0:
            raise UserError("every seed must be a whole number >= 0", option, repr(s))
        out.append(int(s))
    return out


def default_executor(max_workers: int | None = None) -> Executor:
    """A process pool with one worker per core (2 on the course machines)."""
    return ProcessPoolExecutor(max_workers=max_workers or min(4, os.cpu_count() or 1))


def _window(executor) -> int:
    workers = getattr(executor, "_max_workers", None) or os.cpu_count() or 1
    return max(2, 2 * int(workers))


def sweep(task, seeds, executor: Executor | str | None = None, progress: bool = False, metrics=None, label: str = "seeds") -> SweepResult:
    """Run ``task(seed)`` for every seed and summarize the metrics.

    Parameters
    ----------
    task : callable
        ``task(seed) -> dict`` of metrics; must be picklable for a process
        pool (a module-level function or a dataclass instance with
        ``__call__``).
    seeds : int or iterable of int
        A count (seeds 0..n-1) or the seeds; at most :data:`MAX_SEEDS`.
    executor : concurrent.futures.Executor, "serial", or None
        Where to run: None makes a process pool (closed afterwards); any
        ``Executor`` you pass (a cluster's, say) is used and left open;
        ``"serial"`` runs in this process. Only twice the pool's workers are
        submitted at a time; the rest wait their turn.
    progress : bool
        Show a tqdm bar (on standard error) of the finished seeds.
    metrics : list of str, optional
        Which keys to summarize; by default every numeric one.
    label : str
        The progress bar's label.
    """
    from tqdm.auto import tqdm

    seeds = seed_list(seeds)
    rows = []
    bar = tqdm(total=len(seeds), disable=not progress, desc=label, unit="seed", leave=False)
    try:
        if executor == "serial":
            for s in seeds:
                rows.append(task(s))
                bar.update()
        else:
            own = executor is None
            pool = default_executor() if own else executor
            try:
                todo = iter(seeds)
                pending = deque(pool.submit(task, s) for s in itertools.islice(todo, _window(pool)))
                while pending:
                    rows.append(pending.popleft().result())
                    bar.update()
                    for s in itertools.islice(todo, 1):
                        pending.append(pool.submit(task, s))
            finally:
                if own:
                    pool.shutdown(cancel_futures=True)
    finally:
        bar.close()
    for seed, row in zip(seeds, rows):
        row.setdefault("seed", seed)
    keys = metrics or [k for k, v in rows[0].items() if k != "seed" and isinstance(v, (int, float)) and not isinstance(v, bool)]
    summary = {k: summarize([row[k] for row in rows]) for k in keys}
    return SweepResult(seeds=seeds, rows=rows, summary=summary)


__all__ = ["MAX_SEEDS", "SweepResult", "check_seed_count", "default_executor", "paired_difference", "seed_list", "summarize", "sweep"]
