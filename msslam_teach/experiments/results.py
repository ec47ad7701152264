"""The book's page "Results against the thesis" (``book/results.md``): what it runs and how it shows it.

:func:`compute` runs every thesis table and figure the book reproduces, over
seeds, on one process pool: Tables 6.1, C.1 and C.2
(:func:`msslam_teach.experiments.slam_runs.table`), the joist network's maps of
Ch. 4 (:mod:`msslam_teach.learning.experiments`), the unknown start and the
kidnapped robot (:mod:`msslam_teach.experiments.recovery`,
:func:`msslam_teach.experiments.slam_runs.kidnap_trials`) and Fig. 6.13
(:func:`msslam_teach.experiments.slam_runs.compare_rerun_designs`), and the NEES of
the particle filter's and FastSLAM's clouds (:func:`nees_rows`,
:mod:`msslam_teach.experiments.consistency`). FastSLAM's landmark weight
before and after its Gaussian normaliser is a recorded comparison
(:func:`record_weight_comparison`, :data:`WEIGHT_RECORD`). The ``*_table``
functions set each result beside the thesis' own
(:mod:`msslam_teach.experiments.thesis_values`) as ``(header, rows)``, and
:func:`html_table` renders them.

Our figures are means over seeds with a 95% Student-t interval
(:func:`~msslam_teach.experiments.sweep.summarize`), printed to the precision
the thesis prints its figure with; the thesis' are single runs.
"""

from __future__ import annotations

import html
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from msslam_teach.experiments import thesis_values as tv
from msslam_teach.experiments.sweep import paired_difference

MINUS = "\u2212"

# ---------------------------------------------------------------------------
# formatting
# ---------------------------------------------------------------------------


def fmt(x: float, digits: int, signed: bool = False) -> str:
    """``x`` with ``digits`` decimals and a typographic minus (no ``-0.00``); ``signed`` puts ``+`` before a positive number."""
    if isinstance(digits, bool) or not isinstance(digits, (int, np.integer)) or digits < 0:
        raise ValueError(f"digits must be a whole number >= 0, got {digits!r}")
    x = float(x)
    if not np.isfinite(x):
        raise ValueError(f"cannot format {x!r}: expected a finite number")
    s = f"{x:.{int(digits)}f}"
    if float(s) == 0.0:
        s = s.lstrip("-")
    if signed and float(s) > 0:
        s = "+" + s
    return s.replace("-", MINUS)


def fmt_interval(summary: dict, digits: int, scale: float = 1.0, signed: bool = False) -> str:
    """``"13.28 [8.43, 18.13]"``: the mean and its 95% interval from a :func:`summarize` dict.

    ``scale`` multiplies all three (100 for a percentage); ``signed`` puts
    ``+`` before a positive mean (a difference). With one seed there is no
    interval, and only the value is shown.
    """
    mean = fmt(summary["mean"] * scale, digits, signed=signed)
    if summary["n"] < 2:
        return mean
    return f"{mean} [{fmt(summary['ci_low'] * scale, digits)}, {fmt(summary['ci_high'] * scale, digits)}]"


def in_interval(value: float, summary: dict) -> bool:
    """Whether ``value`` lies inside the summary's 95% interval (ends included)."""
    return bool(summary["ci_low"] <= float(value) <= summary["ci_high"])


def html_table(header, rows, caption: str | None = None, strong=()) -> str:
    """An accessible HTML table: a caption, column headers, and each row's first cell as its row header.

    Parameters
    ----------
    header : sequence of str
    rows : sequence of sequences of str
        Each as long as ``header``; cells are plain text (escaped here).
    caption : str, optional
    strong : iterable of int
        Indices of rows to set in bold.
    """
    header = [str(h) for h in header]
    if not header:
        raise ValueError("a table needs at least one column")
    strong = set(strong)
    label = html.escape(caption or header[0] or "table", quote=True)
    # a wide table scrolls sideways in its own region, which a keyboard user can reach (tabindex) and a screen reader names
    out = [f'<div class="msslam-results-scroll" role="region" aria-label="{label}" tabindex="0" style="overflow-x: auto">', '<table class="msslam-results">']
    if caption:
        out.append(f"<caption>{html.escape(caption)}</caption>")
    out.append("<thead><tr>" + "".join(f'<th scope="col">{html.escape(h)}</th>' for h in header) + "</tr></thead>")
    out.append("<tbody>")
    for i, row in enumerate(rows):
        cells = [str(c) for c in row]
        if len(cells) != len(header):
            raise ValueError(f"row {i} has {len(cells)} cells, the header {len(header)}: {cells!r}")
        b0, b1 = ("<strong>", "</strong>") if i in strong else ("", "")
        first = f'<th scope="row">{b0}{html.escape(cells[0])}{b1}</th>'
        out.append("<tr>" + first + "".join(f"<td>{b0}{html.escape(c)}{b1}</td>" for c in cells[1:]) + "</tr>")
    out.append("</tbody></table></div>")
    return "\n".join(out)


def yes_no(flag: bool) -> str:
    return "yes" if flag else "no"


# ---------------------------------------------------------------------------
# Tables 6.1, C.1, C.2 and the thesis' conclusions from them
# ---------------------------------------------------------------------------

ERROR_HEADER = (
    "configuration",
    "thesis MSE (in²)",
    "ours: MSE mean [95% CI]",
    "our seeds below the thesis' MSE",
    "thesis max (in)",
    "ours: max mean [95% CI]",
    "our seeds below the thesis' max",
    "thesis inside our interval (MSE / max)",
)


