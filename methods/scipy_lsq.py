"""``scipy-lsq``: :func:`scipy.optimize.least_squares` on the problem's residual and analytic Jacobian.

'trf' (trust-region reflective) honours the bounds; 'lm' (MINPACK Levenberg-Marquardt) ignores
them, so its answer may leave the box and is then judged unsuccessful by :meth:`Method.solve`.
Tolerances are tight (1e-15 by default, at least the machine epsilon scipy requires) so that a
regular root is refined to Delta ~ 1e-30.

One iteration is one Jacobian evaluation (both algorithms evaluate the Jacobian once per outer
iteration, the first at the start point); at the iteration cap or the deadline the solver is
stopped at its next Jacobian request, and the answer is the best point seen so far.
"""

from __future__ import annotations

import numpy as np

from problem.dk import DKProblem

from .core.base import CONVERGED, FAILED, Outcome, Param, Progress
from .core.local import EPS, LocalMethod, metered_callbacks


class ScipyLeastSquares(LocalMethod):
    name = "scipy-lsq"
    summary = "scipy.optimize.least_squares with the analytic Jacobian ('trf' with bounds, or 'lm')"
    iteration_meaning = "outer iterations of least_squares (one Jacobian evaluation each)"
    default_max_iterations = 200  # a converging solve needs ~10-30
    cap_param = "max_iterations"
    params = {
        "algorithm": Param("trf", "least_squares method: 'trf' honours the bounds, 'lm' ignores them", ("trf", "lm")),
        "xtol": Param(1e-15, "tolerance on the step size", low=EPS, high=1.0),
        "ftol": Param(1e-15, "tolerance on the relative decrease of the cost", low=EPS, high=1.0),
        "gtol": Param(1e-15, "tolerance on the scaled gradient", low=EPS, high=1.0),
    }

    def solve_from(self, problem: DKProblem, z0: np.ndarray, progress: Progress) -> Outcome:
        residual, jacobian = metered_callbacks(problem, progress)
        from scipy.optimize import least_squares  # scipy.optimize costs ~0.6 s: only when a solve runs

        cfg = self.config
        bounds = (problem.bounds.lower, problem.bounds.upper) if cfg["algorithm"] == "trf" else (-np.inf, np.inf)
        try:
            result = least_squares(
                residual, z0, jac=jacobian, bounds=bounds, method=cfg["algorithm"],
                xtol=cfg["xtol"], ftol=cfg["ftol"], gtol=cfg["gtol"],
            )
        except progress.Stop:
            return progress.outcome(f"stopped at {progress.stop_reason}")
        return progress.outcome(result.message, status=CONVERGED if result.status > 0 else FAILED, z=result.x)
