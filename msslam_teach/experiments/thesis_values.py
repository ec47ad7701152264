"""What the thesis reports, value by value, with where it says so (Oliver 2015).

The book's results page (``book/results.md``) sets every result the book
reproduces beside the thesis' own, and takes the thesis' side from here, never
from numbers typed into prose. Each entry names its table or figure, the
section and the printed page (the thesis' List of Tables and List of Figures),
so a reader can check it; ``tests/test_results_page.py`` reads the thesis text
and checks every entry against it.

The thesis gives numbers only for its three error tables (Table 6.1, C.1 and
C.2: single runs, MSE in in² and maximum error in in; the simulator's grid
unit is 1 in, §6.2). For the joist network of Ch. 4 (Figs. 4.5–4.23), the
unknown start (Figs. 5.13–5.15), the kidnapped robot (Fig. C.3) and the
learned joist map (Fig. 6.13) it shows pictures and says in words what they
show; those entries keep the thesis' words (``quote``) and the book's reading
of them (``verdict``).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ThesisValue:
    """One thing the thesis reports.

    Parameters
    ----------
    source : str
        The table or figure (``"Table 6.1"``, ``"Fig. 4.7"``).
    page : int
        The printed page of the table or figure (the thesis' List of Tables
        and List of Figures).
    section : str
        The section whose text discusses it (``"§6.2"``, ``"App. C.3.2"``).
    row, column : str
        The row and column label as the thesis prints them (tables only).
    value : float or None
        The number, for a table cell; None for a figure the thesis describes
        in words.
    unit : str
    quote : str
        The thesis' words about a figure, verbatim (line breaks aside).
    text : str
        The number as the thesis prints it (``"16.30"``), for tables.
    verdict : str
        The book's one-word reading of the quote, for comparing with a
        measured outcome: ``learned``, ``partly`` or ``not learned`` for the
        joist maps of Ch. 4; ``converged``, ``recovered`` or ``improved``
        for the runs.
    """

    source: str
    page: int
    section: str
    row: str = ""
    column: str = ""
    value: float | None = None
    unit: str = ""
    quote: str = ""
    verdict: str = ""
    text: str = ""

    @property
    def decimals(self) -> int:
        """Decimals the thesis prints the number with (``"8.4"``: 1): the precision to show ours at."""
        if not self.text:
            raise ValueError(f"{self.source} {self.row!r}: no printed number to take a precision from")
        return len(self.text.partition(".")[2])

    @property
    def reference(self) -> str:
        """``"Table 6.1, p. 135"``: where to look it up (a figure's words are in its section's text, often a page or two before it)."""
        return f"{self.source}, p. {self.page}"


def _cell(source, page, section, row, column, text, unit):
    return ThesisValue(source, page, section, row=row, column=column, value=float(text), unit=unit, text=text)


# --- Table 6.1 (p. 135, §6.2): FastSLAM on the simulated route, one run per configuration -----------------

_T61 = ("Table 6.1", 135, "§6.2")
TABLE_6_1 = {
    "none": ("No Sensors", "64.84", "16.30"),
    "distance": ("Distance Sensor Only", "10.50", "8.91"),
    "joist": ("Joist Sensor Only", "21.80", "9.45"),
    "distance+joist": ("Distance and Joist Sensors", "8.68", "9.60"),
    "light": ("Light Sensor Only", "12.85", "7.41"),
    "all": ("All Sensors", "6.83", "6.50"),
}
"""Row key (as in :data:`msslam_teach.slam.experiments.TABLES`) → (the thesis' row label, MSE in², max error in), as printed."""

# --- Table C.1 (p. 184, App. C.3.1): the same three configurations in the appended paper -------------------

TABLE_C_1 = {
    "none": ("No Sensors", "55.14", "16.32"),
    "distance": ("Distance Sensor Only", "16.19", "8.4"),
    "all": ("All Sensors", "7.69", "6.57"),
}

# --- Table C.2 (p. 186, App. C.3.2): the distance sensor fails halfway ------------------------------------

TABLE_C_2 = {
    "distance": ("Distance Sensor Only", {"mse_before": "7.97", "max_before": "7.46", "mse_after": "163.30", "max_after": "22.89"}),
    "all": ("All Sensors", {"mse_before": "8.27", "max_before": "6.86", "mse_after": "20.65", "max_after": "11.58"}),
}
C_2_ROWS = {
    "mse_before": ("Mean Square Error Before Failure", "in²"),
    "max_before": ("Max Error Before Failure", "in"),
    "mse_after": ("Mean Square Error After Failure", "in²"),
    "max_after": ("Max Error After Failure", "in"),
}
"""Table C.2 is printed transposed: its rows are the metrics, its columns the configurations."""


def _tables() -> dict:
    out = {}
    for name, rows, (source, page, section) in (("6.1", TABLE_6_1, _T61), ("C.1", TABLE_C_1, ("Table C.1", 184, "App. C.3.1"))):
        out[name] = {
            key: {
                "mse": _cell(source, page, section, label, "Mean Squared Error (MSE)" if name == "6.1" else "Mean Square Error", mse, "in²"),
                "max_error": _cell(source, page, section, label, "Max Error", mx, "in"),
            }
            for key, (label, mse, mx) in rows.items()
        }
    out["C.2"] = {
        key: {m: _cell("Table C.2", 186, "App. C.3.2", C_2_ROWS[m][0], label, v, C_2_ROWS[m][1]) for m, v in cells.items()}
        for key, (label, cells) in TABLE_C_2.items()
    }
    return out


TABLES = _tables()
"""``TABLES[table][row][metric]`` → :class:`ThesisValue`; ``table`` is ``6.1``, ``C.1`` or ``C.2``, ``row`` and
``metric`` as in :func:`msslam_teach.experiments.slam_runs.table`'s result."""


def table_value(table: str, row: str, metric: str) -> ThesisValue:
    """The thesis' cell, or a ValueError naming what exists."""
    if table not in TABLES:
        raise ValueError(f"unknown thesis table {table!r}; expected one of {', '.join(TABLES)}")
    if row not in TABLES[table]:
        raise ValueError(f"Table {table} has no row {row!r}; expected one of {', '.join(TABLES[table])}")
    if metric not in TABLES[table][row]:
        raise ValueError(f"Table {table} row {row!r} has no metric {metric!r}; expected one of {', '.join(TABLES[table][row])}")
    return TABLES[table][row][metric]


def c2_ratio() -> float:
    """The thesis' distance-only MSE after the failure over the fused one's (Table C.2): about 7.9."""
    return TABLES["C.2"]["distance"]["mse_after"].value / TABLES["C.2"]["all"]["mse_after"].value


# --- what the thesis concludes from Table 6.1 (§6.2) and Table C.2 (App. C.3.2) -----------------------------


@dataclass(frozen=True)
class Claim:
    """A conclusion the thesis draws from a table: configuration ``better`` has a lower error than ``worse``.

    ``metric`` is the table's column it rests on; ``quote`` is the thesis' words, in ``section``.
    """

    table: str
    better: str
    worse: str
    metric: str
    quote: str
    section: str

    def thesis_difference(self) -> float:
        """``better - worse`` in the thesis' single runs (negative when the thesis' own numbers bear it out)."""
        return TABLES[self.table][self.better][self.metric].value - TABLES[self.table][self.worse][self.metric].value


CLAIMS = (
    Claim("6.1", "distance+joist", "distance", "mse", "this error can be further reduced by incorporating a joist sensor", "§6.2"),
    Claim("6.1", "all", "distance+joist", "mse", "The error can be further reduced by incorporating both the joist sensor and light sensor.", "§6.2"),
    Claim(
        "6.1",
        "joist",
        "none",
        "mse",
        "using joist sensor or light sensor alone results in improved performance when compared to not having any sensors",
        "§6.2",
    ),
    Claim(
        "6.1",
        "light",
        "none",
        "mse",
        "using joist sensor or light sensor alone results in improved performance when compared to not having any sensors",
        "§6.2",
    ),
    Claim("C.2", "all", "distance", "mse_after", "the system did have reduced performance but was still capable of tracking its location", "App. C.3.2"),
)
"""The thesis' conclusions that two rows of its tables compare, in the order of its text."""


# --- Ch. 4: what the joist network learned (Figs. 4.5–4.23), in the thesis' words -------------------------


def _fig(number, page, section, verdict, quote):
    return ThesisValue(f"Fig. {number}", page, section, quote=quote, verdict=verdict)


JOIST_FIGURES = {
    "4.5": _fig("4.5", 68, "§4.3.1", "not learned", "the continuous encoding method does not learn the pattern"),
    "4.6": _fig("4.6", 69, "§4.3.1", "learned", "the map was recreated near flawlessly"),
    "4.7": _fig("4.7", 71, "§4.3.1", "learned", "the system successfully reproduces the map"),
    "4.9": _fig("4.9", 73, "§4.3.2.1", "learned", "the neural network successfully converged on the map"),
    "4.10": _fig("4.10", 74, "§4.3.2.1", "learned", "The system had no difficulty converging on the correct solution."),
    "4.12": _fig("4.12", 76, "§4.3.2.2", "partly", "the system is capable of learning the general pattern of the map. There are gaps in the stud lines"),
    "4.13": _fig("4.13", 77, "§4.3.2.2", "partly", "the general pattern of the joist is observable in the data, it is not as prominent"),
    "4.14": _fig("4.14", 78, "§4.3.2.2", "not learned", "These results showed poor performance in converging on the solution."),
    "4.16": _fig("4.16", 81, "§4.3.3.1", "partly", "The clear vertical lines demonstrate some insight into the location of the floor joist"),
    "4.17": _fig("4.17", 82, "§4.3.3.1", "learned", "a much more pronounced indication of where the joists are located"),
    "4.19": _fig("4.19", 84, "§4.3.3.2", "partly", "The vertical bands show some knowledge of the joist positions."),
    "4.21": _fig("4.21", 86, "§4.3.3.3", "partly", "The dark vertical bands show some knowledge of the location of the floor joists."),
    "4.23": _fig("4.23", 88, "§4.3.4", "partly", "good indication of the location of the 3 right most joists and some indication of the middle left joist"),
}
"""Figure → what the thesis says its learned map shows. Figs. 4.12 and 4.13 are two runs of one
experiment (binary encoding, rotated map): "Consecutive runs of the binary test resulted in very
different results" (§4.3.2.2)."""

# --- Ch. 5, App. C, Ch. 6: runs the thesis shows as pictures ------------------------------------------------

UNKNOWN_START = ThesisValue(
    "Fig. 5.14",
    112,
    "§5.2.2.3",
    value=20.0,
    unit="steps",
    text="20",
    quote="After 20 steps, the particles begin to converge on the robot’s location",
    verdict="converged",
)
"""The particle filter from an unknown start (Fig. 5.14 is the cloud after 20 steps, p. 112)."""

UNKNOWN_START_END = ThesisValue("Fig. 5.15", 113, "§5.2.2.3", quote="the particles have completely converged on the solution", verdict="converged")

KIDNAP = ThesisValue("Fig. C.3", 188, "App. C.3.3", quote="This event was successfully detected", verdict="recovered")
KIDNAP_RECOVERY = ThesisValue("Fig. C.3", 188, "App. C.3.3", quote="The particles rapidly re-converge on the correct location", verdict="recovered")

LEARNED_MAP = ThesisValue("Fig. 6.13", 140, "§6.3", quote="Which demonstrates an error reduction from the IR only experiment above.", verdict="improved")
"""FastSLAM with the IR sensor and the joist map learned during an IR-only run (the thesis gives no number)."""

FIGURES = {
    "unknown_start": UNKNOWN_START,
    "unknown_start_end": UNKNOWN_START_END,
    "kidnap": KIDNAP,
    "kidnap_recovery": KIDNAP_RECOVERY,
    "learned_map": LEARNED_MAP,
    **{f"joist {k}": v for k, v in JOIST_FIGURES.items()},
}
"""Every figure entry by a short key (the joist figures as ``"joist 4.7"``)."""


def all_values() -> list:
    """Every :class:`ThesisValue` of this module: the table cells, then the figures."""
    cells = [v for rows in TABLES.values() for metrics in rows.values() for v in metrics.values()]
    return cells + list(FIGURES.values())


__all__ = [
    "CLAIMS",
    "C_2_ROWS",
    "Claim",
    "FIGURES",
    "JOIST_FIGURES",
    "KIDNAP",
    "KIDNAP_RECOVERY",
    "LEARNED_MAP",
    "TABLES",
    "ThesisValue",
    "UNKNOWN_START",
    "UNKNOWN_START_END",
    "all_values",
    "c2_ratio",
    "table_value",
]
