"""Start-up of the command line: ``msslam-teach --help``, ``simulate --help`` and ``simulate`` beside ``python -c "import numpy"``.

Each command runs in a fresh Python process, as a user's shell would start
it, and the three are timed in turns within each round so that a busy
machine slows them alike; the figures are medians of wall time over the
rounds. The goals (issue: a fast start) are 0.5 s for ``--help`` and
``simulate --help`` (a subcommand's parser, with ``--sensors``, ``--method``
and ``--map``: it names the built-in sensors without importing the sensor
models or scanning the plugin entry points) and 1 s for ``simulate`` on a
quiet machine; compare the ratios to the NumPy import when the machine is
busy.
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np

COMMANDS = {
    "import_numpy": [sys.executable, "-c", "import numpy"],
    "help": [sys.executable, "-m", "msslam_teach", "--help"],
    "simulate_help": [sys.executable, "-m", "msslam_teach", "simulate", "--help"],
    "simulate": [sys.executable, "-m", "msslam_teach", "simulate"],
}
GOALS = {"help": 0.5, "simulate_help": 0.5, "simulate": 1.0}
HEAVY = ("torch", "scipy.stats", "matplotlib", "matplotlib.pyplot", "sklearn", "tqdm", "ipywidgets")

_PROBE = """
import sys
from msslam_teach import cli
cli.build_parser(None).format_help()
parser = cli.build_parser("simulate")
print(",".join(m for m in {heavy!r} if m in sys.modules))
"""


def _wall(cmd) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    took = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited with {proc.returncode}: {proc.stderr.strip()[-300:]}")
    return took


def run(quick: bool = False) -> dict:
    rounds = 3 if quick else 9
    times = {name: [] for name in COMMANDS}
    for cmd in COMMANDS.values():  # warm the file cache once
        _wall(cmd)
    for _ in range(rounds):
        for name, cmd in COMMANDS.items():
            times[name].append(_wall(cmd))
    out = {"rounds": rounds}
    base = float(np.median(times["import_numpy"]))
    for name, values in times.items():
        med = float(np.median(values))
        out[f"{name}_seconds"] = med
        out[f"{name}_best_seconds"] = float(np.min(values))
        if name != "import_numpy":
            out[f"{name}_over_numpy_import"] = med / base
            out[f"{name}_goal_seconds"] = GOALS[name]
            out[f"{name}_within_goal"] = bool(med <= GOALS[name])
    probe = subprocess.run([sys.executable, "-c", _PROBE.format(heavy=HEAVY)], capture_output=True, text=True, check=True)
    out["heavy_modules_for_help_and_simulate_parser"] = probe.stdout.strip() or "none"
    return out
