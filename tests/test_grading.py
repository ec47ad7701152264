"""Every exercise master in solutions/ is gradable, and exercises/ is up to date.

For each ``solutions/<nn>_<topic>.ipynb`` this proves, with otter-grader's own
local grader:

* the solutions score full marks against every visible and hidden test;
* the blank student notebook committed in ``exercises/`` scores strictly less;
* the committed ``exercises/<nn>_<topic>/`` is byte for byte what
  ``otter assign`` (through ``msslam_teach.grading.assign``) generates now;
* the student notebook carries no solution and no hidden test.

Each master is assigned and graded once (a module-scoped fixture), since a
grading run executes the whole notebook.
"""

from __future__ import annotations

import filecmp
import importlib.util
import json
import re
import shutil
from pathlib import Path

import nbformat
import pytest

from msslam_teach import grading

pytestmark = pytest.mark.filterwarnings("ignore:The inplace keyword in DataFrame.drop")

ROOT = Path(__file__).resolve().parents[1]
MASTERS = sorted((ROOT / "solutions").glob("*.ipynb"))


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    """``graded(master)``: assign once into a temp dir, grade the solved and the blank notebook."""
    cache = {}

    def get(master: Path) -> dict:
        if master not in cache:
            tmp = tmp_path_factory.mktemp(f"grading-{master.stem}")
            fresh = tmp / "fresh"
            grading.assign(master, fresh, run_tests=False, autograder_dir=tmp / "autograder")
            zip_path, solved = grading.autograder_files(tmp / "autograder", master.stem)
            committed = ROOT / "exercises" / master.stem / f"{master.stem}.ipynb"
            cache[master] = {
                "fresh": fresh,
                "zip": zip_path,
                "solved": grading.grade_with_autograder(solved, zip_path),
                "blank": grading.grade_with_autograder(committed, zip_path) if committed.is_file() else None,
            }
        return cache[master]

    return get


def test_there_are_masters():
    assert MASTERS, "solutions/ holds no exercise masters"
    assert any(m.stem == "02_simulated_world" for m in MASTERS)


@pytest.mark.parametrize("master", MASTERS, ids=[m.stem for m in MASTERS])
def test_solutions_score_full_marks(master, graded):
    res = graded(master)["solved"]
    assert res.possible > 0
    assert res.full_marks, f"solutions of {master.name} scored {res.score}/{res.possible}: {res.questions}"
    assert len(res.questions) >= 1


@pytest.mark.parametrize("master", MASTERS, ids=[m.stem for m in MASTERS])
def test_blank_exercise_scores_less(master, graded):
    res = graded(master)
    blank = res["blank"]
    assert blank is not None, f"exercises/{master.stem}/{master.stem}.ipynb is missing: run `make assign`"
    assert blank.possible == res["solved"].possible
    assert blank.score < blank.possible, f"the blank {master.stem} notebook scored full marks"


@pytest.mark.parametrize("master", MASTERS, ids=[m.stem for m in MASTERS])
def test_exercises_match_fresh_assign(master, graded):
    fresh = graded(master)["fresh"]
    committed = ROOT / "exercises" / master.stem
    assert committed.is_dir(), f"exercises/{master.stem}/ is missing: run `make assign`"
    fresh_files = sorted(p.relative_to(fresh) for p in fresh.rglob("*") if p.is_file())
    committed_files = sorted(
        p.relative_to(committed) for p in committed.rglob("*") if p.is_file() and "__pycache__" not in p.parts and ".ipynb_checkpoints" not in p.parts
    )
    assert committed_files == fresh_files, "exercises/ holds other files than otter assign writes: run `make assign`"
    for rel in fresh_files:
        assert filecmp.cmp(fresh / rel, committed / rel, shallow=False), f"exercises/{master.stem}/{rel} is stale: run `make assign`"


@pytest.mark.parametrize("master", MASTERS, ids=[m.stem for m in MASTERS])
def test_student_notebook_hides_solutions_and_hidden_tests(master, graded):
    nb = nbformat.read(graded(master)["fresh"] / f"{master.stem}.ipynb", as_version=4)
    text = "\n".join(c.source for c in nb.cells)
    assert "BEGIN SOLUTION" not in text and "END SOLUTION" not in text
    tests = nb.metadata["otter"]["tests"]
    assert tests, "the student notebook has no visible tests"
    for name, test in tests.items():
        cases = [case for suite in test["suites"] for case in suite["cases"]]
        assert cases, f"{name} has no visible test"
        assert not any(case["hidden"] for case in cases), f"{name} leaks a hidden test"
    # the master does have hidden tests, so they really were removed
    master_text = json.dumps(nbformat.read(master, as_version=4).dict())
    assert "hidden: true" in master_text


def test_every_exercise_folder_has_a_master():
    folders = sorted(p.name for p in (ROOT / "exercises").iterdir() if p.is_dir() and not p.name.startswith((".", "__")))
    assert folders == [m.stem for m in MASTERS], "exercises/ and solutions/ disagree: a master was renamed or removed"


def test_assign_rejects_bad_master(tmp_path):
    with pytest.raises(ValueError, match="nope.ipynb"):
        grading.assign(tmp_path / "nope.ipynb", tmp_path / "out")
    with pytest.raises(ValueError, match="ipynb"):
        grading.assign(tmp_path / "master.txt", tmp_path / "out")


