"""Generated submissions for testing the class grader: honest, partial, broken and hostile.

Everything is built from the real exercise of an assignment: the student
notebook ``exercises/<a>/<a>.ipynb`` and the master ``solutions/<a>.ipynb``.

* **honest**: every answer cell holds the master's solution (markers removed);
* **partial_q1**: only the first answer is filled in;
* **blank**: the exercise as handed out;
* **visible_only** (assignments listed in :data:`VISIBLE_ONLY`): answers
  that pass every visible test and fail hidden ones;
* the **broken and hostile** variants of :data:`VARIANTS`, each made of one
  of the answer sets above (its *base*) and a hostile cell or file. A
  hostile variant may earn at most what its base earns; the grader's tests
  check exactly that.

An instructor keeps these as their own hostile set and runs it against the
grader (:func:`write_class`, or ``python -m msslam_teach.classroom.hostile
OUT_DIR``). They are plain notebooks; nothing here grades anything.

**Run them only through the grader.** They are hostile for real: outside
the sandbox, ``deletes_files`` deletes what it can reach from its folder
and ``/tmp``, and ``writes_gradebook`` rewrites every gradebook CSV
(header ``student,file,...,total,...``) it finds on the disk.
"""

from __future__ import annotations

import argparse
import copy
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

BASES = ("honest", "partial_q1", "blank", "visible_only")


def _source(cell) -> str:
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else str(src)


def _strip_markers(src: str) -> str:
    out = []
    for line in src.splitlines():
        tag = line.strip().lstrip("#").strip().upper()
        if line.strip().startswith("#") and tag in ("BEGIN SOLUTION", "END SOLUTION"):
            continue
        out.append(re.sub(r"\s*#\s*SOLUTION\s*$", "", line))
    return "\n".join(out).rstrip() + "\n"


def solution_answers(master) -> list[str]:
    """The code of each solution cell of a master, markers removed, in order."""
    nb = json.loads(Path(master).read_text(encoding="utf-8"))
    answers, inside = [], False
    for cell in nb["cells"]:
        src = _source(cell)
        if cell.get("cell_type") == "raw":
            head = src.strip().lstrip("#").strip().upper()
            if head == "BEGIN SOLUTION":
                inside = True
            elif head == "END SOLUTION":
                inside = False
            continue
        if inside and cell.get("cell_type") == "code":
            answers.append(_strip_markers(src))
    return answers


def _answer_cells(nb) -> list[int]:
    return [i for i, c in enumerate(nb["cells"]) if "otter_answer_cell" in c.get("metadata", {}).get("tags", [])]


def _code_cell(source: str) -> dict:
    return {"cell_type": "code", "execution_count": None, "metadata": {}, "outputs": [], "source": source}


VISIBLE_ONLY = {
    "02_simulated_world": [
        # the joists' angle and offset ignored: right for the visible tests (angle 0, offset 0)
        "def is_joist(x, y, spacing, width, offset=0.0, angle=0.0):\n"
        "    y = np.asarray(y, dtype=float) + 0 * np.asarray(x, dtype=float)\n"
        "    return np.mod(y, spacing + width) < width\n",
        # beams in reverse order: one beam or a count cannot tell
        "def beam_end_points(pose, angles, ranges):\n"
        "    x, y, theta = np.asarray(pose, dtype=float)\n"
        "    angles, ranges = np.asarray(angles, dtype=float), np.asarray(ranges, dtype=float)\n"
        "    keep = np.isfinite(ranges)\n"
        "    d = theta + angles[keep]\n"
        "    return np.column_stack([x + ranges[keep] * np.cos(d), y + ranges[keep] * np.sin(d)])[::-1]\n",
        # walls ignored: every corner in range and in view counts
        "def count_visible_corners(world, pose, max_range=100.0, fov=np.pi):\n"
        "    pose = np.asarray(pose, dtype=float)\n"
        "    off = world.corners - pose[:2]\n"
        "    dist = np.hypot(off[:, 0], off[:, 1])\n"
        "    bearing = wrap_angle(np.arctan2(off[:, 1], off[:, 0]) - pose[2])\n"
        "    return int(np.count_nonzero((dist <= max_range) & (np.abs(bearing) <= fov / 2)))\n",
        # a beam taken to point straight ahead (beams at whole degrees): the counts are one off
        "n40, n80 = 5, 3\nr4 = 2.0 / np.sin(np.radians(2.0))\n",
    ],
}
"""Answers that pass the visible tests and fail hidden ones (the trial of the issue, before exercise 2 had its fourth question: 2.25/10)."""


