"""Where a benchmark ran: package versions, CPU, OS, git commit. Recorded in meta.json so a
result can be traced to the code and machine that produced it."""

from __future__ import annotations

import os
import platform
import socket
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGES = (
    "cdpr-bench",
    "numpy",
    "scipy",
    "casadi",
    "pygad",
    "cvxpy",
    "pandas",
    "pyarrow",
    "matplotlib",
    "tqdm",
    "dask",
    "distributed",
)


def usable_cores() -> int:
    """Cores this process may run on (its affinity, e.g. under ``taskset``): the default number of
    workers of a run and of helpers of the equilibrium labels, since more would only queue for the
    same cores, each paying its start-up."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def package_versions() -> dict[str, str]:
    """Installed version of each package that shapes the results ("not installed" if absent)."""
    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def cpu_model() -> str:
    """The CPU's model name (from /proc/cpuinfo on Linux, else platform's guess)."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def git_commit(folder: Path | None = None) -> str:
    """HEAD of the checkout holding this code, with "+dirty" when tracked files differ from it."""
    where = folder or Path(__file__).resolve().parent

    def git(*args: str) -> str:
        return subprocess.run(
            ["git", *args], cwd=where, capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return "unknown (not a git checkout)"
    return commit + ("+dirty" if dirty else "")


def environment() -> dict[str, Any]:
    """Everything meta.json records about the machine and the code."""
    return dict(
        packages=package_versions(),
        cpu=cpu_model(),
        cores=os.cpu_count(),
        os=platform.platform(),
        host=socket.gethostname(),
        git_commit=git_commit(),
    )
