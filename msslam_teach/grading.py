"""Graded exercises with otter-grader: assign masters, grade notebooks locally.

Every chapter ends with an exercise set. Its instructor master lives in
``solutions/<nn>_<topic>.ipynb`` in otter-assign format v1 (solutions, visible
and hidden tests); ``otter assign`` turns it into

* a *student* notebook: solutions replaced by ``...``, hidden tests removed,
  visible tests kept in the notebook metadata so ``grader.check("q1")`` works
  offline;
* an *autograder* folder: the notebook with its solutions, every test, and a
  zip file that ``otter run`` grades submissions against.

Only the student side is committed (``exercises/<nn>_<topic>/``); the
autograder zip holds a timestamp in its name and in its members, so it is
rebuilt whenever a notebook is graded. :func:`assign` normalises the one
non-deterministic thing otter writes into the student notebook (random cell
ids), so ``make assign`` reproduces the committed files byte for byte.

Command line (used by ``make assign``)::

    python -m msslam_teach.grading assign solutions exercises
    python -m msslam_teach.grading grade exercises/02_simulated_world/02_simulated_world.ipynb \
        solutions/02_simulated_world.ipynb
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import nbformat


@dataclass(frozen=True)
class GradeResult:
    """The score of one graded notebook.

    Parameters
    ----------
    score : float
        Points earned over all questions.
    possible : float
        Points available.
    questions : dict
        ``{question name: (score, possible)}``.
    """

    score: float
    possible: float
    questions: dict = field(default_factory=dict)

    @property
    def full_marks(self) -> bool:
        return self.possible > 0 and abs(self.score - self.possible) < 1e-9


def _check_master(master) -> Path:
    master = Path(master)
    if master.suffix != ".ipynb":
        raise ValueError(f"exercise master must be an .ipynb notebook, got {str(master)!r}")
    if not master.is_file():
        raise ValueError(f"exercise master {str(master)!r} does not exist")
    return master


def run_otter_assign(master, result_dir, run_tests: bool = True) -> Path:
    """Run ``otter assign MASTER RESULT_DIR`` in a subprocess.

    Parameters
    ----------
    master : path
        The otter-assign master notebook.
    result_dir : path
        Where otter writes ``autograder/`` and ``student/`` (created).
    run_tests : bool
        Let otter run every test against the solutions first; a master whose
        own solutions fail its tests is then rejected.

    Returns
    -------
    Path
        ``result_dir``.
    """
    master = _check_master(master).resolve()
    result_dir = Path(result_dir).resolve()
    cmd = [sys.executable, "-m", "otter", "assign", str(master), str(result_dir)]
    if not run_tests:
        cmd.append("--no-run-tests")
    proc = subprocess.run(cmd, cwd=master.parent, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-15:]
        raise RuntimeError(f"otter assign failed for {master.name}:\n" + "\n".join(tail))
    return result_dir


def normalize_notebook(path, stem: str) -> None:
    """Give every cell a deterministic id (``<stem>-<index>``) and rewrite the file.

    otter assign creates its own cells (the init cell, ``grader.check``
    cells) with random ids; everything else it writes is a function of the
    master.
    """
    nb = nbformat.read(path, as_version=4)
    for i, cell in enumerate(nb.cells):
        cell["id"] = f"{stem[:50]}-{i:03d}"
    nbformat.write(nb, path)


def assign(master, out_dir, run_tests: bool = True, autograder_dir=None) -> Path:
    """Generate the student folder of one master into ``out_dir``.

    ``out_dir`` is replaced by otter's ``student/`` output: the student
    notebook (cell ids normalised) and any support files the master lists.

    Parameters
    ----------
    master : path
        ``solutions/<nn>_<topic>.ipynb``.
    out_dir : path
        ``exercises/<nn>_<topic>/``.
    run_tests : bool
        Check that the master's solutions pass its tests while assigning.
    autograder_dir : path, optional
        Also keep otter's ``autograder/`` output (solved notebook, autograder
        zip) there, for grading; by default it is discarded.

    Returns
    -------
    Path
        The student notebook in ``out_dir``.
    """
    master = _check_master(master)
    out_dir = Path(out_dir)
    with tempfile.TemporaryDirectory(prefix="otter-assign-") as tmp:
        run_otter_assign(master, Path(tmp) / "dist", run_tests=run_tests)
        student = Path(tmp) / "dist" / "student"
        notebooks = sorted(student.glob("*.ipynb"))
        if len(notebooks) != 1:
            raise RuntimeError(f"otter assign wrote {len(notebooks)} student notebooks for {master.name}, expected 1")
        normalize_notebook(notebooks[0], master.stem)
        if out_dir.exists():
            shutil.rmtree(out_dir)
        shutil.copytree(student, out_dir)
        if autograder_dir is not None:
            if Path(autograder_dir).exists():
                shutil.rmtree(autograder_dir)
            shutil.copytree(Path(tmp) / "dist" / "autograder", autograder_dir)
    return out_dir / notebooks[0].name


def autograder_files(autograder_dir, stem: str) -> tuple[Path, Path]:
    """The autograder zip and the solved notebook in an otter ``autograder/`` folder."""
    autograder_dir = Path(autograder_dir)
    zips = sorted(autograder_dir.glob("*.zip"))
    if len(zips) != 1:
        raise RuntimeError(f"otter assign wrote {len(zips)} autograder zips for {stem}, expected 1 (is `generate` on in its ASSIGNMENT CONFIG?)")
    return zips[0], autograder_dir / f"{stem}.ipynb"


def assign_all(solutions_dir="solutions", exercises_dir="exercises", run_tests: bool = True) -> list[Path]:
    """:func:`assign` every ``solutions_dir/*.ipynb`` into ``exercises_dir/<stem>/``."""
    masters = sorted(Path(solutions_dir).glob("*.ipynb"))
    if not masters:
        raise ValueError(f"no exercise masters (*.ipynb) in {str(solutions_dir)!r}")
    out = []
    for master in masters:
        out.append(assign(master, Path(exercises_dir) / master.stem, run_tests=run_tests))
        print(f"assigned {master} -> {out[-1]}")
    return out


def build_autograder(master, work_dir) -> tuple[Path, Path]:
    """Run otter assign into ``work_dir`` and return (autograder zip, solved notebook).

    The solved notebook is otter's autograder copy of the master: the
    solutions filled in, every test attached.
    """
    master = _check_master(master)
    dist = run_otter_assign(master, Path(work_dir) / "dist", run_tests=False)
    return autograder_files(dist / "autograder", master.stem)


def grade_with_autograder(notebook, autograder_zip) -> GradeResult:
    """Grade ``notebook`` against an autograder zip with otter's local (non-container) grader."""
    import otter.api

    notebook = Path(notebook)
    if not notebook.is_file():
        raise ValueError(f"notebook to grade {str(notebook)!r} does not exist")
    results = otter.api.grade_submission(str(notebook.resolve()), str(Path(autograder_zip).resolve()), quiet=True)
    if results.catastrophic_error is not None:
        raise RuntimeError(f"grading {notebook.name} failed: {results.catastrophic_error}")
    questions = {name: (float(results.get_score(name)), float(r.possible)) for name, r in results.results.items()}
    return GradeResult(score=float(results.total), possible=float(results.possible), questions=questions)


def grade(notebook, master) -> GradeResult:
    """Grade a (student) notebook against every visible and hidden test of ``master``.

    Parameters
    ----------
    notebook : path
        A filled-in student notebook (or a blank one).
    master : path
        The exercise master it belongs to.

    Returns
    -------
    GradeResult
    """
    if not Path(notebook).is_file():
        raise ValueError(f"notebook to grade {str(notebook)!r} does not exist")
    with tempfile.TemporaryDirectory(prefix="otter-grade-") as tmp:
        zip_path, _ = build_autograder(master, tmp)
        return grade_with_autograder(notebook, zip_path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m msslam_teach.grading", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("assign", help="regenerate exercises/<stem>/ from every solutions/*.ipynb")
    p.add_argument("solutions", nargs="?", default="solutions")
    p.add_argument("exercises", nargs="?", default="exercises")
    p.add_argument("--no-run-tests", action="store_true", help="skip running the tests against the solutions")
    g = sub.add_parser("grade", help="grade a notebook against a master's visible and hidden tests")
    g.add_argument("notebook")
    g.add_argument("master")
    args = parser.parse_args(argv)
    try:
        if args.cmd == "assign":
            assign_all(args.solutions, args.exercises, run_tests=not args.no_run_tests)
        else:
            res = grade(args.notebook, args.master)
            for name, (score, possible) in res.questions.items():
                print(f"{name}: {score:g} / {possible:g}")
            print(f"total: {res.score:g} / {res.possible:g}")
    except (ValueError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
