"""``msslam-teach localize``: localize on the known map with a method (grid, pf, ...).

Method options given on the command line (``--unknown-start``,
``--particles``, ``--resample``, ``--fusion``, ``--heading-bins``,
``--estimate``, ``--option KEY=VALUE``) are passed to the method's factory
through ``method_options``; only the options actually given are passed, and
a method that does not take one says so in one line.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from msslam_teach.commands._common import add_json, add_map, add_seed, add_sensors, emit
from msslam_teach.experiments.methods import method_names

NAME = "localize"
HELP = "localize on the known map (grid or particle filter): error figures per run or over seeds"

CONVERGED = 5.0
"""Error (in) below which a run counts as converged (issue: unknown start)."""


def add_arguments(p):
    p.add_argument("--method", default="grid", help=f"localization method ({', '.join(method_names())}; default grid)")
    add_map(p)
    add_sensors(p)
    add_seed(p)
    p.add_argument("--seeds", type=int, metavar="K", help="run K seeds (seed, seed+1, ...) and report mean and 95%% CI")
    p.add_argument("--unknown-start", action="store_true", help="start with no idea where the robot is (uniform belief)")
    p.add_argument("--kidnap", type=int, metavar="STEP", help="carry the robot to the far side of the route before this step")
    p.add_argument("--particles", type=int, metavar="N", help="number of particles (particle-filter methods)")
    p.add_argument("--resample", metavar="NAME", help="resampler (particle-filter methods)")
    p.add_argument("--fusion", metavar="RULE", help="how sensor maps are combined: product, sum, weighted, mean, median")
    p.add_argument("--heading-bins", type=int, metavar="N", help="grid: heading bins (0 = heading known, 36 = 10 degrees)")
    p.add_argument("--estimate", metavar="NAME", help="how the estimate is read off (grid: argmax, weighted)")
    p.add_argument("--option", action="append", metavar="KEY=VALUE", help="any other method option (VALUE read as JSON if it parses, else a string)")
    add_json(p)


def method_options(args) -> dict:
    """The method options the user actually gave."""
    opts = {}
    if args.unknown_start:
        opts["unknown_start"] = True
    for flag, key in (("particles", "particles"), ("resample", "resample"), ("fusion", "fusion"), ("heading_bins", "heading_bins"), ("estimate", "estimate")):
        value = getattr(args, flag)
        if value is not None:
            opts[key] = value
    for spec in args.option or []:
        key, sep, raw = spec.partition("=")
        if not sep or not key:
            raise ValueError(f"--option {spec!r}: expected KEY=VALUE, e.g. --option start_sigma=2")
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        opts[key.replace("-", "_")] = value
    return opts


def kidnap_for(map_spec, step):
    """``(step, route_step)``: before ``step`` the robot jumps half the route ahead."""
    if step is None:
        return None
    from msslam_teach.sim.route import plan_route
    from msslam_teach.world.builtin import load_map

    world = load_map(map_spec)
    n = plan_route(world.route, world.start).steps
    if not 1 <= step < n:
        raise ValueError(f"--kidnap {step}: expected a step between 1 and {n - 1} of this route")
    return (step, (step + n // 2) % n)


def converged_step(errors, threshold: float = CONVERGED):
    """First step (1-based) from which the error stays below ``threshold``; None if it never does."""
    e = np.asarray(errors, dtype=float)
    bad = np.flatnonzero(~(e < threshold))
    if bad.size == 0:
        return 1
    if bad[-1] == e.size - 1:
        return None
    return int(bad[-1]) + 2


@dataclass(frozen=True)
class LocalizeTask:
    """One seed of ``localize``: ``seed -> metrics`` (picklable for sweeps)."""

    map: str = "default"
    sensors: tuple = ("ir", "joist", "light")
    method: str = "grid"
    kidnap_step: int | None = None
    options: dict = field(default_factory=dict)

    def __call__(self, seed: int) -> dict:
        from msslam_teach.experiments.metrics import position_errors
        from msslam_teach.experiments.simulate import simulate_run

        try:
            result = simulate_run(self.map, self.sensors, seed, self.method, kidnap=kidnap_for(self.map, self.kidnap_step), method_options=dict(self.options))
        except TypeError as exc:  # a factory with explicit keywords
            if "unexpected keyword" in str(exc):
                bad = str(exc).split("'")[1] if "'" in str(exc) else str(exc)
                raise ValueError(f"method {self.method} does not take option '{bad}'") from None
            raise
        row = dict(result.metrics)
        err = position_errors(result.estimates, result.truth)
        row["converged_step"] = converged_step(err)
        if err.size > 20:
            row["rmse_after_20"] = float(np.sqrt(np.mean(err[20:] ** 2)))
        algo = result.extras.get("algorithm")
        if hasattr(algo, "collapses"):
            row["collapses"] = len(algo.collapses)
        return row


def run(args) -> int:
    from msslam_teach.experiments.simulate import parse_sensors

    sensors = parse_sensors(args.sensors)
    if args.method not in method_names():
        raise ValueError(f"unknown method {args.method!r}; expected one of {', '.join(method_names())}")
    opts = method_options(args)
    task = LocalizeTask(map=args.map, sensors=sensors, method=args.method, kidnap_step=args.kidnap, options=opts)
    config = {"command": "localize", "method": args.method, "map": args.map, "sensors": list(sensors), "seed": args.seed,
              "unknown_start": bool(args.unknown_start), "kidnap": args.kidnap, "method_options": opts}
    if args.seeds is None:
        out = {"config": config}
        out.update(task(args.seed))
        emit(out, args.json, title=f"{args.method} localization on map {args.map}, seed {args.seed}")
        return 0
    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    from msslam_teach.experiments.sweep import summarize

    seeds = list(range(args.seed, args.seed + args.seeds))
    rows = []
    for s in seeds:  # serial: the machine's cores are shared
        row = task(s)
        row["seed"] = s
        rows.append(row)
    config["seeds"] = seeds
    conv = [r["converged_step"] for r in rows]
    out = {"config": config}
    for key in ("mse", "rmse", "max_error"):
        summ = summarize([r[key] for r in rows])
        out[key] = summ["mean"]
        out[f"{key}_ci"] = [summ["ci_low"], summ["ci_high"]]
    out["steps"] = rows[0]["steps"]
    out["converged_within_20"] = int(sum(1 for c in conv if c is not None and c <= 20))
    out["rows"] = rows
    if args.json:
        emit(out, True)
    else:
        emit({k: v for k, v in out.items() if k != "rows"}, False, title=f"{args.method} localization on map {args.map}, {len(seeds)} seeds")
        for r in rows:
            print(f"  seed {r['seed']:>3}  rmse {r['rmse']:.3g}  max {r['max_error']:.3g}  converged at {r['converged_step']}")
    return 0
