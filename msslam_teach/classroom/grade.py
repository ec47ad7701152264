"""Grade a class: many student notebooks against one exercise master, into a gradebook CSV.

``msslam-teach grade --assignment 02_simulated_world SUBMISSION... --out grades.csv``
(:mod:`msslam_teach.commands.grade`) calls :func:`grade_class`.

The autograder
--------------
:func:`build_autograder` runs ``otter assign`` on the master
``solutions/<assignment>.ipynb`` once per run (through
:func:`msslam_teach.grading.build_autograder`) and keeps, in memory, what
grading needs: every visible and hidden test case of otter's autograder
archive with its points, the cells of otter's student notebook that are
otter's own (``otter.Notebook(...)``, ``grader.check(...)``), and a *plan*
of the master's code. Nothing of it is ever written where a notebook runs.

How a notebook is graded (and why student code never meets the tests)
--------------------------------------------------------------------
otter's own grader runs the hidden tests inside the student's namespace,
after the student's code has run there; a cell that replaces
``np.array_equal``, an answer whose ``==`` always says yes, or a patch of
otter itself then passes every test. Here the student's code and the tests
never share a process:

1. **The notebook runs in a sandbox** (:mod:`msslam_teach.classroom.sandbox`):
   a fresh process per submission, with a wall-time, memory, CPU and file
   size limit, in its own mount, PID and network namespaces, whose file
   system holds only the Python installation, the environment and the
   library (read-only) and an empty working folder. The tests, the answer
   key, the course repository, the gradebook and the feedback folder do
   not exist in there, so a cell that searches the disk for them finds
   nothing, and a cell that deletes files deletes its own copy. otter's own
   cells are not run (``grader`` is a stub); every other code cell runs in
   order, an error in one is recorded and the next one runs.
2. **The tests run in the grader** (the executor's worker, a process that
   never runs student code). It rebuilds the master's namespace itself: it
   runs the master's own set-up code and the given parts of the solution
   cells, and takes from the notebook only the names the student was asked
   to define (the statements of the master's ``# BEGIN SOLUTION`` blocks).
   Those arrive through :mod:`msslam_teach.classroom.wire`: plain values
   (numbers, arrays, lists, ...) by copy, rebuilt as genuine builtins and
   NumPy arrays, so a patched ``==`` or a subclass cannot come along; a
   student's function as a handle whose calls run in the sandbox and whose
   results come back by copy. Every ``assert`` and every comparison of a
   test is made with the grader's own NumPy, on values the grader built.
   A result that is not plain data (a student's object) cannot be used as
   true/false or compared, so it fails the test.
3. **Only the main process writes** the gradebook and the feedback; it
   appends one row per graded submission and flushes it, and before every
   append checks that the file still holds exactly what it wrote (and
   rewrites it if not), so no row is lost or changed.

Time limits: ``timeout`` seconds for running the notebook (over it: status
``timeout``, no points), and again ``timeout`` seconds for all the calls the
tests make into it; a test that runs out fails, and the tests after it are
not run (status ``timeout``, the points already earned are kept). If the
notebook's process dies during the tests (a function that calls
``os._exit``), that test fails and the notebook is started again for the
rest, at most twice.

Statuses: ``ok`` (graded, every cell ran), ``cell_error`` (graded; some
cells raised), ``timeout``, ``crashed`` (the process died while the notebook
ran: ``os._exit``, a crash, the memory limit), ``invalid`` (not a zip, not
JSON, not a notebook), ``empty`` (no code), ``wrong_assignment``,
``too_large``. Every row has a reason in words.

Student ids
-----------
Taken, in this order, from:

1. ``id_pattern`` (``--id-pattern REGEX``) matched against the file name:
   its group ``id`` or its first group;
2. the file name: ``alice.ipynb`` / ``alice.zip`` is ``alice``; a name that
   starts with the assignment (``02_simulated_world_alice.zip``, what
   ``msslam-teach submit`` writes) gives what follows it;
3. for an archive, its ``submission.json`` (``student_id``, written by
   ``msslam-teach submit``);
4. the folder the file is in, when the file name is only the assignment's
   (``alice/02_simulated_world.ipynb``) or otter's export name
   (``02_simulated_world_2025_12_01T10_00_00_000000.zip``).

The file name wins over the archive's own claim (the name comes from the
course's hand-in system, the claim from the student); a disagreement is
noted in the reason. Two submissions with one id stop the run before any
grading.
"""

from __future__ import annotations

import ast
import builtins
import contextlib
import csv
import dataclasses
import io
import json
import os
import re
import shutil
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from msslam_teach.classroom.sandbox import Limits, NotebookProcess, SandboxUnavailable

ROOT = Path(__file__).resolve().parents[2]

STATUSES = ("ok", "cell_error", "timeout", "crashed", "invalid", "empty", "wrong_assignment", "too_large")

MAX_RESTARTS = 3

_OTTER_TIMESTAMP = re.compile(r"_\d{4}_\d{2}_\d{2}T\d{2}_\d{2}_\d{2}_\d+$")
_BAD_ID = re.compile(r'[/\\:*?"<>|\x00-\x1f\x7f]')


# ============================================================== the autograder


@dataclass(frozen=True)
class Step:
    """One piece of the master's code, in notebook order.

    ``kind`` is ``"run"`` (instructor code the grader runs itself: set-up
    cells and the given lines of solution cells), ``"take"`` (the names a
    student's answer defines, read from the notebook) or ``"retake"``
    (names the given code of a solution cell binds and the student's code
    fills in, read from the notebook after the cell when they hold plain
    data).
    """

    kind: str
    code: str = ""
    names: tuple = ()
    cell: int = 0


