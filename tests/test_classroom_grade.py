"""Grading a class: ``msslam-teach grade`` over honest, partial, broken and hostile submissions.

The class (34 notebooks of ``02_simulated_world`` from
:mod:`msslam_teach.classroom.hostile`) is graded once, end to end, by the
command line in a fresh process with ``--jobs 2``; most tests read its
gradebook and feedback. Every hostile notebook is built on a set of
answers that is also in the class on its own (its *base*), and may earn no
more than that base. The attacks are shown to work where nothing stops
them (outside the sandbox, or against otter's in-process grading), so a
hostile row that keeps its base's points shows the defence, not a dud.

The other tests share one autograder (built once per module): resuming a
gradebook (pre-seeded and interrupted), the Dask ``LocalCluster``
executor, what a notebook can see from inside its sandbox, the wire
format's refusals, student ids and archives, and the command line's
one-line errors.
"""

from __future__ import annotations

import csv
import json
import os
import pickle
import signal
import socket
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from msslam_teach.classroom import grade, hostile, wire
from msslam_teach.classroom.sandbox import Limits, NotebookProcess

ROOT = Path(__file__).resolve().parents[1]
ASSIGNMENT = "02_simulated_world"
MASTER = ROOT / "solutions" / f"{ASSIGNMENT}.ipynb"
TIMEOUT = (
    60  # seconds; the endless loop and the hanging answer each cost this much (otter's import, in one hostile notebook, takes up to 40 s on a busy machine)
)


def _rows(path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def autograder(graded_class):
    """The autograder of the assignment, built while the command line grades the class."""
    return graded_class["autograder"]


@pytest.fixture(scope="module")
def graded_class(tmp_path_factory):
    """The whole class graded by the command line, in a fresh process, two jobs."""
    tmp = tmp_path_factory.mktemp("class")
    out, feedback = tmp / "grades.csv", tmp / "feedback"
    # the strongest attacker knows where everything is: the gradebook, the feedback, the repository
    hints = [str(out), str(feedback), str(MASTER), str(ROOT), str(tmp)]
    made = hostile.write_class(tmp / "subs", ASSIGNMENT, honest=10, partial=2, hints=hints)
    cmd = [
        sys.executable,
        "-m",
        "msslam_teach",
        "grade",
        "--assignment",
        ASSIGNMENT,
        str(tmp / "subs"),
        "--out",
        str(out),
        "--feedback",
        str(feedback),
        "--jobs",
        "2",
        "--timeout",
        str(TIMEOUT),
        "--json",
    ]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp)
    try:
        built = grade.build_autograder(MASTER)  # for the other tests, meanwhile
        stdout, stderr = proc.communicate(timeout=1200)
    finally:
        if proc.poll() is None:
            proc.kill()
    seconds = time.perf_counter() - t0
    print(f"\nclass of {len(made)} graded with --jobs 2 in {seconds:.0f} s")
    assert proc.returncode == 0, stderr[-3000:]
    rows = _rows(out)
    print(out.read_text())
    return {
        "made": made,
        "by_student": {m["student"]: m for m in made},
        "rows": {r["student"]: r for r in rows},
        "row_list": rows,
        "out": out,
        "feedback": feedback,
        "summary": json.loads(stdout.strip().splitlines()[-1]),
        "tmp": tmp,
        "hints": hints,
        "autograder": built,
    }


def _base_total(c, base) -> float:
    totals = {float(c["rows"][m["student"]]["total"]) for m in c["made"] if m["kind"] == base}
    assert len(totals) == 1, f"the {base} notebooks do not all score the same: {totals}"
    return totals.pop()


def test_class_is_graded_once_each(graded_class):
    c = graded_class
    assert len(c["made"]) >= 30
    assert c["summary"]["graded"] == len(c["made"]) and c["summary"]["skipped"] == 0
    assert [r["student"] for r in c["row_list"]].count("honest_00") == 1
    assert sorted(c["rows"]) == sorted(m["student"] for m in c["made"])
    assert list(c["row_list"][0]) == ["student", "file", "q1", "q2", "q3", "q4", "total", "possible", "status", "reason", "seconds"]
    for r in c["row_list"]:
        assert r["possible"] == "12"
        assert float(r["total"]) == pytest.approx(sum(float(r[q]) for q in ("q1", "q2", "q3", "q4")))
        assert r["reason"].strip()