def seeds_below(value: float, values) -> str:
    """``"17 of 20"``: how many of our seeds had a lower error than the thesis' single run.

    The interval is the mean's; a single run is one draw from the spread
    of runs, so where it falls among our seeds says more about it.
    """
    v = np.asarray(values, dtype=float)
    return f"{int(np.sum(v < float(value)))} of {v.size}"


def error_table(result: dict, thesis_table: str = "6.1"):
    """Table 6.1 or C.1 beside the thesis: ``(header, rows)``.

    Parameters
    ----------
    result : dict
        :func:`msslam_teach.experiments.slam_runs.table`'s result holding every
        row of ``thesis_table`` (Table 6.1's result serves C.1, whose
        configurations are three of its six).
    thesis_table : str
        ``6.1`` or ``C.1``.
    """
    if thesis_table not in ("6.1", "C.1"):
        raise ValueError(f"error_table shows Table 6.1 or C.1, got {thesis_table!r} (Table C.2: c2_table)")
    rows = []
    for key, cells in tv.TABLES[thesis_table].items():
        if key not in result["rows"]:
            raise ValueError(f"the result has no row {key!r} of Table {thesis_table}; it has {', '.join(result['rows'])}")
        ours, values = result["rows"][key]["summary"], result["rows"][key]["values"]
        mse, mx = cells["mse"], cells["max_error"]
        rows.append(
            [
                mse.row,
                mse.text,
                fmt_interval(ours["mse"], mse.decimals),
                seeds_below(mse.value, values["mse"]),
                mx.text,
                fmt_interval(ours["max_error"], mx.decimals),
                seeds_below(mx.value, values["max_error"]),
                f"{yes_no(in_interval(mse.value, ours['mse']))} / {yes_no(in_interval(mx.value, ours['max_error']))}",
            ]
        )
    return list(ERROR_HEADER), rows


def rules_table(result: dict, rules: dict):
    """Table 6.1 under both rule sets beside the thesis: ``(header, rows)``.

    ``result`` is :func:`~msslam_teach.experiments.slam_runs.table`'s (the
    library's product rule and weighted mean), ``rules`` is
    :func:`thesis_rules_rows`' (the thesis' sum and k-means) on the same
    seeds; rows missing from ``rules`` are left out.
    """
    header = [
        "configuration",
        "thesis MSE (in²)",
        "ours: product, weighted mean",
        "ours: sum, k-means (the thesis' rules)",
        "thesis max (in)",
        "ours: product, weighted mean",
        "ours: sum, k-means (the thesis' rules)",
    ]
    rows = []
    for key, cells in tv.TABLES["6.1"].items():
        if key not in rules:
            continue
        mse, mx = cells["mse"], cells["max_error"]
        ours, theirs = result["rows"][key]["summary"], rules[key]["summary"]
        rows.append(
            [
                mse.row,
                mse.text,
                fmt_interval(ours["mse"], mse.decimals),
                fmt_interval(theirs["mse"], mse.decimals),
                mx.text,
                fmt_interval(ours["max_error"], mx.decimals),
                fmt_interval(theirs["max_error"], mx.decimals),
            ]
        )
    return header, rows


def c2_table(result: dict):
    """Table C.2 beside the thesis, transposed as the thesis prints it (metrics as rows): ``(header, rows)``."""
    header = ["metric", "thesis: distance only", "ours: distance only", "thesis: all sensors", "ours: all sensors"]
    rows = []
    for metric, (label, unit) in tv.C_2_ROWS.items():
        row = [f"{label} ({unit})"]
        for key in ("distance", "all"):
            cell = tv.TABLES["C.2"][key][metric]
            row += [cell.text, fmt_interval(result["rows"][key]["summary"][metric], cell.decimals)]
        rows.append(row)
    return header, rows


def c2_ratio(result: dict) -> float:
    """Our distance-only mean MSE after the failure over the fused one's (the thesis' is :func:`thesis_values.c2_ratio`)."""
    d = np.mean(result["rows"]["distance"]["values"]["mse_after"])
    a = np.mean(result["rows"]["all"]["values"]["mse_after"])
    return float(d / a)


def claim_difference(claim: tv.Claim, result: dict) -> dict:
    """Our paired difference ``better - worse`` of the claim's metric over the same seeds."""
    rows = result["rows"]
    for key in (claim.better, claim.worse):
        if key not in rows:
            raise ValueError(f"the Table {claim.table} result has no row {key!r}")
    return paired_difference(rows[claim.better]["values"][claim.metric], rows[claim.worse]["values"][claim.metric])


def claim_verdict(diff: dict) -> str:
    """``holds`` (the interval is below 0), ``reversed`` (above 0) or ``not shown`` (it spans 0).

    One run has no interval: ``lower in one run`` or ``not lower in one run``.
    """
    if diff["n"] < 2:
        return "lower in one run" if diff["mean"] < 0 else "not lower in one run"
    if diff["ci_high"] < 0:
        return "holds"
    if diff["ci_low"] > 0:
        return "reversed"
    return "not shown"


