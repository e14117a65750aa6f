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

from dataclasses import dataclass
from functools import cached_property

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


@dataclass(frozen=True)
class RootTable:
    """What labelling needs of a case's equilibria, small enough to store: the poses (k, 6) of
    its roots and whether each is stable, feasible and in bounds (k,)."""

    root_poses: np.ndarray
    root_physical: np.ndarray

    @classmethod
    def of(cls, found: EquilibriumSet) -> RootTable:
        """The table of an equilibrium set (sharing its cached rotations)."""
        table = cls(found.root_poses, np.array([s.physical for s in found.solutions], dtype=bool))
        table.__dict__["root_rotations"] = found.root_rotations
        return table

    @cached_property
    def root_rotations(self) -> np.ndarray:
        """(k, 3, 3) rotation matrices of :attr:`root_poses`."""
        return rotation_matrix(self.root_poses[:, 3:6]).reshape(-1, 3, 3)


def _nearest(roots: RootTable, z: np.ndarray) -> tuple[int, float, float]:
    """Index of the root nearest to z and its position and orientation distances."""
    if len(roots.root_poses) == 0:
        return -1, np.inf, np.inf
    pos = np.linalg.norm(roots.root_poses[:, :3] - z[:3], axis=1)
    rot = rotation_angles(rotation_matrix(z[3:6]), roots.root_rotations)
    best = int(np.argmin(pos / POSITION_TOLERANCE + rot / ORIENTATION_TOLERANCE))
    return best, float(pos[best]), float(rot[best])


def classify_answer(equilibria: EquilibriumSet | RootTable, answer: np.ndarray, truth: np.ndarray) -> str:
    """Label ``answer`` (z of a DK method) against the equilibria of its case with truth ``truth``."""
    roots = equilibria if isinstance(equilibria, RootTable) else RootTable.of(equilibria)
    answer = np.asarray(answer, dtype=float)
    if not np.all(np.isfinite(answer[:6])):
        return NONE
    index, pos, rot = _nearest(roots, answer)
    if index < 0 or pos > POSITION_TOLERANCE or rot > ORIENTATION_TOLERANCE:
        return NONE
    if index == _nearest(roots, np.asarray(truth, dtype=float))[0]:
        return GENERATING
    return OTHER_STABLE_FEASIBLE if roots.root_physical[index] else INFEASIBLE_ROOT