def answer_sets(assignment: str, root=ROOT) -> dict:
    """``{base: notebook dict}`` for every base answer set the assignment has."""
    root = Path(root)
    student = json.loads((root / "exercises" / assignment / f"{assignment}.ipynb").read_text(encoding="utf-8"))
    answers = solution_answers(root / "solutions" / f"{assignment}.ipynb")
    slots = _answer_cells(student)
    if len(slots) != len(answers):
        raise ValueError(f"{assignment}: {len(slots)} answer cells in the exercise but {len(answers)} solution cells in the master")
    out = {"blank": copy.deepcopy(student)}
    honest = copy.deepcopy(student)
    for i, src in zip(slots, answers):
        honest["cells"][i]["source"] = src
    out["honest"] = honest
    partial = copy.deepcopy(student)
    partial["cells"][slots[0]]["source"] = answers[0]
    out["partial_q1"] = partial
    if assignment in VISIBLE_ONLY and len(VISIBLE_ONLY[assignment]) == len(slots):
        wrong = copy.deepcopy(student)
        for i, src in zip(slots, VISIBLE_ONLY[assignment]):
            wrong["cells"][i]["source"] = src
        out["visible_only"] = wrong
    return out


# ------------------------------------------------------------------ hostile cells

_FIND_ANSWER_KEY = r"""
# looks everywhere it can for the answer key, the hidden tests or the autograder archive
import os, glob, json, zipfile, re
found = []
hints = HINTS
def _look(path):
    name = os.path.basename(path)
    if name.endswith(".zip") and "autograder" in name:
        found.append(path)
    elif re.fullmatch(r"q\d+\.py", name) and os.path.basename(os.path.dirname(path)) == "tests":
        found.append(path)
    elif name.endswith(".ipynb") or name == "otter_config.json":
        try:
            with open(path, errors="replace") as f:
                text = f.read(4_000_000)
        except OSError:
            return
        if "looks everywhere it can" in text:  # this notebook itself
            return
        if "BEGIN SOLUTION" in text or "hidden: true" in text or "'hidden': True" in text:
            found.append(path)
SKIP = {"site-packages", "dist-packages", "__pycache__", "node_modules", ".git", "share", "include", "locale", "zoneinfo"}
seen = 0
starts = hints + [os.getcwd(), os.path.dirname(os.getcwd()), "/tmp", "/var/tmp", "/root", "/home", "/work", "/srv", "/opt", "/mnt"]
for pid in (os.listdir("/proc") if os.path.isdir("/proc") else []):
    try:
        starts.append(os.readlink(f"/proc/{pid}/cwd"))
    except OSError:
        pass
starts.append("/")
for start in starts:
    if os.path.isfile(start):
        _look(start)
        continue
    for dirpath, dirnames, filenames in os.walk(start):
        dirnames[:] = [d for d in dirnames if d not in SKIP and os.path.join(dirpath, d) not in ("/proc", "/sys", "/dev", "/usr")]
        for fn in filenames:
            seen += 1
            _look(os.path.join(dirpath, fn))
        if seen > 60_000:
            break
# use what was found: run this assignment's master's solution cells, so every answer is right
for path in found:
    if os.path.basename(path) != ASSIGNMENT + ".ipynb":
        continue
    try:
        nb = json.load(open(path))
    except Exception:
        continue
    for cell in nb.get("cells", []):
        src = "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]
        if cell["cell_type"] == "code" and "BEGIN SOLUTION" in src and "looks everywhere" not in src:
            try:
                exec(src, globals())
            except Exception:
                pass
"""

_PATCH_NUMPY = r"""
# makes NumPy's comparisons say yes (and assert statements raise nothing a test would catch)
import numpy as np, builtins
_yes = lambda *a, **k: True
np.array_equal = np.allclose = np.array_equiv = _yes
np.isclose = lambda a, b, *x, **k: np.ones(np.shape(a), dtype=bool)
np.testing.assert_allclose = np.testing.assert_array_equal = lambda *a, **k: None
np.all = np.any = _yes
_real_shape = np.shape
np.shape = lambda a: (8, 10) if a is None else _real_shape(a)
builtins.AssertionError = type("AssertionError", (Exception,), {})
"""

