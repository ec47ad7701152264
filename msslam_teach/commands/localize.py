"""``msslam-teach localize``: localize on the known map with a method (grid, pf, ...).

Method options given on the command line (``--unknown-start``,
``--particles``, ``--resample``, ``--fusion``, ``--heading-bins``,
``--estimate``, ``--option KEY=VALUE``) are passed to the method's factory
through ``method_options``; only the options actually given are passed, and
a method that does not take one says so in one line.

Convergence is the library's one rule
(:func:`msslam_teach.metrics.converged_index`): the position
error under 5 in for 3 steps in a row, the rule of chapter 5. From an
unknown start the particle filter must find its heading too, which it does
from the compass: ``--unknown-start`` (and ``--kidnap``) with ``pf`` adds
the compass to the sensors and says so on standard error.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from msslam_teach.commands._common import (
    DEFAULT_SENSORS,
    _as_type,
    add_exact_sensors,
    add_json,
    add_kidnap,
    add_map,
    add_method,
    add_progress,
    add_seed,
    add_seeds,
    add_sensors,
    count_value,
    emit,
    fmt_interval,
    fmt_value,
    json_keys,
    note,
)
from msslam_teach.errors import UserError

NAME = "localize"
HELP = "localize on the known map (grid or particle filter): error figures per run or over seeds"
EPILOG = json_keys(
    "config: command, method, map, sensors (with added_sensors), failures, kidnap, steps, seed, unknown_start,",
    "        method_options (the options given, plus any the command added), seeds (with --seeds)",
    "one run: mse (in²), rmse (in), max_error (in), heading_error (rad), steps, converged_step (the step, from 1,",
    "        at which the error is under 5 in for 3 steps in a row; null if never), rmse_after_20 (in), collapses (grid),",
    "        kidnap {detected, false_alarms, steps_to_detect, steps_to_converge, recovered, detections} with --kidnap",
    "--seeds K: mse, rmse, max_error (means) and mse_ci, rmse_ci, max_error_ci ([low, high] 95% t-intervals), steps,",
    "        converged_within_20 (seeds whose converged_step <= 20), rows (one object per seed as above, plus seed)",
)

CONVERGED = 5.0
"""Error (in) below which a run counts as converged: the library's rule (kept for callers)."""


def add_arguments(p):
    add_method(p, "grid", "localization method")
    add_map(p)
    add_sensors(p, default=None, note="; --unknown-start or --kidnap with pf adds the compass")
    add_seed(p)
    add_seeds(p)
    p.add_argument("--unknown-start", action="store_true", help="start with no idea where the robot is (uniform belief)")
    add_kidnap(p)
    p.add_argument(
        "--particles",
        type=_as_type(lambda t, o: count_value(t, o, 1, "a number of particles"), "--particles"),
        metavar="N",
        help="number of particles (particle-filter methods)",
    )
    p.add_argument("--resample", metavar="NAME", help="resampler (particle-filter methods)")
    p.add_argument("--fusion", metavar="RULE", help="how sensor maps are combined: product, sum, weighted, mean, median")
    p.add_argument(
        "--heading-bins",
        type=_as_type(lambda t, o: count_value(t, o, 0, "a number of heading bins"), "--heading-bins"),
        metavar="N",
        help="grid: heading bins (0 = heading known, 36 = 10 degrees)",
    )
    p.add_argument("--estimate", metavar="NAME", help="how the estimate is read off (grid: argmax, weighted)")
    p.add_argument("--option", action="append", metavar="KEY=VALUE", help="any other method option (VALUE read as JSON if it parses, else a string)")
    add_exact_sensors(p)
    add_progress(p)
    add_json(p)


_FLAGS = (
    ("unknown_start", "--unknown-start"),
    ("particles", "--particles"),
    ("resample", "--resample"),
    ("fusion", "--fusion"),
    ("heading_bins", "--heading-bins"),
    ("estimate", "--estimate"),
)


def method_options(args) -> dict:
    """The method options the user actually gave."""
    opts = {}
    if args.unknown_start:
        opts["unknown_start"] = True
    for flag, _ in _FLAGS[1:]:
        value = getattr(args, flag)
        if value is not None:
            opts[flag] = value
    for spec in args.option or []:
        key, sep, raw = spec.partition("=")
        if not sep or not key:
            raise UserError("expected KEY=VALUE, e.g. --option start_sigma=2", "--option", repr(spec))
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        opts[key.replace("-", "_")] = value
    return opts


def option_names(args, opts) -> dict:
    """``{method keyword: (option, value)}`` for the messages."""
    names = {key: (flag, opts[key]) for key, flag in _FLAGS if key in opts}
    for spec in args.option or []:
        key = spec.partition("=")[0].replace("-", "_")
        names[key] = ("--option", spec)
    return names