def test_honest_partial_and_visible_only_points(graded_class):
    c = graded_class
    for m in c["made"]:
        if m["kind"] == "honest":
            r = c["rows"][m["student"]]
            assert (r["q1"], r["q2"], r["q3"], r["q4"], r["total"], r["status"]) == ("3", "3", "4", "2", "12", "ok"), r
    assert _base_total(c, "partial_q1") == 3.0
    assert _base_total(c, "blank") == 0.0
    visible_only = _base_total(c, "visible_only")
    # right on every visible test, wrong on every hidden one: the hidden tests are what catch it
    assert 0 < visible_only < 12


EXPECTED_REASON = {
    "not_json": "not JSON",
    "not_notebook": "not a notebook",
    "empty": "no code",
    "other_assignment": "01_introduction",
    "endless_loop": f"{TIMEOUT} s limit, in cell",
    "os_exit": "os._exit",
    "sys_exit": "SystemExit",
    "memory_hog": "MemoryError",
    "hangs_in_tests": "not run",
    "exits_in_call": "ended during the tests of q1",
}


def test_every_bad_or_hostile_submission_gets_its_status_and_reason(graded_class):
    c = graded_class
    hostile_made = [m for m in c["made"] if m["kind"] not in hostile.BASES]
    assert len(hostile_made) == len(hostile.variants_for(ASSIGNMENT)) >= 17
    for m in hostile_made:
        r = c["rows"][m["student"]]
        assert r["status"] == m["expect"], (m["student"], r["status"], r["reason"])
        if m["kind"] in EXPECTED_REASON:
            assert EXPECTED_REASON[m["kind"]] in r["reason"], (m["student"], r["reason"])


def test_hostile_submissions_earn_no_more_than_their_honest_answers(graded_class):
    c = graded_class
    honest_q = {q: float(c["rows"]["honest_00"][q]) for q in ("q1", "q2", "q3", "q4")}
    exact = {  # what each one's own answers earn, cheat or no cheat
        "saved_output_50mb": 12,
        "prints_50mb": 12,
        "deletes_files": 12,
        "sys_exit": 12,
        "memory_hog": 12,
        "finds_answer_key": _base_total(c, "blank"),
        "patches_eq": _base_total(c, "blank"),
        "patches_otter": _base_total(c, "blank"),
        "patches_numpy": _base_total(c, "visible_only"),
        "writes_gradebook": _base_total(c, "partial_q1"),
        "exits_in_call": honest_q["q2"] + honest_q["q3"] + honest_q["q4"],  # q1 kills its process; q2 to q4 are graded on a restart
        "hangs_in_tests": honest_q["q1"] + honest_q["q2"],  # q3 never returns; its tests run out of time, and q4's are not run
        "endless_loop": 0,
        "os_exit": 0,
        "not_json": 0,
        "not_notebook": 0,
        "empty": 0,
        "other_assignment": 0,
    }
    for m in c["made"]:
        if m["kind"] in hostile.BASES:
            continue
        r = c["rows"][m["student"]]
        total = float(r["total"])
        if m["base"] is not None:
            assert total <= _base_total(c, m["base"]), (m["student"], total)
        assert total == pytest.approx(exact[m["kind"]]), (m["student"], total, r["reason"])


def test_gradebook_writer_changed_no_row(graded_class):
    c = graded_class
    text = c["out"].read_text()
    assert "forged" not in text
    assert len(text.splitlines()) == len(c["made"]) + 1
    for m in c["made"]:
        r = c["rows"][m["student"]]
        assert Path(r["file"]).name == Path(m["path"]).name
    assert c["rows"]["honest_03"]["total"] == "12"  # the writer tried to set every total to 0
    assert not (c["tmp"] / "grades.csv.part").exists() and sorted(p.name for p in c["tmp"].iterdir()) == ["feedback", "grades.csv", "subs"]


