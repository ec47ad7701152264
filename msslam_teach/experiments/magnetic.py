"""The magnetometer's experiments (book chapter *Adding a sensor*): with and without it, paired over seeds.

Every run goes through the library's ordinary path
(:func:`~msslam_teach.experiments.simulate.simulate_run`: the simulator, the
method registry, the sensor registry): the only difference between a row's
two columns is ``"magnetic"`` in the sensor list. The simulator draws each
sensor from its own noise stream, so a seed's run without the magnetometer
is the same run, reading for reading, as with it, minus those readings: the
two columns are paired by seed (:func:`~msslam_teach.experiments.sweep.paired_difference`).

The 20 seeds of every setting take a few CPU-minutes, more than a book build
should spend, so :func:`record_magnetic_runs` keeps every seed's MSE in
``magnetic_runs.json`` beside this module and :func:`magnetic_table`
computes the chapter's table from that record; a test reruns a seed and
checks its recorded row exactly.
"""

from __future__ import annotations

import ast
import io
import json
import tokenize
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from msslam_teach.simconfig import NoiseConfig
from msslam_teach.world.magnetic_field import SIGMA

RECORD = Path(__file__).with_name("magnetic_runs.json")
SEEDS = tuple(range(20))
"""Seeds 0-19, the first 20 of the project's sweeps (:func:`~msslam_teach.experiments.sweep.seed_list`)."""


@dataclass(frozen=True)
class MagneticNoise(NoiseConfig):
    """The simulator's noise with the magnetometer's: ``magnetic_sigma`` in µT.

    The simulator hands its noise setting to every sensor's ``simulate``, and
    the models read their sigma from it, so one field added here reaches the
    reading and the three filters' models alike.
    """

    magnetic_sigma: float = SIGMA

    def __post_init__(self):
        super().__post_init__()
        v = self.magnetic_sigma
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
            raise ValueError(f"noise.magnetic_sigma must be a finite number > 0 µT, got {v!r}")


@dataclass(frozen=True)
class Setting:
    """One row of the table: a method and its sensors, run with and without ``magnetic``.

    ``laps`` drives the closed route that many times; ``failures`` are the
    simulator's (``{"ir": (first, last or None)}``).
    """

    key: str
    label: str
    method: str
    sensors: tuple
    failures: dict = field(default_factory=dict)
    laps: int = 1
    options: dict = field(default_factory=dict)


SETTINGS = (
    Setting("grid_joist", "grid filter, joist sensor", "grid", ("joist",)),
    Setting("pf_ir", "particle filter, IR", "pf", ("ir",)),
    Setting("pf_ir_failed", "particle filter, IR fails at step 16", "pf", ("ir",), {"ir": (16, None)}),
    Setting("slam_ir", "FastSLAM, IR, one lap", "slam", ("ir",)),
    Setting("slam_ir_failed", "FastSLAM, IR, two laps, IR fails at step 70", "slam", ("ir",), {"ir": (70, None)}, laps=2),
)


def setting(key: str) -> Setting:
    for s in SETTINGS:
        if s.key == key:
            return s
    raise ValueError(f"unknown magnetometer setting {key!r}; expected one of {', '.join(s.key for s in SETTINGS)}")


def world_of(s: Setting, map="default"):
    """The map of a setting, its route driven ``s.laps`` times."""
    from msslam_teach.slam.training import repeat_route
    from msslam_teach.world.builtin import load_map

    return repeat_route(load_map(map), int(s.laps))


