"""Whether a case's stated truth solves the equations at its lengths.

A case file, a trajectory file and the suites all state a true unknown vector z next to the cable
lengths; every reader refuses a truth that does not solve the equations there, with the sentence
:func:`truth_mismatch` returns. It is physics (the residual of :func:`problem.model.residual_at`), so it
lives here rather than in the file formats that use it.
"""

from __future__ import annotations

import numpy as np

from . import model
from .robot import Robot

#: how far a case's truth may be from solving the equations at its lengths (m; times m g for the
#: balance, in N and N m)
TRUTH_TOLERANCE = 1e-6


def truth_mismatch(robot: Robot, lengths: np.ndarray, truth: np.ndarray) -> str | None:
    """Why ``truth`` is not a solution of the equations at ``lengths`` (see :data:`TRUTH_TOLERANCE`), or None.

    Parameters
    ----------
    robot
        The robot of the case.
    lengths
        The case's cable lengths (n,).
    truth
        Its true unknowns z = [X, Y, Z, theta, phi, psi, f_1..f_n].

    Returns
    -------
    str or None
        A sentence naming the first violated equation, None when the truth solves them all.
    """
    n = robot.n_cables
    residual = model.residual_at(robot, truth, lengths)
    excess = residual[:n]  # distance at the true pose minus the given length
    slack = truth[6 : 6 + n] == 0.0  # sagging robots: H = 0 (their V rows come after, in the balance's norm)
    wrong = ~(np.abs(excess) <= TRUTH_TOLERANCE) & ~(slack & (excess <= TRUTH_TOLERANCE))
    if wrong.any():
        i = int(np.flatnonzero(wrong)[0])
        return (
            f"the truth does not fit length l{i + 1}: the cable spans {lengths[i] + excess[i]:.9g} m at the true pose, "
            f"not {lengths[i]:.9g} m (tolerance {TRUTH_TOLERANCE:g} m)"
        )
    imbalance = float(np.linalg.norm(residual[n:]))
    if not imbalance <= TRUTH_TOLERANCE * robot.weight:
        return (
            f"the truth is not an equilibrium: its force and moment balance is off by {imbalance:.3g} "
            f"(tolerance {TRUTH_TOLERANCE:g} m g)"
        )
    return None
