"""``ekf``: an extended Kalman filter on the measurement model of problem/sensors.py, for tracking
(issue 24 item 5; docs/sensors.md, "Tracking with sensors").

The state is z = [X, theta, phi, psi, f]. Prediction: the previous step's estimate, its
covariance grown by the process noise Q = diag(``process_position``^2 (m), ``process_angle``^2
(rad), (``process_tension`` m g)^2 (N)), a random walk of that size per step (by default 1 cm,
10 mrad and 0.05 m g: about the bundled moves' 3 mm and 4 mrad per step, and more, since a filter
that expects less motion than there is lags behind it; slower moves filter better with smaller
values). Update: the step's weighted measurements (every reading over its sigma, the balance
weighted as exact), by the iterated form of the EKF's update (the balance is far too nonlinear
in the tensions and angles for one linearisation): the maximum a posteriori estimate, the
minimum of

    |U (z - z_pred)|^2 + r_w(z) . r_w(z),   U^T U = P_pred^-1,

by the projected Levenberg-Marquardt of ``wls`` on the stacked rows, then the covariance
P = (P_pred^-1 + J^T J)^-1, J the weighted Jacobian at the estimate. Tracking's step 0 and a
single case have no previous estimate: the prior is uninformative (U = 0), so the update is the
weighted least-squares estimate wls finds, and so is every step of a problem without sensors,
which has no noise model to filter with. One iteration is one Jacobian evaluation.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from problem.dk import DKProblem
from problem.robot import Robot
from problem.sensors import Measurements

from .core.base import Budget, Param
from .core.local import Stepper
from .wls import WeightedLeastSquares


class PriorProblem:
    """A problem with prior rows U (z - mean) above its own residual; everything else (robot,
    lengths, bounds, measurements, counts) is the problem's own, so the judge sees the problem
    without the prior."""

    def __init__(self, problem: DKProblem, mean: np.ndarray, root_information: np.ndarray):
        self._problem, self._mean, self._root = problem, mean, root_information

    def __getattr__(self, name: str) -> Any:
        return getattr(self._problem, name)

    def residual(self, z: np.ndarray) -> np.ndarray:
        return np.concatenate([self._root @ (z - self._mean), self._problem.residual(z)])

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        return np.vstack([self._root, self._problem.jacobian(z)])


def root_information(covariance: np.ndarray) -> np.ndarray:
    """U with U^T U = covariance^-1 (an upper Cholesky factor of the information matrix)."""
    information = np.linalg.inv(covariance)
    return np.linalg.cholesky((information + information.T) / 2).T


class ExtendedKalmanFilter(WeightedLeastSquares):
    name = "ekf"
    summary = "extended Kalman filter for tracking with sensors (prediction: the previous estimate; iterated update)"
    iteration_meaning = "Levenberg-Marquardt iterations of the update (one Jacobian evaluation each)"
    #: a filter: its estimate carries information from step to step (the tracking report says so)
    filters = True
    params = {
        **WeightedLeastSquares.params,
        "process_position": Param(1e-2, "process noise: standard deviation of the position's change per step (m)",
                                  low=1e-12, high=1e3),
        "process_angle": Param(1e-2, "process noise: standard deviation of each angle's change per step (rad)",
                               low=1e-12, high=1e3),
        "process_tension": Param(5e-2, "process noise: standard deviation of each tension's change per step (m g)",
                                 low=1e-12, high=1e3),
    }

    def process_noise(self, robot: Robot) -> np.ndarray:
        """Q, the covariance of the random walk per step (module docstring), shape (6 + n, 6 + n)."""
        c = self.config
        sd = [c["process_position"]] * 3 + [c["process_angle"]] * 3 + [c["process_tension"] * robot.weight] * (
            robot.n_unknowns - 6)
        return np.diag(np.square(sd))

    def stepper(self, robot: Robot, budget: Budget | None = None) -> Stepper:
        """The filter along one trajectory: each call predicts from the previous estimate and its
        covariance (kept between calls) and updates by the step's measurements (module docstring)."""
        self._prepare(robot)
        budget = budget or Budget()
        q = self.process_noise(robot)
        state: dict[str, np.ndarray | None] = {"covariance": None}

        def step(lengths: np.ndarray, previous: np.ndarray, measurements: Measurements | None = None
                 ) -> tuple[np.ndarray, float]:
            problem = DKProblem(robot, lengths, measurements=measurements)
            progress = self._meter(problem, budget)
            covariance = state["covariance"]
            mean = np.asarray(previous, dtype=float)
            root = np.zeros((0, robot.n_unknowns)) if covariance is None else root_information(covariance + q)
            outcome = self.solve_from(PriorProblem(problem, mean, root), mean, progress)
            z = np.asarray(outcome.z if outcome.z is not None else progress.best_z, dtype=float)
            if measurements is not None and np.all(np.isfinite(z)):
                jac = problem.jacobian(z)
                state["covariance"] = np.linalg.pinv(root.T @ root + jac.T @ jac)
            return z, progress.elapsed()

        return step
