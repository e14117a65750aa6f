"""Start solutions by monodromy: all complex roots of a QuadraticSystem at one generic parameter.

A random complex point on the parameter-free equations (orthonormality and wrench balance)
gives one root x0 of F(.; p0), with p0 read off the length equations. Tracking the known roots
around random triangles p0 -> p1 -> p2 -> p0 permutes them and reveals new ones; a fresh random
seed point is added on every loop, so several components would be found too. The search stops
when the linear trace test (:func:`trace_test`) certifies the set complete, which needs no
count; msolve's exact count, when known (see
:func:`problem.equilibria.startdata.expected_root_count`), only says when to run the test,
else the test runs each time a loop adds nothing, and ``stall_loops`` idle loops in a row (four
times as many with a count) end a search the test never passed (the shortfall shows in the
stored verdict). This is offline work: the result is stored
(:mod:`problem.equilibria.startdata`) and every later solve is one parameter homotopy.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .polynomial import QuadraticSystem, UnsupportedRobotError
from .precise import polished, tracked
from .tracker import TrackSettings, polish, track

#: affine points closer than this (relative) are the same root
SAME_ROOT = 1e-6
#: tracker settings of the trace test, whose sums need every path exact (the endpoints are
#: polished by Newton's method; a corrector tolerance of 1e-7 lets the paths of roots of size
#: 1e4, whose Jacobians have condition numbers of 1e10, converge: camera4's)
CAREFUL = TrackSettings(initial_step=0.01, max_step=0.25, predictor_tolerance=1e-5, corrector_tolerance=1e-7)
#: a trace deviation below this (relative to the coordinate's sum of magnitudes over the roots)
#: is affine: complete sets measure 1e-15 to 3e-12, up to 2e-10 with roots of size 1e3 (lift5),
#: sets missing 1 to 8 roots 5e-9 to 1e-3
TRACE_TOLERANCE = 1e-9
#: slices of each trace-test line besides p0 (on a circle around it; the affine fit has
#: TRACE_SLICES - 1 degrees of freedom left to fail)
TRACE_SLICES = 4
#: random lines the trace test may draw to find two on which every path succeeds (a path can
#: fail near a branch point that happens to lie close to one line: lift5's roots of size 1e5)
TRACE_LINE_ATTEMPTS = 6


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
    the linear trace test (:func:`trace_test`; below TRACE_TOLERANCE: complete; NaN: not
    run) and ``escaping`` the coordinates it left out (their roots escape to infinity);
    ``attempts`` how many times ``regenerate --continue`` has worked on it (each works longer)."""

    system: QuadraticSystem
    parameters: np.ndarray
    solutions: np.ndarray
    degenerate: bool = False
    verified_count: int = -1
    trace: float = float("nan")
    escaping: tuple[int, ...] = ()
    attempts: int = 0

    @property
    def trace_passed(self) -> bool:
        """Complete: the trace test passed in every coordinate, or in those that do not escape
        with msolve's count equal to the number of roots (see :class:`TraceTest`), and no known
        count disagrees."""
        verdict = TraceTest(self.trace, self.escaping)
        if self.verified_count >= 0 and self.verified_count != len(self.solutions):
            return False  # a count that disagrees proves roots missing (a whole component, which no trace sees)
        return verdict.passed or (verdict.passed_where_finite and self.verified_count == len(self.solutions))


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
    # imported here: scipy.linalg costs ~0.2 s, and the label workers that import this module
    # only track stored start systems
    from scipy.linalg import expm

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


