"""The student release: the library, the exercises and the built book, and no answer key.

``msslam-teach release OUT`` (and ``make release``) writes a folder, or a
zip when ``OUT`` ends in ``.zip``, that an instructor hands to students::

    OUT/
      README.md        how to install, open the lab, check and hand in (written here)
      Makefile         `make install`, `make lab` (written here)
      pyproject.toml   the package, as in the source tree
      msslam_teach/    the library, its sources
      exercises/       the student notebooks that `otter assign` wrote
      book/            the built Jupyter Book (HTML; open book/index.html)
      RELEASE.json     what is in the bundle and what was checked

Nothing comes from ``solutions/``; the autograder archives built from the
masters stay with the instructor. Because the exercises, the library and the
book are copied from the source tree, the release does not trust itself:
after writing it reads every file it wrote (inside zips and notebooks too)
and looks for the answer key in it (:func:`find_leaks`). What it looks for
comes from the otter-assign masters (:func:`secrets_from_masters`):

* every line of every solution — the lines between ``# BEGIN SOLUTION`` and
  ``# END SOLUTION`` inside a solution cell, and every line ending in
  ``# SOLUTION``;
* every line of every hidden test — a test cell whose ``# BEGIN TEST
  CONFIG`` block says ``hidden: true``.

A single line such as ``return out`` or ``x = np.asarray(x, dtype=float)``
is also a line of the library, which is given to students on purpose (the
exercises say "compare yours with the library's"). So each line is searched
for on its own only when it is *distinctive*: found neither in the library's
sources, nor in the book's chapters (published on purpose), nor in the
student notebooks that ``otter assign`` wrote. In
addition, every run of three consecutive lines of a solution or a hidden
test (the whole of a shorter one) is searched for everywhere, with no
exception, so a whole answer cannot hide behind its common lines. Lines are
compared after stripping indentation, doctest prompts (``>>>``, ``...``) and
repeated spaces; HTML is compared as its text, notebooks and JSON as the
strings they hold, zips member by member.
"""

from __future__ import annotations

import builtins
import datetime as _dt
import hashlib
import html
import io
import json
import keyword
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

WINDOW = 3
"""Consecutive lines of a solution or hidden test searched for as one run."""

IGNORE = (".ipynb_checkpoints", "__pycache__", "*.pyc", ".OTTER_LOG", "*.zip", ".DS_Store", "*.egg-info", ".jupyter_cache")
"""Never copied into a release (zips: student hand-ins and autograder archives)."""

TEXT_SUFFIXES = {
    ".html",
    ".htm",
    ".txt",
    ".md",
    ".py",
    ".js",
    ".css",
    ".json",
    ".ipynb",
    ".toml",
    ".cfg",
    ".yml",
    ".yaml",
    ".xml",
    ".svg",
    ".csv",
    ".tex",
    ".rst",
    ".c",
    ".h",
    ".cpp",
    ".ino",
    "",
}

_PROMPT = re.compile(r"^(>>>|\.\.\.)( |$)")
_SPACES = re.compile(r"\s+")
_TAG = re.compile(r"<[^>]*>")
_HIDDEN = re.compile(r"^\s*hidden\s*:\s*true\s*$", re.MULTILINE | re.IGNORECASE)


def normalize_line(line: str) -> str:
    """A line as it is compared: stripped, doctest prompt removed, runs of spaces made one."""
    line = line.strip()
    line = _PROMPT.sub("", line).strip()
    return _SPACES.sub(" ", line)


_WORD = re.compile(r"[A-Za-z_][A-Za-z_0-9]*|[0-9]+")
_PYTHON_WORDS = frozenset(keyword.kwlist) | frozenset(name for name in dir(builtins) if not name.startswith("_"))


def bare_syntax(line: str) -> bool:
    """True for a line of nothing but Python keywords, built-in names and punctuation (``else:``, ``pass``)."""
    return all(word in _PYTHON_WORDS for word in _WORD.findall(line))


