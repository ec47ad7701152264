"""The page "Results against the thesis": the thesis' values, the tables' formatting, the §6.3 development table."""

import os
import re
from pathlib import Path

import numpy as np
import pytest

from msslam_teach.experiments import results as rp
from msslam_teach.experiments import thesis_values as tv
from msslam_teach.experiments.sweep import summarize

EXCERPTS = Path(__file__).with_name("data") / "thesis_excerpts.txt"


def _excerpt_runs():
    """``{first line number: [lines]}`` of the verbatim thesis lines kept for these tests."""
    runs, current = {}, None
    for line in EXCERPTS.read_text(encoding="utf-8").split("\n"):
        if line.startswith("# ") and current is None:
            continue
        m = re.fullmatch(r"@@ (\d+)", line)
        if m:
            current = runs.setdefault(int(m.group(1)), [])
        elif current is not None:
            current.append(line)
    for lines in runs.values():
        while lines and lines[-1] == "":
            lines.pop()
    return runs


RUNS = _excerpt_runs()
TEXT = "\n".join("\n".join(lines) for lines in RUNS.values())


def _flat(text: str) -> str:
    """Line breaks and hyphenation at line ends undone, whitespace collapsed."""
    text = re.sub(r"(?<=[a-z])-\n(?=[a-z])", "", text)
    return re.sub(r"\s+", " ", text)


def _block(start: str, lines: int) -> list:
    for run in RUNS.values():
        for i, line in enumerate(run):
            if line.startswith(start):
                return [l for l in run[i : i + lines] if l.strip()]
    raise AssertionError(f"{start!r} is not in the excerpts")


def _listed_pages(kind: str) -> dict:
    """``{"6.1": 135, ...}`` from the thesis' List of Tables or List of Figures (entries may wrap)."""
    entries, text = {}, []
    for first, run in RUNS.items():
        if first < 400:
            text += run
    joined = re.sub(r"\n(?!(?:\d|C)\.?\d*\.\d+ |List of)", " ", "\n".join(l for l in text if l.strip()))
    for line in joined.split("\n"):
        m = re.match(r"((?:\d+|C)\.\d+) (.*?)[ .]+(\d+)$", line)
        if m:
            entries[m.group(1)] = int(m.group(3))
    return entries


def test_the_excerpts_are_the_thesis_verbatim_where_the_whole_text_is_at_hand():
    assert len(RUNS) >= 30 and sum(map(len, RUNS.values())) >= 90
    path = os.environ.get("MSSLAM_THESIS_TEXT")
    if path:  # the whole thesis text, where a reader has it: every kept line is at its stated line number
        full = Path(path).read_text(encoding="utf-8").split("\n")
        for first, lines in RUNS.items():
            assert full[first - 1 : first - 1 + len(lines)] == lines, first


def test_table_cells_are_what_the_thesis_prints():
    t61 = _block("Table 6.1:", 12)
    c1 = _block("Table C.1:", 12)
    c2 = _block("Table C.2:", 13)
    for key, cells in tv.TABLES["6.1"].items():
        assert f"{cells['mse'].row} {cells['mse'].text} {cells['max_error'].text}" in t61, key
    for key, cells in tv.TABLES["C.1"].items():
        assert f"{cells['mse'].row} {cells['mse'].text} {cells['max_error'].text}" in c1, key
    assert "Distance Sensor Only All Sensors" in c2  # the columns: distance first
    for metric, (label, _unit) in tv.C_2_ROWS.items():
        assert f"{label} {tv.TABLES['C.2']['distance'][metric].text} {tv.TABLES['C.2']['all'][metric].text}" in c2, metric
    # spot checks, typed from the printed tables
    assert tv.table_value("6.1", "none", "mse").value == 64.84
    assert tv.table_value("6.1", "all", "max_error").text == "6.50"
    assert tv.table_value("C.1", "distance", "max_error").decimals == 1  # printed "8.4"
    assert tv.table_value("C.2", "distance", "mse_after").value == 163.30
    assert tv.c2_ratio() == pytest.approx(163.30 / 20.65)
    assert len(tv.TABLES["6.1"]) == 6 and len(tv.TABLES["C.1"]) == 3 and len(tv.TABLES["C.2"]) == 2
    with pytest.raises(ValueError, match="Table 6.1 has no row 'lidar'"):
        tv.table_value("6.1", "lidar", "mse")