@dataclass(frozen=True)
class Autograder:
    """What grading one assignment needs, built once per run (picklable; sent to every worker).

    Attributes
    ----------
    assignment : str
        otter's assignment name (the master's file stem).
    notebook_name : str
        The student notebook's file name.
    tests : dict
        ``{question: [case, ...]}``, each case a dict with ``name``, ``code``
        (doctest text), ``hidden``, ``points`` (resolved by otter's
        ``OKTestFile``), ``success`` and ``failure`` (the author's messages).
    plan : tuple of Step
    otter_cells : frozenset of str
        Sources (stripped) of the cells otter adds to the student notebook.
    init_cells : frozenset of str
        Those of them that create ``grader``.
    student_files : dict
        ``{name: bytes}`` of the exercise's support files (not the notebook).
    """

    assignment: str
    notebook_name: str
    tests: dict
    plan: tuple
    otter_cells: frozenset
    init_cells: frozenset
    student_files: dict = field(default_factory=dict)

    @property
    def questions(self) -> list[str]:
        return list(self.tests)

    @property
    def answer_names(self) -> list[str]:
        out = []
        for step in self.plan:
            if step.kind in ("take", "retake"):
                out.extend(n for n in step.names if n not in out)
        return out

    def possible(self) -> dict:
        """``{question: points}``."""
        return {q: float(sum(c["points"] for c in cases)) for q, cases in self.tests.items()}

    def hidden_sources(self) -> list[str]:
        """The code of every hidden test case (for checks that feedback never shows it)."""
        return [c["code"] for cases in self.tests.values() for c in cases if c["hidden"]]


def find_master(assignment: str, master=None) -> Path:
    """The master notebook of ``assignment``: ``master`` if given, else ``solutions/<assignment>.ipynb``.

    ``solutions/`` is looked up in the current folder, then in the
    repository this package belongs to.
    """
    if master is not None:
        path = Path(master)
        if not path.is_file():
            raise ValueError(f"--master {str(master)!r}: no such file")
        return path
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", assignment or ""):
        raise ValueError(f"--assignment {assignment!r}: expected a name like 02_simulated_world")
    for base in (Path.cwd() / "solutions", ROOT / "solutions"):
        path = base / f"{assignment}.ipynb"
        if path.is_file():
            return path
    known = sorted({p.stem for base in (Path.cwd() / "solutions", ROOT / "solutions") if base.is_dir() for p in base.glob("*.ipynb")})
    hint = f"; expected one of {', '.join(known)}" if known else ""
    raise ValueError(f"--assignment {assignment!r}: no master solutions/{assignment}.ipynb{hint}")


def build_autograder(master, work_dir=None) -> Autograder:
    """Run otter assign on ``master`` once and collect what grading needs.

    Parameters
    ----------
    master : path
        The otter-assign master notebook.
    work_dir : path, optional
        Where otter writes its output (default: a temporary folder, removed
        afterwards).
    """
    from msslam_teach import grading

    master = Path(master)
    owned = work_dir is None
    work = Path(tempfile.mkdtemp(prefix="msslam-autograder-")) if owned else Path(work_dir)
    try:
        zip_path, _solved = grading.build_autograder(master, work)
        student_dir = zip_path.parent.parent / "student"
        tests, assignment = _read_autograder_zip(zip_path)
        notebooks = sorted(student_dir.glob("*.ipynb"))
        if len(notebooks) != 1:
            raise RuntimeError(f"otter assign wrote {len(notebooks)} student notebooks for {master.name}, expected 1")
        student_nb = json.loads(notebooks[0].read_text(encoding="utf-8"))
        otter_cells, init_cells = set(), set()
        for cell in student_nb.get("cells", []):
            meta = cell.get("metadata", {})
            src = _source(cell).strip()
            # otter locks its own cells and a question's set-up cells alike; only its own are left out
            if cell.get("cell_type") == "code" and meta.get("editable") is False and _is_otter_cell(src):
                otter_cells.add(src)
                if "otter.Notebook(" in src:
                    init_cells.add(src)
        files = {}
        for p in sorted(student_dir.rglob("*")):
            if p.is_file() and p != notebooks[0] and "__pycache__" not in p.parts:
                files[str(p.relative_to(student_dir))] = p.read_bytes()
        plan = tuple(master_plan(json.loads(master.read_text(encoding="utf-8"))))
        return Autograder(
            assignment=assignment or master.stem,
            notebook_name=notebooks[0].name,
            tests=tests,
            plan=plan,
            otter_cells=frozenset(otter_cells),
            init_cells=frozenset(init_cells),
            student_files=files,
        )
    finally:
        if owned:
            shutil.rmtree(work, ignore_errors=True)


def _is_otter_cell(src: str) -> bool:
    """Is this otter's own cell: ``grader = otter.Notebook(...)``, ``grader.check(...)``, ``grader.export(...)``?"""
    code = [line.strip() for line in src.splitlines() if line.strip() and not line.strip().startswith("#")]
    if not code:
        return False
    if code[-1].startswith("grader = otter.Notebook(") and all(line in ("import otter",) for line in code[:-1]):
        return True
    return all(re.fullmatch(r"grader\.(check|check_all|export)\(.*\)", line) for line in code)


