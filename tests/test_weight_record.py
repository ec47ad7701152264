"""The recorded FastSLAM weight comparison (results page): the "after" side is what this library gives, the "before" side differs only where the landmark weight is used."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from msslam_teach.experiments import results as rp

LANDMARK_FREE = ("none", "joist", "light")  # Table 6.1 rows without the IR landmark filter


@pytest.fixture(scope="module")
def record():
    return rp.load_weight_record()


def test_record_has_both_sides_with_their_commits(record):
    b, a = record["before"], record["after"]
    assert re.fullmatch(r"[0-9a-f]{40}", b["commit"]) and re.fullmatch(r"[0-9a-f]{40}", a["commit"]) and b["commit"] != a["commit"]
    assert b["modified"] is False and a["modified"] is False
    assert b["seeds"] == a["seeds"] == list(range(20))
    for side in (b, a):
        assert set(side["6.1"]) == {"none", "distance", "joist", "distance+joist", "light", "all"} and set(side["C.2"]) == {"distance", "all"}
        for rows in (side["6.1"], side["C.2"]):
            for metrics in rows.values():
                for values in metrics.values():
                    assert len(values) == 20 and all(math.isfinite(v) and v >= 0 for v in values)
        assert len(side["kidnap"]["recovered"]) == 20


def test_the_sides_differ_only_where_the_landmark_weight_is_used(record):
    b, a = record["before"], record["after"]
    for row in LANDMARK_FREE:
        assert b["6.1"][row] == a["6.1"][row], row
    for row in ("distance", "distance+joist", "all"):
        assert b["6.1"][row]["mse"] != a["6.1"][row]["mse"], row


def test_a_rerun_seed_gives_the_after_side_exactly(record):
    seed = 7
    fresh = rp.run_weight_side([seed], executor="serial")
    i = record["after"]["seeds"].index(seed)
    for name in rp.WEIGHT_METRICS:
        assert set(fresh[name]) == set(record["after"][name])
        for row, metrics in fresh[name].items():
            for metric, values in metrics.items():
                assert values == [record["after"][name][row][metric][i]], (name, row, metric)
    for metric, values in fresh["kidnap"].items():
        assert values == [record["after"]["kidnap"][metric][i]], metric


def test_weight_table_pairs_the_seeds(record):
    header, rows = rp.weight_table(record, "6.1")
    assert len(rows) == 6 and len(header) == len(rows[0])
    by_row = {r[0]: r for r in rows}
    for key in LANDMARK_FREE:
        label = rp.tv.TABLES["6.1"][key]["mse"].row
        assert by_row[label][3] == "0 (the same runs)" and by_row[label][5] == "20 of 20"
    b = np.array(record["before"]["6.1"]["distance"]["mse"])
    a = np.array(record["after"]["6.1"]["distance"]["mse"])
    row = by_row[rp.tv.TABLES["6.1"]["distance"]["mse"].row]
    assert row[3].startswith(rp.fmt(np.mean(a - b), 2, signed=True) + " [")
    assert row[4] == f"{int(np.sum(a < b))} of 20"
    c2 = rp.weight_table(record, "C.2")[1]
    assert [r[0] for r in c2] == ["Distance Sensor Only", "All Sensors"]  # the thesis' column names: C.2 prints metrics as rows
    with pytest.raises(ValueError, match="not 'C.1'"):
        rp.weight_table(record, "C.1")


def test_a_record_of_mismatched_sides_is_refused(tmp_path, record):
    import json

    bad = json.loads(json.dumps(record))
    bad["before"]["seeds"] = bad["before"]["seeds"][:-1]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    with pytest.raises(ValueError, match="different seeds"):
        rp.load_weight_record(path)
    with pytest.raises(ValueError, match="not a git checkout"):
        rp.record_weight_comparison(tmp_path, path=tmp_path / "out.json", seeds=1)
