"""A student's hand-in: run the notebook top to bottom, then write the file to hand in.

``msslam-teach submit NOTEBOOK`` is the one command a student needs to hand
in an exercise set. It does what an instructor would ask for anyway —
"restart the kernel and run every cell before you hand in" — and refuses
to write anything if a cell fails, naming the cell:

1. the notebook is run in a fresh kernel, from its own folder (so
   ``otter.Notebook("<nn>_<topic>.ipynb")`` finds its visible tests), each
   cell with a time limit (:func:`run_notebook`);
2. the executed notebook goes into a zip made by otter-grader's own
   ``Notebook.export`` — the notebook at the top of the archive and
   otter's ``__zip_filename__`` — plus ``submission.json`` saying which
   assignment, which student (when given) and which notebook it is
   (:func:`write_submission`).

The class grader (``msslam-teach grade``) takes such an archive, or the
plain ``.ipynb`` named after the student; it reruns every cell itself and
runs the hidden tests that only the instructor has. Nothing here needs or
reads an answer key.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

SUBMISSION_META = "submission.json"
"""The member of a submission zip that describes it."""

SUBMISSION_FORMAT = 1


class SubmitError(ValueError):
    """The notebook cannot be handed in as it is; the message says why, in one line."""


class CellFailed(SubmitError):
    """A cell raised, timed out or killed the kernel while the notebook ran top to bottom.

    Attributes
    ----------
    number : int
        The cell's position in the notebook, counting every cell from 1
        (what JupyterLab's status bar shows as "Cell N/M").
    total : int
        The number of cells in the notebook.
    error : str
        The error line, e.g. ``NameError: name 'x' is not defined``.
    """

    def __init__(self, notebook: str, number: int, total: int, error: str, first_line: str = ""):
        self.notebook, self.number, self.total, self.error, self.first_line = notebook, number, total, error, first_line
        where = f' (it starts "{first_line}")' if first_line else ""
        super().__init__(f"{notebook}: cell {number} of {total} failed{where}: {error}; fix it, run the notebook again from the top, then submit")


@dataclass(frozen=True)
class Submission:
    """What :func:`submit` wrote."""

    path: Path
    assignment: str | None
    student_id: str | None
    cells: int
    seconds: float


def _first_line(source: str, width: int = 40) -> str:
    for line in source.splitlines():
        line = line.strip()
        if line:
            return line if len(line) <= width else line[: width - 3] + "..."
    return ""


def read_notebook(path):
    """Read ``path`` as a notebook, or raise :class:`SubmitError` saying why it is not one."""
    path = Path(path)
    if not path.is_file():
        raise SubmitError(f"NOTEBOOK {str(path)!r} does not exist")
    if path.suffix != ".ipynb":
        raise SubmitError(f"NOTEBOOK {str(path)!r} is not a notebook: expected an .ipynb file")
    import nbformat  # after the cheap checks: it takes a second or more to import

    try:
        nb = nbformat.read(path, as_version=4)
    except Exception as exc:  # nbformat raises JSON, validation and reader errors of several kinds
        raise SubmitError(
            f"NOTEBOOK {str(path)!r} is not a readable notebook: {str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__}"
        ) from None
    if not any(c.cell_type == "code" for c in nb.cells):
        raise SubmitError(f"NOTEBOOK {str(path)!r} has no code cells: is it the exercise notebook?")
    return nb


def assignment_name(nb) -> str | None:
    """The otter assignment name a student notebook carries (``None`` if it has none)."""
    return (nb.metadata.get("otter") or {}).get("assignment_name")


def _error_line(exc) -> str:
    ename = getattr(exc, "ename", None)
    if ename:
        evalue = str(getattr(exc, "evalue", "") or "").strip().splitlines()
        return f"{ename}: {evalue[0]}" if evalue else ename
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def run_notebook(path, timeout: float = 600.0, kernel_name: str | None = None):
    """Execute the notebook at ``path`` top to bottom in a fresh kernel; return the executed copy.

    The kernel starts in the notebook's folder. The file on disk is not
    changed.

    Parameters
    ----------
    path : path
        The student notebook.
    timeout : float
        Seconds any one cell may run.
    kernel_name : str, optional
        A kernel to use instead of the notebook's own (``python3``).

    Raises
    ------
    CellFailed
        A cell raised an error, ran past ``timeout``, or the kernel died
        (``os._exit``, a crash, running out of memory); names the cell.
    SubmitError
        The file is not a notebook.
    """
    if not timeout > 0:
        raise SubmitError(f"--timeout must be > 0 seconds, got {timeout!r}")
    path = Path(path)
    nb = read_notebook(path)
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError, DeadKernelError

    current = {"index": None}

    def on_cell_execute(cell, cell_index, **_):
        current["index"] = cell_index

    options = {"timeout": timeout, "resources": {"metadata": {"path": str(path.resolve().parent)}}, "on_cell_execute": on_cell_execute}
    if kernel_name:
        options["kernel_name"] = kernel_name
    client = NotebookClient(nb, **options)
    try:
        # the kernel's own stderr carries only its start-up chatter; cell output comes on iopub
        client.execute(stderr=subprocess.DEVNULL)
    except (CellExecutionError, CellTimeoutError, DeadKernelError) as exc:
        index = current["index"]
        if index is None:  # the kernel died before the first cell
            raise CellFailed(path.name, 1, len(nb.cells), _error_line(exc)) from None
        if isinstance(exc, CellTimeoutError):
            error = f"it ran longer than the {timeout:g} s a cell may take"
        elif isinstance(exc, DeadKernelError):
            error = "the kernel died while it ran (os._exit, a crash, or out of memory)"
        else:
            error = _error_line(exc)
        raise CellFailed(path.name, index + 1, len(nb.cells), error, _first_line(nb.cells[index].source)) from None
    return nb


@contextlib.contextmanager
def _working_dir(path):
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


def _clean_id(student_id: str) -> str:
    student_id = str(student_id).strip()
    if not student_id or any(c in student_id for c in '/\\:*?"<>|') or student_id.startswith(".") or len(student_id) > 64:
        raise SubmitError(f'--student-id {student_id!r}: expected 1-64 characters without / \\ : * ? " < > | and not starting with a dot')
    return student_id


def write_submission(nb, name: str, out, student_id: str | None = None, seconds: float = 0.0) -> Path:
    """Write the executed notebook ``nb`` as ``name`` into the submission zip ``out``.

    The archive is otter-grader's own export (``otter.Notebook.export``:
    the notebook at its top, ``__zip_filename__``) with
    :data:`SUBMISSION_META` added.
    """
    import nbformat
    import otter

    out = Path(out).resolve()
    if out.suffix != ".zip":
        raise SubmitError(f"--out {str(out)!r}: expected a file name ending in .zip")
    if not out.parent.is_dir():
        raise SubmitError(f"--out {str(out)!r}: folder {str(out.parent)!r} does not exist")
    text = nbformat.writes(nb)
    meta = {
        "format": SUBMISSION_FORMAT,
        "assignment": assignment_name(nb),
        "notebook": name,
        "student_id": student_id,
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "notebook_sha256": hashlib.sha256(text.encode("utf-8")).hexdigest(),
        "run_seconds": round(float(seconds), 2),
        "tool": "msslam-teach submit",
    }
    with tempfile.TemporaryDirectory(prefix="msslam-submit-") as tmp:
        Path(tmp, name).write_text(text, encoding="utf-8")
        partial = Path(tmp) / out.name
        with _working_dir(tmp):
            # otter writes the notebook under the path it is given: a bare name keeps it at the top
            otter.Notebook(name).export(name, export_path=out.name, pdf=False, display_link=False, ignore_log=True)
        with zipfile.ZipFile(partial, "a") as zf:
            zf.writestr(SUBMISSION_META, json.dumps(meta, indent=1) + "\n")
        # copied beside the target first, then renamed: a half-written zip never has the final name
        part = out.with_name(f".{out.name}.part")
        shutil.copyfile(partial, part)
        os.replace(part, out)
    return out


def default_out(notebook, student_id: str | None = None) -> Path:
    """``<stem>_<student-id>.zip`` beside the notebook; without an id, otter's own ``<stem>_<timestamp>.zip``."""
    notebook = Path(notebook)
    tail = student_id or _dt.datetime.now().strftime("%Y_%m_%dT%H_%M_%S_%f")
    return notebook.with_name(f"{notebook.stem}_{tail}.zip")


def submit(notebook, out=None, student_id: str | None = None, timeout: float = 600.0) -> Submission:
    """Run ``notebook`` top to bottom, then write the zip to hand in.

    Parameters
    ----------
    notebook : path
        The student's exercise notebook.
    out : path, optional
        The zip to write (default :func:`default_out`).
    student_id : str, optional
        Recorded in the archive's ``submission.json`` and the default file name.
    timeout : float
        Seconds any one cell may run.

    Returns
    -------
    Submission

    Raises
    ------
    CellFailed
        A cell failed; nothing is written.
    """
    import time

    student_id = None if student_id is None else _clean_id(student_id)
    notebook = Path(notebook)
    out = Path(out) if out is not None else default_out(notebook, student_id)
    if out.suffix != ".zip":
        raise SubmitError(f"--out {str(out)!r}: expected a file name ending in .zip")
    start = time.perf_counter()
    nb = run_notebook(notebook, timeout=timeout)
    seconds = time.perf_counter() - start
    path = write_submission(nb, notebook.name, out, student_id=student_id, seconds=seconds)
    return Submission(path=path, assignment=assignment_name(nb), student_id=student_id, cells=len(nb.cells), seconds=seconds)