def normalize_lines(text: str) -> list[str]:
    """The non-empty normalised lines of ``text``."""
    out = []
    for line in text.splitlines():
        line = normalize_line(line)
        if line:
            out.append(line)
    return out


@dataclass
class Secrets:
    """What the answer key holds, from the masters.

    ``solutions`` and ``hidden`` are lists of ``(master stem, [normalised
    lines])``: one entry per solution block (or ``# SOLUTION`` line) and
    per hidden test.
    """

    solutions: list = field(default_factory=list)
    hidden: list = field(default_factory=list)
    masters: dict = field(default_factory=dict)  # sha256 of each master file -> its name

    def lines(self) -> set[str]:
        return {line for _, lines in self.solutions + self.hidden for line in lines}

    def solution_lines(self) -> set[str]:
        return {line for _, lines in self.solutions for line in lines}

    def hidden_lines(self) -> set[str]:
        return {line for _, lines in self.hidden for line in lines}

    def runs(self) -> list[tuple[str, str, tuple[str, ...]]]:
        """``(kind, master, lines)`` for every run of :data:`WINDOW` consecutive lines.

        A run made only of Python's own words (``except ValueError:``,
        ``pass``, ``else:``) says nothing about an answer and is left out.
        """
        out = []
        for kind, items in (("solution", self.solutions), ("hidden test", self.hidden)):
            for stem, lines in items:
                if not lines:
                    continue
                if len(lines) <= WINDOW:
                    candidates = [tuple(lines)]
                else:
                    candidates = [tuple(lines[i : i + WINDOW]) for i in range(len(lines) - WINDOW + 1)]
                out.extend((kind, stem, run) for run in candidates if not all(map(bare_syntax, run)))
        return out


def _code_cells(master: Path):
    nb = json.loads(master.read_text(encoding="utf-8"))
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "code":
            src = cell.get("source", "")
            yield "".join(src) if isinstance(src, list) else src


def secrets_from_masters(solutions_dir) -> Secrets:
    """Every solution and hidden test of the otter-assign masters in ``solutions_dir``."""
    solutions_dir = Path(solutions_dir)
    masters = sorted(solutions_dir.glob("*.ipynb"))
    if not masters:
        raise ValueError(f"no exercise masters (*.ipynb) in {str(solutions_dir)!r}: the release checks the bundle against them")
    secrets = Secrets()
    for master in masters:
        secrets.masters[hashlib.sha256(master.read_bytes()).hexdigest()] = master.name
        for src in _code_cells(master):
            block = None
            for raw in src.splitlines():
                mark = raw.strip()
                if mark == "# BEGIN SOLUTION":
                    block = []
                elif mark == "# END SOLUTION":
                    if block:
                        secrets.solutions.append((master.stem, block))
                    block = None
                elif block is not None:
                    line = normalize_line(raw)
                    if line:
                        block.append(line)
                elif mark.endswith("# SOLUTION"):
                    line = normalize_line(mark[: -len("# SOLUTION")])
                    if line:
                        secrets.solutions.append((master.stem, [line]))
            stripped = src.lstrip()
            if stripped.startswith('""" # BEGIN TEST CONFIG'):
                config, _, body = stripped.partition('""" # END TEST CONFIG')
                if _HIDDEN.search(config):
                    lines = normalize_lines(body)
                    if lines:
                        secrets.hidden.append((master.stem, lines))
    return secrets


def _cells(master: Path):
    nb = json.loads(master.read_text(encoding="utf-8"))
    for cell in nb.get("cells", []):
        src = cell.get("source", "")
        yield cell.get("cell_type"), "".join(src) if isinstance(src, list) else src


