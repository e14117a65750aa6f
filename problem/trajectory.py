"""Trajectories with known truth: smooth cable-length profiles and the equilibrium path along them.

A trajectory moves the lengths from those of one case to those of another along a quintic blend
v(t) = v_A + s(t / T) (v_B - v_A), s(u) = 10 u^3 - 15 u^4 + 6 u^5, which starts and stops with
zero velocity and acceleration (a rest-to-rest move), of the two true poses (the lengths are then
those of the blended pose) or of the two cases' lengths (:func:`case_to_case`). The true pose and tensions
at each step are found by continuation: Newton's method on the square DK system r(z) = 0 from the
previous step's equilibrium, starting at case A's truth. The path is verified step by step (it
solves the equations, stays stable, inside the bounds and the tension limits) and must arrive at
case B's truth; otherwise it crossed a fold or reached another branch, and no trajectory is made.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import model, scoring
from .errors import CdprError
from .poses import Case
from .robot import Robot

#: a step's equilibrium must solve the DK equations to this max |r| (m and N)
PATH_RESIDUAL = 1e-10
#: Newton iterations per continuation step before the step counts as failed
NEWTON_ITERATIONS = 8
#: the path must end within these of case B's truth (m, rad)
END_TOLERANCE = 1e-6


class TrajectoryError(CdprError):
    """No verified equilibrium path for the requested move (or a bad trajectory request)."""


@dataclass(frozen=True)
class Trajectory:
    """Times ``t`` (T,), lengths (T, n) and the true equilibria ``truth`` (T, 6 + n) of a
    trajectory (None for a trajectory read from a file without them)."""

    t: np.ndarray
    lengths: np.ndarray
    truth: np.ndarray | None


def quintic_profile(start: np.ndarray, end: np.ndarray, rate: float, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Times and values of the rest-to-rest blend from the vector ``start`` to ``end``, sampled at
    ``rate`` Hz for ``seconds`` (both ends included: round(rate * seconds) + 1 steps)."""
    if not (np.isfinite(rate) and rate > 0 and np.isfinite(seconds) and seconds > 0):
        raise TrajectoryError(f"rate and seconds must be positive, got rate {rate!r} and seconds {seconds!r}")
    steps = int(round(rate * seconds))
    if steps < 1:
        raise TrajectoryError(f"rate {rate} Hz for {seconds} s gives no step")
    t = np.arange(steps + 1) / rate
    u = t / t[-1]
    blend = u**3 * (10 - 15 * u + 6 * u**2)
    return t, start + blend[:, None] * (end - start)


def _newton(robot: Robot, z: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, float]:
    """Newton on the square system r(z) = 0 from ``z``; the last iterate and its max |r|."""
    size = np.inf
    for _ in range(NEWTON_ITERATIONS):
        residual = model.residual_at(robot, z, lengths)
        size = float(np.max(np.abs(residual)))
        if size <= PATH_RESIDUAL:
            break
        try:
            z = z - np.linalg.solve(model.jacobian_at(robot, z, lengths), residual)
        except np.linalg.LinAlgError:
            break
    return z, size


def _outside(robot: Robot, z: np.ndarray) -> str:
    """The first component of ``z`` outside the robot's box, e.g. 'f2 = -0.031 < 0' (a sagging
    robot's forces are H1..Hn, V1..Vn)."""
    cables = range(1, robot.n_cables + 1)
    forces = [*(f"H{i}" for i in cables), *(f"V{i}" for i in cables)] if robot.cables.sagging else [
        f"f{i}" for i in cables]
    names = ["X", "Y", "Z", "theta", "phi", "psi", *forces]
    lower, upper = robot.bounds.lower, robot.bounds.upper
    k = int(np.argmax((z < lower) | (z > upper)))
    limit = f"< {lower[k]:g}" if z[k] < lower[k] else f"> {upper[k]:g}"
    return f"{names[k]} = {z[k]:.3g} {limit}"


def equilibrium_path(
    robot: Robot, t: np.ndarray, lengths: np.ndarray, start: np.ndarray, end: np.ndarray
) -> Trajectory:
    """The verified equilibrium path along ``lengths`` (T, n) from the equilibrium ``start`` of
    ``lengths[0]`` to ``end``, the truth of ``lengths[-1]`` (see the module docstring)."""
    truth = np.empty((len(lengths), robot.n_unknowns))
    z = np.asarray(start, dtype=float)
    for k, step_lengths in enumerate(lengths):
        z, size = _newton(robot, z, step_lengths)
        where = f"step {k} (t = {t[k]:.6g} s)"
        if not size <= PATH_RESIDUAL:
            raise TrajectoryError(
                f"{where}: continuation lost the equilibrium (max |r| {size:.3g}); a fold lies on the way"
            )
        if not robot.bounds.contains(z):
            raise TrajectoryError(f"{where}: the equilibrium leaves the bounds on the way ({_outside(robot, z)})")
        # a sagging cable's energy needs the given lengths (the others' verdicts stay as they were)
        if not scoring.stability(robot, z, lengths=step_lengths if robot.cables.sagging else None).stable:
            raise TrajectoryError(f"{where}: the equilibrium turns unstable on the way")
        truth[k] = z
    position, orientation = scoring.position_error(z, end), scoring.orientation_error(z, end)
    if position > END_TOLERANCE or orientation > END_TOLERANCE:
        raise TrajectoryError(
            f"the equilibrium path ends {position:.3g} m and {orientation:.3g} rad away from the target case's truth: "
            "it reached another branch; choose other cases"
        )
    return Trajectory(t, np.asarray(lengths, dtype=float), truth)


def case_to_case(
    robot: Robot, start: Case, end: Case, rate: float, seconds: float, profile: str = "pose"
) -> Trajectory:
    """The trajectory from case ``start`` to case ``end`` (both of ``robot``).

    ``profile`` ``pose`` blends the two true poses and takes the lengths of the blended pose at
    each step (inverse kinematics; for sagging cables the straight distance plus the blend of the
    two cases' differences between their lengths and distances, so the move ends at both cases'
    lengths); ``lengths`` blends the two cases' lengths directly. Both are
    smooth rest-to-rest length profiles; the first stays far more often where every cable pulls
    (measured on 30 moves between 6 cases each: 30, 28 and 28 feasible paths for paper, camera4
    and lift5, against 20, 2 and 0 with ``lengths``), as a planner moving the platform would."""
    if profile == "pose":
        t, poses = quintic_profile(start.truth[:6], end.truth[:6], rate, seconds)
        lengths = model.inverse_kinematics(robot, poses)
        if robot.cables.sagging:
            _, offsets = quintic_profile(*(case.lengths - model.inverse_kinematics(robot, case.truth[:6])
                                           for case in (start, end)), rate, seconds)
            lengths = lengths + offsets
    elif profile == "lengths":
        t, lengths = quintic_profile(start.lengths, end.lengths, rate, seconds)
    else:
        raise TrajectoryError(f"unknown profile '{profile}'; profiles: pose, lengths")
    return equilibrium_path(robot, t, lengths, start.truth, end.truth)
