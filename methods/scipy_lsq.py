"""``scipy-lsq``: :func:`scipy.optimize.least_squares` on the problem's residual and analytic Jacobian.

'trf' (trust-region reflective) honours the bounds; 'lm' (MINPACK Levenberg-Marquardt) ignores
them, so its answer may leave the box and is then judged unsuccessful by :meth:`Method.solve`.
Tolerances are tight (1e-15 by default) so that a regular root is refined to Delta ~ 1e-30.

One iteration is one Jacobian evaluation (both algorithms evaluate the Jacobian once per outer
iteration, the first at the start point); the iteration cap and the deadline are enforced by
stopping the solver at the next Jacobian request, returning the best point seen so far.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.optimize import least_squares

from problem.dk import DKProblem

from .base import CONVERGED, FAILED, MAX_ITERATIONS, TIME_LIMIT, Param
from .local import LocalMethod, LocalRun

#: cap on iterations when the budget sets none (a converging solve needs ~10-30)
DEFAULT_MAX_ITERATIONS = 200


class _Stop(Exception):
    """Raised inside the solver's callbacks to end it at the iteration cap or the deadline."""

    def __init__(self, status: str):
        super().__init__(status)
        self.status = status


class _Tracker:
    """Wraps the problem's residual/Jacobian: keeps the best point, counts iterations (Jacobian
    requests), records the best Delta per iteration, and stops the solver when a limit is hit."""

    def __init__(self, problem: DKProblem, max_iterations: int, deadline: float):
        self.problem = problem
        self.max_iterations = max_iterations
        self.deadline = deadline
        self.best_z: np.ndarray | None = None
        self.best_delta = math.inf
        self.iterations = 0
        self.history: list[float] = []
        self.history_nfev: list[int] = []

    def residual(self, z: np.ndarray) -> np.ndarray:
        r = self.problem.residual(z)
        delta = float(r @ r)
        if delta < self.best_delta:
            self.best_z, self.best_delta = np.array(z, dtype=float), delta
        return r

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        if self.iterations >= self.max_iterations:
            raise _Stop(MAX_ITERATIONS)
        if time.perf_counter() >= self.deadline:
            raise _Stop(TIME_LIMIT)
        self.iterations += 1
        self.history.append(self.best_delta)
        self.history_nfev.append(self.problem.nfev)
        return self.problem.jacobian(z)


class ScipyLeastSquares(LocalMethod):
    name = "scipy-lsq"
    summary = "scipy.optimize.least_squares with the analytic Jacobian ('trf' with bounds, or 'lm')"
    iteration_meaning = "outer iterations of least_squares (one Jacobian evaluation each)"
    params = {
        **LocalMethod.params,
        "algorithm": Param("trf", "least_squares method: 'trf' honours the bounds, 'lm' ignores them", ("trf", "lm")),
        "xtol": Param(1e-15, "tolerance on the step size", low=0.0),
        "ftol": Param(1e-15, "tolerance on the relative decrease of the cost", low=0.0),
        "gtol": Param(1e-15, "tolerance on the scaled gradient", low=0.0),
    }

    def solve_from(
        self, problem: DKProblem, z0: np.ndarray, *, max_iterations: int | None, deadline: float
    ) -> LocalRun:
        cap = DEFAULT_MAX_ITERATIONS if max_iterations is None else max_iterations
        tracker = _Tracker(problem, cap, deadline)
        algorithm = self.config["algorithm"]
        bounds = (problem.bounds.lower, problem.bounds.upper) if algorithm == "trf" else (-np.inf, np.inf)
        tolerances = {key: self.config[key] for key in ("xtol", "ftol", "gtol")}
        try:
            result = least_squares(
                tracker.residual, z0, jac=tracker.jacobian, bounds=bounds, method=algorithm, **tolerances
            )
        except _Stop as stop:
            z = tracker.best_z if tracker.best_z is not None else np.asarray(z0, dtype=float)
            return LocalRun(z, tracker.iterations, stop.status, f"stopped at {stop.status}", tracker.history, tracker.history_nfev)
        status = CONVERGED if result.status > 0 else FAILED
        return LocalRun(result.x, tracker.iterations, status, result.message, tracker.history, tracker.history_nfev)
