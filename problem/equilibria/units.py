"""The oracle's unit of length: a robot is solved in units in which its geometry is of size 1 to 10.

The quadratic system (:mod:`problem.equilibria.polynomial`) is not scale-free in its numbers:
positions are in metres, squared lengths in square metres, and the tracker's and the
certificate's tolerances are absolute in places (a root "at infinity" is one of size above 1e3,
a seed is singular above a condition number of 1e11). The paper robot scaled by 1e5 thus had
every root "at infinity", and scaled by 1e-3 every path "singular". The equilibria themselves
scale exactly: with every length divided by c, positions divide by c while rotations and cable
forces stay the same (the force and moment balances are homogeneous in the lengths), and the
weight-scaled tensions t_i = f_i / (l_i m g) multiply by c. So the oracle divides the geometry
and the lengths by a power of ten c (:func:`length_scale`), solves, and multiplies the
positions back.

c is a power of ten so that the scaled geometry is the exact decimal geometry of the robot with
its decimal point moved (a robot file scaled by 1e5 finds the start systems of the original),
and it is 1 for every robot of size 1 m to 10 m, so the bundled robots and their shipped start
systems are unchanged.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

import numpy as np

from ..robot import Bounds, Robot


def length_scale(robot: Robot) -> float:
    """The power of ten c with the robot's largest coordinate (anchors, attachments, centre of
    gravity) in [c, 10 c): 1 for a robot of size 1 m to 10 m."""
    size = float(max(np.max(np.abs(robot.anchors)), np.max(np.abs(robot.attachments)),
                     np.max(np.abs(robot.center_of_gravity))))
    return 10.0 ** math.floor(math.log10(size)) if size > 0 else 1.0


@lru_cache(maxsize=64)
def nondimensional(robot: Robot) -> Robot:
    """``robot`` with every length divided by :func:`length_scale` (geometry, position bounds
    and sampling box; the angles and force bounds stay), or ``robot`` itself when that is 1.
    Cached per robot object, so its start systems and compiled models are built once."""
    c = length_scale(robot)
    if c == 1.0:
        return robot
    per_unknown = np.ones(robot.n_unknowns)
    per_unknown[:3] = c
    return replace(
        robot,
        anchors=robot.anchors / c,
        attachments=robot.attachments / c,
        center_of_gravity=robot.center_of_gravity / c,
        bounds=Bounds(robot.bounds.lower / per_unknown, robot.bounds.upper / per_unknown),
        sampling_position_min=robot.sampling_position_min / c,
        sampling_position_max=robot.sampling_position_max / c,
    )


def dimensional_pose(z: np.ndarray, c: float) -> np.ndarray:
    """An equilibrium z = [X, angles, forces] of the scaled robot in the robot's own units: the
    position times c (rotations and forces do not change with the unit of length)."""
    out = np.array(z, dtype=float)
    out[:3] *= c
    return out
