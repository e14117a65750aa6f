"""``cdpr-bench run``: run a suite (cases x methods x repeats) into a results folder, then write
its report. Plain ``cdpr-bench run`` runs the quick suite with every method into a new folder
under results/."""

from __future__ import annotations

import argparse

from benchmarks.executor import EXECUTORS, default_jobs, make_executor
from benchmarks.report import build_report
from benchmarks.runner import run_suite
from benchmarks.storage import ResultsError

NAME = "run"
HELP = "run a benchmark suite with the chosen methods and write the results and their report"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--suite", default="quick", help="quick (default), standard, or a case CSV written by 'cdpr-bench poses'")
    parser.add_argument("--methods", default=None, help="comma-separated method names (default: all; see 'cdpr-bench methods')")
    parser.add_argument("--repeats", type=int, default=None, help="runs (seeds) per case and method, overriding the suite's budgets")
    parser.add_argument("--jobs", type=int, default=None, help=f"parallel worker processes (default: all cores, here {default_jobs()})")
    parser.add_argument("--time-limit", type=float, default=None, help="wall-time limit of one run in seconds, overriding the suite's budgets")
    parser.add_argument("--out", default=None, help="results folder (default: a new results/run-YYYYmmdd-HHMMSS)")
    parser.add_argument("--resume", action="store_true", help="continue the runs of an existing --out folder, skipping completed ones")
    parser.add_argument("--robot", default=None, help="robot TOML file or bundled name for a --suite FILE.csv (default: paper)")
    parser.add_argument("--executor", default="local", choices=EXECUTORS, help="local processes (default) or a Dask cluster")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS", help="with --executor dask: address of a running Dask scheduler")
    parser.add_argument("--workers", type=int, default=None, help="with --executor dask: workers of a loopback LocalCluster (default 2)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def parse_methods(text: str | None) -> list[str] | None:
    """``"a,b"`` -> ["a", "b"]; None stays None (all methods)."""
    if text is None:
        return None
    names = [name.strip() for name in text.split(",") if name.strip()]
    if not names:
        raise ResultsError("--methods needs at least one method name")
    return names


def run(args: argparse.Namespace) -> int:
    folder = run_suite(
        args.suite,
        parse_methods(args.methods),
        out=args.out,
        robot=args.robot,
        repeats=args.repeats,
        time_limit=args.time_limit,
        resume=args.resume,
        executor=make_executor(args.executor, jobs=args.jobs, scheduler=args.scheduler, workers=args.workers),
        progress=not args.no_progress,
        command=args.argv,
    )
    written = build_report(folder)
    print(f"results in {folder}; report: {written['html']}")
    return 0
