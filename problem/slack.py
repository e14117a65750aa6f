"""Seeded cases whose realised equilibrium has one slack cable.

A case is built from a stable equilibrium of the robot with one cable removed (found by
:func:`problem.poses.generate_poses` on that sub-robot, so it balances with the other cables
taut, its tensions inside the limits and its reduced Hessian positive definite); the removed
cable gets its length at that pose plus an extra length, so it hangs slack with zero tension.
The pose is then still a strict local minimum of the potential energy at the given lengths, but
the paper's all-taut equations have no solution there with f >= 0: they cannot represent it.

The slack cable cycles through the cables (case k: cable k mod n), the extra length is drawn
uniformly in ``extra`` from the seed, and the same arguments always give the same cases.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np

from . import model
from .cables import with_cables
from .errors import PoseGenerationError
from .poses import Case, check_count_and_seed, generate_poses
from .robot import Bounds, Robot

#: case ids of slack cases name their slack cable (1-based): "<robot>-slack<k>-s<seed>-<index>"
SLACK_CASE_ID = re.compile(r"-slack(\d+)-s\d+-\d+$")


def slack_cable_of(case_id: str) -> int | None:
    """The 0-based slack cable of a case id written by :func:`generate_slack_cases`, else None."""
    match = SLACK_CASE_ID.search(case_id)
    return int(match.group(1)) - 1 if match else None


def without_cable(robot: Robot, index: int) -> Robot:
    """The same robot with cable ``index`` (0-based) removed: anchors, attachments, bounds, and
    the cable model's pulleys and stiffnesses."""
    keep = [i for i in range(robot.n_cables) if i != index]
    columns = list(range(6)) + [6 + i for i in keep]
    bounds = Bounds(robot.bounds.lower[columns], robot.bounds.upper[columns])
    return dataclasses.replace(
        robot,
        name=f"{robot.name}-without-{index + 1}",
        anchors=robot.anchors[keep],
        attachments=robot.attachments[keep],
        bounds=bounds,
        **with_cables(robot.cables, robot.pulleys, keep),
    )


def generate_slack_cases(
    robot: Robot, count: int, seed: int, extra: tuple[float, float] = (0.05, 0.3)
) -> list[Case]:
    """``count`` cases of ``robot`` with exactly one slack cable each (see the module docstring).

    The truth z has the pose and the tensions of the taut cables, 0 for the slack one; its
    lengths are the taut cables' inverse kinematics and the slack cable's plus the extra length.

    Parameters
    ----------
    robot : Robot
        The robot (at least 4 cables, so that 3 stay taut).
    count : int
        Number of cases, from 0 to ``problem.poses.MAX_CASES``.
    seed : int
        Non-negative seed of every random choice.
    extra : tuple of float
        Range (m) of the slack cable's extra length.

    Returns
    -------
    list of Case
        The cases, in order.

    Raises
    ------
    PoseGenerationError
        A count or seed :func:`problem.poses.check_count_and_seed` refuses, a robot with fewer
        than 4 cables, or extra lengths that are not ``0 < low <= high``.
    """
    check_count_and_seed(count, seed)
    if robot.n_cables - 1 < 3:
        raise PoseGenerationError(f"robot '{robot.name}' has {robot.n_cables} cables; one slack needs at least 4")
    if not 0 < extra[0] <= extra[1]:
        raise PoseGenerationError(f"extra lengths must satisfy 0 < low <= high, got {extra!r}")
    rng = np.random.default_rng(seed)
    n = robot.n_cables
    sub_seeds = rng.integers(2**31, size=n)
    equilibria = {
        cable: generate_poses(without_cable(robot, cable), len(range(cable, count, n)), seed=int(sub_seeds[cable]))
        for cable in range(min(n, count))
    }
    cases: list[Case] = []
    for k in range(count):
        slack = k % n
        taut = equilibria[slack][k // n].truth
        tensions = np.insert(taut[6:], slack, 0.0)
        lengths = model.given_lengths(robot, np.concatenate([taut[:6], tensions]))  # elastic: unstrained
        lengths[slack] += rng.uniform(*extra)
        case_id = f"{robot.name}-slack{slack + 1}-s{seed}-{k:04d}"
        cases.append(Case(case_id, lengths, np.concatenate([taut[:6], tensions])))
    return cases
