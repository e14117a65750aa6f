"""The oracle on swivel pulleys: the point-anchor model's equilibria followed out to the radii.

A pulley's length (arc plus free span, :mod:`problem.cables`) is not polynomial in the pose, so
no root count or trace test covers it. With radius 0 a pulley is the point anchor at its point
D, whose equilibria with inextensible cables the polynomial oracle finds and certifies. Each of
them, with its taut cables, is followed along the homotopy r = sigma r_robot (and, for elastic
cables, stiffness EA / sigma: the stretch grows from nothing with the radii), sigma from 0 to 1,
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
from .continuation import NEWTON_ITERATIONS, follow_path
from .solve import (
    TENSION_TOLERANCE,
    Equilibrium,
    EquilibriumSet,
    _known,
    _refine,
    _slack_cables_fit,
    _stability,
    all_equilibria,
    taut_rows_columns,
)


@lru_cache(maxsize=256)
def with_radius_fraction(robot: Robot, sigma: float) -> Robot:
    """``robot`` with every pulley radius times ``sigma`` and, for elastic cables, stiffness EA /
    sigma (the point-anchor model's inextensible cables at sigma = 0, the robot itself at 1): one
    object per step, so each step's compiled model is built once for all the paths that pass it."""
    if sigma == 1.0:
        return robot
    pulleys = robot.pulleys
    cables = robot.cables
    if cables.elastic:
        cables = replace(cables, stiffness=cables.stiffness / sigma)
    return replace(robot, cables=cables,
                   pulleys=Pulleys(pulleys.points, pulleys.axes, pulleys.references, pulleys.radii * sigma))


def follow(robot: Robot, z: np.ndarray, taut: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, float] | None:
    """An equilibrium z of the point-anchor model (taut cables ``taut``) followed to ``robot``'s
    pulley radii (:func:`problem.equilibria.continuation.follow_path`): the z that arrives and its
    max |r|, or None when the path was lost. The corrector is the polynomial oracle's refinement
    (:func:`problem.equilibria.solve._refine`) on the robot of that sigma."""
    return follow_path(lambda sigma: with_radius_fraction(robot, sigma), z,
                       lambda moved, guess: _refine(moved, guess, lengths, taut, NEWTON_ITERATIONS))


def _arrival(robot: Robot, z: np.ndarray, taut: tuple[bool, ...], residual: float,
             lengths: np.ndarray) -> Equilibrium | None:
    """The equilibrium of ``robot`` at an arrived z, judged by the pulley model; None for a
    slack-cable one that is no longer feasible (a tension below 0, a slack cable stretched)."""
    cables = tuple(i for i, t in enumerate(taut) if t)
    feasible = bool(np.all(z[6:] >= -TENSION_TOLERANCE * robot.weight))
    if not all(taut) and not (feasible and _slack_cables_fit(robot, z, lengths, cables)):
        return None
    rows, cols = taut_rows_columns(robot, np.array(taut))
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
