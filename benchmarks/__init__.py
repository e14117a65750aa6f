"""cdpr-bench's harness: suites, runner, results store, reports and the command line.

The documented Python API is importable from here: ``from benchmarks import run_suite, load_runs,
build_report``. They load on first use, so that ``import benchmarks.formats.casefile`` (and the
command line's start-up) does not import the harness and the report. The layout of the
sub-packages and the direction of their imports: docs/layout.md.
"""

from __future__ import annotations

import importlib
from typing import Any

#: each re-exported name and the module that defines it
_API = {
    "run_suite": "benchmarks.harness.runner",
    "load_runs": "benchmarks.formats.storage",
    "build_report": "benchmarks.report",
}

__all__ = list(_API)


def __getattr__(name: str) -> Any:
    """Load a name of the Python API from its module the first time it is asked for (PEP 562)."""
    if name not in _API:
        raise AttributeError(f"module 'benchmarks' has no attribute {name!r}")
    return getattr(importlib.import_module(_API[name]), name)
