"""``msslam-teach joist-nn``: learn the floor-joist map with a neural network (thesis Ch. 4)."""

from __future__ import annotations

from contextlib import contextmanager

from msslam_teach.commands._common import _as_type, add_json, add_progress, add_seed, add_seeds, count_value, emit, json_keys, map_value

NAME = "joist-nn"
HELP = "train the joist network (continuous, binary, bin or 1-D bin encoding) and score the learned map"
EPILOG = json_keys(
    "config: command, figure, encoding, map, data, samples, pos_noise (in), sensor_noise, path, angle, optimizer, learning_rate (the one",
    "        in use), batch_size, max_epochs, patience (the one in use), seed, cover_radius (in), crossing_radius (in)",
    "one seed: decision_metric (balanced), accuracy {grid, balanced, covered, crossings} (fractions 0-1), baseline {grid, balanced}",
    "        (the constant no-joist map), epochs, best_epoch, stopped_early, train_seconds (s), final_errors {train, val, test},",
    "        angle (rad, bin1d), angle_info {source, error_deg, ...}",
    "--seeds K: seeds, decision_metric, stats {metric: {mean, min, max}}, baseline, rows (one per seed)",
)

# the names --help lists; kept here so that building the parser does not import torch (tests/test_cli_startup.py checks them
# against msslam_teach.learning)
ENCODING_NAMES = ("continuous", "binary", "bin", "bin1d")
OPTIMIZER_NAMES = ("sgd", "adam")
FIGURE_NAMES = ("4.5", "4.6", "4.7", "4.9", "4.10", "4.12", "4.13", "4.14", "4.16", "4.17", "4.19", "4.21", "4.23", "4.23-rotated")


def _real(option, positive=False):
    def check(text, opt):
        import math

        from msslam_teach.errors import UserError

        want = "a finite number > 0" if positive else "a finite number >= 0"
        try:
            v = float(text)
        except ValueError:
            raise UserError(f"expected {want}", opt, repr(text)) from None
        if not math.isfinite(v) or v < 0 or (positive and v == 0):
            raise UserError(f"expected {want}", opt, text)
        return v

    return _as_type(check, option)


def _count(option, low):
    return _as_type(lambda t, o: count_value(t, o, low), option)


def add_arguments(p):
    p.add_argument("--figure", metavar="FIGURE", help=f"start from a thesis figure's settings ({', '.join(FIGURE_NAMES)}); other options change it")
    p.add_argument("--encoding", choices=ENCODING_NAMES, help="input encoding (default bin)")
    p.add_argument("--map", type=_as_type(map_value, "--map"), help="default, tight, rotated or a JSON map file (default default)")
    p.add_argument("--data", choices=("random", "path"), help="uniform samples or samples along a robot path (default random)")
    p.add_argument("--path", choices=("route", "lawnmower"), help="the path for --data path (default route)")
    p.add_argument("--pos-noise", type=_real("--pos-noise"), metavar="S", help="position noise standard deviation, in (default 0)")
    p.add_argument("--sensor-noise", type=_real("--sensor-noise"), metavar="S", help="sensor noise standard deviation (default 0)")
    p.add_argument("--samples", type=_count("--samples", 3), metavar="N", help="number of readings, at least 3 (default 2000)")
    p.add_argument("--optimizer", choices=OPTIMIZER_NAMES, help="sgd (with momentum) or adam (default sgd)")
    p.add_argument("--learning-rate", type=_real("--learning-rate", positive=True), metavar="LR", help="step size (default 0.1 for sgd, 0.01 for adam)")
    p.add_argument("--max-epochs", type=_count("--max-epochs", 1), metavar="E", help="upper limit on epochs (default 1000)")
    p.add_argument(
        "--patience",
        type=_count("--patience", 1),
        metavar="E",
        help="early-stopping patience in epochs (default: 200 for random data; path data train the whole --max-epochs budget and keep the best validation epoch)",
    )
    p.add_argument("--angle", choices=("given", "estimate"), help="bin1d joist angle: the map's, or estimated by line tracking (needs --data path)")
    add_seed(p, default=None, help="random seed (default: the figure's, else 0)")
    add_seeds(p)
    add_progress(p)
    add_json(p)


_FIELDS = {
    "encoding": "encoding",
    "map": "map",
    "data": "data",
    "path": "path",
    "pos_noise": "pos_noise",
    "sensor_noise": "sensor_noise",
    "samples": "samples",
    "optimizer": "optimizer",
    "learning_rate": "learning_rate",
    "max_epochs": "max_epochs",
    "patience": "patience",
    "angle": "angle",
}


_DECIDES = "balanced grid accuracy (mean of the joist-cell and no-joist-cell accuracies); plain grid agreement also rewards a constant no-joist map"


def _label(key: str) -> str:
    return {"grid": "grid (plain agreement)", "balanced": "balanced (decision metric)"}.get(key, key)


def _baseline_lines(base: dict) -> dict:
    return {"constant no-joist map: grid": f"{base['grid']:.4f}", "constant no-joist map: balanced": f"{base['balanced']:.4f}"}


