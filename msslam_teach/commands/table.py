"""``msslam-teach table``: a thesis result table over many seeds (Table 6.1, C.1, C.2).

Per configuration: MSE and max error as mean, median and 95% confidence
interval over the seeds, next to the thesis' single-run figure; then the
paired differences between configurations over the same seeds. ``table
kidnap`` counts detections and recoveries of the kidnapped robot (Fig. C.3).

The seeds stream through a process pool (a few in flight at a time), so the
memory stays flat whatever the count, up to the sweep's cap of 10,000 seeds
(:data:`msslam_teach.experiments.sweep.MAX_SEEDS`).
"""

from __future__ import annotations

import os

from msslam_teach.commands._common import _as_type, add_json, add_progress, add_seeds, count_value, emit, fmt_interval, json_keys
from msslam_teach.commands.slam import add_slam_options, check_slam_options

NAME = "table"
HELP = "reproduce thesis Table 6.1, C.1 or C.2 (or the kidnap trials) over seeds, beside the thesis' figures"
TABLE_NAMES = ("6.1", "C.1", "C.2", "kidnap")
EPILOG = json_keys(
    "config: command, table, seeds (the list), particles, fusion, map, estimate, failure_step (C.2), resampling",
    "rows: {configuration: {label, sensors, failures, thesis {metric: single-run figure}, summary {metric: {n, mean, median, std,",
    "        ci_low, ci_high, min, max}}, values {metric: per-seed list}}}; metrics mse (in²), max_error (in), rmse (in),",
    "        heading_error (rad), and for C.2 mse_before, max_before, mse_after, max_after",
    "comparisons: [{a, b, metric, mean, ci_low, ci_high, p_value, ratio, ...}]: paired differences a - b over the same seeds",
    "table kidnap: config, seeds, detected, recovered, false_alarms (counts), steps_to_detect and steps_to_converge",
    "        (summaries over the recovered seeds, steps), rows (per seed)",
)


def add_arguments(p):
    p.add_argument("name", choices=TABLE_NAMES, metavar="NAME", help="6.1, C.1, C.2 or kidnap")
    add_seeds(p, default=20, first="")
    add_slam_options(p)
    p.add_argument("--map", default="default", help="default, tight, rotated, or a JSON map file")
    p.add_argument(
        "--workers",
        type=_as_type(lambda t, o: count_value(t, o, 1, "a number of worker processes"), "--workers"),
        default=None,
        help="worker processes (default: one per core, at most 4)",
    )
    add_progress(p)
    add_json(p)


def run(args) -> int:
    from concurrent.futures import ProcessPoolExecutor

    from msslam_teach.commands._common import map_value, note, show_progress
    from msslam_teach.errors import user_input
    from msslam_teach.experiments.slam_runs import kidnap_trials, table
    from msslam_teach.slam.experiments import DEFAULT_FUSION
    from msslam_teach.world.builtin import load_map

    if args.name == "kidnap":
        if args.map != "default":
            note("--map: the kidnap trials (Fig. C.3) run on the default map; --map is not used")
    else:
        with user_input("--map", args.map):
            load_map(map_value(args.map))  # a bad map file is refused here, not in a worker
    extra = check_slam_options(args.particles, args.fusion, args.estimate, args.resampling)
    extra.pop("landmarks")
    fusion = args.fusion or DEFAULT_FUSION
    progress = show_progress(args)
    pool = ProcessPoolExecutor(max_workers=args.workers or min(4, os.cpu_count() or 1))
    try:
        if args.name == "kidnap":
            out = kidnap_trials(args.seeds, args.particles, fusion, executor=pool, progress=progress, **extra)
            out["config"]["command"] = "table kidnap"
            if args.json:
                emit(out, True)
            else:
                print(format_kidnap(out))
            return 0
        out = table(args.name, args.seeds, args.particles, fusion, args.map, executor=pool, progress=progress, **extra)
    finally:
        pool.shutdown(cancel_futures=True)
    out["config"]["command"] = f"table {args.name}"
    out["config"]["resampling"] = args.resampling or "every"
    if args.json:
        emit(out, True)
    else:
        print(format_table(out))
    return 0


_UNITS = {"mse": "in²", "mse_before": "in²", "mse_after": "in²", "max_error": "in", "max_before": "in", "max_after": "in"}


def format_table(out: dict) -> str:
    """A plain-text rendering of :func:`msslam_teach.experiments.slam_runs.table`'s result."""
    cfg = out["config"]
    seeds = cfg["seeds"]
    lines = [
        f"Table {cfg['table']}: seeds {seeds[0]} to {seeds[-1]} ({len(seeds)}), {cfg['particles']} particles, fusion {cfg['fusion']}, "
        f"estimate {cfg['estimate']}, resampling {cfg.get('resampling', 'every')}"
    ]
    first = next(iter(out["rows"].values()))
    metrics = [m for m in first["summary"] if m not in ("rmse", "heading_error")]
    head = f"{'configuration':<28}" + "".join(f"{m + ' (' + _UNITS.get(m, '') + ') mean [95% CI] (median) thesis':>50}" for m in metrics)
    lines.append(head)
    for row in out["rows"].values():
        cells = []
        for m in metrics:
            s = row["summary"][m]
            th = row["thesis"].get(m)
            cells.append(f"{s['mean']:8.2f} [{s['ci_low']:6.2f}, {s['ci_high']:6.2f}] ({s['median']:6.2f}) {'' if th is None else f'{th:7.2f}':>7}")
        lines.append(f"{row['label']:<28}" + "".join(f"{c:>50}" for c in cells))
    lines.append("paired differences (a - b, same seeds):")
    for d in out["comparisons"]:
        unit = _UNITS.get(d["metric"], "")
        lines.append(
            f"  {d['a']:>15} - {d['b']:<15} {d['metric']:<9} {d['mean']:8.2f} {unit} [{d['ci_low']:7.2f}, {d['ci_high']:7.2f}]  p = {d['p_value']:.2g}"
        )
    return "\n".join(lines)


def format_kidnap(out: dict) -> str:
    """The kidnap trials (Fig. C.3) for people."""
    cfg = out["config"]
    seeds = cfg["seeds"]
    n = out["seeds"]
    lines = [
        f"kidnapped robot (Fig. C.3): before step {cfg['kidnap'][0]} carried to route step {cfg['kidnap'][1]}; seeds {seeds[0]} to {seeds[-1]} ({n}), "
        f"{cfg['particles']} particles, fusion {cfg['fusion']}",
        f"detected              {out['detected']} of {n} seeds",
        f"recovered             {out['recovered']} of {n} seeds (detected, then under 5 in for 3 steps in a row)",
        f"false alarms          {out['false_alarms']} in all",
    ]
    for key, what in (("steps_to_detect", "steps to detect"), ("steps_to_converge", "steps to recover")):
        if key in out:
            s = out[key]
            lines.append(
                f"{what:<21} {fmt_interval(s['mean'], s['ci_low'], s['ci_high'], 'steps')}, median {s['median']:g}, "
                f"range {s['min']:g} to {s['max']:g} (over the recovered seeds)"
            )
    return "\n".join(lines)
