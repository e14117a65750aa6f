"""The direct-kinematics problem object every method solves: robot + given lengths + bounds.

It is the only door to the equations a method uses, and it counts every evaluation so that
methods can be compared by function evaluations as well as by time (the model: docs/model.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from . import model, sensors
from .errors import LengthsError
from .robot import Bounds, Robot


@dataclass
class EvaluationCounts:
    """How often the equations were evaluated.

    ``nfev`` counts residual evaluations (one per single call, one per row of a batch, plus
    those compiled code reported); ``njev`` counts Jacobian evaluations the same way.
    """

    residual_calls: int = 0
    jacobian_calls: int = 0
    batch_rows: int = 0
    jacobian_rows: int = 0
    external_fev: int = 0
    external_jev: int = 0

    @property
    def nfev(self) -> int:
        return self.residual_calls + self.batch_rows + self.external_fev

    @property
    def njev(self) -> int:
        return self.jacobian_calls + self.jacobian_rows + self.external_jev


@dataclass(frozen=True)
class _Reach:
    """What the reachability checks need of a robot, computed once per robot: each cable's
    nearest and farthest span over the position box, anchor gaps and attachment spreads, and how
    much longer than its given length a cable's straight run from its anchor to its attachment
    can be (``span_factor`` times it plus ``span_extra``: 1 and 0 for ideal cables)."""

    nearest: np.ndarray
    farthest: np.ndarray
    gap: np.ndarray
    spread: np.ndarray
    span_factor: np.ndarray
    span_extra: np.ndarray


@lru_cache(maxsize=64)
def _reach(robot: Robot) -> _Reach:
    anchors, attachments = robot.anchors, robot.attachments
    lo, hi = robot.bounds.lower[:3], robot.bounds.upper[:3]
    corners = np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(3, -1).T
    reach = np.linalg.norm(attachments, axis=1)
    nearest = np.linalg.norm(np.maximum(0.0, np.maximum(lo - anchors, anchors - hi)), axis=1) - reach
    farthest = np.max(np.linalg.norm(corners[None] - anchors[:, None], axis=2), axis=1) + reach
    gap = np.linalg.norm(anchors[:, None] - anchors[None], axis=2)
    spread = np.linalg.norm(attachments[:, None] - attachments[None], axis=2)
    # a pulley's paid-out length lies within |A - D| - 2 r and |A - D| + (1 + 2 pi) r (free span
    # from the roller, plus at most a full turn); an elastic cable's is shorter than its stretched
    # length by at most the factor 1 + f_max / EA
    radii = np.zeros(robot.n_cables) if robot.pulleys is None else robot.pulleys.radii
    # (sagging cables stretch the same way; their sag only lengthens the cable a chord needs)
    stretching = robot.cables.stiffness is not None
    factor = 1 + robot.tension_max / robot.cables.stiffness if stretching else np.ones(robot.n_cables)
    nearest, farthest = (nearest - 2 * radii) / factor, farthest + (1 + 2 * np.pi) * radii
    return _Reach(nearest, farthest, gap, spread, factor, 2 * radii)


def validate_lengths(robot: Robot, lengths: Any) -> np.ndarray:
    """Check cable lengths for a robot.

    Checks the count, NaN/inf, positivity, and two necessary reachability conditions: each
    cable's length lies between the nearest and farthest distance from its anchor to where its
    attachment can be (position box grown by |B_i|), and every pair of cables can span the
    distance between their anchors (|P_i - P_j| <= l_i + l_j + |B_i - B_j|).

    Parameters
    ----------
    robot : Robot
        The robot the lengths are for.
    lengths : array_like
        One length per cable (m).

    Returns
    -------
    numpy.ndarray
        The lengths as floats, shape (n,).

    Raises
    ------
    LengthsError
        Naming the first problem found.
    """
    try:
        arr = np.asarray(lengths, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise LengthsError(f"cable lengths must be numbers, got {lengths!r}") from None
    n = robot.n_cables
    if arr.size != n:
        raise LengthsError(f"robot '{robot.name}' has {n} cables but {arr.size} lengths were given")
    invalid = np.flatnonzero(~(np.isfinite(arr) & (arr > 0)))
    if invalid.size:
        i = int(invalid[0])
        if not np.isfinite(arr[i]):
            raise LengthsError(f"cable length l{i + 1} is {arr[i]}; lengths must be finite numbers")
        raise LengthsError(f"cable length l{i + 1} = {arr[i]} must be positive")
    reach = _reach(robot)
    out_of_reach = np.flatnonzero((arr > reach.farthest + 1e-9) | (arr < reach.nearest - 1e-9))
    if out_of_reach.size:
        i = out_of_reach[0]
        raise LengthsError(
            f"cable length l{i + 1} = {arr[i]:g} m is unreachable: with the platform in its position box "
            f"the cable spans {max(reach.nearest[i], 0.0):.4g} to {reach.farthest[i]:.4g} m"
        )
    run = arr * reach.span_factor + reach.span_extra  # the longest straight run each cable can have
    too_short = np.argwhere(np.triu(run[:, None] + run[None] + reach.spread < reach.gap - 1e-9, k=1))
    if too_short.size:
        i, j = too_short[0]
        raise LengthsError(
            f"cable lengths l{i + 1} = {arr[i]:g} and l{j + 1} = {arr[j]:g} m are unreachable: "
            f"their anchors are {reach.gap[i, j]:.4g} m apart"
        )
    return arr


class DKProblem:
    """Find z = [X, angles, tensions] with r(z; lengths) = 0 inside ``bounds``.

    Methods see only this object: the robot, the given lengths and the bounds, never the truth.
    Every evaluation through it is counted (``nfev``, ``njev``).

    With ``measurements`` (sensors beyond the lengths, :mod:`problem.sensors`) the problem is
    the over-determined estimation problem: :meth:`residual` and :meth:`jacobian` (and the batch
    ones and Delta) are those of the weighted residual r_w of :func:`problem.sensors.weighted_residual`
    (every reading's difference over its sigma, then the balance weighted as exact), M + 6
    rows; a method minimises r_w . r_w. Without them everything is the square problem above.

    Parameters
    ----------
    robot : Robot
        The robot.
    lengths : array_like
        The given cable lengths (checked by :func:`validate_lengths`).
    bounds : Bounds, optional
        The box of admissible answers; default: the robot's.
    measurements : problem.sensors.Measurements, optional
        The other sensors' readings and every reading's sigma (the lengths' included).
    """

    def __init__(
        self, robot: Robot, lengths: Any, bounds: Bounds | None = None,
        measurements: sensors.Measurements | None = None,
    ):
        self.robot = robot
        self.lengths = validate_lengths(robot, lengths)
        self.bounds = bounds if bounds is not None else robot.bounds
        self.counts = EvaluationCounts()
        if measurements is not None:
            sensors.check_robot(robot, measurements.sensors)
        self.measurements = measurements

    @property
    def residual_size(self) -> int:
        """Rows of :meth:`residual`: n + 6, or M + 6 with measurements."""
        m = self.measurements
        return self.n_cables + 6 if m is None else m.size(self.n_cables) + 6

    @property
    def n_cables(self) -> int:
        return self.robot.n_cables

    @property
    def n_unknowns(self) -> int:
        return self.robot.n_unknowns

    @property
    def nfev(self) -> int:
        """Residual evaluations so far."""
        return self.counts.nfev

    @property
    def njev(self) -> int:
        """Jacobian evaluations so far."""
        return self.counts.njev

    def reset_counts(self) -> None:
        """Start counting from zero (:meth:`methods.core.base.Method.solve` does it before each run)."""
        self.counts = EvaluationCounts()

    def residual(self, z: np.ndarray) -> np.ndarray:
        """The residual at one point.

        Parameters
        ----------
        z : numpy.ndarray
            [X, angles, tensions], shape (6 + n,).

        Returns
        -------
        numpy.ndarray
            r(z), shape (n + 6,): length residuals, force balance, moment balance (with
            measurements r_w(z), shape (M + 6,)).
        """
        self.counts.residual_calls += 1
        if self.measurements is not None:
            return sensors.weighted_residuals(self.robot, z, self.lengths, self.measurements)
        return model.residual_at(self.robot, z, self.lengths)

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        """The analytic Jacobian at one point.

        Parameters
        ----------
        z : numpy.ndarray
            Shape (6 + n,).

        Returns
        -------
        numpy.ndarray
            dr/dz, shape (n + 6, 6 + n) (with measurements dr_w/dz, shape (M + 6, 6 + n), by AD).
        """
        self.counts.jacobian_calls += 1
        if self.measurements is not None:
            return sensors.weighted_jacobian(self.robot, z, self.lengths, self.measurements)
        return model.jacobian_at(self.robot, z, self.lengths)

    def _count_rows(self, population: np.ndarray, jacobians: bool = False) -> np.ndarray:
        """``population`` as a 2-D array, its rows counted as residual (or Jacobian) evaluations."""
        population = np.atleast_2d(population)
        if jacobians:
            self.counts.jacobian_rows += population.shape[0]
        else:
            self.counts.batch_rows += population.shape[0]
        return population

    def batch_residual(self, population: np.ndarray) -> np.ndarray:
        """Residuals of a whole population.

        Parameters
        ----------
        population : numpy.ndarray
            Shape (N, 6 + n).

        Returns
        -------
        numpy.ndarray
            Shape (N, n + 6) (with measurements (N, M + 6)); counted as N evaluations.
        """
        if self.measurements is not None:
            return sensors.weighted_residuals(self.robot, self._count_rows(population), self.lengths, self.measurements)
        return model.residuals(self.robot, self._count_rows(population), self.lengths)

    def batch_jacobian(self, population: np.ndarray) -> np.ndarray:
        """Jacobians of a whole population.

        Parameters
        ----------
        population : numpy.ndarray
            Shape (N, 6 + n).

        Returns
        -------
        numpy.ndarray
            Shape (N, n + 6, 6 + n) (with measurements (N, M + 6, 6 + n)); counted as N
            Jacobian evaluations.
        """
        if self.measurements is not None:
            rows = self._count_rows(population, jacobians=True)
            return np.stack([sensors.weighted_jacobian(self.robot, z, self.lengths, self.measurements) for z in rows])
        return model.jacobians(self.robot, self._count_rows(population, jacobians=True), self.lengths)

    def batch_delta(self, population: np.ndarray) -> np.ndarray:
        """Delta = r . r for every row of a population, by the compiled batched Delta
        (:func:`problem.model.compiled_deltas`, ~20x faster than the numpy residuals at N = 200).

        Parameters
        ----------
        population : numpy.ndarray
            Shape (N, 6 + n).

        Returns
        -------
        numpy.ndarray
            Shape (N,), non-finite values as inf; counted like :meth:`batch_residual` (with
            measurements r_w . r_w, by numpy).
        """
        if self.measurements is not None:
            r = self.batch_residual(population)
            d = np.einsum("ij,ij->i", r, r)
            return np.where(np.isfinite(d), d, np.inf)
        d = model.compiled_deltas(self.robot, self._count_rows(population), self.lengths)
        return np.where(np.isfinite(d), d, np.inf)

    def record_external(self, nfev: int = 0, njev: int = 0) -> None:
        """Count evaluations done by compiled code outside this object (e.g. CasADi's own
        Function calls inside IPOPT), as reported by that code's call counters.

        Parameters
        ----------
        nfev, njev : int
            Residual and Jacobian evaluations to add.
        """
        self.counts.external_fev += int(nfev)
        self.counts.external_jev += int(njev)

    def in_bounds(self, z: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether z lies in the problem's bounds, to within ``tol``.

        Parameters
        ----------
        z : numpy.ndarray
            Shape (6 + n,).
        tol : float
            How far outside still counts as inside.

        Returns
        -------
        bool
        """
        return self.bounds.contains(z, tol)
