"""How reliable are the GAs on the paper's case? Runs each GA from several seeds with a generation
cap and reports how many runs reached the paper's stop rule (Delta < 1e-4), the median number of
generations of those runs, and the median time per generation over all runs.

Slow (pygad takes ~10 ms per generation): run it in the background on one core, e.g.::

    nohup taskset -c 1 python3 -m benchmarks.ga_reliability --out results/ga-reliability &

It writes OUT/runs.csv (one row per run, as each run ends) and OUT/summary.json, and prints
the summary; ``--summarise-only`` rebuilds OUT/summary.json from the rows already in
OUT/runs.csv (e.g. of a run cut short). A method may carry parameters: ``--method
paper-ga:elitism=1``.
"""

from __future__ import annotations

import argparse
import csv
import json
import platform
import statistics
import sys
import time
from pathlib import Path

from methods.base import Budget
from methods.registry import make_method, parse_params
from problem.dk import DKProblem
from problem.poses import paper_case
from problem.robot import load_robot

COLUMNS = ("method", "params", "seed", "status", "success", "delta", "generations", "wall_time_s", "time_per_generation_s")


def run_one(spec: str, seed: int, max_generations: int) -> dict[str, object]:
    """One seeded run of ``spec`` ("name" or "name:key=value,...") on the paper case."""
    name, _, params = spec.partition(":")
    method = make_method(name, **parse_params([p for p in params.split(",") if p]))
    robot = load_robot("paper")
    problem = DKProblem(robot, paper_case(robot).lengths)
    solution = method.solve(problem, seed=seed, budget=Budget(max_iterations=max_generations))
    return {
        "method": name,
        "params": params,
        "seed": seed,
        "status": solution.status,
        "success": solution.success,
        "delta": solution.delta,
        "generations": solution.iterations,
        "wall_time_s": solution.wall_time,
        "time_per_generation_s": solution.wall_time / max(solution.iterations, 1),
    }


def summarise(rows: list[dict[str, object]]) -> dict[str, dict[str, object]]:
    """Per method spec: runs, how many reached Delta < 1e-4, median generations of those, median
    time per generation over all runs."""
    summary: dict[str, dict[str, object]] = {}
    for spec in dict.fromkeys(f"{r['method']}:{r['params']}".rstrip(":") for r in rows):
        mine = [r for r in rows if f"{r['method']}:{r['params']}".rstrip(":") == spec]
        reached = [r for r in mine if r["success"]]
        summary[spec] = {
            "runs": len(mine),
            "reached": len(reached),
            "median_generations_of_reached": statistics.median(r["generations"] for r in reached) if reached else None,
            "median_generations_all": statistics.median(r["generations"] for r in mine),
            "median_time_per_generation_s": statistics.median(r["time_per_generation_s"] for r in mine),
        }
    return summary


def read_rows(path: Path) -> list[dict[str, object]]:
    """The rows of a runs.csv written by this script, with their types restored."""
    types = {"seed": int, "success": lambda v: v == "True", "delta": float, "generations": int,
             "wall_time_s": float, "time_per_generation_s": float}
    with open(path, newline="") as handle:
        return [{key: types.get(key, str)(value) for key, value in row.items()} for row in csv.DictReader(handle)]


def write_summary(out: Path, rows: list[dict[str, object]], **facts: object) -> None:
    """OUT/summary.json: the summary of ``rows`` with what was measured where; printed too."""
    summary = summarise(rows)
    meta = {
        **facts,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "note": "measured on a shared 2-core machine under load from other jobs",
        "summary": summary,
    }
    (out / "summary.json").write_text(json.dumps(meta, indent=2) + "\n")
    print(json.dumps(summary, indent=2))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--method", action="append", dest="methods", help="method spec (repeatable); default paper-ga and pygad")
    parser.add_argument("--seeds", type=int, default=10, help="seeds 0 .. N-1 (default 10)")
    parser.add_argument("--max-generations", type=int, default=20000)
    parser.add_argument("--out", type=Path, default=Path("results/ga-reliability"))
    parser.add_argument("--summarise-only", action="store_true", help="only rebuild summary.json from OUT/runs.csv")
    args = parser.parse_args(argv)
    if args.summarise_only:
        rows = read_rows(args.out / "runs.csv")
        write_summary(args.out, rows, source=f"summarised from the {len(rows)} rows of runs.csv")
        return 0
    methods = args.methods or ["paper-ga", "pygad"]
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    rows = []
    with open(args.out / "runs.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        for spec in methods:
            for seed in range(args.seeds):
                row = run_one(spec, seed, args.max_generations)
                rows.append(row)
                writer.writerow(row)
                handle.flush()
                print(f"{spec} seed {seed}: {row['status']} Delta {row['delta']:.3g} after {row['generations']} generations", flush=True)
    write_summary(
        args.out,
        rows,
        command=" ".join(sys.argv),
        started_utc=started,
        finished_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        max_generations=args.max_generations,
        seeds=list(range(args.seeds)),
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
