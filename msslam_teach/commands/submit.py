"""``msslam-teach submit NOTEBOOK``: run an exercise notebook top to bottom and write the file to hand in.

The notebook runs in a fresh kernel from its own folder, each cell within
``--timeout`` seconds. If a cell fails, nothing is written: one line names
the cell (its number, counting every cell from 1 as JupyterLab's status
bar does) and the error, and the exit code is 2. Otherwise the executed
notebook is written into an otter-grader submission zip
(:mod:`msslam_teach.classroom.submit`), which ``msslam-teach grade`` takes.
"""

from __future__ import annotations

import sys

NAME = "submit"
HELP = "run an exercise notebook top to bottom in a fresh kernel and write the zip to hand in"


def add_arguments(p):
    p.add_argument("notebook", metavar="NOTEBOOK", help="your exercise notebook, e.g. exercises/02_simulated_world/02_simulated_world.ipynb")
    p.add_argument(
        "--out",
        metavar="FILE",
        default=None,
        help="the zip to write (default: <notebook>_<student-id>.zip beside the notebook; without --student-id, otter's <notebook>_<timestamp>.zip)",
    )
    p.add_argument("--student-id", metavar="ID", default=None, help="your student id, recorded in the zip (and its default name)")
    p.add_argument("--timeout", type=float, default=600.0, metavar="S", help="seconds any one cell may run (default 600)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a sentence")


def run(args) -> int:
    import json

    from msslam_teach.classroom.submit import SubmitError, submit

    try:
        done = submit(args.notebook, out=args.out, student_id=args.student_id, timeout=args.timeout)
    except SubmitError as exc:
        sys.stderr.write(f"msslam-teach: error: {exc}\n")
        return 2
    if args.json:
        print(
            json.dumps(
                {"path": str(done.path), "assignment": done.assignment, "student_id": done.student_id, "cells": done.cells, "seconds": round(done.seconds, 2)}
            )
        )
    else:
        print(f"ran all {done.cells} cells in {done.seconds:.1f} s; wrote {done.path}: hand this file in")
    return 0
