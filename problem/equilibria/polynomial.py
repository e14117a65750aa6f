"""The equilibrium equations as a square system of quadratics, for homotopy continuation.

This is a second algebraic form of the physics in :mod:`problem.equations` (tests prove that
every real root it yields is a root of :func:`problem.model.residuals`). For a subset S of k taut
cables the unknowns are

    x = (X (3), r1 (3), r2 (3), t (k)),   t_i = f_i / (l_i m g),

where r1, r2 are the first two columns of R. When every attachment B_i lies in the platform's
z = 0 plane, R B_i = B_ix r1 + B_iy r2, so only those two columns enter and the equations are
quadratic in x (9 + k equations, 9 + k unknowns):

* orthonormality   r1.r1 = 1, r2.r2 = 1, r1.r2 = 0;
* squared lengths  |L_1|^2 = l_1^2 and |L_i|^2 - |L_1|^2 = l_i^2 - l_1^2 (i > 1), L_i = P_i - X - R B_i;
* force balance    sum_i t_i L_i - e_z = 0 (divided by m g, so the weight drops out);
* moment balance about the world origin  sum_i t_i (X + R B_i) x P_i + (X + R c) x (-e_z) = 0,
  with R c = c_x r1 + c_y r2 + c_z (r1 x r2) (still quadratic).

Cayley/Rodrigues parameters would miss the 180-degree rotations; the columns do not. The
squared lengths p_i = l_i^2 are the only parameters, entering linearly as -(C p) h^2. The
system is stored homogenised, y = (x, h): equation e reads y^T Q_e y + (C p)_e h^2 = 0, so
solutions at infinity (h = 0) stay finite for the path tracker.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import model
from ..errors import CdprError
from ..robot import Robot

#: attachments farther than this from the platform's z = 0 plane make the system non-quadratic
COPLANAR_TOLERANCE = 1e-12


class UnsupportedRobotError(CdprError):
    """The polynomial formulation does not cover this robot (e.g. non-coplanar attachments)."""


@dataclass(frozen=True)
class QuadraticSystem:
    """F(y; p)_e = y^T Q_e y + (C p)_e h^2 for the cables ``cables`` of a robot.

    ``forms`` is Q (m, m + 1, m + 1), symmetric; ``parameter_matrix`` is C (m, k); m = 9 + k
    unknowns plus the homogenising coordinate h = y[m].
    """

    forms: np.ndarray
    parameter_matrix: np.ndarray
    cables: tuple[int, ...]

    @property
    def n_unknowns(self) -> int:
        return self.forms.shape[0]

    def evaluate(self, y: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """F (B, m) and dF/dy (B, m, m + 1) at homogeneous points y (B, m + 1), parameters p (B, k)."""
        m = self.n_unknowns
        qy = np.matmul(self.forms, y.T[None]).transpose(2, 0, 1)  # (B, m, m + 1): Q_e y
        h2_coeff = p @ self.parameter_matrix.T  # (B, m)
        h = y[:, m]
        values = np.einsum("beu,bu->be", qy, y) + h2_coeff * (h * h)[:, None]
        jac = 2.0 * qy
        jac[:, :, m] += 2.0 * h2_coeff * h[:, None]
        return values, jac

    def parameter_derivative(self, y: np.ndarray) -> np.ndarray:
        """dF/dp (B, m, k) at homogeneous points y (B, m + 1)."""
        h = y[:, self.n_unknowns]
        return self.parameter_matrix[None] * (h * h)[:, None, None]


def check_supported(robot: Robot) -> None:
    """Raise :class:`UnsupportedRobotError` unless every attachment has B_iz = 0."""
    off_plane = np.abs(robot.attachments[:, 2])
    if np.any(off_plane > COPLANAR_TOLERANCE):
        worst = int(np.argmax(off_plane))
        raise UnsupportedRobotError(
            f"robot '{robot.name}': the all-solutions oracle needs every attachment in the platform's "
            f"z = 0 plane (attachment B{worst + 1} has z = {robot.attachments[worst, 2]:g}); R's third "
            "column would enter the equations, which this formulation does not cover"
        )


def _quad(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The symmetric matrix of the quadratic form (a . y)(b . y)."""
    outer = np.outer(a, b)
    return (outer + outer.T) / 2


