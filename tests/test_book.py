"""The book builds offline with zero warnings, and every chapter executes.

The whole book is built once (module fixture) from a copy of ``book/`` in a
temporary directory (the rest of the repository linked next to it, for
``literalinclude``), so the test never collides with ``make book``; the build
executes every chapter (``execute_notebooks: force``), so a chapter that
raises fails here.
"""

from __future__ import annotations

import re
import sys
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
def built(built_book):
    return built_book


def _chapters() -> list[str]:
    return _toc_files(yaml.safe_load((BOOK / "_toc.yml").read_text()))


def test_build_succeeds_without_warnings(built):
    proc = built["proc"]
    log = built["log"]
    assert proc.returncode == 0, log[-4000:]
    # A kernel client's ZMQ stream may get a message after it closed (a known race in
    # Jupyter's messaging: tornado logs "Uncaught exception in ZMQStream callback"); it
    # says nothing of the book, whose pages the tests below check for error outputs.
    zmq_race = "ERROR:tornado.general:Uncaught exception in ZMQStream callback"
    warnings = [
        line for line in log.splitlines() if re.search(r"\bWARNING\b|\bERROR\b", line) and not line.startswith("[IPKernelApp]") and line.strip() != zmq_race
    ]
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


@pytest.mark.parametrize("chapter", [c for c in _chapters() if re.match(r"(\d\d[a-z]?|a\d)_", c) and c != "10_teachers_guide"])
def test_executed_chapters_show_figures_and_no_errors(built, chapter):
    html = (built["html"] / f"{chapter}.html").read_text(encoding="utf-8")
    images = re.findall(r"<img[^>]+src=\"([^\"]+)\"", html)
    pngs = [src for src in images if src.endswith(".png") or src.startswith("data:image/png")]
    assert pngs, f"{chapter} shows no figure"
    for src in pngs:
        if not src.startswith("data:"):
            assert (built["html"] / src).is_file(), f"{chapter} points to a missing image {src}"
    for marker in ("Traceback (most recent call last)", "output error", "Error</span>: ", 'ansi-red-fg">---'):
        assert marker not in html, f"{chapter} shows an error output ({marker!r})"


@pytest.mark.parametrize("chapter", [c for c in _chapters() if re.match(r"(\d\d[a-z]?|a\d)_", c) and c != "10_teachers_guide"])
def test_chapters_have_twins_and_no_bare_widgets(built, chapter):
    """Every chapter's widget panels reach the page as kernel-free twins, none as a bare widget."""
    html = (built["html"] / f"{chapter}.html").read_text(encoding="utf-8")
    twins = html.count("data-twin>")
    assert twins >= 1, f"{chapter} has no kernel-free twin"
    # a widget displayed without panel(...) would reach the page as a widget view the page cannot run
    assert "application/vnd.jupyter.widget-view+json" not in html, f"{chapter} shows a live widget with no twin"
    source = (BOOK / f"{chapter}.md").read_text(encoding="utf-8")
    calls = len(re.findall(r"^\s*(?:\w+\s*=\s*)?panel\(", source, flags=re.M))
    assert calls >= 1 and twins >= calls, f"{chapter}: {calls} panel() calls, {twins} twins"


def test_no_page_loads_from_a_cdn(built):
    for page in sorted(built["html"].glob("*.html")):
        html = page.read_text(encoding="utf-8")
        for tag in re.findall(r"<(?:script|link|img)\b[^>]*>", html):
            assert not re.search(r"(?:src|href)=\"(?:https?:)?//", tag), f"{page.name} loads {tag}"


def test_mathjax_is_served_by_the_site(built):
    mj = built["html"] / "_static" / "offline" / "mathjax"
    assert (mj / "tex-mml-chtml.js").stat().st_size > 500_000
    assert len(list((mj / "output" / "chtml" / "fonts" / "woff-v2").glob("*.woff"))) >= 20
    html = (built["html"] / "03_bayes_filters.html").read_text(encoding="utf-8")
    assert 'src="_static/offline/mathjax/tex-mml-chtml.js' in html
    # the vendored folder is not scanned into every page (one MathJax script, not seventy)
    assert html.count("offline/mathjax/") == 1


@pytest.mark.parametrize("chapter", _chapters())
def test_no_page_shows_an_error_output(built, chapter):
    html = (built["html"] / f"{chapter}.html").read_text(encoding="utf-8")
    for marker in ("Traceback (most recent call last)", "output error", "Error</span>: ", 'ansi-red-fg">---'):
        assert marker not in html, f"{chapter} shows an error output ({marker!r})"
