"""The physics, written once: rotation, inverse kinematics, wrench balance, residual, Jacobian.

Every function takes an ops namespace (:class:`problem.ops.NumpyOps` or
:class:`problem.ops.CasadiOps`) and works on components (see :mod:`problem.ops`), so numpy
batches and CasADi graphs come from this one source. Conventions (docs/model.md, with the
corrections to the printed paper):

* R = Rx(theta) Ry(phi) Rz(psi); b_i = R B_i; cable vector L_i = P_i - X - b_i; l_i = |L_i|.
* Force balance   F = sum_i f_i L_i / l_i + G,  G = [0, 0, -m g].
* Moment balance about the platform origin X:  M = sum_i b_i x (f_i L_i / l_i) + (R c) x G,
  which is the paper's moment about the centre of gravity when c = 0.
* Residual r = [l_1 - l_1g, ..., l_n - l_ng, F, M]; Delta = r . r.

Real cables (:mod:`problem.cables`) change two things only: the length l_i and the pull
direction u_i of a cable on a swivel pulley, and the length row of an elastic cable
(l_i / (1 + f_i / EA_i) - l_ig). Sagging cables have their own residual, two span rows per cable
(:func:`sagging_residual`). The analytic :func:`jacobian` is that of ideal cables to point
anchors; :mod:`problem.model` differentiates the other models' residual by CasADi's AD.
"""

from __future__ import annotations

from typing import Any, Sequence

from . import cables
from .robot import Robot

Vec = tuple[Any, Any, Any]
Mat = tuple[Vec, Vec, Vec]


def _matmul(a: Mat, b: Mat) -> Mat:
    """3x3 product of component matrices, skipping the literal 0 and 1 entries."""

    def entry(i: int, j: int) -> Any:
        total: Any = 0
        for k in range(3):
            x, y = a[i][k], b[k][j]
            if isinstance(x, int) and x == 0 or isinstance(y, int) and y == 0:
                continue
            term = y if isinstance(x, int) and x == 1 else x if isinstance(y, int) and y == 1 else x * y
            total = term if isinstance(total, int) and total == 0 else total + term
        return total

    return tuple(tuple(entry(i, j) for j in range(3)) for i in range(3))  # type: ignore[return-value]


def _matvec(m: Mat, v: Vec) -> Vec:
    return tuple(m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2] for i in range(3))  # type: ignore[return-value]


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a: Vec, b: Vec) -> Any:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _elementary_rotations(ops, theta, phi, psi) -> tuple[Mat, Mat, Mat, Mat, Mat, Mat]:
    """Rx, Ry, Rz and their derivatives with respect to their own angle."""
    ct, st, cp, sp, cs, ss = ops.cos(theta), ops.sin(theta), ops.cos(phi), ops.sin(phi), ops.cos(psi), ops.sin(psi)
    rx = ((1, 0, 0), (0, ct, -st), (0, st, ct))
    ry = ((cp, 0, sp), (0, 1, 0), (-sp, 0, cp))
    rz = ((cs, -ss, 0), (ss, cs, 0), (0, 0, 1))
    drx = ((0, 0, 0), (0, -st, -ct), (0, ct, -st))
    dry = ((-sp, 0, cp), (0, 0, 0), (-cp, 0, -sp))
    drz = ((-ss, -cs, 0), (cs, -ss, 0), (0, 0, 0))
    return rx, ry, rz, drx, dry, drz  # type: ignore[return-value]


def rotation(ops, theta, phi, psi) -> Mat:
    """R = Rx(theta) Ry(phi) Rz(psi) as a nested tuple of components."""
    rx, ry, rz, *_ = _elementary_rotations(ops, theta, phi, psi)
    return _matmul(_matmul(rx, ry), rz)


def rotation_derivatives(ops, theta, phi, psi) -> tuple[Mat, Mat, Mat, Mat]:
    """R and its partial derivatives dR/dtheta, dR/dphi, dR/dpsi."""
    rx, ry, rz, drx, dry, drz = _elementary_rotations(ops, theta, phi, psi)
    rxy = _matmul(rx, ry)
    return (
        _matmul(rxy, rz),
        _matmul(_matmul(drx, ry), rz),
        _matmul(_matmul(rx, dry), rz),
        _matmul(rxy, drz),
    )


