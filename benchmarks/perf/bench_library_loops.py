"""Each evolutionary library's own cost per evaluation, over the batched Delta it calls.

Every method runs on the paper case for about ``--evaluations`` residual evaluations with a stop
tolerance it cannot meet (so each run spends its whole budget), side by side in one process,
in interleaved rounds (the machine's load hits all alike). The problem times its own batched
Delta calls, so a run's time splits into the Delta's share and the library's loop: its overhead
per evaluation is (time - time in batch_delta) / nfev. Times are the process's CPU time
(``time.process_time``: on a shared machine the wall time also counts the waits for a core; the
runs are single-threaded, see :func:`benchmarks.harness.worker.limit_threads`), and the wall time per
evaluation is printed beside them. Medians over the rounds::

    python3 -m benchmarks.perf.bench_library_loops [--evaluations 10000] [--rounds 3]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Sequence

import numpy as np

from benchmarks.harness.worker import limit_threads
from methods.core.base import Budget
from methods.core.registry import make_method
from problem.dk import DKProblem
from problem.poses import PAPER_LENGTHS
from problem.robot import load_robot

#: (label, method, parameters, evaluations per iteration or None for an evaluation budget);
#: tol 0 / 1e-300 is a stop rule no run meets
LOOPS: tuple[tuple[str, str, dict, int | None], ...] = (
    ("paper-ga (pop 200)", "paper-ga", {"tol": 0.0}, 200),
    ("pygad (pop 200)", "pygad", {"tol": 1e-300}, 200),
    ("memetic-ga (pop 200)", "memetic-ga", {"tol": 0.0}, 210),
    ("cma-es (pop 10)", "cma-es", {"tol": 0.0}, None),
    ("cma-es (pop 200)", "cma-es", {"tol": 0.0, "population": 200}, None),
    ("scipy-de (150 members)", "scipy-de", {"tol": 0.0}, None),
    ("nevergrad NGOpt (batch 50)", "nevergrad", {"tol": 0.0}, None),
    ("nevergrad TwoPointsDE (batch 200)", "nevergrad", {"tol": 0.0, "optimizer": "TwoPointsDE", "batch": 200}, None),
)


class TimedProblem(DKProblem):
    """A DKProblem that adds up the CPU time spent in its batched Delta."""

    delta_time = 0.0

    def batch_delta(self, population: np.ndarray) -> np.ndarray:
        start = time.process_time()
        try:
            return super().batch_delta(population)
        finally:
            self.delta_time += time.process_time() - start


def measure(method: str, params: dict, per_iteration: int | None, evaluations: int) -> tuple[float, float, float, int]:
    """One run of about ``evaluations`` evaluations: (wall time, CPU time, CPU time in batch_delta, nfev)."""
    problem = TimedProblem(load_robot("paper"), PAPER_LENGTHS)
    if per_iteration is None:
        solver = make_method(method, **params, max_evaluations=evaluations)
        budget = Budget(max_iterations=evaluations)
    else:
        solver = make_method(method, **params)
        budget = Budget(max_iterations=evaluations // per_iteration - 1)
    solver.solve(problem, seed=0, budget=Budget(max_iterations=1))  # one-off set-up and imports outside
    problem.delta_time = 0.0
    cpu = time.process_time()
    solution = solver.solve(problem, seed=0, budget=budget)
    return solution.wall_time, time.process_time() - cpu, problem.delta_time, solution.nfev


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="library loop overhead per evaluation")
    parser.add_argument("--evaluations", type=int, default=10_000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    limit_threads()
    samples: dict[str, list[tuple[float, float, float, int]]] = {label: [] for label, *_ in LOOPS}
    for _ in range(args.rounds):
        for label, method, params, per_iteration in LOOPS:
            samples[label].append(measure(method, params, per_iteration, args.evaluations))
    header = ("nfev", "wall us/eval", "CPU us/eval", "Delta us/eval", "library us/eval")
    print(f"{'loop':<36}" + "".join(f"{name:>16}" for name in header))
    for label, runs in samples.items():
        wall = statistics.median(run[0] / run[3] for run in runs) * 1e6
        cpu = statistics.median(run[1] / run[3] for run in runs) * 1e6
        delta = statistics.median(run[2] / run[3] for run in runs) * 1e6
        own = statistics.median((run[1] - run[2]) / run[3] for run in runs) * 1e6
        nfev = int(statistics.median(run[3] for run in runs))
        print(f"{label:<36}{nfev:>16}{wall:>16.2f}{cpu:>16.2f}{delta:>16.2f}{own:>16.2f}")


if __name__ == "__main__":
    main()
