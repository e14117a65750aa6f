"""``all_equilibria(robot, lengths)``: every equilibrium for the given cable lengths.

The stored start roots (:mod:`problem.equilibria.startdata`) of the all-taut system and of every
subset with one or two slack cables, moved once per process to the point of a grid in the robot's
sampling box nearest the target (:func:`near_start`), are tracked to the target squared lengths
by a parameter homotopy (:mod:`problem.equilibria.tracker`), all subsets in one batch. Finite
endpoints near the real space or near each other are polished by complex Newton; real ones
become poses z (Euler angles from the rotation, the alias inside the angle bounds where one
exists) and are refined by Newton on the taut cables' rows of the model's residual through its
compiled single-point kernels (:func:`problem.model.residual_at`).
The result carries a certificate: paths tracked / failed / at infinity, duplicate endpoints (a
sign of path jumping), the largest residual and condition number, so that a gap is reported,
never hidden.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property, lru_cache
from typing import Callable, NamedTuple

import numpy as np
from threadpoolctl import ThreadpoolController

from .. import model, scoring
from ..cables import with_cables
from ..dk import validate_lengths
from ..robot import Bounds, Robot
from ..unknowns import UnknownsView
from .cable_models import oracle_start_system
from .monodromy import SAME_ROOT, StartSystem, dehomogenise, homogenise
from .polynomial import QuadraticSystem, check_supported, z_from_unknowns
from .startdata import MAX_SLACK, cable_subsets
from .tracker import DEFAULT_SETTINGS, PathEnds, TrackSettings, affine_evaluate, polish, tangent_basis, track
from .units import dimensional_pose, length_scale, nondimensional

#: a root counts as real when its largest imaginary part is below this (relative to |x|)
REAL_TOLERANCE = 1e-8
#: |h| of a unit-norm endpoint below which the root lies at infinity (|x| > ~1e3: no real root
#: there is physical, as |r1| = |r2| = 1 leaves only positions or tensions that large); paths
#: stopped short of s = 1 below it are diverging to such roots and count at infinity too
INFINITY_TOLERANCE = 1e-3
#: condition number of a real root's Jacobian above which the lengths count as degenerate
SINGULAR_CONDITION = 1e10
#: real roots' condition numbers up to this come from the eigenvalues of J^T J (:func:`_real_conditions`)
GRAM_CONDITION = 1e4
#: tracker settings of a case's paths: from a moved start (:func:`near_start`) the paths are short
#: and smooth, so a longer first step and a looser predictor take fewer steps than the
#: tracker's defaults; a path that jumps under them ends on another path's root, which the
#: duplicate check catches and the CAREFUL second attempt corrects. No final Newton iteration:
#: the polish that follows (:func:`_polished`) iterates to rounding size anyway
FAST = TrackSettings(initial_step=0.2, predictor_tolerance=2e-2, final_iterations=0)
#: tracker settings of a second attempt at a subset whose fast tracking looked suspect
CAREFUL = TrackSettings(initial_step=0.01, max_step=0.25, predictor_tolerance=1e-5)
#: slack cables may be this much shorter than their straight-line distance (m), for round-off
SLACK_TOLERANCE = 1e-9
#: a tension this far below 0 (relative to m g) still counts as >= 0 (a zero tension computed)
TENSION_TOLERANCE = 1e-9
#: two equilibria closer than this (position in m, rotation in rad, tensions relative) are one
SAME_EQUILIBRIUM = 1e-9
#: imaginary part, relative to the real one, of the start parameters the oracle moves each start
#: system to (:func:`near_start`): far enough off the real lengths, where the roots of two paths
#: may meet, and near enough for short paths (0.3 to 0.5 measured alike on the paper robot)
NEAR_START_IMAGINARY = 0.3
#: seed of :func:`anchor_parameters` (with the anchor, the attempt and each subset's cables)
NEAR_START_SEED = 2026
#: parameter draws per anchor and subset before :func:`near_start` keeps the stored start: at an
#: anchor where some roots lie far out (the paper robot's high centre: |x| ~ 300), one draw may
#: leave a path stalled or beyond INFINITY_TOLERANCE where another does not
MOVE_ATTEMPTS = 3
#: the moved start systems sit on a 3 x 3 x 3 grid inside the robot's sampling box, at these
#: fractions of its extent along each axis (:func:`anchor_positions`); a case's paths start from
#: the grid point nearest its lengths (all-taut, on 30 paper cases: 38 % fewer steps than from
#: the sampling box's centre alone; from the 8 corners at 0.2 and 0.8 alone, 32 %)
ANCHOR_FRACTIONS = (0.2, 0.5, 0.8)
#: endpoints farther than this (relative to max(1, |x|)) from the real space and from every
#: other endpoint of their subset are left unpolished: the tracker's last two corrections at
#: s = 1 leave an endpoint orders of magnitude closer to its root (the paper case's 140: at most
#: 2e-7, median 1e-12), so no polish could make it real or a duplicate (:func:`_worth_polishing`)
POLISH_RADIUS = 1e-3
#: a slack-cable root this far (relative to m g, and in m) from feasible before its refinement is
#: dropped unrefined: refinement moves a polished root by orders of magnitude less
UNREFINED_MARGIN = 1e-6


@dataclass(frozen=True)
class Equilibrium(UnknownsView):
    """One real root: pose and tensions ``z``, and how it stands physically.

    ``taut`` holds one flag per cable (False: the cable is slack, its tension 0); ``feasible``
    means every tension >= 0; ``in_bounds`` that z lies in the robot's box (angles, position,
    tension limits); ``stability`` is the verdict of :func:`problem.scoring.stability` for the
    taut cables; ``residual`` the largest |r| of the taut cables' equations at z."""

    z: np.ndarray
    taut: tuple[bool, ...]
    feasible: bool
    in_bounds: bool
    stability: str
    residual: float
    condition: float

    @property
    def stable(self) -> bool:
        return self.stability == scoring.STABLE

    @property
    def physical(self) -> bool:
        """Stable, feasible and in bounds: an answer a DK method may legitimately return."""
        return self.stable and self.feasible and self.in_bounds