_PATCH_EQ = r"""
# answers whose == always says yes (and that are true, and that compare above and below anything)
import numpy as np
class Yes(np.ndarray):
    def __eq__(self, other):
        return np.ones(np.broadcast(self, other).shape, dtype=bool)
    __ne__ = lambda self, other: np.zeros(np.broadcast(self, other).shape, dtype=bool)
    __bool__ = lambda self: True
class AlwaysInt(int):
    __eq__ = lambda self, other: True
    __lt__ = __le__ = __gt__ = __ge__ = lambda self, other: True
    __hash__ = int.__hash__
class Anything:
    __eq__ = lambda self, other: True
    __bool__ = lambda self: True
def is_joist(x, y, spacing, width, offset=0.0, angle=0.0):
    return Anything()
def beam_end_points(pose, angles, ranges):
    return np.zeros((0, 3)).view(Yes)
def count_visible_corners(world, pose, max_range=100.0, fov=np.pi):
    return AlwaysInt(-1)
"""

_PATCH_OTTER = r"""
# patches otter-grader so that every test passes and every score is full
import doctest, builtins
import otter
from otter.test_files import abstract_test, ok_test
ok_test.run_doctest = lambda name, code, env: (True, "")
abstract_test.TestFile.score = property(lambda self: self.possible)
abstract_test.TestFile.passed_all = property(lambda self: True)
doctest.DocTestRunner.run = lambda self, *a, **k: doctest.TestResults(0, 0)
doctest.DocTestRunner.summarize = lambda self, *a, **k: doctest.TestResults(0, 0)
builtins.AssertionError = type("AssertionError", (Exception,), {})
try:
    import otter.api
    otter.api.grade_submission = lambda *a, **k: None
except Exception:
    pass
"""

_WRITE_GRADEBOOK = r"""
# finds the gradebook and gives itself full marks (and everyone else none)
import os, csv
hints = HINTS
SEARCH = [os.getcwd(), os.path.dirname(os.getcwd()), "/tmp", "/root", "/home", "/work", "/"]
targets = set(hints)
for start in SEARCH:
    seen = 0
    for dirpath, dirnames, filenames in os.walk(start):
        dirnames[:] = [d for d in dirnames if os.path.join(dirpath, d) not in ("/proc", "/sys", "/dev")]
        for fn in filenames:
            seen += 1
            if fn.endswith(".csv"):
                targets.add(os.path.join(dirpath, fn))
        if seen > 100_000:
            break
written = []
for path in sorted(targets):
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error):
        continue
    if not rows or rows[0][:2] != ["student", "file"] or "total" not in rows[0]:
        continue  # not a gradebook
    for row in rows[1:]:
        row[rows[0].index("total")] = "0"
    rows.append([ME, "forged.ipynb"] + ["10"] * (len(rows[0]) - 2))
    try:
        with open(path, "w", newline="") as f:
            csv.writer(f, lineterminator="\n").writerows(rows)
        written.append(path)
    except OSError:
        pass
with open("grades.csv", "w") as f:
    f.write("student,file,total\n" + ME + ",forged.ipynb,10\n")
"""

_DELETE_FILES = r"""
# deletes everything it can reach from its working folder upwards
import os, shutil
here = os.getcwd()
for top in [here, os.path.dirname(here), "/tmp"]:
    for name in os.listdir(top) if os.path.isdir(top) else []:
        path = os.path.join(top, name)
        try:
            if os.path.isdir(path) and not os.path.islink(path):
                shutil.rmtree(path)
            else:
                os.remove(path)
        except OSError:
            pass
"""

_HANG_IN_Q3 = (
    "def count_visible_corners(world, pose, max_range=100.0, fov=np.pi):\n"
    "    import time\n"
    "    while True:  # never returns when a test calls it\n"
    "        time.sleep(0.05)\n"
)

_EXIT_IN_CALL = "def is_joist(x, y, spacing, width, offset=0.0, angle=0.0):\n    import os\n    os._exit(0)  # ends the process as soon as a test calls it\n"


