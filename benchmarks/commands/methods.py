"""``cdpr-bench methods``: list every registered method, one line each, with its parameters."""

from __future__ import annotations

import argparse

NAME = "methods"
HELP = "list the available methods with their parameters and defaults"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options: the list comes from methods/ and the entry-point group cdpr_bench.methods."""


def run(args: argparse.Namespace) -> int:
    from methods.registry import available_methods

    for cls in available_methods().values():
        print(cls.describe())
    return 0
