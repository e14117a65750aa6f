"""The ``cdpr-bench`` command line: a thin layer over the Python API, one module per command.

Errors about bad input (:class:`problem.errors.CdprError`) end the program with one line on
stderr and exit code 2, never a traceback; Ctrl-C ends it with one line and exit code 130.

Start-up stays short: a command module imports at its top only what its options need, and the
libraries of its work inside its ``run``; ``cdpr-bench COMMAND`` imports only that command's
module, and the list of commands (``--help``, a mistyped command) reads each module's NAME and
HELP from its source without importing it.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path

from benchmarks.commands._options import INTERRUPTED
from problem.errors import CdprError

#: sub-command modules in benchmarks/commands, in the order ``--help`` lists them; a module's command is
#: its name with '-' for '_' (model_cost: ``cdpr-bench model-cost``)
COMMANDS = (
    "poses", "run", "report", "methods", "solve", "scaling", "study", "equilibria", "trajectory", "track", "lengths",
    "model_cost", "instances",
)


def build_parser(commands: Sequence[str] = COMMANDS) -> argparse.ArgumentParser:
    """The parser of ``cdpr-bench`` with the sub-commands ``commands`` (default: all).

    Parameters
    ----------
    commands
        The modules of :mod:`benchmarks.commands` (each defining NAME, HELP,
        ``add_arguments(parser)`` and ``run(args)``) whose options are parsed; the other
        COMMANDS are listed with their help only.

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
    for name in COMMANDS:
        if name in commands:
            module = importlib.import_module(f"benchmarks.commands.{name}")
            command = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
            module.add_arguments(command)
            command.set_defaults(handler=module.run)
        else:  # listed only: its options are never parsed in this process
            title, text = command_summary(name)
            sub.add_parser(title, help=text)
    return parser


def command_summary(name: str) -> tuple[str, str]:
    """NAME and HELP of the command module ``name``, read from its source when both are plain
    strings there (importing a module may import the libraries of its work), else imported.

    Parameters
    ----------
    name
        A module of :mod:`benchmarks.commands`.

    Returns
    -------
    tuple of str
        The command's name and its one-line help.
    """
    spec = importlib.util.find_spec(f"benchmarks.commands.{name}")
    tree = ast.parse(Path(spec.origin).read_text(encoding="utf-8")) if spec and spec.origin else ast.Module([], [])
    constants = {
        target.id: node.value.value
        for node in tree.body
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)
        for target in node.targets
        if isinstance(target, ast.Name)
    }
    if {"NAME", "HELP"} <= set(constants):
        return constants["NAME"], constants["HELP"]
    module = importlib.import_module(f"benchmarks.commands.{name}")
    return module.NAME, module.HELP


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
    module = argv[0].replace("-", "_") if argv else ""
    chosen = [module] if module in COMMANDS else ()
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