def course_outline(solutions_dir) -> list[dict]:
    """The exercise sets of a course, from their otter-assign masters.

    Returns one dict per master: ``assignment`` (its name), ``questions``
    (a list of ``{"name", "points", "visible", "hidden"}``, the last two
    counting that question's tests) and ``points`` (their sum). Only names
    and counts: no test's code.
    """
    solutions_dir = Path(solutions_dir)
    masters = sorted(solutions_dir.glob("*.ipynb"))
    if not masters:
        raise ValueError(f"no exercise masters (*.ipynb) in {str(solutions_dir)!r}")
    outline = []
    for master in masters:
        questions, current, in_tests = [], None, False
        for kind, src in _cells(master):
            head = src.strip()
            if kind == "raw" and head.startswith("# BEGIN QUESTION"):
                fields = dict(re.findall(r"^\s*(\w+)\s*:\s*(.+?)\s*$", head, re.MULTILINE))
                current = {"name": fields.get("name", f"q{len(questions) + 1}"), "points": float(fields.get("points", 0)), "visible": 0, "hidden": 0}
                questions.append(current)
            elif kind == "raw" and head.startswith("# BEGIN TESTS"):
                in_tests = True
            elif kind == "raw" and head.startswith("# END TESTS"):
                in_tests = False
            elif kind == "code" and in_tests and current is not None:
                config = head.partition('""" # END TEST CONFIG')[0] if head.startswith('""" # BEGIN TEST CONFIG') else ""
                current["hidden" if _HIDDEN.search(config) else "visible"] += 1
        outline.append({"assignment": master.stem, "questions": questions, "points": sum(q["points"] for q in questions)})
    return outline


# --- reading every file of a bundle as lines of text ---------------------------------------


def _json_strings(obj, out: list) -> None:
    if isinstance(obj, str):
        out.append(obj)
    elif isinstance(obj, list):
        if obj and all(isinstance(x, str) for x in obj):
            out.append("".join(obj))  # notebook sources and outputs are lists of lines
        else:
            for x in obj:
                _json_strings(x, out)
    elif isinstance(obj, dict):
        for x in obj.values():
            _json_strings(x, out)


def blobs(name: str, data: bytes, depth: int = 0):
    """Yield ``(name, bytes)`` for a file, or for every member of a zip (nested up to three deep)."""
    if data[:4] == b"PK\x03\x04" or Path(name).suffix.lower() == ".zip":
        if depth >= 3:
            return
        try:
            with zipfile.ZipFile(io.BytesIO(data)) as zf:
                members = [(info.filename, zf.read(info)) for info in zf.infolist() if not info.is_dir()]
        except (zipfile.BadZipFile, OSError, RuntimeError):  # damaged, or encrypted
            yield name, data
            return
        for member, content in members:
            yield from blobs(f"{name}!{member}", content, depth + 1)
        return
    yield name, data


def texts_of(name: str, data: bytes):
    """Yield the readable text of one (non-zip) file's bytes.

    Notebooks and JSON give the strings they hold; HTML gives its text (tags
    removed, entities decoded) and its raw form; other files give their
    text when they decode as UTF-8. Binary files give nothing.
    """
    suffix = Path(name).suffix.lower()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        if suffix in TEXT_SUFFIXES - {""}:
            text = data.decode("latin-1")
        else:
            return
    if suffix in (".ipynb", ".json"):
        try:
            strings = []
            _json_strings(json.loads(text), strings)
            yield "\n".join(strings)
            return
        except ValueError:
            pass
    if suffix in (".html", ".htm", ".svg", ".xml"):
        yield html.unescape(_TAG.sub("", text))
    yield text


def file_texts(name: str, data: bytes):
    """Yield ``(member name, text)`` for everything readable in a file, zips opened."""
    for member, content in blobs(name, data):
        for text in texts_of(member, content):
            yield member, text


def bundle_files(root):
    """``[(relative path, bytes)]`` of every file under ``root``, zip members included (``a.zip!b``)."""
    root = Path(root)
    out = []
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        out.extend(blobs(path.relative_to(root).as_posix(), path.read_bytes()))
    return out


@dataclass(frozen=True)
class Leak:
    """One piece of the answer key found in a file of the bundle."""

    path: str
    kind: str
    master: str
    text: str

    def __str__(self):
        return f"{self.path}: {self.kind} of {self.master}: {self.text[:80]!r}"