def run_setting(s: Setting, seed: int, magnetic: bool, noise: NoiseConfig | None = None, map="default", **kw):
    """One run of a setting on ``seed``, with or without the magnetometer: the :class:`RunResult`.

    ``noise`` (a :class:`MagneticNoise`) sets the simulated sensors' noise and
    is handed to the method too, so its models assume the noise the robot
    really has; by default both are the library's defaults.
    """
    from msslam_teach.experiments.simulate import simulate_run

    sensors = tuple(s.sensors) + (("magnetic",) if magnetic else ())
    options = dict(s.options)
    if noise is not None:
        if s.method == "slam":
            options["sensor_options"] = {**dict(options.get("sensor_options") or {}), "noise": noise}
        else:
            options["noise"] = noise
    return simulate_run(world_of(s, map), sensors, int(seed), s.method, noise or MagneticNoise(), dict(s.failures), method_options=options, **kw)


@dataclass(frozen=True)
class MagneticTask:
    """``seed -> {setting/without: mse, setting/with: mse}`` for every setting (picklable, for a sweep)."""

    settings: tuple = SETTINGS

    def __call__(self, seed: int) -> dict:
        out = {}
        for s in self.settings:
            for magnetic in (False, True):
                out[f"{s.key}/{'with' if magnetic else 'without'}"] = float(run_setting(s, seed, magnetic).metrics["mse"])
        return out


def record_magnetic_runs(path=RECORD, seeds=SEEDS, executor=None, progress: bool = True) -> Path:
    """Run :class:`MagneticTask` on ``seeds`` and write every seed's row to ``path`` (JSON); returns the path."""
    from msslam_teach.experiments.sweep import sweep

    res = sweep(MagneticTask(), list(seeds), executor=executor, progress=progress)
    record = {
        "what": "chapter 7b: MSE (in^2) of each setting with and without the magnetometer, per seed",
        "settings": [s.key for s in SETTINGS],
        "seeds": list(res.seeds),
        "rows": res.rows,
    }
    Path(path).write_text(json.dumps(record, indent=1) + "\n")
    return Path(path)


def magnetic_table(path=RECORD) -> list:
    """The chapter's table from the record: per setting, both means and the paired difference (with - without).

    Returns a list of dicts ``key, label, without, with`` (summaries of the
    MSE), ``difference`` (:func:`paired_difference` of with - without: mean,
    95% t-interval ``ci_low``/``ci_high``, ``p_value``) and ``better`` (the
    seeds on which the magnetometer lowered the MSE), over ``n`` seeds.
    """
    from msslam_teach.experiments.sweep import paired_difference, summarize

    record = json.loads(Path(path).read_text())
    if record["settings"] != [s.key for s in SETTINGS]:
        raise ValueError(f"{path}: recorded for settings {record['settings']}, the library's are {[s.key for s in SETTINGS]}; rerun record_magnetic_runs")
    out = []
    for s in SETTINGS:
        a = np.array([r[f"{s.key}/with"] for r in record["rows"]])
        b = np.array([r[f"{s.key}/without"] for r in record["rows"]])
        out.append(
            {
                "key": s.key,
                "label": s.label,
                "n": int(a.size),
                "without": summarize(b),
                "with": summarize(a),
                "difference": paired_difference(a, b),
                "better": int(np.sum(a < b)),
            }
        )
    return out


def code_lines(source: str) -> int:
    """Lines of ``source`` that hold code: not blank, not only a comment, not part of a docstring."""
    tree = ast.parse(source)
    docs = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body:
            first = body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
                docs.update(range(first.lineno, first.end_lineno + 1))
    lines = set()
    skip = (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT, tokenize.ENDMARKER)
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type not in skip:
            lines.update(range(tok.start[0], tok.end[0] + 1))
    return len(lines - docs)


def model_lines() -> dict:
    """The magnetometer model's size: ``code`` lines (:func:`code_lines`) and ``total`` lines of its module."""
    import msslam_teach.sensing.magnetic as module

    source = Path(module.__file__).read_text()
    return {"code": code_lines(source), "total": len(source.splitlines())}


if __name__ == "__main__":  # python -m msslam_teach.experiments.magnetic [PATH]: rerecord the runs
    import sys

    print(record_magnetic_runs(sys.argv[1] if len(sys.argv) > 1 else RECORD))
