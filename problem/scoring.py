"""Scoring an answer z against a truth, and the stability of an equilibrium.

Orientation is compared by the rotation angle of R_true^T R, so Euler aliases score 0.
Stability follows paper-notes.md: the Hessian of the Lagrangian m g z_G(q) + sum_i f_i l_i(q)
(q = the 6 pose coordinates) restricted to the null space of the n x 6 length Jacobian dl/dq
must be positive definite (a strict minimum of potential energy at fixed cable lengths).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import model
from .robot import Robot

STABLE = "stable"
UNSTABLE = "unstable"
DEGENERATE = "degenerate"


def position_error(z: np.ndarray, z_true: np.ndarray) -> float:
    """Euclidean distance between the two platform positions (m)."""
    return float(np.linalg.norm(np.asarray(z)[:3] - np.asarray(z_true)[:3]))


def rotation_angles(rot: np.ndarray, references: np.ndarray) -> np.ndarray:
    """Rotation angles (rad, in [0, pi]) of R_ref^T R between one rotation matrix ``rot``
    (3, 3) and each of the matrices ``references`` (N, 3, 3)."""
    rel = np.einsum("nji,jk->nik", references, rot)
    skew = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0], rel[:, 1, 0] - rel[:, 0, 1]], -1)
    return np.arctan2(np.linalg.norm(skew, axis=-1) / 2, (np.trace(rel, axis1=1, axis2=2) - 1) / 2)


def orientation_errors(z: np.ndarray, references: np.ndarray) -> np.ndarray:
    """Rotation angles (rad, in [0, pi]) of R_ref^T R between one answer z and every row of
    ``references`` (N, >= 6); 0 for Euler aliases of one rotation."""
    rot = model.rotation_matrix(np.asarray(z, dtype=float)[3:6])
    return rotation_angles(rot, model.rotation_matrix(np.atleast_2d(np.asarray(references, dtype=float))[:, 3:6]))


def orientation_error(z: np.ndarray, z_true: np.ndarray) -> float:
    """Rotation angle (rad) of R_true^T R, in [0, pi]; 0 for Euler aliases of one rotation."""
    return float(orientation_errors(z, np.asarray(z_true)[None])[0])


def tension_error(z: np.ndarray, z_true: np.ndarray) -> float:
    """Largest absolute tension difference (N)."""
    return float(np.max(np.abs(np.asarray(z)[6:] - np.asarray(z_true)[6:])))


def is_feasible(robot: Robot, z: np.ndarray, tol: float = 1e-9) -> bool:
    """Inside the robot's bounds (position box, angle limits, tension limits, so tensions >= 0)."""
    z = np.asarray(z, dtype=float)
    return bool(np.all(np.isfinite(z)) and robot.bounds.contains(z, tol) and np.all(z[6:] >= -tol))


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


def stability(robot: Robot, z: np.ndarray, tol: float = 1e-8) -> Stability:
    """Classify the equilibrium z: degenerate when dl/dq loses rank or the smallest reduced
    eigenvalue is within ``tol`` (relative to the Hessian's scale) of zero."""
    z = np.asarray(z, dtype=float)
    (dl_dq,) = model.evaluate_at(robot, "length_jacobian", z)
    (hess,) = model.evaluate_at(robot, "lagrangian_hessian", z, z[6:])
    _, sing, vt = np.linalg.svd(dl_dq)
    rank_tol = 1e-9 * max(1.0, sing[0])
    rank = int(np.sum(sing > rank_tol))
    null = vt[rank:].T
    if rank < robot.n_cables:
        return Stability(float("nan"), DEGENERATE, null)
    if null.shape[1] == 0:
        return Stability(float("inf"), STABLE, null)
    eig = float(np.min(np.linalg.eigvalsh(null.T @ hess @ null)))
    scale = tol * max(1.0, float(np.max(np.abs(hess))))
    verdict = STABLE if eig > scale else UNSTABLE if eig < -scale else DEGENERATE
    return Stability(eig, verdict, null)


def score(robot: Robot, z: np.ndarray, z_true: np.ndarray, lengths: np.ndarray) -> dict[str, float | bool | str]:
    """All per-answer figures the harness records: errors against the truth, residual norms,
    feasibility and stability of the answer itself."""
    z = np.asarray(z, dtype=float)
    finite = bool(np.all(np.isfinite(z)))
    if not finite:
        nan = float("nan")
        return dict(
            delta=float("inf"), length_residual=nan, wrench_residual=nan, position_error=nan,
            orientation_error=nan, tension_error=nan, feasible=False, stable=False, stability="none",
        )
    r = model.residual_at(robot, z, lengths)
    n = robot.n_cables
    stab = stability(robot, z)
    return dict(
        delta=float(r @ r),
        length_residual=float(np.linalg.norm(r[:n])),
        wrench_residual=float(np.linalg.norm(r[n:])),
        position_error=position_error(z, z_true),
        orientation_error=orientation_error(z, z_true),
        tension_error=tension_error(z, z_true),
        feasible=is_feasible(robot, z),
        stable=stab.stable,
        stability=stab.classification,
    )