def claims_table(results: dict, rules: dict | None = None):
    """The thesis' conclusions from its tables, tested over our seeds: ``(header, rows)``.

    ``results`` maps ``"6.1"`` and ``"C.2"`` to :func:`~msslam_teach.experiments.slam_runs.table` results;
    with ``rules`` (:func:`thesis_rules_rows`) the Table 6.1 conclusions are also tested under the
    thesis' fusion rule and estimate.
    """
    header = ["the thesis concludes", "compared (metric)", "thesis: difference of its runs", "ours: paired difference [95% CI]", "over our seeds"]
    if rules is not None:
        header += ["ours, the thesis' rules: paired difference [95% CI]", "over our seeds, the thesis' rules"]
    rows = []
    for claim in tv.CLAIMS:
        d = claim_difference(claim, results[claim.table])
        digits = tv.TABLES[claim.table][claim.better][claim.metric].decimals
        row = [
            f"“{claim.quote}” ({claim.section})",
            f"{claim.better} − {claim.worse} ({claim.metric}, Table {claim.table})",
            fmt(claim.thesis_difference(), digits),
            fmt_interval(d, digits),
            claim_verdict(d),
        ]
        if rules is not None:
            if claim.table == "6.1" and claim.better in rules and claim.worse in rules:
                r = claim_difference(claim, {"rows": rules})
                row += [fmt_interval(r, digits), claim_verdict(r)]
            else:
                row += ["—", "—"]
        rows.append(row)
    return header, rows


# ---------------------------------------------------------------------------
# the joist network of Ch. 4 (Figs. 4.5–4.23)
# ---------------------------------------------------------------------------

JOIST_FIGURES = ("4.5", "4.6", "4.7", "4.9", "4.10", "4.12", "4.13", "4.14", "4.16", "4.17", "4.19", "4.21", "4.23")
"""The thesis' figures of learned maps, each an experiment of
:data:`msslam_teach.learning.experiments.EXPERIMENTS`. Figs. 4.12 and 4.13 are two runs of one
experiment (binary bits on the rotated map) with different seeds, as the thesis shows two runs."""


def figure_seeds(figure: str, n: int) -> list:
    """The seeds of a figure's row: its experiment's own seed (Fig. 4.12's "best run" is seed 1) and the ``n - 1`` after it."""
    from msslam_teach.learning.experiments import get_experiment

    first = get_experiment(figure).seed
    return list(range(first, first + int(n)))


LEARNED_AT = 0.95
"""A map counts as learned when its score reaches this."""
NOT_LEARNED_MARGIN = 0.05
"""... and as not learned when its score is within this of what a constant "no joist" map scores on the same cells."""


@dataclass(frozen=True)
class JoistAccuracyTask:
    """Picklable ``seed -> accuracies`` of one Ch. 4 experiment (:func:`~msslam_teach.experiments.runner.run_experiment`).

    Returns ``balanced``, ``grid``, ``covered`` and, for path data,
    ``crossings`` and ``crossings_constant`` (what the constant "no joist"
    map scores on the same cells near the crossings), plus ``epochs`` and
    ``cpu_seconds``.
    """

    figure: str

    def __call__(self, seed: int) -> dict:
        from msslam_teach.experiments.runner import run_experiment
        from msslam_teach.learning.experiments import sign_accuracy

        t0 = time.process_time()
        run = run_experiment(self.figure, seed=int(seed))
        out = {k: float(run.accuracy[k]) for k in ("balanced", "grid", "covered")}
        if run.accuracy.get("crossings") is not None:
            out["crossings"] = float(run.accuracy["crossings"])
            out["crossings_constant"] = float(sign_accuracy(np.full(run.truth.shape, -1.0), run.truth, run.masks["crossings"]))
        out["epochs"] = float(run.train.epochs)
        out["cpu_seconds"] = time.process_time() - t0
        return out


def joist_score(summary: dict, path: bool):
    """The score a verdict rests on and the constant map's score on the same cells.

    Random data: the balanced accuracy over the room (a constant map scores
    0.5). Path data: the accuracy near the path's joist crossings, because
    a path teaches only the joists it crosses (the thesis: "only joists that
    were crossed in the training data are shown", §4.3.3.1).
    """
    if path:
        return summary["crossings"], summary["crossings_constant"]["mean"]
    return summary["balanced"], 0.5


def joist_verdict(score: float, constant: float) -> str:
    """``learned`` (score >= :data:`LEARNED_AT`), ``not learned`` (within :data:`NOT_LEARNED_MARGIN` of the constant map) or ``partly``."""
    if score >= LEARNED_AT:
        return "learned"
    if score < constant + NOT_LEARNED_MARGIN:
        return "not learned"
    return "partly"


def _setting(exp) -> str:
    enc = {"bin1d": "1-D bin", "bin": "2-D bin"}.get(exp.encoding, exp.encoding)
    parts = [enc, f"{exp.map} map", "route" if exp.data == "path" else "random data"]
    if exp.pos_noise:
        parts.append(f"position σ {exp.pos_noise:g}")
    if exp.sensor_noise:
        parts.append(f"sensor σ {exp.sensor_noise:g}")
    return ", ".join(parts)


def joist_readings(joist: dict) -> list:
    """``[(figure, the thesis' reading, ours), ...]`` for every figure of :data:`JOIST_FIGURES`."""
    from msslam_teach.learning.experiments import get_experiment

    out = []
    for figure in JOIST_FIGURES:
        score, constant = joist_score(joist[figure], get_experiment(figure).data == "path")
        out.append((figure, tv.JOIST_FIGURES[figure].verdict, joist_verdict(score["mean"], constant)))
    return out


