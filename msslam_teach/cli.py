"""The ``msslam-teach`` command line.

Each subcommand lives in its own module under :mod:`msslam_teach.commands`
with ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``;
the parser finds them all, so a chapter adds a command by adding a module.

Bad input never shows a traceback: it prints one line, ``msslam-teach: error:
...``, and exits with code 2.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

import msslam_teach.commands as _commands

PROG = "msslam-teach"


class CLIError(Exception):
    """A user error with a one-line explanation."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        sys.stderr.write(f"{PROG}: error: {message}\n")
        raise SystemExit(2)


def _command_modules():
    mods = []
    for info in pkgutil.iter_modules(_commands.__path__):
        if info.name.startswith("_"):
            continue
        mods.append(importlib.import_module(f"{_commands.__name__}.{info.name}"))
    return sorted(mods, key=lambda m: m.NAME)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description="Robot localization and multi-sensor SLAM, from the book msslam-teach.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for mod in _command_modules():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        return int(args._run(args) or 0)
    except (CLIError, ValueError, OSError) as exc:
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        sys.stderr.write(f"{PROG}: error: {text}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"{PROG}: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
