"""Slack-aware equilibrium: the minimum of potential energy, and the residual that judges it.

The pose a suspended platform really takes for given cable lengths is a minimum of its potential
energy m g z_G(q) (z_G the height of the centre of gravity, q = [X, Y, Z, theta, phi, psi]) over
the poses at which no cable is stretched, |L_i(q)|^2 <= l_i^2 (docs/model.md). A cable may go
slack, which the paper's all-taut equations cannot represent. At the minimum the multipliers
lambda_i of the constraints are the tensions: stationarity of m g z_G + sum lambda_i (|L_i|^2 -
l_i^2) is the wrench balance with f_i = 2 lambda_i l_i; inactive (slack) cables get f_i = 0.

:class:`EnergyNLP` builds this NLP once per robot from :func:`problem.model.casadi_model` (the
equations' single source), with the lengths as parameters, and solves it with IPOPT.
:func:`complementarity_residual` is the yardstick for such answers (taut: length residual; slack:
only stretch counts; always the wrench balance).

Sagging cables (Irvine's elastic catenary, :func:`problem.cables.catenary_span`) never go slack;
their equilibrium is the minimum of the total potential energy over z = [q, H, V]:

    Pi = m g z_G(q) + sum_i [ U_i(H_i, V_i) + w_i (L0_i z_A,i(q) + Zbar_i(H_i, V_i)) ]

subject to each cable's two span rows (its catenary reaches its anchor), U_i the strain energy
and w_i (L0_i z_A,i + Zbar_i) the cable's own weight times its height, integrated along it
(:func:`catenary_energy`). For given end points a catenary's (H, V) is unique, so this is the
minimum over q of the energy with the forces eliminated, and its stationarity is the wrench
balance: :class:`SaggingEnergyNLP`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import equations, model
from .compiled import c_name
from .ops import CasadiOps, NumpyOps
from .robot import Robot

#: a cable shorter than its given length by more than this (m) counts as slack and carries no tension
SLACK_GAP = 1e-7
#: IPOPT solvers kept per NLP (one per iteration/time cap recently asked for)
MAX_CACHED_SOLVERS = 8
#: the unit (N) in which :class:`SaggingEnergyNLP` gives IPOPT the forces H and V, so that they are
#: of order one like the pose's metres and radians; the iteration counts of the nearly slack
#: (edge) cases depend on it erratically, and 30 N solved all 125 sagging cases of the standard suite
FORCE_SCALE = 30.0


def potential_energy(robot: Robot, z: np.ndarray) -> float:
    """m g times the height of the centre of gravity at the pose of ``z``."""
    rotation = model.rotation_matrix(np.asarray(z[3:6], dtype=float)).reshape(3, 3)
    return robot.weight * float(z[2] + rotation[2] @ robot.center_of_gravity)


def complementarity_residual(
    robot: Robot, z: np.ndarray, lengths: np.ndarray, residual: np.ndarray | None = None
) -> np.ndarray:
    """Residual of the slack-aware equilibrium.

    Per cable, ``min(f_i, l_i - |L_i|)``: zero exactly when the cable is taut at its length with
    f_i >= 0, or slack (|L_i| <= l_i) with f_i = 0; then the force and moment balance. For an
    all-taut equilibrium it equals the paper's residual up to sign, so its square sum is Delta.

    Parameters
    ----------
    robot : Robot
        The robot.
    z : numpy.ndarray
        The answer [X, angles, tensions], shape (6 + n,).
    lengths : numpy.ndarray
        The given cable lengths, shape (n,).
    residual : numpy.ndarray, optional
        The paper's residual r(z) if already evaluated (it is not evaluated again).

    Returns
    -------
    numpy.ndarray
        Shape (n + 6,), like :func:`problem.model.residuals` (a sagging robot's residual itself).
    """
    z = np.asarray(z, dtype=float)
    r = np.array(model.residuals(robot, z, lengths) if residual is None else residual, dtype=float)
    if robot.cables.sagging:
        return r  # a catenary never goes slack (it hangs, H > 0): its span rows hold as they are
    n = robot.n_cables
    r[:n] = np.minimum(z[6:], -r[:n])
    return r


def hanging_start(robot: Robot, lengths: np.ndarray, sweeps: int = 100) -> np.ndarray:
    """A level start pose that stretches no cable, as low as the cables allow.

    Energy minimisation has local minima, so the start is where a hanging platform would be:
    from below the anchors' centroid, alternating projections onto the balls |X - (P_i - B_i)|
    <= l_i (the reach of each cable at a level pose) find a point reached by every cable, which
    then drops until a cable is taut; clipped into the position box. If no level pose is reached
    by all cables, the projections end near the closest one and IPOPT starts infeasible.
    """
    lengths = np.asarray(lengths, dtype=float)
    ends = robot.anchors - robot.attachments  # where X would be for each cable at a level pose
    point = np.array([*ends[:, :2].mean(axis=0), ends[:, 2].min() - lengths.min()])
    for _ in range(sweeps):
        for end, reach in zip(ends, lengths, strict=True):
            offset = point - end
            distance = np.linalg.norm(offset)
            if distance > reach:
                point = end + offset * (reach / distance)
    horizontal = np.linalg.norm(ends[:, :2] - point[:2], axis=1)
    drop = np.sqrt(np.maximum(lengths**2 - horizontal**2, 0.0))
    pose = np.concatenate([point[:2], [np.max(ends[:, 2] - drop)], np.zeros(3)])
    return np.clip(pose, robot.bounds.lower[:6], robot.bounds.upper[:6])


@dataclass(frozen=True)
class EnergyResult:
    """One IPOPT solve: pose (6), tensions (n) from the multipliers, the energy m g z_G, IPOPT's
    iterations and return status, and its own call counts of the constraint function
    (``nfev``) and constraint Jacobian (``njev``)."""

    pose: np.ndarray
    tensions: np.ndarray
    energy: float
    iterations: int
    solved: bool
    status: str
    nfev: int
    njev: int

    @property
    def z(self) -> np.ndarray:
        return np.concatenate([self.pose, self.tensions])


class EnergyNLP:
    """min z_G(q) s.t. |L_i(q)|^2 - l_i^2 <= 0, q in the robot's pose box; lengths are parameters.

    The objective is z_G itself (energy / (m g)), which scales well for any mass; the tensions
    are rescaled accordingly: f_i = 2 m g lambda_i l_i. The graph is built once; IPOPT solvers
    (~7 ms to create) are kept for the last few (iteration cap, time cap) pairs, since IPOPT takes
    its limits at creation only and restarts ask for what is left of the budget.
    """

    def __init__(self, robot: Robot, tol: float = 1e-12):
        self.robot = robot
        self.tol = tol
        cm = model.casadi_model(robot)
        q = cm.z[:6]
        self._nlp = {
            "x": q,
            "p": cm.lengths,
            "f": cm.cog_height(cm.z),
            "g": cm.squared_lengths_expr - cm.lengths**2,
        }
        self._solvers: dict[tuple[int, float], ca.Function] = {}

    def _solver(self, max_iter: int, max_wall_time: float) -> ca.Function:
        key = (max_iter, max_wall_time)
        if key not in self._solvers:
            if len(self._solvers) >= MAX_CACHED_SOLVERS:
                self._solvers.pop(next(iter(self._solvers)))
            options = {
                "print_time": False,
                "ipopt.print_level": 0,
                "ipopt.sb": "yes",
                "ipopt.tol": self.tol,
                "ipopt.max_iter": max_iter,
                "ipopt.max_wall_time": max_wall_time,
            }
            self._solvers[key] = ca.nlpsol(c_name("energy", self.robot.name), "ipopt", self._nlp, options)
        return self._solvers[key]

    def solve(
        self, lengths: np.ndarray, start: np.ndarray, *, max_iter: int = 500, max_wall_time: float = 1e6
    ) -> EnergyResult:
        """Minimise from the start pose ``start`` (6,) for the cable ``lengths`` (n,)."""
        lengths = np.asarray(lengths, dtype=float)
        lower, upper = self.robot.bounds.lower[:6], self.robot.bounds.upper[:6]
        solver = self._solver(int(max_iter), float(max_wall_time))
        out = solver(x0=np.clip(start, lower, upper), p=lengths, lbx=lower, ubx=upper, lbg=-np.inf, ubg=0.0)
        stats = solver.stats()
        pose = np.array(out["x"], dtype=float).reshape(-1)
        multipliers = np.maximum(np.array(out["lam_g"], dtype=float).reshape(-1), 0.0)
        actual = model.inverse_kinematics(self.robot, pose)
        tensions = np.where(lengths - actual > SLACK_GAP, 0.0, 2.0 * self.robot.weight * multipliers * lengths)
        return self._result(pose, tensions, out, stats)

    def _result(self, pose: np.ndarray, tensions: np.ndarray, out: dict, stats: dict) -> EnergyResult:
        """One IPOPT solve's answer with its energy (the objective is in units of m g) and counters."""
        return EnergyResult(
            pose=pose,
            tensions=tensions,
            energy=self.robot.weight * float(out["f"]),
            iterations=int(stats.get("iter_count", 0)),
            solved=bool(stats.get("success", False)),
            status=str(stats.get("return_status", "unknown")),
            nfev=int(stats.get("n_call_nlp_g", 0)),
            njev=int(stats.get("n_call_nlp_jac_g", 0)),
        )


def catenary_energy(ops, horizontal, vertical, length, stiffness, weight):
    """A sagging cable's strain energy U and the integral Zbar of its height along it.

    With s the unstrained coordinate from the attachment (s = 0) to the anchor (s = L0), the
    vertical force at s is V_s = V - w (L0 - s), the tension T(s) = sqrt(H^2 + V_s^2), and the
    height above the attachment z(s) has dz/ds = (V_s / T) (1 + T / EA) (Irvine), z(0) = 0,
    z(L0) = v of :func:`problem.cables.catenary_span`. Then

        U = (1 / (2 EA)) int_0^L0 T^2 ds = (H^2 L0 + (V^3 - V_0^3) / (3 w)) / (2 EA)
        Zbar = int_0^L0 z ds = L0 v - int_0^L0 s z'(s) ds
             = L0 v - (V_0 L0^2 / 2 + w L0^3 / 3) / EA
               - (V T_1 - V_0 T_0 - H^2 [asinh(V / H) - asinh(V_0 / H)] - 2 V_0 (T_1 - T_0)) / (2 w^2)

    (by parts; V_0 = V - w L0 the vertical force at the attachment, T_0 and T_1 the tensions at
    the attachment and the anchor). The cable's gravitational energy is w (L0 z_A + Zbar), z_A
    the attachment's height.

    Parameters
    ----------
    ops
        :class:`problem.ops.NumpyOps` or :class:`problem.ops.CasadiOps` (``sqrt``, ``asinh``).
    horizontal, vertical, length, stiffness, weight
        H > 0 and V at the anchor end (N), L0 (m), EA (N) and w (N/m), per cable, as
        :func:`problem.cables.catenary_span` takes them.

    Returns
    -------
    strain, area
        U (J) and Zbar (m^2), per cable.
    """
    low = vertical - weight * length
    top = ops.sqrt(horizontal * horizontal + vertical * vertical)
    bottom = ops.sqrt(horizontal * horizontal + low * low)
    strain = (horizontal * horizontal * length + (vertical**3 - low**3) / (3 * weight)) / (2 * stiffness)
    rise = (vertical * length - weight * length * length / 2) / stiffness + (top - bottom) / weight
    stretch = (low * length * length / 2 + weight * length**3 / 3) / stiffness
    arcs = ops.asinh(vertical / horizontal) - ops.asinh(low / horizontal)
    moment = (vertical * top - low * bottom - horizontal * horizontal * arcs - 2 * low * (top - bottom)) / (
        2 * weight * weight)
    return strain, length * rise - stretch - moment


def total_potential_energy(robot: Robot, z: np.ndarray, lengths: np.ndarray) -> float:
    """Pi of a sagging robot at ``z`` = [q, H, V] for the unstrained ``lengths`` (J): the
    platform's m g z_G plus each catenary's strain and gravitational energy (module docstring).
    Meaningful where the span rows hold (each catenary reaches its anchor)."""
    z = np.asarray(z, dtype=float)
    n = robot.n_cables
    strain, area = catenary_energy(NumpyOps, z[6:6 + n], z[6 + n:], np.asarray(lengths, dtype=float),
                                   robot.cables.stiffness, robot.cable_weights)
    heights = model.attachment_world(robot, z[:6])[:, 2]
    return potential_energy(robot, z) + float(np.sum(strain + robot.cable_weights * (lengths * heights + area)))


def straight_forces(robot: Robot, pose: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """[H, V] of weightless straight cables along the chords at ``pose``, each pulling m g / n,
    plus each cable's weight w L0 on V: a sagging solve's start for the forces, shape (2n,)."""
    forces = model.chord_forces(model.chords(robot, pose), robot.weight / robot.n_cables)
    forces[robot.n_cables:] += robot.cable_weights * np.asarray(lengths, dtype=float)
    return forces


class SaggingEnergyNLP(EnergyNLP):
    """min Pi(q, H, V) / (m g) s.t. the span rows of :func:`problem.model.casadi_model`'s residual,
    z in the robot's bounds (H >= its small positive lower bound); the lengths L0 are parameters.

    The forces enter IPOPT in units of :data:`FORCE_SCALE`; the result's ``tensions`` are
    [H_1..H_n, V_1..V_n] (N), so :attr:`EnergyResult.z` is the sagging unknowns' layout, and its
    ``energy`` is Pi (J). The solvers are cached as :class:`EnergyNLP`'s are.
    """

    def __init__(self, robot: Robot, tol: float = 1e-12):
        self.robot = robot
        self.tol = tol
        n = robot.n_cables
        cm = model.casadi_model(robot)
        self._scale = np.concatenate([np.ones(6), np.full(2 * n, FORCE_SCALE)])
        x = ca.SX.sym("x", robot.n_unknowns)
        z = x * self._scale
        lengths = cm.lengths
        weights = ca.DM(robot.cable_weights)
        strain, area = catenary_energy(CasadiOps, z[6:6 + n], z[6 + n:], lengths,
                                       ca.DM(robot.cables.stiffness), weights)
        row = equations.rotation(CasadiOps, z[3], z[4], z[5])[2]  # the attachments' heights: Z + (R B_i)_z
        heights = z[2] + sum(row[k] * ca.DM(robot.attachments[:, k]) for k in range(3))
        cables_energy = ca.sum1(strain + weights * (lengths * heights + area))
        self._nlp = {
            "x": x,
            "p": lengths,
            "f": cm.cog_height(z) + cables_energy / robot.weight,
            "g": cm.residual(z, lengths)[: 2 * n],
        }
        self._solvers: dict[tuple[int, float], ca.Function] = {}

    def solve(
        self, lengths: np.ndarray, start: np.ndarray, *, max_iter: int = 500, max_wall_time: float = 1e6
    ) -> EnergyResult:
        """Minimise from the start pose ``start`` (its first 6 entries), the forces starting at
        :func:`straight_forces` there, for the unstrained ``lengths`` (n,)."""
        lengths = np.asarray(lengths, dtype=float)
        lower, upper = self.robot.bounds.lower, self.robot.bounds.upper
        pose = np.clip(np.asarray(start, dtype=float)[:6], lower[:6], upper[:6])
        x0 = np.clip(np.concatenate([pose, straight_forces(self.robot, pose, lengths)]), lower, upper)
        solver = self._solver(int(max_iter), float(max_wall_time))
        out = solver(x0=x0 / self._scale, p=lengths, lbx=lower / self._scale, ubx=upper / self._scale,
                     lbg=0.0, ubg=0.0)
        stats = solver.stats()
        z = np.array(out["x"], dtype=float).reshape(-1) * self._scale
        return self._result(z[:6], z[6:], out, stats)