def joist_table(joist: dict):
    """The Ch. 4 maps beside the thesis' words: ``(header, rows)``.

    ``joist`` maps each figure of :data:`JOIST_FIGURES` to its sweep
    summary (``{metric: summarize(...)}``, as :func:`compute` returns).
    """
    from msslam_teach.learning.experiments import get_experiment

    header = [
        "Fig. and setting",
        "the thesis says",
        "seeds",
        "ours: balanced % [95% CI]",
        "ours: near crossings % [95% CI]",
        "constant map on the same cells %",
        "reading: the thesis / ours",
    ]
    rows = []
    for figure, theirs, ours in joist_readings(joist):
        exp = get_experiment(figure)
        s = joist[figure]
        path = exp.data == "path"
        _score, constant = joist_score(s, path)
        thesis = tv.JOIST_FIGURES[figure]
        seeds = figure_seeds(figure, s["balanced"]["n"])
        rows.append(
            [
                f"{figure}: {_setting(exp)}",
                f"“{thesis.quote}” ({thesis.reference}, {thesis.section})",
                f"1 (seed {seeds[0]})" if len(seeds) == 1 else f"{len(seeds)} (seeds {seeds[0]}–{seeds[-1]})",
                fmt_interval(s["balanced"], 1, 100),
                fmt_interval(s["crossings"], 1, 100) if path else "—",
                fmt(constant * 100, 1),
                f"{theirs} / {ours}" + ("" if ours == theirs else " (differs)"),
            ]
        )
    return header, rows


def joist_differences(joist: dict) -> list:
    """The figures where our reading is not the thesis': ``[(figure, ours, the thesis'), ...]``."""
    return [(figure, ours, theirs) for figure, theirs, ours in joist_readings(joist) if ours != theirs]


# ---------------------------------------------------------------------------
# finding the robot: unknown start and kidnap (Ch. 5, App. C; chapter 8)
# ---------------------------------------------------------------------------


def _count(k: int, n: int) -> str:
    return f"{k} of {n}"


def recovery_table(unknown: dict, pf_kidnap: dict, slam_kidnap: dict):
    """The unknown start and the two kidnapped-robot trials beside the thesis' words: ``(header, rows)``.

    ``unknown`` and ``pf_kidnap`` from :mod:`msslam_teach.experiments.recovery`,
    ``slam_kidnap`` from :func:`msslam_teach.experiments.slam_runs.kidnap_trials`.
    Steps are means with a 95% interval over the seeds where it happened.
    """
    header = [
        "trial",
        "the thesis says",
        "seeds",
        "found or detected",
        "steps to detect",
        "back on the robot",
        "steps to be back",
        "kidnap alarms before the jump",
    ]

    def steps(summary):
        return "—" if summary is None else fmt_interval(summary, 1)

    n = unknown["seeds"]
    rows = [
        [
            "unknown start, particle filter (chapter 5)",
            f"“{tv.UNKNOWN_START.quote}” ({tv.UNKNOWN_START.reference}); “{tv.UNKNOWN_START_END.quote}” ({tv.UNKNOWN_START_END.reference})",
            str(n),
            f"{_count(unknown['found_within'], n)} within {unknown['within']} steps",
            "—",
            _count(unknown["converged"], n),
            steps(unknown["steps_to_converge"]),
            f"— ({unknown['alarms']} raised while searching)",
        ]
    ]
    kid_words = f"“{tv.KIDNAP.quote}”; “{tv.KIDNAP_RECOVERY.quote}” ({tv.KIDNAP.reference})"
    n = pf_kidnap["seeds"]
    rows.append(
        [
            f"kidnapped robot, particle filter (chapter 5; jump before step {pf_kidnap['kidnap'][0]})",
            kid_words,
            str(n),
            _count(pf_kidnap["detected"], n),
            steps(pf_kidnap["steps_to_detect"]),
            _count(pf_kidnap["recovered"], n),
            steps(pf_kidnap["steps_to_recover"]),
            str(pf_kidnap["false_alarms"]),
        ]
    )
    n = slam_kidnap["seeds"]
    rows.append(
        [
            f"kidnapped robot, FastSLAM (chapter 8; jump before step {slam_kidnap['config']['kidnap'][0]})",
            kid_words,
            str(n),
            _count(slam_kidnap["detected"], n),
            steps(slam_kidnap.get("steps_to_detect")),
            _count(slam_kidnap["recovered"], n),
            steps(slam_kidnap.get("steps_to_converge")),
            str(slam_kidnap["false_alarms"]),
        ]
    )
    return header, rows


# ---------------------------------------------------------------------------
# Fig. 6.13: the learned joist map in the rerun (§6.3; chapter 7)
# ---------------------------------------------------------------------------

DRIVE_LABELS = {"same": "the same drive again (the thesis' rerun)", "new": "a second drive of the route"}


def learned_map_table(comparison: dict):
    """Fig. 6.13 beside the thesis' words: ``(header, rows)`` from :func:`~msslam_teach.experiments.slam_runs.compare_rerun_designs`.

    One row per drive: IR only, IR with the learned map (the library's
    default design), their paired difference and the seeds where the map
    helped, the true joist map's difference for scale, and whether the
    thesis' "error reduction" (:data:`thesis_values.LEARNED_MAP`) shows:
    ``holds`` when the difference's 95% interval is below 0. Means with
    their 95% intervals, in in².
    """
    header = [
        "rerun on",
        "IR only: MSE (in²)",
        "IR + learned map: MSE (in²)",
        "learned − IR only",
        "learned map better on",
        "true map − IR only (for scale)",
        "the thesis' error reduction, over our seeds",
    ]
    rows = []
    for drive, table in comparison["tables"].items():
        by_key = {r["key"]: r for r in table["rows"]}
        learned = next(r for r in table["rows"] if r["design"] is not None)
        true = by_key.get("true_map")
        rows.append(
            [
                DRIVE_LABELS.get(drive, drive),
                fmt_interval(table["ir_only"], 2),
                fmt_interval(learned["mse"], 2),
                fmt_interval(learned["difference"], 2, signed=True),
                _count(learned["better"], learned["n"]),
                "—" if true is None else fmt_interval(true["difference"], 2, signed=True),
                claim_verdict(learned["difference"]),
            ]
        )
    return header, rows


