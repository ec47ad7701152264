"""``msslam-teach joist-nn``: learn the floor-joist map with a neural network (thesis Ch. 4)."""

from __future__ import annotations

from msslam_teach.commands._common import add_json, emit

NAME = "joist-nn"
HELP = "train the joist network (continuous, binary, bin or 1-D bin encoding) and score the learned map"


def add_arguments(p):
    from msslam_teach.learning.encodings import ENCODINGS
    from msslam_teach.learning.experiments import EXPERIMENTS
    from msslam_teach.learning.network import OPTIMIZERS

    p.add_argument("--figure", help=f"start from a thesis figure's settings ({', '.join(EXPERIMENTS)}); other options change it")
    p.add_argument("--encoding", choices=ENCODINGS, help="input encoding (default bin)")
    p.add_argument("--map", help="default, tight, rotated or a JSON map file (default default)")
    p.add_argument("--data", choices=("random", "path"), help="uniform samples or samples along a robot path (default random)")
    p.add_argument("--path", choices=("route", "lawnmower"), help="the path for --data path (default route)")
    p.add_argument("--pos-noise", type=float, metavar="S", help="position noise standard deviation, in (default 0)")
    p.add_argument("--sensor-noise", type=float, metavar="S", help="sensor noise standard deviation (default 0)")
    p.add_argument("--samples", type=int, metavar="N", help="number of readings (default 2000)")
    p.add_argument("--optimizer", choices=OPTIMIZERS, help="sgd (with momentum) or adam (default sgd)")
    p.add_argument("--learning-rate", type=float, metavar="LR", help="step size (default 0.1 for sgd, 0.01 for adam)")
    p.add_argument("--max-epochs", type=int, metavar="E", help="upper limit on epochs (default 1000)")
    p.add_argument("--patience", type=int, metavar="E", help="early-stopping patience in epochs (default: 200 for random data; path data train the whole --max-epochs budget and keep the best validation epoch)")
    p.add_argument("--angle", choices=("given", "estimate"), help="bin1d joist angle: the map's, or estimated by line tracking")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: the figure's, else 0)")
    p.add_argument("--seeds", type=int, metavar="K", help="run K seeds from --seed and report mean, min and max")
    p.add_argument("--progress", action="store_true", help="show a progress bar")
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


def run(args) -> int:
    from msslam_teach.learning.experiments import JoistExperiment, get_experiment, run_experiment, sweep

    overrides = {field: getattr(args, opt) for opt, field in _FIELDS.items() if getattr(args, opt) is not None}
    if "angle" not in overrides and overrides.get("encoding") == "bin1d" and (args.figure is None or get_experiment(args.figure).angle == "given"):
        overrides["angle"] = "estimate" if overrides.get("data", "random") == "path" else "given"
    base = get_experiment(args.figure) if args.figure else JoistExperiment(figure="custom")
    exp = get_experiment(base, **overrides)
    seed = exp.seed if args.seed is None else args.seed
    if seed < 0:
        raise ValueError(f"--seed must be >= 0, got {seed}")
    config = {"command": "joist-nn", **exp.to_dict(), "seed": seed}
    config.pop("note")
    if args.seeds is not None:
        if args.seeds < 1:
            raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
        result = sweep(exp, seeds=range(seed, seed + args.seeds), progress=args.progress)
        out = {"config": config, "seeds": result["seeds"], "decision_metric": result["decision_metric"], "stats": result["stats"], "baseline": result["baseline"], "rows": result["rows"]}
        if not args.json:
            out = {"config": config, "decides": _DECIDES, **{_label(k): f"{v['mean']:.4f} [{v['min']:.4f}, {v['max']:.4f}]" for k, v in result["stats"].items()}, **_baseline_lines(result["baseline"])}
        emit(out, args.json, title=f"joist network, {exp.encoding} encoding, {args.seeds} seeds")
        return 0
    run_ = run_experiment(exp, seed=seed, progress=args.progress)
    summary = run_.summary()
    out = {"config": config, "decision_metric": summary["decision_metric"], "accuracy": summary["accuracy"], "baseline": summary["baseline"], "epochs": summary["epochs"], "best_epoch": summary["best_epoch"], "stopped_early": summary["stopped_early"], "train_seconds": summary["train_seconds"], "final_errors": summary["final_errors"], "angle": summary["angle"]}
    if summary["angle_info"]:
        out["angle_info"] = summary["angle_info"]
    if not args.json:
        acc = out.pop("accuracy")
        base = out.pop("baseline")
        out.pop("decision_metric")
        out = {"config": out.pop("config"), "decides": _DECIDES, **{_label(k): v for k, v in acc.items()}, **_baseline_lines(base), **out}
    emit(out, args.json, title=f"joist network, {exp.encoding} encoding, map {exp.map}, {exp.data} data, seed {seed}")
    return 0