def _geometry(ops, robot: Robot, pose: Sequence[Any], rot: Mat) -> tuple[Vec, Vec, Any, Vec]:
    """Attachment vectors b_i = R B_i, cable vectors L_i = P_i - X - b_i, (stretched) lengths
    l_i and unit pull directions u_i (towards the anchor, or a pulley's leave point)."""
    attach = tuple(ops.cables(robot.attachments[:, k]) for k in range(3))
    anchor = tuple(ops.cables(robot.anchors[:, k]) for k in range(3))
    b = _matvec(rot, attach)  # type: ignore[arg-type]
    cable = tuple(anchor[k] - pose[k] - b[k] for k in range(3))
    attached = tuple(pose[k] + b[k] for k in range(3))
    length, unit = cables.pull_directions(ops, robot, cable, attached)
    return b, cable, length, unit  # type: ignore[return-value]


def _gravity_moment(robot: Robot, cog_world: Vec) -> Vec:
    """(R c) x G with G = [0, 0, -m g]."""
    w = robot.weight
    return (-w * cog_world[1], w * cog_world[0], 0.0 * cog_world[2])


def cable_lengths(ops, robot: Robot, pose: Sequence[Any]) -> Any:
    """Inverse kinematics: the cable lengths l_i for pose = (X, Y, Z, theta, phi, psi); for elastic
    cables the stretched lengths (:func:`given_lengths` are the paid-out ones)."""
    rot = rotation(ops, *pose[3:6])
    return _geometry(ops, robot, pose, rot)[2]


def squared_cable_lengths(ops, robot: Robot, pose: Sequence[Any]) -> Any:
    """|L_i|^2 without the square root: smooth everywhere, the constraint of the
    potential-energy formulation |L_i|^2 <= l_i^2 (problem.energy)."""
    rot = rotation(ops, *pose[3:6])
    _, cable, length, _ = _geometry(ops, robot, pose, rot)
    return length * length if robot.pulleys is not None else _dot(cable, cable)  # type: ignore[arg-type]


def attachment_points(ops, robot: Robot, pose: Sequence[Any]) -> Vec:
    """A_i = X + R B_i, the attachment points in the world frame (per-cable components)."""
    rot = rotation(ops, *pose[3:6])
    b = _matvec(rot, tuple(ops.cables(robot.attachments[:, k]) for k in range(3)))  # type: ignore[arg-type]
    return tuple(pose[k] + b[k] for k in range(3))  # type: ignore[return-value]


def given_lengths(ops, robot: Robot, pose: Sequence[Any], tensions: Any) -> Any:
    """The paid-out (unstrained) lengths at pose with cable tensions ``tensions``: the lengths a
    direct-kinematics problem is given (:func:`cables.given_length`)."""
    return cables.given_length(ops, robot, cable_lengths(ops, robot, pose), tensions)


def wrench_matrix(ops, robot: Robot, pose: Sequence[Any]) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    """Columns of the 6 x n wrench matrix W (force u_i; moment b_i x u_i, about X) and the
    gravity wrench w_g, so that the balance reads W f + w_g = 0."""
    rot = rotation(ops, *pose[3:6])
    b, _, _, unit = _geometry(ops, robot, pose, rot)
    cog = _matvec(rot, tuple(float(c) for c in robot.center_of_gravity))  # type: ignore[arg-type]
    w_g = (0.0 * pose[0], 0.0 * pose[0], -robot.weight + 0.0 * pose[0], *_gravity_moment(robot, cog))
    return (*unit, *_cross(b, unit)), w_g


def _balance(ops, robot: Robot, rot: Mat, b: Vec, fu: Vec) -> tuple[Any, ...]:
    """F (3) and M (3) about X when the cables pull the platform with forces ``fu`` at b_i."""
    force = (ops.cable_sum(fu[0]), ops.cable_sum(fu[1]), ops.cable_sum(fu[2]) - robot.weight)
    cog = _matvec(rot, tuple(float(c) for c in robot.center_of_gravity))  # type: ignore[arg-type]
    arm = _cross(b, fu)
    grav = _gravity_moment(robot, cog)
    moment = tuple(ops.cable_sum(arm[k]) + grav[k] for k in range(3))
    return (*force, *moment)


def residual(ops, robot: Robot, pose: Sequence[Any], tensions: Any, lengths: Any) -> Any:
    """r = [l_i - l_i,given (n), F (3), M (3)] for the given components; sagging cables
    (``tensions`` holding H_1..H_n, V_1..V_n): :func:`sagging_residual`."""
    rot = rotation(ops, *pose[3:6])
    if robot.cables.sagging:
        return sagging_residual(ops, robot, pose, rot, tensions, lengths)
    b, _, length, unit = _geometry(ops, robot, pose, rot)
    fu = tuple(tensions * unit[k] for k in range(3))
    wrench = _balance(ops, robot, rot, b, fu)  # type: ignore[arg-type]
    return ops.residual(cables.given_length(ops, robot, length, tensions) - lengths, wrench)


