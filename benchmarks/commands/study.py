"""``cdpr-bench study population|mutation|crossover``: rerun a Section IV study with statistics.

The study is a parameter grid of paper-ga run by the benchmark's runner into a results folder
(runs.csv, meta.json, report, ``--resume``), plus ``<study>.md``: the table per setting beside
the paper's claim (:mod:`benchmarks.studies.tables`).
"""

from __future__ import annotations

import argparse
import sys

from benchmarks.commands._options import INTERRUPTED
from benchmarks.studies.parameter_studies import STUDIES

NAME = "study"
HELP = "rerun one of the paper's parameter studies of paper-ga with seeds; write a results folder and a markdown table"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("study", choices=tuple(STUDIES), help="which study of the paper's Section IV")
    parser.add_argument("--seeds", type=int, default=10, help="seeds per setting and case (default 10)")
    parser.add_argument(
        "--random-cases", type=int, default=2, help="seeded random poses after the paper case (default 2)"
    )
    parser.add_argument("--max-generations", type=int, default=6000, help="generation cap of every run (default 6000)")
    parser.add_argument("--time-limit", type=float, default=60.0, help="wall-time limit of every run, s (default 60)")
    parser.add_argument(
        "--observe-at", type=int, default=4000, help="generation at which the population's fitness is recorded"
    )
    parser.add_argument(
        "--out", default=None, help="results folder (default: a new results/study-NAME-YYYYmmdd-HHMMSS)"
    )
    parser.add_argument("--resume", action="store_true", help="continue an interrupted study, skipping finished runs")
    parser.add_argument(
        "--jobs", type=int, default=1, help="worker processes (default 1, so that the runs' times compare)"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from benchmarks.harness.executors.local import LocalExecutor
    from benchmarks.harness.runner import BenchmarkInterrupted
    from benchmarks.report import build_report
    from benchmarks.studies.parameter_studies import run_study
    from benchmarks.studies.tables import write_study_tables

    try:
        folder = run_study(
            args.study,
            args.out,
            seeds=args.seeds,
            random_cases=args.random_cases,
            max_generations=args.max_generations,
            time_limit=args.time_limit,
            observe_at=args.observe_at,
            resume=args.resume,
            executor=LocalExecutor(args.jobs),
            progress=not args.no_progress,
            command=args.argv,
        )
    except BenchmarkInterrupted as stop:
        print(f"cdpr-bench study: {stop.advice(args.argv)}", file=sys.stderr)
        return INTERRUPTED
    command = (
        f"cdpr-bench study {args.study} --seeds {args.seeds} --random-cases {args.random_cases} "
        f"--max-generations {args.max_generations} --time-limit {args.time_limit:g} --observe-at {args.observe_at}"
    )
    table = write_study_tables(folder, args.study, command)
    written = build_report(folder)
    print(f"results in {folder}; table: {table}; report: {written['html']}")
    return 0
