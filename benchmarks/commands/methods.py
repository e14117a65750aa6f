"""``cdpr-bench methods``: list every registered method, one line each, with its parameters."""

from __future__ import annotations

import argparse
import sys

from benchmarks.commands._options import add_method_file_argument

NAME = "methods"
HELP = "list the available methods with their parameters and defaults"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The list comes from methods/, the entry-point group cdpr_bench.methods and method files."""
    add_method_file_argument(parser)


def run(args: argparse.Namespace) -> int:
    # cached: a repeated listing imports no method (see _methods_listing)
    from benchmarks.commands._methods_listing import method_listing

    sys.stdout.write(method_listing(args.method_file))
    return 0
