"""What holds the learned joist map back (§6.3, chapter 7's box "what holds the learned map back").

The box compares the map learned from the drawn training positions (the
thesis' roulette, §6.3) with the same draw placed at the true positions
(``positions="true"``, a diagnostic a real robot cannot run), on the
development seeds. The drawn-position half is already in the development
record (:data:`~msslam_teach.experiments.slam_training.DEVELOPMENT_RECORD`:
the learned map's balanced accuracy, ``sample_error_across``,
``angle_error`` and the second drive's MSEs with every floor), so only the
true-position half is run here (:class:`MapLimitsTask`), recorded by
:func:`record_map_limits_runs` into :data:`MAP_LIMITS_RECORD` with the library
commit, and :func:`map_limits_figures` computes the box's figures from both
records. A seed is about half a minute of network training, too long for a
book build; the test suite reruns one seed and checks it gives its recorded row.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from msslam_teach.experiments.slam_training import DEVELOPMENT_RECORD, RerunDesign, train_joist_map_from_slam
from msslam_teach.world.builtin import load_map

MAP_LIMITS_SEEDS = tuple(range(100, 110))
"""The development seeds the box's position comparison names (seeds 100–109)."""

MAP_LIMITS_DESIGN = RerunDesign("mixture", 0.05)
"""The rerun of the box's second-drive comparison: the mixture likelihood with the true map's floor."""

MAP_LIMITS_RECORD = Path(__file__).with_name("map_limits_runs.json")


@dataclass(frozen=True)
class MapLimitsTask:
    """Picklable ``seed -> metrics`` of :func:`train_joist_map_from_slam` on a second drive, with the rerun
    design :data:`MAP_LIMITS_DESIGN` and training ``positions`` (``true`` by default).

    Returns
    -------
    dict
        ``map_balanced_accuracy``, ``sample_error_across`` (in), ``angle_error``
        (rad), ``mse_training_drive``, ``new/ir_only`` and ``new/{design.key}``
        (in², one lap), as a :class:`~msslam_teach.experiments.slam_training.RerunComparison`
        row; and ``ir_error_across``: the root mean square (in) of the
        training drive's IR-only estimate across the joists over its lap.
    """

    positions: str = "true"
    design: RerunDesign = MAP_LIMITS_DESIGN
    map: str = "default"
    particles: int = 100
    samples: int = 2000
    max_epochs: int = 1000

    def __call__(self, seed: int) -> dict:
        from msslam_teach.learning import TrainConfig

        config = TrainConfig(seed=int(seed), max_epochs=self.max_epochs, patience=self.max_epochs, threads=1)  # as RerunComparison
        d = self.design
        res = train_joist_map_from_slam(
            seed,
            self.map,
            self.particles,
            self.samples,
            train_config=config,
            learned_sigma=d.learned_sigma,
            likelihood=d.likelihood,
            drive="new",
            positions=self.positions,
            learned_floor=d.learned_floor,
        )
        world = load_map(self.map)
        lap = len(res.with_map.estimates)
        est, truth = res.ir_only.estimates[:lap], res.ir_only.truth[:lap]
        across = world.joists.across(est[:, 0], est[:, 1]) - world.joists.across(truth[:, 0], truth[:, 1])
        out = {k: float(res.metrics[k]) for k in ("map_balanced_accuracy", "sample_error_across", "angle_error", "mse_training_drive")}
        out["new/ir_only"] = float(res.metrics["mse_ir_only"])
        out[f"new/{d.key}"] = float(res.metrics["mse_learned"])
        out["ir_error_across"] = float(np.sqrt(np.mean(across**2)))
        return out


def record_map_limits_runs(path=MAP_LIMITS_RECORD, seeds=MAP_LIMITS_SEEDS, executor=None, progress: bool = True):
    """Run :class:`MapLimitsTask` on ``seeds`` and write every seed's row to ``path`` (JSON), with the
    library commit it ran at. Returns the path."""
    from msslam_teach.experiments.slam_runs import _library_commit
    from msslam_teach.experiments.sweep import sweep

    task = MapLimitsTask()
    library = _library_commit()  # when the runs start
    res = sweep(task, list(seeds), executor=executor, progress=progress, label="map limits")
    record = {
        "what": "chapter 7 box 'what holds the learned map back': MapLimitsTask per seed (positions true), MSE in in²",
        "positions": task.positions,
        "design": task.design.key,
        "seeds": list(res.seeds),
        **library,
        "rows": res.rows,
    }
    Path(path).write_text(json.dumps(record, indent=1) + "\n")
    return Path(path)


