"""``cdpr-bench study population|mutation|crossover``: rerun a Section IV study with statistics."""

from __future__ import annotations

import argparse

from benchmarks.studies import STUDIES, run_study
from benchmarks.study_tables import write_study_tables

NAME = "study"
HELP = "rerun one of the paper's parameter studies of paper-ga with seeds; write runs CSV and a markdown table"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("study", choices=tuple(STUDIES), help="which study of the paper's Section IV")
    parser.add_argument("--seeds", type=int, default=10, help="seeds per setting and case (default 10)")
    parser.add_argument("--random-cases", type=int, default=2, help="seeded random poses after the paper case (default 2)")
    parser.add_argument("--max-generations", type=int, default=6000, help="generation cap of every run (default 6000)")
    parser.add_argument("--time-limit", type=float, default=60.0, help="wall-time limit of every run, s (default 60)")
    parser.add_argument("--observe-at", type=int, default=4000, help="generation at which the population's fitness is recorded")
    parser.add_argument("--out", default="results/studies", help="output folder (default results/studies)")
    parser.add_argument("--resume", action="store_true", help="continue an interrupted study, skipping finished runs")


def run(args: argparse.Namespace) -> int:
    runs_csv = run_study(
        args.study, args.out, seeds=args.seeds, random_cases=args.random_cases, max_generations=args.max_generations,
        time_limit=args.time_limit, observe_at=args.observe_at, resume=args.resume,
    )
    command = (
        f"cdpr-bench study {args.study} --seeds {args.seeds} --random-cases {args.random_cases} "
        f"--max-generations {args.max_generations} --time-limit {args.time_limit:g} --observe-at {args.observe_at}"
    )
    table = write_study_tables(runs_csv, command)
    print(f"wrote {runs_csv} and {table}")
    return 0