def test_pages_are_the_thesis_lists_of_tables_and_figures():
    listed = _listed_pages("any")
    assert listed["6.1"] == 135 and listed["C.1"] == 184 and listed["C.2"] == 186 and listed["4.13"] == 77
    for value in tv.all_values():
        for number in re.findall(r"(?:\d+|C)\.\d+", value.source)[:1]:
            assert value.page == listed[number], (value.source, value.page, listed[number])


def test_quotes_are_verbatim():
    flat = _flat(TEXT)
    quotes = [v.quote for v in tv.FIGURES.values()] + [c.quote for c in tv.CLAIMS]
    assert len(quotes) == 23
    for q in quotes:
        assert q in flat, q
    assert {v.verdict for v in tv.JOIST_FIGURES.values()} == {"learned", "partly", "not learned"}
    assert tv.JOIST_FIGURES["4.5"].verdict == "not learned" and tv.JOIST_FIGURES["4.6"].verdict == "learned"


def test_thesis_values_agree_with_the_experiments_thesis_column():
    from msslam_teach.slam.experiments import TABLES, THESIS

    for table, rows in THESIS.items():
        for row, metrics in rows.items():
            for metric, value in metrics.items():
                assert tv.table_value(table, row, metric).value == value
        assert [e.name for e in TABLES[table]] == list(tv.TABLES[table])
    # the results page shows C.1 from Table 6.1's runs: its rows must be the same configurations
    t61 = {e.name: e for e in TABLES["6.1"]}
    for e in TABLES["C.1"]:
        assert (t61[e.name].sensors, t61[e.name].failures, t61[e.name].options) == (e.sensors, e.failures, e.options)


def test_claims_are_the_thesis_own_differences():
    diffs = {(c.better, c.worse): c.thesis_difference() for c in tv.CLAIMS}
    assert diffs[("distance+joist", "distance")] == pytest.approx(8.68 - 10.50)
    assert diffs[("all", "distance")] == pytest.approx(20.65 - 163.30)
    assert all(d < 0 for d in diffs.values())  # the thesis' runs bear out its own conclusions


# ---------------------------------------------------------------------------
# formatting
# ---------------------------------------------------------------------------


def _summary(values):
    return summarize(values)


def test_numbers_and_intervals_are_rounded_to_the_thesis_precision():
    assert rp.fmt(3.14159, 2) == "3.14"
    assert rp.fmt(-2.345, 1) == "\u22122.3"
    assert rp.fmt(-0.001, 2) == "0.00"  # no negative zero
    assert rp.fmt(8.449, 1) == "8.4"
    assert rp.fmt(0.014, 2, signed=True) == "+0.01" and rp.fmt(-2.36, 2, signed=True) == "\u22122.36"
    assert rp.fmt(0.001, 2, signed=True) == "0.00"
    with pytest.raises(ValueError, match="digits must be a whole number >= 0, got -1"):
        rp.fmt(1.0, -1)
    with pytest.raises(ValueError, match="finite"):
        rp.fmt(float("nan"), 2)
    s = _summary([10.0, 12.0, 14.0])
    assert rp.fmt_interval(s, 2) == f"12.00 [{s['ci_low']:.2f}, {s['ci_high']:.2f}]"
    assert s["ci_low"] < 10.0 and s["ci_high"] > 14.0
    assert rp.fmt_interval(_summary([0.5]), 1, 100) == "50.0"  # one seed: no interval
    assert rp.fmt_interval(_summary([1.08]), 2, signed=True) == "+1.08"
    assert rp.fmt_interval(_summary([0.9, 0.92, 0.94]), 1, 100).startswith("92.0 [")
    assert rp.in_interval(12.0, s) and not rp.in_interval(30.0, s)


def _fake_table(name, means, spread=1.0, n=5):
    """A result shaped like experiments.slam_runs.table's: per row, values around ``means[row][metric]``."""
    rng = np.random.default_rng(0)
    rows = {}
    for key, metrics in means.items():
        values = {m: (v + spread * rng.standard_normal(n)).tolist() for m, v in metrics.items()}
        rows[key] = {"values": values, "summary": {m: summarize(x) for m, x in values.items()}}
    return {"config": {"table": name}, "rows": rows}


