"""Statics at a fixed pose: the tension distribution within the tension limits, with cvxpy.

``min ||W f + w_g||  s.t.  f_min <= f <= f_max`` is compiled once per robot as a parametrised
(DPP) problem and re-solved for every pose. A zero optimum certifies that the pose is an
equilibrium with admissible tensions; when n < 6 the optimum is unique only if W has full rank.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from . import model
from .robot import Robot


@dataclass(frozen=True)
class TensionDistribution:
    """Result at one pose: the best admissible tensions and the wrench they leave unbalanced."""

    tensions: np.ndarray
    residual: float  # ||W f + w_g|| (N and N m mixed, as in the paper's Delta)
    certified: bool  # residual <= the solver's tolerance
    status: str


class TensionSolver:
    """Parametrised cvxpy problem for one robot; :meth:`solve` only updates the parameters."""

    def __init__(self, robot: Robot, tolerance: float = 1e-7):
        n = robot.n_cables
        self.robot = robot
        self.tolerance = tolerance
        self._w = cp.Parameter((6, n), name="W")
        self._wg = cp.Parameter(6, name="w_g")
        self._f = cp.Variable(n, name="f")
        objective = cp.Minimize(cp.norm(self._w @ self._f + self._wg))
        limits = [self._f >= robot.tension_min, self._f <= robot.tension_max]
        self._problem = cp.Problem(objective, limits)
        if not self._problem.is_dpp():
            raise RuntimeError("the tension problem must be DPP to be compiled once")

    def solve(self, pose: np.ndarray) -> TensionDistribution:
        """Best tensions within the limits at ``pose`` = [X, Y, Z, theta, phi, psi]."""
        w, w_g = model.wrench(self.robot, np.asarray(pose, dtype=float))
        self._w.value, self._wg.value = w, w_g
        self._problem.solve(solver=cp.CLARABEL)
        f = self._f.value
        if f is None:
            return TensionDistribution(np.full(self.robot.n_cables, np.nan), np.inf, False, self._problem.status)
        f = np.clip(f, self.robot.tension_min, self.robot.tension_max)
        residual = float(np.linalg.norm(w @ f + w_g))
        return TensionDistribution(f, residual, residual <= self.tolerance, self._problem.status)
