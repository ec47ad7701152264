"""Benchmarks behind ``msslam-teach bench``.

Each module here named ``bench_<area>.py`` has ``run(quick: bool) -> dict``
of figures. Timings are medians over repetitions on this machine; compare
ratios measured in the same run, since shared machines are noisy.
"""

from __future__ import annotations

import importlib
import pkgutil
import platform
import time

import numpy as np


def bench_names() -> list[str]:
    return sorted(info.name[len("bench_"):] for info in pkgutil.iter_modules(__path__) if info.name.startswith("bench_"))


def timeit(fn, repeat: int = 5, number: int = 1) -> float:
    """Median seconds per call of ``fn`` over ``repeat`` rounds of ``number`` calls."""
    fn()  # warm up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return float(np.median(times))


def run_benchmarks(names=None, quick: bool = False) -> dict:
    known = bench_names()
    names = known if names is None else list(names)
    for n in names:
        if n not in known:
            raise ValueError(f"unknown benchmark {n!r}; expected some of {', '.join(known)}")
    out = {"machine": {"python": platform.python_version(), "processor": platform.machine(), "quick": quick}}
    for n in names:
        mod = importlib.import_module(f"{__name__}.bench_{n}")
        out[n] = mod.run(quick=quick)
    return out