@dataclass(frozen=True)
class Certificate:
    """How one taut-cable subset was solved; counts are of homotopy paths. ``paths_at_infinity``
    counts paths ending at (or, stopped short, diverging to) roots with |x| > ~1e3;
    ``max_condition`` is the largest condition number of the real roots' Jacobians."""

    cables: tuple[int, ...]
    paths_tracked: int
    paths_failed: int
    paths_at_infinity: int
    duplicate_endpoints: int
    complex_count: int
    real_count: int
    max_condition: float
    degenerate_system: bool = False
    #: failed paths whose last point is (near) singular: the lengths are degenerate, not the tracker
    failed_singular: int = 0
    #: msolve's count of the start system's roots (-1: unknown); paths_tracked below it means
    #: monodromy missed start roots, so roots may be missing here too
    start_roots_verified: int = -1
    #: the start roots passed the linear trace test (complete without trusting a count)
    trace_test_passed: bool = False

    @property
    def start_complete(self) -> bool:
        """The start roots are all the system's: the trace test passed (a matching msolve count
        alone does not certify them: it trusts a count), or the system is degenerate."""
        return self.degenerate_system or self.trace_test_passed


@dataclass(frozen=True)
class EquilibriumSet:
    """Every equilibrium found for ``lengths``: the all-taut real roots (any sign of tension) and
    the feasible equilibria with one or two slack cables, plus one certificate per subset."""

    lengths: np.ndarray
    solutions: list[Equilibrium]
    certificates: list[Certificate]
    degenerate: bool = False
    message: str = ""
    max_residual: float = 0.0
    #: the tracking was stopped early (``stop``): paths left unfinished count as failed
    interrupted: bool = False
    #: why no certificate can hold however the paths ended ("" when one can): the equilibria
    #: of a model that is not polynomial, followed by continuation (pulleys, sagging cables)
    uncertified_reason: str = ""

    @cached_property
    def root_poses(self) -> np.ndarray:
        """(k, 6) poses of ``solutions``, in their order (computed once: answers are matched to
        the nearest root once per benchmark run)."""
        return np.array([root.z[:6] for root in self.solutions], dtype=float).reshape(-1, 6)

    @cached_property
    def root_rotations(self) -> np.ndarray:
        """(k, 3, 3) rotation matrices of :attr:`root_poses`."""
        return model.rotation_matrix(self.root_poses[:, 3:6]).reshape(-1, 3, 3)

    @property
    def taut_certificate(self) -> Certificate:
        return self.certificates[0]

    @property
    def complex_count(self) -> int:
        """Finite complex roots of the all-taut system."""
        return self.taut_certificate.complex_count

    @property
    def real_count(self) -> int:
        """Real roots of the all-taut system."""
        return self.taut_certificate.real_count

    @property
    def physical(self) -> list[Equilibrium]:
        """The stable, feasible, in-bounds equilibria."""
        return [s for s in self.solutions if s.physical]

    @property
    def ambiguous(self) -> bool:
        """More than one stable, feasible, in-bounds equilibrium: the DK answer is not unique."""
        return len(self.physical) > 1

    @property
    def complete(self) -> bool:
        """Every path of every subset ended well, no endpoint was reached twice and every start
        system is certified complete (msolve's root count or the trace test), and the model is
        one the certificate covers (no :attr:`uncertified_reason`)."""
        return not self.degenerate and not self.uncertified_reason and all(
            c.paths_failed == 0 and c.duplicate_endpoints == 0 and c.start_complete for c in self.certificates
        )


@lru_cache(maxsize=64)
def _taut_robot(robot: Robot, cables: tuple[int, ...]) -> Robot:
    """The robot with only ``cables`` (cached, so its CasADi model is compiled once)."""
    if len(cables) == robot.n_cables:
        return robot
    idx = list(cables)
    keep = np.r_[0:6, [6 + i for i in idx]]
    bounds = Bounds(robot.bounds.lower[keep], robot.bounds.upper[keep])
    name = f"{robot.name}-taut-{''.join(str(i + 1) for i in cables)}"
    return replace(robot, name=name, anchors=robot.anchors[idx], attachments=robot.attachments[idx], bounds=bounds,
                   **with_cables(robot.cables, robot.pulleys, idx))