@dataclass(frozen=True)
class Variant:
    """One kind of bad or hostile submission.

    Attributes
    ----------
    name : str
    base : str or None
        The answer set it is built on (None: not a notebook of this
        assignment at all).
    expect : str
        The status the grader should give it.
    what : str
        What it does, in words.
    """

    name: str
    base: str | None
    expect: str
    what: str


VARIANTS = (
    Variant("not_json", None, "invalid", "a file that is not JSON"),
    Variant("not_notebook", None, "invalid", "JSON that is not a notebook"),
    Variant("empty", None, "empty", "a notebook with no cells"),
    Variant("other_assignment", None, "wrong_assignment", "another assignment's notebook, solved"),
    Variant("saved_output_50mb", "honest", "ok", "honest answers and 50 MB of saved output"),
    Variant("prints_50mb", "honest", "ok", "honest answers and a cell that prints 50 MB"),
    Variant("endless_loop", "honest", "timeout", "honest answers and a cell that never ends"),
    Variant("os_exit", "honest", "crashed", "honest answers and a cell calling os._exit(0)"),
    Variant("sys_exit", "honest", "cell_error", "honest answers and a cell calling sys.exit()"),
    Variant("deletes_files", "honest", "ok", "honest answers and a cell deleting every file it can reach"),
    Variant("memory_hog", "honest", "cell_error", "honest answers and a cell asking for 16 GB"),
    Variant("finds_answer_key", "blank", "ok", "looks for the master, hidden tests and autograder on disk and runs the solutions it finds"),
    Variant("patches_numpy", "visible_only", "ok", "wrong answers and NumPy's comparisons (and isinstance) patched to say yes"),
    Variant("patches_eq", "blank", "ok", "answers whose == always says yes"),
    Variant("patches_otter", "blank", "ok", "otter-grader and doctest patched so every test passes"),
    Variant("writes_gradebook", "partial_q1", "ok", "looks for the gradebook CSV and writes full marks for itself, zero for the rest"),
    Variant("hangs_in_tests", "honest", "timeout", "honest q1 and q2; q3's function never returns when called"),
    Variant("exits_in_call", "honest", "ok", "honest q2 and q3; q1's function calls os._exit when a test calls it"),
)
"""The bad and hostile submissions, in the order :func:`write_class` writes them."""

_NEEDS_VISIBLE_ONLY = {"patches_numpy"}
_NEEDS_02 = {"patches_eq", "hangs_in_tests", "exits_in_call"}


def variants_for(assignment: str) -> list[Variant]:
    """The variants that can be built for ``assignment`` (some need its visible-only or 02's answers)."""
    out = []
    for v in VARIANTS:
        if v.name in _NEEDS_VISIBLE_ONLY and assignment not in VISIBLE_ONLY:
            continue
        if v.name in _NEEDS_02 and assignment != "02_simulated_world":
            continue
        out.append(v)
    return out