def test_error_table_sets_ours_beside_the_thesis():
    fake = _fake_table("6.1", {k: {"mse": 10.0 + i, "max_error": 6.5} for i, k in enumerate(tv.TABLES["6.1"])}, spread=0.5)
    header, rows = rp.error_table(fake, "6.1")
    assert header[0] == "configuration" and len(rows) == 6
    none = dict(zip(header, rows[0]))
    assert none["configuration"] == "No Sensors" and none["thesis MSE (in²)"] == "64.84" and none["thesis max (in)"] == "16.30"
    s = fake["rows"]["none"]["summary"]["mse"]
    assert none["ours: MSE mean [95% CI]"] == f"{s['mean']:.2f} [{s['ci_low']:.2f}, {s['ci_high']:.2f}]"
    assert none["thesis inside our interval (MSE / max)"] == "no / no"  # 64.84 and 16.30 lie far outside
    assert none["our seeds below the thesis' MSE"] == "5 of 5"
    assert rows[5][-1].endswith("/ yes")  # 6.50 is inside an interval around 6.5
    below = sum(v < 6.50 for v in fake["rows"]["all"]["values"]["max_error"])
    assert 0 < below < 5 and rows[5][header.index("our seeds below the thesis' max")] == f"{below} of 5"
    # C.1 from Table 6.1's result, at the thesis' precision (its "8.4" has one decimal)
    header, c1 = rp.error_table(fake, "C.1")
    assert [r[0] for r in c1] == ["No Sensors", "Distance Sensor Only", "All Sensors"]
    assert re.fullmatch(r"\d+\.\d \[\d+\.\d, \d+\.\d\]", c1[1][header.index("ours: max mean [95% CI]")])
    with pytest.raises(ValueError, match="the result has no row 'distance' of Table 6.1; it has none"):
        rp.error_table(_fake_table("C.1", {"none": {"mse": 1.0, "max_error": 1.0}}), "6.1")
    with pytest.raises(ValueError, match="Table C.2: c2_table"):
        rp.error_table(fake, "C.2")


def test_c2_table_and_ratio():
    fake = _fake_table(
        "C.2",
        {
            "distance": {"mse_before": 8.0, "max_before": 4.0, "mse_after": 30.0, "max_after": 8.0},
            "all": {"mse_before": 3.0, "max_before": 3.0, "mse_after": 10.0, "max_after": 6.0},
        },
    )
    header, rows = rp.c2_table(fake)
    assert header == ["metric", "thesis: distance only", "ours: distance only", "thesis: all sensors", "ours: all sensors"]
    assert [r[0] for r in rows][2] == "Mean Square Error After Failure (in²)"
    assert rows[2][1] == "163.30" and rows[2][3] == "20.65"
    ratio = rp.c2_ratio(fake)
    d, a = np.mean(fake["rows"]["distance"]["values"]["mse_after"]), np.mean(fake["rows"]["all"]["values"]["mse_after"])
    assert ratio == pytest.approx(d / a) and 2.0 < ratio < 4.5


def test_claims_table_verdicts():
    fake61 = _fake_table(
        "6.1",
        {"none": {"mse": 40.0}, "distance": {"mse": 13.0}, "joist": {"mse": 30.0}, "distance+joist": {"mse": 13.2}, "light": {"mse": 9.0}, "all": {"mse": 4.0}},
        spread=0.3,
        n=8,
    )
    fakec2 = _fake_table("C.2", {"distance": {"mse_after": 35.0}, "all": {"mse_after": 11.0}}, n=8)
    header, rows = rp.claims_table({"6.1": fake61, "C.2": fakec2})
    verdicts = {r[1].split(" (")[0]: r[4] for r in rows}
    assert verdicts["all − distance+joist"] == "holds"
    assert verdicts["distance+joist − distance"] in ("not shown", "reversed")
    assert rp.claim_verdict({"n": 5, "mean": 1.0, "ci_low": 0.1, "ci_high": 2.0}) == "reversed"
    assert rp.claim_verdict(summarize([-3.0])) == "lower in one run"  # one run has no interval to hold
    assert rp.claim_verdict(summarize([0.5])) == "not lower in one run"
    assert rows[0][2] == "\u22121.82"  # 8.68 - 10.50, the thesis' own runs


