"""``scipy-root``: :func:`scipy.optimize.root` (MINPACK) on the square system r(z) = 0.

The residual has n + 6 components (n lengths, 3 forces, 3 moments) in the 6 + n unknowns, so the
system is square and a root finder applies directly, with the problem's analytic Jacobian.
``algorithm`` "hybr" (default) is MINPACK's modified Powell hybrid method (hybrj), "lm" its
Levenberg-Marquardt (lmder). Neither knows the bounds: an answer outside the box, or with a
negative tension, is a root of the equations but not an answer, and the judge says so.

Starts are the shared start policy of :mod:`methods.local`, with 20 restarts by default: from
the centre of the box the root reached often lies outside it. One iteration is one Jacobian
evaluation (hybr updates its Jacobian by Broyden steps between two evaluations, lm evaluates it
once per outer iteration). At the iteration cap the solver is stopped at its next Jacobian
request, at the deadline at its next evaluation; the answer is then the best point seen.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import root

from problem.dk import DKProblem

from .base import CONVERGED, FAILED, Outcome, Param, Progress
from .local import MAX_RESTARTS, LocalMethod

#: scipy's smallest tolerance ('lm' refuses smaller ones)
EPS = float(np.finfo(float).eps)


class ScipyRoot(LocalMethod):
    name = "scipy-root"
    summary = "scipy.optimize.root (MINPACK hybr, or lm) on the square system with the analytic Jacobian"
    iteration_meaning = "Jacobian evaluations"
    default_max_iterations = 200
    params = {
        **LocalMethod.params,
        # the equations know no bounds: from the centre the nearest root often lies outside the box
        "restarts": Param(20, "extra seeded starts uniform in the bounds, tried after the first (until one is solved)",
                          low=0, high=MAX_RESTARTS),
        "algorithm": Param("hybr", "MINPACK method: Powell hybrid 'hybr' or Levenberg-Marquardt 'lm'", ("hybr", "lm")),
        "xtol": Param(1e-15, "relative tolerance on the step (both algorithms)", low=EPS, high=1.0),
    }

    def solve_from(self, problem: DKProblem, z0: np.ndarray, progress: Progress) -> Outcome:
        def residual(z: np.ndarray) -> np.ndarray:
            if time.perf_counter() >= progress.deadline and progress.should_stop():
                raise progress.Stop
            r = problem.residual(z)
            progress.offer(z, r @ r)
            return r

        def jacobian(z: np.ndarray) -> np.ndarray:
            if progress.should_stop():
                raise progress.Stop
            progress.iteration_done()
            return problem.jacobian(z)

        algorithm = self.config["algorithm"]
        options = {"xtol": self.config["xtol"]}
        if algorithm == "lm":
            options.update(ftol=EPS, gtol=EPS)
        try:
            result = root(residual, z0, jac=jacobian, method=algorithm, options=options)
        except progress.Stop:
            return progress.outcome(f"stopped at {progress.stop_reason}")
        return progress.outcome(result.message, status=CONVERGED if result.success else FAILED, z=result.x)