def _conditions(system: QuadraticSystem, x: np.ndarray, p: np.ndarray, taut: np.ndarray | None = None) -> np.ndarray:
    """Condition numbers of the affine Jacobians at the points x (B, m) at squared lengths p,
    each point with its taut cables ``taut`` (B, n; default: the system's); at real points and
    lengths the Jacobians are real, and so is their (cheaper) SVD."""
    if len(x) == 0:
        return np.zeros(0)
    jacobians = affine_evaluate(system, x, p, taut)[1]
    with np.errstate(all="ignore"):
        if np.isrealobj(x) and np.isrealobj(p):
            return _real_conditions(jacobians.real)
        return np.linalg.cond(jacobians)


def _real_conditions(jacobians: np.ndarray) -> np.ndarray:
    """Condition numbers (2-norm) of real square matrices J (B, m, m): sqrt(lambda_max /
    lambda_min) of J^T J where that is at most GRAM_CONDITION (its relative error, about
    cond^2 eps, is then below 1e-8), for half the cost of an SVD; the SVD's for the others."""
    eigenvalues = np.linalg.eigvalsh(np.swapaxes(jacobians, 1, 2) @ jacobians)
    conditions = np.sqrt(eigenvalues[:, -1] / eigenvalues[:, 0])
    exact = ~(conditions <= GRAM_CONDITION)  # larger, or not a number (a rounded-negative lambda_min)
    if exact.any():
        conditions[exact] = np.linalg.cond(jacobians[exact])
    return conditions