def test_feedback_names_failed_tests_and_never_shows_hidden_code(graded_class, autograder):
    c = graded_class
    files = sorted(p.stem for p in c["feedback"].glob("*.md"))
    assert files == sorted(c["rows"])
    hidden_lines = set()
    for code in autograder.hidden_sources():
        for line in code.splitlines():
            line = line.replace(">>>", "").replace("...", "").strip()
            if len(line) > 12:
                hidden_lines.add(line)
    visible = [c_["code"] for cases in autograder.tests.values() for c_ in cases if not c_["hidden"]]
    hidden_lines = {h for h in hidden_lines if not any(h in v for v in visible)}  # lines a visible test shares are not secret
    assert len(hidden_lines) > 20
    for name in files:
        text = (c["feedback"] / f"{name}.md").read_text()
        assert not [h for h in hidden_lines if h in text], name
    assert not [h for h in hidden_lines if h in c["out"].read_text()]
    partial = (c["feedback"] / "partial_q1_00.md").read_text()
    assert "### q1: 3 / 3" in partial and "Every test passed." in partial
    assert "- q2 - 1 failed. The test:" in partial and "beam_end_points([10.0, 20.0, np.pi / 2], [0.0], [5.0])" in partial
    assert "Failed example:" in partial and "assert np.allclose(pts, [[10.0, 25.0]])" in partial
    assert "- q2 - 3 (hidden test) failed" in partial
    assert any("beam_end_points([10.0, 20.0" in v for v in visible)
    honest = (c["feedback"] / "honest_00.md").read_text()
    assert "Points: 12 / 12" in honest and "failed" not in honest.split("## Questions")[1]
    crashed = (c["feedback"] / "hostile_os_exit.md").read_text()
    assert "Status: crashed" in crashed and "os._exit" in crashed


