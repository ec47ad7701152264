"""The book builds offline with zero warnings, and every chapter executes.

The whole book is built once (module fixture) from a copy of ``book/`` in a
temporary directory (the rest of the repository linked next to it, for
``literalinclude``), so the test never collides with ``make book``; the build
executes every chapter (``execute_notebooks: force``), so a chapter that
raises fails here.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"
JUPYTER_BOOK = Path(sys.executable).with_name("jupyter-book")

def _toc_files(toc) -> list[str]:
    files = [toc["root"]]

    def walk(entries):
        for entry in entries or []:
            if "file" in entry:
                files.append(entry["file"])
            walk(entry.get("sections"))

    walk(toc.get("chapters"))
    for part in toc.get("parts", []) or []:
        walk(part.get("chapters"))
    return files


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("book")
    src = tmp / "book"
    shutil.copytree(BOOK, src, ignore=shutil.ignore_patterns("_build", ".ipynb_checkpoints", ".jupyter_cache"))
    # chapters include files from the rest of the tree (``../firmware/...``): mirror
    # the repository around the copy with read-only links
    for entry in ROOT.iterdir():
        if entry.name not in ("book", ".git", ".venv") and not entry.name.startswith("."):
            (tmp / entry.name).symlink_to(entry, target_is_directory=entry.is_dir())
    start = time.perf_counter()
    proc = subprocess.run(
        [str(JUPYTER_BOOK), "build", str(src), "-W", "-n", "--keep-going"],
        capture_output=True,
        text=True,
        cwd=tmp,
    )
    seconds = time.perf_counter() - start
    print(f"\nbook build: {seconds:.1f} s")
    return {"proc": proc, "html": src / "_build" / "html", "seconds": seconds, "log": proc.stdout + proc.stderr}


def _chapters() -> list[str]:
    return _toc_files(yaml.safe_load((BOOK / "_toc.yml").read_text()))


def test_build_succeeds_without_warnings(built):
    proc = built["proc"]
    log = built["log"]
    assert proc.returncode == 0, log[-4000:]
    warnings = [line for line in log.splitlines() if re.search(r"\bWARNING\b|\bERROR\b", line) and not line.startswith("[IPKernelApp]")]
    assert not warnings, "\n".join(warnings[:20])
    assert "build succeeded" in log


def test_toc_lists_existing_files_in_order():
    files = _chapters()
    assert files[0] == "intro"
    for name in files:
        assert (BOOK / f"{name}.md").is_file() or (BOOK / f"{name}.ipynb").is_file(), f"_toc.yml lists {name}, which does not exist"
    numbered = [f for f in files[1:] if re.match(r"\d\d_", f)]
    assert numbered == sorted(numbered), "numbered chapters are not in order"
    assert {"01_introduction", "02_simulated_world"} <= set(files)


@pytest.mark.parametrize("chapter", _chapters())
def test_every_toc_entry_has_a_page(built, chapter):
    page = built["html"] / f"{chapter}.html"
    assert page.is_file(), f"no HTML page for {chapter}"
    assert len(page.read_text(encoding="utf-8")) > 2000


@pytest.mark.parametrize("chapter", [c for c in _chapters() if c != "intro"])
def test_executed_chapters_show_figures_and_no_errors(built, chapter):
    html = (built["html"] / f"{chapter}.html").read_text(encoding="utf-8")
    images = re.findall(r"<img[^>]+src=\"([^\"]+)\"", html)
    pngs = [src for src in images if src.endswith(".png") or src.startswith("data:image/png")]
    assert pngs, f"{chapter} shows no figure"
    for src in pngs:
        if not src.startswith("data:"):
            assert (built["html"] / src).is_file(), f"{chapter} points to a missing image {src}"
    for marker in ("Traceback (most recent call last)", "output error", "Error</span>: ", "ansi-red-fg\">---"):
        assert marker not in html, f"{chapter} shows an error output ({marker!r})"


@pytest.mark.parametrize("chapter", [c for c in _chapters() if c != "intro"])
def test_chapters_have_a_widget_and_its_static_figure(built, chapter):
    """Every chapter has a widget panel; the static HTML cannot run it, so it must also show plain figures."""
    html = (built["html"] / f"{chapter}.html").read_text(encoding="utf-8")
    assert "application/vnd.jupyter.widget-view+json" in html, f"{chapter} has no ipywidgets widget"
    assert len(re.findall(r"<img[^>]+\.png", html)) >= 2, f"{chapter} shows fewer than two static figures"


def test_movie_plays_in_static_html(built):
    html = (built["html"] / "02_simulated_world.html").read_text(encoding="utf-8")
    # to_jshtml embeds the frames as base64 images and a JavaScript player
    assert 'class="animation"' in html and "new Animation" in html
    frames = re.search(r"frames\[(\d+)\] = \"data:image/png;base64", html)
    assert frames is not None
    assert html.count("data:image/png;base64") >= 5
