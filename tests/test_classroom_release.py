"""The student release holds the library, the exercises and the built book, and no answer key.

The proof does not trust the release's own check. It reads the masters in
``solutions/`` itself (otter assign format: the lines between ``# BEGIN
SOLUTION`` and ``# END SOLUTION`` in a solution cell, lines ending in ``#
SOLUTION``, and test cells whose ``\"\"\" # BEGIN TEST CONFIG`` block says
``hidden: true``), then opens every file of the bundle — inside zips, as
the strings of notebooks and JSON, as the text of HTML pages — and searches:

* every solution line and every hidden-test line. Some are also lines of the
  library given to students on purpose (``return out``); such a line may
  appear only if the source tree's library or its otter-generated student
  notebooks hold it too. Every other one must be absent;
* every run of three consecutive lines of a solution or hidden test (the
  whole of a shorter one; not runs of nothing but Python keywords such as
  ``except ValueError: / pass / else:``), which must be absent everywhere,
  library included.

The bundle uses the book built once per session (``built_book``), so the
built book itself is checked too. Counts of what was searched are printed.
"""

from __future__ import annotations

import builtins
import hashlib
import html as htmllib
import io
import json
import keyword
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MASTERS = sorted((ROOT / "solutions").glob("*.ipynb"))
PYTHON_WORDS = set(keyword.kwlist) | {n for n in dir(builtins) if not n.startswith("_")}


def _cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "msslam_teach", *map(str, args)], capture_output=True, text=True, timeout=timeout)


# ------------------------------------------------------------------ the answer key, read independently


def _norm(line: str) -> str:
    line = line.strip()
    for prompt in (">>> ", "... "):
        if line.startswith(prompt):
            line = line[len(prompt) :]
    if line in (">>>", "..."):
        line = ""
    return " ".join(line.split())


def _lines(text: str) -> list[str]:
    return [n for n in map(_norm, text.splitlines()) if n]


def answer_key():
    """``(solutions, hidden)``: lists of ``(master, [lines])`` read from the masters' JSON."""
    solutions, hidden = [], []
    for master in MASTERS:
        for cell in json.loads(master.read_text())["cells"]:
            if cell["cell_type"] != "code":
                continue
            src = "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]
            inside = None
            for raw in src.split("\n"):
                if raw.strip() == "# BEGIN SOLUTION":
                    inside = []
                elif raw.strip() == "# END SOLUTION":
                    solutions.append((master.stem, [n for n in map(_norm, inside) if n]))
                    inside = None
                elif inside is not None:
                    inside.append(raw)
                elif raw.rstrip().endswith("# SOLUTION"):
                    solutions.append((master.stem, [_norm(raw.rstrip()[: -len("# SOLUTION")])]))
            if src.lstrip().startswith('""" # BEGIN TEST CONFIG'):
                config, body = src.lstrip().split('""" # END TEST CONFIG', 1)
                if re.search(r"^hidden:\s*true\s*$", config, re.M):
                    hidden.append((master.stem, _lines(body)))
    return solutions, hidden


def _runs(items):
    for stem, lines in items:
        for i in range(max(1, len(lines) - 2)):
            run = lines[i : i + 3]
            words = re.findall(r"[A-Za-z_]\w*|\d+", " ".join(run))
            if run and not all(w in PYTHON_WORDS for w in words):
                yield stem, run


# ------------------------------------------------------------------ every file of a bundle, as text


def _texts(name: str, data: bytes):
    if data[:4] == b"PK\x03\x04":
        with zipfile.ZipFile(io.BytesIO(data)) as zf:
            for member in zf.namelist():
                yield from _texts(f"{name}!{member}", zf.read(member))
        return
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return  # images, fonts
    if name.endswith((".ipynb", ".json")):
        strings = []

        def walk(x):
            if isinstance(x, str):
                strings.append(x)
            elif isinstance(x, list) and x and all(isinstance(v, str) for v in x):
                strings.append("".join(x))
            elif isinstance(x, (list, dict)):
                for v in x.values() if isinstance(x, dict) else x:
                    walk(v)

        try:
            walk(json.loads(text))
            text = "\n".join(strings)
        except ValueError:
            pass
    if name.endswith((".html", ".htm")):
        yield name, htmllib.unescape(re.sub(r"<[^>]*>", "", text))
    yield name, text


def _bundle(root: Path):
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        yield from _texts(path.relative_to(root).as_posix(), path.read_bytes())


def _public_lines() -> set[str]:
    """What the source tree gives students on purpose: its library's code, the book's chapters and the otter student notebooks."""
    public = set()
    for path in (ROOT / "msslam_teach").rglob("*.py"):
        public.update(_lines(path.read_text()))
    for path in (ROOT / "book").glob("*.md"):
        public.update(_lines(path.read_text()))
    for path in (ROOT / "exercises").glob("*/*.ipynb"):
        for _, text in _texts(path.name, path.read_bytes()):
            public.update(_lines(text))
    return public


