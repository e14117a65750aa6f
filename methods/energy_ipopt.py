"""``energy-ipopt``: the realised equilibrium as the minimum of potential energy, with IPOPT.

min m g z_G(q) subject to |L_i(q)|^2 <= l_i^2 and the pose box (:class:`problem.energy.EnergyNLP`,
built once per robot in :meth:`setup` with the lengths as parameters). Tensions come from the
constraint multipliers, f_i = 2 lambda_i l_i, and slack cables get f_i = 0. Unlike the paper's
all-taut equations this also answers lengths at which a cable hangs slack, so success is judged
by the complementarity residual of :func:`problem.energy.complementarity_residual` (taut: length
residual; slack: only a stretch counts; wrench balance always): the method is ``slack_aware``.

Starts: the shared start policy of :mod:`methods.core.local` (``start``, ``restarts``), where the
deterministic start is :func:`problem.energy.hanging_start` (level, below the anchors' centroid,
no cable stretched). Every start is solved (a local minimum is not necessarily the lowest one);
the answer is the lowest-energy one among those that pass the judge, else the lowest-residual
one. One iteration is one IPOPT iteration, summed over the starts (one history point per
start); nfev / njev are IPOPT's own calls of the constraint function and its Jacobian.
"""

from __future__ import annotations

import numpy as np

from problem.dk import DKProblem
from problem.energy import EnergyNLP, EnergyResult, hanging_start
from problem.robot import Robot

from .core.base import (
    CONVERGED,
    FAILED,
    MAX_ITERATIONS,
    MAX_TOLERANCE,
    TIME_LIMIT,
    Method,
    MethodError,
    Outcome,
    Param,
    Progress,
)
from .core.local import START_PARAMS, start_points

_IPOPT_STATUS = {
    "Solve_Succeeded": CONVERGED,
    "Solved_To_Acceptable_Level": CONVERGED,
    "Maximum_Iterations_Exceeded": MAX_ITERATIONS,
    "Maximum_WallTime_Exceeded": TIME_LIMIT,
    "Maximum_CpuTime_Exceeded": TIME_LIMIT,
}
#: IPOPT's wall-time cap when the budget sets no time limit (s)
NO_TIME_LIMIT = 1e6


class EnergyIpopt(Method):
    name = "energy-ipopt"
    summary = (
        "minimum potential energy s.t. |L_i| <= l_i (slack cables allowed), CasADi/IPOPT, tensions from multipliers"
    )
    iteration_meaning = "IPOPT iterations, summed over the starts"
    default_max_iterations = 500  # a solve needs ~10-40
    cap_param = "max_iterations"
    tolerance = 1e-12
    slack_aware = True
    params = {
        **START_PARAMS,
        "ipopt_tol": Param(1e-12, "IPOPT's convergence tolerance (> 0)", low=1e-300, high=1.0),
        "tol": Param(
            1e-12,
            "converged when the square sum of the complementarity residual is below this",
            low=0.0,
            high=MAX_TOLERANCE,
        ),
    }

    def setup(self, robot: Robot) -> None:
        if robot.cables.sagging:  # the NLP's constraints and multipliers are straight cables' (problem/energy.py)
            raise MethodError(f"method '{self.name}' does not run on robot '{robot.name}': its constraints "
                              "|L_i| <= l_i are those of straight cables, and sagging cables' unknowns are H and V")
        self._nlp = EnergyNLP(robot, tol=self.config["ipopt_tol"])

    def run(self, problem: DKProblem, rng: np.random.Generator, progress: Progress) -> Outcome:
        with progress.paused():
            hanging = np.concatenate([hanging_start(problem.robot, problem.lengths), np.zeros(problem.n_cables)])
            starts = start_points(problem, rng, self.config, hanging)
        wall_cap = NO_TIME_LIMIT if progress.time_limit is None else min(progress.time_limit, NO_TIME_LIMIT)
        best: tuple[tuple[bool, float], EnergyResult] | None = None
        status = FAILED
        for start in starts:
            if best is not None and progress.should_stop():
                if best[0][0]:  # nothing solved yet: the limit is the verdict
                    status = progress.stop_reason
                break
            result = self._nlp.solve(problem.lengths, start[:6], max_iter=progress.left, max_wall_time=wall_cap)
            problem.record_external(result.nfev, result.njev)
            with progress.paused():
                judged = self.judge(problem, result.z)
            solved = result.solved and judged.judged_delta < self.tol
            rank = (not solved, result.energy if solved else judged.judged_delta)
            if best is None or rank < best[0]:
                best = (rank, result)
                status = _IPOPT_STATUS.get(result.status, FAILED)
            progress.offer(result.z, judged.judged_delta)
            progress.iteration_done(result.iterations)
        result = best[1]
        slack = int(np.sum(result.tensions == 0))
        message = f"IPOPT: {result.status}; energy {result.energy:.6g} J; {slack} slack cable(s)"
        return Outcome(result.z, status, message)