def _cross_forms(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for two 3-vectors of linear forms (3, N): a 3-vector of quadratic forms (3, N, N)."""
    return np.stack([_quad(a[1], b[2]) - _quad(a[2], b[1]),
                     _quad(a[2], b[0]) - _quad(a[0], b[2]),
                     _quad(a[0], b[1]) - _quad(a[1], b[0])])


def _cross_constant(a: np.ndarray, c: np.ndarray) -> np.ndarray:
    """a x c for a 3-vector of forms a (3, ...) and a constant 3-vector c."""
    return np.stack([a[1] * c[2] - a[2] * c[1], a[2] * c[0] - a[0] * c[2], a[0] * c[1] - a[1] * c[0]])


def quadratic_system(robot: Robot, cables: tuple[int, ...] | None = None) -> QuadraticSystem:
    """Build the quadratic system of ``robot`` with only ``cables`` (0-based) taut (default: all)."""
    check_supported(robot)
    cables = tuple(range(robot.n_cables)) if cables is None else tuple(cables)
    k = len(cables)
    m = 9 + k
    eye = np.eye(m + 1)
    pos, r1, r2, h = eye[0:3], eye[3:6], eye[6:9], eye[m]
    tension = eye[9 : 9 + k]
    down = np.array([0.0, 0.0, -1.0])

    def squared_norm(v: np.ndarray) -> np.ndarray:
        return sum(_quad(v[a], v[a]) for a in range(3))

    attach_world = [robot.attachments[i, 0] * r1 + robot.attachments[i, 1] * r2 for i in cables]
    cable_vectors = [np.outer(robot.anchors[i], h) - pos - b for i, b in zip(cables, attach_world)]
    squared = [squared_norm(v) for v in cable_vectors]

    forms = [squared_norm(r1) - _quad(h, h), squared_norm(r2) - _quad(h, h), sum(_quad(r1[a], r2[a]) for a in range(3))]
    forms += [squared[0]] + [s - squared[0] for s in squared[1:]]
    force = sum(np.stack([_quad(tension[j], v[a]) for a in range(3)]) for j, v in enumerate(cable_vectors))
    forms += list(force + np.stack([_quad(h, h) * down[a] for a in range(3)]))
    moment = sum(
        np.stack([_quad(tension[j], arm[a]) for a in range(3)])
        for j, arm in enumerate(_cross_constant(pos + b, robot.anchors[i]) for i, b in zip(cables, attach_world))
    )
    cx, cy, cz = robot.center_of_gravity
    planar_cog = _cross_constant(pos + cx * r1 + cy * r2, down)
    moment = moment + np.stack([_quad(h, planar_cog[a]) for a in range(3)]) + cz * _cross_constant(_cross_forms(r1, r2), down)
    forms += list(moment)

    coeff = np.zeros((m, k))
    coeff[3, 0] = -1.0
    for j in range(1, k):
        coeff[3 + j, j], coeff[3 + j, 0] = -1.0, 1.0
    return QuadraticSystem(np.array(forms), coeff, cables)


def weight_scaled_tensions(robot: Robot, z: np.ndarray, lengths: np.ndarray, cables: tuple[int, ...]) -> np.ndarray:
    """t_i = f_i / (l_i m g) for the taut cables."""
    idx = list(cables)
    return np.asarray(z)[6:][idx] / (np.asarray(lengths)[idx] * robot.weight)


def unknowns_from_z(robot: Robot, z: np.ndarray, lengths: np.ndarray, cables: tuple[int, ...]) -> np.ndarray:
    """x = (X, r1, r2, t) of a pose-and-tensions vector z (the inverse of :func:`z_from_unknowns`)."""
    z = np.asarray(z, dtype=float)
    rot = model.rotation_matrix(z[3:6])
    return np.concatenate([z[:3], rot[:, 0], rot[:, 1], weight_scaled_tensions(robot, z, lengths, cables)])


def rotation_from_columns(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """R = [r1, r2, r1 x r2] (a proper rotation when r1, r2 are orthonormal)."""
    return np.column_stack([r1, r2, np.cross(r1, r2)])


def euler_candidates(rot: np.ndarray) -> np.ndarray:
    """Both Euler-angle triples (theta, phi, psi) with Rx(theta) Ry(phi) Rz(psi) = R, shape (2, 3):
    the principal one (|phi| <= pi/2) and its alias (theta + pi, pi - phi, psi + pi), wrapped."""
    phi = np.arcsin(np.clip(rot[0, 2], -1.0, 1.0))
    theta = np.arctan2(-rot[1, 2], rot[2, 2])
    psi = np.arctan2(-rot[0, 1], rot[0, 0])
    principal = np.array([theta, phi, psi])
    alias = np.array([theta + np.pi, np.pi - phi, psi + np.pi])
    return np.stack([principal, np.angle(np.exp(1j * alias))])


def z_from_unknowns(robot: Robot, x: np.ndarray, lengths: np.ndarray, cables: tuple[int, ...]) -> np.ndarray:
    """z = [X, angles, f] of a real solution x; the Euler alias inside the angle bounds is chosen
    where one exists; slack cables get f = 0."""
    rot = rotation_from_columns(x[3:6], x[6:9])
    lo, hi = robot.bounds.lower[3:6], robot.bounds.upper[3:6]
    candidates = euler_candidates(rot)
    inside = [c for c in candidates if np.all(c >= lo - 1e-9) and np.all(c <= hi + 1e-9)]
    angles = inside[0] if inside else candidates[0]
    tensions = np.zeros(robot.n_cables)
    idx = list(cables)
    tensions[idx] = x[9:] * np.asarray(lengths)[idx] * robot.weight
    return np.concatenate([x[:3], angles, tensions])
