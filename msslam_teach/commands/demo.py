"""``msslam-teach demo``: the main job — the default map, all sensors, the best method."""

from __future__ import annotations

from msslam_teach.commands._common import add_json, add_seed, emit, file_to_write, json_keys

NAME = "demo"
HELP = "run the best available method on the default map with all sensors; write a figure (demo.png) and print a table"
EPILOG = json_keys(
    "config: command, map, sensors, seed, method, figure (the file written)",
    "<method> and deadreckoning: {mse (in²), rmse (in), max_error (in), steps, heading_error (rad)}",
)

# most capable first; the demo uses the first one that is installed
PREFERENCE = ("slam", "pf", "grid", "deadreckoning")


def add_arguments(p):
    p.add_argument("--out", default="demo.png", type=file_to_write("--out"), help="where to write the figure (default demo.png, in the current folder)")
    add_seed(p)
    add_json(p)


def best_method() -> str:
    from msslam_teach.experiments.methods import METHODS

    return next(m for m in PREFERENCE if m in METHODS)


def run(args) -> int:
    import os

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from msslam_teach.experiments.simulate import simulate_run
    from msslam_teach.metrics import position_errors
    from msslam_teach.viz.plots import plot_errors, plot_map, plot_paths
    from msslam_teach.world.builtin import builtin_map

    method = best_method()
    sensors = ("ir", "joist", "light", "compass")
    rows = {}
    for name in dict.fromkeys((method, "deadreckoning")):
        result = simulate_run("default", sensors, args.seed, name)
        rows[name] = result
    best = rows[method]
    world = builtin_map("default")
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 5.6))
    plot_map(world, ax=ax1)
    plot_paths(best.truth, best.estimates, ax=ax1, labels=("truth", method))
    if method != "deadreckoning":
        ax1.plot(rows["deadreckoning"].estimates[:, 0], rows["deadreckoning"].estimates[:, 1], ":", color="tab:orange", label="dead reckoning")
    ax1.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3, fontsize=8, frameon=False)
    ax1.set_title(f"default map, {method}, seed {args.seed}")
    for name, res in rows.items():
        plot_errors(position_errors(res.estimates, res.truth), ax=ax2, label=name)
    ax2.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=100, bbox_inches="tight")
    plt.close(fig)
    note = "" if method != "deadreckoning" else " (no localization method is installed yet: the demo shows the simulator and dead reckoning)"
    table = {name: {k: v for k, v in res.metrics.items()} for name, res in rows.items()}
    out = {"config": {"command": "demo", "map": "default", "sensors": list(sensors), "seed": args.seed, "method": method, "figure": args.out}}
    out.update(table)
    emit(out, args.json, title=f"msslam-teach demo: {method} on the default map{note}")
    if not args.json:
        print(f"figure written to {os.path.abspath(args.out)}")
    return 0