def public_lines(root) -> set[str]:
    """The lines students are given on purpose: the library's sources, the book's chapters and the student notebooks."""
    root = Path(root)
    lines: set[str] = set()
    for path in sorted((root / "msslam_teach").rglob("*.py")):
        lines.update(normalize_lines(path.read_text(encoding="utf-8", errors="replace")))
    for path in sorted((root / "book").glob("*.md")):  # the published book is public by design
        lines.update(normalize_lines(path.read_text(encoding="utf-8", errors="replace")))
    for path in sorted((root / "exercises").rglob("*.ipynb")):
        if ".ipynb_checkpoints" in path.parts:
            continue
        for _, text in file_texts(path.name, path.read_bytes()):
            lines.update(normalize_lines(text))
    return lines


def find_leaks(bundle, secrets: Secrets, public: set[str]) -> tuple[list[Leak], dict]:
    """Search every file of ``bundle`` for the answer key.

    Returns
    -------
    leaks : list of Leak
        Empty when the bundle is clean.
    counts : dict
        How much was searched: ``files``, ``texts`` (files and zip members
        read), ``solution_lines``, ``hidden_lines``, ``distinctive_lines``
        (searched one by one), ``runs`` (of :data:`WINDOW` lines, searched
        everywhere), ``solution_blocks``, ``hidden_tests``.
    """
    distinctive = {line for line in secrets.lines() if line not in public}
    runs = secrets.runs()
    owner = {}
    for kind, items in (("solution line", secrets.solutions), ("hidden test line", secrets.hidden)):
        for stem, lines in items:
            for line in lines:
                owner.setdefault(line, (kind, stem))
    n_files = sum(1 for p in Path(bundle).rglob("*") if p.is_file())
    leaks = []
    texts = []
    for rel, data in bundle_files(bundle):
        digest = hashlib.sha256(data).hexdigest()
        if digest in secrets.masters:
            leaks.append(Leak(rel, "copy of the master", secrets.masters[digest], Path(rel).name))
        texts.extend((rel, text) for text in texts_of(rel, data))
    for rel, text in texts:
        lines = normalize_lines(text)
        found = distinctive.intersection(lines)
        for line in sorted(found):
            kind, stem = owner[line]
            leaks.append(Leak(rel, kind, stem, line))
        joined = "\n" + "\n".join(lines) + "\n"
        for kind, stem, run in runs:
            if "\n" + "\n".join(run) + "\n" in joined:
                leaks.append(Leak(rel, f"{kind} ({len(run)} lines)", stem, " / ".join(run)))
    counts = {
        "files": n_files,
        "texts": len(texts),
        "solution_blocks": len(secrets.solutions),
        "hidden_tests": len(secrets.hidden),
        "solution_lines": len(secrets.solution_lines()),
        "hidden_lines": len(secrets.hidden_lines()),
        "distinctive_lines": len(distinctive),
        "runs": len(runs),
    }
    return leaks, counts


# --- writing the bundle --------------------------------------------------------------------

STUDENT_README = """\
# {title}: the student release

This folder is everything you need for the course: the `msslam_teach`
library, the exercise notebooks, and the book.

* **The book**: open `book/index.html` in a web browser (it works offline).
* **Install** (once; Python 3.11 or newer):

  ```bash
  make install                       # Linux and macOS: makes .venv here
  ```

  On Linux, `make install TORCH_INDEX=https://download.pytorch.org/whl/cpu`
  takes PyTorch's CPU-only build, a few GB smaller than the default one.

  or, without make (Windows too):

  ```bash
  python -m venv .venv
  .venv/bin/python -m pip install -e ".[grading,lab]"      # Windows: .venv\\Scripts\\python
  ```

* **Work on the exercises**: `make lab`, or `.venv/bin/msslam-teach lab`
  (Windows: `.venv\\Scripts\\msslam-teach lab`). JupyterLab opens on
  `exercises/`. Run every cell from the top; the `grader.check("q1")` cell
  after each answer runs that question's visible tests. More tests run when
  your work is graded, so test your functions on cases of your own too.
* **Hand in**: `.venv/bin/msslam-teach submit exercises/<nn>_<topic>/<nn>_<topic>.ipynb --student-id YOUR_ID`
  runs your notebook from the top in a fresh kernel. If a cell fails it
  names the cell and writes nothing; otherwise it writes
  `<nn>_<topic>_YOUR_ID.zip` beside the notebook. Hand that file in.

Keep each notebook's file name: its first cell, `otter.Notebook("<nn>_<topic>.ipynb")`,
reads the visible tests from it.
"""