def sagging_residual(ops, robot: Robot, pose: Sequence[Any], rot: Mat, forces: Any, lengths: Any) -> Any:
    """r = [h_i - |L_i,xy| (n), v_i - L_i,z (n), F (3), M (3)] of elastic catenaries.

    ``forces`` holds each cable's H_i then each V_i (:func:`cables.catenary_span`); cable i pulls
    the platform with H_i along the horizontal part of L_i = P_i - A_i and V_i - w_i L0_i upwards.
    The pull's direction is singular when an anchor is straight above its attachment (|L_i,xy| = 0).
    """
    b, cable, _, _ = _geometry(ops, robot, pose, rot)
    horizontal, vertical = ops.split(forces, robot.n_cables)
    weight = ops.cables(robot.cable_weights)
    reach = ops.sqrt(cable[0] * cable[0] + cable[1] * cable[1])
    h, v = cables.catenary_span(ops, horizontal, vertical, lengths, ops.cables(robot.cables.stiffness), weight)
    fu = (horizontal * cable[0] / reach, horizontal * cable[1] / reach, vertical - weight * lengths)
    return ops.residual(ops.join(h - reach, v - cable[2]), _balance(ops, robot, rot, b, fu))


def attachment_tensions(ops, robot: Robot, tensions: Any, lengths: Any) -> Any:
    """Each cable's tension where it meets the platform: ``tensions`` themselves, or for sagging
    cables (``tensions`` = H then V) sqrt(H^2 + (V - w L0)^2)."""
    if not robot.cables.sagging:
        return tensions
    horizontal, vertical = ops.split(tensions, robot.n_cables)
    return cables.attachment_tension(ops, horizontal, vertical, lengths, ops.cables(robot.cable_weights))


def jacobian(ops, robot: Robot, pose: Sequence[Any], tensions: Any) -> Any:
    """Analytic d r / d z, z = [X, Y, Z, theta, phi, psi, f_1..f_n] (shape (n + 6) x (6 + n)), of
    ideal cables to point anchors (the other models: :mod:`problem.model` uses AD).

    With dL_i/dq_j known (-e_j for position, -dR/dalpha B_i for angles):
    dl_i = u_i . dL_i, du_i = (dL_i - u_i dl_i) / l_i, dF = sum f_i du_i,
    dM = sum f_i (db_i x u_i + b_i x du_i) + (dR/dalpha c) x G; dF/df_i = u_i, dM/df_i = b_i x u_i.
    """
    rot, *drot = rotation_derivatives(ops, *pose[3:6])
    b, _, length, unit = _geometry(ops, robot, pose, rot)
    attach = tuple(ops.cables(robot.attachments[:, k]) for k in range(3))
    cog = tuple(float(c) for c in robot.center_of_gravity)
    zero = (0.0, 0.0, 0.0)
    d_b = [zero, zero, zero] + [_matvec(d, attach) for d in drot]  # type: ignore[arg-type]
    d_cable = [tuple(-1.0 if k == j else 0.0 for k in range(3)) for j in range(3)]
    d_cable += [tuple(-c for c in db) for db in d_b[3:]]
    d_cog = [zero, zero, zero] + [_matvec(d, cog) for d in drot]  # type: ignore[arg-type]

    length_dq, wrench_dq_cols = [], []
    for j in range(6):
        dl = _dot(unit, d_cable[j])  # type: ignore[arg-type]
        du = tuple((d_cable[j][k] - unit[k] * dl) / length for k in range(3))
        d_force = tuple(ops.cable_sum(tensions * du[k]) for k in range(3))
        arm = _cross(d_b[j], unit) if j >= 3 else (0.0, 0.0, 0.0)  # type: ignore[arg-type]
        arm2 = _cross(b, du)  # type: ignore[arg-type]
        grav = _gravity_moment(robot, d_cog[j])  # type: ignore[arg-type]
        d_moment = tuple(ops.cable_sum(tensions * (arm[k] + arm2[k])) + grav[k] for k in range(3))
        length_dq.append(dl)
        wrench_dq_cols.append((*d_force, *d_moment))
    wrench_dq = [[wrench_dq_cols[j][k] for j in range(6)] for k in range(6)]
    wrench_df = (*unit, *_cross(b, unit))  # type: ignore[arg-type]
    return ops.jacobian(length_dq, wrench_dq, wrench_df)
