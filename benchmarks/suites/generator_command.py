"""The command line of the bundled suites' generators (``python3 -m benchmarks.suites...``).

A generator rewrites committed data files, so it must not run on ``--help`` or on an argument it
does not know: each parses its (empty) command line first, which prints the help and exits 0, or
names the bad argument and exits 2, before anything is written.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterable
from pathlib import Path


def run_generator(prog: str, description: str, write: Callable[[], Iterable[Path]]) -> None:
    """Parse the command line (no options but ``--help``), then write and name each file.

    Parameters
    ----------
    prog
        The command as typed (``python3 -m benchmarks.suites.generate_standard``).
    description
        What it rewrites, for ``--help``.
    write
        Writes the files and returns their paths.
    """
    argparse.ArgumentParser(prog=prog, description=description).parse_args()
    for path in write():
        print(f"wrote {path}")
