"""``scipy-root``: :func:`scipy.optimize.root` (MINPACK) on the square system r(z) = 0.

The residual has n + 6 components (n lengths, 3 forces, 3 moments) in the 6 + n unknowns, so the
system is square and a root finder applies directly, with the problem's analytic Jacobian.
``algorithm`` "hybr" (default) is MINPACK's modified Powell hybrid method (hybrj), "lm" its
Levenberg-Marquardt (lmder). Neither knows the bounds: an answer outside the box, or with a
negative tension, is a root of the equations but not an answer, and the judge says so.

Starts are the shared start policy of :mod:`methods.core.local`, with 20 restarts by default: from
the centre of the box the root reached often lies outside it. One iteration is one Jacobian
evaluation (hybr updates its Jacobian by Broyden steps between two evaluations, lm evaluates it
once per outer iteration). At the iteration cap the solver is stopped at its next Jacobian
request, at the deadline at its next evaluation; the answer is then the best point seen. The
method's own stop rule: scipy's success, or hybr's stop at a step below ``xtol`` (no further
improvement possible) at an answer within the method's tolerance (:meth:`Method.stalled_status`).

A problem with sensors (``problem.measurements``, docs/sensors.md) has more equations than
unknowns, which a square-system root finder cannot take: such a run (and a tracked step) is
refused, status ``failed`` with a one-line message naming the problem (``square_only``,
:meth:`methods.core.local.LocalMethod.refusal`).
"""

from __future__ import annotations

import numpy as np

from problem.dk import DKProblem

from .core.base import CONVERGED, FAILED, Outcome, Param, Progress
from .core.local import EPS, ROOT_FINDER_RESTARTS, LocalMethod, metered_callbacks

#: hybr's status for a step below xtol with no further improvement possible: converged when the
#: answer meets the method's tolerance (Method.stalled_status)
HYBR_STALLED = 3


class ScipyRoot(LocalMethod):
    name = "scipy-root"
    summary = "scipy.optimize.root (MINPACK hybr, or lm) on the square system with the analytic Jacobian"
    iteration_meaning = "Jacobian evaluations"
    default_max_iterations = 200
    square_only = True
    params = {
        "restarts": ROOT_FINDER_RESTARTS,
        "algorithm": Param("hybr", "MINPACK method: Powell hybrid 'hybr' or Levenberg-Marquardt 'lm'", ("hybr", "lm")),
        "xtol": Param(1e-15, "relative tolerance on the step (both algorithms)", low=EPS, high=1.0),
    }

    def solve_from(self, problem: DKProblem, z0: np.ndarray, progress: Progress) -> Outcome:
        from scipy.optimize import root  # ~0.6 s to import: only when a solve starts

        residual, jacobian = metered_callbacks(problem, progress, stop_in_residual=True)
        algorithm = self.config["algorithm"]
        options = {"xtol": self.config["xtol"]}
        if algorithm == "lm":
            options.update(ftol=EPS, gtol=EPS)
        try:
            result = root(residual, z0, jac=jacobian, method=algorithm, options=options)
        except progress.Stop:
            return progress.outcome(f"stopped at {progress.stop_reason}")
        if result.success:
            status = CONVERGED
        elif algorithm == "hybr" and result.status == HYBR_STALLED:
            status = self.stalled_status(problem, result.x, progress)
        else:
            status = FAILED
        return progress.outcome(result.message, status=status, z=result.x)