@contextmanager
def _angle_from_path(exp, no_run_error, user_error):
    """A path that never follows a joist cannot give the bin1d angle: the user's choice of options."""
    try:
        yield
    except no_run_error as err:
        raise user_error(
            f"the path never follows a joist for {err.min_length:g} in (the longest run of joist hits is {err.longest:.3g} in), "
            "so the bin1d joist angle cannot be estimated from it; use --angle given (the map's angle)",
            "--angle",
            exp.angle,
        ) from None


def run(args) -> int:
    from msslam_teach.commands._common import show_progress
    from msslam_teach.errors import UserError, user_input
    from msslam_teach.experiments.runner import ExperimentTask, run_experiment
    from msslam_teach.experiments.sweep import sweep
    from msslam_teach.learning.encodings import NoJoistRunError
    from msslam_teach.learning.experiments import ACCURACIES, DECISION_METRIC, JoistExperiment, get_experiment

    overrides = {field: getattr(args, opt) for opt, field in _FIELDS.items() if getattr(args, opt) is not None}
    keys = {field: ("--" + opt.replace("_", "-"), overrides[field]) for opt, field in _FIELDS.items() if field in overrides}
    with user_input("--figure", args.figure):
        base = get_experiment(args.figure) if args.figure else JoistExperiment(figure="custom")
    if "angle" not in overrides and overrides.get("encoding") == "bin1d" and base.angle == "given":
        overrides["angle"] = "estimate" if overrides.get("data", base.data) == "path" else "given"
    with user_input("--figure", args.figure, keys=keys):
        exp = get_experiment(base, **overrides)
    if exp.encoding == "bin1d" and exp.angle == "estimate" and exp.data != "path":
        raise UserError(
            "estimating the joist angle by line tracking needs path data (readings in time order); use --data path or --angle given", "--angle", "estimate"
        )
    with user_input("--map", exp.map):
        from msslam_teach.world.builtin import load_map

        load_map(exp.map)  # a bad map file is the user's, refused before training
    seed = exp.seed if args.seed is None else args.seed
    progress = show_progress(args)
    config = {"command": "joist-nn", **exp.to_dict(), "seed": seed}
    config["learning_rate"] = exp.train_config().lr  # the one in use (None means the optimizer's default)
    config["patience"] = exp.stop_patience
    config.pop("note")
    if args.seeds is not None:
        # the library's one sweep over the one runner (serial: the network trains on every core already)
        with _angle_from_path(exp, NoJoistRunError, UserError):
            result = sweep(ExperimentTask(exp), range(seed, seed + args.seeds), executor="serial", progress=progress, label=f"Fig. {exp.figure}")
        span = lambda s: {"mean": s["mean"], "min": s["min"], "max": s["max"]}  # noqa: E731
        stats = {k: span(result.summary[f"accuracy_{k}"]) for k in ACCURACIES if f"accuracy_{k}" in result.summary}
        stats.update({k: span(result.summary[k]) for k in ("epochs", "train_seconds")})
        baseline = {k: result.summary[f"baseline_{k}"]["mean"] for k in ("grid", "balanced")}
        rows = [
            {
                "seed": r["seed"],
                "accuracy": {k: r.get(f"accuracy_{k}") for k in ACCURACIES},
                "baseline": {k: r[f"baseline_{k}"] for k in ("grid", "balanced")},
                "epochs": r["epochs"],
                "best_epoch": r["best_epoch"],
                "stopped_early": bool(r["stopped_early"]),
                "train_seconds": r["train_seconds"],
            }
            for r in result.rows
        ]
        out = {"config": config, "seeds": list(result.seeds), "decision_metric": DECISION_METRIC, "stats": stats, "baseline": baseline, "rows": rows}
        if not args.json:
            out = {
                "config": config,
                "decides": _DECIDES,
                **{_label(k): f"{v['mean']:.4f} [{v['min']:.4f}, {v['max']:.4f}] (mean [min, max])" for k, v in stats.items()},
                **_baseline_lines(baseline),
            }
        emit(out, args.json, title=f"joist network, {exp.encoding} encoding, {args.seeds} seeds ({seed} to {seed + args.seeds - 1})")
        return 0
    with _angle_from_path(exp, NoJoistRunError, UserError):
        run_ = run_experiment(exp, seed=seed, progress=progress)
    summary = run_.summary()
    out = {
        "config": config,
        "decision_metric": summary["decision_metric"],
        "accuracy": summary["accuracy"],
        "baseline": summary["baseline"],
        "epochs": summary["epochs"],
        "best_epoch": summary["best_epoch"],
        "stopped_early": summary["stopped_early"],
        "train_seconds": summary["train_seconds"],
        "final_errors": summary["final_errors"],
        "angle": summary["angle"],
    }
    if summary["angle_info"]:
        out["angle_info"] = summary["angle_info"]
    if not args.json:
        acc = out.pop("accuracy")
        base = out.pop("baseline")
        out.pop("decision_metric")
        out = {"config": out.pop("config"), "decides": _DECIDES, **{_label(k): v for k, v in acc.items()}, **_baseline_lines(base), **out}
    emit(out, args.json, title=f"joist network, {exp.encoding} encoding, map {exp.map}, {exp.data} data, seed {seed}")
    return 0
