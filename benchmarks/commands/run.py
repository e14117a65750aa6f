"""``cdpr-bench run``: run a suite (cases x methods x repeats) into a results folder, then write
its report. Plain ``cdpr-bench run`` runs the quick suite with every method into a new folder
under results/."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from benchmarks.commands._options import INTERRUPTED, add_method_file_argument, register_method_files
from benchmarks.harness.environment import usable_cores
from benchmarks.harness.executors import EXECUTORS

if TYPE_CHECKING:
    from benchmarks.suites.loading import Suite

NAME = "run"
HELP = "run a benchmark suite with the chosen methods and write the results and their report"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--suite",
        default="quick",
        help="quick (default), standard, tracking (trajectories, local methods), another bundled suite, "
        "or a case CSV written by 'cdpr-bench poses'",
    )
    parser.add_argument(
        "--methods",
        default=None,
        help="comma-separated method names, each optionally with a variant of its parameters, "
        "'scipy-lsq,newton[start=random,restarts=10]': each variant an entry of its own "
        "(default: all; see 'cdpr-bench methods')",
    )
    parser.add_argument(
        "--budgets",
        default=None,
        metavar="FILE.toml",
        help="per-method budgets in the schema of the bundled benchmarks/suites/budgets.toml, instead of it",
    )
    parser.add_argument(
        "--repeats", type=int, default=None, help="runs (seeds) per case and method, overriding the suite's budgets"
    )
    parser.add_argument(
        "--jobs", type=int, default=None, help=f"parallel worker processes (default: all cores, here {usable_cores()})"
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=None,
        help="wall-time limit of one run in seconds, overriding the suite's budgets",
    )
    parser.add_argument("--out", default=None, help="results folder (default: a new results/run-YYYYmmdd-HHMMSS)")
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the runs of an existing --out folder, skipping completed ones; the suite, robots, methods "
        "and budgets must be the folder's (another is refused, naming what differs)",
    )
    parser.add_argument(
        "--add-methods",
        action="store_true",
        help="with --resume: extend the folder with the --methods it did not run (its own methods listed too)",
    )
    parser.add_argument(
        "--robot",
        default=None,
        help="robot TOML file or bundled name for a --suite FILE.csv without a robot column (default: paper); "
        "a suite whose cases name another robot is refused",
    )
    parser.add_argument(
        "--executor", default="local", choices=EXECUTORS, help="local processes (default) or a Dask cluster"
    )
    parser.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="with --executor dask: address of a running Dask scheduler"
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="with --executor dask: workers of a loopback LocalCluster (default 2)"
    )
    parser.add_argument(
        "--dashboard",
        action="store_true",
        help="with --executor dask: start the LocalCluster's dashboard (127.0.0.1:8787)",
    )
    parser.add_argument(
        "--security",
        default=None,
        metavar="FILE.yaml",
        help="with --scheduler: Dask configuration file with the TLS settings (distributed.comm.tls) "
        "for a tls:// scheduler",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--labels",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="label each run with the equilibrium of its case it reached (default: on; --no-labels leaves the "
        "equilibrium column unlabelled and starts no oracle process)",
    )
    parser.add_argument(
        "--compare",
        action="store_true",
        help="write the report beside the bundled reference run of the suite (standard: results/standard-v3; "
        "standard-v2: results/standard-v2), when its cases and robots are the suite's; its methods are not re-run",
    )
    add_method_file_argument(parser)


def comparison_folders(folder: Path) -> list[Path]:
    """The reference run a ``--compare`` report merges with ``folder``'s runs: none (said in one line)
    when the suite has no bundled reference run or its cases have changed since."""
    from benchmarks.formats.storage import read_meta
    from benchmarks.report.merge import reference_folder

    suite = read_meta(folder)["suite"]
    reference = reference_folder(suite["name"], suite["hash"])
    if reference is None:
        print(f"cdpr-bench run: no reference run matches suite '{suite['name']}' (sha256 {suite['hash'][:16]}); "
              "the report shows this folder alone", file=sys.stderr)  # fmt: skip
        return []
    return [reference]


def chosen_suite(args: argparse.Namespace) -> tuple[Suite, list[str] | None]:
    """The suite with its budgets (``--budgets``) and the variants ``--methods`` names, and the
    methods to run (None: all), every name, parameter and value checked before anything runs."""
    from benchmarks.suites.loading import load_suite, with_method_variants
    from methods.core.registry import parse_method_list

    chosen = None if args.methods is None else parse_method_list(args.methods)
    suite = load_suite(args.suite, args.robot, args.budgets)
    return (suite, None) if chosen is None else with_method_variants(suite, chosen)


def run(args: argparse.Namespace) -> int:
    from benchmarks.harness.executors import make_executor
    from benchmarks.harness.runner import BenchmarkInterrupted, run_suite
    from benchmarks.report import build_report

    register_method_files(args)
    suite, methods = chosen_suite(args)
    executor = make_executor(
        args.executor,
        jobs=args.jobs,
        scheduler=args.scheduler,
        workers=args.workers,
        dashboard=args.dashboard,
        security=args.security,
    )
    try:
        folder = run_suite(
            suite,
            methods,
            out=args.out,
            robot=args.robot,
            repeats=args.repeats,
            time_limit=args.time_limit,
            resume=args.resume,
            add_methods=args.add_methods,
            executor=executor,
            progress=not args.no_progress,
            command=args.argv,
            label_equilibria=args.labels,
        )
    except BenchmarkInterrupted as stop:
        print(f"cdpr-bench run: {stop.advice(args.argv)}", file=sys.stderr)
        return INTERRUPTED
    written = build_report(folder, comparison_folders(folder) if args.compare else ())
    print(f"results in {folder}; report: {written['html']}")
    return 0
