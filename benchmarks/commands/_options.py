"""Options several commands share (not a command itself)."""

from __future__ import annotations

import argparse

#: exit code of a command ended by Ctrl-C (128 + SIGINT, as shells report it)
INTERRUPTED = 130


def add_method_file_argument(parser: argparse.ArgumentParser) -> None:
    """``--method-file FILE.toml`` (repeatable): external methods to register before the command runs."""
    parser.add_argument(
        "--method-file",
        action="append",
        default=[],
        metavar="FILE.toml",
        help="register the external method a TOML method file declares (repeatable; see docs/adding-a-method.md)",
    )


def register_method_files(args: argparse.Namespace) -> None:
    """Register the method files given with ``--method-file`` (nothing to do without any)."""
    if args.method_file:
        from methods.core.registry import register_method_files as register

        register(args.method_file)