def _read_autograder_zip(zip_path):
    """``({question: [case, ...]}, assignment name)`` from otter's autograder archive."""
    from otter.test_files.ok_test import OKTestFile

    tests, assignment = {}, None
    with zipfile.ZipFile(zip_path) as zf:
        for name in sorted(zf.namelist()):
            if name.startswith("tests/") and name.endswith(".py"):
                scope: dict = {}
                exec(compile(zf.read(name).decode("utf-8"), name, "exec"), scope)  # otter's own test file
                tf = OKTestFile.from_spec(scope["test"], path=name)
                tests[tf.name] = [
                    {
                        "name": c.name,
                        "code": c.body,
                        "hidden": bool(c.hidden),
                        "points": float(c.points),
                        "success": c.success_message or "",
                        "failure": c.failure_message or "",
                    }
                    for c in tf.test_cases
                ]
            elif name == "otter_config.json":
                assignment = json.loads(zf.read(name)).get("assignment_name")
    if not tests:
        raise RuntimeError(f"{Path(zip_path).name} holds no test files (tests/*.py)")
    order = sorted(tests, key=lambda q: [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", q)])
    return {q: tests[q] for q in order}, assignment


def _source(cell) -> str:
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else str(src)


def _raw_marker(text: str):
    first = text.strip().splitlines()[0].strip().upper() if text.strip() else ""
    for marker in (
        "BEGIN QUESTION",
        "END QUESTION",
        "BEGIN SOLUTION",
        "END SOLUTION",
        "BEGIN TESTS",
        "END TESTS",
        "BEGIN PROMPT",
        "END PROMPT",
        "ASSIGNMENT CONFIG",
    ):
        if first.lstrip("#").strip() == marker:
            return marker
    return None


def master_plan(master_nb: dict) -> list[Step]:
    """The master's code cells as :class:`Step` s: run the instructor's, take the student's.

    Set-up cells (outside solution and test blocks) are run whole. A
    solution cell is split into its top-level statements: those that touch
    a line between ``# BEGIN SOLUTION`` and ``# END SOLUTION`` (or a line
    ending in ``# SOLUTION``) are the student's, and the names they bind
    are taken from the notebook; the others are the given code, run by the
    grader.
    """
    steps: list[Step] = []
    block = None
    for index, cell in enumerate(master_nb.get("cells", [])):
        src = _source(cell)
        if cell.get("cell_type") == "raw":
            marker = _raw_marker(src)
            if marker in ("BEGIN SOLUTION", "BEGIN TESTS", "BEGIN PROMPT"):
                block = marker
            elif marker in ("END SOLUTION", "END TESTS", "END PROMPT"):
                block = None
            continue
        if cell.get("cell_type") != "code" or block in ("BEGIN TESTS", "BEGIN PROMPT"):
            continue
        if block == "BEGIN SOLUTION":
            steps.extend(_split_solution(src, index))
        elif src.strip():
            steps.append(Step("run", _python_only(src), cell=index))
    return steps


def _python_only(src: str) -> str:
    """Drop IPython magics and shell lines (``%matplotlib``, ``!pip``): the grader runs plain Python."""
    return "\n".join("" if line.lstrip().startswith(("%", "!")) else line for line in src.splitlines())


def _split_solution(src: str, index: int) -> list[Step]:
    src = _python_only(src)
    tree = ast.parse(src)
    lines = src.splitlines()
    solution_lines, inside = set(), False
    for n, line in enumerate(lines, start=1):
        tag = line.strip().upper()
        if tag.startswith("#") and tag.lstrip("#").strip() == "BEGIN SOLUTION":
            inside = True
            solution_lines.add(n)
        elif tag.startswith("#") and tag.lstrip("#").strip() == "END SOLUTION":
            inside = False
            solution_lines.add(n)
        elif inside or re.search(r"#\s*SOLUTION\s*$", line):
            solution_lines.add(n)
    steps: list[Step] = []
    given: set[str] = set()
    used: set[str] = set()
    for node in tree.body:
        span = set(range(node.lineno, (node.end_lineno or node.lineno) + 1))
        if span & solution_lines:
            names = tuple(bound_names(node))
            if names:
                steps.append(Step("take", names=names, cell=index))
            used.update(_top_level_names(node))
        else:
            segment = ast.get_source_segment(src, node) or ""
            steps.append(Step("run", segment, cell=index))
            given.update(bound_names(node))
    if not solution_lines:  # a solution block without markers: the whole cell is the student's
        steps = [Step("take", names=tuple(n for node in tree.body for n in bound_names(node)), cell=index)]
    # a value the given code sets up and the student's code fills in (``verdicts[name] = ...``):
    # what the notebook holds after the cell is the answer (taken only if it is plain data)
    retake = tuple(sorted(given & used))
    if retake:
        steps.append(Step("retake", names=retake, cell=index))
    return steps


def _top_level_names(node) -> set[str]:
    """Names a statement uses when it runs (not inside the bodies of the functions or classes it defines)."""
    out: set[str] = set()
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, ast.Name):
            out.add(n.id)
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)) and n is not node:
            continue
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)):
            stack.extend(n.decorator_list + n.args.defaults + [d for d in n.args.kw_defaults if d is not None])
            continue
        if isinstance(n, ast.ClassDef):
            stack.extend(n.decorator_list + n.bases)
            continue
        stack.extend(ast.iter_child_nodes(n))
    return out


def bound_names(node) -> list[str]:
    """Names a top-level statement binds in the namespace (defs, assignments, imports, loop targets)."""
    out: list[str] = []

    def add(name):
        if name not in out:
            out.append(name)

    def targets(t):
        if isinstance(t, ast.Name):
            add(t.id)
        elif isinstance(t, (ast.Tuple, ast.List)):
            for e in t.elts:
                targets(e)
        elif isinstance(t, ast.Starred):
            targets(t.value)

    def statement(n):
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            add(n.name)
        elif isinstance(n, (ast.Import, ast.ImportFrom)):
            for alias in n.names:
                if alias.name != "*":
                    add(alias.asname or alias.name.split(".")[0])
        elif isinstance(n, ast.Assign):
            for t in n.targets:
                targets(t)
        elif isinstance(n, (ast.AugAssign, ast.AnnAssign)):
            targets(n.target)
        elif isinstance(n, (ast.For, ast.AsyncFor)):
            targets(n.target)
        elif isinstance(n, (ast.With, ast.AsyncWith)):
            for item in n.items:
                if item.optional_vars is not None:
                    targets(item.optional_vars)
        elif isinstance(n, ast.Try):
            for h in n.handlers:
                if h.name:
                    add(h.name)
        for sub in ast.walk(n) if not isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) else ():
            if isinstance(sub, ast.NamedExpr):
                targets(sub.target)
        # statements nested in if/for/while/with/try blocks bind at the top level too
        for attr in ("body", "orelse", "finalbody"):
            if isinstance(n, (ast.If, ast.For, ast.AsyncFor, ast.While, ast.With, ast.AsyncWith, ast.Try)):
                for child in getattr(n, attr, []) or []:
                    statement(child)
        if isinstance(n, ast.Try):
            for h in n.handlers:
                for child in h.body:
                    statement(child)

    statement(node)
    return out