STUDENT_MAKEFILE = """\
# The student release: `make install` once, then `make lab`.
#   TORCH_INDEX=URL   where torch comes from, e.g. https://download.pytorch.org/whl/cpu for the CPU-only build on Linux
VENV        ?= .venv
PY          := $(VENV)/bin/python
STAMP       := $(VENV)/.installed
PYTHON      ?= python3
TORCH_SPEC  ?= {torch_spec}
TORCH_INDEX ?=

.PHONY: install lab

install: $(STAMP)

$(STAMP): pyproject.toml
\ttest -x $(PY) || $(PYTHON) -m venv $(VENV)
\t$(PY) -m pip install -q $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX)) "$(TORCH_SPEC)"
\t$(PY) -m pip install -q -e ".[grading,lab]"
\ttouch $(STAMP)

lab: $(STAMP)
\t$(VENV)/bin/msslam-teach lab exercises
"""


def _torch_spec(root: Path) -> str:
    """The source tree's torch requirement (its Makefile's ``TORCH_SPEC``), installed first as there."""
    makefile = root / "Makefile"
    if makefile.is_file():
        match = re.search(r"^TORCH_SPEC\s*\?=\s*(\S+)\s*$", makefile.read_text(encoding="utf-8"), re.MULTILINE)
        if match:
            return match.group(1)
    return "torch"


def build_book(root, quiet: bool = False) -> Path:
    """``jupyter-book build book`` in ``root`` (as ``make book`` does); return the HTML folder."""
    root = Path(root)
    jb = Path(sys.executable).with_name("jupyter-book")
    cmd = [str(jb) if jb.exists() else "jupyter-book", "build", str(root / "book"), "-W", "-n", "--keep-going"]
    proc = subprocess.run(cmd, cwd=root, capture_output=quiet, text=True)
    if proc.returncode != 0:
        tail = "" if not quiet else "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-20:])
        raise RuntimeError(f"the book build failed ({' '.join(cmd)}):\n{tail}")
    return root / "book" / "_build" / "html"


def _check_book(book) -> Path:
    book = Path(book)
    if not (book / "index.html").is_file():
        raise ValueError(f"--book {str(book)!r}: no index.html there; expected the HTML folder of a Jupyter Book build (book/_build/html)")
    return book


def _check_root(root) -> Path:
    root = Path(root)
    missing = [name for name in ("msslam_teach", "exercises", "solutions", "pyproject.toml") if not (root / name).exists()]
    if missing:
        raise ValueError(f"--root {str(root)!r}: not an msslam-teach source tree (no {', '.join(missing)})")
    return root


def default_root() -> Path:
    """The source tree this package runs from, else the current folder."""
    tree = Path(__file__).resolve().parents[2]
    return tree if (tree / "solutions").is_dir() and (tree / "exercises").is_dir() else Path.cwd()


def _git_commit(root: Path) -> str | None:
    try:
        proc = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if proc.returncode != 0:
        return None
    return proc.stdout.strip() or None


