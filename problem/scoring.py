"""Judging and scoring an answer z: the one verdict on an answer, errors against a truth, and the
stability of an equilibrium.

Two words, two meanings, used everywhere:

* **converged**: the method's own stop rule, verified by :func:`verdict` (the judged residual
  below the method's tolerance, inside the bounds, no pushing cable);
* **success**: the true pose reached (:func:`true_pose_reached`: position within
  POSITION_TOLERANCE, orientation within ORIENTATION_TOLERANCE, feasible); only a case with a
  known truth has it.

Orientation is compared by the rotation angle of R_true^T R, so Euler aliases score 0.
Stability, in each cable model's own physics (docs/model.md, "Stability"):

* inextensible cables (ideal, or on pulleys): the Hessian of the Lagrangian m g z_G(q) + sum_i
  f_i l_i(q) (q = the 6 pose coordinates) restricted to the null space of the n x 6 length
  Jacobian dl/dq must be positive definite (a strict minimum of potential energy at fixed cable
  lengths);
* elastic and sagging cables: the pose is free, and the Hessian of the total potential energy
  U(q) (platform, plus each cable's elastic and, sagging, gravitational energy at its given
  unstrained length) must be positive definite. It is -T(q)^T dW/dq, W the wrench rows of the
  residual with each cable's forces eliminated through its own rows (the Schur complement of
  the residual's Jacobian) and T(q) the map from q's rates to (velocity, angular velocity): at
  an equilibrium dU/dq = -T^T W vanishes, so this is U's Hessian exactly (:func:`energy_hessian`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import equations, model, sensors
from .energy import complementarity_residual
from .ops import NumpyOps
from .robot import Bounds, Robot

#: ``success`` tolerances against the true pose: position (m) and orientation (rad)
POSITION_TOLERANCE = 1e-3
ORIENTATION_TOLERANCE = 1e-3
#: how far (in the units of z) an answer may lie outside its bounds and still count as inside
BOUNDS_TOLERANCE = 1e-9

STABLE = "stable"
UNSTABLE = "unstable"
DEGENERATE = "degenerate"


def position_error(z: np.ndarray, z_true: np.ndarray) -> float:
    """Distance between two platform positions.

    Parameters
    ----------
    z, z_true : numpy.ndarray
        The answer and the truth, shape (>= 3,).

    Returns
    -------
    float
        Euclidean distance of the positions X (m).
    """
    return float(np.linalg.norm(np.asarray(z)[:3] - np.asarray(z_true)[:3]))


def rotation_angles(rot: np.ndarray, references: np.ndarray) -> np.ndarray:
    """Angles of the relative rotations R_ref^T R.

    Parameters
    ----------
    rot : numpy.ndarray
        One rotation matrix R, shape (3, 3).
    references : numpy.ndarray
        Rotation matrices R_ref, shape (N, 3, 3).

    Returns
    -------
    numpy.ndarray
        Shape (N,), rotation angles in [0, pi] (rad).
    """
    rel = np.einsum("nji,jk->nik", references, rot)
    skew = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0], rel[:, 1, 0] - rel[:, 0, 1]], -1)
    return np.arctan2(np.linalg.norm(skew, axis=-1) / 2, (np.trace(rel, axis1=1, axis2=2) - 1) / 2)


def orientation_error(z: np.ndarray, z_true: np.ndarray) -> float:
    """Orientation error of an answer.

    Parameters
    ----------
    z, z_true : numpy.ndarray
        The answer and the truth, shape (>= 6,).

    Returns
    -------
    float
        Rotation angle of R_true^T R in [0, pi] (rad); 0 for Euler aliases of one rotation.
    """
    rot = model.rotation_matrix(np.asarray(z, dtype=float)[3:6])
    return float(rotation_angles(rot, model.rotation_matrix(np.asarray(z_true, dtype=float)[None, 3:6]))[0])


def tension_error(z: np.ndarray, z_true: np.ndarray) -> float:
    """Tension error of an answer.

    Parameters
    ----------
    z, z_true : numpy.ndarray
        The answer and the truth, shape (6 + n,).

    Returns
    -------
    float
        Largest absolute tension difference (N).
    """
    return float(np.max(np.abs(np.asarray(z)[6:] - np.asarray(z_true)[6:])))


def is_feasible(robot: Robot, z: np.ndarray, tol: float = BOUNDS_TOLERANCE) -> bool:
    """Whether z is a physically admissible answer of ``robot``.

    Parameters
    ----------
    robot : Robot
        The robot whose bounds apply.
    z : numpy.ndarray
        The answer [X, angles, tensions].
    tol : float
        How far z may lie outside the bounds.

    Returns
    -------
    bool
        Finite and inside the bounds (position box, angle limits, tension limits, so tensions >= 0).
    """
    z = np.asarray(z, dtype=float)
    return bool(np.all(np.isfinite(z)) and robot.bounds.contains(z, tol) and np.all(pulls(robot, z) >= -tol))


def pulls(robot: Robot, z: np.ndarray) -> np.ndarray:
    """The entries of z that no cable may make negative: the tensions, or a sagging robot's
    horizontal forces H (its vertical forces V may have either sign), shape (n,)."""
    return np.asarray(z)[6 : 6 + robot.n_cables]


def at_true_pose(position: float, orientation: float) -> bool:
    """Whether an answer lies at the true pose: both errors within the success tolerances.

    Parameters
    ----------
    position, orientation : float
        :func:`position_error` (m) and :func:`orientation_error` (rad) against the truth.

    Returns
    -------
    bool
        ``position <= POSITION_TOLERANCE`` and ``orientation <= ORIENTATION_TOLERANCE``.
    """
    return bool(position <= POSITION_TOLERANCE and orientation <= ORIENTATION_TOLERANCE)


def true_pose_reached(position: float, orientation: float, feasible: bool) -> bool:
    """The benchmark's ``success``: the true pose reached by a feasible answer.

    Parameters
    ----------
    position, orientation : float
        :func:`position_error` (m) and :func:`orientation_error` (rad) against the truth.
    feasible : bool
        :func:`is_feasible` of the answer.

    Returns
    -------
    bool
        Both errors within POSITION_TOLERANCE and ORIENTATION_TOLERANCE, and feasible.
    """
    return bool(feasible and at_true_pose(position, orientation))


@dataclass(frozen=True)
class Verdict:
    """The judgement of one answer, from one evaluation of its residual (see :func:`verdict`).

    ``delta`` is the paper's Delta = r . r; ``judged_delta`` the square sum of the residual the
    answer is judged by (equal to ``delta`` unless slack-aware); ``length_residual`` and
    ``wrench_residual`` the norms of r's length and balance parts; ``solved`` says whether
    ``judged_delta < tolerance`` with the answer inside the bounds and no negative tension.
    """

    delta: float
    judged_delta: float
    length_residual: float
    wrench_residual: float
    in_bounds: bool
    tensions_admissible: bool
    tolerance: float

    @property
    def solved(self) -> bool:
        return self.judged_delta < self.tolerance and self.in_bounds and self.tensions_admissible


def verdict(
    robot: Robot,
    z: np.ndarray,
    lengths: np.ndarray,
    tol: float,
    *,
    slack_aware: bool = False,
    bounds: Bounds | None = None,
    measurements: sensors.Measurements | None = None,
) -> Verdict:
    """Judge the answer ``z`` for the cable ``lengths``: its residual is evaluated once.

    Parameters
    ----------
    robot : Robot
        The robot.
    z : numpy.ndarray
        The answer [X, angles, tensions], shape (6 + n,); a malformed or non-finite z gets an
        infinite Delta and is never solved.
    lengths : numpy.ndarray
        The given cable lengths, shape (n,).
    tol : float
        The tolerance ``judged_delta`` must stay below (the method's stop rule).
    slack_aware : bool
        Judge by :func:`problem.energy.complementarity_residual` (a slack cable with zero
        tension is an answer) instead of the all-taut residual.
    bounds : Bounds, optional
        The bounds the answer must respect; default: the robot's.
    measurements : problem.sensors.Measurements, optional
        Other sensors' readings: the answer of the weighted estimation problem is judged by
        :func:`problem.sensors.first_order_decrease` (what a Gauss-Newton step could still take
        off its chi-square), not by Delta, which noisy readings keep from 0.

    Returns
    -------
    Verdict
        Delta, the judged residual, the residual norms, the bounds and tension checks.
    """
    z = np.asarray(z, dtype=float).reshape(-1)
    if z.shape != (robot.n_unknowns,) or not np.all(np.isfinite(z)):
        return Verdict(math.inf, math.inf, math.nan, math.nan, False, False, tol)
    r = model.residual_at(robot, z, lengths)
    delta = float(r @ r)
    if measurements is not None:
        judged_delta = sensors.first_order_decrease(robot, z, lengths, measurements, bounds)
    elif slack_aware:
        judged = complementarity_residual(robot, z, lengths, residual=r)
        judged_delta = float(judged @ judged)
    else:
        judged_delta = delta
    inside = (robot.bounds if bounds is None else bounds).contains(z, BOUNDS_TOLERANCE)
    lengths_part, wrench_part = r[:-6], r[-6:]  # sagging cables have two span rows per cable
    return Verdict(
        delta=delta,
        judged_delta=judged_delta,
        length_residual=math.sqrt(lengths_part @ lengths_part),
        wrench_residual=math.sqrt(wrench_part @ wrench_part),
        in_bounds=bool(inside),
        tensions_admissible=bool(np.all(pulls(robot, z) >= 0.0)),
        tolerance=float(tol),
    )


@dataclass(frozen=True)
class Stability:
    """Smallest eigenvalue of the reduced Hessian and the verdict stable/unstable/degenerate.

    ``null_space`` (6 x k) spans the pose motions that keep every cable length fixed to first
    order; ``min_eigenvalue`` is inf when k = 0 (6 cables fix the pose geometrically)."""

    min_eigenvalue: float
    classification: str
    null_space: np.ndarray

    @property
    def stable(self) -> bool:
        return self.classification == STABLE


def stability(robot: Robot, z: np.ndarray, tol: float = 1e-8, lengths: np.ndarray | None = None) -> Stability:
    """Classify an equilibrium by its reduced Hessian (see the module docstring).

    Parameters
    ----------
    robot : Robot
        The robot.
    z : numpy.ndarray
        The equilibrium [X, angles, tensions] (sagging: [X, angles, H, V]), shape (n_unknowns,).
    tol : float
        Eigenvalues within ``tol`` (relative to the Hessian's scale) of zero are degenerate.
    lengths : numpy.ndarray, optional
        The given (unstrained) lengths of elastic and sagging cables, whose energy depends on
        them; default: the lengths z itself implies (:func:`problem.model.given_lengths`).

    Returns
    -------
    Stability
        Stable, unstable, or degenerate (also when dl/dq loses rank, or when the derivatives at
        ``z`` are not finite: a pose so far out, e.g. 1e308, that they overflow, where no
        stability can be judged and LAPACK's SVD would not converge).
    """
    z = np.asarray(z, dtype=float)
    if robot.cables.model != "ideal":
        return _energy_stability(robot, z, tol, lengths)
    return stabilities(robot, z[None], tol)[0]


def stabilities(robot: Robot, z: np.ndarray, tol: float = 1e-8) -> list[Stability]:
    """:func:`stability` of several equilibria z (B, n_unknowns) of an ideal-cable robot.

    The derivatives come from one batched kernel (:func:`problem.model.stability_derivatives`),
    the SVDs and the eigenvalue problems from one batched LAPACK call each, which runs the same
    routine on every matrix: a fraction of numpy's per-call cost (the oracle classifies tens of
    roots a case).
    """
    z = np.asarray(z, dtype=float).reshape(-1, robot.n_unknowns)
    with np.errstate(all="ignore"):
        dl_dq, hess = model.stability_derivatives(robot, z)
    finite = np.all(np.isfinite(dl_dq), axis=(1, 2)) & np.all(np.isfinite(hess), axis=(1, 2))
    found = [Stability(float("nan"), DEGENERATE, np.zeros((6, 0)))] * len(z)
    rows = np.flatnonzero(finite)
    if not len(rows):
        return found
    _, sing, vt = np.linalg.svd(dl_dq[rows])
    ranks = np.sum(sing > 1e-9 * np.maximum(1.0, sing[:, :1]), axis=1)
    n = robot.n_cables
    for k in np.flatnonzero(ranks < n):  # dl/dq loses rank
        found[rows[k]] = Stability(float("nan"), DEGENERATE, vt[k, ranks[k]:].T)
    full = ranks == n
    nulls = vt[full, n:].transpose(0, 2, 1)  # (F, 6, 6 - n): the free pose motions
    if nulls.shape[2] == 0:  # the cables fix the pose geometrically
        for k, null in zip(rows[full], nulls, strict=True):
            found[k] = Stability(float("inf"), STABLE, null)
        return found
    hessians = hess[rows[full]]
    lowest = np.linalg.eigvalsh(nulls.transpose(0, 2, 1) @ hessians @ nulls)[:, 0]
    scales = tol * np.maximum(1.0, np.max(np.abs(hessians), axis=(1, 2)))
    verdicts = np.where(lowest > scales, STABLE, np.where(lowest < -scales, UNSTABLE, DEGENERATE))
    for k, eig, verdict, null in zip(rows[full], lowest, verdicts, nulls, strict=True):
        found[k] = Stability(float(eig), str(verdict), null)
    return found


def _rate_map(angles: np.ndarray) -> np.ndarray:
    """T(q): column j is the platform's (velocity, angular velocity) per unit rate of q_j, (6, 6).

    The angular velocity of an Euler rate is the axial vector of dR/dalpha R^T."""
    rot, *drot = (np.array(m, dtype=float) for m in equations.rotation_derivatives(NumpyOps, *angles))
    rate = np.eye(6)
    for j, d in enumerate(drot):
        spin = d @ rot.T
        rate[3:, 3 + j] = (spin[2, 1], spin[0, 2], spin[1, 0])
    return rate


def energy_hessian(robot: Robot, z: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Hessian (6, 6) in q of the total potential energy of an elastic or sagging robot at fixed
    given lengths, at an equilibrium z (see the module docstring).

    The residual's first n_unknowns - 6 rows are the cables' own (length or span) rows, its last 6
    the wrench W; eliminating the forces through the cable rows gives dW/dq = J_wq - J_wf J_cf^-1 J_cq.
    """
    jac = model.jacobian_at(robot, z, lengths)
    cable_q, cable_f, wrench_q, wrench_f = jac[:-6, :6], jac[:-6, 6:], jac[-6:, :6], jac[-6:, 6:]
    d_wrench = wrench_q - wrench_f @ np.linalg.solve(cable_f, cable_q)
    hess = -_rate_map(z[3:6]).T @ d_wrench
    return (hess + hess.T) / 2  # symmetric at an equilibrium, to rounding


def _energy_stability(robot: Robot, z: np.ndarray, tol: float, lengths: np.ndarray | None) -> Stability:
    """:func:`stability` of elastic and sagging cables: every pose motion is free (6 x 6 null space)."""
    free = np.eye(6)
    with np.errstate(all="ignore"):
        try:
            given = model.given_lengths(robot, z) if lengths is None else np.asarray(lengths, dtype=float)
            hess = energy_hessian(robot, z, given)
        except (np.linalg.LinAlgError, ValueError, ArithmeticError):
            return Stability(float("nan"), DEGENERATE, free)
    if not np.all(np.isfinite(hess)):
        return Stability(float("nan"), DEGENERATE, free)
    eig = float(np.min(np.linalg.eigvalsh(hess)))
    scale = tol * max(1.0, float(np.max(np.abs(hess))))
    return Stability(eig, STABLE if eig > scale else UNSTABLE if eig < -scale else DEGENERATE, free)


def score(
    robot: Robot, z: np.ndarray, z_true: np.ndarray, lengths: np.ndarray, judged: Verdict | None = None
) -> dict[str, float | bool | str]:
    """All per-answer figures the harness records.

    Parameters
    ----------
    robot : Robot
        The robot.
    z, z_true : numpy.ndarray
        The answer and the true equilibrium, shape (6 + n,).
    lengths : numpy.ndarray
        The given cable lengths.
    judged : Verdict, optional
        The answer's verdict, if already made (its residual figures are used instead of
        evaluating the residual again).

    Returns
    -------
    dict
        ``delta, length_residual, wrench_residual`` (of the answer), ``position_error,
        orientation_error, tension_error`` (against the truth), ``feasible``, ``stable`` and
        ``stability`` (of the answer itself).
    """
    z = np.asarray(z, dtype=float)
    if not np.all(np.isfinite(z)):
        nan = float("nan")
        return dict(
            delta=float("inf"), length_residual=nan, wrench_residual=nan, position_error=nan,
            orientation_error=nan, tension_error=nan, feasible=False, stable=False, stability="none",
        )
    judged = judged if judged is not None else verdict(robot, z, lengths, math.inf)
    stab = stability(robot, z, lengths=lengths)  # elastic and sagging energies at the given lengths
    return dict(
        delta=judged.delta,
        length_residual=judged.length_residual,
        wrench_residual=judged.wrench_residual,
        position_error=position_error(z, z_true),
        orientation_error=orientation_error(z, z_true),
        tension_error=tension_error(z, z_true),
        feasible=is_feasible(robot, z),
        stable=stab.stable,
        stability=stab.classification,
    )
