"""Numeric front-ends of :mod:`problem.equations`: numpy batches and compiled CasADi functions.

``z`` is ``[X, Y, Z, theta, phi, psi, f_1..f_n]`` (sagging cables: ``[..., H_1..H_n, V_1..V_n]``, and
the residual has as many rows, :func:`problem.equations.sagging_residual`); every numpy function
here accepts one vector ``(n_unknowns,)`` or a batch ``(N, n_unknowns)`` and returns the matching shape.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Callable

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from . import cables, equations
from .compiled import Kernel, c_name, thread_kernel
from .ops import CasadiOps, NumpyOps
from .robot import Robot


def _as_batch(z: np.ndarray, width: int) -> tuple[np.ndarray, bool]:
    arr = np.asarray(z, dtype=float)
    single = arr.ndim == 1
    arr = arr.reshape(-1, width) if single else arr
    if arr.shape[-1] != width:
        raise ValueError(f"expected vectors of {width} components, got shape {np.shape(z)}")
    return arr, single


def _pose_components(batch: np.ndarray) -> list[np.ndarray]:
    return [batch[:, k : k + 1] for k in range(6)]


def residuals(robot: Robot, z: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Residual r(z; lengths), shape (n + 6,) or (N, n + 6) (sagging cables: 2n + 6 rows)."""
    batch, single = _as_batch(z, robot.n_unknowns)
    r = equations.residual(NumpyOps, robot, _pose_components(batch), batch[:, 6:], np.asarray(lengths, float))
    return r[0] if single else r


def jacobians(robot: Robot, z: np.ndarray, lengths: np.ndarray | None = None) -> np.ndarray:
    """Jacobian dr/dz, shape (n + 6, 6 + n) or (N, n + 6, 6 + n), square in n_unknowns (it does not
    depend on the given lengths, except for sagging cables, which need them): analytic for ideal
    cables, else CasADi's AD of the residual, row by row."""
    batch, single = _as_batch(z, robot.n_unknowns)
    if cables.is_ideal(robot):
        jac = equations.jacobian(NumpyOps, robot, _pose_components(batch), batch[:, 6:])
    else:
        jac = np.stack([jacobian_at(robot, row, lengths) for row in batch])
    return jac[0] if single else jac


def _evaluate(kernel: Kernel, args: tuple[np.ndarray, ...]) -> list[np.ndarray]:
    """Outputs of ``kernel`` at ``args`` as fresh arrays in the Function's shapes (column
    vectors 1-D), after checking each argument's size."""
    function = kernel.function
    for k, (buffer, value) in enumerate(zip(kernel.inputs, args, strict=True)):
        value = np.asarray(value, dtype=float)
        if value.size != buffer.size:
            name, size = function.name(), buffer.size
            raise ValueError(f"'{name}' argument {k + 1} needs {size} values, got shape {value.shape}")
        buffer[:] = value.ravel(order="F")
    kernel.call()
    shapes = (function.size_out(k) for k in range(function.n_out()))
    return [
        out.copy() if cols == 1 else out.reshape((rows, cols), order="F").copy()
        for out, (rows, cols) in zip(kernel.outputs, shapes, strict=True)
    ]


def evaluate_at(robot: Robot, name: str, *args: np.ndarray) -> list[np.ndarray]:
    """The outputs of the :class:`CasadiModel` Function ``name`` (``residual``, ``jacobian``,
    ``length_jacobian``, ...) at one point, through a per-thread FunctionBuffer kernel: ~3 us a
    call against ~35 us for calling the CasADi Function with numpy arguments, no compiler needed."""
    kernel = thread_kernel(("model", name, robot), lambda: getattr(casadi_model(robot), name), compile=False)
    return _evaluate(kernel, args)


