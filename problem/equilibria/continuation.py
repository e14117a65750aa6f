"""Continuation of one equilibrium in a model parameter sigma from 0 to 1 (pulleys, sagging cables).

The oracle's answers for a model that is not polynomial are those of a polynomial model (sigma
= 0: point anchors, or straight cables) followed along a homotopy of robots ``robot_at(sigma)``
to the robot itself (sigma = 1): a linear predictor in sigma through the last two points, then a
corrector (Newton's method on the model's own residual) at the new sigma; the step (the first
one at most) doubles after a success and halves where the corrector does not land close to the
prediction, and a path is lost below MIN_STEP (it turned back, or met another path).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..robot import Robot

#: the first continuation step in sigma; later steps double back up to it after a success, and
#: halve after a failure
FIRST_STEP = 0.125
#: a step below this fails the path (it turned back or met another one)
MIN_STEP = 1.0 / 1024
#: iterations of Newton's method per step
NEWTON_ITERATIONS = 8
#: a step lands when the corrector's max |r| is below this times max(1, m g)
LANDED = 1e-10
#: and it moved the predicted pose by less than this (m, rad) and its forces by less than this
#: times max(1, m g): a path that jumps to another one moves far more
PREDICTION_GAP = 1e-2

#: corrects a predicted z on the robot of one sigma: (z, max |r| there)
Corrector = Callable[[Robot, np.ndarray], tuple[np.ndarray, float]]


def landed(weight: float, guess: np.ndarray, z: np.ndarray, residual: float) -> bool:
    """The corrector went from ``guess`` to ``z`` with max |r| ``residual``: on the path, not
    another (``weight`` is the robot's m g, the scale of its forces)."""
    scale = max(1.0, weight)
    pose_gap = float(np.max(np.abs(z[:6] - guess[:6])))
    force_gap = float(np.max(np.abs(z[6:] - guess[6:]), initial=0.0))
    return bool(np.isfinite(residual) and residual < LANDED * scale and pose_gap < PREDICTION_GAP
                and force_gap < PREDICTION_GAP * scale)


def follow_path(robot_at: Callable[[float], Robot], start: np.ndarray, correct: Corrector,
                first_guess: Callable[[float], np.ndarray] | None = None,
                first_step: float = FIRST_STEP) -> tuple[np.ndarray, float] | None:
    """Follow the equilibrium ``start`` of ``robot_at(0)`` to ``robot_at(1)``.

    Parameters
    ----------
    robot_at
        The robot of each sigma in [0, 1] (called with the same floats again and again: cache it,
        so each step's compiled model is built once for every path that passes there).
    start
        The equilibrium at sigma = 0, in the layout of the unknowns of every ``robot_at(sigma > 0)``.
    correct
        The corrector (module docstring).
    first_guess
        The prediction at a sigma while only ``start`` is known (default: ``start`` itself), for a
        model whose equilibria leave sigma = 0 in a way a straight line from ``start`` misses.
    first_step
        The first step in sigma, and the longest: FIRST_STEP, or up to 1 (the whole way at once)
        for a model whose equilibria move little from sigma = 0 to 1.

    Returns
    -------
    tuple or None
        The z that arrives at sigma = 1 and its max |r|, or None when the path was lost.
    """
    z, sigma, step = start, 0.0, first_step
    previous: tuple[float, np.ndarray] | None = None
    residual = 0.0
    while sigma < 1.0:
        target = min(1.0, sigma + step)
        if previous is not None:
            guess = z + (z - previous[1]) * (target - sigma) / (sigma - previous[0])
        else:
            guess = start if first_guess is None else first_guess(target)
        robot = robot_at(target)
        moved, residual = correct(robot, guess)
        if landed(robot.weight, guess, moved, residual):
            previous, z, sigma = (sigma, z), moved, target
            step = min(first_step, 2 * step)
            continue
        step /= 2
        if step < MIN_STEP:
            return None
    return z, residual
