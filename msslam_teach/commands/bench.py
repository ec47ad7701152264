"""``msslam-teach bench``: speed and scaling measurements (never timed tests)."""

from __future__ import annotations

from msslam_teach.bench import bench_names, run_benchmarks
from msslam_teach.commands._common import add_json, emit

NAME = "bench"
HELP = "measure speed: ray casts, simulation, filters (prints figures for the notes)"


def add_arguments(p):
    p.add_argument("--only", help=f"comma list of benchmarks ({', '.join(bench_names())})")
    p.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    add_json(p)


def run(args) -> int:
    names = None
    if args.only:
        names = [n.strip() for n in args.only.split(",") if n.strip()]
    emit(run_benchmarks(names, quick=args.quick), args.json, title="msslam-teach bench")
    return 0
