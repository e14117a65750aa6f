"""The ``cdpr-bench`` command line: a thin layer over the Python API, one module per command.

Errors about bad input (:class:`problem.errors.CdprError`) end the program with one line on
stderr and exit code 2, never a traceback; Ctrl-C ends it with one line and exit code 130.

Start-up stays short: a command module imports at its top only what its options need, and the
libraries of its work inside its ``run``; ``cdpr-bench COMMAND`` imports only that command's
module (``--help`` and a mistyped command import them all, for the list of commands).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from problem.errors import CdprError

from .commands._options import INTERRUPTED

#: sub-command modules in benchmarks/commands, in the order ``--help`` lists them
COMMANDS = ("poses", "run", "report", "methods", "solve", "scaling", "study", "equilibria", "trajectory", "track")


def build_parser(commands: Sequence[str] = COMMANDS) -> argparse.ArgumentParser:
    """The parser of ``cdpr-bench`` with the sub-commands ``commands`` (default: all).

    Parameters
    ----------
    commands
        Names of modules in :mod:`benchmarks.commands`, each defining NAME, HELP,
        ``add_arguments(parser)`` and ``run(args)``.

    Returns
    -------
    argparse.ArgumentParser
        The parser; each sub-command sets ``handler`` to its module's ``run``.
    """
    parser = argparse.ArgumentParser(
        prog="cdpr-bench",
        description="Benchmark of direct-kinematics methods for under-constrained cable-suspended robots.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in commands:
        module = importlib.import_module(f"benchmarks.commands.{name}")
        command = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(command)
        command.set_defaults(handler=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``cdpr-bench`` with ``argv`` (default: the process's arguments).

    Parameters
    ----------
    argv
        The arguments after the program name.

    Returns
    -------
    int
        The exit code: 0 done, 1 a command's own failure verdict, 2 bad input, 130 interrupted.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    chosen = argv[:1] if argv and argv[0] in COMMANDS else COMMANDS
    args = build_parser(chosen).parse_args(argv)
    args.argv = ["cdpr-bench", *argv]  # recorded by commands that store results
    try:
        return int(args.handler(args) or 0)
    except CdprError as exc:
        print(f"cdpr-bench {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cdpr-bench {args.command}: interrupted", file=sys.stderr)
        return INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