def prove_no_answer_key(bundle: Path) -> dict:
    """Search ``bundle`` for every piece of the answer key; return what was searched, fail on a find."""
    solutions, hidden = answer_key()
    assert len(solutions) >= len(MASTERS) and len(hidden) >= len(MASTERS), "the masters hold fewer solutions or hidden tests than expected"
    public = _public_lines()
    key_lines = {line: ("solution", stem) for stem, lines in solutions for line in lines}
    key_lines.update({line: ("hidden test", stem) for stem, lines in hidden for line in lines})
    runs = [("solution", s, r) for s, r in _runs(solutions)] + [("hidden test", s, r) for s, r in _runs(hidden)]
    found, texts = [], 0
    files = sum(1 for p in bundle.rglob("*") if p.is_file())
    for name, text in _bundle(bundle):
        texts += 1
        lines = _lines(text)
        present = set(lines)
        for line, (kind, stem) in key_lines.items():
            if line in present and line not in public:
                found.append(f"{name}: {kind} line of {stem}: {line!r}")
        joined = "\n" + "\n".join(lines) + "\n"
        for kind, stem, run in runs:
            if "\n" + "\n".join(run) + "\n" in joined:
                found.append(f"{name}: {len(run)} lines of a {kind} of {stem}: {run}")
    assert not found, "the bundle holds part of the answer key:\n" + "\n".join(found[:20])
    return {
        "files": files,
        "texts": texts,
        "solution_lines": len({line for _, lines in solutions for line in lines}),
        "hidden_tests": len(hidden),
        "hidden_lines": len({line for _, lines in hidden for line in lines}),
        "searched_alone": len([line for line in key_lines if line not in public]),
        "runs": len(runs),
    }


# ------------------------------------------------------------------ the tests


@pytest.fixture(scope="module")
def bundle(built_book, tmp_path_factory):
    assert built_book["proc"].returncode == 0, "the book did not build:\n" + built_book["log"][-3000:]
    out = tmp_path_factory.mktemp("release") / "student"
    proc = _cli("release", out, "--book", built_book["html"], "--json", "--list")
    assert proc.returncode == 0, proc.stderr
    return {"out": out, "summary": json.loads(proc.stdout), "html": built_book["html"]}


