"""``cdpr-bench methods``: list every registered method, one line each, with its parameters."""

from __future__ import annotations

import argparse

from ._options import add_method_file_argument, register_method_files

NAME = "methods"
HELP = "list the available methods with their parameters and defaults"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The list comes from methods/, the entry-point group cdpr_bench.methods and method files."""
    add_method_file_argument(parser)


def run(args: argparse.Namespace) -> int:
    from methods.registry import available_methods

    register_method_files(args)
    for cls in available_methods().values():
        print(cls.describe())
    return 0