# ---------------------------------------------------------------------------
# why ours differ: the thesis' rules, and how far odometry alone drifts
# ---------------------------------------------------------------------------

THESIS_RULES = {"fusion": "sum", "estimate": "kmeans"}
"""The thesis' fusion rule (Alg. 5) and estimate (its heaviest k-means cluster, §6.1.2); the library's
defaults are the product rule and the weighted mean (chapter 7)."""

THESIS_RULES_ROWS = ("none", "distance", "distance+joist", "all")
"""The Table 6.1 rows the results page also runs under :data:`THESIS_RULES`: the ends of the table
and the rows of the thesis' conclusion that the joist sensor improves on the distance sensor."""


def thesis_rules_rows(seeds=20, rows=None, executor=None) -> dict:
    """Table 6.1's rows (all by default) run with :data:`THESIS_RULES` on the same seeds.

    Returns ``{row: {"summary": {metric: summary}, "values": {metric: [...]}}}`` for ``mse`` and ``max_error``.
    """
    from msslam_teach.experiments.runner import ExperimentTask
    from msslam_teach.experiments.sweep import sweep
    from msslam_teach.slam.experiments import get_table

    by_name = {e.name: e for e in get_table("6.1")}
    rows = list(by_name) if rows is None else list(rows)
    seed_list = list(range(int(seeds))) if isinstance(seeds, (int, np.integer)) else [int(x) for x in seeds]
    out = {}
    for name in rows:
        if name not in by_name:
            raise ValueError(f"Table 6.1 has no row {name!r}; expected one of {', '.join(by_name)}")
        res = sweep(
            ExperimentTask(by_name[name], {"fusion": THESIS_RULES["fusion"], "estimate": THESIS_RULES["estimate"]}),
            seed_list,
            executor=executor,
            metrics=["mse", "max_error"],
        )
        out[name] = {"summary": res.summary, "values": {m: res.values(m).tolist() for m in ("mse", "max_error")}}
    return out


@dataclass(frozen=True)
class DriftTask:
    """Picklable ``seed -> MSE`` of odometry alone over the first ``steps`` steps of the route (in²).

    What the §3.3 noise (encoder σ 1 in per 5 in, gyro σ 0.005 rad a turn)
    does to a robot that only counts: the distance-only filter after Table
    C.2's failure is in that state, from the estimate it had when the IR
    scanner failed.
    """

    steps: int = 32

    def __call__(self, seed: int) -> dict:
        from msslam_teach.experiments.simulate import simulate_run
        from msslam_teach.metrics import position_errors

        r = simulate_run("default", (), int(seed), "deadreckoning")
        err = position_errors(r.estimates, r.truth)[: int(self.steps)]
        return {"mse": float(np.mean(err**2))}


# ---------------------------------------------------------------------------
# is each filter's spread its error? NEES of the particle clouds (Gaussian-filters chapter)
# ---------------------------------------------------------------------------

NEES_FILTERS = {"pf": "particle filter (chapter 5)", "slam": "FastSLAM (Table 6.1)"}
"""The filters whose clouds the NEES table tests, on every sensor configuration of Table 6.1."""


def nees_rows(seeds=20, executor=None) -> dict:
    """Every Table 6.1 configuration under both filters of :data:`NEES_FILTERS`, with the NEES of its cloud at every step.

    Each run is a :class:`~msslam_teach.experiments.consistency.CloudNeesTask`
    (FastSLAM's is the Table 6.1 run of the same seed). Returns
    ``{filter: {row: {"pose", "position": ConsistencyCheck, "mse", "max_error", "distinct": summary}}}``;
    the checks are :func:`~msslam_teach.experiments.consistency.nees_consistency`
    over the seeds (3 and 2 degrees of freedom).
    """
    from msslam_teach.experiments.consistency import CloudNeesTask, nees_consistency
    from msslam_teach.experiments.sweep import sweep
    from msslam_teach.slam.experiments import get_table

    seed_list = list(range(int(seeds))) if isinstance(seeds, (int, np.integer)) else [int(x) for x in seeds]
    out = {}
    for method in NEES_FILTERS:
        out[method] = {}
        for exp in get_table("6.1"):
            res = sweep(CloudNeesTask(method, exp.sensors), seed_list, executor=executor, metrics=["mse", "max_error", "distinct"])
            out[method][exp.name] = {
                "pose": nees_consistency(res.rows, "nees"),
                "position": nees_consistency(res.rows, "nees_position"),
                **{k: res.summary[k] for k in ("mse", "max_error", "distinct")},
            }
    return out


def _nees_cell(value: float) -> str:
    return "∞" if value == np.inf else fmt(value, 2)