def residual_at(robot: Robot, z: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Residual at one point from the CasADi graph of the same equations (about 30x faster
    than the numpy path for a single vector)."""
    return evaluate_at(robot, "residual", z, lengths)[0]


def jacobian_at(robot: Robot, z: np.ndarray, lengths: np.ndarray | None = None) -> np.ndarray:
    """Analytic Jacobian at one point from the CasADi graph (about 100x faster than the numpy
    path for a single vector); sagging robots need the given ``lengths``, others ignore them."""
    given = (lengths,) if robot.cables.sagging else ()
    return evaluate_at(robot, "jacobian", z, *given)[0]


def deltas(robot: Robot, z: np.ndarray, lengths: np.ndarray) -> np.ndarray | float:
    """Delta = r . r (the paper's total deviation)."""
    r = residuals(robot, z, lengths)
    return float(r @ r) if r.ndim == 1 else np.einsum("ij,ij->i", r, r)


#: rows per call of the compiled batched Delta (a population is cut into chunks, the last padded)
DELTA_CHUNK = 128


def _batch_delta_function(robot: Robot) -> ca.Function:
    """Delta of DELTA_CHUNK columns z at once, a loop over this module's CasADi residual."""
    cm = casadi_model(robot)
    one = ca.Function("delta_one", [cm.z, cm.lengths], [ca.dot(cm.residual_expr, cm.residual_expr)], {"cse": True})
    population, lengths = ca.MX.sym("population", robot.n_unknowns, DELTA_CHUNK), ca.MX.sym("lengths", robot.n_cables)
    chunk = one.map(DELTA_CHUNK, "serial")(population, ca.repmat(lengths, 1, DELTA_CHUNK))
    return ca.Function(c_name("batch_delta", robot.name), [population, lengths], [chunk])


def compiled_deltas(robot: Robot, population: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Delta of every row of ``population`` (N, 6 + n), the same numbers as :func:`deltas`
    (to rounding) from C code generated out of the CasADi graph (:mod:`problem.compiled`):
    about 20x faster at N = 200. Without a C compiler it is :func:`deltas`."""
    kernel = thread_kernel(("batch-delta", robot), lambda: _batch_delta_function(robot))
    batch, _ = _as_batch(population, robot.n_unknowns)
    if not kernel.compiled:
        return deltas(robot, batch, lengths)
    rows = np.ascontiguousarray(batch, dtype=float)
    packed, given = kernel.inputs
    given[:] = lengths
    out = np.empty(len(rows))
    for begin in range(0, len(rows), DELTA_CHUNK):
        chunk = rows[begin : begin + DELTA_CHUNK]
        packed[: chunk.size] = chunk.ravel()
        kernel.call()
        out[begin : begin + len(chunk)] = kernel.outputs[0][: len(chunk)]
    return out


#: points per call of :func:`residuals_at` and :func:`stability_derivatives` (a batch is cut
#: into chunks, the last padded): one virtual-machine call costs about as much as a point
POINT_CHUNK = 4


def _mapped(one: ca.Function) -> ca.Function:
    """``one`` at POINT_CHUNK points at once: its first input one column a point, the others
    shared by every point."""
    points = ca.MX.sym("points", one.size1_in(0), POINT_CHUNK)
    shared = [ca.MX.sym(one.name_in(k), one.sparsity_in(k)) for k in range(1, one.n_in())]
    outputs = one.map(POINT_CHUNK, "serial").call([points, *[ca.repmat(arg, 1, POINT_CHUNK) for arg in shared]])
    return ca.Function(f"{one.name()}_at_points", [points, *shared], outputs)


def _at_points(robot: Robot, key: str, one: Callable[[], ca.Function], z: np.ndarray,
               *shared: np.ndarray) -> list[np.ndarray]:
    """The outputs (B, rows, columns) of the one-point Function ``one()`` at every row of z
    (B, n_unknowns), its other inputs ``shared``: through its mapped virtual-machine kernel, the
    same arithmetic as :func:`evaluate_at` point by point, POINT_CHUNK points a call."""
    kernel = thread_kernel(("at-points", key, robot), lambda: _mapped(one()), compile=False)
    rows = np.asarray(z, dtype=float).reshape(-1, robot.n_unknowns)
    packed, *others = kernel.inputs
    for buffer, value in zip(others, shared, strict=True):
        buffer[:] = np.asarray(value, dtype=float).ravel(order="F")
    function = kernel.function
    shapes = [(function.size1_out(k), function.size2_out(k) // POINT_CHUNK) for k in range(function.n_out())]
    outputs = [np.empty((len(rows), r, c)) for r, c in shapes]
    for begin in range(0, len(rows), POINT_CHUNK):
        chunk = rows[begin : begin + POINT_CHUNK]
        count = len(chunk)
        packed[:] = np.concatenate([chunk, np.repeat(chunk[-1:], POINT_CHUNK - count, axis=0)]).ravel()
        kernel.call()
        # an output is column-major (rows x columns POINT_CHUNK): point k's block is its k-th
        for out, flat, (r, c) in zip(outputs, kernel.outputs, shapes, strict=True):
            out[begin : begin + count] = flat.reshape(POINT_CHUNK, c, r)[:count].transpose(0, 2, 1)
    return outputs


def residuals_at(robot: Robot, z: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """:func:`residual_at` of every row of z (B, n_unknowns), (B, rows): the same numbers, a
    few points a call."""
    (values,) = _at_points(robot, "residual", lambda: casadi_model(robot).residual, z, lengths)
    return values[:, :, 0]


def _stability_one(robot: Robot) -> ca.Function:
    """dl/dq and the Lagrangian's Hessian in q (multipliers: z's own forces) at one point z."""
    cm = casadi_model(robot)
    z = ca.MX.sym("z", robot.n_unknowns)
    return ca.Function("stability_one", [z], [cm.length_jacobian(z), cm.lagrangian_hessian(z, z[6:])])


def stability_derivatives(robot: Robot, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dl/dq (B, n, 6) and the Lagrangian's Hessian in q (B, 6, 6) at the points z (B, 6 + n),
    the numbers of :func:`evaluate_at` with ``length_jacobian`` and ``lagrangian_hessian``, a few
    points a call."""
    jacobians, hessians = _at_points(robot, "stability", lambda: _stability_one(robot), z)
    return jacobians, hessians


def inverse_kinematics(robot: Robot, pose: np.ndarray) -> np.ndarray:
    """Cable lengths for pose ``[X, Y, Z, theta, phi, psi]`` (shape (6,) or (N, 6))."""
    batch, single = _as_batch(pose, 6)
    lengths = equations.cable_lengths(NumpyOps, robot, _pose_components(batch))
    return lengths[0] if single else lengths


def given_lengths(robot: Robot, z: np.ndarray) -> np.ndarray:
    """Paid-out lengths at z = [pose, tensions] (shape (6 + n,) or (N, 6 + n)): the inverse
    kinematics of the robot's cable model (elastic cables need the tensions; ideal ones ignore
    them; sagging cables: :func:`sagging_lengths`)."""
    batch, single = _as_batch(z, robot.n_unknowns)
    if robot.cables.sagging:
        lengths = np.stack([sagging_lengths(robot, row) for row in batch])
    else:
        lengths = equations.given_lengths(NumpyOps, robot, _pose_components(batch), batch[:, 6:])
    return lengths[0] if single else lengths


def sagging_lengths(robot: Robot, z: np.ndarray) -> np.ndarray:
    """Unstrained lengths L0 of sagging cables at z = [pose, H (n), V (n)], shape (n,).

    The catenary's horizontal span h grows strictly with L0 at fixed H > 0 and V (dh/dL0 =
    H / EA + H / T_attachment), so each L0 is the one root of h(L0) = |L_i,xy| (bracketed, to
    machine precision); at an equilibrium the vertical span agrees too (the residual's v rows)."""
    n = robot.n_cables
    cable = robot.anchors - attachment_world(robot, z[:6])
    reach = np.hypot(cable[:, 0], cable[:, 1])
    return np.array([
        _catenary_length(z[6 + i], z[6 + n + i], robot.cables.stiffness[i], robot.cable_weights[i], reach[i],
                         float(np.linalg.norm(cable[i])))
        for i in range(n)
    ])


def _catenary_length(horizontal: float, vertical: float, stiffness: float, weight: float, reach: float,
                     chord: float) -> float:
    """The L0 whose catenary spans ``reach`` horizontally under forces H, V (see :func:`sagging_lengths`)."""
    def gap(length: float) -> float:
        return float(cables.catenary_span(NumpyOps, horizontal, vertical, length, stiffness, weight)[0] - reach)

    top = 2 * max(chord, 1e-9)
    while gap(top) < 0:  # a long sag: h grows without bound in L0, so doubling brackets the root
        top *= 2
    return float(brentq(gap, 0.0, top, xtol=1e-15, rtol=4 * np.finfo(float).eps))


def attachment_world(robot: Robot, pose: np.ndarray) -> np.ndarray:
    """Attachment points A_i = X + R B_i in the world frame at one pose, shape (n, 3)."""
    batch, _ = _as_batch(pose, 6)
    attached = equations.attachment_points(NumpyOps, robot, _pose_components(batch))
    return np.stack([np.ravel(a) for a in attached], axis=1)


def chords(robot: Robot, pose: np.ndarray) -> np.ndarray:
    """L_i = P_i - A_i at ``pose``, shape (n, 3)."""
    return robot.anchors - attachment_world(robot, np.asarray(pose, dtype=float))


def chord_forces(chord: np.ndarray, tensions) -> np.ndarray:
    """[H_1..H_n, V_1..V_n] of weightless straight cables pulling with ``tensions`` along the
    chords ``chord`` (:func:`chords`): H = f |L_xy| / |L|, V = f L_z / |L|."""
    span = np.linalg.norm(chord, axis=1)
    return np.concatenate([tensions * np.hypot(chord[:, 0], chord[:, 1]) / span, tensions * chord[:, 2] / span])


def attachment_tensions(robot: Robot, z: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Each cable's tension at the platform, shape (n,) or (N, n): z's tensions, or for sagging
    cables sqrt(H^2 + (V - w L0)^2) at the given lengths L0."""
    batch, single = _as_batch(z, robot.n_unknowns)
    tensions = equations.attachment_tensions(NumpyOps, robot, batch[:, 6:], np.asarray(lengths, dtype=float))
    return tensions[0] if single else tensions


def pulley_angles(robot: Robot, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Swivel angles sigma and wrap angles beta (rad, shape (n,)) at one pose, or None for a robot
    without pulleys."""
    if robot.pulleys is None:
        return None
    batch, _ = _as_batch(pose, 6)
    attached = equations.attachment_points(NumpyOps, robot, _pose_components(batch))
    geometry = cables.pulley_geometry(NumpyOps, robot.pulleys, attached)
    return geometry["swivel"][0], geometry["wrap"][0]


@lru_cache(maxsize=1)
def _rotation_function() -> ca.Function:
    """R(angles) as a CasADi Function, for single rotations (see :func:`rotation_matrix`)."""
    angles = ca.SX.sym("angles", 3)
    rot = equations.rotation(CasadiOps, angles[0], angles[1], angles[2])
    return ca.Function("rotation", [angles], [ca.vertcat(*(ca.horzcat(*(ca.SX(e) for e in row)) for row in rot))])


def rotation_matrix(angles: np.ndarray) -> np.ndarray:
    """R = Rx(theta) Ry(phi) Rz(psi), shape (3, 3) or (N, 3, 3)."""
    batch, single = _as_batch(angles, 3)
    if len(batch) == 1:  # one rotation: a FunctionBuffer call, ~10x faster than numpy's broadcasting
        mat = _evaluate(thread_kernel("rotation", _rotation_function, compile=False), (batch[0],))[0]
        return mat if single else mat[None]
    rot = equations.rotation(NumpyOps, batch[:, 0], batch[:, 1], batch[:, 2])
    return np.stack([np.stack([np.broadcast_to(e, batch.shape[:1]) for e in row], -1) for row in rot], -2)


def wrench(robot: Robot, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wrench matrix W (6, n) and gravity wrench w_g (6,) at one pose: balance is W f + w_g = 0."""
    batch, _ = _as_batch(pose, 6)
    cols, w_g = equations.wrench_matrix(NumpyOps, robot, _pose_components(batch))
    return np.vstack([c[0] for c in cols]), np.array([np.ravel(w)[0] for w in w_g])


def _dense_function(name: str, inputs: list[ca.SX], output: ca.SX) -> ca.Function:
    """A Function of one output stored dense.

    ``ca.jacobian`` and ``ca.hessian`` leave out the entries that are zero whatever z is (dl_i/dpsi
    of an attachment on the platform's z axis, which psi does not move), and a kernel hands out
    only the stored entries; dense outputs keep every Function the shape its callers reshape to.
    """
    return ca.Function(name, inputs, [ca.densify(output)])


class CasadiModel:
    """The same equations as CasADi SX expressions and compiled Functions, built once per robot.

    Attributes: ``z`` (SX, 6 + n), ``lengths`` (SX, n) symbols; ``residual_expr``; Functions
    ``residual(z, lengths)`` and ``jacobian(z)`` (the analytic one).
    """

    def __init__(self, robot: Robot):
        n = robot.n_cables
        self.robot = robot
        self.z = ca.SX.sym("z", robot.n_unknowns)
        self.lengths = ca.SX.sym("l", n)
        pose = [self.z[k] for k in range(6)]
        tensions = self.z[6:].T
        self.residual_expr = equations.residual(CasadiOps, robot, pose, tensions, self.lengths.T)
        self.residual = _dense_function("residual", [self.z, self.lengths], self.residual_expr)
        if cables.is_ideal(robot):
            jacobian = equations.jacobian(CasadiOps, robot, pose, tensions)
        else:
            jacobian = ca.jacobian(self.residual_expr, self.z)
        # a sagging cable's catenary depends on its given length, and so does the Jacobian
        given = [self.lengths] if robot.cables.sagging else []
        self.jacobian = _dense_function("jacobian", [self.z, *given], jacobian)
        # dr/dL0: the given lengths are unknowns when sagging equilibria are generated (problem.sagging)
        self.length_sensitivity = _dense_function(
            "length_sensitivity", [self.z, self.lengths], ca.jacobian(self.residual_expr, self.lengths))
        self.cable_lengths_expr = equations.cable_lengths(CasadiOps, robot, pose).T
        self.squared_lengths_expr = equations.squared_cable_lengths(CasadiOps, robot, pose).T
        # Potential of the Lagrangian whose reduced Hessian decides stability (problem.scoring)
        f = ca.SX.sym("f", n)
        cog = equations.rotation(CasadiOps, *pose[3:6])[2]
        cog_height = self.z[2] + sum(cog[k] * float(robot.center_of_gravity[k]) for k in range(3))
        lagrangian = robot.weight * cog_height + ca.dot(f, self.cable_lengths_expr)
        q = self.z[:6]
        self.length_jacobian = _dense_function("length_jacobian", [self.z], ca.jacobian(self.cable_lengths_expr, q))
        self.lagrangian_hessian = _dense_function("lagrangian_hessian", [self.z, f], ca.hessian(lagrangian, q)[0])
        self.cog_height = _dense_function("cog_height", [self.z], cog_height)


@lru_cache(maxsize=32)
def casadi_model(robot: Robot) -> CasadiModel:
    """The cached :class:`CasadiModel` of ``robot`` (robots hash by identity)."""
    return CasadiModel(robot)