VARIANTS = ROOT / "tests" / "exercise_variants"


def load_variants(stem: str):
    path = VARIANTS / f"{stem}.py"
    spec = importlib.util.spec_from_file_location(f"exercise_variants_{stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def answer_cells(nb) -> dict:
    """The solution cells of each question: those between the previous check and ``grader.check("qN")``."""
    out, pending = {}, []
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        m = re.fullmatch(r'\s*grader\.check\("(q\w+)"\)\s*', cell.source)
        if m:
            out[m.group(1)] = pending
            pending = []
        elif "otter_assign_solution_cell" in cell.metadata.get("tags", []):
            pending.append(cell)
    return out


def put_answer(cells: dict, question: str, source) -> None:
    sources = [source] if isinstance(source, str) else list(source)
    assert question in cells, f"no question {question!r} in the notebook (has {sorted(cells)})"
    assert len(sources) == len(cells[question]), f"{question} has {len(cells[question])} answer cells, the variant gives {len(sources)}"
    for cell, src in zip(cells[question], sources):
        cell.source = src


def test_every_set_asks_four_questions_and_one_for_reasoning(graded):
    for master in MASTERS:
        questions = graded(master)["solved"].questions
        assert len(questions) >= 4, f"{master.stem} asks {len(questions)} questions, at least 4 expected"
        assert (VARIANTS / f"{master.stem}.py").is_file(), f"tests/exercise_variants/{master.stem}.py is missing"
        reasoning = load_variants(master.stem).REASONING
        assert reasoning and set(reasoning) <= set(questions), f"{master.stem}: REASONING {reasoning} must name its questions"
        points = [possible for _, possible in questions.values()]
        assert len(set(points)) > 1, f"{master.stem}: every question is worth {points[0]}: points follow the difficulty"


@pytest.mark.parametrize("master", MASTERS, ids=[m.stem for m in MASTERS])
def test_variants_are_judged_by_their_idea(master, graded, tmp_path):
    """Another correct method scores full marks; a student's wrong idea loses its question's points."""
    res = graded(master)
    variants = load_variants(master.stem)
    wrong = variants.WRONG
    assert wrong["question"] not in variants.ALTERNATIVES
    assert variants.ALTERNATIVES, f"{master.stem}: no alternative correct method to accept"
    _, solved = grading.autograder_files(res["zip"].parent, master.stem)
    nb = nbformat.read(solved, as_version=4)
    cells = answer_cells(nb)
    for question, source in variants.ALTERNATIVES.items():
        put_answer(cells, question, source)
    put_answer(cells, wrong["question"], wrong["answer"])
    path = tmp_path / f"{master.stem}.ipynb"
    nbformat.write(nb, path)
    got = grading.grade_with_autograder(path, res["zip"])
    for question, (score, possible) in got.questions.items():
        if question == wrong["question"]:
            assert score < possible, f"{master.stem} {question}: the wrong idea ({wrong['idea']}) scored full marks"
        else:
            assert score == possible, f"{master.stem} {question}: {score}/{possible} for a correct answer"


def test_grade_partial_answer_scores_between(tmp_path, graded):
    """A notebook with only question 1 answered scores q1's points and no more."""
    master = ROOT / "solutions" / "02_simulated_world.ipynb"
    res = graded(master)
    nb = nbformat.read(ROOT / "exercises" / master.stem / f"{master.stem}.ipynb", as_version=4)
    answers = [c for c in nb.cells if "otter_answer_cell" in c.metadata.get("tags", [])]
    answers[0].source = (
        "def is_joist(x, y, spacing, width, offset=0.0, angle=0.0):\n"
        "    across = np.asarray(x) * np.sin(angle) + np.asarray(y) * np.cos(angle) + offset\n"
        "    return np.mod(across, spacing + width) < width\n"
    )
    partial = tmp_path / f"{master.stem}.ipynb"
    nbformat.write(nb, partial)
    got = grading.grade_with_autograder(partial, res["zip"])
    q1_possible = res["solved"].questions["q1"][1]
    assert got.questions["q1"] == (q1_possible, q1_possible)
    assert got.score == pytest.approx(q1_possible)
    assert got.score < got.possible


def test_command_line_assign_and_errors(tmp_path, capsys):
    """``python -m msslam_teach.grading assign`` (what ``make assign`` runs) reproduces exercises/."""
    master = ROOT / "solutions" / "02_simulated_world.ipynb"
    (tmp_path / "solutions").mkdir()
    shutil.copy(master, tmp_path / "solutions" / master.name)
    code = grading.main(["assign", str(tmp_path / "solutions"), str(tmp_path / "exercises"), "--no-run-tests"])
    assert code == 0
    out = tmp_path / "exercises" / master.stem / master.name
    assert out.read_bytes() == (ROOT / "exercises" / master.stem / master.name).read_bytes()
    assert grading.main(["assign", str(tmp_path / "empty"), str(tmp_path / "x")]) == 2
    assert "no exercise masters" in capsys.readouterr().err
    assert grading.main(["grade", str(tmp_path / "missing.ipynb"), str(master)]) == 2