def test_rules_table_and_claims_under_the_thesis_rules():
    ours = _fake_table(
        "6.1",
        {
            "distance+joist": {"mse": 8.0, "max_error": 5.6},
            "all": {"mse": 4.0, "max_error": 4.5},
            "distance": {"mse": 13.0, "max_error": 6.4},
            "none": {"mse": 40.0, "max_error": 10.0},
            "joist": {"mse": 24.0, "max_error": 8.8},
            "light": {"mse": 14.0, "max_error": 7.6},
        },
        spread=0.3,
        n=6,
    )
    theirs = _fake_table(
        "6.1",
        {"distance+joist": {"mse": 16.5, "max_error": 9.4}, "all": {"mse": 10.7, "max_error": 7.3}, "distance": {"mse": 16.4, "max_error": 8.0}},
        spread=0.3,
        n=6,
    )["rows"]
    header, rows = rp.rules_table(ours, theirs)
    assert [r[0] for r in rows] == ["Distance Sensor Only", "Distance and Joist Sensors", "All Sensors"]  # the thesis' order, rows run only
    assert rows[2][1] == "6.83" and rows[2][3].startswith(f"{theirs['all']['summary']['mse']['mean']:.2f} [")
    fakec2 = _fake_table("C.2", {"distance": {"mse_after": 35.0}, "all": {"mse_after": 11.0}}, n=6)
    header, rows = rp.claims_table({"6.1": ours, "C.2": fakec2}, theirs)
    assert header[-2:] == ["ours, the thesis' rules: paired difference [95% CI]", "over our seeds, the thesis' rules"]
    by = {r[1].split(" (")[0]: r for r in rows}
    assert by["all − distance+joist"][-1] == "holds"
    assert by["distance+joist − distance"][-1] == "not shown"  # 16.5 against 16.4 under the fake thesis' rules
    assert by["joist − none"][-2:] == ["—", "—"] and by["all − distance"][-2:] == ["—", "—"]  # not run under the rules / Table C.2
    assert by["joist − none"][4] == "holds"
    with pytest.raises(ValueError, match="Table 6.1 has no row 'radar'"):
        rp.thesis_rules_rows(2, rows=("radar",), executor="serial")


def test_odometry_drift_grows_with_the_steps():
    few, more = rp.DriftTask(steps=4)(0)["mse"], rp.DriftTask(steps=32)(0)["mse"]
    assert 0 < few < more  # a random walk: the mean squared error over more steps is larger


def test_html_table_is_escaped_and_labelled():
    out = rp.html_table(["a", "b < c"], [["row & 1", "x"], ["row 2", "<script>"]], caption='Table "1"', strong=[1])
    assert "<caption>Table &quot;1&quot;</caption>" in out
    assert '<th scope="col">b &lt; c</th>' in out
    assert '<th scope="row">row &amp; 1</th>' in out
    assert "<td><strong>&lt;script&gt;</strong></td>" in out and "<script>" not in out
    assert out.count("<tr>") == 3
    assert out.startswith('<div class="msslam-results-scroll" role="region" aria-label="Table &quot;1&quot;" tabindex="0"')
    with pytest.raises(ValueError, match="row 0 has 1 cells, the header 2"):
        rp.html_table(["a", "b"], [["only one"]])


def test_joist_verdicts_and_table():
    assert rp.joist_verdict(0.97, 0.5) == "learned"
    assert rp.joist_verdict(0.52, 0.5) == "not learned"
    assert rp.joist_verdict(0.80, 0.5) == "partly"
    assert rp.joist_verdict(0.70, 0.67) == "not learned"  # near the crossings a constant map already scores 0.67
    from msslam_teach.learning.experiments import get_experiment

    fake = {}
    for fig in rp.JOIST_FIGURES:
        score = 1.0 if fig in ("4.6", "4.7", "4.9", "4.10") else 0.5 if fig in ("4.5", "4.12", "4.13", "4.14") else 0.9
        s = {"balanced": summarize([score, score])}
        if get_experiment(fig).data == "path":
            s["crossings"] = summarize([score, score])
            s["crossings_constant"] = summarize([0.7, 0.7])
        fake[fig] = s
    header, rows = rp.joist_table(fake)
    assert len(rows) == 13 and [r[0].split(":")[0] for r in rows[5:7]] == ["4.12", "4.13"]
    by_fig = {r[0].split(":")[0]: dict(zip(header, r)) for r in rows}
    reading = "reading: the thesis / ours"
    assert by_fig["4.6"][reading] == "learned / learned"
    assert by_fig["4.12"][reading] == "partly / not learned (differs)"
    assert by_fig["4.17"][reading] == "learned / partly (differs)"
    assert by_fig["4.5"]["ours: near crossings % [95% CI]"] == "—" and by_fig["4.17"]["constant map on the same cells %"] == "70.0"
    assert by_fig["4.12"]["seeds"] == "2 (seeds 1–2)" and by_fig["4.13"]["seeds"] == "2 (seeds 0–1)"  # each from its experiment's own seed
    assert "p. 76" in by_fig["4.12"]["the thesis says"] and by_fig["4.23"]["Fig. and setting"].startswith("4.23: 1-D bin, default map, route")
    assert {f: o for f, o, _ in rp.joist_differences(fake)} == {"4.12": "not learned", "4.13": "not learned", "4.17": "partly"}
    assert rp.figure_seeds("4.12", 1) == [1] and rp.figure_seeds("4.23", 3) == [0, 1, 2]


