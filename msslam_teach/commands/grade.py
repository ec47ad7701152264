"""``msslam-teach grade``: grade a class's submissions of one assignment into a gradebook CSV.

Example::

    msslam-teach grade --assignment 02_simulated_world submissions/ --out grades.csv --feedback feedback/ --jobs 2

Each SUBMISSION is a notebook (``<student>.ipynb``), an archive written by
``msslam-teach submit`` or otter's export (``<student>.zip``), or a folder
of them. The autograder is built from ``solutions/<assignment>.ipynb`` with
otter assign, once. Every notebook runs in a sandbox of its own (no access
to the tests, the answer key or the gradebook; time and memory limits) and
the tests run in the grader against its answers; see
:mod:`msslam_teach.classroom.grade` for how, and for the rules that turn
file names into student ids. Rows are appended as students are graded, so
running the same command again after an interruption grades only the rest.
"""

from __future__ import annotations

import os

from msslam_teach.commands._common import add_json, emit

NAME = "grade"
HELP = "grade a class's notebooks (or submit/otter zips) of one assignment into a gradebook CSV, with feedback"


def add_arguments(p):
    p.add_argument("submissions", nargs="+", metavar="SUBMISSION", help="student notebooks (.ipynb), hand-in archives (.zip), or folders of them")
    p.add_argument("--assignment", required=True, help="the exercise set, e.g. 02_simulated_world (its master is solutions/<assignment>.ipynb)")
    p.add_argument("--out", required=True, metavar="CSV", help="the gradebook: created, or appended to (students already in it are skipped)")
    p.add_argument("--feedback", metavar="DIR", default=None, help="write <student>.md there: points, failed tests (visible messages only), cell errors")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="notebooks graded at once (default: one per core)")
    p.add_argument("--timeout", type=float, default=120.0, metavar="S", help="seconds a notebook may run, and again for its tests (default 120)")
    p.add_argument("--memory", type=int, default=2048, metavar="MB", help="memory limit of a notebook's process (default 2048)")
    p.add_argument("--disk", type=int, default=256, metavar="MB", help="size of a notebook's scratch file system (default 256)")
    p.add_argument("--max-size", type=float, default=100.0, metavar="MB", help="larger submission files get status too_large (default 100)")
    p.add_argument(
        "--isolation", default="namespace", help="namespace (default: the notebook sees no file of the course) or process (for systems without namespaces)"
    )
    p.add_argument("--master", default=None, metavar="IPYNB", help="the master notebook (default solutions/<assignment>.ipynb)")
    p.add_argument(
        "--id-pattern", default=None, metavar="REGEX", help="take the student id from the file name with this regular expression (group 'id' or group 1)"
    )
    p.add_argument(
        "--dask", default=None, metavar="SCHEDULER", help="grade on a Dask cluster: a scheduler address, or 'local' for a LocalCluster of --jobs processes"
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument("--progress", dest="progress", action="store_true", default=None, help="show a progress bar (default: when stderr is a terminal)")
    g.add_argument("--no-progress", dest="progress", action="store_false")
    add_json(p)


def _check(args):
    from pathlib import Path

    from msslam_teach.errors import UserError

    if args.jobs < 1:
        raise UserError("expected a whole number >= 1", "--jobs", args.jobs)
    if not args.timeout > 0 or args.timeout != args.timeout:
        raise UserError("expected seconds > 0", "--timeout", args.timeout)
    if args.memory < 256:
        raise UserError("expected at least 256 (MB): Python, NumPy and the library need that much", "--memory", args.memory)
    if args.disk < 16:
        raise UserError("expected at least 16 (MB)", "--disk", args.disk)
    if not args.max_size > 0:
        raise UserError("expected MB > 0", "--max-size", args.max_size)
    if args.isolation not in ("namespace", "process"):
        raise UserError("expected namespace or process", "--isolation", args.isolation)
    out = Path(args.out)
    if out.is_dir():
        raise UserError("is a folder; expected a CSV file to write", "--out", args.out)
    if out.suffix.lower() != ".csv":
        raise UserError("expected a file name ending in .csv", "--out", args.out)
    if not out.resolve().parent.is_dir():
        raise UserError(f"folder {str(out.resolve().parent)!r} does not exist", "--out", args.out)
    if out.is_file() and out.stat().st_size > 0:
        with open(out, encoding="utf-8", errors="replace") as f:
            first = f.readline().strip()
        if not (first.startswith("student,file,") and first.endswith(",total,possible,status,reason,seconds")):
            raise UserError(f"is not a gradebook of this command (first line {first[:60]!r}); give a new file name", "--out", args.out)
    if args.feedback is not None and Path(args.feedback).exists() and not Path(args.feedback).is_dir():
        raise UserError("is a file; expected a folder for feedback", "--feedback", args.feedback)


def _executor(args):
    from msslam_teach.errors import UserError

    if args.dask is None:
        return None, None
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise UserError("needs the 'distributed' package (pip install 'msslam-teach[grading]')", "--dask", args.dask) from None
    if args.dask == "local":
        cluster = LocalCluster(n_workers=args.jobs, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
        return client, cluster
    try:
        client = Client(args.dask, timeout=10)
    except (OSError, TimeoutError, ValueError) as exc:
        raise UserError(f"cannot reach the Dask scheduler ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})", "--dask", args.dask) from None
    return client, None


def run(args) -> int:
    import signal
    import sys
    from pathlib import Path

    from msslam_teach.classroom import grade
    from msslam_teach.classroom.sandbox import Limits, NotebookProcess, SandboxUnavailable
    from msslam_teach.errors import UserError

    _check(args)
    try:
        master = grade.find_master(args.assignment, args.master)
        submissions, ignored = grade.collect(args.submissions, args.assignment if args.master is None else Path(args.master).stem, args.id_pattern)
    except UserError:
        raise
    except ValueError as exc:
        raise UserError(str(exc)) from None
    limits = Limits(timeout=args.timeout, memory_mb=args.memory, disk_mb=args.disk, isolation=args.isolation)
    try:  # a one-cell notebook: fails in a second if this system cannot build the sandbox
        with NotebookProcess(Limits(timeout=60, memory_mb=args.memory, disk_mb=args.disk, isolation=args.isolation)) as probe:
            report = probe.start("probe.ipynb", [(0, "1")], {})
        if report.status != "ok":
            raise SandboxUnavailable(report.reason)
    except SandboxUnavailable as exc:
        raise UserError(f"cannot start the sandbox: {exc}", "--isolation", args.isolation) from None
    if args.isolation == "process":
        sys.stderr.write("msslam-teach: warning: --isolation process: notebooks run without file-system isolation and can read every file their user can\n")
    if ignored:
        sys.stderr.write(f"msslam-teach: note: ignored {ignored} file(s) in the folders given that are neither .ipynb nor .zip\n")
    progress = sys.stderr.isatty() if args.progress is None else args.progress

    def _term(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, _term)
    client = cluster = None
    try:
        autograder = grade.build_autograder(master)
        client, cluster = _executor(args)
        executor = client.get_executor() if client is not None else None
        summary = grade.grade_class(
            autograder,
            submissions,
            args.out,
            feedback_dir=args.feedback,
            executor=executor,
            jobs=args.jobs,
            limits=limits,
            progress=progress,
            max_bytes=int(args.max_size * 2**20),
        )
    finally:
        signal.signal(signal.SIGTERM, old)
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    for w in summary["warnings"]:
        sys.stderr.write(f"msslam-teach: warning: {w}\n")
    graded = summary["graded"]
    result = {
        "assignment": autograder.assignment,
        "out": str(args.out),
        "feedback": args.feedback,
        "submissions": len(submissions),
        "graded": graded,
        "skipped": summary["skipped"],
        "statuses": summary["statuses"],
        "seconds": round(summary["seconds"], 2),
        "seconds_per_notebook": round(summary["seconds"] / graded, 2) if graded else None,
        "executor": "dask" if client is not None else f"processes x{args.jobs}",
        "isolation": args.isolation,
    }
    if summary["failed"]:
        result["bug_for"] = summary["failed"]
    emit(result, args.json, title=f"graded {graded} of {len(submissions)} submission(s) of {autograder.assignment} into {args.out}")
    if summary["failed"]:
        from msslam_teach.errors import REPORT

        sys.stderr.write(f"msslam-teach: {len(summary['failed'])} submission(s) hit a bug in the grader (tracebacks above) and have no row; {REPORT}\n")
        return 1
    return 0
