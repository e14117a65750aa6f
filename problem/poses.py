"""Test cases with known truth: random feasible poses (the inverse geometrico-static problem)
and the paper's case.

For a robot with n cables, the 6 balance equations fix 6 unknowns at a given pose; so n pose
coordinates are sampled (X, then psi, phi, theta as n grows: X for 3 cables, X and psi for 4)
and the remaining 6 - n angles and the n tensions are solved from the balance. A pose is kept
when its angles lie inside the bounds, its tensions inside the limits with a margin, the
cvxpy statics certifies it, and it is stable and non-degenerate. Its lengths come from inverse
kinematics, so the truth satisfies the DK equations to rounding error.

Sagging cables (:mod:`problem.sagging`): the straight cables' equilibrium of the robot's ideal twin
at the sampled coordinates starts one solve of the whole residual for the other coordinates, each
cable's H and V and its unstrained length; the case is kept by :func:`_acceptable_sagging`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from . import model, sagging, scoring
from .equilibria import is_ambiguous
from .errors import PoseGenerationError
from .robot import ANGLE_NAMES, Robot, load_robot
from .statics import TensionSolver

#: the paper's rounded lengths (Section III) and its pose and tensions as printed
PAPER_LENGTHS = (2.3523, 3.4806, 2.9890, 1.6611)
PAPER_POSE = (0.5, 1.0, 1.5, -0.3489, 0.9071, 0.1279)
PAPER_TENSIONS = (1.3337, 0.3700, 0.5998, 2.0293)

#: most cases one call generates (a larger count would run for days)
MAX_CASES = 100_000
#: a kept case must balance to this wrench norm and be this far from degenerate
BALANCE_TOLERANCE = 1e-12
MIN_STABILITY_EIGENVALUE = 1e-6
MAX_CONDITION = 1e8


@dataclass(frozen=True)
class Case:
    """One DK test case: given lengths and the ground truth.

    Parameters
    ----------
    case_id
        Its name, unique within a suite.
    lengths
        The given cable lengths, shape (n,), m.
    truth
        The true unknowns z = [X, Y, Z, theta, phi, psi, f_1..f_n] (sagging: [..., H_1..H_n, V_1..V_n]).
    ambiguous
        None: not checked; True when the lengths admit more than one stable, feasible,
        in-bounds equilibrium, so a DK answer other than the truth may be valid
        (:func:`problem.equilibria.is_ambiguous`; ``generate_poses(..., mark_ambiguous=True)``).
    """

    case_id: str
    lengths: np.ndarray
    truth: np.ndarray
    ambiguous: bool | None = None


def _refine(residual, jacobian, start: np.ndarray, lower=-np.inf, upper=np.inf) -> np.ndarray:
    """Polish a root with a bounded trust-region solve at the tightest tolerances."""
    method = "trf" if np.isfinite(lower).any() else "lm"
    fit = least_squares(
        residual, start, jac=jacobian, bounds=(lower, upper), method=method,
        xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200,
    )
    return fit.x


def paper_case(robot: Robot | None = None) -> Case:
    """The paper's case: its rounded lengths, and as truth the exact equilibrium for them.

    The equilibrium is solved from the paper's printed pose and tensions (docs/model.md gives
    the numbers and why the printed values are not used as they are).

    Parameters
    ----------
    robot
        The paper's robot (loaded when None).

    Returns
    -------
    Case
        ``case_id`` "paper", the printed lengths and the exact equilibrium.
    """
    robot = robot or load_robot("paper")
    lengths = np.array(PAPER_LENGTHS)
    start = np.array(PAPER_POSE + PAPER_TENSIONS)
    truth = _refine(
        lambda z: model.residual_at(robot, z, lengths), lambda z: model.jacobian_at(robot, z), start
    )
    return Case("paper", lengths, truth)


def _solved_indices(n_cables: int) -> tuple[list[int], list[int]]:
    """Indices into z of the sampled pose coordinates and of the solved unknowns."""
    n_free = 6 - n_cables
    sampled = [0, 1, 2] + list(range(3 + n_free, 6))
    solved = list(range(3, 3 + n_free)) + list(range(6, 6 + n_cables))
    return sampled, solved


def equilibrium_at(robot: Robot, z: np.ndarray, solved: list[int]) -> np.ndarray:
    """Solve the 6 balance equations for some unknowns, the others held fixed.

    Parameters
    ----------
    robot
        The robot.
    z
        Start point, shape (6 + n,): the fixed unknowns' values and the solved ones' start.
    solved
        Indices into z of the 6 unknowns to solve for.

    Returns
    -------
    numpy.ndarray
        z with the ``solved`` entries replaced by the polished root of the balance.
    """
    n = robot.n_cables

    def wrench(v: np.ndarray) -> np.ndarray:
        trial = z.copy()
        trial[solved] = v
        return model.residual_at(robot, trial, np.zeros(n))[n:]

    def wrench_jac(v: np.ndarray) -> np.ndarray:
        trial = z.copy()
        trial[solved] = v
        return model.jacobian_at(robot, trial)[n:, solved]

    out = z.copy()
    out[solved] = _refine(wrench, wrench_jac, z[solved])
    return out


def _acceptable(robot: Robot, z: np.ndarray, statics: TensionSolver, margin: float) -> bool:
    n = robot.n_cables
    if not np.all(np.isfinite(z)):
        return False
    if np.linalg.norm(model.residuals(robot, z, np.zeros(n))[n:]) > BALANCE_TOLERANCE:
        return False
    lo, hi = robot.bounds.lower, robot.bounds.upper
    span = robot.tension_max - robot.tension_min
    if np.any(z[3:6] <= lo[3:6]) or np.any(z[3:6] >= hi[3:6]):
        return False
    if np.any(z[6:] < robot.tension_min + margin * span) or np.any(z[6:] > robot.tension_max - margin * span):
        return False
    stab = scoring.stability(robot, z)
    if not stab.stable or stab.min_eigenvalue < MIN_STABILITY_EIGENVALUE:
        return False
    if np.linalg.cond(model.jacobians(robot, z)) > MAX_CONDITION:
        return False
    certificate = statics.solve(z[:6])
    return certificate.certified and np.allclose(certificate.tensions, z[6:], atol=1e-5 * max(1.0, span))


def _acceptable_sagging(robot: Robot, z: np.ndarray, lengths: np.ndarray, margin: float) -> bool:
    """:func:`_acceptable` for sagging cables: the whole residual (spans and balance) vanishes, the
    angles lie inside their bounds, each cable's tension at the attachment and its horizontal force H
    keep ``margin`` of the tension range clear of both limits, and the equilibrium is stable and
    well-conditioned (the cvxpy statics of straight cables does not apply)."""
    if not (np.all(np.isfinite(z)) and np.all(np.isfinite(lengths)) and np.all(lengths > 0)):
        return False
    if np.linalg.norm(model.residual_at(robot, z, lengths)) > BALANCE_TOLERANCE * max(1.0, robot.weight):
        return False
    lo, hi = robot.bounds.lower, robot.bounds.upper
    if np.any(z[3:6] <= lo[3:6]) or np.any(z[3:6] >= hi[3:6]) or not robot.bounds.contains(z, 0.0):
        return False
    span = robot.tension_max - robot.tension_min
    pulls = np.concatenate([model.attachment_tensions(robot, z, lengths), z[6 : 6 + robot.n_cables]])
    if np.any(pulls < robot.tension_min + margin * span) or np.any(pulls > robot.tension_max - margin * span):
        return False
    stab = scoring.stability(robot, z, lengths=lengths)
    if not stab.stable or stab.min_eigenvalue < MIN_STABILITY_EIGENVALUE:
        return False
    return bool(np.linalg.cond(model.jacobian_at(robot, z, lengths)) <= MAX_CONDITION)


def _sagging_case(robot: Robot, twin: Robot, start: np.ndarray, solved: list[int],
                  margin: float) -> tuple[np.ndarray, np.ndarray] | None:
    """A sagging equilibrium with the sampled coordinates of ``start`` (shape (6 + n,), straight
    cables' layout) and its unstrained lengths, or None: the straight cables' equilibrium of the
    ideal ``twin`` starts the whole solve (:func:`problem.sagging.equilibrium_at`)."""
    straight = equilibrium_at(twin, start, solved)
    pose = np.concatenate([straight[:6], np.zeros(2 * robot.n_cables)])
    try:
        with np.errstate(all="ignore"):
            z, lengths = sagging.equilibrium_at(robot, pose, [k for k in solved if k < 6], straight[6:])
    except ValueError:  # a start whose residual is not finite (a straight tension far from the box)
        return None
    return (lengths, z) if _acceptable_sagging(robot, z, lengths, margin) else None


def _case_at(robot: Robot, twin: Robot | None, start: np.ndarray, solved: list[int], statics: TensionSolver | None,
             margin: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The given lengths and the equilibrium solved from ``start``, or None when it is not kept."""
    if twin is not None:
        return _sagging_case(robot, twin, start, solved, margin)
    candidate = equilibrium_at(robot, start, solved)
    if not _acceptable(robot, candidate, statics, margin):
        return None
    return model.given_lengths(robot, candidate), candidate  # elastic: the unstrained lengths


def check_count_and_seed(count: int, seed: int) -> None:
    """Refuse a case count outside [0, MAX_CASES] or a seed that is not a non-negative integer.

    Parameters
    ----------
    count
        Number of cases asked for.
    seed
        Seed of the random generator.

    Raises
    ------
    PoseGenerationError
        Naming the bad argument.
    """
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or not 0 <= count <= MAX_CASES:
        raise PoseGenerationError(f"count must be an integer from 0 to {MAX_CASES}, got {count!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise PoseGenerationError(f"seed must be a non-negative integer, got {seed!r}")


def check_tension_margin(tension_margin: float) -> float:
    """The margin as a float, refusing anything outside [0, 0.5) (NaN included).

    Parameters
    ----------
    tension_margin
        Fraction of the tension range to keep clear of both limits.

    Returns
    -------
    float
        The same margin.

    Raises
    ------
    PoseGenerationError
        The margin is not a number in [0, 0.5).
    """
    if isinstance(tension_margin, bool) or not isinstance(tension_margin, (int, float, np.integer, np.floating)):
        raise PoseGenerationError(f"tension_margin must be a number in [0, 0.5), got {tension_margin!r}")
    if not 0 <= tension_margin < 0.5:
        raise PoseGenerationError(f"tension_margin must be in [0, 0.5), got {tension_margin!r}")
    return float(tension_margin)


def generate_poses(
    robot: Robot,
    count: int,
    seed: int,
    tension_margin: float = 0.01,
    starts_per_pose: int = 2,
    max_attempts: int | None = None,
    mark_ambiguous: bool = False,
) -> list[Case]:
    """Random feasible, stable, non-degenerate equilibria (see the module docstring).

    The same arguments always give the same cases.

    Parameters
    ----------
    robot
        The robot.
    count
        Number of cases, 0 to MAX_CASES.
    seed
        Seed of the random generator (a non-negative integer).
    tension_margin
        Fraction of the tension range kept clear of both limits, in [0, 0.5).
    starts_per_pose
        Starts tried for the solved unknowns of each sampled pose (the first one the level,
        evenly loaded platform).
    max_attempts
        Sampled poses tried before giving up (default 200 per case).
    mark_ambiguous
        Fill each case's ``ambiguous`` flag from all its equilibria (about a second per case;
        robots the oracle supports only, see problem.equilibria).

    Returns
    -------
    list of Case
        ``count`` cases, ids ``<robot>-s<seed>-<index>``.

    Raises
    ------
    PoseGenerationError
        A bad argument, or fewer than ``count`` poses found in ``max_attempts``.
    """
    check_count_and_seed(count, seed)
    check_tension_margin(tension_margin)
    rng = np.random.default_rng(seed)
    n = robot.n_cables
    sampled, solved = _solved_indices(n)
    # sagging cables start from straight ones: the ideal twin's equilibria (problem.sagging)
    twin = sagging.ideal_twin(robot) if robot.cables.sagging else None
    statics = None if twin is not None else TensionSolver(robot)
    max_attempts = max_attempts if max_attempts is not None else 200 * max(count, 1)
    lo, hi = robot.bounds.lower, robot.bounds.upper
    level = np.concatenate([np.zeros(3), np.full(n, robot.weight / n)])
    cases: list[Case] = []
    for _ in range(max_attempts):
        if len(cases) == count:
            break
        z = np.zeros(6 + n)
        z[:3] = rng.uniform(robot.sampling_position_min, robot.sampling_position_max)
        for k in sampled[3:]:
            z[k] = rng.uniform(*robot.sampling_angles[ANGLE_NAMES[k - 3]])
        for attempt in range(starts_per_pose):
            start = z.copy()
            start[solved] = level[[i - 3 for i in solved]]
            if attempt:
                start[solved] = rng.uniform(lo[solved], hi[solved])
            found = _case_at(robot, twin, start, solved, statics, tension_margin)
            if found is not None:
                cases.append(Case(f"{robot.name}-s{seed}-{len(cases):04d}", *found))
                break
    if len(cases) < count:
        raise PoseGenerationError(
            f"found only {len(cases)} of {count} feasible poses for robot '{robot.name}' in {max_attempts} "
            "attempts; widen the robot's [sampling] box or the tension limits"
        )
    return mark_ambiguity(robot, cases) if mark_ambiguous else cases


def mark_ambiguity(robot: Robot, cases: list[Case]) -> list[Case]:
    """The cases with their ``ambiguous`` flag set from all their equilibria.

    Parameters
    ----------
    robot
        Their robot (one the all-solutions oracle of problem.equilibria supports).
    cases
        The cases.

    Returns
    -------
    list of Case
        Copies with ``ambiguous`` filled in.
    """
    return [dataclasses.replace(case, ambiguous=is_ambiguous(robot, case.lengths)) for case in cases]
