"""Benchmarks behind ``msslam-teach bench``.

Each module here named ``bench_<area>.py`` has ``run(quick: bool) -> dict``
of figures. Timings are medians over repetitions on this machine; compare
ratios measured in the same run, since shared machines are noisy.

A figure's unit comes from the end of its name, so name figures that way:
``_seconds`` or ``_s`` (seconds; the table shows ms or µs where shorter
reads better), ``_ms``, ``_per_second``, ``_ratio`` / ``ratio_`` / ``_over_``
(a plain ratio, shown as ×), ``accuracy`` (a fraction); anything else is a
count or a label. :func:`format_table` prints the results for people.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import platform
import time

import numpy as np


def bench_names() -> list[str]:
    return sorted(info.name[len("bench_") :] for info in pkgutil.iter_modules(__path__) if info.name.startswith("bench_"))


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


def run_benchmarks(names=None, quick: bool = False, progress: bool = False) -> dict:
    """Run the benchmarks ``names`` (default all); ``progress`` shows which one runs, on standard error."""
    known = bench_names()
    names = known if names is None else list(names)
    for n in names:
        if n not in known:
            raise ValueError(f"unknown benchmark {n!r}; expected some of {', '.join(known)}")
    out = {"machine": {"python": platform.python_version(), "processor": platform.machine(), "cores": os.cpu_count(), "quick": quick}}
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(names), desc="bench", unit="benchmark", leave=False)
    try:
        for n in names:
            if bar is not None:
                bar.set_postfix_str(n)
            t0 = time.perf_counter()
            mod = importlib.import_module(f"{__name__}.bench_{n}")
            out[n] = mod.run(quick=quick)
            out["machine"][f"{n}_bench_seconds"] = time.perf_counter() - t0
            if bar is not None:
                bar.update()
    finally:
        if bar is not None:
            bar.close()
    return out


def unit(name: str) -> str:
    """The unit of a figure, from the end of its name (see the module's note)."""
    n = str(name)
    if n.endswith("_per_second") or "_per_second_" in n or n.startswith("steps_per_second") or n.endswith("per_second"):
        return "/s"
    if n.endswith("_ms") or "_ms_" in n or n.startswith("ms_") or "rtt_ms" in n:
        return "ms"
    if n.endswith("_seconds") or n.endswith("_s") or "_seconds_" in n or n.startswith("seconds") or n.endswith("seconds"):
        return "s"
    if "ratio" in n or "_over_" in n:
        return "×"
    if "accuracy" in n:
        return "fraction"
    return ""


def _show(value, u: str) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return f"{int(value):,}"
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not np.isfinite(v):
            return "none"
        if u == "s" and 0 < abs(v) < 1e-3:
            return f"{v * 1e6:.3g} µs"
        if u == "s" and abs(v) < 1:
            return f"{v * 1e3:.3g} ms"
        text = f"{v:,.0f}" if abs(v) >= 10_000 else f"{v:.4g}"
        return f"{text} {u}" if u and u != "fraction" else text
    if isinstance(value, (list, tuple)):
        return ", ".join(str(v) for v in value)
    return str(value)


def format_table(results: dict) -> str:
    """The results of :func:`run_benchmarks` as a table: benchmark, figure, value with its unit."""
    rows = []

    def walk(area, prefix, d):
        for k, v in d.items():
            name = f"{prefix}{k}"
            if isinstance(v, dict):
                walk(area, f"{name}.", v)
            else:
                leaf = name if not prefix else name
                u = unit(k) or unit(prefix.rstrip("."))
                rows.append((area, leaf, _show(v, u)))

    for area, d in results.items():
        if isinstance(d, dict):
            walk(area, "", d)
        else:
            rows.append((area, "", _show(d, "")))
    w1 = max([9] + [len(r[0]) for r in rows])
    w2 = max([6] + [len(r[1]) for r in rows])
    lines = [f"{'benchmark':<{w1}}  {'figure':<{w2}}  value", f"{'-' * w1}  {'-' * w2}  {'-' * 12}"]
    last = None
    for area, name, value in rows:
        lines.append(f"{area if area != last else '':<{w1}}  {name:<{w2}}  {value}")
        last = area
    return "\n".join(lines)
