"""``msslam-teach table``: a thesis result table over many seeds (Table 6.1, C.1, C.2).

Per configuration: MSE and max error as mean, median and 95% confidence
interval over the seeds, next to the thesis' single-run figure; then the
paired differences between configurations over the same seeds. ``table
kidnap`` counts detections and recoveries of the kidnapped robot (Fig. C.3).
"""

from __future__ import annotations

import os

from msslam_teach.commands._common import add_json, emit

NAME = "table"
HELP = "reproduce thesis Table 6.1, C.1 or C.2 (or the kidnap trials) over seeds, beside the thesis' figures"


def add_arguments(p):
    p.add_argument("name", help="6.1, C.1, C.2 or kidnap")
    p.add_argument("--seeds", type=int, default=20, help="number of seeds, 0..N-1 (default 20)")
    p.add_argument("--particles", type=int, default=100, help="number of particles (default 100)")
    p.add_argument("--fusion", default=None, help="fusion rule: product (default), sum (the thesis'), mean, median")
    p.add_argument("--estimate", default="weighted_mean", help="estimate: weighted_mean (default), kmeans (the thesis'), kmeans_merged, best, mean")
    p.add_argument("--map", default="default", help="default, tight, rotated, or a JSON map file")
    p.add_argument("--resampling", default=None, help="when to resample: every (thesis, default), ess, ess:FRACTION, interval:STEPS[:MEMORY] (weight filter, eq. 5.4 / IIR)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    p.add_argument("--progress", action="store_true", help="show progress bars")
    add_json(p)


def run(args) -> int:
    from concurrent.futures import ProcessPoolExecutor

    from msslam_teach.slam.experiments import DEFAULT_FUSION, TABLES, kidnap_trials, parse_resampling, table

    if args.name not in TABLES and args.name != "kidnap":
        raise ValueError(f"unknown table {args.name!r}; expected one of {', '.join(TABLES)} or kidnap")
    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    fusion = args.fusion or DEFAULT_FUSION
    extra = {"estimate": args.estimate}
    policy = parse_resampling(args.resampling)
    if policy is not None:
        extra["resampling"] = policy
    pool = ProcessPoolExecutor(max_workers=args.workers or min(4, os.cpu_count() or 1))
    try:
        if args.name == "kidnap":
            out = kidnap_trials(args.seeds, args.particles, fusion, executor=pool, progress=args.progress, **extra)
            out["config"]["command"] = "table kidnap"
            if not args.json:
                out = {k: v for k, v in out.items() if k != "rows"}
            emit(out, args.json, title=f"kidnapped robot (Fig. C.3) over {args.seeds} seeds")
            return 0
        out = table(args.name, args.seeds, args.particles, fusion, args.map, executor=pool, progress=args.progress, **extra)
    finally:
        pool.shutdown()
    out["config"]["command"] = f"table {args.name}"
    out["config"]["resampling"] = args.resampling or "every"
    if args.json:
        emit(out, True)
    else:
        print(format_table(out))
    return 0


def format_table(out: dict) -> str:
    """A plain-text rendering of :func:`msslam_teach.slam.experiments.table`'s result."""
    cfg = out["config"]
    lines = [f"Table {cfg['table']}: {len(cfg['seeds'])} seeds, {cfg['particles']} particles, fusion {cfg['fusion']}, estimate {cfg['estimate']}, "
             f"resampling {cfg.get('resampling', 'every')}"]
    first = next(iter(out["rows"].values()))
    metrics = [m for m in first["summary"] if m not in ("rmse", "heading_error")]
    head = f"{'configuration':<28}" + "".join(f"{m + ' mean [95% CI] (median) thesis':>46}" for m in metrics)
    lines.append(head)
    for row in out["rows"].values():
        cells = []
        for m in metrics:
            s = row["summary"][m]
            th = row["thesis"].get(m)
            cells.append(f"{s['mean']:8.2f} [{s['ci_low']:6.2f}, {s['ci_high']:6.2f}] ({s['median']:6.2f}) {'' if th is None else f'{th:7.2f}':>7}")
        lines.append(f"{row['label']:<28}" + "".join(f"{c:>46}" for c in cells))
    lines.append("paired differences (a - b, same seeds):")
    for d in out["comparisons"]:
        lines.append(f"  {d['a']:>15} - {d['b']:<15} {d['metric']:<9} {d['mean']:8.2f} [{d['ci_low']:7.2f}, {d['ci_high']:7.2f}]  p = {d['p_value']:.2g}")
    return "\n".join(lines)