def map_limits_figures(path=MAP_LIMITS_RECORD, development=DEVELOPMENT_RECORD) -> dict:
    """The box's figures from the two records (means over seeds).

    Returns
    -------
    dict
        ``seeds`` (the true-position record's), ``dev_seeds`` (all the
        development record's); over ``seeds``: ``accuracy_true`` and
        ``accuracy_drawn`` (balanced accuracy), ``ir_error_across`` (in),
        ``angle_error`` (rad), ``gain_true`` and ``gain_drawn`` (IR only's MSE
        minus the rerun's on the second drive, in², positive when the map
        helps), ``gain_true_interval`` and ``gain_drawn_interval`` (their
        summaries with the 95% interval, :func:`~msslam_teach.stats.summarize`);
        ``better_true`` / ``better_drawn`` (seeds where the rerun
        beats IR only); ``sample_error_across`` (in, of the drawn positions);
        ``true_minus_drawn``: the paired difference of ``gain_true`` and
        ``gain_drawn`` by seed, with its 95% interval
        (:func:`~msslam_teach.stats.paired_difference`); ``commit`` of the
        true-position runs.

    Raises
    ------
    ValueError
        If the records disagree where they must agree (the same seed's
        IR-only runs, its joist angle), or the record is for another design.
    """
    from msslam_teach.stats import paired_difference, summarize

    rec = json.loads(Path(path).read_text())
    dev = json.loads(Path(development).read_text())
    key = f"new/{MAP_LIMITS_DESIGN.key}"
    if rec["design"] != MAP_LIMITS_DESIGN.key or rec["positions"] != "true" or key not in dev["rows"][0]:
        raise ValueError(f"{path}: recorded for design {rec['design']} and positions {rec['positions']}; rerun record_map_limits_runs")
    by_seed = {r["seed"]: r for r in dev["rows"]}
    true_rows = rec["rows"]
    drawn_rows = [by_seed[r["seed"]] for r in true_rows]
    for t, d in zip(true_rows, drawn_rows):
        for same in ("new/ir_only", "angle_error", "mse_training_drive"):  # the same IR-only drives and angle
            if t[same] != d[same]:
                raise ValueError(f"seed {t['seed']}: {same} is {t[same]} in {path} and {d[same]} in {development}; rerecord both")

    def mean(rows, k):
        return float(np.mean([r[k] for r in rows]))

    def gains(rows):
        return np.array([r["new/ir_only"] - r[key] for r in rows])

    return {
        "seeds": [r["seed"] for r in true_rows],
        "dev_seeds": list(dev["seeds"]),
        "accuracy_true": mean(true_rows, "map_balanced_accuracy"),
        "accuracy_drawn": mean(drawn_rows, "map_balanced_accuracy"),
        "ir_error_across": mean(true_rows, "ir_error_across"),
        "angle_error": mean(true_rows, "angle_error"),
        "gain_true": float(gains(true_rows).mean()),
        "gain_drawn": float(gains(drawn_rows).mean()),
        "gain_true_interval": summarize(gains(true_rows)),
        "gain_drawn_interval": summarize(gains(drawn_rows)),
        "better_true": int((gains(true_rows) > 0).sum()),
        "better_drawn": int((gains(drawn_rows) > 0).sum()),
        "sample_error_across": mean(drawn_rows, "sample_error_across"),
        "true_minus_drawn": paired_difference(gains(true_rows), gains(drawn_rows)),
        "commit": rec["commit"],
    }


if __name__ == "__main__":  # python -m msslam_teach.experiments.map_limits [PATH]: rerecord the box's true-position runs
    import sys

    print(record_map_limits_runs(sys.argv[1] if len(sys.argv) > 1 else MAP_LIMITS_RECORD, executor=None))
