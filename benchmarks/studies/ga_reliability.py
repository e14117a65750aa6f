"""How reliable are the GAs on the paper's case? Runs each GA from several seeds with a generation
cap and reports how many runs reached the paper's stop rule (Delta < 1e-4, ``converged``), the
median number of generations of those runs, and the median time per generation over all runs.

Slow (pygad takes ~10 ms per generation): run it in the background on one core, e.g.::

    nohup taskset -c 1 python3 -m benchmarks.studies.ga_reliability &

The experiment is a parameter grid run by the benchmark's runner: the paper case as the suite,
one entry per method spec with the seeds 0..N-1, into an ordinary results folder (default a new
results/ga-reliability-YYYYmmdd-HHMMSS: runs.csv, meta.json, ``--resume``) plus
OUT/summary.json, which is also printed; ``--summarise-only`` rebuilds it from the rows already
in OUT (e.g. of a run cut short). A method may carry parameters: ``--method paper-ga:elitism=1``
(its rows are labelled ``paper-ga[elitism=1]``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import platform
import statistics
import sys
from pathlib import Path
from typing import Any

from benchmarks.formats.storage import load_runs, read_meta, write_atomic
from benchmarks.harness.executors.local import LocalExecutor
from benchmarks.harness.plan import MethodEntry, check_budget_overrides, check_entries
from benchmarks.harness.runner import BenchmarkInterrupted, default_out_folder, run_benchmark
from benchmarks.suites.loading import MethodBudget, Suite
from methods.core.registry import method_class, parse_params

DEFAULT_METHODS = ("paper-ga", "pygad")
#: safety net of every run, s: pygad needs ~220 s for 20000 generations on an idle core; the
#: generation cap decides the rows
DEFAULT_TIME_LIMIT = 3600.0


def paper_suite() -> Suite:
    """The paper's case alone, as a suite."""
    from problem.poses import paper_case
    from problem.robot import load_robot

    robot = load_robot("paper")
    case = paper_case(robot)
    digest = hashlib.sha256(repr((case.case_id, list(case.lengths), list(case.truth))).encode()).hexdigest()
    return Suite("paper-case", robot, [case], digest, {}, MethodBudget())


def reliability_entries(specs: list[str], seeds: int, max_generations: int, time_limit: float) -> list[MethodEntry]:
    """One entry per spec ("name" or "name:key=value,...") with the seeds 0..seeds-1.

    Parameters
    ----------
    specs
        Method specs.
    seeds
        Runs per spec.
    max_generations, time_limit
        Budget of every run.

    Returns
    -------
    list of MethodEntry
        The grid, checked.
    """
    budget = MethodBudget(repeats=seeds, max_iterations=max_generations, time_limit=time_limit)
    entries = []
    for spec in specs:
        name, _, given = spec.partition(":")
        cls = method_class(name)
        texts = parse_params([p for p in given.split(",") if p])
        config = cls(**texts).config  # the given values converted by the method's Params
        variant = {key: config[key] for key in texts}
        entries.append(MethodEntry(cls.name, cls, budget, variant=variant, seeds=tuple(range(seeds))))
    check_entries(entries)
    return entries


def summarise(folder: str | Path) -> dict[str, dict[str, Any]]:
    """Per method label: runs, how many reached Delta < 1e-4, median generations of those and of
    all runs, median time per generation over all runs."""
    runs = load_runs(folder)
    summary: dict[str, dict[str, Any]] = {}
    for label, mine in runs.groupby("method", sort=False):
        reached = mine[mine["converged"].astype(bool)]
        per_generation = mine["wall_time"] / mine["iterations"].clip(lower=1)
        summary[str(label)] = {
            "runs": len(mine),
            "reached": len(reached),
            "median_generations_of_reached": float(reached["iterations"].median()) if len(reached) else None,
            "median_generations_all": float(mine["iterations"].median()),
            "median_time_per_generation_s": float(statistics.median(per_generation)),
        }
    return summary


def write_summary(folder: str | Path) -> Path:
    """OUT/summary.json: the summary of the rows with what was measured where; printed too."""
    folder = Path(folder)
    meta = read_meta(folder)
    summary = summarise(folder)
    facts = {
        "command": " ".join(meta.get("command", [])),
        "started_utc": meta.get("started"),
        "finished_utc": meta.get("finished"),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "summary": summary,
    }
    path = write_atomic(folder / "summary.json", json.dumps(facts, indent=2) + "\n")
    print(json.dumps(summary, indent=2))
    return path


def main(argv: list[str] | None = None) -> int:
    """Command line of the experiment (see the module docs); returns the exit code."""
    from problem.errors import CdprError

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--method", action="append", dest="methods", help="method spec (repeatable); default paper-ga and pygad"
    )
    parser.add_argument("--seeds", type=int, default=10, help="seeds 0 .. N-1 (default 10)")
    parser.add_argument("--max-generations", type=int, default=20000)
    parser.add_argument("--time-limit", type=float, default=DEFAULT_TIME_LIMIT, help="safety net of one run, s")
    parser.add_argument(
        "--out", type=Path, default=None, help="results folder (default: a new results/ga-reliability-*)"
    )
    parser.add_argument("--resume", action="store_true", help="continue the runs of --out")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default 1, so that times compare)")
    parser.add_argument(
        "--summarise-only", action="store_true", help="only rebuild summary.json from the rows in --out"
    )
    args = parser.parse_args(argv)
    command = ["python3", "-m", "benchmarks.studies.ga_reliability", *(sys.argv[1:] if argv is None else argv)]
    try:
        if args.summarise_only:
            if args.out is None:
                raise CdprError("--summarise-only needs the --out folder")
            write_summary(args.out)
            return 0
        if args.seeds < 1 or args.max_generations < 1:
            raise CdprError("--seeds and --max-generations must be >= 1")
        check_budget_overrides(None, args.time_limit)
        entries = reliability_entries(
            list(args.methods or DEFAULT_METHODS), args.seeds, args.max_generations, args.time_limit
        )
        folder = run_benchmark(
            paper_suite(),
            entries,
            args.out or default_out_folder("ga-reliability"),
            executor=LocalExecutor(args.jobs),
            resume=args.resume,
            command=command,
        )
        write_summary(folder)
    except CdprError as exc:
        print(f"ga_reliability: error: {exc}", file=sys.stderr)
        return 2
    except BenchmarkInterrupted as stop:
        print(f"ga_reliability: {stop.advice(command)}", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