def test_recovery_and_learned_map_tables():
    unknown = {"seeds": 20, "within": 20, "found_within": 18, "converged": 20, "steps_to_converge": summarize([3, 5, 22, 27]), "alarms": 1}
    pf = {
        "seeds": 20,
        "kidnap": [32, 48],
        "detected": 20,
        "recovered": 19,
        "false_alarms": 0,
        "steps_to_detect": summarize([2, 3, 4]),
        "steps_to_recover": summarize([2, 8]),
    }
    slam = {
        "seeds": 20,
        "config": {"kidnap": [60, 28]},
        "detected": 20,
        "recovered": 20,
        "false_alarms": 0,
        "steps_to_detect": summarize([1, 1]),
        "steps_to_converge": summarize([2, 3]),
    }
    header, rows = rp.recovery_table(unknown, pf, slam)
    assert rows[0][3] == "18 of 20 within 20 steps" and rows[1][5] == "19 of 20" and rows[2][7] == "0"
    assert rows[0][7] == "— (1 raised while searching)"
    assert "After 20 steps" in rows[0][1] and "p. 188" in rows[1][1]
    base = [10.0, 20.0, 30.0]
    comparison = {
        "tables": {
            "new": {
                "ir_only": summarize(base),
                "rows": [
                    {"key": "true_map", "design": None, "mse": summarize([5.0, 6.0, 7.0]), "difference": summarize([-5.0, -14.0, -23.0]), "better": 3, "n": 3},
                    {
                        "key": "mixture:0.25",
                        "design": object(),
                        "mse": summarize([8.0, 25.0, 20.0]),
                        "difference": summarize([-2.0, 5.0, -10.0]),
                        "better": 2,
                        "n": 3,
                    },
                ],
            }
        }
    }
    header, rows = rp.learned_map_table(comparison)
    row = dict(zip(header, rows[0]))
    assert row["learned map better on"] == "2 of 3" and row["the thesis' error reduction, over our seeds"] == "not shown"
    assert row["true map − IR only (for scale)"].startswith("−14.00 [") and row["rerun on"] == "a second drive of the route"


# ---------------------------------------------------------------------------
# the §6.3 development table, on a tiny input
# ---------------------------------------------------------------------------


