"""Start-up of the command line, as a user meets it: wall time of whole ``cdpr-bench`` processes
against ``python3 -c "import numpy"`` on the same machine (targets: ``--help`` and ``methods``
at most 1.5x, ``solve --method newton`` with its compiled kernel cached at most 4x).

Each command runs once unmeasured (file cache, newton's kernel cache, the methods listing
cache), then REPEATS times, the commands taking turns; the figure is the median wall time.
``methods`` is measured twice: warm (its listing cached, the common case) and cold (every run
with an empty cache folder of its own, so the listing is built by importing every method and
stored, as after a change to one).
Print the table with::

    python3 -m benchmarks.perf.bench_startup

or let the benchmark suite print it (``python3 -m pytest benchmarks/perf -m startup -s``).
"""

from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import pytest

#: measured runs of every command (the median is kept)
REPEATS = 7
PAPER_LENGTHS = ("2.3523", "3.4806", "2.9890", "1.6611")
BASELINE = ("numpy import", [sys.executable, "-c", "import numpy"])
#: (label, arguments of cdpr-bench, the largest ratio to the baseline that is the target (None:
#: no target), whether every run gets an empty cache folder of its own)
COMMANDS = (
    ("cdpr-bench --help", ["--help"], 1.5, False),
    ("cdpr-bench methods (warm)", ["methods"], 1.5, False),
    ("cdpr-bench methods (cold)", ["methods"], None, True),
    ("cdpr-bench solve --method newton", ["solve", "--lengths", *PAPER_LENGTHS, "--method", "newton", "--json"], 4.0,
     False),
)


def _program() -> list[str]:
    """The installed console script when it runs, else the module (same code, same imports)."""
    script = shutil.which("cdpr-bench")
    if script and subprocess.run([script, "--help"], capture_output=True, check=False).returncode == 0:
        return [script]
    return [sys.executable, "-m", "benchmarks.cli"]


def wall_time(argv: list[str], cold: bool = False) -> float:
    """Wall time (s) of ``argv`` as a new process; ``cold``: with an empty cache folder
    (``CDPR_BENCH_CACHE``), made and removed outside the timing."""
    with tempfile.TemporaryDirectory(prefix="cdpr-bench-cold-") as empty:
        env = {**os.environ, "CDPR_BENCH_CACHE": empty} if cold else None
        start = time.perf_counter()
        subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True, env=env)
        return time.perf_counter() - start


def measure(repeats: int = REPEATS) -> list[tuple[str, float, float, float | None]]:
    """(label, median wall time s, ratio to the numpy import, target ratio or None) of every
    command, the baseline first. The commands take turns (one run of each, REPEATS + 1 rounds,
    the first unmeasured), so that a change of the machine's load meets all of them alike."""
    program = _program()
    runs = [(BASELINE[0], BASELINE[1], None, False)] + [
        (label, [*program, *args], target, cold) for label, args, target, cold in COMMANDS
    ]
    times: dict[str, list[float]] = {label: [] for label, *_ in runs}
    for attempt in range(repeats + 1):
        for label, argv, _, cold in runs:
            seconds = wall_time(argv, cold)
            if attempt:
                times[label].append(seconds)
    base = statistics.median(times[BASELINE[0]])
    return [(label, statistics.median(times[label]), statistics.median(times[label]) / base, target)
            for label, _, target, _ in runs]


def lines(rows: list[tuple[str, float, float, float | None]]) -> list[str]:
    """The table of :func:`measure` as text, with the program measured and the machine's load."""
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    out = [f"start-up of {' '.join(_program())} (median of {REPEATS} runs; load average {load})"]
    for label, seconds, ratio, target in rows:
        verdict = "" if target is None else f"  target <= {target:g}x: {'met' if ratio <= target else 'MISSED'}"
        out.append(f"  {label:<36} {seconds * 1e3:7.0f} ms  {ratio:5.2f}x{verdict}")
    return out


@pytest.mark.startup
def test_startup_ratios():
    rows = measure()
    print("\n" + "\n".join(lines(rows)))


if __name__ == "__main__":
    print("\n".join(lines(measure())))
