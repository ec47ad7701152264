"""The ``msslam-teach`` command line.

Each subcommand lives in its own module under :mod:`msslam_teach.commands`
with ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``;
the parser finds them all, so a chapter adds a command by adding a module.

Start-up stays fast because a command module imports only light modules
at its top and in ``add_arguments`` (the standard library, NumPy, the
option helpers); NumPy-heavy science, SciPy's statistics, torch and
matplotlib are imported inside ``run``. Only the chosen command's
``add_arguments`` is called, so ``msslam-teach --help`` builds no
subcommand's options at all.

Exit codes: 0 success; 2 bad input (a :class:`~msslam_teach.errors.UserError`,
an argument argparse rejects, or a file or port the system refuses, an
``OSError``), printed as one line ``msslam-teach: error: ...``; 1 a bug in
msslam-teach (any other exception), printed with its traceback and one line
saying where to report it; 130 interrupted.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import os
import pkgutil
import sys
import traceback

import msslam_teach.commands as _commands
from msslam_teach.errors import REPORT, UserError

PROG = "msslam-teach"

CLIError = UserError
"""The old name of :class:`~msslam_teach.errors.UserError`."""

EPILOG = """\
exit codes: 0 done; 2 bad input (one line on stderr); 1 a bug (traceback on stderr); 130 interrupted.
Commands that print results take --json: one JSON object on stdout, its keys listed by msslam-teach COMMAND --help.
Progress bars go to stderr (on when stderr is a terminal; --progress / --no-progress where a command has them)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        head, sep, rest = message.partition(": ")
        if head.startswith("argument ") and rest.startswith(head[len("argument ") :].split("/")[0]):
            message = rest  # our own checks already name the option: "--seed -1: expected ..."
        sys.stderr.write(f"{PROG}: error: {message}\n")
        raise SystemExit(2)


@functools.lru_cache(maxsize=1)
def _command_modules():
    mods = []
    for info in pkgutil.iter_modules(_commands.__path__):
        if info.name.startswith("_"):
            continue
        mods.append(importlib.import_module(f"{_commands.__name__}.{info.name}"))
    return tuple(sorted(mods, key=lambda m: m.NAME))


def _chosen(argv, names) -> str | None:
    """The subcommand named in ``argv`` (its first word that is not an option)."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in names else None
    return None


def build_parser(command: str | None = "*") -> argparse.ArgumentParser:
    """The argument parser.

    Parameters
    ----------
    command : str or None
        The subcommand whose options are added: ``"*"`` (default) adds every
        subcommand's, None none (enough for ``msslam-teach --help``).
    """
    parser = _Parser(
        prog=PROG,
        description="Robot localization and multi-sensor SLAM, from the book msslam-teach.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for mod in _command_modules():
        epilog = getattr(mod, "EPILOG", None)
        p = sub.add_parser(
            mod.NAME,
            help=mod.HELP,
            description=mod.HELP,
            epilog=epilog,
            formatter_class=argparse.RawDescriptionHelpFormatter if epilog else argparse.HelpFormatter,
        )
        if command == "*" or command == mod.NAME:
            mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def _one_line(exc) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    names = {m.NAME for m in _command_modules()}
    parser = build_parser(_chosen(argv, names))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        return int(args._run(args) or 0)
    except UserError as exc:
        sys.stderr.write(f"{PROG}: error: {_one_line(exc)}\n")
        return 2
    except BrokenPipeError:  # `msslam-teach ... | head`: the reader left; say nothing
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return 1
    except OSError as exc:  # a file or a port the system refuses: the user's to fix
        sys.stderr.write(f"{PROG}: error: {_one_line(exc)}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"{PROG}: interrupted\n")
        return 130
    except Exception:
        traceback.print_exc()
        sys.stderr.write(f"{PROG}: this is a bug in msslam-teach, not a problem with your input; {REPORT}\n")
        return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
