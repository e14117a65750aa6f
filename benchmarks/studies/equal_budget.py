"""Equal-budget comparison of the evolutionary methods: the same cases, the same number of
residual evaluations for each.

paper-ga, pygad, memetic-ga, cma-es, scipy-de and nevergrad each get ``--budget`` residual
evaluations per run (the paper's own run used 11849 generations x 200 = 2.4 million), expressed
through each method's own cap:

* the GAs (paper-ga, pygad; population 200) get budget / 200 - 1 generations (generation 0 is the
  initial population); memetic-ga spends ~210 evaluations a generation (200 plus its
  Levenberg-Marquardt polish of 4 chromosomes every 10 generations), so it gets budget / 210 - 1;
* cma-es and scipy-de get ``max_evaluations`` = budget (they stop after the generation that
  reaches it) and an iteration cap that never binds first;
* nevergrad gets the budget as its optimiser's own budget, in batches of 200 (the GAs'
  population; NGOpt picks its algorithm by budget and batch size, see methods/nevergrad_ngopt.py).

Every method stops earlier when its own stop rule holds (best Delta < 1e-4, memetic-ga's 1e-20).
The runs go through the main runner (:func:`benchmarks.harness.runner.run_suite`) into one results folder
with its report, whose "Equal evaluation budget" section (benchmarks/report/sections/evaluations.py)
compares success rates and the best Delta against evaluations::

    python3 -m benchmarks.studies.equal_budget --budget 200000 --cases 11 --repeats 2 --out results/equal-budget
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence

from benchmarks.harness.runner import run_suite
from benchmarks.report import build_report
from benchmarks.suites.loading import MethodBudget, Suite, load_suite

#: the methods compared and how many residual evaluations one of their iterations costs
#: (None: the method takes an evaluation budget of its own)
EVALUATIONS_PER_ITERATION: dict[str, int | None] = {
    "paper-ga": 200,
    "pygad": 200,
    "memetic-ga": 210,
    "cma-es": None,
    "scipy-de": None,
    "nevergrad": None,
}
#: nevergrad's batch in this comparison: the GAs' population
NEVERGRAD_BATCH = 200


def method_budget(method: str, evaluations: int, repeats: int, time_limit: float) -> MethodBudget:
    """The budget that gives ``method`` about ``evaluations`` residual evaluations per run.

    Parameters
    ----------
    method : str
        One of :data:`EVALUATIONS_PER_ITERATION`.
    evaluations : int
        Residual evaluations per run.
    repeats : int
        Seeds per case.
    time_limit : float
        Wall-time safety net of one run (s).

    Returns
    -------
    MethodBudget
        Repeats, iteration cap, time limit and parameters of the method's runs.
    """
    per_iteration = EVALUATIONS_PER_ITERATION[method]
    if per_iteration is not None:
        return MethodBudget(repeats, max(evaluations // per_iteration - 1, 0), time_limit)
    params: dict[str, int] = {"max_evaluations": evaluations}
    if method == "nevergrad":
        params["batch"] = NEVERGRAD_BATCH
    return MethodBudget(repeats, evaluations, time_limit, params)


def equal_budget_suite(suite: Suite, evaluations: int, cases: int, repeats: int, time_limit: float) -> Suite:
    """``suite`` cut to its first ``cases`` cases, with equal-evaluation budgets for every method."""
    budgets = {name: method_budget(name, evaluations, repeats, time_limit) for name in EVALUATIONS_PER_ITERATION}
    default = MethodBudget(repeats, None, time_limit)
    return dataclasses.replace(
        suite, name=f"{suite.name}-equal-budget", cases=suite.cases[:cases], budgets=budgets, default_budget=default
    )


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python3 -m benchmarks.studies.equal_budget", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--budget", type=int, default=200_000, help="residual evaluations per run (paper: 2369800)")
    parser.add_argument("--suite", default="quick", help="suite whose cases are used (default: quick)")
    parser.add_argument("--cases", type=int, default=11, help="how many of the suite's cases (from the first)")
    parser.add_argument("--repeats", type=int, default=2, help="seeds per case and method")
    parser.add_argument("--time-limit", type=float, default=120.0, help="wall-time safety net of one run (s)")
    parser.add_argument("--methods", default=",".join(EVALUATIONS_PER_ITERATION), help="comma-separated subset")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (default: all cores)")
    parser.add_argument("--out", default="results/equal-budget", help="results folder")
    parser.add_argument("--resume", action="store_true", help="continue the runs of --out")
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    methods = [name for name in args.methods.split(",") if name]
    unknown = sorted(set(methods) - set(EVALUATIONS_PER_ITERATION))
    if unknown or args.budget < 1 or args.cases < 1 or args.repeats < 1 or not args.time_limit > 0:
        problem = f"unknown methods {', '.join(unknown)}" if unknown else "budget, cases and repeats must be >= 1"
        print(f"equal_budget: {problem}", file=sys.stderr)
        return 2
    suite = equal_budget_suite(load_suite(args.suite), args.budget, args.cases, args.repeats, args.time_limit)
    command = ["python3", "-m", "benchmarks.studies.equal_budget", *(argv if argv is not None else sys.argv[1:])]
    folder = run_suite(suite, methods, out=args.out, jobs=args.jobs, resume=args.resume, command=command)
    build_report(folder)
    print(folder)
    return 0


if __name__ == "__main__":
    sys.exit(main())
