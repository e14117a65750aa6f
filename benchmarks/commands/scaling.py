"""``cdpr-bench scaling DIR``: measure the harness's wall time against cases (10, 30, 100) and
workers (1, 2) on the local and Dask executors, store it in DIR/meta.json and rewrite DIR's
report, which then shows the scaling figure."""

from __future__ import annotations

import argparse

from benchmarks.harness.executors import EXECUTORS
from problem.errors import CdprError

NAME = "scaling"
HELP = "measure wall time vs cases and workers (local and dask) and add the scaling figure to a results folder's report"


def _integers(text: str, flag: str) -> list[int]:
    try:
        values = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise CdprError(f"{flag} must be comma-separated integers, got {text!r}") from None
    if not values or min(values) < 1:
        raise CdprError(f"{flag} must be comma-separated integers >= 1, got {text!r}")
    return values


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("folder", metavar="DIR", help="a results folder written by 'cdpr-bench run'")
    parser.add_argument("--method", default="paper-ga", help="the fixed-cost method every run uses (default paper-ga)")
    parser.add_argument("--max-iterations", type=int, default=100, help="its iteration cap (default 100)")
    parser.add_argument("--cases", default=None, help="case counts (default 10,30,100)")
    parser.add_argument("--workers", default=None, help="worker counts (default 1,2)")
    parser.add_argument("--executors", default=",".join(EXECUTORS), help="executors (default local,dask)")


def run(args: argparse.Namespace) -> int:
    from benchmarks.formats.storage import read_meta
    from benchmarks.report import build_report
    from benchmarks.studies.harness_scaling import DEFAULT_CASES, DEFAULT_WORKERS, measure_scaling, record_scaling

    read_meta(args.folder)
    executors = [e.strip() for e in args.executors.split(",") if e.strip()]
    unknown = sorted(set(executors) - set(EXECUTORS))
    if unknown or not executors:
        raise CdprError(f"--executors must name some of {', '.join(EXECUTORS)}, got {args.executors!r}")
    cases = _integers(args.cases, "--cases") if args.cases is not None else list(DEFAULT_CASES)
    workers = _integers(args.workers, "--workers") if args.workers is not None else list(DEFAULT_WORKERS)
    rows = measure_scaling(args.method, args.max_iterations, cases, workers, executors)
    record_scaling(args.folder, rows, args.method, args.max_iterations)
    for row in rows:
        print(f"{row['executor']:<6} workers={row['workers']} cases={row['cases']:<4} wall {row['wall_time']:.2f} s")
    build_report(args.folder)
    return 0
