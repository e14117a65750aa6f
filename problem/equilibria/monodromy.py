"""Start solutions by monodromy: all complex roots of a QuadraticSystem at one generic parameter.

A random complex point on the parameter-free equations (orthonormality and wrench balance)
gives one root x0 of F(.; p0), with p0 read off the length equations. Tracking the known roots
around random triangles p0 -> p1 -> p2 -> p0 permutes them and reveals new ones; a fresh random
seed point is added on every loop, so several components would be found too. The search stops
when the linear trace test (:func:`trace_residual`) certifies the set complete, at the
``expected`` root count when one is known (from msolve, see
:func:`problem.equilibria.startdata.expected_root_count`), else when ``stall_loops`` loops in a
row add nothing (which can stop a few roots short: the last ones are found slowly; with a
known count, four times as many idle loops end the search and the shortfall shows in the data).
The trace test needs the solutions at infinity of the system not to meet every slice: it
passes for complete sets of e.g. hall6's and gantry3's slack subsets, but not for the paper
robot's systems (complete by msolve's count, trace deviation ~1e-2), so its verdict is stored
beside msolve's count, never instead of it. This is offline work: the result is stored
(:mod:`problem.equilibria.startdata`) and every later solve is one parameter homotopy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from .polynomial import QuadraticSystem, UnsupportedRobotError
from .tracker import TrackSettings, track

#: affine points closer than this (relative) are the same root
SAME_ROOT = 1e-6
#: tracker settings of the trace test, whose sums need every path exact
CAREFUL = TrackSettings(initial_step=0.01, max_step=0.25, predictor_tolerance=1e-5)
#: a trace deviation below this (relative to the sum of the roots' sizes) passes the trace test
TRACE_TOLERANCE = 1e-8


#: condition number of the Jacobian at a generic seed above which the system has no isolated roots
SINGULAR_SEED = 1e11


@dataclass(frozen=True)
class StartSystem:
    """All complex roots ``solutions`` (S, m) of ``system`` at the generic squared lengths
    ``parameters`` (n,) (entries of slack cables unused).

    ``degenerate`` marks a system whose roots are never isolated (its Jacobian is singular at a
    generic root, e.g. two cables whose attachment line passes through the centre of gravity,
    so the platform may spin about that line); it then has no solutions. ``verified_count`` is
    msolve's independent root count (-1 when it was not available); ``trace`` the deviation of
    the linear trace test (:func:`trace_residual`; below TRACE_TOLERANCE: complete; NaN: not
    run)."""

    system: QuadraticSystem
    parameters: np.ndarray
    solutions: np.ndarray
    degenerate: bool = False
    verified_count: int = -1
    trace: float = float("nan")

    @property
    def trace_passed(self) -> bool:
        return bool(self.trace < TRACE_TOLERANCE)


def homogenise(points: np.ndarray) -> np.ndarray:
    """(B, m) affine points -> (B, m + 1) homogeneous points with h = 1."""
    return np.concatenate([points, np.ones((len(points), 1), dtype=points.dtype)], axis=1)


def dehomogenise(points: np.ndarray) -> np.ndarray:
    """(B, m + 1) homogeneous points -> (B, m) affine points."""
    return points[:, :-1] / points[:, -1:]


def _length_rows(system: QuadraticSystem) -> np.ndarray:
    """The rows that hold a parameter: the length equations of the taut cables."""
    return system.length_rows[system.taut_mask]


def seed_point(system: QuadraticSystem, rng: np.random.Generator, attempts: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """A random complex root x of the parameter-free equations and the parameter p it solves.

    Gauss-Newton with minimum-norm steps on the parameter-free equations (every row but the taut
    cables' lengths) from a random complex rotation; raises UnsupportedRobotError if no attempt
    converges."""
    m = system.n_unknowns
    n = system.n_cables
    free = np.setdiff1d(np.arange(m), _length_rows(system))
    columns = 3 if system.spatial else 2
    for _ in range(attempts):
        skew = rng.normal(size=(3, 3)) + 1j * rng.normal(size=(3, 3))
        rot = expm((skew - skew.T) / 2)
        tensions = (rng.normal(size=n) + 1j * rng.normal(size=n)) * system.taut_mask
        x = np.concatenate([1.0 + rng.normal(size=3) + 1j * rng.normal(size=3), rot.T[:columns].ravel(), tensions])
        for _ in range(60):
            values, jac = system.evaluate(homogenise(x[None]), np.zeros((1, n), complex))
            g, dg = values[0, free], jac[0][free][:, :m]
            if np.linalg.norm(g) < 1e-13 * max(1.0, np.linalg.norm(x)):
                break
            x = x - np.linalg.lstsq(dg, g, rcond=None)[0]
        else:
            continue
        return x, system.length_parameters(x)
    raise UnsupportedRobotError("monodromy could not find a seed point on the equilibrium equations")


def merge_roots(known: np.ndarray, found: np.ndarray) -> np.ndarray:
    """``known`` plus the rows of ``found`` that are new (distinct up to SAME_ROOT)."""
    for x in found:
        scale = max(1.0, float(np.linalg.norm(x)))
        if len(known) == 0 or np.min(np.linalg.norm(known - x, axis=1)) > SAME_ROOT * scale:
            known = np.vstack([known, x[None]]) if len(known) else x[None]
    return known


def _finite_roots(points: np.ndarray, success: np.ndarray) -> np.ndarray:
    keep = success & (np.abs(points[:, -1]) > 1e-8)
    return dehomogenise(points[keep])


def _loop(system: QuadraticSystem, roots: np.ndarray, p0: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Track ``roots`` around a random triangle based at p0; return the finite endpoints."""
    size = np.abs(p0[system.taut_mask]).mean()
    corners = [p0 + size * (rng.normal(size=p0.size) + 1j * rng.normal(size=p0.size)) for _ in range(2)]
    points, success = homogenise(roots), np.ones(len(roots), dtype=bool)
    for start, end in zip([p0, *corners], [*corners, p0], strict=True):
        ends = track(system, points, start, end)
        points, success = ends.points, success & ends.success
    return _finite_roots(points, success)


def trace_residual(system: QuadraticSystem, roots: np.ndarray, p0: np.ndarray, rng: np.random.Generator) -> float:
    """The linear trace test of a set of roots at p0: 0 (to rounding) when they are complete.

    With u_i = |L_i(x)|^2 as extra coordinates, the roots at p are the points of a fixed variety
    on the affine slice u = p; on the parallel slices u = p0 + t v (v a random direction) they
    sweep a curve, and the sum of the points of a complete fibre of a curve cut by parallel
    hyperplanes is an affine function of t. A partial set's sum is not (generically), so the
    relative deviation of the sums at t = 0, t1, t2 from a straight line certifies completeness
    without trusting any count (a root set that is the union of whole fibres of some components
    also passes: monodromy's fresh seed points each loop meet every component).
    """
    if len(roots) == 0:
        return 0.0
    taut = system.taut_mask
    direction = np.where(taut, rng.normal(size=p0.size) + 1j * rng.normal(size=p0.size), 0.0)
    direction *= 0.3 * np.abs(p0[taut]).mean() / np.linalg.norm(direction)
    weights = rng.normal(size=system.n_unknowns) + 1j * rng.normal(size=system.n_unknowns)
    sums = [np.sum(roots @ weights)]
    for t in (rng.normal() + 1j * rng.normal(), rng.normal() + 1j * rng.normal()):
        ends = track(system, homogenise(roots), p0, p0 + t * direction, CAREFUL)
        if not ends.success.all() or np.any(np.abs(ends.points[:, -1]) < 1e-8):
            return float("inf")
        sums.append((np.sum(dehomogenise(ends.points) @ weights), t))
    (s1, t1), (s2, t2) = sums[1], sums[2]
    scale = float(np.sum(np.abs(roots @ weights)))
    return float(abs((s1 - sums[0]) - (t1 / t2) * (s2 - sums[0])) / scale)


def solve_by_monodromy(system: QuadraticSystem, rng: np.random.Generator, expected: int | None = None,
                       stall_loops: int = 15, max_loops: int = 400, known: StartSystem | None = None) -> StartSystem:
    """All roots of ``system`` at a random generic parameter (see the module docstring); with
    ``known``, monodromy goes on from those roots at their parameter."""
    if known is None:
        x0, p0 = seed_point(system, rng)
        _, jac = system.evaluate(homogenise(x0[None]), p0[None])
        if np.linalg.cond(jac[0, :, :-1]) > SINGULAR_SEED:
            return StartSystem(system, p0, np.zeros((0, system.n_unknowns), complex), degenerate=True)
        roots = x0[None]
    else:
        p0, roots = known.parameters, known.solutions
    stalled = 0
    trace = float("nan")
    for _ in range(max_loops):
        before = len(roots)
        x_new, p_new = seed_point(system, rng)
        fresh = track(system, homogenise(x_new[None]), p_new, p0)
        roots = merge_roots(roots, _finite_roots(fresh.points, fresh.success))
        roots = merge_roots(roots, _loop(system, roots, p0, rng))
        stalled = stalled + 1 if len(roots) == before else 0
        if stalled == 1:  # the set stopped growing: is it complete?
            trace = trace_residual(system, roots, p0, rng)
        if len(roots) == expected or trace < TRACE_TOLERANCE:
            break
        if stalled >= (stall_loops if expected is None else 4 * stall_loops):
            break
    return StartSystem(system, p0, roots, trace=trace_residual(system, roots, p0, rng))
