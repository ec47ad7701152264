import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

# CI sets MSSLAM_REQUIRE_ALL=1: a test that needs an external tool must fail, not skip.
REQUIRE_ALL = os.environ.get("MSSLAM_REQUIRE_ALL") == "1"


def _our_threads():
    # tqdm keeps one monitor thread per process by design; every other thread must be gone
    return {t for t in threading.enumerate() if t.name != "tqdm_monitor"}


@pytest.fixture
def no_leftover_threads():
    """Fail a test that leaves a thread running (virtual robots, serial links)."""
    before = _our_threads()
    yield
    assert _our_threads() == before


ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def built_book(tmp_path_factory):
    """The whole book, built once per test session (shared by the build and browser tests).

    It is built from a copy of ``book/`` in a temporary directory, with the
    rest of the repository linked next to it (chapters ``literalinclude``
    files from ``../firmware``), so it never collides with ``make book``.
    The build executes every chapter (``execute_notebooks: force``).
    """
    tmp = tmp_path_factory.mktemp("book")
    src = tmp / "book"
    shutil.copytree(ROOT / "book", src, ignore=shutil.ignore_patterns("_build", "_vendor", ".ipynb_checkpoints", ".jupyter_cache"))
    for entry in ROOT.iterdir():
        if entry.name not in ("book", ".git", ".venv") and not entry.name.startswith("."):
            (tmp / entry.name).symlink_to(entry, target_is_directory=entry.is_dir())
    start = time.perf_counter()
    proc = subprocess.run(
        [str(Path(sys.executable).with_name("jupyter-book")), "build", str(src), "-W", "-n", "--keep-going"],
        capture_output=True,
        text=True,
        cwd=tmp,
    )
    seconds = time.perf_counter() - start
    print(f"\nbook build: {seconds:.1f} s")
    html = src / "_build" / "html"
    if html.is_dir():
        (html / "_report").mkdir(exist_ok=True)
        (html / "_report" / "build.txt").write_text(f"book build: {seconds:.1f} s\nreturn code: {proc.returncode}\n")
    return {"proc": proc, "html": html, "src": src, "seconds": seconds, "log": proc.stdout + proc.stderr}


# Book tests share one build: they run on one xdist worker together. Every other test
# file runs whole on one worker (`make test` runs two: `-n 2 --dist loadgroup`), so
# tests that share a build folder or a port never run at the same time.
BOOK_FILES = {"test_book.py", "test_book_browser.py", "test_classroom_release.py"}


# Test tiers (markers registered in pyproject.toml). `make test-fast` runs what carries none of
# them, `make test` (CI) runs everything. A test may carry its marker itself; otherwise its
# file's tier applies, or SLOW_TESTS names it. A test that takes more than about 3 s on a quiet
# 2-core machine is slow.
TIERS = {
    "test_book.py": "slow",  # builds the whole book
    "test_classroom_release.py": "slow",  # needs the built book
    "test_grading.py": "slow",  # executes every exercise notebook through otter
    "test_learning_accuracy.py": "slow",  # trains the joist networks
    "test_development_record.py": "slow",  # reruns a FastSLAM development seed
    "test_slam_training.py": "slow",  # FastSLAM runs that train the joist map
    "test_twins_pf_joist.py": "slow",  # draws whole particle-filter and network twins
    "test_magnetic_sensor.py": "slow",  # FastSLAM runs with the learned field, the CLI, the twin
    "test_firmware.py": "tool",  # avr-gcc, simavr
    "test_classroom_grade.py": "tool",  # the sandbox's Linux namespaces; a class of submissions
    "test_book_browser.py": "browser",
    "test_student_lab.py": "browser",  # JupyterLab in Chromium
}
SLOW_TESTS = {
    "test_protocol.py::test_bounded_fuzz_run_finds_no_failure",
    "test_grid.py::test_three_d_grid_localizes_with_compass",
    "test_twins_grid_lab.py::test_in_place_redraw_matches_a_fresh_figure",
}
TIER_MARKERS = ("slow", "tool", "browser")


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    for item in items:
        name = item.path.name
        group = "book" if name in BOOK_FILES else name
        item.add_marker(pytest.mark.xdist_group(group))
        if any(item.get_closest_marker(m) for m in TIER_MARKERS):
            continue
        tier = TIERS.get(name) or ("slow" if f"{name}::{item.originalname}" in SLOW_TESTS else None)
        if tier:
            item.add_marker(getattr(pytest.mark, tier))
