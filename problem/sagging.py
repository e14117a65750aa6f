"""Numerics of sagging cables (Irvine's elastic catenary, :func:`problem.cables.catenary_span`).

A sagging robot's unknowns are ``z = [X, Y, Z, theta, phi, psi, H_1..H_n, V_1..V_n]`` and its
residual ``[h_i - |L_i,xy| (n), v_i - L_i,z (n), F (3), M (3)]`` (:func:`problem.equations.sagging_residual`).
This module solves the problems in which the given lengths L0 are unknowns too:

* :func:`forces_from_tensions`: per cable, the (H, V, L0) whose catenary spans the attachment to
  the anchor with a given tension at the attachment (``cdpr-bench lengths --tensions``);
* :func:`static_forces`: at a fixed pose, the forces and lengths that balance it
  (``cdpr-bench lengths`` without ``--tensions``), least squares over all 2n + 6 rows;
* :func:`equilibrium_at`: some pose coordinates fixed, the others, the forces and the lengths
  solved from the whole residual (the sagging cases of :mod:`problem.poses`).

Every solve ends in a trust-region polish at the tightest tolerances with the exact (AD)
Jacobian, so its answers satisfy the model to rounding error (about 1e-13 m and N).
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from . import cables, model
from .errors import PoseError
from .ops import CasadiOps
from .robot import Bounds, Robot
from .statics import TensionSolver

#: how far from balance (N, N m, m) a pose's static forces may be and still hold it
STATIC_TOLERANCE = 1e-7


def _polish(residual, jacobian, start: np.ndarray) -> np.ndarray:
    """A root (or least-squares point) of ``residual`` from ``start`` at the tightest tolerances."""
    return least_squares(residual, start, jac=jacobian, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                         max_nfev=400).x


@lru_cache(maxsize=1)
def _one_cable() -> ca.Function:
    """(h, v, tension at the attachment) of one catenary and their Jacobian in (H, V, L0)."""
    unknowns, params = ca.SX.sym("hvl", 3), ca.SX.sym("ew", 2)
    horizontal, vertical, length = unknowns[0], unknowns[1], unknowns[2]
    h, v = cables.catenary_span(CasadiOps, horizontal, vertical, length, params[0], params[1])
    tension = cables.attachment_tension(CasadiOps, horizontal, vertical, length, params[1])
    out = ca.vertcat(h, v, tension)
    return ca.Function("one_catenary", [unknowns, params], [out, ca.jacobian(out, unknowns)])


def straight_forces(robot: Robot, pose: np.ndarray, tensions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(H, V) and L0 of straight elastic cables pulling with ``tensions`` along the chords: the
    weightless limit, each solve's start."""
    chord = model.chords(robot, pose)
    lengths = np.linalg.norm(chord, axis=1) / (1 + tensions / robot.cables.stiffness)
    forces = model.chord_forces(chord, tensions)
    forces[robot.n_cables:] += robot.cable_weights * lengths
    return forces, lengths


def forces_from_tensions(robot: Robot, pose: np.ndarray, tensions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each cable's (H, V) and unstrained length L0 when it spans its chord at ``pose`` with
    tension ``tensions[i]`` at the attachment (3 equations in 3 unknowns per cable).

    Returns
    -------
    forces, lengths
        [H_1..H_n, V_1..V_n] (N) and L0 (m); NaN for a cable whose solve left its spans or its
        tension off by more than STATIC_TOLERANCE (m, N).
    """
    n = robot.n_cables
    tensions = np.asarray(tensions, dtype=float)
    chord = model.chords(robot, pose)
    start_forces, start_lengths = straight_forces(robot, pose, tensions)
    function = _one_cable()
    forces, lengths = np.empty(2 * n), np.empty(n)
    for i in range(n):
        target = np.array([np.hypot(chord[i, 0], chord[i, 1]), chord[i, 2], tensions[i]])
        params = np.array([robot.cables.stiffness[i], robot.cable_weights[i]])
        found = _polish(lambda x, p=params, t=target: function(x, p)[0].full().ravel() - t,
                        lambda x, p=params: function(x, p)[1].full(),
                        np.array([start_forces[i], start_forces[n + i], start_lengths[i]]))
        if not np.max(np.abs(np.ravel(function(found, params)[0].full()) - target)) <= STATIC_TOLERANCE:
            found = np.full(3, np.nan)
        forces[i], forces[n + i], lengths[i] = found
    return forces, lengths


def _joint(robot: Robot, base: np.ndarray, solved: list[int]):
    """Residual and Jacobian in x = [z[solved], L0] with the other entries of z at ``base``."""
    k = len(solved)

    def split(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = base.copy()
        z[solved] = x[:k]
        return z, x[k:]

    def residual(x: np.ndarray) -> np.ndarray:
        return model.residual_at(robot, *split(x))

    def jacobian(x: np.ndarray) -> np.ndarray:
        z, lengths = split(x)
        (by_lengths,) = model.evaluate_at(robot, "length_sensitivity", z, lengths)
        return np.hstack([model.jacobian_at(robot, z, lengths)[:, solved], by_lengths])

    return residual, jacobian, split


def static_forces(robot: Robot, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The forces and unstrained lengths that hold ``pose`` in equilibrium (least squares over the
    2n + 6 rows in the 3n unknowns), from the straight cables' static tensions.

    Returns
    -------
    forces, lengths, imbalance
        [H, V] (N), L0 (m), and the norm of the residual left (0 at an equilibrium pose).
    """
    pose = np.asarray(pose, dtype=float)
    n = robot.n_cables
    straight = TensionSolver(ideal_twin(robot)).solve(pose).tensions
    if not np.all(np.isfinite(straight)):
        raise PoseError(f"--pose is no equilibrium of robot '{robot.name}' within its tension limits; give --tensions")
    forces, lengths = forces_from_tensions(robot, pose, straight)
    base = np.concatenate([pose, forces])
    residual, jacobian, split = _joint(robot, base, list(range(6, 6 + 2 * n)))
    found = _polish(residual, jacobian, np.concatenate([forces, lengths]))
    z, lengths = split(found)
    return z[6:], lengths, float(np.linalg.norm(residual(found)))


def equilibrium_at(robot: Robot, z: np.ndarray, solved: list[int],
                   tensions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An equilibrium with the entries of z outside ``solved`` held fixed.

    Parameters
    ----------
    robot
        A sagging robot.
    z
        Shape (6 + 2n,): the fixed pose coordinates and the solved ones' start.
    solved
        Indices into z of the pose coordinates solved (the forces and the lengths always are).
    tensions
        Start tensions of straight cables at z's pose (each cable's start forces and length).

    Returns
    -------
    z, lengths
        The equilibrium and its unstrained lengths L0.
    """
    n = robot.n_cables
    forces, lengths = straight_forces(robot, z[:6], np.asarray(tensions, dtype=float))
    base = np.concatenate([z[:6], forces])
    unknowns = [*solved, *range(6, 6 + 2 * n)]
    residual, jacobian, split = _joint(robot, base, unknowns)
    return split(_polish(residual, jacobian, np.concatenate([base[unknowns], lengths])))


def ideal_twin(robot: Robot) -> Robot:
    """The robot with ideal cables and the straight cables' tension box: the starts of the solves."""
    n = robot.n_cables
    bounds = Bounds(robot.bounds.lower[: 6 + n], robot.bounds.upper[: 6 + n])
    return dataclasses.replace(robot, cables=cables.IDEAL, bounds=bounds)
