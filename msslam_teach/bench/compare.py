"""Two versions of the library timed in one run, in turns: ``python -m msslam_teach.bench.compare``.

A shared machine's load changes from minute to minute, so two benchmark
runs made at different times cannot be compared figure by figure. This
runs ``msslam-teach bench --json`` of each checkout in a fresh process
(``PYTHONPATH`` set to the checkout), alternating which one goes first
every round, and reports for every timed figure the median over the rounds
of the ratio *other / base* taken within a round (ratios > 1: the other
version is slower).

    git worktree add /tmp/before <commit>
    python -m msslam_teach.bench.compare --base /tmp/before --other . --only pf,grid --rounds 3

The benchmark's own code is the checkout's: compare versions whose
``bench_<area>.py`` measure the same thing (``git diff`` them first).
``--only cli`` is the exception: the commands of *this* checkout's
:data:`msslam_teach.bench.bench_cli.COMMANDS` are started in fresh
processes of both checkouts, the two versions of one command moments apart,
so a command the earlier benchmark did not time is compared too.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

from msslam_teach.bench import unit


def bench_json(tree: str, only: str, quick: bool) -> dict:
    """One ``bench --json`` run of the checkout at ``tree`` in a fresh process."""
    env = dict(os.environ, PYTHONPATH=os.path.abspath(tree))
    cmd = [sys.executable, "-m", "msslam_teach", "bench", "--only", only, "--json", "--no-progress"] + (["--quick"] if quick else [])
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=os.path.abspath(tree))
    if proc.returncode != 0:
        raise RuntimeError(f"bench in {tree} exited with {proc.returncode}: {proc.stderr.strip()[-500:]}")
    return json.loads(proc.stdout)


def _timed(results: dict) -> dict:
    """``{"area.figure": value}`` of the figures whose unit is time (nested figures as ``area.group.figure``)."""
    out = {}

    def walk(prefix, figures, parent_unit):
        for name, value in figures.items():
            u = unit(name) or parent_unit
            if isinstance(value, dict):
                walk(f"{prefix}.{name}", value, u)
            elif u in ("s", "ms", "/s") and "goals" not in prefix.split(".") and isinstance(value, (int, float)) and not isinstance(value, bool):
                out[f"{prefix}.{name}"] = float(value)

    for area, figures in results.items():
        if area != "machine" and isinstance(figures, dict):
            walk(area, figures, "")
    return out


def compare(base: str, other: str, only: str, rounds: int = 3, quick: bool = False) -> dict:
    """Median within-round ratio other/base of every timed figure (per-second figures inverted: > 1 is slower)."""
    ratios: dict[str, list[float]] = {}
    values: dict[str, dict[str, list[float]]] = {"base": {}, "other": {}}
    for r in range(rounds):
        order = [("base", base), ("other", other)] if r % 2 == 0 else [("other", other), ("base", base)]
        got = {label: _timed(bench_json(tree, only, quick)) for label, tree in order}
        for name in got["base"].keys() & got["other"].keys():
            b, o = got["base"][name], got["other"][name]
            for label in ("base", "other"):
                values[label].setdefault(name, []).append(got[label][name])
            if b > 0 and o > 0:
                ratios.setdefault(name, []).append(b / o if unit(name) == "/s" else o / b)
    return {
        name: {
            "base": float(np.median(values["base"][name])),
            "other": float(np.median(values["other"][name])),
            "other_over_base": float(np.median(r)),
            "rounds": len(r),
        }
        for name, r in sorted(ratios.items())
    }


def compare_cli(base: str, other: str, rounds: int = 9) -> dict:
    """Wall time of every command of :data:`bench_cli.COMMANDS` under both checkouts, in turns; ratio other/base per round."""
    import time

    from msslam_teach.bench.bench_cli import COMMANDS

    def wall(tree, cmd):
        env = dict(os.environ, PYTHONPATH=os.path.abspath(tree))
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env, cwd=os.path.abspath(tree))
        took = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} in {tree} exited with {proc.returncode}: {proc.stderr.strip()[-300:]}")
        return took

    for cmd in COMMANDS.values():  # warm the file caches
        wall(base, cmd), wall(other, cmd)
    times = {name: {"base": [], "other": []} for name in COMMANDS}
    for r in range(rounds):
        for name, cmd in COMMANDS.items():
            order = ("base", "other") if r % 2 == 0 else ("other", "base")
            for label in order:
                times[name][label].append(wall(base if label == "base" else other, cmd))
    return {
        f"cli.{name}_seconds": {
            "base": float(np.median(t["base"])),
            "other": float(np.median(t["other"])),
            "other_over_base": float(np.median(np.array(t["other"]) / np.array(t["base"]))),
            "rounds": rounds,
        }
        for name, t in times.items()
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m msslam_teach.bench.compare", description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="checkout of the earlier version (a git worktree)")
    ap.add_argument("--other", default=".", help="checkout of the later version (default: here)")
    ap.add_argument("--only", required=True, help="comma list of benchmarks, as for msslam-teach bench")
    ap.add_argument("--rounds", type=int, default=3, help="rounds; each runs both versions once (default 3)")
    ap.add_argument("--quick", action="store_true", help="the benchmarks' quick mode")
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    a = ap.parse_args(argv)
    if a.rounds < 1:
        ap.error(f"--rounds must be a whole number >= 1, got {a.rounds}")
    only = [n.strip() for n in a.only.split(",") if n.strip()]
    out = {}
    if "cli" in only:
        out.update(compare_cli(a.base, a.other, a.rounds))
    rest = ",".join(n for n in only if n != "cli")
    if rest:
        out.update(compare(a.base, a.other, rest, a.rounds, a.quick))
    if a.json:
        print(json.dumps(out, indent=1))
    else:
        print(f"{'figure':55s} {'base':>12s} {'other':>12s} {'other/base':>10s}")
        for name, row in out.items():
            print(f"{name:55s} {row['base']:12.5g} {row['other']:12.5g} {row['other_over_base']:10.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
