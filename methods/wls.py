"""``wls``: weighted least squares by projected Levenberg-Marquardt, the reference estimator of a
case with sensors (docs/sensors.md).

It minimises r . r of the problem's residual: with measurements the weighted residual of
:mod:`problem.sensors` (each reading's difference over its sigma, the balance weighted as exact),
so the answer is the weighted least-squares estimate; without, the square direct-kinematics
residual, where it is a damped Gauss-Newton root finder. Each iteration solves the damped normal
equations (J^T J + lambda D) s = -J^T r, D the diagonal of J^T J (Marquardt's scaling, so metres,
radians and newtons weigh alike), in the unknowns that no bound holds back (one at its bound
whose descent leads out of the box stays), projects z + s onto the bounds (the tensions' >= 0
among them) and keeps the point if r . r dropped, then lowering lambda; else it raises lambda and
tries again.
It stops, converged, once a full Gauss-Newton step could take off r . r less than ``gtol`` times
what would remain (|P r|^2 against r . r - |P r|^2, P the projection on the range of J's columns
of the unknowns a bound does not hold back: :func:`problem.sensors.gauss_newton_decrease`, the
judge's criterion with measurements), or once
an accepted step moves z by less than ``xtol`` (relative): at a root of a square problem nothing
remains and the steps shrink to rounding. When no damping gives a decrease it has stalled,
converged if the judge finds the answer solved. One iteration is one Jacobian evaluation.
"""

from __future__ import annotations

import numpy as np

from problem.dk import DKProblem
from problem.sensors import blocked_unknowns, gauss_newton_decrease

from .core.base import CONVERGED, FAILED, Outcome, Param, Progress
from .core.local import EPS, LocalMethod, metered_callbacks

#: damping beyond which no step is tried any more (the step is then below rounding)
MAX_DAMPING = 1e16
#: how lambda changes after a rejected and after an accepted step
RAISE, LOWER = 4.0, 1 / 3


def damped_step(jac: np.ndarray, r: np.ndarray, damping: float, blocked: np.ndarray) -> np.ndarray:
    """The Levenberg-Marquardt step solving (J^T J + damping D) s = -J^T r in the unknowns not
    ``blocked`` (the others stay: a step into their bound would be clipped back and stall),
    D = diag(J^T J) (entries below 1e-12 of the largest raised to it, so D stays positive)."""
    free = jac[:, ~blocked]
    normal = free.T @ free
    scale = np.diag(normal).copy()
    scale = np.maximum(scale, 1e-12 * max(float(scale.max(initial=0.0)), 1.0))
    step = np.zeros(jac.shape[1])
    step[~blocked] = np.linalg.solve(normal + damping * np.diag(scale), -(free.T @ r))
    return step


class WeightedLeastSquares(LocalMethod):
    name = "wls"
    summary = "weighted least squares (projected Levenberg-Marquardt) on the sensor-weighted residual"
    iteration_meaning = "Levenberg-Marquardt iterations (one Jacobian evaluation each)"
    default_max_iterations = 200  # a converging solve needs ~10-60
    cap_param = "max_iterations"
    #: the judge's bound on Delta (no sensors) or on the chi-square a Gauss-Newton step could remove
    tolerance = 1e-10
    params = {
        "gtol": Param(1e-14, "stop when a Gauss-Newton step could take off r.r less than gtol times what would remain",
                      low=EPS, high=1.0),
        "xtol": Param(1e-15, "stop when an accepted step moves z by less than xtol * (xtol + |z|)", low=EPS, high=1.0),
        "damping": Param(1e-3, "first Levenberg-Marquardt damping lambda (relative to diag(J^T J))", low=0.0, high=1e6),
    }

    def solve_from(self, problem: DKProblem, z0: np.ndarray, progress: Progress) -> Outcome:
        residual, jacobian = metered_callbacks(problem, progress)
        lower, upper = problem.bounds.lower, problem.bounds.upper
        z = np.clip(np.asarray(z0, dtype=float), lower, upper)
        damping = self.config["damping"]
        try:
            r = residual(z)
            while True:
                jac = jacobian(z)  # ends the solve (progress.Stop) at the cap or the deadline
                cost = float(r @ r)
                if not np.all(np.isfinite(jac)):
                    return progress.outcome("non-finite Jacobian", status=FAILED, z=z)
                blocked = blocked_unknowns(jac, r, z, problem.bounds)
                decrease = gauss_newton_decrease(jac, r, blocked)
                if decrease <= self.config["gtol"] * (cost - decrease):
                    return progress.outcome("a Gauss-Newton step would remove no more of r.r", status=CONVERGED, z=z)
                while damping <= MAX_DAMPING:
                    trial = np.clip(z + damped_step(jac, r, damping, blocked), lower, upper)
                    r_trial = residual(trial)
                    if float(r_trial @ r_trial) < cost:
                        moved = np.linalg.norm(trial - z)
                        z, r, damping = trial, r_trial, damping * LOWER
                        if moved <= self.config["xtol"] * (self.config["xtol"] + np.linalg.norm(z)):
                            return progress.outcome("the step is below xtol", status=CONVERGED, z=z)
                        break
                    damping = max(damping * RAISE, 1e-12)
                else:
                    status = self.stalled_status(problem, z, progress)
                    return progress.outcome("no damped step decreases r.r", status=status, z=z)
        except progress.Stop:
            return progress.outcome(f"stopped at {progress.stop_reason}")