def nees_table(nees: dict):
    """The NEES of both filters' clouds on every Table 6.1 configuration: ``(header, rows)``.

    Per row: the MSE; the NEES of the pose (3 degrees of freedom, 3 when the
    cloud's spread is its error) averaged over seeds and steps; the share of
    steps whose average over the seeds is inside its 95% band, and above it
    (over-confident); the same for the position alone (expected 2); and the
    fewest distinct particles a cloud kept (the median over seeds).
    """
    header = [
        "configuration",
        "filter",
        "MSE (in²)",
        "NEES of the pose (expected 3)",
        "steps inside the 95% band",
        "steps above it",
        "NEES of the position (expected 2)",
        "steps inside",
        "fewest distinct particles (median)",
    ]
    rows = []
    labels = {k: v["mse"].row for k, v in tv.TABLES["6.1"].items()}
    for name in tv.TABLES["6.1"]:
        for method, label in NEES_FILTERS.items():
            r = nees[method][name]
            pose, pos = r["pose"], r["position"]
            rows.append(
                [
                    labels[name],
                    label,
                    fmt_interval(r["mse"], 2),
                    _nees_cell(pose.overall),
                    f"{100 * pose.inside:.0f}%",
                    f"{100 * pose.above:.0f}%",
                    _nees_cell(pos.overall),
                    f"{100 * pos.inside:.0f}%",
                    f"{r['distinct']['median']:.0f}",
                ]
            )
    return header, rows


# ---------------------------------------------------------------------------
# the FastSLAM weight before and after its Gaussian normaliser (a recorded comparison)
# ---------------------------------------------------------------------------

WEIGHT_RECORD = Path(__file__).with_name("weight_before_after.json")
"""Table 6.1, C.2 and the FastSLAM kidnap over the same seeds under the landmark weight without and with
its normaliser, recorded by :func:`record_weight_comparison` (the side without it is an older commit of
the library, which this one cannot rerun)."""

WEIGHT_METRICS = {"6.1": ("mse", "max_error"), "C.2": ("mse_before", "mse_after")}
KIDNAP_METRICS = ("recovered", "steps_to_converge", "mse")


def weight_side(results: dict) -> dict:
    """The per-seed numbers the weight comparison keeps, from one library's results.

    ``results`` has ``"6.1"`` and ``"C.2"`` (:func:`~msslam_teach.experiments.slam_runs.table`)
    and ``"slam_kidnap"`` (:func:`~msslam_teach.experiments.slam_runs.kidnap_trials`),
    all over the same seeds.
    """
    out = {"seeds": list(results["6.1"]["config"]["seeds"])}
    for name, metrics in WEIGHT_METRICS.items():
        if list(results[name]["config"]["seeds"]) != out["seeds"]:
            raise ValueError(f"Table {name} ran on other seeds than Table 6.1")
        out[name] = {row: {m: [float(v) for v in r["values"][m]] for m in metrics} for row, r in results[name]["rows"].items()}
    kid = results["slam_kidnap"]
    if [int(r["seed"]) for r in kid["rows"]] != out["seeds"]:
        raise ValueError("the kidnap trials ran on other seeds than Table 6.1")
    out["kidnap"] = {m: [float(r[m]) for r in kid["rows"]] for m in KIDNAP_METRICS}
    return out


def run_weight_side(seeds=20, executor=None) -> dict:
    """:func:`weight_side` of this library: Table 6.1, C.2 and the FastSLAM kidnap on ``seeds``."""
    from msslam_teach.experiments.slam_runs import kidnap_trials, table

    return weight_side(
        {"6.1": table("6.1", seeds, executor=executor), "C.2": table("C.2", seeds, executor=executor), "slam_kidnap": kidnap_trials(seeds, executor=executor)}
    )


_SIDE_SCRIPT = """
import json, sys
from concurrent.futures import ProcessPoolExecutor

import msslam_teach
try:
    from msslam_teach.experiments.slam_runs import kidnap_trials, table
except ImportError:  # a library from before the runner was merged
    from msslam_teach.slam.experiments import kidnap_trials, table

seeds, workers = json.loads(sys.argv[1]), int(sys.argv[2])
with ProcessPoolExecutor(workers) as pool:
    out = {"6.1": table("6.1", seeds, executor=pool), "C.2": table("C.2", seeds, executor=pool), "slam_kidnap": kidnap_trials(seeds, executor=pool)}
out["file"] = msslam_teach.__file__
json.dump(out, sys.stdout, default=lambda o: o.item() if hasattr(o, "item") else str(o))
"""
"""One side of the weight comparison, run by a fresh interpreter that imports the library from its checkout.
It uses only what both versions have (``table`` and ``kidnap_trials``)."""


def _checkout_commit(root) -> dict:
    """The commit of the checkout at ``root`` and whether its library files differ from it."""
    import subprocess

    def git(*args):
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True)

    head = git("rev-parse", "HEAD")
    if head.returncode != 0:
        raise ValueError(f"{root} is not a git checkout of the library: cannot record which commit it is")
    return {"commit": head.stdout.strip(), "modified": git("diff", "--quiet", "HEAD", "--", "msslam_teach").returncode != 0}