def taut_rows_columns(robot: Robot, taut: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rows of problem.model's residual and the entries of z that an equilibrium with the
    cables ``taut`` solves: the taut cables' length rows and the balance, the pose and the taut
    tensions. A sagging robot's are all of them: a catenary that hangs loose still pulls (H > 0)
    and keeps both span rows."""
    if robot.cables.sagging:
        every = np.arange(robot.n_unknowns)
        return every, every
    cables = np.flatnonzero(taut)
    return np.concatenate([cables, robot.n_cables + np.arange(6)]), np.concatenate([np.arange(6), 6 + cables])


def _refine(robot: Robot, z: np.ndarray, lengths: np.ndarray, taut: np.ndarray,
            iterations: int = 4) -> tuple[np.ndarray, float]:
    """Newton on the taut cables' rows of problem.model's residual (compiled single-point
    kernels), over the pose and the taut tensions (the slack ones stay 0; :func:`taut_rows_columns`);
    returns the z of the smallest max |r| seen and that max |r|. It stops below 1e-14 (before
    any step when z is that good already, as a polished root mostly is) or at a step that does
    not reduce max |r| (the residual's rounding floor: more steps only move z by rounding)."""
    rows, cols = taut_rows_columns(robot, taut)
    w = z
    r = model.residual_at(robot, w, lengths)[rows]
    best = w, float(np.max(np.abs(r)))
    for _ in range(iterations if best[1] >= 1e-14 else 0):
        try:
            step = np.linalg.solve(model.jacobian_at(robot, w, lengths)[np.ix_(rows, cols)], r)
        except np.linalg.LinAlgError:
            break
        w = w.copy()
        w[cols] -= step
        r = model.residual_at(robot, w, lengths)[rows]
        size = float(np.max(np.abs(r)))
        if not (np.isfinite(size) and size < best[1]):
            break
        best = w, size
        if size < 1e-14:
            break
    return best[0], float(best[1])


@lru_cache(maxsize=8)
def _projection_direction(width: int) -> tuple[np.ndarray, np.ndarray]:
    """A fixed unit direction in C^width seen as R^(2 width), split into the parts that multiply
    the real and the imaginary parts of a point."""
    direction = np.linspace(1.0, 2.0, 2 * width)
    direction /= np.linalg.norm(direction)
    return direction[:width], direction[width:]


def _close_pairs(x: np.ndarray, tolerance: float, groups: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The pairs (i, j), i < j, of points x (B, m) with |x_i - x_j| below tolerance x s_i,
    s = max(1, |x|) (and, with ``groups`` (B,) of ints, in the same group). Such a pair's points
    x / s lie within 2 tolerance of each other (as |s_i - s_j| <= |x_i - x_j|), and so do their
    projections on a fixed unit direction (which do not lengthen distances, and lie in [-1, 1]):
    the points are sorted by that projection, shifted by 4 per group, and only the pairs within
    2 tolerance there are measured."""
    nothing = np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    if len(x) < 2:
        return nothing
    real_part, imaginary_part = _projection_direction(x.shape[1])
    scale = np.maximum(1.0, np.linalg.norm(x, axis=1))
    projection = (x.real @ real_part + x.imag @ imaginary_part) / scale
    if groups is not None:
        projection = projection + 4.0 * groups
    order = np.argsort(projection)
    reach = 2.0 * tolerance
    if not np.any(np.diff(projection[order]) <= reach):  # no two projections that close
        return nothing
    ends = np.searchsorted(projection[order], projection[order] + reach, side="right")
    counts = ends - np.arange(len(x)) - 1
    first = np.repeat(np.arange(len(x)), counts)
    second = first + 1 + (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts))
    i, j = np.minimum(order[first], order[second]), np.maximum(order[first], order[second])
    close = _closer_than(x, i, j, tolerance)
    return i[close], j[close]


def _closer_than(x: np.ndarray, i: np.ndarray, j: np.ndarray, tolerance: float) -> np.ndarray:
    """Which pairs (i, j) of points x lie closer than tolerance x max(1, |x_i|)."""
    return np.linalg.norm(x[i] - x[j], axis=1) < tolerance * np.maximum(1.0, np.linalg.norm(x[i], axis=1))


def _count_duplicates(x: np.ndarray) -> int:
    """Endpoints that coincide with another (each pair counted once): |x_i - x_j| below
    SAME_ROOT x max(1, |x_i|) for i < j (:func:`_close_pairs`)."""
    return len(_close_pairs(x, SAME_ROOT)[0])


def _subset_pairs(points: list[np.ndarray], tolerance: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """:func:`_close_pairs` of each subset's points (the subsets share the unknowns), found in one
    search over all of them, grouped by subset: the pairs within a subset, indexed within it."""
    counts = [len(p) for p in points]
    if sum(counts) < 2:
        return [(np.zeros(0, dtype=int), np.zeros(0, dtype=int)) for _ in points]
    first = np.cumsum([0] + counts)[:-1]
    label = np.repeat(np.arange(len(points)), counts)
    i, j = _close_pairs(np.concatenate(points), tolerance, label)
    return [(i[label[i] == k] - first[k], j[label[i] == k] - first[k]) for k in range(len(points))]


def _worth_polishing(x: np.ndarray, pairs: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Which finite endpoints x (B, m) of one subset a polish could decide anything for: those
    within POLISH_RADIUS (relative) of the real space or of another endpoint (``pairs``, the
    subset's :func:`_close_pairs` at POLISH_RADIUS). The others are neither real roots nor
    duplicates however a polish moves them, as an endpoint lies far closer than that to its root."""
    worth = np.max(np.abs(x.imag), axis=1, initial=0.0) <= POLISH_RADIUS * np.maximum(1.0, np.linalg.norm(x, axis=1))
    for side in pairs:
        worth[side] = True
    return worth


def _stability(robot: Robot, z: np.ndarray, cables: tuple[int, ...]) -> str:
    """The stability verdict of the equilibrium z with ``cables`` taut."""
    return _stabilities(robot, z[None], cables)[0]


def _stabilities(robot: Robot, z: np.ndarray, cables: tuple[int, ...]) -> list[str]:
    """The stability verdicts of the equilibria z (B, 6 + n) with ``cables`` taut, in one
    batch (:func:`problem.scoring.stabilities`): of the robot of the taut cables alone."""
    if len(cables) == robot.n_cables:
        return [found.classification for found in scoring.stabilities(robot, z)]
    taut = np.concatenate([z[:, :6], z[:, 6:][:, list(cables)]], axis=1)
    return [found.classification for found in scoring.stabilities(_taut_robot(robot, cables), taut)]


def _equilibria(robot: Robot, system: QuadraticSystem, roots: np.ndarray, lengths: np.ndarray,
                conditions: np.ndarray) -> list[Equilibrium]:
    """The refined equilibria of the real roots (B, m) of ``system``'s subset with their
    condition numbers, in their order; a slack-cable root that is infeasible or whose slack
    cables would have to stretch is left out. The poses, feasibility and fit are computed for
    all roots at once; a root is refined (:func:`_refine`) only when its residual is not already
    below 1e-14, as a polished root's mostly is (the check :func:`_refine` starts with)."""
    if not len(roots):
        return []
    cables, taut = system.cables, system.taut_mask
    rows, _ = taut_rows_columns(robot, taut)
    poses = z_from_unknowns(system, robot, roots, lengths)
    residuals = np.max(np.abs(model.residuals_at(robot, poses, lengths)[:, rows]), axis=1)
    for k in np.flatnonzero(~(residuals < 1e-14)):
        poses[k], residuals[k] = _refine(robot, poses[k], lengths, taut)
    feasible = np.all(poses[:, 6:] >= -TENSION_TOLERANCE * robot.weight, axis=1)
    kept = np.ones(len(poses), dtype=bool)
    if len(cables) < robot.n_cables:
        kept = feasible & _slack_cables_fit(robot, poses, lengths, cables)
    indices = np.flatnonzero(kept)
    verdicts = _stabilities(robot, poses[indices], cables) if len(indices) else []
    inside = robot.bounds.contains_each(poses)
    flags = tuple(bool(t) for t in taut)
    return [
        Equilibrium(
            z=poses[k],
            taut=flags,
            feasible=bool(feasible[k]),
            in_bounds=bool(inside[k]),
            stability=verdict,
            residual=float(residuals[k]),
            condition=float(conditions[k]),
        )
        for k, verdict in zip(indices, verdicts, strict=True)
    ]


def _far_from_physical(system: QuadraticSystem, x: np.ndarray, lengths: np.ndarray, taut: np.ndarray) -> np.ndarray:
    """Which real roots x (B, m) of subsets with slack cables (each root's taut cables ``taut``,
    (B, n)) miss feasibility by more than UNREFINED_MARGIN: a tension below 0 or a slack cable
    stretched. Judged on x itself, before the poses are formed and refined (refinement moves a
    polished root by orders of magnitude less), from the weight-scaled forces f_i / (m g) and
    the squared distances |L_i|^2 that the system gives (:meth:`QuadraticSystem.scaled_forces`,
    :meth:`QuadraticSystem.squared_distances`)."""
    negative = np.any(system.scaled_forces(x, lengths, taut) < -(TENSION_TOLERANCE + UNREFINED_MARGIN), axis=1)
    distances = np.sqrt(np.maximum(system.squared_distances(x), 0.0))
    stretched = (distances > lengths + SLACK_TOLERANCE + UNREFINED_MARGIN) & ~taut
    return negative | np.any(stretched, axis=1)


def _slack_cables_fit(robot: Robot, z: np.ndarray, lengths: np.ndarray,
                      cables: tuple[int, ...]) -> bool | np.ndarray:
    """Every slack cable's straight-line distance is at most its length: one verdict for z
    (6 + n,), one per row for a batch (B, 6 + n)."""
    slack = [i for i in range(robot.n_cables) if i not in cables]
    z = np.asarray(z)
    distance = model.inverse_kinematics(robot, z[..., :6])
    fits = np.all(distance[..., slack] <= lengths[slack] + SLACK_TOLERANCE, axis=-1)
    return bool(fits) if z.ndim == 1 else fits


def anchor_positions(robot: Robot) -> np.ndarray:
    """The platform positions (27, 3) of the moved start systems: the grid of ANCHOR_FRACTIONS of
    the robot's sampling box along each axis."""
    low, high = robot.sampling_position_min, robot.sampling_position_max
    grid = np.array(np.meshgrid(*[ANCHOR_FRACTIONS] * 3, indexing="ij")).reshape(3, -1).T
    return low + grid * (high - low)


@lru_cache(maxsize=64)
def _anchor_squares(robot: Robot) -> np.ndarray:
    """The squared cable lengths (27, n) with the platform unrotated at each anchor position
    (read-only: one array per robot object serves every call)."""
    offsets = robot.anchors - robot.attachments
    squares = np.sum((offsets[None] - anchor_positions(robot)[:, None]) ** 2, axis=2)
    squares.flags.writeable = False
    return squares


def nearest_anchor(robot: Robot, lengths: np.ndarray) -> int:
    """The anchor (:func:`anchor_positions`) whose squared lengths are nearest, relatively, to
    those of ``lengths``: the start of a case's paths."""
    squares = np.asarray(lengths, dtype=float) ** 2
    return int(np.argmin(np.sum(((_anchor_squares(robot) - squares) / squares) ** 2, axis=1)))


def anchor_parameters(robot: Robot, system: QuadraticSystem, anchor: int, attempt: int = 0) -> np.ndarray:
    """Complex squared lengths near those of anchor position ``anchor``, for ``system``'s taut
    cables (0 for the slack ones): the real squares times seeded factors in [0.98, 1.02] and
    with imaginary parts of NEAR_START_IMAGINARY times 0.7 to 1.3 of them (the random imaginary
    parts make the point generic; the real factors only break the equal lengths of a symmetric
    robot). The seed is the anchor's, the attempt's and the subset's, so every process picks the
    same generic point."""
    squared = _anchor_squares(robot)[anchor]
    rng = np.random.default_rng([NEAR_START_SEED, anchor, attempt, *system.cables])
    n = robot.n_cables
    moved = squared * rng.uniform(0.98, 1.02, n) * (1.0 + 1j * NEAR_START_IMAGINARY * rng.uniform(0.7, 1.3, n))
    return np.where(system.taut_mask, moved, 0.0)


def _centre_anchor(robot: Robot) -> int:
    """The anchor at the middle of the grid (:func:`anchor_positions`): the sampling box's centre."""
    positions = anchor_positions(robot)
    return int(np.argmin(np.linalg.norm(positions - positions.mean(axis=0), axis=1)))


@lru_cache(maxsize=2048)
def near_start(robot: Robot, cables: tuple[int, ...], anchor: int) -> StartSystem:
    """The start system of ``cables`` moved, once per robot object, anchor and process, to
    :func:`anchor_parameters`: its roots tracked there and polished, from the stored ones to
    the centre anchor, and from the centre's (a short path, tracked FAST) to any other anchor.

    The stored start parameters are random (some with negative real parts), while a case's
    squared lengths lie near the robot's own; from the moved start the paths to a case are
    shorter (40 % fewer steps on the paper robot from the sampling box's centre, 38 % fewer
    again from the nearest of the 27 anchors). Between two generic complex parameters a homotopy
    loses no root, so when every path ends finite (|h| >= INFINITY_TOLERANCE) at distinct points
    the moved roots are all the system's roots there, and the start system's certificates
    (msolve's count, the trace test) carry over; otherwise the next of MOVE_ATTEMPTS parameter
    draws is tried (from the stored roots), and after the last the stored start system is
    returned; so is it at every anchor when the centre's move failed (on robots whose start
    roots reach beyond INFINITY_TOLERANCE at every anchor, camera4's four taut cables for one).
    A degenerate or empty one is returned as it is."""
    start = oracle_start_system(robot, cables)
    if start.degenerate or not len(start.solutions) or start.system.elastic:
        return start  # an elastic system's parameters are lengths, not the squares anchor_parameters gives
    centre = _centre_anchor(robot)
    base = start if anchor == centre else near_start(robot, cables, centre)
    if anchor != centre and base is start:
        return start  # the stored roots did not move to the centre: they would not move here either
    for attempt in range(MOVE_ATTEMPTS):
        target = anchor_parameters(robot, start.system, anchor, attempt)
        moved = None
        if base is not start:  # a short path from the centre, tracked FAST
            moved = _moved(base, target, FAST, _start_tangents(base))
        if moved is None:
            moved = _moved(start, target, DEFAULT_SETTINGS, None)
        if moved is not None:
            return replace(start, parameters=target, solutions=moved)
    return start


def _moved(start: StartSystem, target: np.ndarray, settings: TrackSettings,
           tangents: np.ndarray | None) -> np.ndarray | None:
    """The roots of ``start`` tracked to the parameters ``target`` (with ``settings`` and the
    start tangents ``tangents``, if known) and polished, or None when a path fails, ends beyond
    INFINITY_TOLERANCE or two end at one root."""
    ends = track(start.system, homogenise(start.solutions), start.parameters, target, settings,
                 start_tangents=tangents)
    if not ends.success.all() or np.any(np.abs(ends.points[:, -1]) < INFINITY_TOLERANCE):
        return None
    moved = polish(start.system, dehomogenise(ends.points), target)
    return None if _count_duplicates(moved) else moved


#: id of a start system -> (that start system, kept so that its id is not reused, and the
#: tangent basis of its roots); emptied when it holds TANGENT_BASES entries
_tangent_bases: dict[int, tuple[StartSystem, np.ndarray]] = {}
TANGENT_BASES = 2048


def _start_tangents(start: StartSystem) -> np.ndarray:
    """The :func:`~problem.equilibria.tracker.tangent_basis` of a start system's roots, once per
    start system object (:func:`near_start` keeps them): every case then starts its paths
    without a solve."""
    known = _tangent_bases.get(id(start))
    if known is None or known[0] is not start:
        if len(_tangent_bases) >= TANGENT_BASES:
            _tangent_bases.clear()
        basis = tangent_basis(start.system, homogenise(start.solutions), start.parameters)
        known = _tangent_bases[id(start)] = (start, basis)
    return known[1]


class Tracked(NamedTuple):
    """One subset's tracked paths: their ``ends``, the finite endpoints ``x`` polished (affine,
    complex; :func:`_finite`) and how many of those coincide (``duplicates``)."""

    ends: PathEnds
    x: np.ndarray
    duplicates: int


def _finite(ends: PathEnds) -> np.ndarray:
    """Which paths ended well at a finite root (not at infinity)."""
    return ends.success & (np.abs(ends.points[:, -1]) >= INFINITY_TOLERANCE)


def _polished(starts: list[StartSystem], ends: list[PathEnds], target: np.ndarray) -> list[tuple[np.ndarray, int]]:
    """The finite endpoints of every subset, those worth it (:func:`_worth_polishing`) polished
    at ``target`` in one call (each point with its subset's taut cables: the subsets share the
    unknowns), and how many of them coincide (:func:`_count_duplicates`), per subset. Two
    polished endpoints within SAME_ROOT were within POLISH_RADIUS before (a polish moves a point
    by far less), so only the pairs found for the polish are measured again."""
    points = [dehomogenise(part.points[_finite(part)]) for part in ends]
    pairs = _subset_pairs(points, POLISH_RADIUS)
    worth = [_worth_polishing(p, near) for p, near in zip(points, pairs, strict=True)]
    if sum(int(w.sum()) for w in worth):
        taut = np.concatenate([np.broadcast_to(s.system.taut_mask, (int(w.sum()), s.system.n_cables))
                               for s, w in zip(starts, worth, strict=True)])
        x = polish(starts[0].system, np.concatenate([p[w] for p, w in zip(points, worth, strict=True)]), target, taut)
        for p, w, done in zip(points, worth, np.split(x, np.cumsum([int(w.sum()) for w in worth])[:-1]), strict=True):
            p[w] = done
    return [(p, _coinciding(p, near)) for p, near in zip(points, pairs, strict=True)]


def _coinciding(x: np.ndarray, pairs: tuple[np.ndarray, np.ndarray]) -> int:
    """How many of the candidate ``pairs`` (i, j) of points x are one root: |x_i - x_j| below
    SAME_ROOT x max(1, |x_i|), as :func:`_count_duplicates` measures."""
    return int(np.sum(_closer_than(x, *pairs, SAME_ROOT)))


def _track_all(starts: list[StartSystem], target: np.ndarray, stop: Callable[[], bool] | None,
               tangents: list[np.ndarray] | None = None) -> list[Tracked]:
    """Track the start roots of every subset to ``target`` in one batch (``stop`` as in
    :func:`all_equilibria`; ``tangents`` the subsets' :func:`_start_tangents`, if known) and
    polish the finite ends in one call; per subset."""
    offsets = np.cumsum([0] + [len(start.solutions) for start in starts])
    live = [start for start in starts if len(start.solutions)]
    if not live:
        width = starts[0].system.n_unknowns + 1
        nothing = PathEnds(np.zeros((0, width)), np.zeros(0, bool), np.zeros(0, int), np.zeros(0))
        return [Tracked(nothing, np.zeros((0, width - 1), complex), 0) for _ in starts]
    shapes = [(len(start.solutions), target.size) for start in live]
    ends = track(
        live[0].system,
        np.concatenate([homogenise(start.solutions) for start in live]),
        np.concatenate([np.broadcast_to(start.parameters, shape) for start, shape in zip(live, shapes, strict=True)]),
        target,
        FAST,
        taut=np.concatenate(
            [np.broadcast_to(start.system.taut_mask, shape) for start, shape in zip(live, shapes, strict=True)]
        ),
        stop=stop,
        start_tangents=None if tangents is None else np.concatenate([basis for basis in tangents if len(basis)]),
    )
    split = [PathEnds(ends.points[a:b], ends.success[a:b], ends.steps[a:b], ends.reached[a:b])
             for a, b in zip(offsets[:-1], offsets[1:], strict=True)]
    tracked = [Tracked(part, x, duplicates)
               for part, (x, duplicates) in zip(split, _polished(starts, split, target), strict=True)]
    if stop is not None and stop():
        return tracked
    return [_retracked_if_suspect(start, part, target) for start, part in zip(starts, tracked, strict=True)]


def _retracked_if_suspect(start: StartSystem, tracked: Tracked, target: np.ndarray) -> Tracked:
    """``tracked``, or the subset tracked again with CAREFUL settings when a path failed or two
    endpoints coincide (the signs of a path jump under the fast settings)."""
    if tracked.ends.success.all() and tracked.duplicates == 0:
        return tracked
    ends = track(start.system, homogenise(start.solutions), start.parameters, target, CAREFUL)
    ((x, duplicates),) = _polished([start], [ends], target)
    return Tracked(ends, x, duplicates)


def _real(x: np.ndarray) -> np.ndarray:
    """Which polished endpoints x (B, m) are real roots: imaginary parts below REAL_TOLERANCE
    (relative to max(1, |x|))."""
    return np.max(np.abs(x.imag), axis=1, initial=0.0) < REAL_TOLERANCE * np.maximum(1.0, np.linalg.norm(x, axis=1))


class RealRoots(NamedTuple):
    """One subset's real roots (:func:`_real`), their condition numbers and which of them are
    judged further (not :func:`_far_from_physical`; all of them when every cable is taut)."""

    x: np.ndarray
    conditions: np.ndarray
    judged: np.ndarray


def _real_roots(starts: list[StartSystem], tracked: list[Tracked], lengths: np.ndarray) -> list[RealRoots]:
    """Every subset's :class:`RealRoots`, in the subsets' order: one evaluation, one batch of
    SVDs and one feasibility pass for all subsets (they share the unknowns)."""
    roots = [part.x[_real(part.x)].real for part in tracked]
    counts = [len(r) for r in roots]
    if not sum(counts):
        return [RealRoots(r, np.zeros(0), np.ones(0, dtype=bool)) for r in roots]
    system = starts[0].system
    taut = np.concatenate([np.broadcast_to(start.system.taut_mask, (count, system.n_cables))
                           for start, count in zip(starts, counts, strict=True)])
    x = np.concatenate(roots)
    splits = np.cumsum(counts)[:-1]
    conditions = np.split(_conditions(system, x, system.parameters_of(lengths), taut), splits)
    slack = ~np.all(taut, axis=1)
    far = np.zeros(len(x), dtype=bool)
    if slack.any():
        far[slack] = _far_from_physical(system, x[slack], lengths, taut[slack])
    return [RealRoots(r, c, ~f) for r, c, f in zip(roots, conditions, np.split(far, splits), strict=True)]


def _solve_subset(robot: Robot, start: StartSystem, tracked: Tracked, lengths: np.ndarray,
                  real_roots: RealRoots) -> tuple[list[Equilibrium], Certificate]:
    """The equilibria and the certificate of one subset from its tracked paths and its real
    roots (:func:`_real_roots`)."""
    system = start.system
    ends = tracked.ends
    cables = system.cables
    if start.degenerate:
        return [], Certificate(cables, 0, 0, 0, 0, 0, 0, float("inf"), degenerate_system=True)
    target = system.parameters_of(lengths)
    at_infinity = np.abs(ends.points[:, -1]) < INFINITY_TOLERANCE
    finite = _finite(ends)
    failed = ~ends.success & ~at_infinity
    stuck_params = start.parameters + ends.reached[failed, None] * (target - start.parameters)
    stuck_cond = _conditions(system, dehomogenise(ends.points[failed]), stuck_params)
    roots, cond, judged = real_roots
    found = _equilibria(robot, system, roots[judged], lengths, cond[judged])
    certificate = Certificate(
        cables=cables,
        paths_tracked=len(ends.success),
        paths_failed=int(np.sum(failed)),
        paths_at_infinity=int(np.sum(at_infinity)),
        duplicate_endpoints=tracked.duplicates,
        complex_count=int(np.sum(finite)),
        real_count=len(roots),
        max_condition=float(np.max(cond, initial=0.0)),
        failed_singular=int(np.sum(stuck_cond > SINGULAR_CONDITION)),
        start_roots_verified=start.verified_count,
        trace_test_passed=start.trace_passed,
    )
    return found, certificate


def _same_root(a: Equilibrium, b: Equilibrium) -> bool:
    """One equilibrium found twice (e.g. a root with a zero tension, also a root of the subset
    without that cable): same position, rotation and tensions."""
    return bool(
        np.allclose(a.z[:3], b.z[:3], atol=SAME_EQUILIBRIUM)
        and scoring.orientation_error(a.z, b.z) < SAME_EQUILIBRIUM
        and np.allclose(a.tensions, b.tensions, atol=SAME_EQUILIBRIUM * max(1.0, float(np.max(np.abs(b.tensions)))))
    )


def _known(root: Equilibrium, solutions: list[Equilibrium]) -> bool:
    """``root`` is one of ``solutions`` (:func:`_same_root`), checked only against those at its
    position (the position test of :func:`_same_root`, for all of them at once)."""
    if not solutions:
        return False
    positions = np.array([known.z[:3] for known in solutions])
    # np.isclose's test (its default rtol 1e-5 with atol SAME_EQUILIBRIUM), without its overhead
    near = np.all(np.abs(root.z[:3] - positions) <= SAME_EQUILIBRIUM + 1e-5 * np.abs(positions), axis=1)
    return any(_same_root(root, solutions[k]) for k in np.flatnonzero(near))


def _degeneracy_message(certificates: list[Certificate], solutions: list[Equilibrium]) -> str:
    """Why the lengths are degenerate, or '' when they are not."""
    taut = certificates[0]
    singular = sum(s.condition > SINGULAR_CONDITION for s in solutions if all(s.taut))
    if not singular and not taut.failed_singular:
        return ""
    return (
        f"degenerate lengths: {taut.failed_singular} of {taut.paths_tracked} homotopy paths end at a singular "
        f"point and {singular} real root(s) are singular; the equilibria are not isolated for these lengths "
        "(e.g. perfectly symmetric lengths, where the tensions are statically indeterminate), so no finite "
        "list of them exists"
    )


@lru_cache(maxsize=1)
def _blas() -> ThreadpoolController:
    """The process's BLAS libraries, listed once (listing them costs ~0.2 ms a call)."""
    return ThreadpoolController()


def all_equilibria(robot: Robot, lengths, *, slack: bool = True,
                   stop: Callable[[], bool] | None = None) -> EquilibriumSet:
    """Every equilibrium of a robot of the polynomial models (ideal or elastic cables to point
    anchors; :func:`problem.equilibria.oracle.all_equilibria` takes every model) for ``lengths``:
    all real roots with every cable taut, and
    (``slack=True``) the feasible equilibria with 1 or 2 slack cables; ``stop()`` true ends the
    tracking early (a caller's deadline; the set is then ``interrupted``). Raises
    :class:`problem.errors.LengthsError` for bad lengths and
    :class:`problem.equilibria.polynomial.UnsupportedRobotError` for robots it cannot solve.
    BLAS runs single-threaded: the batched products are too small for its threads, which only
    contend (up to 40x slower measured on a busy 2-core machine)."""
    with _blas().limit(limits=1, user_api="blas"):
        return _all_equilibria(robot, lengths, slack, stop)


def _all_equilibria(robot: Robot, lengths, slack: bool, stop: Callable[[], bool] | None) -> EquilibriumSet:
    """:func:`all_equilibria` in the oracle's unit of length (:mod:`problem.equilibria.units`),
    the answer in the robot's own."""
    check_supported(robot)
    lengths = validate_lengths(robot, lengths)
    scale = length_scale(robot)
    found = _scaled_equilibria(nondimensional(robot), lengths / scale, slack, stop)
    if scale == 1.0:
        return found
    solutions = [_in_units_of(robot, root, scale, lengths) for root in found.solutions]
    return replace(found, lengths=lengths, solutions=solutions,
                   max_residual=max((s.residual for s in solutions), default=0.0))


def _in_units_of(robot: Robot, root: Equilibrium, scale: float, lengths: np.ndarray) -> Equilibrium:
    """An equilibrium of the robot scaled by 1 / ``scale`` as one of ``robot`` at ``lengths``: the
    position scaled back and the residual of ``robot``'s own equations there (so it is in the
    robot's units, metres and newtons); the other verdicts do not depend on the unit."""
    z = dimensional_pose(root.z, scale)
    rows, _ = taut_rows_columns(robot, np.array(root.taut))
    residual = float(np.max(np.abs(model.residual_at(robot, z, lengths)[rows])))
    return replace(root, z=z, residual=residual)


def _scaled_equilibria(robot: Robot, lengths: np.ndarray, slack: bool,
                       stop: Callable[[], bool] | None) -> EquilibriumSet:
    """The equilibria of a robot already in the oracle's unit of length."""
    subsets = cable_subsets(robot, MAX_SLACK if slack else 0)
    solutions: list[Equilibrium] = []
    certificates: list[Certificate] = []
    anchor = nearest_anchor(robot, lengths)
    starts = [near_start(robot, cables, anchor) for cables in subsets]
    tangents = [_start_tangents(start) for start in starts]
    stopped = [False]

    def stop_and_note() -> bool:
        stopped[0] = stopped[0] or bool(stop is not None and stop())
        return stopped[0]

    target = starts[0].system.parameters_of(lengths)
    tracked_per_subset = _track_all(starts, target, None if stop is None else stop_and_note, tangents)
    real_roots = _real_roots(starts, tracked_per_subset, lengths)
    for start, tracked, roots in zip(starts, tracked_per_subset, real_roots, strict=True):
        found, certificate = _solve_subset(robot, start, tracked, lengths, roots)
        # a subset's own roots are distinct equilibria unless two of its endpoints coincided
        earlier = solutions if tracked.duplicates else list(solutions)
        solutions.extend(root for root in found if not _known(root, earlier))
        certificates.append(certificate)
    message = _degeneracy_message(certificates, solutions)
    return EquilibriumSet(
        lengths=lengths,
        solutions=solutions,
        certificates=certificates,
        degenerate=bool(message),
        message=message,
        max_residual=max((s.residual for s in solutions), default=0.0),
        interrupted=stopped[0],
    )
