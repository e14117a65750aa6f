"""``energy-ipopt``: the realised equilibrium as the minimum of potential energy, with IPOPT.

min m g z_G(q) subject to |L_i(q)|^2 <= l_i^2 and the pose box (:class:`problem.energy.EnergyNLP`,
built once per robot in :meth:`setup` with the lengths as parameters). Tensions come from the
constraint multipliers, f_i = 2 lambda_i l_i, and slack cables get f_i = 0. Unlike the paper's
all-taut equations this also answers lengths at which a cable hangs slack, so success is judged
by the complementarity residual of :func:`problem.energy.complementarity_residual` (taut: length
residual; slack: only a stretch counts; wrench balance always), via :meth:`Method.judge_residual`.

Starts: first :func:`problem.energy.hanging_start` (level, below the anchors' centroid, no cable
stretched), then ``restarts`` seeded poses uniform in the bounds. Every start is solved (a local
minimum is not necessarily the lowest one); the answer is the lowest-energy one among those that
pass the judge, else the lowest-residual one. One iteration is one IPOPT iteration, summed over
the starts; nfev / njev are IPOPT's own calls of the constraint function and its Jacobian.
"""

from __future__ import annotations

import math
import time

import numpy as np

from problem.dk import DKProblem
from problem.energy import EnergyNLP, EnergyResult, complementarity_residual, hanging_start
from problem.robot import Robot

from .base import CONVERGED, FAILED, MAX_ITERATIONS, TIME_LIMIT, Budget, Method, Param, RunOutcome
from .local import random_starts

#: IPOPT iteration cap per start when the budget sets none (a solve needs ~10-40)
DEFAULT_MAX_ITERATIONS = 500

_IPOPT_STATUS = {
    "Solve_Succeeded": CONVERGED,
    "Solved_To_Acceptable_Level": CONVERGED,
    "Maximum_Iterations_Exceeded": MAX_ITERATIONS,
    "Maximum_WallTime_Exceeded": TIME_LIMIT,
    "Maximum_CpuTime_Exceeded": TIME_LIMIT,
}


class EnergyIpopt(Method):
    name = "energy-ipopt"
    summary = "minimum potential energy s.t. |L_i| <= l_i (slack cables allowed), CasADi/IPOPT, tensions from multipliers"
    iteration_meaning = "IPOPT iterations, summed over the starts"
    tolerance = 1e-12
    params = {
        "restarts": Param(0, "extra seeded starts uniform in the pose bounds, after the hanging start", low=0),
        "ipopt_tol": Param(1e-12, "IPOPT's convergence tolerance", low=0.0),
        "tol": Param(1e-12, "success when the square sum of the complementarity residual is below this", low=0.0),
    }

    def setup(self, robot: Robot) -> None:
        self._nlp = EnergyNLP(robot, tol=self.config["ipopt_tol"])

    def judge_residual(self, problem: DKProblem, z: np.ndarray) -> np.ndarray:
        return complementarity_residual(problem.robot, z, problem.lengths)

    def run(self, problem: DKProblem, *, rng: np.random.Generator, budget: Budget, deadline: float) -> RunOutcome:
        starts = [hanging_start(problem.robot, problem.lengths)]
        starts += list(random_starts(problem, rng, self.config["restarts"])[:, :6])
        cap = budget.iteration_cap(DEFAULT_MAX_ITERATIONS)
        wall_cap = math.inf if budget.time_limit is None else budget.time_limit
        best: tuple[tuple[bool, float, float], EnergyResult] | None = None
        used, status, history, history_nfev = 0, FAILED, [], []
        for start in starts:
            if used >= cap or time.perf_counter() >= deadline:
                if best is not None and best[0][0]:  # nothing solved yet: the limit is the verdict
                    status = MAX_ITERATIONS if used >= cap else TIME_LIMIT
                break
            result = self._nlp.solve(problem.lengths, start, max_iter=cap - used, max_wall_time=min(wall_cap, 1e6))
            problem.record_external(result.nfev, result.njev)
            used += result.iterations
            judged = float(np.sum(np.square(self.judge_residual(problem, result.z))))
            rank = (not (result.solved and judged < self.tol), result.energy if judged < self.tol else judged, judged)
            if best is None or rank < best[0]:
                best = (rank, result)
                status = _IPOPT_STATUS.get(result.status, FAILED)
            history.append(best[0][2])
            history_nfev.append(problem.nfev)
        assert best is not None, "the hanging start is always tried"
        result = best[1]
        message = f"IPOPT: {result.status}; energy {result.energy:.6g} J; {int(np.sum(result.tensions == 0))} slack cable(s)"
        return RunOutcome(result.z, used, status, message, history, history_nfev)