def nonsingular_roots(system: QuadraticSystem, points: np.ndarray, success: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The endpoints of the successful paths that are nonsingular roots at ``p``: finite, and
    moved by less than SAME_ROOT (relative) by an affine Newton step. A path that ends near a
    solution at infinity (seen after loops of a thousand times the parameters: points of size
    1e13 with Jacobians of condition 1e19) passes the first test but not the second."""
    finite = dehomogenise(points[success & (np.abs(points[:, -1]) > 1e-8)])
    if len(finite) == 0:
        return finite
    with np.errstate(all="ignore"):
        step = np.linalg.norm(polish(system, finite, p, iterations=1) - finite, axis=1)
    return finite[step < SAME_ROOT * np.maximum(1.0, np.linalg.norm(finite, axis=1))]


def _loop(system: QuadraticSystem, roots: np.ndarray, p0: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Track ``roots`` around a random triangle based at p0; return the finite endpoints."""
    # loops of every size from a tenth to a thousand times the parameters: the branch points that
    # permute the roots far out lie far from p0 (hall6's last root and four of lift5's are reached
    # only by loops of 30 to 300 times); on big loops many paths fail, which costs that loop only
    # the roots it loses, never the known ones
    size = np.abs(p0[system.taut_mask]).mean() * 10.0 ** rng.uniform(-1.0, 3.0)
    corners = [p0 + size * (rng.normal(size=p0.size) + 1j * rng.normal(size=p0.size)) for _ in range(2)]
    points, success = homogenise(roots), np.ones(len(roots), dtype=bool)
    for start, end in zip([p0, *corners], [*corners, p0], strict=True):
        ends = track(system, points, start, end)
        points, success = ends.points, success & ends.success
    return nonsingular_roots(system, points, success, p0)


@dataclass(frozen=True)
class TraceTest:
    """The verdict of :func:`trace_test`: ``deviation`` from affine of the traces of the
    coordinates it relies on (inf: a path failed, or no coordinate set could be relied on) and
    ``escaping``, the coordinates left out because their traces have poles (roots escaping to
    infinity in them along the test lines)."""

    deviation: float
    escaping: tuple[int, ...] = ()

    @property
    def passed(self) -> bool:
        """Every coordinate's trace is affine: the set is complete (see :func:`trace_test`)."""
        return bool(self.deviation < TRACE_TOLERANCE) and not self.escaping

    @property
    def passed_where_finite(self) -> bool:
        """The traces of the coordinates that do not escape are affine. Alone this does not
        exclude a missing component whose roots are affine in those coordinates (seen on a
        2-cable subset of camera4), so a root count must agree too."""
        return bool(self.deviation < TRACE_TOLERANCE)


def _affine_deviation(values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Largest deviation of values (T, ...) at ``times`` (T,) from their least-squares affine fit."""
    design = np.stack([np.ones_like(times), times], axis=1)
    flat = values.reshape(len(times), -1)
    fit, *_ = np.linalg.lstsq(design, flat, rcond=None)
    return np.max(np.abs(flat - design @ fit), axis=0).reshape(values.shape[1:])


def _line_traces(system: QuadraticSystem, roots: np.ndarray, p0: np.ndarray,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """On one random line p0 + t v: each coordinate's deviation (m,) from affine of the roots'
    sum over the slices (relative to the coordinate's sum of magnitudes; NaN for a coordinate
    that is 0 on every root) and each root's own deviation (R, m) (relative to its size); None
    when a path failed or ended at infinity."""
    taut = system.taut_mask
    direction = np.where(taut, rng.normal(size=p0.size) + 1j * rng.normal(size=p0.size), 0.0)
    direction *= 0.3 * np.abs(p0[taut]).mean() / np.linalg.norm(direction)
    times = np.r_[0.0, np.exp(2j * np.pi * (np.arange(TRACE_SLICES) / TRACE_SLICES + rng.uniform()))]
    points = [polished(system, roots, p0)]
    for t in times[1:]:
        ends = tracked(system, roots, p0, p0 + t * direction, CAREFUL)  # roots far out in double-double
        if not ends.success.all() or np.any(np.abs(ends.points[:, -1]) < 1e-12):
            return None
        points.append(polished(system, dehomogenise(ends.points), p0 + t * direction))  # affine Newton: big roots too
    points = np.array(points)
    scale = np.abs(roots).sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        summed = _affine_deviation(points.sum(axis=1), times) / scale
    each = _affine_deviation(points, times) / np.maximum(1.0, np.linalg.norm(roots, axis=1))[:, None]
    return np.where(scale > 1e-12 * scale.max(), summed, np.nan), each


def _separates(roots: np.ndarray, columns: np.ndarray) -> bool:
    """The roots are pairwise distinct in ``columns`` alone."""
    part = roots[:, columns]
    scale = np.maximum(1.0, np.linalg.norm(roots, axis=1))
    dist = np.linalg.norm(part[:, None, :] - part[None, :, :], axis=2) / scale[:, None]
    return bool(np.all(dist[np.triu_indices(len(roots), k=1)] > SAME_ROOT))


def trace_test(system: QuadraticSystem, roots: np.ndarray, p0: np.ndarray, rng: np.random.Generator) -> TraceTest:
    """The linear trace test of a set of roots at p0, certifying it complete without any count.

    With u_i = |L_i(x)|^2 as extra coordinates the roots at p are the points of a fixed variety
    on the affine slice u = p; on the parallel slices u = p0 + t v (v a random direction) they
    sweep a curve, and the sum of the points of a complete fibre is an affine function of t
    when no root escapes to infinity at a finite t. A partial set's sum is not affine: its
    roots are permuted with the missing ones around the branch points.

    Some robots' roots do escape: the paper robot's attachment square is similar to its anchor
    square, so a complex rotation about the vertical maps one onto the other in an isotropic
    direction, and the position can run off to infinity along it while every length stays
    finite. The traces of the coordinates that escape have poles; the others stay affine. So
    each coordinate is tested on its own, on two random lines, and the set passes when the
    coordinates J that are affine on both

    * tell every root from every other (their sums make a generic linear trace), and
    * move non-affinely on every root, in at least one of them (a coordinate that is affine on a
      root of a component is the same on all of its roots, e.g. a plane of symmetry; such
      coordinates cannot notice a missing root, and a partial set of a symmetric robot may be
      affine in those alone);

    the others are reported as escaping, and the verdict needs a root count besides
    (:attr:`TraceTest.passed_where_finite`). As with every trace test, the roots must meet each
    component of the system (monodromy's fresh seed points each loop meet every component); a
    component missed entirely is not seen.
    """
    if len(roots) == 0:
        return TraceTest(0.0)
    lines = []
    for _ in range(TRACE_LINE_ATTEMPTS):
        line = _line_traces(system, roots, p0, rng)
        if line is not None:
            lines.append(line)
        if len(lines) == 2:
            break
    else:
        return TraceTest(float("inf"))
    worst = np.fmax(lines[0][0], lines[1][0])  # NaN only where the coordinate is 0 on every root
    moving = np.fmax(lines[0][1], lines[1][1]) > 1e-6
    affine = np.flatnonzero(worst < TRACE_TOLERANCE)
    escaping = tuple(int(j) for j in np.flatnonzero(worst >= TRACE_TOLERANCE))
    relied_on = affine.size > 0 and _separates(roots, affine) and bool(np.all(moving[:, affine].any(axis=1)))
    if not relied_on:
        finite = worst[np.isfinite(worst)]
        return TraceTest(float(finite.min()) if finite.size else float("inf"), escaping)
    return TraceTest(float(np.max(worst[affine])), escaping)


def _fresh_seeds(system: QuadraticSystem, rng: np.random.Generator, loop: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The seed points of one monodromy loop: a random one, and one with the tension of one taut
    cable (in turn) 0. With two taut cables the roots with a zero tension (the platform hanging
    from the other cable alone, the idle one exactly as long as its span) form components of
    their own, which random seed points practically never meet."""
    seeds = [seed_point(system, rng)]
    if len(system.cables) >= 2:
        idle = system.cables[loop % len(system.cables)]
        x, _ = seed_point(system.with_cables(tuple(c for c in system.cables if c != idle)), rng)
        seeds.append((x, system.length_parameters(x)))
    return seeds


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
    verdict = TraceTest(float("nan"))
    for loop in range(max_loops):
        before = len(roots)
        for x_new, p_new in _fresh_seeds(system, rng, loop):
            fresh = track(system, homogenise(x_new[None]), p_new, p0)
            roots = merge_roots(roots, nonsingular_roots(system, fresh.points, fresh.success, p0))
        roots = merge_roots(roots, _loop(system, roots, p0, rng))
        stalled = stalled + 1 if len(roots) == before else 0
        if stalled == 1 or len(roots) == expected:  # the set stopped growing: is it complete?
            verdict = trace_test(system, roots, p0, rng)
        if verdict.passed or (verdict.passed_where_finite and len(roots) == expected):
            break
        if stalled >= (stall_loops if expected is None else 4 * stall_loops):
            break
    return certified(StartSystem(system, p0, roots, verified_count=-1 if expected is None else expected), rng)


def certified(start: StartSystem, rng: np.random.Generator) -> StartSystem:
    """``start`` with its roots polished by Newton's method and the verdict of a fresh trace test."""
    roots = polished(start.system, start.solutions, start.parameters)
    verdict = trace_test(start.system, roots, start.parameters, rng)
    return replace(start, solutions=roots, trace=verdict.deviation, escaping=verdict.escaping)