def run_case(name: str, code: str, env: dict) -> tuple[bool, str]:
    """Run one doctest-format test case in ``env`` (kept between cases); ``(passed, report)``.

    The report is doctest's own account of the first failing example.
    """
    import doctest

    parser = doctest.DocTestParser()
    examples = [e for e in parser.parse(code, name) if isinstance(e, doctest.Example)]
    test = doctest.DocTest(examples, env, name, None, None, code)
    runner = doctest.DocTestRunner(verbose=False, optionflags=doctest.REPORT_ONLY_FIRST_FAILURE)
    report = io.StringIO()
    with _quiet():
        result = runner.run(test, out=report.write, clear_globs=False)
    return result.failed == 0, report.getvalue()


# ============================================================== submissions


@dataclass(frozen=True)
class Submission:
    """One file to grade and whose it is."""

    student: str
    path: str
    note: str = ""


def expand_submissions(paths) -> tuple[list[Path], int]:
    """Files to grade: each file given, and every ``.ipynb`` / ``.zip`` under each folder given.

    Returns the files and how many other files the folders held (ignored).
    """
    files, ignored = [], 0
    for p in paths:
        p = Path(p)
        if p.is_dir():
            for q in sorted(p.rglob("*")):
                rel = q.relative_to(p).parts
                if not q.is_file() or any(part.startswith(".") for part in rel):
                    continue
                if q.suffix.lower() in (".ipynb", ".zip"):
                    files.append(q)
                else:
                    ignored += 1
        elif p.is_file():
            files.append(p)
        else:
            raise ValueError(f"SUBMISSION {str(p)!r}: no such file or folder")
    return files, ignored


