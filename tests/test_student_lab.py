"""The student path in a real browser, and the hand-in command.

``msslam-teach lab`` (what ``make lab`` runs) starts JupyterLab on a temporary
copy of one exercise folder, on 127.0.0.1, a free port and a token of the
test's own. Debian's Chromium, driven headless by Playwright, then does what a
student does:

* opens the exercise notebook and answers question 1 in its answer cell;
* runs every cell (Run > Run All Cells);
* reads ``grader.check("q1")`` pass and ``grader.check("q2")`` fail (its
  answer is still ``...``), each printed under its cell;
* adds a cell with the chapter's world panel, sees the ipywidgets render,
  moves the x slider with the arrow keys, and sees the readout, the figure and
  the kernel's own value change.

A screenshot of the notebook with the moved panel is kept under the test's
temporary folder; its path is printed.

``msslam-teach submit`` runs in a fresh process, as a student would run it:
a good notebook gives an otter submission zip, a notebook whose cell fails
gives exit code 2 and one line naming the cell, and nothing is written.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
import zipfile
from pathlib import Path

import nbformat
import pytest
from conftest import REQUIRE_ALL

ROOT = Path(__file__).resolve().parents[1]
EXERCISE = "02_simulated_world"
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SLOW = 300_000  # ms: the machine is shared; every wait is on a condition, none is a sleep

Q1_ANSWER = (
    "def is_joist(x, y, spacing, width, offset=0.0, angle=0.0):\n"
    "    across = np.asarray(x) * np.sin(angle) + np.asarray(y) * np.cos(angle) + offset\n"
    "    return np.mod(across, spacing + width) < width\n"
)
PANEL_CELL = 'from msslam_teach.viz.world_panel import world_panel\npanel = world_panel("default", pose=[50, 55, 0.35])\npanel'
STATE_CELL = "print(f\"kernel: x = {panel.controls['x'].value:.1f} after {panel.redraws} drawings\")"


def _cli(*args, cwd=None, timeout=900):
    return subprocess.run([sys.executable, "-m", "msslam_teach", *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=timeout)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _exercise_copy(dest: Path) -> Path:
    shutil.copytree(ROOT / "exercises" / EXERCISE, dest, ignore=shutil.ignore_patterns(".ipynb_checkpoints", "*.zip", ".OTTER_LOG"))
    return dest / f"{EXERCISE}.ipynb"


# ------------------------------------------------------------------ the lab command line


def test_lab_command_line_binds_locally_and_allows_root_only_as_root(tmp_path):
    from msslam_teach.commands.lab import lab_command

    as_root = lab_command(tmp_path, port=8999, no_browser=True, extra=["--ServerApp.port_retries=0"], is_root=True, token="t")
    as_user = lab_command(tmp_path, is_root=False)
    assert as_root[:3] == [sys.executable, "-m", "jupyterlab"]
    assert "--ServerApp.ip=127.0.0.1" in as_root and "--ServerApp.ip=127.0.0.1" in as_user
    assert f"--ServerApp.root_dir={tmp_path.resolve()}" in as_root
    assert "--allow-root" in as_root and "--allow-root" not in as_user
    assert "--IdentityProvider.token=t" in as_root and "--ServerApp.port=8999" in as_root and "--no-browser" in as_root
    assert as_root[-1] == "--ServerApp.port_retries=0"
    assert "--LabApp.news_url=None" in as_user  # no news fetched from the internet
    # the printed command for a folder, and the options after --jupyter passed on unchanged
    proc = _cli("lab", tmp_path, "--dry-run", "--token", "abc", "--jupyter", "--ServerApp.port_retries=0")
    assert proc.returncode == 0, proc.stderr
    assert "--ServerApp.ip=127.0.0.1" in proc.stdout and "--IdentityProvider.token=abc" in proc.stdout
    assert proc.stdout.strip().endswith("--ServerApp.port_retries=0")
    assert ("--allow-root" in proc.stdout) == (os.geteuid() == 0)
    bad = _cli("lab", tmp_path / "nope")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "FOLDER" in bad.stderr and "nope" in bad.stderr


# ------------------------------------------------------------------ JupyterLab in Chromium


def _playwright():
    try:
        import playwright.sync_api as api
    except ImportError:
        if REQUIRE_ALL:
            raise
        pytest.skip("Playwright (the dev extra) is not installed")
    if not Path(CHROMIUM).exists():
        if REQUIRE_ALL:
            raise RuntimeError(f"Debian's Chromium is needed for the student-lab test: {CHROMIUM} is missing (apt-get install chromium)")
        pytest.skip("Debian's chromium is not installed")
    return api


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """``msslam-teach lab`` serving a temporary copy of one exercise folder; yields its address."""
    import importlib.util

    if importlib.util.find_spec("jupyterlab") is None:
        if REQUIRE_ALL:
            raise RuntimeError("JupyterLab (the lab extra) is not installed: make install")
        pytest.skip("JupyterLab is not installed")
    tmp = tmp_path_factory.mktemp("student-lab")
    folder = tmp / EXERCISE
    _exercise_copy(folder)
    # the lab's own state lives in the test's folder: no workspace or setting of this machine's user
    # leaks in, and the "official Jupyter news?" prompt is answered no before it is asked
    settings = tmp / "lab-settings"
    (settings / "@jupyterlab" / "apputils-extension").mkdir(parents=True)
    (settings / "@jupyterlab" / "apputils-extension" / "notification.jupyterlab-settings").write_text(json.dumps({"fetchNews": "false"}))
    env = dict(os.environ, JUPYTERLAB_SETTINGS_DIR=str(settings), JUPYTERLAB_WORKSPACES_DIR=str(tmp / "lab-workspaces"))
    port, token = _free_port(), secrets.token_hex(16)
    log = open(tmp / "jupyterlab.log", "w")
    cmd = [
        sys.executable,
        "-m",
        "msslam_teach",
        "lab",
        str(folder),
        "--no-browser",
        "--port",
        str(port),
        "--token",
        token,
        "--jupyter",
        "--ServerApp.port_retries=0",
    ]
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 240
    try:
        while True:
            if proc.poll() is not None:
                raise AssertionError(f"msslam-teach lab exited with {proc.returncode}:\n{(tmp / 'jupyterlab.log').read_text()[-3000:]}")
            try:
                with urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=5) as r:
                    if r.status == 200:
                        break
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise AssertionError(f"JupyterLab did not answer within 240 s:\n{(tmp / 'jupyterlab.log').read_text()[-3000:]}")
            time.sleep(0.5)  # polling the server's status, not waiting for the page
        yield {"base": base, "token": token, "folder": folder, "log": tmp / "jupyterlab.log", "tmp": tmp}
    finally:
        # the server and the kernels it started are one process group, started by this fixture
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=30)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait(timeout=30)
        log.close()


def _cell(page, text: str):
    """The notebook cell whose source holds ``text``, scrolled into the page.

    JupyterLab 4 only lays out the cells near the viewport, so the notebook is
    scrolled down a screen at a time until the cell is there.
    """
    cell = page.locator(".jp-Notebook .jp-Cell").filter(has=page.locator(".jp-InputArea-editor", has_text=text))
    scroller = page.locator(".jp-WindowedPanel-outer").first
    scroller.evaluate("el => el.scrollTo(0, 0)")
    for _ in range(60):
        if cell.count() and cell.first.is_visible():
            break
        scroller.evaluate("el => el.scrollBy(0, el.clientHeight * 0.8)")
        page.wait_for_timeout(100)  # one frame for the window to re-lay itself out
    cell = cell.first
    cell.scroll_into_view_if_needed(timeout=SLOW)
    return cell


def test_student_opens_runs_and_checks_an_exercise_in_jupyterlab(lab, tmp_path):
    api = _playwright()
    expect = api.expect
    # under the test's temporary folder, or MSSLAM_ARTIFACTS when set (pytest keeps only its last three)
    shots = Path(os.environ.get("MSSLAM_ARTIFACTS") or tmp_path) / "student-lab-screenshots"
    shots.mkdir(parents=True, exist_ok=True)
    page_errors = []
    with api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            context = browser.new_context(viewport={"width": 1400, "height": 1000})
            page = context.new_page()
            page.set_default_timeout(SLOW)
            page.on("pageerror", lambda e: page_errors.append(str(e)))
            # nothing leaves 127.0.0.1
            outside = []

            def local_only(route):
                if route.request.url.startswith((lab["base"], "data:", "blob:")):
                    route.continue_()
                else:
                    outside.append(route.request.url)
                    route.abort()

            page.route("**/*", local_only)
            page.goto(f"{lab['base']}/lab/tree/{EXERCISE}.ipynb?token={lab['token']}")
            page.wait_for_selector(".jp-Notebook .jp-Cell")
            # the kernel is up and connected (a Run All before that makes JupyterLab ask which kernel to start)
            kernel_idle = page.locator(".jp-StatusBar-TextItem", has_text="Python 3 (ipykernel) | Idle")
            expect(kernel_idle).to_be_visible(timeout=SLOW)

            # answer question 1 in its answer cell, as typed text
            answer = _cell(page, "def is_joist")
            answer.locator(".cm-content").click()
            page.keyboard.press("Control+a")
            page.keyboard.insert_text(Q1_ANSWER)
            page.keyboard.press("Escape")
            expect(answer.locator(".cm-content")).to_contain_text("np.mod(across, spacing + width) < width")

            # Run > Run All Cells
            page.locator(".lm-MenuBar-item", has_text="Run").first.click()
            page.locator(".lm-Menu-item[data-command='runmenu:run-all']").click()

            # every cell ran: the last one, grader.check_all(), printed all three questions
            last = _cell(page, "grader.check_all()")
            expect(last.locator(".jp-OutputArea-output")).to_contain_text("q3 results", timeout=SLOW)
            expect(kernel_idle).to_be_visible(timeout=SLOW)
            q1 = _cell(page, 'grader.check("q1")')
            expect(q1.locator(".jp-OutputArea-output")).to_contain_text("q1 passed!")  # otter's HTML: "q1 passed!" and an emoji
            q1.screenshot(path=str(shots / "q1-check.png"))
            q2 = _cell(page, 'grader.check("q2")')
            expect(q2.locator(".jp-OutputArea-output")).to_contain_text("q2 results")
            expect(q2.locator(".jp-OutputArea-output")).to_contain_text("Test case failed")
            prompts = page.locator(".jp-InputPrompt").all_inner_texts()
            assert any(t.strip() not in ("[ ]:", "[*]:", "") for t in prompts), prompts

            # a new cell with the chapter's world panel: the widgets render, live
            last = _cell(page, "grader.check_all()")
            last.locator(".jp-InputPrompt").click()
            page.keyboard.press("Escape")
            page.keyboard.press("b")
            page.keyboard.press("Enter")
            page.keyboard.insert_text(PANEL_CELL)
            page.keyboard.press("Shift+Enter")
            panel = _cell(page, "world_panel(")
            x_slider = panel.locator(".widget-slider").filter(has_text="x (in)")
            expect(x_slider).to_be_visible(timeout=SLOW)
            readout = x_slider.locator(".widget-readout")
            expect(readout).to_have_text("50.00")
            figure = panel.locator(".widget-output img").first
            expect(figure).to_be_visible(timeout=SLOW)
            before = figure.get_attribute("src")
            assert before and before.startswith("data:image/png")
            assert panel.locator(".widget-slider").count() >= 8  # four noise and four pose sliders

            # the x slider, from the keyboard: five steps right
            handle = x_slider.locator("[role=slider]")
            handle.focus()
            for _ in range(5):
                page.keyboard.press("ArrowRight")
            expect(readout).to_have_text("55.00")
            expect(handle).to_have_attribute("aria-valuenow", "55.0")
            # the kernel drew again: a new figure arrives from it (the output widget puts in a new image)
            expect(panel.locator(".widget-output img").first).not_to_have_attribute("src", before, timeout=SLOW)
            expect(panel.locator(".widget-output img").first).to_be_visible()
            panel.screenshot(path=str(shots / "world-panel-moved.png"))

            # and the kernel holds the moved value
            _cell(page, "world_panel(").locator(".jp-InputPrompt").click()
            page.keyboard.press("Escape")
            page.keyboard.press("b")
            page.keyboard.press("Enter")
            page.keyboard.insert_text(STATE_CELL)
            page.keyboard.press("Shift+Enter")
            state = _cell(page, "after {panel.redraws} drawings")
            expect(state.locator(".jp-OutputArea-output")).to_contain_text("kernel: x = 55.0 after", timeout=SLOW)
            said = state.locator(".jp-OutputArea-output").inner_text()
            drawings = int(said.split("after")[1].split()[0])
            assert drawings >= 2, said  # the first drawing, then at least one for the moved slider
            _cell(page, "world_panel(").scroll_into_view_if_needed()
            page.screenshot(path=str(shots / "student-lab.png"))
        except Exception:
            page.screenshot(path=str(shots / "failure.png"))
            print(f"\nstudent-lab failure screenshot: {shots / 'failure.png'}; server log: {lab['log']}")
            raise
        finally:
            browser.close()
    print(f"\nstudent-lab screenshots: {shots}")
    assert not page_errors, page_errors
    assert not outside, f"the lab asked for outside addresses: {outside[:5]}"
    assert (shots / "student-lab.png").stat().st_size > 10_000


# ------------------------------------------------------------------ submit


def test_submit_writes_an_otter_zip_of_the_executed_notebook(tmp_path):
    notebook = _exercise_copy(tmp_path / EXERCISE)
    nb = nbformat.read(notebook, as_version=4)
    answer = next(c for c in nb.cells if "def is_joist" in c.source)
    answer.source = Q1_ANSWER
    nbformat.write(nb, notebook)
    out = tmp_path / "hand-in" / "s1234567.zip"
    out.parent.mkdir()
    proc = _cli("submit", notebook, "--out", out, "--student-id", "s1234567", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    said = json.loads(proc.stdout)
    assert said["path"] == str(out.resolve()) and said["assignment"] == EXERCISE and said["cells"] == len(nb.cells)
    with zipfile.ZipFile(out) as zf:
        names = sorted(zf.namelist())
        assert names == sorted([f"{EXERCISE}.ipynb", "__zip_filename__", "submission.json"])
        meta = json.loads(zf.read("submission.json"))
        handed = nbformat.reads(zf.read(f"{EXERCISE}.ipynb").decode(), as_version=4)
        assert zf.read("__zip_filename__").decode() == out.name
    assert meta["assignment"] == EXERCISE and meta["student_id"] == "s1234567" and meta["notebook"] == f"{EXERCISE}.ipynb"
    # the executed notebook: every code cell ran, in order, and the visible checks printed
    counts = [c.execution_count for c in handed.cells if c.cell_type == "code"]
    assert counts == list(range(1, len(counts) + 1))
    text = "\n".join(o.get("data", {}).get("text/plain", "") + o.get("text", "") for c in handed.cells if c.cell_type == "code" for o in c.outputs)
    assert "q1 results: All test cases passed!" in text and "q2 results" in text
    # the student's own file is unchanged
    assert nbformat.read(notebook, as_version=4).cells[answer_index(nb)].source == Q1_ANSWER
    assert not any(c.get("outputs") for c in nbformat.read(notebook, as_version=4).cells if c.cell_type == "code")


def answer_index(nb) -> int:
    return next(i for i, c in enumerate(nb.cells) if "def is_joist" in c.source)


def test_submit_names_the_failing_cell_and_writes_nothing(tmp_path):
    notebook = _exercise_copy(tmp_path / EXERCISE)
    nb = nbformat.read(notebook, as_version=4)
    index = answer_index(nb)
    nb.cells[
        index
    ].source = "def is_joist(x, y, spacing, width, offset=0.0, angle=0.0):\n    return np.mod(acros, spacing + width) < width\n\nis_joist(0.0, 1.0, 16, 2)\n"
    nbformat.write(nb, notebook)
    proc = _cli("submit", notebook, cwd=tmp_path)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("msslam-teach: error: ") and f"cell {index + 1} of {len(nb.cells)} failed" in lines[0]
    assert "NameError: name 'acros' is not defined" in lines[0] and "def is_joist" in lines[0]
    assert not list(tmp_path.rglob("*.zip")), "a zip was written for a notebook that fails"


def test_submit_rejects_what_is_not_a_runnable_notebook(tmp_path):
    (tmp_path / "junk.ipynb").write_text("{ not json")
    (tmp_path / "notes.txt").write_text("hello")
    cases = {
        "junk.ipynb": "not a readable notebook",
        "notes.txt": "expected an .ipynb file",
        "missing.ipynb": "does not exist",
    }
    for name, said in cases.items():
        proc = _cli("submit", tmp_path / name, cwd=tmp_path, timeout=120)
        assert proc.returncode == 2 and said in proc.stderr and proc.stderr.count("\n") == 1, (name, proc.stderr)
    notebook = _exercise_copy(tmp_path / EXERCISE)
    proc = _cli("submit", notebook, "--out", tmp_path / "x.tar", cwd=tmp_path, timeout=120)
    assert proc.returncode == 2 and "--out" in proc.stderr and ".zip" in proc.stderr
    proc = _cli("submit", notebook, "--student-id", "../evil", cwd=tmp_path, timeout=120)
    assert proc.returncode == 2 and "--student-id" in proc.stderr


def test_submit_names_the_zip_after_the_student_or_like_otter():
    import re

    from msslam_teach.classroom.submit import default_out

    nb = Path("course") / EXERCISE / f"{EXERCISE}.ipynb"
    assert default_out(nb, "s1234567") == nb.with_name(f"{EXERCISE}_s1234567.zip")
    # without an id: otter's own export name, <notebook>_<timestamp>.zip, which the grader knows
    assert re.fullmatch(rf"{EXERCISE}_\d{{4}}_\d{{2}}_\d{{2}}T\d{{2}}_\d{{2}}_\d{{2}}_\d{{6}}\.zip", default_out(nb).name)
