"""The oracle on sagging cables: straight cables' equilibria followed out to the cables' weight.

Irvine's elastic catenary (:func:`problem.cables.catenary_span`) is not polynomial, so no root
count or trace test covers it. With no weight and an infinite stiffness a sagging cable is an
ideal one, pulling along its chord, whose equilibria the polynomial oracle finds and certifies
(:func:`problem.equilibria.cable_models.weightless_model`: the same geometry and point
anchors, ideal cables). Each of them with every tension >= 0 is followed along the homotopy of
robots with weight per metre sigma w and stiffness EA / sigma, sigma from 0 to 1 (the sag and
the stretch grow together from nothing), by Newton's method on the sagging model's own residual
(all its 6 + 2n rows and unknowns, :func:`problem.equilibria.solve._refine`) in the
continuation of :mod:`problem.equilibria.continuation`.

At sigma = 0 a taut cable with tension f pulls along its chord: H = f |L_xy| / |L| and
V = f L_z / |L| (the anchor's V gains the cable's weight sigma w L0 on the way). A cable slack in
the ideal equilibrium hangs: H grows from 0 like sigma, so its first prediction is the inextensible
catenary of its length across its chord (:func:`hanging_forces`). An ideal root with a negative
tension has no counterpart: as sigma -> 0 the span rows force (|H|, V) along the chord with
sqrt(H^2 + V^2) >= 0, so H >= 0 gives back the ideal cable with f >= 0 and H < 0 a false root
with a reflected pull (outside the box), never a pushing cable.

The set is never ``complete``. Not found: the equilibria of stretching cables that inextensible
ones lack (they come in from infinity as EA leaves infinity, with forces of the order of EA, far
beyond any tension limit), an equilibrium born on the way from a pair of complex roots, and one
with three or more cables hanging (the ideal oracle's subsets have up to two slack cables); two
paths that meet end on one equilibrium, and a path that turns back is lost (counted in the reason).
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache
from typing import Callable

import numpy as np
from scipy.optimize import brentq

from .. import model, scoring
from ..cables import CableModel
from ..dk import validate_lengths
from ..robot import Robot
from .cable_models import weightless_model
from .continuation import NEWTON_ITERATIONS, follow_path
from .solve import TENSION_TOLERANCE, Equilibrium, EquilibriumSet, _known, _refine, all_equilibria

#: a cable whose tension in the straight cables' equilibrium is below this times m g hangs at
#: the first prediction (a zero tension of a taut cable: a slack equilibrium found as a taut root)
HANGING_TENSION = 1e-9
#: the first step in sigma: the whole way, halved where the equilibrium moves more than the
#: continuation's prediction gap (sagging moves the bundled robots' equilibria by millimetres)
FIRST_WEIGHT_STEP = 1.0
#: bracket of u = w h / (2 H) of a hanging cable (sinh(u) / u = its length over its chord):
#: below it the cable is as good as straight, above it H / (w h) is below 1e-21
HANGING_BRACKET = (1e-8, 50.0)


@lru_cache(maxsize=256)
def with_weight_fraction(robot: Robot, sigma: float) -> Robot:
    """``robot`` with weight per metre sigma w and stiffness EA / sigma (itself at sigma = 1): one
    object per step, so each step's model is built once for all the paths that pass it."""
    if sigma == 1.0:
        return robot
    cables = robot.cables
    return replace(robot, cables=CableModel("sagging", cables.stiffness / sigma, cables.weight * sigma))


def hanging_forces(chord: np.ndarray, length: float, weight: float) -> tuple[float, float] | None:
    """(H, V) of an inextensible catenary of ``length`` hanging across ``chord`` (anchor minus
    attachment, m) with ``weight`` per metre (N/m), or None when the chord is too long for it.

    With a = H / w, u = h / (2 a) and the height v: sqrt(length^2 - v^2) = 2 a sinh(u) fixes u
    (sinh(u) / u grows from 1), and the slope at the anchor is V / H = sinh(u + atanh(v / length)).
    """
    h, v = float(np.hypot(chord[0], chord[1])), float(chord[2])
    if h <= 0.0 or length <= abs(v):
        return None
    ratio = np.sqrt(length**2 - v**2) / h
    low, high = HANGING_BRACKET
    if not np.sinh(low) / low < ratio < np.sinh(high) / high:
        return None
    u = brentq(lambda x: np.sinh(x) / x - ratio, low, high, xtol=1e-15, rtol=1e-15)
    horizontal = weight * h / (2 * u)
    return horizontal, horizontal * np.sinh(u + np.arctanh(v / length))


