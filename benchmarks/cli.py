"""The ``cdpr-bench`` command line: a thin layer over the Python API, one module per command.

Errors about bad input (:class:`problem.errors.CdprError`) end the program with one line on
stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from problem.errors import CdprError

#: sub-command modules in benchmarks/commands, in the order ``--help`` lists them
COMMANDS = ("poses", "run", "report", "methods", "solve", "scaling", "study", "equilibria")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cdpr-bench",
        description="Benchmark of direct-kinematics methods for under-constrained cable-suspended robots.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        module = importlib.import_module(f"benchmarks.commands.{name}")
        command = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(command)
        command.set_defaults(handler=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = ["cdpr-bench", *(sys.argv[1:] if argv is None else argv)]  # recorded by commands that store results
    try:
        return int(args.handler(args) or 0)
    except CdprError as exc:
        print(f"cdpr-bench {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
