"""Scenarios: families of test cases that stress a DK method in different ways.

Every scenario returns :class:`problem.poses.Case` objects whose truth is an exact equilibrium of
their lengths, built on the random generator of :mod:`problem.poses`; every random choice comes
from the scenario's seed (pools are drawn with seeds derived from it by ``numpy.random.SeedSequence``).

* ``random``: :func:`problem.poses.generate_poses` as it is.
* ``edge``: near the boundary of the static workspace, where a cable is about to go slack: the
  smallest tension is at most 5 % of the even share m g / n. Pools of random poses with no
  tension margin are drawn alternately from the robot's ``[sampling]`` box and from its whole
  position box (where some robots have all their edge poses), keeping the poses that qualify,
  until enough qualify or :data:`EDGE_CANDIDATES_PER_CASE` poses per case were drawn.
* ``ill-conditioned``: the condition number of the DK Jacobian (of the residual with respect to
  z, at the truth, in SI units) in the top decile of a pool of ten times as many random poses.
* ``ambiguous``: lengths with at least two stable, feasible, in-bounds equilibria (slack ones
  included) by the all-equilibria oracle (:mod:`problem.equilibria`), clearly distinct and
  clearly loaded (:func:`clearly_ambiguous`). Random poses of the whole
  bounds box give the lengths, each length scaled by a factor in [0.8, 1.2] (so the lengths need
  not come from any one pose); the truth is the equilibrium of lowest potential energy (its slack
  cables, if any, with tension 0). Robots the oracle does not cover, or without stored start
  roots (computing them takes minutes), are refused at once.

  Of the bundled robots only pallet4 has such lengths: about one candidate in eight (35 of 299
  candidates from seed 11, 9 of 60 from seed 5, about 0.15 s of the oracle each; five cases take
  about 3 s). Its pallet is hung by the corners of its deck and its centre of gravity is 0.2 m
  above them, so the platform can lean to one side or to another under the same lengths; a
  multi-start minimisation of the potential energy under the cable constraints (20 starts each)
  agrees: 22 of 148 candidates with two or more isolated, loaded minima in the bounds, and none
  of the same 148 once the centre of gravity is moved down into the deck plane. Its other
  scenarios still mostly have one equilibrium (the oracle flags 3 of 100 random poses of seed 7),
  but its edge and slack cases, near the edges of its workspace, more often have two.

  The other bundled robots (:data:`NO_AMBIGUOUS_CASES`) are refused at once: a seeded search
  (15 Dec 2026, about half an hour of CPU) asked the oracle about 3,900 candidate lengths:
  lengths of random equilibria of the whole box scaled by
  [0.8, 1.2] (paper 300, gantry3 150, camera4 120, hall6 50, lift5 260) or lengthened at random
  (gantry3 150); lengths drawn between the reach limits, with long (slack) cables (gantry3 150,
  camera4 120, lift5 60) or with two cables at the distances
  of a random point and the others as long as reachable (gantry3 150); inverse kinematics of
  poses of any yaw (gantry3 150); equilibria with two or three cables taut, any yaw, the other
  cables a little longer than needed (gantry3 350); poses within about a metre of an anchor,
  where the cables are as short as the platform is wide (paper 600, gantry3 600, hall6 170,
  camera4 120, lift5 260); perturbations of the paper robot's symmetric level poses (72) and random
  equilibria of its whole box (60). Besides the oracle: multi-start minimisation of the
  potential energy under the cable constraints (paper 300 length sets, gantry3 740, 12-30
  starts each), and the equilibrium followed forward and back along 240 paths of lengths
  (paper 140, gantry3 100), where a fold between two stable branches would show as hysteresis.
  Every candidate with two physical equilibria was of one kind: the platform hanging from one
  cable (or the paper lamina from one diagonal, its centre of gravity on it), a continuum of
  rotations about it listed twice, which :func:`clearly_ambiguous` rejects. Their platforms are
  small against the anchor spread (0.3-0.65 m against 3-8 m) and their centres of gravity lie
  in or below the attachments' plane, so their reachable poses behave nearly as a point mass
  does, whose reachable set (an intersection of balls) is convex with one lowest point.
* ``slack``: :func:`problem.slack.generate_slack_cases` (one slack cable per case).
Sagging robots (:mod:`problem.sagging`) have ``random``, ``edge`` (the smallest tension is the
attachment tension), ``ill-conditioned`` and ``noisy`` cases; ``slack`` and ``ambiguous`` are
refused in one line (:data:`NOT_SAGGING`).

* ``noisy``: a random case whose lengths get encoder noise, normal with sigma 0.1 mm or 1 mm
  (alternating); the truth is the equilibrium of the noisy lengths reached from the noise-free pose
  (the one nearest to it), and the case keeps the noise-free truth as ``nominal``, so the error of
  an answer against it (the sensitivity of the pose to the noise) can be reported.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from . import model, scoring
from .dk import validate_lengths
from .energy import potential_energy
from .equilibria import Equilibrium, EquilibriumSet, all_equilibria
from .equilibria.polynomial import check_supported
from .equilibria.startdata import cable_subsets, has_start_system
from .errors import CdprError, PoseGenerationError
from .poses import Case, generate_poses
from .robot import Robot, bundled_robot_names, load_robot
from .slack import generate_slack_cases

#: scenario names, in the order ``cdpr-bench poses --scenario`` lists them
SCENARIOS = ("random", "edge", "ill-conditioned", "ambiguous", "slack", "noisy")
#: an edge case's smallest tension is at most this fraction of m g / n
EDGE_TENSION_FRACTION = 0.05
#: ill-conditioned cases are the worst-conditioned of a pool this many times their count (its top
#: decile for 10)
POOL_FACTOR = 10
#: encoder noise of the noisy scenario, standard deviations in m (cases alternate between them)
NOISE_SIGMAS = (1e-4, 1e-3)
#: the ambiguous scenario scales each length of a random pose by a factor in this range
AMBIGUOUS_LENGTH_SCALE = (0.8, 1.2)
#: candidates the ambiguous scenario tries per requested case before giving up (about a second
#: of the oracle each)
AMBIGUOUS_CANDIDATES_PER_CASE = 100
#: bundled robots for which the seeded search of the module docstring found no ambiguous lengths
NO_AMBIGUOUS_CASES = ("paper", "gantry3", "hall6", "camera4", "lift5")
#: pools of the edge scenario are this many times the count
EDGE_BATCH_FACTOR = 4
#: random poses the edge scenario draws per requested case before giving up. The rarest edge
#: poses among the bundled robots are gantry3's (none of 200 in its sampling box, 11 of 200 in
#: its whole box, so about 1 in 36 drawn alternately) and pallet4's (2 of 100 and 3 of 100):
#: about 1 pose in 40 qualifies, so 500 per case miss a lone case with probability (39/40)^500,
#: about 3e-6. The former budget, ten pools (40 per case), refused 4 of the seeds 0-9 at count 2
#: for gantry3 and 2 for pallet4; 20 pools (160 poses) were the most any of them needed.
EDGE_CANDIDATES_PER_CASE = 500
#: the noisy scenario draws at most this many pools
POOL_ROUNDS = 10
#: a noisy truth must solve its lengths to this residual (m and N)
NOISY_RESIDUAL = 1e-10
#: the scenarios a sagging robot has no cases of, and why
NOT_SAGGING = {
    "slack": "a sagging cable never goes slack: it hangs with H > 0 and still pulls",
    "ambiguous": "its search needs a certified oracle, and a sagging robot's equilibria are followed by "
                 "continuation, never certified (problem/equilibria/sagging.py)",
}


@dataclass(frozen=True)
class NoisyCase(Case):
    """A case with noisy lengths: ``nominal`` is the noise-free truth z, ``sigma`` the noise (m)."""

    nominal: np.ndarray | None = None
    sigma: float = 0.0

    @property
    def extra_columns(self) -> dict[str, float]:
        """Columns a case file carries beyond the standard ones: the noise-free pose and sigma."""
        assert self.nominal is not None, "a noisy case has its noise-free truth"
        names = ("x", "y", "z", "theta", "phi", "psi")
        pose = {f"nominal_{k}": float(v) for k, v in zip(names, self.nominal[:6], strict=True)}
        return {**pose, "noise_sigma": self.sigma}


def subseed(seed: int, *keys: int) -> int:
    """A seed for a sub-task of a scenario, derived from ``seed`` and ``keys`` only."""
    return int(np.random.SeedSequence([seed, *keys]).generate_state(1)[0])


def whole_box(robot: Robot) -> Robot:
    """The robot with its random poses drawn from the whole position box (angles as before)."""
    return dataclasses.replace(
        robot, sampling_position_min=robot.bounds.lower[:3].copy(), sampling_position_max=robot.bounds.upper[:3].copy()
    )


def dk_condition(robot: Robot, z: np.ndarray, lengths: np.ndarray | None = None) -> float:
    """Condition number of the DK Jacobian d r / d z at ``z`` (SI units; a sagging robot's
    depends on the given ``lengths``)."""
    return float(np.linalg.cond(model.jacobian_at(robot, z, lengths)))


def smallest_tension_share(robot: Robot, z: np.ndarray, lengths: np.ndarray | None = None) -> float:
    """The smallest tension of ``z`` as a fraction of the even share m g / n: a sagging cable's at
    the attachment, which needs the given ``lengths``."""
    tensions = model.attachment_tensions(robot, z, lengths) if robot.cables.sagging else z[6:]
    return float(np.min(tensions) / (robot.weight / robot.n_cables))


def _renamed(cases: list[Case], robot: Robot, tag: str, seed: int) -> list[Case]:
    return [dataclasses.replace(c, case_id=f"{robot.name}-{tag}-s{seed}-{k:04d}") for k, c in enumerate(cases)]


def edge_cases(robot: Robot, count: int, seed: int) -> list[Case]:
    """``count`` cases whose smallest tension is at most EDGE_TENSION_FRACTION of m g / n.

    Pool k (of EDGE_BATCH_FACTOR * ``count`` poses, seed ``subseed(seed, k)``) is drawn until
    enough cases qualify or EDGE_CANDIDATES_PER_CASE * ``count`` poses were drawn; the cases
    are the first that qualify, so a larger budget never changes the cases of a seed that a
    smaller one found.
    """
    boxes, found, drawn, round_ = (robot, whole_box(robot)), [], 0, 0
    while len(found) < count and drawn < EDGE_CANDIDATES_PER_CASE * count:
        pool = generate_poses(boxes[round_ % 2], EDGE_BATCH_FACTOR * count, subseed(seed, round_), tension_margin=0.0)
        found += [c for c in pool if smallest_tension_share(robot, c.truth, c.lengths) <= EDGE_TENSION_FRACTION]
        drawn, round_ = drawn + len(pool), round_ + 1
    if len(found) < count:
        raise PoseGenerationError(
            f"found only {len(found)} of {count} edge cases of robot '{robot.name}' in {drawn} random poses: "
            f"its poses seldom have a tension below {EDGE_TENSION_FRACTION:g} of m g / n"
        )
    return _renamed(found[:count], robot, "edge", seed)


def ill_conditioned_cases(robot: Robot, count: int, seed: int, tension_margin: float = 0.01) -> list[Case]:
    """The ``count`` worst-conditioned of POOL_FACTOR * ``count`` random cases (the top decile)."""
    pool = generate_poses(robot, POOL_FACTOR * count, seed, tension_margin=tension_margin)
    conditions = np.array([dk_condition(robot, c.truth, c.lengths) for c in pool])
    worst = np.argsort(-conditions, kind="stable")[:count]
    return _renamed([pool[i] for i in sorted(worst)], robot, "illcond", seed)


def _candidate_lengths(robot: Robot, rng: np.random.Generator) -> np.ndarray | None:
    """Lengths of a random pose of the bounds box, each scaled at random; None if unreachable."""
    lo, hi = robot.bounds.lower[:6], robot.bounds.upper[:6]
    scale = rng.uniform(*AMBIGUOUS_LENGTH_SCALE, robot.n_cables)
    lengths = model.inverse_kinematics(robot, rng.uniform(lo, hi)) * scale
    try:
        return validate_lengths(robot, lengths)
    except CdprError:
        return None


def clearly_ambiguous(robot: Robot, found: EquilibriumSet) -> list[Equilibrium]:
    """The physical equilibria of ``found`` if they make the lengths clearly ambiguous, else []:
    at least two of them, the lengths not degenerate, every taut cable carrying at least
    EDGE_TENSION_FRACTION of m g / n (no slack cable counted as taut), and no two with the same
    position and tensions (two rotations of one hanging pose with a neutral rotation between them,
    e.g. a lamina hanging from one diagonal: a continuum of equilibria, not isolated ones)."""
    physical = found.physical
    floor = EDGE_TENSION_FRACTION * robot.weight / robot.n_cables
    loaded = all(f >= floor for e in physical for f, taut in zip(e.tensions, e.taut, strict=True) if taut)
    twins = any(
        np.allclose(a.z[:3], b.z[:3], atol=1e-6) and np.allclose(a.tensions, b.tensions, atol=1e-6 * robot.weight)
        for i, a in enumerate(physical)
        for b in physical[i + 1 :]
    )
    return physical if len(physical) >= 2 and loaded and not twins and not found.degenerate else []


def _is_bundled(robot: Robot, names: tuple[str, ...]) -> bool:
    """``robot`` is one of the bundled robots ``names``, unchanged (same geometry, weight and bounds)."""
    if robot.name not in names or robot.name not in bundled_robot_names():
        return False
    bundled = load_robot(robot.name)
    pairs = [(robot.anchors, bundled.anchors), (robot.attachments, bundled.attachments),
             (robot.center_of_gravity, bundled.center_of_gravity), (robot.weight, bundled.weight),
             (robot.bounds.lower, bundled.bounds.lower), (robot.bounds.upper, bundled.bounds.upper)]
    return all(np.array_equal(a, b) for a, b in pairs)


def _check_ambiguous_search(robot: Robot) -> None:
    """Refuse at once a robot whose search is known to find nothing or cannot run quickly."""
    if _is_bundled(robot, NO_AMBIGUOUS_CASES):
        raise PoseGenerationError(
            f"robot '{robot.name}' has no ambiguous cases: a seeded search of about 3900 candidate lengths found "
            "no two distinct, loaded, stable, feasible, in-bounds equilibria (see problem/scenarios.py)"
        )
    check_supported(robot)
    if not all(has_start_system(robot, cables) for cables in cable_subsets(robot)):
        raise PoseGenerationError(
            f"robot '{robot.name}' has no stored start roots for the all-equilibria oracle; compute them first "
            "with: python3 -m problem.equilibria.regenerate ROBOT.toml"
        )


def ambiguous_cases(
    robot: Robot, count: int, seed: int, candidates_per_case: int = AMBIGUOUS_CANDIDATES_PER_CASE
) -> list[Case]:
    """``count`` cases with two or more physical equilibria (see the module docstring); the oracle
    takes about a second per candidate. A bundled robot of :data:`NO_AMBIGUOUS_CASES`, and a robot
    without stored start roots, are refused at once (PoseGenerationError, one line)."""
    _check_ambiguous_search(robot)
    rng = np.random.default_rng(seed)
    cases: list[Case] = []
    for _ in range(candidates_per_case * count):
        if len(cases) == count:
            break
        lengths = _candidate_lengths(robot, rng)
        if lengths is None:
            continue
        valid = clearly_ambiguous(robot, all_equilibria(robot, lengths))
        if len(valid) < 2:
            continue
        truth = min(valid, key=lambda e: potential_energy(robot, e.z)).z
        cases.append(Case(f"{robot.name}-ambiguous-s{seed}-{len(cases):04d}", lengths, truth, ambiguous=True))
    if len(cases) < count:
        raise PoseGenerationError(
            f"found only {len(cases)} of {count} ambiguous cases of robot '{robot.name}' in "
            f"{candidates_per_case * count} candidate lengths: for this robot, lengths with two isolated, "
            "loaded, stable, feasible, in-bounds equilibria are rare or absent"
        )
    return cases


def equilibrium_near(robot: Robot, lengths: np.ndarray, start: np.ndarray) -> np.ndarray:
    """The equilibrium of ``lengths`` that Levenberg-Marquardt reaches from ``start`` (the root
    nearest a start close to it)."""
    fit = least_squares(
        lambda z: model.residual_at(robot, z, lengths),
        start,
        jac=lambda z: model.jacobian_at(robot, z, lengths),
        method="lm",
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
    )
    return fit.x


def _noisy(robot: Robot, case: Case, sigma: float, rng: np.random.Generator) -> NoisyCase | None:
    """``case`` with noisy lengths and the equilibrium nearest its truth; None when that one is
    not a stable, feasible, in-bounds equilibrium (the noise pushed the case over an edge)."""
    lengths = case.lengths + rng.normal(0.0, sigma, robot.n_cables)
    truth = equilibrium_near(robot, lengths, case.truth)
    residual = float(np.max(np.abs(model.residual_at(robot, truth, lengths))))
    # a sagging cable's energy needs the given lengths (the others' verdicts stay as they were generated)
    stable = scoring.stability(robot, truth, lengths=lengths if robot.cables.sagging else None).stable
    if residual > NOISY_RESIDUAL or not robot.bounds.contains(truth) or not stable:
        return None
    return NoisyCase(case.case_id, lengths, truth, nominal=case.truth, sigma=sigma)


def noisy_cases(
    robot: Robot, count: int, seed: int, sigmas: tuple[float, ...] = NOISE_SIGMAS, tension_margin: float = 0.01
) -> list[NoisyCase]:
    """``count`` random cases with encoder noise, case k with ``sigmas[k % len(sigmas)]``."""
    rng = np.random.default_rng(subseed(seed, 1))
    cases: list[NoisyCase] = []
    for round_ in range(POOL_ROUNDS):
        if len(cases) == count:
            break
        for base in generate_poses(robot, count - len(cases), subseed(seed, 0, round_), tension_margin=tension_margin):
            sigma = sigmas[len(cases) % len(sigmas)]
            noisy = _noisy(robot, base, sigma, rng)
            if noisy is not None:
                tag = f"noisy{round(sigma * 1e6)}um"
                cases.append(dataclasses.replace(noisy, case_id=f"{robot.name}-{tag}-s{seed}-{len(cases):04d}"))
    if len(cases) < count:
        raise PoseGenerationError(f"found only {len(cases)} of {count} noisy cases of robot '{robot.name}'")
    return cases


def generate_scenario(robot: Robot, scenario: str, count: int, seed: int, tension_margin: float = 0.01) -> list[Case]:
    """``count`` cases of ``scenario`` (one of :data:`SCENARIOS`) for ``robot`` from ``seed``."""
    makers: dict[str, Callable[[], list]] = {
        "random": lambda: generate_poses(robot, count, seed, tension_margin=tension_margin),
        "edge": lambda: edge_cases(robot, count, seed),
        "ill-conditioned": lambda: ill_conditioned_cases(robot, count, seed, tension_margin),
        "ambiguous": lambda: ambiguous_cases(robot, count, seed),
        "slack": lambda: generate_slack_cases(robot, count, seed),
        "noisy": lambda: noisy_cases(robot, count, seed, tension_margin=tension_margin),
    }
    if scenario not in makers:
        raise PoseGenerationError(f"unknown scenario '{scenario}'; scenarios: {', '.join(SCENARIOS)}")
    if robot.cables.sagging and scenario in NOT_SAGGING:
        raise PoseGenerationError(f"scenario '{scenario}': robot '{robot.name}' has sagging cables: "
                                  f"{NOT_SAGGING[scenario]}")
    for name, value in (("count", count), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise PoseGenerationError(f"{name} must be a non-negative integer, got {value!r}")
    return makers[scenario]()
