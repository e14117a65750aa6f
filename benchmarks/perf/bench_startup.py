"""Start-up of the command line, as a user meets it: wall time of whole ``cdpr-bench`` processes
against ``python3 -c "import numpy"`` on the same machine (targets: ``--help`` and ``methods``
at most 1.5x, ``solve --method newton`` with its compiled kernel cached at most 4x).

Each command runs once unmeasured (file cache, newton's kernel cache), then REPEATS times; the
figure is the median wall time. Print the table with::

    python3 -m benchmarks.perf.bench_startup

or let the benchmark suite print it (``python3 -m pytest benchmarks/perf -m startup -s``).
"""

from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import time

import pytest

#: measured runs of every command (the median is kept)
REPEATS = 7
PAPER_LENGTHS = ("2.3523", "3.4806", "2.9890", "1.6611")
BASELINE = ("numpy import", [sys.executable, "-c", "import numpy"])
#: (label, arguments of cdpr-bench, the largest ratio to the baseline that is the target)
COMMANDS = (
    ("cdpr-bench --help", ["--help"], 1.5),
    ("cdpr-bench methods", ["methods"], 1.5),
    ("cdpr-bench solve --method newton", ["solve", "--lengths", *PAPER_LENGTHS, "--method", "newton", "--json"], 4.0),
)


def _program() -> list[str]:
    """The installed console script, else the module (same code, same imports)."""
    script = shutil.which("cdpr-bench")
    return [script] if script else [sys.executable, "-m", "benchmarks.cli"]


def wall_time(argv: list[str], repeats: int = REPEATS) -> float:
    """Median wall time (s) of ``argv`` as a new process, after one unmeasured run."""
    times = []
    for attempt in range(repeats + 1):
        start = time.perf_counter()
        subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        if attempt:
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def measure(repeats: int = REPEATS) -> list[tuple[str, float, float, float]]:
    """(label, median wall time s, ratio to the numpy import, target ratio) of every command,
    the baseline first."""
    base = wall_time(BASELINE[1], repeats)
    rows = [(BASELINE[0], base, 1.0, 1.0)]
    for label, args, target in COMMANDS:
        seconds = wall_time([*_program(), *args], repeats)
        rows.append((label, seconds, seconds / base, target))
    return rows


def lines(rows: list[tuple[str, float, float, float]]) -> list[str]:
    """The table of :func:`measure` as text, with the machine's load."""
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    out = [f"start-up (median of {REPEATS} runs; load average {load})"]
    for label, seconds, ratio, target in rows:
        verdict = "" if label == BASELINE[0] else f"  target <= {target:g}x: {'met' if ratio <= target else 'MISSED'}"
        out.append(f"  {label:<36} {seconds * 1e3:7.0f} ms  {ratio:5.2f}x{verdict}")
    return out


@pytest.mark.startup
def test_startup_ratios():
    rows = measure()
    print("\n" + "\n".join(lines(rows)))


if __name__ == "__main__":
    print("\n".join(lines(measure())))
