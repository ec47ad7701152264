"""Chapter 6's five-seed table comes from recorded command-line runs: the record is what the code gives."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "book" / "data" / "joist_nn_runs.json"
FIGURES = ["4.5", "4.5", "4.6", "4.7", "4.9", "4.10", "4.12", "4.14", "4.16", "4.17", "4.19", "4.21", "4.23", "4.23", "4.23-rotated", "4.23-rotated"]


@pytest.fixture(scope="module")
def record():
    return json.loads(RECORD.read_text())


def test_record_has_every_row_of_the_table_on_five_seeds(record):
    runs = record["runs"]
    assert [r["figure"] for r in runs] == FIGURES
    for run in runs:
        res = run["result"]
        assert res["config"]["figure"] == run["figure"]
        assert res["seeds"] == [0, 1, 2, 3, 4] and [row["seed"] for row in res["rows"]] == [0, 1, 2, 3, 4]
        for row in res["rows"]:
            assert 0.0 <= row["accuracy"]["balanced"] <= 1.0 and 0.0 <= row["accuracy"]["grid"] <= 1.0
            assert (row["accuracy"]["crossings"] is None) == (res["config"]["data"] == "random")
        assert res["config"]["max_epochs"] == 1000


def test_a_rerun_seed_gives_its_recorded_row_exactly(record):
    """The bin network of Fig. 4.7, seed 2, trained again in a fresh process by the command line."""
    run = next(r for r in record["runs"] if r["figure"] == "4.7" and not r["options"])
    recorded = next(row for row in run["result"]["rows"] if row["seed"] == 2)
    out = subprocess.run(
        [sys.executable, "-m", "msslam_teach", "joist-nn", "--figure", "4.7", *run["options"], "--seed", "2", "--seeds", "1", "--json", "--no-progress"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=True,
    )
    (fresh,) = json.loads(out.stdout)["rows"]
    for key in ("seed", "accuracy", "baseline", "epochs", "best_epoch", "stopped_early"):
        assert fresh[key] == recorded[key], key