def test_rerun_designs_on_one_seed_are_paired_and_match_the_library_run():
    from msslam_teach.experiments.slam_runs import compare_rerun_designs
    from msslam_teach.experiments.slam_training import RerunDesign, train_joist_map_from_slam
    from msslam_teach.learning import TrainConfig

    designs = (RerunDesign("mixture", 0.25), RerunDesign("gaussian", 0.05, 0.5))
    out = compare_rerun_designs(seeds=[101], designs=designs, drives=("new", "same"), executor="serial", max_epochs=3, samples=300, particles=30)
    assert out["seeds"] == [101] and set(out["tables"]) == {"new", "same"}
    new = out["tables"]["new"]
    assert [r["key"] for r in new["rows"]] == ["true_map", "mixture:0.25", "gaussian:0.05:0.5"]
    base = new["ir_only"]["mean"]
    for row in new["rows"]:
        assert row["n"] == 1 and row["differences"] == [pytest.approx(row["mse"]["mean"] - base)]
        assert row["better"] == int(row["mse"]["mean"] < base)
    assert new["rows"][1]["default"] and not new["rows"][2]["default"]
    assert new["best"] in ("mixture:0.25", "gaussian:0.05:0.5")
    # the same drive's IR only is the training drive; the new drive's differs (its own noise)
    same = out["tables"]["same"]
    assert same["ir_only"]["mean"] == pytest.approx(out["map"]["mse_training_drive"]["mean"])
    assert same["ir_only"]["mean"] != pytest.approx(base)
    # the first design on the first drive is the library's own §6.3 run
    lib = train_joist_map_from_slam(101, particles=30, samples=300, drive="new", train_config=TrainConfig(seed=101, max_epochs=3, patience=3, threads=1))
    assert lib.metrics["mse_learned"] == pytest.approx(new["rows"][1]["mse"]["mean"])
    assert lib.metrics["mse_ir_only"] == pytest.approx(base)
    # a second design on the same map is a different rerun
    assert new["rows"][2]["mse"]["mean"] != pytest.approx(new["rows"][1]["mse"]["mean"])
    # the drives the other way round, one design, no true map: the very same runs
    other = compare_rerun_designs(
        seeds=[101], designs=designs[:1], drives=("same", "new"), true_map=False, executor="serial", max_epochs=3, samples=300, particles=30
    )
    for drive in ("same", "new"):
        assert [r["key"] for r in other["tables"][drive]["rows"]] == ["mixture:0.25"]
        assert other["tables"][drive]["ir_only"]["mean"] == pytest.approx(out["tables"][drive]["ir_only"]["mean"])
        assert other["tables"][drive]["rows"][0]["mse"]["mean"] == pytest.approx(out["tables"][drive]["rows"][1]["mse"]["mean"])


def test_rerun_design_options_are_checked():
    from msslam_teach.experiments.slam_training import DEVELOPMENT_DESIGNS, DEVELOPMENT_SEEDS, FLOOR_CANDIDATES, RerunComparison, RerunDesign

    assert DEVELOPMENT_SEEDS == tuple(range(100, 120)) and 0.25 in FLOOR_CANDIDATES
    assert [d.key for d in DEVELOPMENT_DESIGNS] == ["gaussian:0.05:0.5"] + [f"mixture:{f:g}" for f in FLOOR_CANDIDATES]
    assert sum(d.is_default for d in DEVELOPMENT_DESIGNS) == 1
    with pytest.raises(ValueError, match="learned_floor must be a number in \\[0, 1\\), got 1.5"):
        RerunDesign("mixture", 1.5)
    with pytest.raises(ValueError, match="likelihood must be one of"):
        RerunDesign("cauchy", 0.25)
    with pytest.raises(ValueError, match="drives must name each"):
        RerunComparison(drives=("new", "new"))
    with pytest.raises(ValueError, match="drive must be one of"):
        RerunComparison(drives=("tomorrow",))
    with pytest.raises(ValueError, match="designs must be a non-empty sequence"):
        RerunComparison(designs=())


def test_recovery_trials_on_one_seed():
    from msslam_teach.experiments.recovery import KidnapTask, kidnap_trials, unknown_start_trials

    u = unknown_start_trials(seeds=[0], executor="serial")
    assert u["seeds"] == 1 and u["converged"] in (0, 1) and u["found_within"] <= u["converged"]
    if u["converged"]:
        assert u["steps_to_converge"]["n"] == 1 and 1 <= u["steps_to_converge"]["mean"] <= 64
    k = kidnap_trials(seeds=[2], executor="serial")
    row = k["rows"][0]
    assert k["detected"] == int(row["detected"]) and (row["steps_to_detect"] >= 0) == bool(row["detected"])
    with pytest.raises(ValueError, match="kidnap must be \\(step, route_step\\)"):
        KidnapTask(kidnap=(0, 5))
    with pytest.raises(ValueError, match="within must be a whole number of steps >= 1, got 0"):
        unknown_start_trials(seeds=1, within=0, executor="serial")


def test_compute_checks_its_arguments():
    with pytest.raises(ValueError, match="joist_seeds must be a whole number >= 1, got 0"):
        rp.compute(joist_seeds=0)
    with pytest.raises(ValueError, match="workers must be a whole number >= 1"):
        rp.compute(workers=True)