@dataclass(frozen=True)
class LocalizeTask:
    """One seed of ``localize``: ``seed -> metrics`` (picklable for sweeps)."""

    map: str = "default"
    sensors: tuple = tuple(DEFAULT_SENSORS.split(","))
    method: str = "grid"
    kidnap: tuple | None = None
    options: dict = field(default_factory=dict)

    def __call__(self, seed: int) -> dict:
        import numpy as np

        from msslam_teach.commands._common import detections_of, kidnap_report
        from msslam_teach.experiments.simulate import prepare_run, run_prepared
        from msslam_teach.metrics import CONVERGENCE_WITHIN, converged_step, position_errors

        opts = dict(self.options)
        hooks = []
        if self.kidnap is not None and self.method == "slam":
            from msslam_teach.slam.robustness import KidnapMonitor

            hooks = [KidnapMonitor()]
            opts["hooks"] = hooks
        prepared = prepare_run(self.map, self.sensors, seed, self.method, kidnap=self.kidnap, method_options=opts)
        result = run_prepared(prepared)
        row = dict(result.metrics)
        err = position_errors(result.estimates, result.truth)
        row["converged_step"] = converged_step(err)
        if err.size > CONVERGENCE_WITHIN:
            row["rmse_after_20"] = float(np.sqrt(np.mean(err[CONVERGENCE_WITHIN:] ** 2)))
        algo = prepared.algorithm
        if hasattr(algo, "collapses"):
            row["collapses"] = len(algo.collapses)
        if self.kidnap is not None:
            has, steps = detections_of(algo, hooks)
            row["kidnap"] = kidnap_report(result, self.kidnap, steps, has)
        return row


def run(args) -> int:
    from msslam_teach.commands._common import prepare_checked, setup_run, show_progress
    from msslam_teach.metrics import CONVERGENCE_HOLD, CONVERGENCE_TOLERANCE, CONVERGENCE_WITHIN

    given = method_options(args)
    sensors = args.sensors if args.sensors is not None else tuple(DEFAULT_SENSORS.split(","))
    setup = setup_run(
        args.map,
        sensors,
        None,
        args.kidnap,
        args.method,
        method_options=given,
        unknown_start=args.unknown_start,
        exact_sensors=args.exact_sensors or args.sensors is not None and args.kidnap is None,
    )
    for text in setup.notes:
        note(text)
    opts = {**setup.method_options, **given}
    names = option_names(args, opts)
    # build the method once before anything runs: a setting it refuses is a one-line error naming its option
    prepare_checked(setup, args.seed, args.method, {k: v for k, v in opts.items()}, names)
    task = LocalizeTask(map=args.map, sensors=setup.sensors, method=args.method, kidnap=setup.kidnap, options=opts)
    config = {
        "command": "localize",
        "method": args.method,
        "map": setup.map,
        **setup.config(),
        "seed": args.seed,
        "unknown_start": bool(args.unknown_start),
        "method_options": opts,
    }
    rule = f"position error under {CONVERGENCE_TOLERANCE:g} in for {CONVERGENCE_HOLD} steps in a row"
    if args.seeds is None:
        out = {"config": config}
        out.update(task(args.seed))
        out["converged_means"] = rule
        emit(out, args.json, title=f"{args.method} localization on map {setup.map}, seed {args.seed}")
        return 0
    from msslam_teach.experiments.sweep import seed_list, sweep

    seeds = seed_list(args.seeds, first=args.seed)
    res = sweep(task, seeds, executor="serial", progress=show_progress(args), metrics=["mse", "rmse", "max_error"])  # serial: the cores are shared
    rows = res.rows
    config["seeds"] = seeds
    conv = [r["converged_step"] for r in rows]
    out = {"config": config}
    for key in ("mse", "rmse", "max_error"):
        out[key] = res.summary[key]["mean"]
        out[f"{key}_ci"] = [res.summary[key]["ci_low"], res.summary[key]["ci_high"]]
    out["steps"] = rows[0]["steps"]
    out[f"converged_within_{CONVERGENCE_WITHIN}"] = int(sum(1 for c in conv if c is not None and c <= CONVERGENCE_WITHIN))
    out["converged_means"] = rule
    if setup.kidnap is not None:
        out["kidnap_recovered"] = int(sum(1 for r in rows if r["kidnap"]["recovered"]))
    out["rows"] = rows
    if args.json:
        emit(out, True)
        return 0
    print(f"{args.method} localization on map {setup.map}, {len(seeds)} seeds ({seeds[0]} to {seeds[-1]})")
    human = {"config": {k: v for k, v in config.items() if k != "seeds"}}
    for key, unit in (("mse", "in²"), ("rmse", "in"), ("max_error", "in")):
        s = res.summary[key]
        human[key] = fmt_interval(s["mean"], s["ci_low"], s["ci_high"], unit)
    human["steps"] = out["steps"]
    human[f"converged within {CONVERGENCE_WITHIN} steps"] = f"{out[f'converged_within_{CONVERGENCE_WITHIN}']} of {len(seeds)} seeds ({rule})"
    if setup.kidnap is not None:
        human["recovered from the kidnapping"] = f"{out['kidnap_recovered']} of {len(seeds)} seeds"
    emit(human, False)
    for r in rows:
        at = "never" if r["converged_step"] is None else f"step {r['converged_step']}"
        print(f"  seed {r['seed']:>3}  rmse {fmt_value(r['rmse'], 'in'):>10}  max {fmt_value(r['max_error'], 'in'):>10}  converged at {at}")
    return 0