def _zip_claim(path: Path) -> str | None:
    """The ``student_id`` an archive's ``submission.json`` claims, if it has one."""
    try:
        with zipfile.ZipFile(path) as zf:
            info = zf.getinfo("submission.json")
            if info.file_size > 65536:
                return None
            meta = json.loads(zf.read(info).decode("utf-8"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, RuntimeError, NotImplementedError):
        return None
    sid = meta.get("student_id") if isinstance(meta, dict) else None
    return sid if isinstance(sid, str) and sid.strip() else None


def _valid_id(sid: str) -> bool:
    return bool(sid) and len(sid) <= 64 and not sid.startswith(".") and not _BAD_ID.search(sid) and sid == sid.strip()


def student_id(path, assignment: str, id_pattern=None) -> tuple[str | None, str]:
    """``(student id or None, note)`` for one submission file, by the rules in the module docstring."""
    path = Path(path)
    if id_pattern is not None:
        m = re.search(id_pattern, path.name)
        if not m:
            return None, f"--id-pattern does not match {path.name!r}"
        sid = m.groupdict().get("id") or (m.group(1) if m.groups() else m.group(0))
        return (sid, "") if sid else (None, f"--id-pattern matched an empty id in {path.name!r}")
    stem = path.stem if path.suffix.lower() in (".ipynb", ".zip") else path.name
    claim = _zip_claim(path) if path.suffix.lower() == ".zip" else None
    from_name = None
    if stem == assignment or stem == f"{assignment}_submission" or _OTTER_TIMESTAMP.search(stem) and stem.startswith(assignment):
        from_name = None
    elif stem.startswith(assignment + "_"):
        from_name = stem[len(assignment) + 1 :]
    else:
        from_name = stem
    if from_name:
        note = f"the archive says it is {claim!r}'s" if claim and claim != from_name else ""
        return from_name, note
    if claim:
        return claim.strip(), ""
    return path.resolve().parent.name, ""


def collect(paths, assignment: str, id_pattern=None) -> tuple[list[Submission], int]:
    """:class:`Submission` s for ``paths`` (files and folders), ids checked; duplicates are an error."""
    if id_pattern is not None:
        try:
            re.compile(id_pattern)
        except re.error as exc:
            raise ValueError(f"--id-pattern {id_pattern!r}: not a regular expression ({exc})") from None
    files, ignored = expand_submissions(paths)
    if not files:
        raise ValueError(f"SUBMISSION: no .ipynb or .zip files in {', '.join(map(str, paths))}")
    seen: dict[str, Path] = {}
    out = []
    for f in files:
        sid, note = student_id(f, assignment, id_pattern)
        if sid is None:
            raise ValueError(note)
        if not _valid_id(sid):
            raise ValueError(
                f'SUBMISSION {str(f)!r}: student id {sid!r} is not usable (1-64 characters, no / \\ : * ? " < > |, no leading dot); rename the file or pass --id-pattern'
            )
        if sid in seen:
            if seen[sid].resolve() == f.resolve():
                continue
            raise ValueError(f"SUBMISSION: two files for student {sid!r}: {str(seen[sid])!r} and {str(f)!r}")
        seen[sid] = f
        out.append(Submission(sid, str(f), note))
    return out, ignored


class BadSubmission(Exception):
    """A file that cannot be graded; ``status`` and the message are the row's."""

    def __init__(self, status, reason):
        super().__init__(reason)
        self.status = status


def load_notebook(path, autograder: Autograder, max_bytes: int) -> dict:
    """The submitted notebook as a dict, or :class:`BadSubmission` saying why there is none."""
    path = Path(path)
    size = path.stat().st_size
    if size > max_bytes:
        raise BadSubmission("too_large", f"the file is {_size(size)}, more than the {_size(max_bytes)} allowed")
    with open(path, "rb") as f:
        head = f.read(4)
    if head.startswith(b"PK\x03\x04") or head.startswith(b"PK\x05\x06") or path.suffix.lower() == ".zip":
        data = _notebook_from_zip(path, autograder, max_bytes)
    else:
        data = path.read_bytes()
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise BadSubmission("invalid", "not a notebook: the file is not text (not UTF-8)") from None
    try:
        nb = json.loads(text)
    except RecursionError:
        raise BadSubmission("invalid", "not a notebook: the JSON is nested too deeply") from None
    except ValueError as exc:
        where = f" (line {exc.lineno}, column {exc.colno})" if hasattr(exc, "lineno") else ""
        raise BadSubmission("invalid", f"not a notebook: the file is not JSON{where}") from None
    if not isinstance(nb, dict) or not isinstance(nb.get("cells"), list):
        kind = type(nb).__name__ if not isinstance(nb, dict) else "an object without a list of cells"
        raise BadSubmission("invalid", f"not a notebook: valid JSON, but {kind} (a notebook has 'cells' and 'nbformat': 4)")
    if nb.get("nbformat") != 4:
        raise BadSubmission("invalid", f"not a notebook this grader reads: nbformat {nb.get('nbformat')!r}, expected 4 (save it again in JupyterLab)")
    for i, cell in enumerate(nb["cells"]):
        if not isinstance(cell, dict) or cell.get("cell_type") not in ("code", "markdown", "raw"):
            raise BadSubmission("invalid", f"not a notebook: cell {i + 1} is malformed")
        src = cell.get("source", "")
        if not (isinstance(src, str) or isinstance(src, list) and all(isinstance(s, str) for s in src)):
            raise BadSubmission("invalid", f"not a notebook: cell {i + 1} has no text source")
    meta = nb.get("metadata") if isinstance(nb.get("metadata"), dict) else {}
    otter_meta = meta.get("otter") if isinstance(meta.get("otter"), dict) else {}
    other = otter_meta.get("assignment_name")
    if isinstance(other, str) and other != autograder.assignment:
        raise BadSubmission("wrong_assignment", f"this is the notebook of assignment {other[:60]!r}, not {autograder.assignment!r}")
    for cell in nb["cells"]:
        m = re.search(r"otter\.Notebook\(\s*[\"']([^\"']+)[\"']", _source(cell)) if cell.get("cell_type") == "code" else None
        if m and Path(m.group(1)).stem != autograder.assignment:
            raise BadSubmission("wrong_assignment", f"this notebook belongs to {Path(m.group(1)).stem[:60]!r}, not {autograder.assignment!r}")
    if not any(cell.get("cell_type") == "code" and _source(cell).strip() for cell in nb["cells"]):
        raise BadSubmission("empty", "the notebook has no code in it")
    return nb


def _size(n: int) -> str:
    return f"{n / 2**20:.1f} MB" if n >= 2**20 else f"{n / 1024:.1f} kB" if n >= 1024 else f"{n} bytes"


def _notebook_from_zip(path, autograder: Autograder, max_bytes: int) -> bytes:
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError):
        raise BadSubmission("invalid", "not a zip archive (or a damaged one)") from None
    with zf:
        names = [n for n in zf.namelist() if n.endswith(".ipynb") and "/." not in "/" + n and not n.startswith("__MACOSX")]
        wanted = None
        if "submission.json" in zf.namelist():
            try:
                meta = json.loads(zf.read("submission.json")[:65536].decode("utf-8"))
                nbname = meta.get("notebook") if isinstance(meta, dict) else None
                if isinstance(nbname, str) and nbname in names:
                    wanted = nbname
            except (ValueError, UnicodeDecodeError, zipfile.BadZipFile, RuntimeError):
                pass
        if wanted is None:
            top = [n for n in names if "/" not in n]
            preferred = [n for n in (top or names) if Path(n).name == autograder.notebook_name]
            pool = preferred or top or names
            if not pool:
                raise BadSubmission("invalid", "the archive holds no notebook (.ipynb)")
            if len(pool) > 1:
                raise BadSubmission("invalid", f"the archive holds {len(pool)} notebooks ({', '.join(pool[:3])}); expected one")
            wanted = pool[0]
        info = zf.getinfo(wanted)
        if info.file_size > max_bytes:
            raise BadSubmission("too_large", f"its notebook is {_size(info.file_size)}, more than the {_size(max_bytes)} allowed")
        try:
            with zf.open(info) as f:
                data = f.read(max_bytes + 1)
        except (zipfile.BadZipFile, RuntimeError, NotImplementedError, OSError, EOFError):
            raise BadSubmission("invalid", f"the archive's {wanted} cannot be read (damaged or encrypted)") from None
        if len(data) > max_bytes:
            raise BadSubmission("too_large", f"its notebook is more than the {_size(max_bytes)} allowed")
        return data


def cells_to_run(nb: dict, autograder: Autograder) -> tuple[list, bool]:
    """``([(index, source), ...], stub_grader)``: the code cells to run, otter's own left out."""
    cells, stub = [], False
    for i, cell in enumerate(nb["cells"]):
        if cell.get("cell_type") != "code":
            continue
        src = _source(cell)
        key = src.strip()
        if not key:
            continue
        if key in autograder.otter_cells:
            stub = stub or key in autograder.init_cells
            continue
        cells.append((i, src))
    return cells, stub


def clean_notebook_bytes(nb: dict) -> bytes:
    """The notebook without outputs (what its working folder gets)."""
    cells = []
    for cell in nb["cells"]:
        c = {k: v for k, v in cell.items() if k not in ("outputs", "attachments")}
        if c.get("cell_type") == "code":
            c["outputs"] = []
            c["execution_count"] = None
        cells.append(c)
    slim = dict(nb, cells=cells)
    return json.dumps(slim).encode("utf-8")


# ============================================================== grading one submission


@dataclass
class CaseResult:
    question: str
    name: str
    hidden: bool
    points: float
    passed: bool
    message: str = ""  # shown for visible cases only
    author_message: str = ""  # the test author's failure message, shown for hidden cases too
    code: str = ""  # the test's code: kept for visible cases only


