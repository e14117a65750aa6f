"""The user's cdpr-bench cache folder, shared by the oracle's start systems, the benchmark's
equilibrium labels and the isolated msolve environment."""

from __future__ import annotations

import os
from pathlib import Path


def cache_root() -> Path:
    """``$CDPR_BENCH_CACHE``, else ``$XDG_CACHE_HOME/cdpr-bench``, else ``~/.cache/cdpr-bench``."""
    if os.environ.get("CDPR_BENCH_CACHE"):
        return Path(os.environ["CDPR_BENCH_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cdpr-bench"
