"""The equilibrium equations as a square system of quadratics, for homotopy continuation.

This is a second algebraic form of the physics in :mod:`problem.equations` (tests prove that
every real root it yields is a root of :func:`problem.model.residuals`). For a robot with n
cables of which the subset S is taut the unknowns are

    x = (X (3), r1 (3), r2 (3), [r3 (3)], t (n)),   t_i = f_i / (l_i m g),

where r1, r2, r3 are the columns of R. R B_i = B_ix r1 + B_iy r2 + B_iz r3 is linear in x, so
every equation is quadratic (9 + n equations, 9 + n unknowns, 3 more of each with r3):

* orthonormality   r1.r1 = 1, r2.r2 = 1, r1.r2 = 0, and r3 = r1 x r2 (a proper rotation);
* cable i taut     |L_i|^2 = l_i^2, L_i = P_i - X - R B_i;  cable i slack   t_i = 0;
* force balance    sum_i t_i L_i - e_z = 0 (divided by m g, so the weight drops out);
* moment balance about the world origin  sum_i t_i (X + R B_i) x P_i + (X + R c) x (-e_z) = 0.

When every attachment lies in the platform's z = 0 plane (the paper's lamina), r3 enters only
through R c = c_x r1 + c_y r2 + c_z (r1 x r2), still
quadratic, so r3 and its 3 equations are left out ("planar" systems: fewer unknowns, faster
paths); otherwise r3 is an unknown ("spatial" systems, any attachment geometry).

Cayley/Rodrigues parameters would miss the 180-degree rotations; the columns do not. The
squared lengths p_i = l_i^2 are the only parameters, entering linearly as -p_i h^2. All
subsets of one robot share the unknowns and the forms (a slack cable's row becomes t_i = 0),
so the tracker can follow the paths of every subset in one batch. The system is homogenised,
y = (x, h): a taut row reads y^T Q_e y - p_i h^2, so solutions at infinity (h = 0) stay finite
for the path tracker; the slack rows t_i = 0 are linear (homogeneous of degree 1), which keeps
them regular at infinity.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .. import model
from ..cables import is_ideal
from ..errors import CdprError
from ..robot import Robot

#: attachments within this of the platform's z = 0 plane count as coplanar, which allows the
#: smaller planar system
COPLANAR_TOLERANCE = 1e-12


class UnsupportedRobotError(CdprError):
    """The polynomial formulation does not cover this robot."""


@dataclass(frozen=True)
class QuadraticSystem:
    """F(y; p) for one robot with the cables ``cables`` taut (0-based).

    ``forms`` is Q (m, m + 1, m + 1), symmetric, the same for every subset of the robot; a taut
    cable's row e = ``length_rows[i]`` is y^T Q_e y - p_i h^2, a slack cable's row is
    y[``tension_columns[i]``]. ``spatial`` tells whether r3 is an unknown. ``elastic`` marks the
    system of elastic cables (:mod:`problem.equilibria.cable_models`): its parameters are the
    lengths themselves (the ideal system's are their squares), and it has per cable the given
    length, the stretched length and the weight-scaled force as unknowns after the tensions.
    """

    forms: np.ndarray
    cables: tuple[int, ...]
    n_cables: int
    spatial: bool
    elastic: bool = False

    @property
    def n_unknowns(self) -> int:
        return self.forms.shape[0]

    @property
    def first_tension(self) -> int:
        return 12 if self.spatial else 9

    @cached_property
    def length_rows(self) -> np.ndarray:
        """Row of each cable's length equation (or slack row)."""
        start = 6 if self.spatial else 3
        return np.arange(start, start + self.n_cables)

    @cached_property
    def tension_columns(self) -> np.ndarray:
        return np.arange(self.first_tension, self.first_tension + self.n_cables)

    @cached_property
    def taut_mask(self) -> np.ndarray:
        """(n,) True for the taut cables of this subset."""
        return np.isin(np.arange(self.n_cables), self.cables)

    @cached_property
    def _flat_forms(self) -> np.ndarray:
        m = self.n_unknowns
        return self.forms.reshape(m * (m + 1), m + 1).astype(complex)

    @cached_property
    def _slack_rows(self) -> np.ndarray:
        """(n, m + 1): the Jacobian row of each cable's slack equation t_i = 0."""
        unit = np.zeros((self.n_cables, self.n_unknowns + 1))
        unit[np.arange(self.n_cables), self.tension_columns] = 1.0
        return unit

    def with_cables(self, cables: tuple[int, ...]) -> QuadraticSystem:
        """The same robot's system with another subset of taut cables."""
        return QuadraticSystem(self.forms, tuple(cables), self.n_cables, self.spatial, self.elastic)

    def parameters_of(self, lengths: np.ndarray) -> np.ndarray:
        """The homotopy parameters p (n,) of given cable lengths: l_i^2 (ideal), l_i (elastic)."""
        lengths = np.asarray(lengths)
        return lengths if self.elastic else lengths**2

    def _block(self, k: int) -> np.ndarray:
        """The columns of the k-th per-cable block of unknowns (0: t, then lambda, s, phi)."""
        return self.tension_columns + k * self.n_cables

    def scaled_forces(self, x: np.ndarray, lengths: np.ndarray, taut: np.ndarray | None = None) -> np.ndarray:
        """f_i / (m g) (B, n) at affine points x (B, m) for given lengths (n,): t_i l_i (ideal),
        phi_i (elastic); 0 for the slack cables (``taut``: (n,) or per point (B, n); default:
        this subset's)."""
        forces = x[:, self._block(3)] if self.elastic else x[:, self.tension_columns] * lengths
        return np.where(self.taut_mask if taut is None else taut, forces, 0.0)

    def squared_distances(self, x: np.ndarray) -> np.ndarray:
        """|L_i|^2 (B, n) of every cable at real affine points x (B, m): the anchor-to-attachment
        distances squared (elastic: s_i^2, which its rows make |L_i|^2 for taut and slack cables)."""
        if self.elastic:
            return x[:, self._block(2)] ** 2
        y = np.concatenate([x, np.ones((len(x), 1))], axis=1)
        return np.einsum("bu,euv,bv->be", y, self.forms[self.length_rows], y)

    def evaluate(self, y: np.ndarray, p: np.ndarray, taut: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """F (B, m) and dF/dy (B, m, m + 1) at homogeneous points y (B, m + 1), squared lengths
        p (B, n) (entries of slack cables are ignored); ``taut`` (B, n) gives each point its own
        subset of taut cables (default: this system's)."""
        m = self.n_unknowns
        count = len(y)
        taut = np.broadcast_to(self.taut_mask if taut is None else taut, (count, self.n_cables))
        qy = (y @ self._flat_forms.T).reshape(count, m, m + 1)  # Q_e y (Q_e symmetric)
        values = (qy @ y[:, :, None])[..., 0]
        jac = 2.0 * qy
        h = y[:, m]
        rows, cols = self.length_rows, self.tension_columns
        values[:, rows] = np.where(taut, values[:, rows] - p * (h * h)[:, None], y[:, cols])
        length_jac = jac[:, rows, :]
        length_jac[:, :, m] -= 2.0 * p * h[:, None]
        jac[:, rows, :] = np.where(taut[..., None], length_jac, self._slack_rows)
        return values, jac

    def parameter_derivative(self, y: np.ndarray, dp: np.ndarray, taut: np.ndarray | None = None) -> np.ndarray:
        """dF/dp . dp (B, m) at homogeneous points y (B, m + 1) for parameter velocities dp (B, n)."""
        taut = np.broadcast_to(self.taut_mask if taut is None else taut, dp.shape)
        h = y[:, self.n_unknowns]
        out = np.zeros(y[:, :-1].shape, dtype=np.result_type(y, dp))
        out[:, self.length_rows] = np.where(taut, -dp * (h * h)[:, None], 0.0)
        return out

    def affine_rows(self, p: np.ndarray) -> np.ndarray:
        """The affine system (h = 1) at squared lengths p (n,) as one symmetric form per row
        (m, m + 1, m + 1): y^T Q_e y with y = (x, 1) (a slack row as the form t_i h)."""
        m = self.n_unknowns
        rows = self.forms.astype(np.result_type(self.forms, p)).copy()
        for i, (row, col) in enumerate(zip(self.length_rows, self.tension_columns, strict=True)):
            if self.taut_mask[i]:
                rows[row, m, m] -= p[i]
            else:
                rows[row] = 0.0
                rows[row, col, m] = rows[row, m, col] = 0.5
        return rows

    def length_parameters(self, x: np.ndarray) -> np.ndarray:
        """The squared lengths p (n,) for which the affine point x solves the taut length rows
        (|L_i(x)|^2; slack entries 0)."""
        y = np.append(x, 1.0)
        squared = np.einsum("u,euv,v->e", y, self.forms[self.length_rows], y)
        return np.where(self.taut_mask, squared, 0.0)


def is_spatial(robot: Robot) -> bool:
    """True unless every attachment lies in the platform's z = 0 plane."""
    return bool(np.any(np.abs(robot.attachments[:, 2]) > COPLANAR_TOLERANCE))


def check_supported(robot: Robot) -> None:
    """Raise :class:`UnsupportedRobotError` unless the robot has 3 to 6 ideal or elastic cables
    to point anchors (any attachment geometry is covered): the polynomial systems are those of
    these cables (:mod:`problem.equilibria.cable_models` builds the elastic one); pulleys are
    followed from them by continuation instead, and sagging cables are not covered."""
    if not 3 <= robot.n_cables <= 6:
        raise UnsupportedRobotError(f"robot '{robot.name}': the all-solutions oracle covers 3 to 6 cables")
    if robot.pulleys is not None or not (is_ideal(robot) or robot.cables.elastic):
        raise UnsupportedRobotError(f"robot '{robot.name}': the polynomial oracle covers ideal and elastic cables "
                                    "to point anchors only")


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
    """Build the quadratic system of ``robot``'s ideal cables with only ``cables`` (0-based) taut
    (default: all); elastic cables have a system of their own (:mod:`problem.equilibria.cable_models`)."""
    check_supported(robot)
    if robot.cables.elastic:
        raise UnsupportedRobotError(f"robot '{robot.name}': elastic cables have their own polynomial system")
    n = robot.n_cables
    cables = tuple(range(n)) if cables is None else tuple(cables)
    spatial = is_spatial(robot)
    forms, _ = equilibrium_forms(robot, spatial, np.eye((12 if spatial else 9) + n + 1))
    return QuadraticSystem(np.array(forms), cables, n, spatial)


def equilibrium_forms(robot: Robot, spatial: bool, eye: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The rows of the ideal-cable system as symmetric forms over the homogeneous unknowns ``eye``
    (one unit row per unknown: X, r1, r2, [r3], t_1 .. t_n first, h last, any others between),
    and the cable vectors L_i = P_i h - X - R B_i as linear forms (3, m + 1) each.

    The rows are orthonormality (3, or 6 with r3), |L_i|^2 per cable, force balance (3) and
    moment balance (3); a system with more unknowns (elastic cables,
    :mod:`problem.equilibria.cable_models`) replaces and appends rows of its own."""
    n = robot.n_cables
    first_tension = 12 if spatial else 9
    pos, r1, r2, r3, h = eye[0:3], eye[3:6], eye[6:9], eye[9:12], eye[-1]
    tension = eye[first_tension:first_tension + n]
    down = np.array([0.0, 0.0, -1.0])

    def squared_norm(v: np.ndarray) -> np.ndarray:
        return sum(_quad(v[a], v[a]) for a in range(3))

    def rotate(vector: np.ndarray) -> np.ndarray:
        return vector[0] * r1 + vector[1] * r2 + (vector[2] * r3 if spatial else 0.0)

    attach_world = [rotate(robot.attachments[i]) for i in range(n)]
    cable_vectors = [np.outer(robot.anchors[i], h) - pos - b for i, b in enumerate(attach_world)]

    forms = [squared_norm(r1) - _quad(h, h), squared_norm(r2) - _quad(h, h), sum(_quad(r1[a], r2[a]) for a in range(3))]
    if spatial:
        forms += list(np.stack([_quad(r3[a], h) for a in range(3)]) - _cross_forms(r1, r2))
    forms += [squared_norm(v) for v in cable_vectors]
    force = sum(np.stack([_quad(tension[j], v[a]) for a in range(3)]) for j, v in enumerate(cable_vectors))
    forms += list(force + np.stack([_quad(h, h) * down[a] for a in range(3)]))
    moment = sum(
        np.stack([_quad(tension[i], arm[a]) for a in range(3)])
        for i, arm in enumerate(_cross_constant(pos + b, robot.anchors[i]) for i, b in enumerate(attach_world))
    )
    cog = _cross_constant(pos + rotate(robot.center_of_gravity), down)
    moment = moment + np.stack([_quad(h, cog[a]) for a in range(3)])
    if not spatial:
        moment = moment + robot.center_of_gravity[2] * _cross_constant(_cross_forms(r1, r2), down)
    forms += list(moment)
    return forms, cable_vectors


def weight_scaled_tensions(robot: Robot, z: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """t_i = f_i / (l_i m g) of every cable."""
    return np.asarray(z)[6:] / (np.asarray(lengths) * robot.weight)


def unknowns_from_z(system: QuadraticSystem, robot: Robot, z: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """x = (X, r1, r2, [r3], t) of a pose-and-tensions vector z (the inverse of :func:`z_from_unknowns`)."""
    z = np.asarray(z, dtype=float)
    rot = model.rotation_matrix(z[3:6])
    columns = rot.T[: 3 if system.spatial else 2].ravel()
    return np.concatenate([z[:3], columns, weight_scaled_tensions(robot, z, lengths)])


def rotation_from_columns(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """R = [r1, r2, r1 x r2] (a proper rotation when r1, r2 are orthonormal): r1, r2 of shape (3,)
    give R (3, 3), a batch (B, 3) gives (B, 3, 3)."""
    a, b = np.asarray(r1), np.asarray(r2)
    r3 = np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                   a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)  # r1 x r2, without np.cross's overhead
    return np.stack([a, b, r3], axis=-1)


def euler_candidates(rot: np.ndarray) -> np.ndarray:
    """Both Euler-angle triples (theta, phi, psi) with Rx(theta) Ry(phi) Rz(psi) = R, shape (2, 3)
    (a batch of rotations (B, 3, 3): (B, 2, 3)): the principal one (|phi| <= pi/2) and its alias
    (theta + pi, pi - phi, psi + pi), wrapped."""
    phi = np.arcsin(np.clip(rot[..., 0, 2], -1.0, 1.0))
    theta = np.arctan2(-rot[..., 1, 2], rot[..., 2, 2])
    psi = np.arctan2(-rot[..., 0, 1], rot[..., 0, 0])
    principal = np.stack([theta, phi, psi], axis=-1)
    alias = np.stack([theta + np.pi, np.pi - phi, psi + np.pi], axis=-1)
    return np.stack([principal, np.angle(np.exp(1j * alias))], axis=-2)


def z_from_unknowns(system: QuadraticSystem, robot: Robot, x: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """z = [X, angles, f] of a real solution x (m,), or of each row of a batch (B, m) (one vectorised
    pass, as the oracle converts a subset's roots); the Euler alias inside the angle bounds is
    chosen where one exists; slack cables get f = 0."""
    x = np.asarray(x)
    batch = np.atleast_2d(x)
    lo, hi = robot.bounds.lower[3:6], robot.bounds.upper[3:6]
    candidates = euler_candidates(rotation_from_columns(batch[:, 3:6], batch[:, 6:9]))
    inside = np.all((candidates >= lo - 1e-9) & (candidates <= hi + 1e-9), axis=-1)
    alias = ~inside[:, 0] & inside[:, 1]  # the principal triple unless only the alias is inside
    angles = candidates[np.arange(len(batch)), alias.astype(int)]
    tensions = system.scaled_forces(batch, np.asarray(lengths)) * robot.weight
    z = np.concatenate([batch[:, :3], angles, tensions], axis=1)
    return z[0] if x.ndim == 1 else z