@dataclass
class Graded:
    """The outcome of one submission: its CSV row and its feedback."""

    student: str
    file: str
    status: str
    reason: str
    points: dict  # {question: points earned}
    possible: dict  # {question: points possible}
    cases: list = field(default_factory=list)
    cell_errors: list = field(default_factory=list)
    seconds: float = 0.0

    @property
    def total(self) -> float:
        return float(sum(self.points.values()))

    @property
    def total_possible(self) -> float:
        return float(sum(self.possible.values()))

    def row(self) -> dict:
        out = {"student": self.student, "file": self.file}
        for q in self.possible:
            out[q] = _fmt(self.points.get(q, 0.0))
        out.update(
            total=_fmt(self.total), possible=_fmt(self.total_possible), status=self.status, reason=_one_line(self.reason, 400), seconds=f"{self.seconds:.1f}"
        )
        return out


def _fmt(x: float) -> str:
    x = round(float(x), 4)
    return str(int(x)) if x == int(x) else f"{x:g}"


def _one_line(text: str, width: int) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= width else text[: width - 3] + "..."


def grade_submission(autograder: Autograder, submission: Submission, limits: Limits, max_bytes: int = 100 * 2**20, binds=None) -> Graded:
    """Grade one submission (in whatever process calls it; the notebook gets a sandbox of its own).

    This is the function the executor runs. It never raises for a bad
    submission: the outcome is in the returned :class:`Graded`.
    """
    os.environ.setdefault("MPLBACKEND", "Agg")
    t0 = time.monotonic()
    possible = autograder.possible()
    zero = {q: 0.0 for q in possible}
    notes = [submission.note] if submission.note else []

    def finish(status, reason, points=None, cases=(), errors=()):
        full = "; ".join([reason] + notes) if reason else "; ".join(notes)
        return Graded(submission.student, submission.path, status, full, dict(points or zero), possible, list(cases), list(errors), time.monotonic() - t0)

    try:
        nb = load_notebook(submission.path, autograder, max_bytes)
    except BadSubmission as exc:
        return finish(exc.status, str(exc))
    except OSError as exc:
        return finish("invalid", f"the file cannot be read ({exc.strerror or exc})")
    cells, stub = cells_to_run(nb, autograder)
    files = dict(autograder.student_files)
    files[autograder.notebook_name] = clean_notebook_bytes(nb)
    judge = _Judge(autograder, limits, cells, files, stub, binds)
    try:
        report = judge.start()
        if report.status != "ok":
            where = _cell_words(nb, report.cell)
            return finish(report.status, f"{report.reason}{where}; nothing graded", errors=report.errors)
        cases = judge.run_tests()
    finally:
        judge.close()
    points = dict(zero)
    for c in cases:
        if c.passed:
            points[c.question] = points.get(c.question, 0.0) + c.points
    errors = judge.first_report.errors
    status = "cell_error" if errors else "ok"
    parts = []
    if errors:
        i, ename, msg = errors[0]
        more = f" (and {len(errors) - 1} more cell{'s' if len(errors) > 2 else ''})" if len(errors) > 1 else ""
        parts.append(f"cell {i + 1} raised {ename}{': ' + _one_line(msg, 80) if msg else ''}{more}")
    if judge.timed_out:
        status = "timeout"
        parts.append(
            f"the tests' calls into the notebook ran past the {limits.timeout:g} s limit; {judge.not_run} test{'s' if judge.not_run != 1 else ''} not run"
        )
    if judge.died_in:
        qs = ", ".join(dict.fromkeys(judge.died_in))
        parts.append(
            f"the notebook's process ended during the tests of {qs} (restarted {judge.restarts} time{'s' if judge.restarts != 1 else ''} for the rest)"
        )
    failed = [c for c in cases if not c.passed]
    total, poss = sum(points.values()), sum(possible.values())
    if failed:
        by_q: dict = {}
        for c in failed:
            by_q[c.question] = by_q.get(c.question, 0) + 1
        parts.append(f"{_fmt(total)}/{_fmt(poss)}; failed " + ", ".join(f"{q} ({n} test{'s' if n > 1 else ''})" for q, n in by_q.items()))
    else:
        parts.append(f"{_fmt(total)}/{_fmt(poss)}; every test passed")
    return finish(status, "; ".join(parts), points, cases, errors)


def _cell_words(nb, index) -> str:
    if index is None:
        return ""
    try:
        src = _source(nb["cells"][index]).strip().splitlines()
    except (IndexError, KeyError):
        return ""
    first = src[0].strip() if src else ""
    first = first if len(first) <= 40 else first[:37] + "..."
    return f", in cell {index + 1} ({first!r})" if first else f", in cell {index + 1}"


