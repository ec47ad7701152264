"""``msslam-teach lab [FOLDER]``: open JupyterLab on the exercises, for students.

What ``make lab`` runs, and the command to type where there is no make
(Windows). It starts the JupyterLab of this environment (the ``lab`` extra)
on 127.0.0.1 only, in ``FOLDER`` (default: ``exercises/`` of the current
folder, else of the source tree msslam-teach runs from), with this
environment's Python as the notebooks' kernel, so ``import msslam_teach``
and the ipywidgets panels work in every notebook. As root, JupyterLab
refuses to start without ``--allow-root``; it is added then, and only then.

JupyterLab's news feed and its update check (both fetched from the
internet) are off. Everything after ``--jupyter`` goes to ``jupyter lab``
unchanged, e.g. ``msslam-teach lab --jupyter --ServerApp.port_retries=0``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

NAME = "lab"
HELP = "open JupyterLab on the exercises (127.0.0.1), with the library and live widgets"


def add_arguments(p):
    p.add_argument(
        "folder",
        nargs="?",
        default=None,
        metavar="FOLDER",
        help="the folder to open (default: ./exercises, else the exercises of the msslam-teach source tree)",
    )
    p.add_argument("--port", type=int, default=None, help="port to serve on (default: JupyterLab's, 8888 or the next free one)")
    p.add_argument("--no-browser", action="store_true", help="do not open a web browser; print the address to open instead")
    p.add_argument("--token", default=None, help="the token the browser must present (default: a new random one, printed by JupyterLab)")
    p.add_argument("--dry-run", action="store_true", help="print the jupyter lab command and exit")
    p.add_argument("--jupyter", nargs=argparse.REMAINDER, default=[], metavar="ARGS", help="everything after this goes to jupyter lab unchanged")


def default_folder() -> Path | None:
    """``./exercises`` if it exists, else ``exercises/`` next to the package's source tree."""
    here = Path.cwd() / "exercises"
    if here.is_dir():
        return here
    tree = Path(__file__).resolve().parents[2] / "exercises"
    return tree if tree.is_dir() else None


OFFLINE = ("--LabApp.news_url=None", "--LabApp.check_for_updates_class=jupyterlab.handlers.announcements.NeverCheckForUpdate")
"""JupyterLab options that keep it from fetching its news and update notices from the internet."""


def lab_command(folder, port=None, no_browser=False, extra=(), is_root=None, token=None) -> list[str]:
    """The ``jupyter lab`` command line for ``folder`` (a list for ``subprocess``)."""
    if is_root is None:
        is_root = hasattr(os, "geteuid") and os.geteuid() == 0
    cmd = [sys.executable, "-m", "jupyterlab", f"--ServerApp.root_dir={Path(folder).resolve()}", "--ServerApp.ip=127.0.0.1", *OFFLINE]
    if port is not None:
        cmd.append(f"--ServerApp.port={port}")
    if token is not None:
        cmd.append(f"--IdentityProvider.token={token}")
    if no_browser:
        cmd.append("--no-browser")
    if is_root:
        cmd.append("--allow-root")
    cmd.extend(extra)
    return cmd


def run(args) -> int:
    import importlib.util
    import shlex
    import subprocess

    extra = list(args.jupyter or [])
    if args.folder is None:
        folder = default_folder()
        if folder is None:
            sys.stderr.write(
                "msslam-teach: error: FOLDER not given and there is no exercises/ folder here: run it from the course folder, or name the folder to open\n"
            )
            return 2
    else:
        folder = Path(args.folder)
        if not folder.is_dir():
            sys.stderr.write(f"msslam-teach: error: FOLDER {args.folder!r} is not a folder: expected the exercises folder (or one exercise's folder)\n")
            return 2
    if args.port is not None and not 0 < args.port < 65536:
        sys.stderr.write(f"msslam-teach: error: --port {args.port}: expected a port number from 1 to 65535\n")
        return 2
    cmd = lab_command(folder, args.port, args.no_browser, extra, token=args.token)
    if args.dry_run:
        print(shlex.join(cmd))
        return 0
    if importlib.util.find_spec("jupyterlab") is None:
        sys.stderr.write('msslam-teach: error: JupyterLab is not installed in this environment: run `make install`, or pip install -e ".[lab]"\n')
        return 2
    # the notebooks' kernel is this interpreter: put the library's folder first on its path too, so a
    # source tree that was never pip-installed still imports (the kernel inherits the environment)
    env = dict(os.environ)
    tree = Path(__file__).resolve().parents[2]
    if (tree / "pyproject.toml").is_file() and (tree / "msslam_teach").is_dir():
        env["PYTHONPATH"] = str(tree) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    sys.stderr.write(f"opening JupyterLab on {folder.resolve()} (Ctrl-C twice to stop)\n")
    try:
        return subprocess.call(cmd, env=env)
    except KeyboardInterrupt:
        return 0
