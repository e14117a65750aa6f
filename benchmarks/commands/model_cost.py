"""``cdpr-bench model-cost``: what the ideal cable model costs a real robot (issue 23 item 6).

Seeded equilibria of each real-cable robot, generated with its full model at each load, solved by
its ideal twin (point anchors at the pulley points, ideal cables), raw and with per-cable offsets
calibrated at a home pose (:mod:`benchmarks.studies.ideal_cost`). Writes ``ideal-cost.csv`` and
``ideal-cost.md`` into ``--out``.
"""

from __future__ import annotations

import argparse

NAME = "model-cost"
HELP = "what the ideal cable model costs a real robot: pose errors of ideal-model solves of full-model equilibria"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--robots", nargs="+", default=None, metavar="ROBOT",
        help="robot files or bundled names (default: every bundled robot with real cables)",
    )
    parser.add_argument("--count", type=int, default=100, help="seeded cases per robot and load (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the pose generator (default 0)")
    parser.add_argument(
        "--loads", type=float, nargs="+", default=None, metavar="FACTOR",
        help="factors on each robot's platform mass (default 0.5 1 2)",
    )
    parser.add_argument("--out", default="results/ideal-cost", help="results folder (default results/ideal-cost)")


def _facts(args: argparse.Namespace, names: list[str], seconds: float) -> dict[str, str]:
    """What the markdown's header records: command, commit, machine, load, time and the home poses."""
    import datetime
    import os
    import platform

    from benchmarks.harness.environment import cpu_model, git_commit
    from benchmarks.studies.ideal_cost import describe_homes

    load = ", ".join(f"{value:.2f}" for value in os.getloadavg())
    return {
        "command": "`" + " ".join(args.argv) + "`",
        "commit": git_commit(),
        "machine": f"{cpu_model()}, {os.cpu_count()} cores, {platform.platform()}",
        "load average (1, 5, 15 min) at the end": load,
        "finished (UTC)": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S"),
        "wall time": f"{seconds:.1f} s",
        "home poses (load 1; the full model's equilibrium at the sampling box's centre)": describe_homes(names),
    }


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from benchmarks.studies.ideal_cost import LOADS, real_robot_names, study_rows, write_results

    began = time.perf_counter()
    names = args.robots if args.robots is not None else real_robot_names()
    loads = tuple(args.loads) if args.loads is not None else LOADS
    rows = study_rows(names, args.count, args.seed, loads)
    table, summary = write_results(rows, Path(args.out), _facts(args, names, time.perf_counter() - began))
    print(f"{len(rows)} rows in {table}; tables: {summary}")
    return 0