def _zip_folder(folder: Path, out: Path) -> None:
    part = out.with_name(f".{out.name}.part")
    with zipfile.ZipFile(part, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                zf.write(path, f"{folder.name}/{path.relative_to(folder).as_posix()}")
    os.replace(part, out)


@dataclass
class Release:
    """What :func:`release` wrote and checked."""

    path: Path
    files: list
    bytes: int
    counts: dict
    leaks: list

    def summary(self) -> dict:
        top: dict = {}
        for rel, size in self.files:
            head = rel.split("/", 1)[0] if "/" in rel else rel
            n, b = top.get(head, (0, 0))
            top[head] = (n + 1, b + size)
        return {
            "path": str(self.path),
            "files": len(self.files),
            "bytes": self.bytes,
            "parts": {k: {"files": n, "bytes": b} for k, (n, b) in sorted(top.items())},
            "checked": self.counts,
            "leaks": [str(x) for x in self.leaks],
        }


class LeakError(RuntimeError):
    """The bundle holds part of the answer key; it was not released."""

    def __init__(self, leaks):
        self.leaks = leaks
        shown = "; ".join(str(x) for x in leaks[:3])
        more = f" (and {len(leaks) - 3} more)" if len(leaks) > 3 else ""
        super().__init__(f"the release holds {len(leaks)} piece(s) of the answer key, so it was removed: {shown}{more}")


def release(out, root=None, book=None, build: bool = True) -> Release:
    """Write the student bundle to ``out`` (a folder, or a zip if it ends in ``.zip``) and check it.

    Parameters
    ----------
    out : path
        Must not exist yet.
    root : path, optional
        The source tree (default :func:`default_root`).
    book : path, optional
        The HTML of an existing book build; by default the book is built
        with ``jupyter-book build`` (see :func:`build_book`).
    build : bool
        Build the book when ``book`` is not given; with ``False`` the
        existing ``book/_build/html`` is taken.

    Raises
    ------
    LeakError
        Something of the answer key is in the bundle; nothing is left at ``out``.
    """
    root = _check_root(default_root() if root is None else root).resolve()
    out = Path(out)
    if out.exists():
        raise ValueError(f"OUT {str(out)!r} already exists: give a new folder (or .zip) name")
    if not out.resolve().parent.is_dir():
        raise ValueError(f"OUT {str(out)!r}: folder {str(out.resolve().parent)!r} does not exist")
    if book is not None:
        book = _check_book(book)
    elif build:
        book = build_book(root)
    else:
        book = _check_book(root / "book" / "_build" / "html")
    secrets = secrets_from_masters(root / "solutions")
    public = public_lines(root)
    as_zip = out.suffix == ".zip"
    with tempfile.TemporaryDirectory(prefix="msslam-release-", dir=out.resolve().parent) as tmp:
        folder = Path(tmp) / (out.stem if as_zip else out.name)
        ignore = shutil.ignore_patterns(*IGNORE)
        shutil.copytree(root / "msslam_teach", folder / "msslam_teach", ignore=ignore)
        shutil.copytree(root / "exercises", folder / "exercises", ignore=ignore)
        # _report: the browser tests' screenshots and figures, for the maintainers, not the students
        shutil.copytree(book, folder / "book", ignore=shutil.ignore_patterns(".doctrees", ".buildinfo", "_report", *IGNORE))
        shutil.copy2(root / "pyproject.toml", folder / "pyproject.toml")
        title = "msslam-teach"
        (folder / "README.md").write_text(STUDENT_README.format(title=title), encoding="utf-8")
        (folder / "Makefile").write_text(STUDENT_MAKEFILE.format(torch_spec=_torch_spec(root)), encoding="utf-8")
        leaks, counts = find_leaks(folder, secrets, public)
        files = sorted((p.relative_to(folder).as_posix(), p.stat().st_size) for p in folder.rglob("*") if p.is_file())
        manifest = {
            "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "commit": _git_commit(root),
            "checked": counts,
            "leaks": len(leaks),
            "files": [{"path": rel, "bytes": size, "sha256": hashlib.sha256((folder / rel).read_bytes()).hexdigest()} for rel, size in files],
        }
        if leaks:
            raise LeakError(leaks)
        (folder / "RELEASE.json").write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
        files.append(("RELEASE.json", (folder / "RELEASE.json").stat().st_size))
        total = sum(size for _, size in files)
        if as_zip:
            _zip_folder(folder, out)
        else:
            os.replace(folder, out)
    return Release(path=out, files=sorted(files), bytes=total, counts=counts, leaks=leaks)
