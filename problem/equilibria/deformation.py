"""Start systems by deformation: a certified start system of one geometry carried to another.

The forms of the quadratic system (:mod:`problem.equilibria.polynomial`) are polynomials of
degree two in the geometry (anchors, attachments, centre of gravity). Along a path of
geometries that is quadratic in its parameter sigma, e.g. the Bezier curve
G(sigma) = (1 - sigma)^2 G_source + 2 sigma (1 - sigma) C + sigma^2 G_target through a random
complex control point C (so the path misses the real geometries where roots collide or run off
to infinity), they are therefore polynomials of degree PATH_DEGREE in sigma,

    Q(sigma) = Q0 + sigma Q1 + ... + sigma^4 Q4,

found exactly from the systems at five points of the path. With the squared lengths held at
the source's start parameters, the path from each root of the source ends at a root of the
target. When the source is a generic member of the family of robots (its root count the
largest known for its number of taut cables, e.g. the published 216 for four), the endpoints
include every isolated root of the target (coefficient-parameter homotopy, Morgan & Sommese
1989); a target of special geometry has fewer roots, and the other paths go to infinity.
Seconds, where monodromy can stall minutes a few roots short (roots of size 1e4 that its paths
fail on). A path that stalls before the target (its root runs out to a size of 1e4 or more,
where residuals in double precision are noise) is taken on from there with residuals in
double-double (:mod:`problem.equilibria.precise`). The result is certified like any start
system: trace test and msolve's count.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from .monodromy import StartSystem, dehomogenise, homogenise, merge_roots, nonsingular_roots
from .polynomial import QuadraticSystem
from .precise import NodesHomotopy, Segment, polish_precisely
from .tracker import Homotopy, TrackSettings, track_homotopy

#: degree in sigma of the forms along a path of geometries that is quadratic in sigma (the forms
#: are quadratic in the geometry)
PATH_DEGREE = 4

#: tracker settings of a deformation: short steps, and a corrector tolerance that lets the paths
#: of roots of size 1e4 (Jacobians of condition 1e10) converge; the endpoints are polished
DEFORMATION_SETTINGS = TrackSettings(initial_step=0.01, max_step=0.1, predictor_tolerance=1e-4,
                                     corrector_tolerance=1e-7, max_steps=20000, max_iterations=40000)
#: a path that stops closer than this to the target geometry is running off to a root at
#: infinity (a target of special geometry has fewer roots than the source); one that stops
#: earlier is taken on with residuals in double-double (:mod:`problem.equilibria.precise`)
DIVERGING = 1e-6
#: a far root taken on in double-double is a root when Newton's last correction (residuals in
#: double-double) is below this, relative to its size (a root's is rounding, ~1e-16; a point
#: near a solution at infinity moves by a good fraction of itself)
PRECISE_ROOT = 1e-10
#: the double-double paths' budget: those that reach their roots do so in a few hundred
#: iterations; the others crawl towards a singular end, and more iterations only cost time
PRECISE_SETTINGS = replace(DEFORMATION_SETTINGS, max_steps=500, max_iterations=500)


class _FormsHomotopy(Homotopy):
    """G(y, s) = F(y; p) with the forms Q(s) = sum_k s^k Q_k: ``first`` holds Q_0 with the length
    and slack rows of F, ``plain`` the Q_k (k >= 1) as plain forms."""

    def __init__(self, first: QuadraticSystem, plain: list[QuadraticSystem], p: np.ndarray):
        self.first, self.plain, self.p = first, plain, p
        self.every = np.ones(first.n_cables, dtype=bool)  # plain forms: no slack or length rows

    def evaluate(self, idx: np.ndarray, y: np.ndarray, s: np.ndarray,
                 derivative: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        values, jac = self.first.evaluate(y, np.broadcast_to(self.p, (len(y), self.p.size)))
        zeros = np.zeros((len(y), self.p.size))
        ds = np.zeros_like(values) if derivative else None
        for k, system in enumerate(self.plain, start=1):
            extra, extra_jac = system.evaluate(y, zeros, self.every)
            values, jac = values + (s**k)[:, None] * extra, jac + (s**k)[:, None, None] * extra_jac
            if derivative:
                ds += (k * s ** (k - 1))[:, None] * extra
        return values, jac, ds


def _plain_forms(forms: np.ndarray, system: QuadraticSystem) -> QuadraticSystem:
    """``forms`` as a system whose rows are all plain forms: the rows of slack cables zero."""
    forms = forms.copy()
    forms[system.length_rows[~system.taut_mask]] = 0.0
    return QuadraticSystem(forms, system.cables, system.n_cables, system.spatial)


def deform(source: StartSystem, target: QuadraticSystem, system_at: Callable[[float], QuadraticSystem]) -> StartSystem:
    """The roots of ``target`` at the source's parameters, from the roots of ``source`` along
    the path of geometries ``system_at(sigma)`` from the source's (sigma = 0) to the target's
    (sigma = 1), whose forms must be polynomials of degree at most PATH_DEGREE in sigma (they
    are found by interpolation); paths that stall short of the target go on in double-double
    (:func:`_far_roots`). Returns the target's start system, not yet certified."""
    nodes = [system_at(float(sigma)) for sigma in np.linspace(0.0, 1.0, PATH_DEGREE + 1)]
    values = np.array([system.forms for system in nodes])
    coefficients = np.linalg.solve(np.vander(np.linspace(0.0, 1.0, len(nodes)), increasing=True),
                                   values.reshape(len(nodes), -1))
    coefficients = coefficients.reshape(values.shape)
    first = QuadraticSystem(coefficients[0], target.cables, target.n_cables, target.spatial)
    homotopy = _FormsHomotopy(first, [_plain_forms(q, target) for q in coefficients[1:]], source.parameters)
    ends = track_homotopy(homotopy, homogenise(source.solutions), DEFORMATION_SETTINGS)
    found = nonsingular_roots(target, ends.points, ends.success, source.parameters)
    found = merge_roots(np.zeros((0, target.n_unknowns), complex), found)
    stalled = ~ends.success & (ends.reached < 1.0 - DIVERGING) & (np.abs(ends.points[:, -1]) > 1e-12)
    if stalled.any():
        found = merge_roots(found, _far_roots(NodesHomotopy(homotopy, nodes, source.parameters), target,
                                              ends.points[stalled], ends.reached[stalled], source.parameters))
    return StartSystem(target, source.parameters, found)


def _far_roots(homotopy: NodesHomotopy, target: QuadraticSystem, points: np.ndarray, reached: np.ndarray,
               p: np.ndarray) -> np.ndarray:
    """The roots that the paths stalled at ``reached`` (at ``points``) lead to, taken on from
    there with residuals in double-double: paths stall where their roots run out to sizes of
    1e4 and beyond (see :mod:`problem.equilibria.precise`). Polished the same way, and kept
    only where Newton's method converges to rounding."""
    ends = track_homotopy(Segment(homotopy, reached), points, PRECISE_SETTINGS)
    finite = ends.success & (np.abs(ends.points[:, -1]) > 1e-12)
    x, step = polish_precisely(target, dehomogenise(ends.points[finite]), p)
    return x[step < PRECISE_ROOT]