def test_release_holds_the_library_exercises_and_built_book(bundle):
    out, summary = bundle["out"], bundle["summary"]
    files = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert [f["path"] for f in summary["file_list"]] == files
    sizes = {f["path"]: f["bytes"] for f in summary["file_list"]}
    assert summary["bytes"] == sum(sizes.values()) == sum((out / f).stat().st_size for f in files)
    tops = {f.split("/")[0] for f in files}
    assert tops == {"README.md", "Makefile", "pyproject.toml", "RELEASE.json", "msslam_teach", "exercises", "book"}
    print(
        f"\nrelease: {len(files)} files, {summary['bytes'] / 2**20:.1f} MB; "
        + ", ".join(f"{k}: {v['files']} files {v['bytes'] / 2**20:.2f} MB" for k, v in summary["parts"].items())
    )
    # every exercise, as otter assign wrote it
    for master in MASTERS:
        rel = f"exercises/{master.stem}/{master.stem}.ipynb"
        assert (out / rel).read_bytes() == (ROOT / rel).read_bytes()
    # the library, every module of the source tree
    lib = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "msslam_teach").rglob("*.py") if "__pycache__" not in p.parts)
    assert [f for f in files if f.startswith("msslam_teach/") and f.endswith(".py")] == lib
    assert not any("__pycache__" in f or f.endswith(".pyc") for f in files)
    # the built book, page for page
    pages = sorted(p.relative_to(bundle["html"]).as_posix() for p in bundle["html"].rglob("*.html"))
    assert pages and [f[len("book/") :] for f in files if f.startswith("book/") and f.endswith(".html")] == pages
    assert "index.html" in pages
    # nothing from solutions/, by name or by content
    assert not any("solutions" in f.split("/") for f in files)
    masters = {hashlib.sha256(m.read_bytes()).hexdigest() for m in MASTERS}
    assert not any(hashlib.sha256((out / f).read_bytes()).hexdigest() in masters for f in files)
    # the manifest says what was checked
    manifest = json.loads((out / "RELEASE.json").read_text())
    assert manifest["leaks"] == 0 and manifest["checked"]["hidden_tests"] == summary["checked"]["hidden_tests"] > 0
    # the library imports from the bundle, in a fresh process
    proc = subprocess.run(
        [sys.executable, "-c", "import msslam_teach, msslam_teach.world as w; print(msslam_teach.__file__); print(len(w.builtin_map('default').corners))"],
        capture_output=True,
        text=True,
        cwd=out,
        env={"PYTHONPATH": str(out), "PATH": "/usr/bin:/bin", "PYTHONDONTWRITEBYTECODE": "1"},
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[0] == str(out / "msslam_teach" / "__init__.py") and int(proc.stdout.splitlines()[1]) > 4
    assert "make lab" in (out / "README.md").read_text() and "msslam-teach submit" in (out / "README.md").read_text()
    assert "msslam-teach lab exercises" in (out / "Makefile").read_text()


def test_release_holds_no_solution_and_no_hidden_test(bundle):
    searched = prove_no_answer_key(bundle["out"])
    print(f"\nno answer key in the bundle: {searched}")
    assert searched["files"] > 100 and searched["texts"] > 100
    # the release's own check searched the same masters
    checked = bundle["summary"]["checked"]
    assert checked["hidden_tests"] == searched["hidden_tests"] and checked["solution_lines"] == searched["solution_lines"]


def test_the_built_book_alone_holds_no_solution(bundle):
    searched = prove_no_answer_key(bundle["html"])
    assert searched["files"] > 10


def test_the_proof_finds_a_planted_leak(tmp_path):
    """A hidden test pasted into a page, a solution line in a notebook, a master in a zip: each is found."""
    solutions, hidden = answer_key()
    stem, test_lines = max(hidden, key=lambda h: len(h[1]))
    page = "<html><body><pre>" + "\n".join(f'<span class="n">{htmllib.escape(line)}</span>' for line in test_lines) + "</pre></body></html>"
    (tmp_path / "page.html").write_text(page)
    with pytest.raises(AssertionError, match=f"page.html: hidden test line of {stem}"):
        prove_no_answer_key(tmp_path)
    (tmp_path / "page.html").unlink()
    # one distinctive solution line, as a notebook's source
    line = next(line for _, lines in solutions for line in lines if line not in _public_lines())
    (tmp_path / "work.ipynb").write_text(json.dumps({"cells": [{"cell_type": "code", "source": ["x = 1\n", "    " + line + "\n"]}]}))
    with pytest.raises(AssertionError, match="solution line"):
        prove_no_answer_key(tmp_path)
    (tmp_path / "work.ipynb").unlink()
    with zipfile.ZipFile(tmp_path / "autograder.zip", "w") as zf:
        zf.write(MASTERS[0], f"ag/{MASTERS[0].name}")
    with pytest.raises(AssertionError, match=r"autograder\.zip!ag/"):
        prove_no_answer_key(tmp_path)


def test_release_refuses_a_book_that_leaks_and_leaves_nothing(tmp_path):
    from msslam_teach.classroom.release import find_leaks, public_lines, secrets_from_masters

    book = tmp_path / "book"
    book.mkdir()
    (book / "index.html").write_text("<html><body>the book</body></html>")
    _, hidden = answer_key()
    stem, test_lines = hidden[0]
    (book / "leak.html").write_text("<html><body><pre>" + htmllib.escape("\n".join(test_lines)) + "</pre></body></html>")
    out = tmp_path / "student"
    proc = _cli("release", out, "--book", book)
    assert proc.returncode == 1, proc.stderr
    assert "refused" in proc.stderr and "book/leak.html" in proc.stderr and stem in proc.stderr
    assert not out.exists() and not list(tmp_path.glob("msslam-release-*"))
    # the library's own check opens zips and compares whole files too
    with zipfile.ZipFile(tmp_path / "handout.zip", "w") as zf:
        zf.write(MASTERS[1], MASTERS[1].name)
    leaks, counts = find_leaks(tmp_path, secrets_from_masters(ROOT / "solutions"), public_lines(ROOT))
    kinds = {(leak.path.split("!")[0], leak.kind.split(" (")[0]) for leak in leaks}
    assert ("handout.zip", "copy of the master") in kinds and ("book/leak.html", "hidden test line") in kinds
    assert counts["hidden_tests"] == len(hidden) and counts["runs"] > counts["hidden_tests"]


def test_release_rejects_bad_input(tmp_path):
    (tmp_path / "exists").mkdir()
    (tmp_path / "notabook").mkdir()
    proc = _cli("release", tmp_path / "exists", "--book", tmp_path / "notabook")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "already exists" in proc.stderr
    proc = _cli("release", tmp_path / "new", "--book", tmp_path / "notabook")
    assert proc.returncode == 2 and "--book" in proc.stderr and "index.html" in proc.stderr
    proc = _cli("release", tmp_path / "new", "--book", tmp_path / "notabook", "--root", tmp_path)
    assert proc.returncode == 2 and "--root" in proc.stderr and "solutions" in proc.stderr
    assert not (tmp_path / "new").exists()