def record_weight_comparison(before_checkout, path=WEIGHT_RECORD, seeds=20, after_checkout=None, workers: int = 2) -> Path:
    """Run Table 6.1, C.2 and the FastSLAM kidnap under two versions of the library at once and write both to ``path`` (JSON).

    ``before_checkout`` is a checkout of the library without the normaliser
    (``git worktree add ../before bb21783``); ``after_checkout`` one with it
    (default: this library's own checkout). Each side runs in a fresh
    interpreter importing the library from its checkout (``PYTHONPATH``),
    with ``workers // 2`` worker processes, both at the same time; each
    side's commit, and whether its library files differed from it, is
    recorded. Returns the path.
    """
    import json
    import os
    import subprocess
    import sys

    from msslam_teach.experiments.sweep import seed_list

    seeds = seed_list(seeds)
    if after_checkout is None:
        after_checkout = Path(__file__).resolve().parent.parent.parent
    roots = {"before": Path(before_checkout).resolve(), "after": Path(after_checkout).resolve()}
    where = {side: _checkout_commit(root) for side, root in roots.items()}
    each = str(max(1, int(workers) // 2))
    procs = {
        side: subprocess.Popen(
            [sys.executable, "-c", _SIDE_SCRIPT, json.dumps(seeds), each],
            stdout=subprocess.PIPE,
            cwd=str(root),
            env={**os.environ, "PYTHONPATH": str(root)},
            text=True,
        )
        for side, root in roots.items()
    }
    sides = {}
    for side, proc in procs.items():
        out, _ = proc.communicate()
        if proc.returncode != 0:
            raise RuntimeError(f"the {side} side ({roots[side]}) failed with exit code {proc.returncode}")
        results = json.loads(out)
        if not Path(results["file"]).resolve().is_relative_to(roots[side]):
            raise RuntimeError(f"the {side} side imported the library from {results['file']}, not from {roots[side]}")
        sides[side] = weight_side(results)
    weights = {
        "before": "exp(-nu^T S^-1 nu / 2); an unexplained observation exp(-gate/2)",
        "after": "N(nu; 0, S) = |2 pi S|^(-1/2) exp(-nu^T S^-1 nu / 2); an unexplained observation exp(-gate/2) |2 pi R|^(-1/2)",
    }
    record = {
        "what": "FastSLAM's landmark weight without (before) and with (after) its Gaussian normaliser: per seed, MSE in in², errors in in",
        **{side: {"weight": weights[side], **where[side], **sides[side]} for side in ("before", "after")},
    }
    Path(path).write_text(json.dumps(record, indent=1) + "\n")
    return Path(path)


def load_weight_record(path=WEIGHT_RECORD) -> dict:
    """The recorded weight comparison, checked: both sides on the same seeds, rows and metrics."""
    import json

    record = json.loads(Path(path).read_text())
    b, a = record["before"], record["after"]
    if b["seeds"] != a["seeds"]:
        raise ValueError(f"{path}: the two sides ran on different seeds")
    for name in WEIGHT_METRICS:
        if set(b[name]) != set(a[name]):
            raise ValueError(f"{path}: Table {name} has rows {sorted(b[name])} before and {sorted(a[name])} after")
    return record


def weight_table(record: dict, name: str = "6.1"):
    """Table ``name`` (6.1 or C.2) before and after the normaliser, paired by seed: ``(header, rows)``."""
    if name not in WEIGHT_METRICS:
        raise ValueError(f"the weight comparison has Tables {', '.join(WEIGHT_METRICS)}, not {name!r}")
    from msslam_teach.experiments.sweep import summarize

    metric = WEIGHT_METRICS[name][0 if name == "6.1" else 1]
    unit = {"mse": "MSE (in²)", "mse_after": "MSE after the IR fails (in²)"}[metric]
    header = ["configuration", f"{unit}, without the normaliser", "with it", "with − without, paired [95% CI]", "seeds lower with it", "seeds unchanged"]
    rows = []
    # Table C.2 prints its metrics as rows and its configurations as columns
    labels = {k: getattr(v[next(iter(v))], "row" if name == "6.1" else "column") for k, v in tv.TABLES[name].items()}
    for row in record["after"][name]:
        b, a = np.asarray(record["before"][name][row][metric]), np.asarray(record["after"][name][row][metric])
        d = paired_difference(a, b)
        rows.append(
            [
                labels.get(row, row),
                fmt_interval(summarize(b), 2),
                fmt_interval(summarize(a), 2),
                "0 (the same runs)" if np.array_equal(a, b) else fmt_interval(d, 2, signed=True),
                _count(int(np.sum(a < b)), a.size),
                _count(int(np.sum(a == b)), a.size),
            ]
        )
    return header, rows


# ---------------------------------------------------------------------------
# running it all
# ---------------------------------------------------------------------------


def _import_before_forking() -> None:
    """Import the libraries every worker needs in this process, before the pool forks its workers.

    Forked workers inherit what the parent has imported; otherwise each of
    them imports torch, and torch's optimizers import ``torch._dynamo`` the
    first time one is made (several seconds of processor time, once per
    worker). Making one throwaway optimizer here does that import once.
    Harmless where workers are spawned instead.
    """
    import torch

    import msslam_teach.experiments.slam_training  # noqa: F401
    import msslam_teach.learning.experiments  # noqa: F401  (torch, the encodings, the network)

    torch.optim.SGD([torch.zeros(1, requires_grad=True)], lr=0.1)


def compute(seeds: int = 20, joist_seeds: int = 1, learned_seeds: int = 1, executor=None, workers: int = 2) -> dict:
    """Run every result of the page on one process pool.

    Every sweep is submitted at once, from threads, to the same pool, the
    longest first, so the workers stay busy until the end. C.1 is not run
    again: its three configurations are rows of Table 6.1 (same sensors,
    same seeds, so the same runs).

    Parameters
    ----------
    seeds : int
        Seeds 0..N-1 of the tables, the unknown start, the kidnaps, the
        thesis' rules and the odometry drift.
    joist_seeds : int
        Seeds of each Ch. 4 figure, from its experiment's own seed
        (:func:`figure_seeds`); each trains a network for up to 1,000 epochs
        (3–11 s on one core).
    learned_seeds : int
        Seeds 0..N-1 of Fig. 6.13 (each trains a network on an IR-only run:
        about 17 s on one core).
    executor : Executor, optional
        A process pool to use (left open); by default one of ``workers``
        processes, closed afterwards.
    workers : int
        Worker processes of the pool made here (2: the course machines' cores).

    Returns
    -------
    dict
        ``"6.1"``, ``"C.2"`` (:func:`~msslam_teach.experiments.slam_runs.table`),
        ``thesis_rules`` (:func:`thesis_rules_rows` of :data:`THESIS_RULES_ROWS`), ``drift``
        (:class:`DriftTask` over the steps after the C.2 failure),
        ``slam_kidnap``, ``unknown_start``, ``pf_kidnap``, ``nees``
        (:func:`nees_rows`: both filters' clouds on Table 6.1's configurations), ``joist``
        (figure -> summary), ``learned_map``
        (:func:`~msslam_teach.experiments.slam_runs.compare_rerun_designs`),
        ``seconds`` (when each part was done, from the start, and
        ``total``) and ``config``.
    """
    from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

    from msslam_teach.experiments.recovery import kidnap_trials, unknown_start_trials
    from msslam_teach.experiments.slam_runs import compare_rerun_designs, table
    from msslam_teach.experiments.slam_runs import kidnap_trials as slam_kidnap_trials
    from msslam_teach.experiments.slam_training import RerunDesign
    from msslam_teach.experiments.sweep import sweep
    from msslam_teach.slam.experiments import FAIL_STEP

    for name, value in (("seeds", seeds), ("joist_seeds", joist_seeds), ("learned_seeds", learned_seeds), ("workers", workers)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be a whole number >= 1, got {value!r}")
    n = int(seeds)
    route_steps = 64  # the default route (Table C.2 fails the IR halfway, at step 32)
    t0 = time.perf_counter()
    own = executor is None
    if own:
        _import_before_forking()
    pool = ProcessPoolExecutor(max_workers=int(workers)) if own else executor
    seconds = {}

    def timed(name, fn, *args, **kw):
        def job():
            out = fn(*args, **kw)
            seconds[name] = time.perf_counter() - t0
            return out

        return job

    jobs = [
        (
            "learned_map",
            timed("learned_map", compare_rerun_designs, seeds=range(int(learned_seeds)), designs=(RerunDesign(),), drives=("same", "new"), executor=pool),
        )
    ]
    jobs += [(f"joist {fig}", timed(f"joist {fig}", sweep, JoistAccuracyTask(fig), figure_seeds(fig, joist_seeds), executor=pool)) for fig in JOIST_FIGURES]
    jobs += [
        ("6.1", timed("6.1", table, "6.1", n, executor=pool)),
        ("thesis_rules", timed("thesis_rules", thesis_rules_rows, n, rows=THESIS_RULES_ROWS, executor=pool)),
        ("C.2", timed("C.2", table, "C.2", n, executor=pool)),
        ("drift", timed("drift", sweep, DriftTask(route_steps - FAIL_STEP), range(n), executor=pool)),
        ("slam_kidnap", timed("slam_kidnap", slam_kidnap_trials, n, executor=pool)),
        ("unknown_start", timed("unknown_start", unknown_start_trials, n, executor=pool)),
        ("pf_kidnap", timed("pf_kidnap", kidnap_trials, n, executor=pool)),
        ("nees", timed("nees", nees_rows, n, executor=pool)),
    ]
    try:
        pool.submit(int).result()  # start the workers before any thread exists
        with ThreadPoolExecutor(max_workers=len(jobs)) as threads:
            futures = {}
            for name, job in jobs:
                futures[name] = threads.submit(job)
                time.sleep(0.02)  # keep the pool's queue in this order: the longest sweeps first
            done = {name: f.result() for name, f in futures.items()}
    finally:
        if own:
            pool.shutdown()
    out = {k: v for k, v in done.items() if not k.startswith("joist ")}
    out["drift"] = done["drift"].summary["mse"]
    out["joist"] = {k.removeprefix("joist "): v.summary for k, v in done.items() if k.startswith("joist ")}
    out["joist_cpu_seconds"] = {k.removeprefix("joist "): float(np.sum(v.values("cpu_seconds"))) for k, v in done.items() if k.startswith("joist ")}
    seconds["total"] = time.perf_counter() - t0
    out["seconds"] = seconds
    out["config"] = {
        "seeds": n,
        "joist_seeds": int(joist_seeds),
        "learned_seeds": int(learned_seeds),
        "workers": int(workers),
        "drift_steps": route_steps - FAIL_STEP,
    }
    return out


__all__ = [
    "NEES_FILTERS",
    "WEIGHT_RECORD",
    "load_weight_record",
    "nees_rows",
    "nees_table",
    "record_weight_comparison",
    "run_weight_side",
    "weight_side",
    "weight_table",
    "JOIST_FIGURES",
    "THESIS_RULES",
    "THESIS_RULES_ROWS",
    "DriftTask",
    "JoistAccuracyTask",
    "c2_ratio",
    "c2_table",
    "claim_difference",
    "claim_verdict",
    "claims_table",
    "compute",
    "error_table",
    "rules_table",
    "fmt",
    "fmt_interval",
    "html_table",
    "in_interval",
    "joist_differences",
    "joist_readings",
    "joist_score",
    "figure_seeds",
    "joist_table",
    "joist_verdict",
    "learned_map_table",
    "recovery_table",
    "seeds_below",
    "thesis_rules_rows",
]