def straight_start(robot: Robot, root: Equilibrium) -> np.ndarray:
    """The ideal equilibrium ``root`` in the sagging layout at sigma = 0: each cable pulls along its
    chord with its tension (:func:`problem.model.chord_forces`; a slack cable's are 0)."""
    return np.concatenate([root.z[:6], model.chord_forces(model.chords(robot, root.z[:6]), root.tensions)])


def first_guess(robot: Robot, start: np.ndarray, taut: tuple[bool, ...],
                lengths: np.ndarray) -> Callable[[float], np.ndarray]:
    """The prediction at a sigma from the straight start alone: the anchors' V gain the cables'
    weight, and each cable slack at sigma = 0 (or taut with a zero tension) hangs
    (:func:`hanging_forces`; left at 0 when its chord is too long for it, so the corrector fails
    and the path is lost)."""
    n = robot.n_cables
    chord = model.chords(robot, start[:6])
    hanging = ~np.array(taut) | (np.hypot(start[6:6 + n], start[6 + n:]) < HANGING_TENSION * robot.weight)

    def guess(sigma: float) -> np.ndarray:
        weights = robot.cable_weights * sigma
        z = start.copy()
        z[6 + n:] += weights * lengths
        for i in np.flatnonzero(hanging):
            forces = hanging_forces(chord[i], lengths[i], weights[i])
            if forces is not None:
                z[6 + i], z[6 + n + i] = forces
        return z

    return guess


def follow(robot: Robot, root: Equilibrium, lengths: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The ideal equilibrium ``root`` followed to the robot's weight and stiffness: the z that
    arrives and its max |r|, or None when the path was lost."""
    start = straight_start(robot, root)
    every = np.ones(robot.n_cables, dtype=bool)
    return follow_path(lambda sigma: with_weight_fraction(robot, sigma), start,
                       lambda moved, guess: _refine(moved, guess, lengths, every, NEWTON_ITERATIONS),
                       first_guess(robot, start, root.taut, lengths), FIRST_WEIGHT_STEP)


def _arrival(robot: Robot, z: np.ndarray, residual: float, lengths: np.ndarray) -> Equilibrium:
    """The equilibrium of ``robot`` at an arrived z, judged by the sagging model: every cable pulls
    (taut), feasible when every H >= 0, stable by the energy test at the given lengths."""
    n = robot.n_cables
    return Equilibrium(z=z, taut=(True,) * n, feasible=bool(np.all(z[6:6 + n] >= -TENSION_TOLERANCE * robot.weight)),
                       in_bounds=robot.bounds.contains(z),
                       stability=scoring.stability(robot, z, lengths=lengths).classification, residual=residual,
                       condition=float(np.linalg.cond(model.jacobian_at(robot, z, lengths))))


def uncertified_reason(followed: int, lost: int, skipped: int) -> str:
    """Why a sagging robot's equilibria carry no certificate, with the paths' outcome."""
    return (f"sagging cables are not polynomial: the {followed} equilibria of straight inextensible cables with every "
            f"tension >= 0 (certified as their subsets say; {skipped} with a negative tension have no sagging "
            f"counterpart) were followed by continuation in the cables' weight and stretch ({lost} lost on the way); "
            "an equilibrium straight cables lack is not found")


def sagging_equilibria(robot: Robot, lengths, slack: bool = True,
                       stop: Callable[[], bool] | None = None) -> EquilibriumSet:
    """The equilibria of a sagging robot for ``lengths`` by continuation (module docstring):
    :func:`problem.equilibria.all_equilibria` of :func:`weightless_model`, each feasible root
    followed to the weight; the certificates are the straight cables' model's, and
    ``uncertified_reason`` says why they do not certify this set. ``slack`` also follows the
    equilibria with one or two slack cables, which hang once they weigh something."""
    lengths = validate_lengths(robot, lengths)
    start = all_equilibria(weightless_model(robot), lengths, slack=slack, stop=stop)
    pulling = [root for root in start.solutions if root.feasible]
    solutions: list[Equilibrium] = []
    lost = 0
    for root in pulling:
        arrived = follow(robot, root, lengths)
        if arrived is None:
            lost += 1
            continue
        found = _arrival(robot, arrived[0], arrived[1], lengths)
        if not _known(found, solutions):
            solutions.append(found)
    return replace(start, solutions=solutions, max_residual=max((s.residual for s in solutions), default=0.0),
                   uncertified_reason=uncertified_reason(len(pulling), lost, len(start.solutions) - len(pulling)))
