"""Which equilibrium a DK answer reached, judged against the full set of equilibria.

Comparing an answer with the generating pose alone cannot tell "wrong" from "another valid
equilibrium". Here the answer is matched to the nearest real root (position error plus
orientation error, the rotation angle of R_root^T R, so Euler aliases match) and labelled:

* ``generating``            the root nearest to the case's truth;
* ``other-stable-feasible`` another root that is stable, feasible and in bounds;
* ``infeasible-root``       another root, but one with a negative tension, outside the bounds or
  not stable (not an answer the robot can hang in);
* ``none``                  no root within the tolerances (the method did not converge to a root).
"""

from __future__ import annotations

import numpy as np

from ..model import rotation_matrix
from ..scoring import rotation_angles
from .solve import EquilibriumSet

GENERATING = "generating"
OTHER_STABLE_FEASIBLE = "other-stable-feasible"
INFEASIBLE_ROOT = "infeasible-root"
NONE = "none"
LABELS = (GENERATING, OTHER_STABLE_FEASIBLE, INFEASIBLE_ROOT, NONE)

#: an answer within these distances of a root counts as having reached it (m, rad); the paper's
#: own GA answers sit ~5 mm / ~0.01 rad from the exact equilibrium and still count
POSITION_TOLERANCE = 0.02
ORIENTATION_TOLERANCE = 0.05


def _nearest(equilibria: EquilibriumSet, z: np.ndarray) -> tuple[int, float, float]:
    """Index of the root nearest to z and its position and orientation distances."""
    if not equilibria.solutions:
        return -1, np.inf, np.inf
    pos = np.linalg.norm(equilibria.root_poses[:, :3] - z[:3], axis=1)
    rot = rotation_angles(rotation_matrix(z[3:6]), equilibria.root_rotations)
    best = int(np.argmin(pos / POSITION_TOLERANCE + rot / ORIENTATION_TOLERANCE))
    return best, float(pos[best]), float(rot[best])


def classify_answer(equilibria: EquilibriumSet, answer: np.ndarray, truth: np.ndarray) -> str:
    """Label ``answer`` (z of a DK method) against ``equilibria`` of its case with truth ``truth``."""
    answer = np.asarray(answer, dtype=float)
    if not np.all(np.isfinite(answer[:6])):
        return NONE
    index, pos, rot = _nearest(equilibria, answer)
    if index < 0 or pos > POSITION_TOLERANCE or rot > ORIENTATION_TOLERANCE:
        return NONE
    if index == _nearest(equilibria, np.asarray(truth, dtype=float))[0]:
        return GENERATING
    return OTHER_STABLE_FEASIBLE if equilibria.solutions[index].physical else INFEASIBLE_ROOT