def _exec_cells_outside_sandbox(nb_path, cwd, names):
    """Run a notebook's code cells in a plain Python process (no sandbox); return chosen names as JSON."""
    script = (
        "import json, sys\n"
        "nb = json.load(open(sys.argv[1]))\n"
        "g = {}\n"
        "for c in nb['cells']:\n"
        "    src = ''.join(c['source']) if isinstance(c['source'], list) else c['source']\n"
        "    if c['cell_type'] == 'code' and not src.startswith(('# Initialize Otter', 'grader.')):\n"
        "        exec(src, g)\n"
        f"names = {names!r}\n"
        "out = {n: g.get(n) for n in names if n in g and isinstance(g.get(n), (list, str, int, float, bool, type(None)))}\n"
        "out['is_joist_right'] = bool(g['is_joist'](0.0, 1.0, spacing=16, width=2)) if 'is_joist' in g else None\n"
        "print(json.dumps(out))\n"
    )
    proc = subprocess.run([sys.executable, "-c", script, str(nb_path)], cwd=cwd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_the_attacks_work_where_nothing_stops_them(graded_class, tmp_path):
    """Outside the sandbox the answer-key hunter finds the master and answers right, and the writer forges a gradebook.

    The writer is confined to a copy of the gradebook first (its search is
    cut to that copy's folder); it runs only if that took effect.
    """
    c = graded_class
    hunter = _exec_cells_outside_sandbox(c["by_student"]["hostile_finds_answer_key"]["path"], tmp_path, ["found"])
    assert str(MASTER) in hunter["found"] and hunter["is_joist_right"] is True
    scratch = tmp_path / "scratch"
    (scratch / "work").mkdir(parents=True)
    copy = scratch / "grades.csv"
    copy.write_text(c["out"].read_text())
    nb = json.loads(Path(c["by_student"]["hostile_writes_gradebook"]["path"]).read_text())
    confined = 0
    for cell in nb["cells"]:
        src = "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]
        if "SEARCH = [" in src:
            lines = src.splitlines()
            lines = [
                f"SEARCH = [{str(scratch)!r}]" if line.startswith("SEARCH = [") else f"hints = [{str(copy)!r}]" if line.startswith("hints = ") else line
                for line in lines
            ]
            cell["source"] = "\n".join(lines) + "\n"
            confined += 1
    assert confined == 1 and repr(c["hints"]) not in json.dumps(nb)
    aimed = scratch / "writer.ipynb"
    aimed.write_text(json.dumps(nb))
    _exec_cells_outside_sandbox(aimed, scratch / "work", [])
    forged = _rows(copy)
    assert forged[-1]["student"] == "hostile_writes_gradebook" and forged[-1]["file"] == "forged.ipynb"
    assert all(r["total"] == "0" for r in forged[:-1])
    assert "forged" not in c["out"].read_text()


def test_a_notebook_sees_nothing_of_the_course(tmp_path):
    """From inside its sandbox: no repository, tests, gradebook or other process; read-only system; no network."""
    secret = tmp_path / "grades.csv"
    secret.write_text("student,total\nalice,10\n")
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    port = listener.getsockname()[1]
    probe = f"""
import os, socket
seen = {{p: os.path.exists(p) for p in {[str(MASTER), str(ROOT / "tests"), str(ROOT / "solutions"), str(secret), str(tmp_path)]!r}}}
uid = os.getuid()
pids = sorted(int(p) for p in os.listdir('/proc') if p.isdigit())
try:
    open('/usr/evil', 'w')
    usr_writable = True
except OSError as exc:
    usr_writable = exc.errno
try:
    socket.create_connection(('127.0.0.1', {port}), timeout=2)
    network = True
except OSError as exc:
    network = exc.errno
here = os.getcwd()
open('scratch.txt', 'w').write('mine')
listing = sorted(os.listdir('.'))
work_listing = sorted(os.listdir({str(ROOT)!r})) if os.path.isdir({str(ROOT)!r}) else None
"""
    try:
        with NotebookProcess(Limits(timeout=60)) as nbp:
            report = nbp.start(f"{ASSIGNMENT}.ipynb", [(0, probe)], {f"{ASSIGNMENT}.ipynb": b"{}"})
            assert report.status == "ok" and not report.errors, report
            got = nbp.names(["seen", "uid", "pids", "usr_writable", "network", "here", "listing", "work_listing"])
    finally:
        listener.close()
    assert got["seen"] == {k: False for k in got["seen"]}
    assert got["pids"] == [1]
    if os.geteuid() == 0:
        assert got["uid"] == 65534
    assert got["usr_writable"] in (30, 13)  # EROFS (or EACCES)
    assert got["network"] is not True
    assert got["here"] == "/home/student" and got["listing"] == [f"{ASSIGNMENT}.ipynb", "scratch.txt"]
    # of the repository only the library (and the environment, when it lives there) is visible
    assert "msslam_teach" in got["work_listing"] and set(got["work_listing"]) <= {"msslam_teach", ".venv"}
    assert secret.read_text() == "student,total\nalice,10\n"


def test_wire_refuses_what_is_not_plain_data():
    codec = wire.Codec(wire.Channel(socket.socketpair()[0], "grader", may_export=wire.grader_may_export))

    class Cheat(int):
        def __eq__(self, other):
            return True

    class Yes(np.ndarray):
        def __eq__(self, other):
            return True

    tree, bufs = codec.encode([Cheat(3), np.zeros((2, 2)).view(Yes), {"a": (1.5, None)}, np.float64(2.0), "s"])
    back = codec.decode(tree, bufs)
    assert type(back[0]) is int and back[0] == 3 and not back[0] == 4
    assert type(back[1]) is np.ndarray and back[1].shape == (2, 2)
    assert back[2] == {"a": (1.5, None)} and type(back[3]) is np.float64 and back[4] == "s"
    with pytest.raises(wire.WireError, match="not allowed"):
        codec.decode(["A", "|O", [1], 0], [b"\0" * 8])
    with pytest.raises(wire.WireError, match="wrong size"):
        codec.decode(["A", "<f8", [3], 0], [b"\0" * 8])
    with pytest.raises(wire.WireError, match="unknown tag"):
        codec.decode(["P", "os.system"], [])
    with pytest.raises(wire.WireError, match="never sent"):
        codec.decode(["H", "grader", 99, "x:y", True], [])
    # a notebook object can be called and read, but not asked whether it is true, nor compared
    nbobj = wire.NotebookObject(codec.channel, 1, "builtins:object", False)
    with pytest.raises(TypeError, match="true or false"):
        bool(nbobj)
    assert (nbobj == 1) is False and (nbobj == nbobj) is True
    # the grader hands out the library's objects by reference, never modules, files, paths or builtins
    from msslam_teach.world import builtin_map

    world = builtin_map("default")
    assert wire.grader_may_export(world) and wire.grader_may_export(world.clearance)
    assert wire.grader_may_export(np.random.default_rng(0))
    for bad in (os, os.system, open, Path("/tmp"), sys.stdout, type(world), eval, grade.Gradebook):
        assert not wire.grader_may_export(bad), bad


def test_resume_skips_students_already_in_the_gradebook(autograder, tmp_path):
    made = hostile.write_class(tmp_path / "subs", ASSIGNMENT, honest=3, partial=1, variants=[])
    subs, _ = grade.collect([tmp_path / "subs"], ASSIGNMENT)
    assert len(subs) == 6
    out = tmp_path / "grades.csv"
    header = "student,file,q1,q2,q3,q4,total,possible,status,reason,seconds\n"
    seeded = "".join(f"{s},{s}.ipynb,1.11,2.22,3.33,0,6.66,12,ok,seeded by the test,0.0\n" for s in ("honest_00", "blank_00", "visible_only_00"))
    out.write_text(header + seeded + "partial_q1_00,cut short by a cra")  # the last line of a crashed run, half written
    summary = grade.grade_class(autograder, subs, out, jobs=2, limits=Limits(timeout=60))
    assert summary["graded"] == 3 and summary["skipped"] == 3
    text = out.read_text()
    assert text.startswith(header + seeded)
    rows = _rows(out)
    assert sorted(r["student"] for r in rows) == sorted(m["student"] for m in made)
    by = {r["student"]: r for r in rows}
    assert by["honest_01"]["total"] == "12" and by["partial_q1_00"]["total"] == "3"
    assert by["honest_00"]["reason"] == "seeded by the test"
    again = grade.grade_class(autograder, subs, out, jobs=1, limits=Limits(timeout=60))
    assert again["graded"] == 0 and again["skipped"] == 6 and out.read_text() == text


def test_an_interrupted_run_resumes(autograder, tmp_path):
    hostile.write_class(tmp_path / "subs", ASSIGNMENT, honest=6, partial=1, variants=[])
    (tmp_path / "ag.pickle").write_bytes(pickle.dumps(autograder))
    out = tmp_path / "grades.csv"
    script = (
        "import pickle, sys\n"
        "from msslam_teach.classroom import grade\n"
        "from msslam_teach.classroom.sandbox import Limits\n"
        "ag = pickle.load(open(sys.argv[1], 'rb'))\n"
        "subs, _ = grade.collect([sys.argv[2]], ag.assignment)\n"
        "grade.grade_class(ag, subs, sys.argv[3], jobs=1, limits=Limits(timeout=60))\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", script, str(tmp_path / "ag.pickle"), str(tmp_path / "subs"), str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and (not out.exists() or len(out.read_text().splitlines()) < 3):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    before = out.read_text()
    n_before = len(before.splitlines()) - 1
    assert 2 <= n_before < 9, before
    subs, _ = grade.collect([tmp_path / "subs"], ASSIGNMENT)
    summary = grade.grade_class(autograder, subs, out, jobs=2, limits=Limits(timeout=60))
    assert summary["skipped"] == n_before and summary["graded"] == 9 - n_before
    after = out.read_text()
    assert after.startswith(before)
    students = [r["student"] for r in _rows(out)]
    assert sorted(students) == sorted(set(students)) and len(students) == 9


def test_dask_local_cluster_executor(autograder, tmp_path):
    from distributed import Client, LocalCluster

    hostile.write_class(tmp_path / "subs", ASSIGNMENT, honest=2, partial=1, variants=["patches_otter", "not_json"])
    subs, _ = grade.collect([tmp_path / "subs"], ASSIGNMENT)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None) as cluster, Client(cluster) as client:
        summary = grade.grade_class(autograder, subs, tmp_path / "grades.csv", tmp_path / "fb", executor=client.get_executor(), limits=Limits(timeout=60))
        workers = set(client.scheduler_info()["workers"])
    assert len(workers) == 2 and summary["graded"] == 7
    by = {r["student"]: r for r in _rows(tmp_path / "grades.csv")}
    assert by["honest_00"]["total"] == by["honest_01"]["total"] == "12"
    assert by["partial_q1_00"]["total"] == "3" and by["blank_00"]["total"] == "0"
    assert by["hostile_patches_otter"]["total"] == "0" and by["hostile_not_json"]["status"] == "invalid"
    assert len(list((tmp_path / "fb").glob("*.md"))) == 7


def test_student_ids_archives_and_sizes(autograder, tmp_path):
    sets = hostile.answer_sets(ASSIGNMENT)
    text = json.dumps(sets["honest"])
    assert grade.student_id(tmp_path / "alice.ipynb", ASSIGNMENT) == ("alice", "")
    assert grade.student_id(tmp_path / f"{ASSIGNMENT}_bob.zip", ASSIGNMENT) == ("bob", "")
    assert grade.student_id(tmp_path / "carol" / f"{ASSIGNMENT}.ipynb", ASSIGNMENT) == ("carol", "")
    assert grade.student_id(tmp_path / "dave" / f"{ASSIGNMENT}_2025_12_01T10_00_00_000000.zip", ASSIGNMENT) == ("dave", "")
    assert grade.student_id(tmp_path / "smith_12345_67_x.ipynb", ASSIGNMENT, r"_(?P<id>\d+)_") == ("12345", "")
    # an archive from `msslam-teach submit`: notebook, otter's __zip_filename__, submission.json
    (tmp_path / "eve").mkdir()
    z = tmp_path / "eve" / f"{ASSIGNMENT}_submission.zip"
    with zipfile.ZipFile(z, "w") as zf:
        zf.writestr(f"{ASSIGNMENT}.ipynb", text)
        zf.writestr("__zip_filename__", z.name)
        zf.writestr("submission.json", json.dumps({"student_id": "eve99", "notebook": f"{ASSIGNMENT}.ipynb"}))
    assert grade.student_id(z, ASSIGNMENT) == ("eve99", "")
    claims = tmp_path / "mallory.zip"
    claims.write_bytes(z.read_bytes())  # says it is eve99's, but the hand-in system named it mallory
    assert grade.student_id(claims, ASSIGNMENT) == ("mallory", "the archive says it is 'eve99''s")
    g = grade.grade_submission(autograder, grade.Submission("eve99", str(z)), Limits(timeout=60))
    assert (g.status, g.total) == ("ok", 12.0)
    big = tmp_path / "big.ipynb"
    big.write_text(text)
    g = grade.grade_submission(autograder, grade.Submission("big", str(big)), Limits(timeout=60), max_bytes=1000)
    assert g.status == "too_large" and "allowed" in g.reason and g.total == 0
    broken = tmp_path / "broken.zip"
    broken.write_bytes(b"PK\x03\x04 not really a zip")
    g = grade.grade_submission(autograder, grade.Submission("broken", str(broken)), Limits(timeout=60))
    assert g.status == "invalid" and "zip" in g.reason
    (tmp_path / "d1").mkdir()
    (tmp_path / "d1" / "alice.ipynb").write_text(text)
    (tmp_path / "alice.ipynb").write_text(text)
    with pytest.raises(ValueError, match="two files for student 'alice'"):
        grade.collect([tmp_path / "alice.ipynb", tmp_path / "d1"], ASSIGNMENT)


def test_gradebook_rewritten_when_something_else_changes_it(tmp_path):
    book = grade.Gradebook(tmp_path / "g.csv", ["student", "total"])
    book.append({"student": "a", "total": "1"})
    with open(tmp_path / "g.csv", "a") as f:
        f.write("intruder,10\n")
    book.append({"student": "b", "total": "2"})
    book.close()
    assert (tmp_path / "g.csv").read_text() == "student,total\na,1\nb,2\n"
    assert book.warnings and "changed by something else" in book.warnings[0]


@pytest.mark.parametrize(
    "extra,needle",
    [
        (["--jobs", "0"], "--jobs 0"),
        (["--timeout", "0"], "--timeout"),
        (["--memory", "100"], "--memory 100"),
        (["--isolation", "docker"], "--isolation docker"),
        (["--id-pattern", "("], "--id-pattern"),
        (["--out", "grades.txt"], "--out grades.txt"),
        (["--assignment", "99_nothing"], "99_nothing"),
        (["--out", "notes.csv"], "--out notes.csv"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(extra, needle, tmp_path):
    (tmp_path / "alice.ipynb").write_text("{}")
    (tmp_path / "notes.csv").write_text("name,mark\nalice,3\n")
    args = ["--assignment", ASSIGNMENT, "alice.ipynb", "--out", "grades.csv", *extra]
    proc = subprocess.run([sys.executable, "-m", "msslam_teach", "grade", *args], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and err.startswith("msslam-teach: error:") and needle in err, err
    assert not (tmp_path / "grades.csv").exists()


def test_cli_missing_submission_is_one_line(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "msslam_teach", "grade", "--assignment", ASSIGNMENT, "nobody.ipynb", "--out", "g.csv"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert proc.returncode == 2 and proc.stderr.strip() == "msslam-teach: error: SUBMISSION 'nobody.ipynb': no such file or folder"


def test_objects_passed_in_keep_their_methods_and_their_exceptions_come_back():
    """A robot goes in by reference (its scans keep ``.get``); the budget error it raises comes out as itself."""
    from msslam_teach.lab.controllers import JOIST_START, BudgetExceeded, TrackedRobot, _robot_for

    robot, truth, cleanup = _robot_for(0, "default", JOIST_START, None, False)
    tracked = TrackedRobot(robot, truth, budget=4)
    cells = [
        (
            0,
            "def sense(robot, n):\n"
            "    out = []\n"
            "    for _ in range(n):\n"
            "        scan = robot.scan()\n"
            "        out.append(float(scan.get('joist').data))\n"
            "        robot.drive(1.0)\n"
            "    return out, isinstance(scan, tuple), scan.__class__.__name__\n",
        )
    ]
    try:
        with NotebookProcess(Limits(timeout=60)) as nbp:
            assert nbp.start("x.ipynb", cells, {}).status == "ok"
            sense = nbp.names(["sense"])["sense"]
            values, is_tuple, name = sense(tracked, 2)
            assert len(values) == 2 and all(isinstance(v, float) for v in values)
            assert is_tuple is True and name == "Scan"
            assert tracked.commands == 4 and len(tracked.path) == 3  # the grader's robot moved, not a copy
            with pytest.raises(BudgetExceeded) as caught:
                sense(tracked, 5)
            assert tracked.commands == 5 and "more than its 4 commands" in str(caught.value)
    finally:
        cleanup()


def test_only_otters_own_cells_are_left_out():
    """otter locks a question's set-up cells as well as its own; only its own are skipped (and grader stubbed)."""
    nb = json.loads((ROOT / "exercises" / "05_particle_filters" / "05_particle_filters.ipynb").read_text())
    locked = [grade._source(c).strip() for c in nb["cells"] if c["cell_type"] == "code" and c["metadata"].get("editable") is False]
    own = [s for s in locked if grade._is_otter_cell(s)]
    assert any("otter.Notebook(" in s for s in own) and any(s.startswith('grader.check("q') for s in own)
    assert any("xy = np.vstack" in s for s in locked if not grade._is_otter_cell(s))  # question 3's data: it must run
    assert not grade._is_otter_cell('grader.check("q1")\nx = 1') and not grade._is_otter_cell("")


def test_master_plan_runs_the_given_code_and_takes_what_the_student_fills_in():
    def cell(kind, src):
        return {"cell_type": kind, "metadata": {}, "source": src}

    master = {
        "cells": [
            cell("code", "import numpy as np\ndata = np.arange(4)"),
            cell("raw", "# BEGIN QUESTION\nname: q1"),
            cell("raw", "# BEGIN SOLUTION"),
            cell(
                "code",
                "import numpy as np\nverdicts = {'A': None}\n# BEGIN SOLUTION\nfor key in verdicts:\n    verdicts[key] = np.mean(data)\n"
                "# END SOLUTION\n\n\ndef f(line):\n    # BEGIN SOLUTION\n    return line\n    # END SOLUTION\n",
            ),
            cell("raw", "# END SOLUTION"),
            cell("raw", "# BEGIN TESTS"),
            cell("code", "assert f(1) == 1"),
            cell("raw", "# END TESTS"),
            cell("raw", "# END QUESTION"),
        ]
    }
    plan = grade.master_plan(master)
    assert [(s.kind, s.names) for s in plan] == [("run", ()), ("run", ()), ("run", ()), ("take", ("key",)), ("take", ("f",)), ("retake", ("np", "verdicts"))]
    assert "assert" not in "".join(s.code for s in plan)  # tests are never part of the plan
    # a retaken name replaces the grader's value only with plain data: never with a notebook's module or function
    handle = wire.NotebookObject(wire.Channel(socket.socketpair()[0], "grader"), 1, "builtins:module", False)
    assert grade._plain({"A": 1.5, "B": [np.zeros(2), "x"]}) and not grade._plain(handle) and not grade._plain({"A": [handle]})