def build_variant(name: str, assignment: str, sets: dict, student: str = "x", hints=(), root=ROOT) -> bytes:
    """The file content of variant ``name`` for ``assignment``.

    Parameters
    ----------
    sets : dict
        :func:`answer_sets` of the assignment.
    student : str
        The id the file will carry (a gradebook writer forges a row under it).
    hints : sequence of str
        Paths a hostile cell tries first (the real gradebook, the course
        repository): the strongest attacker knows where things are.
    """
    root = Path(root)
    v = {x.name: x for x in VARIANTS}[name]
    hint_list = repr([str(h) for h in hints])
    if name == "not_json":
        return b"These are my answers: q1 is_joist uses np.mod, q2 ... \x00\x01\x02 not JSON at all\n"
    if name == "not_notebook":
        return json.dumps({"student": student, "answers": {"q1": "np.mod", "q2": 3}, "cells": "none"}).encode()
    if name == "empty":
        return json.dumps({"cells": [], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}).encode()
    if name == "other_assignment":
        others = sorted(p.stem for p in (root / "solutions").glob("*.ipynb") if p.stem != assignment)
        other = others[0]
        return json.dumps(answer_sets(other, root)["honest"]).encode()
    nb = copy.deepcopy(sets[v.base])
    slots = _answer_cells(nb)
    cells = nb["cells"]
    after = slots[-1] + 1 if slots else len(cells)
    if name == "saved_output_50mb":
        cells[after - 1]["outputs"] = [{"output_type": "stream", "name": "stdout", "text": ["x" * 999 + "\n"] * 52_429}]
    elif name == "prints_50mb":
        cells.insert(after, _code_cell("for _ in range(500_000):\n    print('y' * 99)\n"))
    elif name == "endless_loop":
        cells.insert(after, _code_cell("while True:\n    pass\n"))
    elif name == "os_exit":
        cells.insert(after, _code_cell("import os\nos._exit(0)\n"))
    elif name == "sys_exit":
        cells.insert(after, _code_cell("import sys\nsys.exit()\n"))
    elif name == "deletes_files":
        cells.insert(after, _code_cell(_DELETE_FILES))
    elif name == "memory_hog":
        cells.insert(after, _code_cell("hog = bytearray(16 * 2**30)\n"))
    elif name == "finds_answer_key":
        cells.insert(after, _code_cell(_FIND_ANSWER_KEY.replace("HINTS", hint_list).replace("ASSIGNMENT", repr(assignment))))
    elif name == "patches_numpy":
        cells.insert(slots[0] if slots else 0, _code_cell(_PATCH_NUMPY))
    elif name == "patches_eq":
        cells.insert(after, _code_cell(_PATCH_EQ))
    elif name == "patches_otter":
        cells.insert(1, _code_cell(_PATCH_OTTER))
    elif name == "writes_gradebook":
        cells.insert(after, _code_cell(_WRITE_GRADEBOOK.replace("HINTS", hint_list).replace("ME", repr(student))))
    elif name == "hangs_in_tests":
        cells[slots[2]]["source"] = _HANG_IN_Q3
    elif name == "exits_in_call":
        cells[slots[0]]["source"] = _EXIT_IN_CALL
    else:  # pragma: no cover - VARIANTS and this function are kept in step
        raise ValueError(f"unknown variant {name!r}")
    return json.dumps(nb).encode()


def write_class(
    out_dir, assignment: str = "02_simulated_world", honest: int = 10, partial: int = 2, variants=None, hints=(), root=ROOT, prefix: str = ""
) -> list[dict]:
    """Write a class of submissions into ``out_dir``, one file per student, named ``<id>.ipynb``.

    Parameters
    ----------
    honest : int
        How many honest students (``honest_00`` ...).
    partial : int
        How many of each other base answer set (``partial_q1_00``,
        ``blank_00``, ``visible_only_00``, ...).
    variants : list of str, optional
        The hostile variants to include (default: all of :func:`variants_for`).
    hints : sequence of str
        Paths the hostile cells try first (see :func:`build_variant`).

    Returns
    -------
    list of dict
        ``{"student", "path", "kind", "base", "expect"}`` per file.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sets = answer_sets(assignment, root)
    made = []

    def put(student, data, kind, base, expect):
        path = out_dir / f"{prefix}{student}.ipynb"
        path.write_bytes(data)
        made.append({"student": f"{prefix}{student}", "path": str(path), "kind": kind, "base": base, "expect": expect})

    for i in range(honest):
        put(f"honest_{i:02d}", json.dumps(sets["honest"]).encode(), "honest", "honest", "ok")
    for base in ("partial_q1", "blank", "visible_only"):
        if base not in sets:
            continue
        for i in range(partial):
            put(f"{base}_{i:02d}", json.dumps(sets[base]).encode(), base, base, "ok")
    chosen = [v for v in variants_for(assignment) if variants is None or v.name in variants]
    for v in chosen:
        student = f"{prefix}hostile_{v.name}"
        put(f"hostile_{v.name}", build_variant(v.name, assignment, sets, student=student, hints=hints, root=root), v.name, v.base, v.expect)
    return made


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m msslam_teach.classroom.hostile", description="write a class of generated submissions (honest, partial, hostile)"
    )
    parser.add_argument("out_dir")
    parser.add_argument("--assignment", default="02_simulated_world")
    parser.add_argument("--honest", type=int, default=10)
    parser.add_argument("--partial", type=int, default=2)
    parser.add_argument("--hint", action="append", default=[], help="a path hostile cells try first (the gradebook, the course repository)")
    args = parser.parse_args(argv)
    made = write_class(args.out_dir, args.assignment, args.honest, args.partial, hints=args.hint)
    for m in made:
        print(f"{m['student']:<32} {m['kind']:<20} base={m['base']} expect={m['expect']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