class _Judge:
    """The grader's side of one submission: the sandbox, the namespace of the tests, the test run."""

    def __init__(self, autograder, limits, cells, files, stub, binds):
        self.ag = autograder
        self.limits = limits
        self.cells, self.files, self.stub, self.binds = cells, files, stub, binds
        self.nbp = None
        self.first_report = None
        self.restarts = 0
        self.timed_out = False
        self.not_run = 0
        self.env = None
        self.test_deadline = None
        self.died_in = []

    def start(self):
        self.nbp = NotebookProcess(self.limits, binds=self.binds)
        report = self.nbp.start(self.ag.notebook_name, self.cells, self.files, self.stub)
        if self.first_report is None:
            self.first_report = report
        return report

    def close(self):
        if self.nbp is not None:
            self.nbp.close()
            self.nbp = None

    def _remaining(self):
        return self.test_deadline - time.monotonic()

    def _build_env(self):
        env = {"__name__": "__main__", "__builtins__": builtins}
        taken = self.nbp.names(self.ag.answer_names, timeout=max(0.1, self._remaining()))
        self.nbp.channel.deadline = self.test_deadline
        for step in self.ag.plan:
            if step.kind == "take":
                for name in step.names:
                    if name in taken:
                        env[name] = taken[name]
                    else:
                        env.pop(name, None)
            elif step.kind == "retake":
                for name in step.names:
                    if name in taken and _plain(taken[name]):
                        env[name] = taken[name]
            else:
                with _quiet():
                    try:
                        exec(compile(step.code, f"<master cell {step.cell + 1}>", "exec"), env)
                    except Exception:  # noqa: BLE001 - the master's code may fail on a student's answer, as in the notebook
                        pass
        self.env = env

    def run_tests(self) -> list[CaseResult]:
        """Run every test case in the grader against the notebook's answers; restart a dead notebook per question."""
        self.test_deadline = time.monotonic() + self.limits.timeout
        self.died_in = []
        results: list[CaseResult] = []
        try:
            self._build_env()
        except Exception:  # noqa: BLE001 - whatever the notebook answered, it has no answers to test
            self.env = None
        for question, cases in self.ag.tests.items():
            if self.env is None and not self.timed_out:
                self._restart()
            dead_here = False
            for case in cases:
                if self.env is None or self.timed_out or dead_here:
                    self.not_run += 1
                    why = (
                        "not run: the time limit ran out"
                        if self.timed_out
                        else "not run: the notebook's process ended during an earlier test of this question"
                        if dead_here
                        else "not run: the notebook could not be started again"
                    )
                    results.append(CaseResult(question, case["name"], case["hidden"], case["points"], False, why))
                    continue
                passed, message = run_case(case["name"], case["code"], self.env)
                chan = self.nbp.channel
                if chan.timed_out:
                    self.timed_out = True
                    passed, message = False, "the notebook did not answer within the time limit"
                elif chan.closed or not self.nbp.alive:
                    passed, message = False, "the notebook's process ended during this test"
                    dead_here = True
                    self.env = None
                    self.died_in.append(question)
                if not passed and case["failure"]:
                    message = case["failure"] + ("\n" + message if not case["hidden"] else "")
                results.append(
                    CaseResult(
                        question,
                        case["name"],
                        case["hidden"],
                        case["points"],
                        bool(passed),
                        "" if passed else _clean_message(message),
                        case["failure"],
                        "" if case["hidden"] else case["code"],
                    )
                )
        return results

    def _restart(self) -> bool:
        if self.restarts >= MAX_RESTARTS or self._remaining() <= 1.0:
            return False
        self.restarts += 1
        if self.nbp is not None:
            self.nbp.close()
        run_limits = dataclasses.replace(self.limits, timeout=max(1.0, self._remaining()))
        self.nbp = NotebookProcess(run_limits, binds=self.binds)
        report = self.nbp.start(self.ag.notebook_name, self.cells, self.files, self.stub)
        if report.status != "ok":
            self.env = None
            return False
        try:
            self._build_env()
        except Exception:  # noqa: BLE001 - as in run_tests
            self.env = None
            return False
        return True


def _plain(value, depth: int = 0) -> bool:
    """Is ``value`` data the grader built itself, with no handle to a notebook object anywhere in it?"""
    from msslam_teach.classroom.wire import NotebookObject

    if depth > 64 or type(value) is NotebookObject:
        return False
    if type(value) in (list, tuple, set, frozenset):
        return all(_plain(v, depth + 1) for v in value)
    if type(value) is dict:
        return all(_plain(k, depth + 1) and _plain(v, depth + 1) for k, v in value.items())
    return True


@contextlib.contextmanager
def _quiet():
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        yield


def _clean_message(message: str) -> str:
    """otter's doctest report cut to the failing example and its error line."""
    text = str(message).replace("❌ Test case failed", "").strip()
    if "Failed example:" in text:
        text = text[text.index("Failed example:") :]
    out, in_tb = [], False
    for line in text.splitlines():
        if "Traceback (most recent call last)" in line:
            in_tb = True
            continue
        if in_tb:
            if line.startswith("        ") or line.strip().startswith("File ") or not line.strip():
                continue
            in_tb = False
        if line.strip().startswith(("Trying:", "Expecting nothing", "ok")) and not out:
            continue
        out.append(line.rstrip())
    cleaned = "\n".join(out).strip()
    cleaned = re.sub(r"(msslam_teach\.classroom\.wire\.)?(ChannelClosed|ChannelTimeout|WireError): .*", "the notebook stopped answering", cleaned)
    return cleaned[:3000]


# ============================================================== feedback


def feedback_text(g: Graded, assignment: str) -> str:
    """The student's feedback: their points, the tests that failed (visible message only), their cell errors."""
    lines = [
        f"# Feedback: {assignment}",
        "",
        f"Student: {g.student}  ",
        f"File: {Path(g.file).name}  ",
        f"Points: {_fmt(g.total)} / {_fmt(g.total_possible)}  ",
        f"Status: {g.status}",
        "",
        f"{g.reason}",
        "",
    ]
    if g.cell_errors:
        lines += ["## Cells that raised an error", ""]
        for i, ename, msg in g.cell_errors:
            lines.append(f"- cell {i + 1}: {ename}{': ' + _one_line(msg, 200) if msg else ''}")
        lines.append("")
    if g.cases:
        lines += ["## Questions", ""]
        for q, poss in g.possible.items():
            lines.append(f"### {q}: {_fmt(g.points.get(q, 0.0))} / {_fmt(poss)}")
            lines.append("")
            failed = [c for c in g.cases if c.question == q and not c.passed]
            if not failed:
                lines += ["Every test passed.", ""]
                continue
            for c in failed:
                if c.hidden:
                    lines.append(f"- {c.name} (hidden test) failed" + (f": {c.author_message}" if c.author_message else ""))
                else:
                    lines.append(f"- {c.name} failed. The test:")
                    lines.append("")
                    lines += ["  ```python"] + ["  " + line for line in c.code.strip().splitlines()] + ["  ```"]
                    lines.append("")
                    lines.append("  What happened:")
                    lines.append("")
                    lines += ["  ```"] + ["  " + line for line in c.message.splitlines()] + ["  ```"]
            lines.append("")
        if any(c.hidden and not c.passed for c in g.cases):
            lines += ["Hidden tests are not shown; test your functions on cases of your own, beyond the visible checks.", ""]
    return "\n".join(lines)


