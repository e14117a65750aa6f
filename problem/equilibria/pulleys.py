"""The oracle on swivel pulleys: the point-anchor model's equilibria followed out to the radii.

A pulley's length (arc plus free span, :mod:`problem.cables`) is not polynomial in the pose, so
no root count or trace test covers it. With radius 0 a pulley is the point anchor at its point
D, whose equilibria (ideal or elastic cables) the polynomial oracle finds and certifies. Each of
them, with its taut cables, is followed along the homotopy r = sigma r_robot, sigma from 0 to 1,
by Newton's method on the pulley robot's own residual (:func:`problem.model.residual_at`, the
taut cables' rows, as the polynomial oracle refines its roots) at each step, the step halved
where Newton does not land close to the predicted point. What arrives is reported; the set is
never ``complete``: an equilibrium that the point-anchor model lacks (one born on the way from a
pair of complex roots) is not found, two paths that meet end on one equilibrium, and a path
that turns back is lost (counted in the reason).
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache
from typing import Callable

import numpy as np

from .. import model
from ..cables import Pulleys
from ..dk import validate_lengths
from ..robot import Robot
from .cable_models import point_anchor_model
from .solve import (
    TENSION_TOLERANCE,
    Equilibrium,
    EquilibriumSet,
    _known,
    _refine,
    _slack_cables_fit,
    _stability,
    all_equilibria,
)

#: the first continuation step in sigma (the fraction of the radii); later steps double back
#: up to it after a success, and halve after a failure
FIRST_STEP = 0.125
#: a step below this fails the path (it turned back or met another one)
MIN_STEP = 1.0 / 1024
#: iterations of Newton's method per step
NEWTON_ITERATIONS = 8
#: a step lands when max |r| of the taut rows is below this times max(1, m g)
LANDED = 1e-10
#: and Newton moved the predicted pose by less than this (m, rad) and its tensions by less than
#: this times max(1, m g): a path that jumps to another one moves far more
PREDICTION_GAP = 1e-2


@lru_cache(maxsize=256)
def with_radius_fraction(robot: Robot, sigma: float) -> Robot:
    """``robot`` with every pulley radius times ``sigma`` (one object per step, so each step's
    compiled model is built once for all the paths that pass it)."""
    pulleys = robot.pulleys
    return replace(robot, pulleys=Pulleys(pulleys.points, pulleys.axes, pulleys.references, pulleys.radii * sigma))


def _landed(robot: Robot, guess: np.ndarray, z: np.ndarray, residual: float) -> bool:
    """Newton from ``guess`` reached ``z`` with max |r| ``residual``: on the path, not another."""
    scale = max(1.0, robot.weight)
    pose_gap = float(np.max(np.abs(z[:6] - guess[:6])))
    force_gap = float(np.max(np.abs(z[6:] - guess[6:]), initial=0.0))
    return bool(np.isfinite(residual) and residual < LANDED * scale and pose_gap < PREDICTION_GAP
                and force_gap < PREDICTION_GAP * scale)


def follow(robot: Robot, z: np.ndarray, taut: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, float] | None:
    """An equilibrium z of the point-anchor model (taut cables ``taut``) followed to ``robot``'s
    pulley radii: the z that arrives and its max |r|, or None when the path was lost.

    The predictor extrapolates the last two points linearly in sigma; the corrector is the
    polynomial oracle's refinement (:func:`problem.equilibria.solve._refine`) on the robot of
    that sigma."""
    sigma, step = 0.0, FIRST_STEP
    previous: tuple[float, np.ndarray] | None = None
    residual = 0.0
    while sigma < 1.0:
        target = min(1.0, sigma + step)
        guess = z if previous is None else z + (z - previous[1]) * (target - sigma) / (sigma - previous[0])
        moved, residual = _refine(with_radius_fraction(robot, target), guess, lengths, taut, NEWTON_ITERATIONS)
        if _landed(robot, guess, moved, residual):
            previous, z, sigma = (sigma, z), moved, target
            step = min(FIRST_STEP, 2 * step)
            continue
        step /= 2
        if step < MIN_STEP:
            return None
    return z, residual


def _arrival(robot: Robot, z: np.ndarray, taut: tuple[bool, ...], residual: float,
             lengths: np.ndarray) -> Equilibrium | None:
    """The equilibrium of ``robot`` at an arrived z, judged by the pulley model; None for a
    slack-cable one that is no longer feasible (a tension below 0, a slack cable stretched)."""
    cables = tuple(i for i, t in enumerate(taut) if t)
    feasible = bool(np.all(z[6:] >= -TENSION_TOLERANCE * robot.weight))
    if not all(taut) and not (feasible and _slack_cables_fit(robot, z, lengths, cables)):
        return None
    rows = np.r_[np.flatnonzero(taut), robot.n_cables + np.arange(6)]
    cols = np.r_[0:6, 6 + np.flatnonzero(taut)]
    condition = float(np.linalg.cond(model.jacobian_at(robot, z)[np.ix_(rows, cols)]))
    return Equilibrium(z=z, taut=taut, feasible=feasible, in_bounds=robot.bounds.contains(z),
                       stability=_stability(robot, z, cables), residual=residual, condition=condition)


def uncertified_reason(followed: int, lost: int) -> str:
    """Why a pulley robot's equilibria carry no certificate, with the paths' outcome."""
    return (f"pulleys are not polynomial: the {followed} equilibria of the point-anchor model (radius 0; certified "
            f"as its subsets say) were followed by continuation to the pulley radii ({lost} lost on the way); an "
            "equilibrium the point-anchor model lacks is not found")


def pulley_equilibria(robot: Robot, lengths, slack: bool = True,
                      stop: Callable[[], bool] | None = None) -> EquilibriumSet:
    """The equilibria of a pulley robot for ``lengths`` by continuation (module docstring):
    :func:`problem.equilibria.all_equilibria` of :func:`point_anchor_model`, each followed to the
    radii; the certificates are the point-anchor model's, and ``uncertified_reason`` says why
    they do not certify this set."""
    lengths = validate_lengths(robot, lengths)
    start = all_equilibria(point_anchor_model(robot), lengths, slack=slack, stop=stop)
    solutions: list[Equilibrium] = []
    lost = 0
    for root in start.solutions:
        arrived = follow(robot, root.z, np.array(root.taut), lengths)
        if arrived is None:
            lost += 1
            continue
        found = _arrival(robot, arrived[0], root.taut, arrived[1], lengths)
        if found is not None and not _known(found, solutions):
            solutions.append(found)
    return replace(start, solutions=solutions, max_residual=max((s.residual for s in solutions), default=0.0),
                   uncertified_reason=uncertified_reason(len(start.solutions), lost))