# ============================================================== the gradebook


class Gradebook:
    """The CSV: one row per student, appended and flushed as each is graded.

    On opening, rows already there are kept (their students are skipped); a
    last line cut short by a crash is dropped. Before each append the file
    is compared with what this process knows it holds, and rewritten from
    that if something else changed it.
    """

    def __init__(self, path, columns):
        self.path = Path(path)
        self.columns = list(columns)
        self.done: set[str] = set()
        self.warnings: list[str] = []
        header = self._line(dict(zip(self.columns, self.columns)))
        if self.path.exists() and self.path.stat().st_size > 0:
            text = self.path.read_bytes().decode("utf-8")
            if not text.endswith("\n"):
                text = text[: text.rfind("\n") + 1]
            first = text.splitlines()[0] if text else ""
            if first.split(",") != self.columns:
                raise ValueError(f"--out {str(self.path)!r} holds another gradebook (columns {first[:80]!r}); expected {','.join(self.columns)}")
            for row in csv.DictReader(io.StringIO(text)):
                if row.get("student"):
                    self.done.add(row["student"])
            self.content = text.encode("utf-8")
        else:
            self.content = header.encode("utf-8")
        self._write_all()
        self.fh = open(self.path, "ab")

    def _line(self, row: dict) -> str:
        buf = io.StringIO()
        csv.DictWriter(buf, fieldnames=self.columns, lineterminator="\n").writerow(row)
        return buf.getvalue()

    def _write_all(self):
        part = self.path.with_name(f".{self.path.name}.part")
        part.write_bytes(self.content)
        os.replace(part, self.path)

    def append(self, row: dict):
        try:
            now = self.path.read_bytes()
        except OSError:
            now = None
        if now != self.content:
            self.warnings.append(f"{self.path} was changed by something else while grading; rewrote it from the rows graded")
            self.fh.close()
            self._write_all()
            self.fh = open(self.path, "ab")
        data = self._line(row).encode("utf-8")
        self.fh.write(data)
        self.fh.flush()
        self.content += data
        self.done.add(row["student"])

    def close(self):
        self.fh.close()


# ============================================================== a class


def default_executor(jobs: int):
    """A process pool of ``jobs`` workers (spawned: no threads or state are inherited)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))


def grade_class(
    autograder: Autograder,
    submissions,
    out,
    feedback_dir=None,
    executor=None,
    jobs: int = 1,
    limits: Limits | None = None,
    progress: bool = False,
    max_bytes: int = 100 * 2**20,
    binds=None,
) -> dict:
    """Grade ``submissions`` into the gradebook ``out``; skip students already in it.

    Parameters
    ----------
    autograder : Autograder
    submissions : list of Submission
    out : path
        The CSV (created, or appended to).
    feedback_dir : path, optional
        Writes ``<student>.md`` there for every student graded.
    executor : concurrent.futures.Executor, optional
        Where each submission is graded (a Dask ``Client.get_executor()``
        works); default a process pool of ``jobs`` workers, shut down at
        the end.
    limits : Limits
    progress : bool
        A tqdm bar on stderr.

    Returns
    -------
    dict
        ``graded``, ``skipped``, ``statuses`` (counts), ``seconds``,
        ``warnings``, ``rows`` (the rows written in this run) and
        ``failed`` (students whose grading hit a bug in the grader: no row,
        traceback on stderr).
    """
    from concurrent.futures import as_completed

    from tqdm import tqdm

    limits = limits or Limits()
    columns = ["student", "file", *autograder.questions, "total", "possible", "status", "reason", "seconds"]
    book = Gradebook(out, columns)
    todo = [s for s in submissions if s.student not in book.done]
    skipped = len(submissions) - len(todo)
    if feedback_dir is not None:
        Path(feedback_dir).mkdir(parents=True, exist_ok=True)
    owned = executor is None
    if owned and todo:
        executor = default_executor(jobs)
    t0 = time.monotonic()
    statuses: dict = {}
    rows = []
    failed: list = []
    futures = {}
    try:
        for s in todo:
            futures[executor.submit(grade_submission, autograder, s, limits, max_bytes, binds)] = s
        bar = tqdm(total=len(todo), file=sys.stderr, disable=not progress, unit="nb", desc=f"grading {autograder.assignment}", dynamic_ncols=True)
        try:
            for fut in as_completed(futures):
                try:
                    g = fut.result()
                except SandboxUnavailable:
                    raise
                except Exception:  # a bug in the grader: no row (a rerun grades it again), the traceback on stderr
                    import traceback

                    s = futures[fut]
                    sys.stderr.write(f"msslam-teach: a bug in the grader while grading {s.student} ({s.path}); it gets no row:\n")
                    traceback.print_exc()
                    failed.append(s.student)
                    bar.update(1)
                    continue
                row = g.row()
                book.append(row)
                rows.append(row)
                statuses[g.status] = statuses.get(g.status, 0) + 1
                if feedback_dir is not None:
                    (Path(feedback_dir) / f"{g.student}.md").write_text(feedback_text(g, autograder.assignment), encoding="utf-8")
                bar.update(1)
                bar.set_postfix_str(f"{g.student}: {row['total']}/{row['possible']} {g.status}", refresh=False)
        finally:
            bar.close()
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    finally:
        book.close()
        if owned and executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)
    return {
        "graded": len(rows),
        "skipped": skipped,
        "statuses": statuses,
        "seconds": time.monotonic() - t0,
        "warnings": book.warnings,
        "rows": rows,
        "failed": failed,
    }


__all__ = [
    "Autograder",
    "Gradebook",
    "Graded",
    "Limits",
    "SandboxUnavailable",
    "Submission",
    "build_autograder",
    "collect",
    "feedback_text",
    "find_master",
    "grade_class",
    "grade_submission",
    "load_notebook",
    "master_plan",
    "student_id",
]
