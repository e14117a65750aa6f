"""Where start systems come from: package data for the bundled robots, a cache for the others.

A start system depends only on the geometry of its taut cables (anchors, attachments) and the
centre of gravity (the weight scales out of the equations), so it is filed under a fingerprint
of those numbers. Lookup order: ``problem/equilibria/data/*.npz`` (shipped), then the cache
directory (``$CDPR_BENCH_CACHE`` or ``~/.cache/cdpr-bench``, sub-folder ``equilibria``; each
file with its SHA-256 beside it, folder mode 0700, see :mod:`problem.cache`), and failing both
a fresh computation (seeded, so reproducible) whose result is cached: a deformation from the
shipped start system that suits it best (:func:`deformed_start_system`), then monodromy from
what that found, then msolve's parametrisation for what is still missing. The linear trace
test (:func:`problem.equilibria.monodromy.trace_test`) decides when a start system is
complete, backed by msolve's root count (:func:`expected_root_count`, seconds) where it has to
leave escaping coordinates out.

Regenerate the shipped data with ``python3 -m problem.equilibria.regenerate paper gantry3``.
"""

from __future__ import annotations

import hashlib
import io
import itertools
import sys
from dataclasses import replace
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .. import model
from ..cache import cache_root, read_verified, write_verified
from ..robot import Robot, bundled_robot_names, load_robot
from .deformation import deform
from .monodromy import (
    StartSystem,
    certified,
    dehomogenise,
    homogenise,
    merge_roots,
    nonsingular_roots,
    solve_by_monodromy,
)
from .msolve import MsolveError, complex_solutions, msolve_binary, root_count
from .polynomial import QuadraticSystem, is_spatial, quadratic_system
from .tracker import track
from .units import nondimensional

#: seed of every monodromy run, so that regenerated data are the same
MONODROMY_SEED = 20260613
#: seconds msolve may take to complete a start system of a robot file on first use (a 2-cable
#: subset takes seconds, a 4-cable one of a spatial robot far longer than the minutes allowed)
USER_MSOLVE_TIMEOUT = 20.0
#: at most this many slack cables are considered (equilibria with 1 or 2 slack cables)
MAX_SLACK = 2
#: random paths of geometry a deformation tries, merging their roots, before monodromy takes over
DEFORMATION_ARCS = 6
#: how far (relative to each part's size) the complex control point of a deformation's path is
#: drawn from the midpoint of the source's and the target's geometry
GEOMETRY_DETOUR = 0.3


def fingerprint(robot: Robot, cables: tuple[int, ...]) -> str:
    """A short hash of the numbers the start system of ``cables`` depends on (and of the spatial
    layout of the unknowns, which the robot's other attachments decide)."""
    idx = list(cables)
    layout = [1.0] if is_spatial(robot) else []
    numbers = np.concatenate([robot.anchors[idx].ravel(), robot.attachments[idx].ravel(),
                              robot.center_of_gravity, layout])
    return hashlib.sha256(np.round(numbers, 12).tobytes()).hexdigest()[:20]


def cable_subsets(robot: Robot, max_slack: int = MAX_SLACK) -> list[tuple[int, ...]]:
    """All taut-cable subsets: every cable first, then 1 .. max_slack slack cables (at least 2 taut)."""
    n = robot.n_cables
    return [c for slack in range(min(max_slack, n - 2) + 1) for c in itertools.combinations(range(n), n - slack)]


def cache_dir() -> Path:
    """The cache folder for start systems of robots not shipped with the package."""
    return cache_root() / "equilibria"


def expected_root_count(robot: Robot, cables: tuple[int, ...], rng: np.random.Generator) -> int | None:
    """msolve's exact number of complex roots (:func:`problem.equilibria.msolve.root_count`,
    seconds) at the lengths of a random pose (rounded to 3 decimals, so generic), or None
    without msolve or for a positive-dimensional system."""
    if msolve_binary() is None:
        return None
    try:
        return root_count(quadratic_system(robot, cables), _random_lengths(robot, rng), timeout=600.0)
    except MsolveError:
        return None


def _random_lengths(robot: Robot, rng: np.random.Generator) -> np.ndarray:
    """Lengths of a random pose in the sampling box, rounded to 3 decimals (generic, exact for msolve)."""
    low, high = robot.sampling_position_min, robot.sampling_position_max
    pose = np.concatenate([rng.uniform(low, high), rng.uniform(-0.3, 0.3, size=3)])
    return np.round(model.inverse_kinematics(robot, pose), 3)


def fill_from_msolve(robot: Robot, start: StartSystem, rng: np.random.Generator, attempts: int = 3,
                     timeout: float = 1200.0) -> StartSystem:
    """Monodromy can stall a few roots short (roots far out, reached by few loops). At random
    real lengths the known roots are tracked there, msolve's rational parametrisation gives the
    others (:func:`problem.equilibria.msolve.complex_solutions`), and they are tracked back to
    the start parameter, until the trace test passes: msolve supplies candidates, the trace
    test decides. Returns ``start`` unchanged without msolve or when msolve takes longer than
    ``timeout`` seconds."""
    system = start.system
    for _ in range(attempts):
        if start.trace_passed or msolve_binary() is None:
            break
        lengths = _random_lengths(robot, rng)
        target = lengths**2
        ends = track(system, homogenise(start.solutions), start.parameters, target)
        known = merge_roots(np.zeros((0, system.n_unknowns), complex), dehomogenise(ends.points[ends.success]))
        try:
            new = complex_solutions(system, lengths, known, timeout=timeout)
        except MsolveError:
            break
        back = track(system, homogenise(new), target, start.parameters)
        roots = merge_roots(start.solutions, dehomogenise(back.points[back.success]))
        start = certified(replace(start, solutions=roots), rng)
    return start


def _with_geometry(robot: Robot, cables: tuple[int, ...], anchors: np.ndarray, attachments: np.ndarray,
                   center_of_gravity: np.ndarray) -> Robot:
    """``robot`` with the anchors and attachments of ``cables`` and its centre of gravity replaced."""
    idx = list(cables)
    new_anchors = robot.anchors.astype(np.result_type(robot.anchors, anchors))  # complex on a deformation's path
    new_attachments = robot.attachments.astype(np.result_type(robot.attachments, attachments))
    new_anchors[idx], new_attachments[idx] = anchors, attachments
    return replace(robot, anchors=new_anchors, attachments=new_attachments,
                   center_of_gravity=np.array(center_of_gravity))


def deformation_source(robot: Robot, cables: tuple[int, ...]) -> tuple[Robot, StartSystem] | None:
    """The certified shipped start system with as many taut cables as ``cables`` and the same
    layout of unknowns that has the most roots (a generic member of the family, see
    :mod:`problem.equilibria.deformation`), put on ``robot``'s cables: the robot with that
    geometry on ``cables``, and its start system; None when there is none."""
    best: tuple[Robot, StartSystem] | None = None
    own = fingerprint(robot, cables)
    for name in bundled_robot_names():
        other = load_robot(name)
        for source_cables in cable_subsets(other):
            if len(source_cables) != len(cables):
                continue
            idx = list(source_cables)
            placed = _with_geometry(robot, cables, other.anchors[idx], other.attachments[idx], other.center_of_gravity)
            fp = fingerprint(placed, cables)
            if fp == own or fp not in _shipped() or is_spatial(placed) != is_spatial(robot):
                continue
            start = arrays_to_start(placed, cables, _shipped()[fp])
            better = best is None or len(start.solutions) > len(best[1].solutions)
            if better and start.trace_passed and not start.degenerate:
                best = (placed, start)
    return best


def deformed_start_system(robot: Robot, cables: tuple[int, ...], rng: np.random.Generator,
                          known: StartSystem | None = None, expected: int | None = None) -> StartSystem | None:
    """The start system of ``cables`` carried from :func:`deformation_source` (see
    :mod:`problem.equilibria.deformation`) along random paths of geometry, their roots merged
    (a path that fails on one ends well on another) until there are ``expected`` of them
    (default: the source's number) or DEFORMATION_ARCS paths were tried, certified; with
    ``known``, the source's roots are first moved to the known parameters and the result merged
    with the known roots. None when no source exists."""
    found = deformation_source(robot, cables)
    if found is None:
        return None
    placed, source = found
    if known is not None:
        ends = track(source.system, homogenise(source.solutions), source.parameters, known.parameters)
        source = StartSystem(source.system, known.parameters,
                             nonsingular_roots(source.system, ends.points, ends.success, known.parameters))
    idx = list(cables)
    ends_of_path = [(placed.anchors[idx], robot.anchors[idx]), (placed.attachments[idx], robot.attachments[idx]),
                    (placed.center_of_gravity, robot.center_of_gravity)]
    system = quadratic_system(robot, cables)
    roots = np.zeros((0, system.n_unknowns), complex)
    for _ in range(DEFORMATION_ARCS):
        # a quadratic Bezier curve of geometries through a random complex control point, so the
        # path misses the real geometries where roots collide or run off to infinity
        controls = [(a + b) / 2 + GEOMETRY_DETOUR * _spread(a, b) * _complex_normal(rng, a.shape)
                    for a, b in ends_of_path]
        if not is_spatial(robot):
            controls[1][:, 2] = 0.0  # coplanar attachments stay coplanar

        def system_at(sigma: float, controls=controls) -> QuadraticSystem:
            anchors, attachments, cog = ((1 - sigma) ** 2 * a + 2 * sigma * (1 - sigma) * c + sigma**2 * b
                                         for (a, b), c in zip(ends_of_path, controls, strict=True))
            return quadratic_system(_with_geometry(robot, cables, anchors, attachments, cog), cables)

        roots = merge_roots(roots, deform(source, system, system_at).solutions)
        if len(roots) >= (len(source.solutions) if expected is None else expected):
            break
    if known is None:
        return certified(StartSystem(system, source.parameters, roots), rng)
    return certified(replace(known, solutions=merge_roots(known.solutions, roots)), rng)


def _complex_normal(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return rng.normal(size=shape) + 1j * rng.normal(size=shape)


def _spread(a: np.ndarray, b: np.ndarray) -> float:
    """The size of a geometry's part: its largest coordinate at either end of the path (at least 0.1 m)."""
    return max(0.1, float(np.max(np.abs(a))), float(np.max(np.abs(b))))


def compute_start_system(robot: Robot, cables: tuple[int, ...], use_msolve: bool = True,
                         fill_timeout: float = 1200.0) -> tuple[StartSystem, int | None]:
    """Monodromy for ``cables`` until the trace test passes, completed from msolve's
    parametrisation (for at most ``fill_timeout`` seconds) if it stalled short, and msolve's
    root count (for the record, to say when to run the test and to back a trace test that had
    to leave escaping coordinates out); ``use_msolve=False`` leaves monodromy and the trace
    test alone."""
    rng = np.random.default_rng(MONODROMY_SEED)
    expected = expected_root_count(robot, cables, rng) if use_msolve else None
    count = -1 if expected is None else expected
    start = deformed_start_system(robot, cables, rng, expected=expected)
    if start is not None and len(start.solutions):
        start = replace(start, verified_count=count)
    else:
        start = None  # no source, or no isolated root reached (a degenerate subset: monodromy says so)
    if start is None or not start.trace_passed:
        start = solve_by_monodromy(quadratic_system(robot, cables), rng, expected=expected, known=start)
    if use_msolve and not (start.degenerate or start.trace_passed):
        start = fill_from_msolve(robot, start, rng, timeout=fill_timeout)
    return start, expected


def degenerate_reason(robot: Robot, cables: tuple[int, ...]) -> str:
    """Why the start system of ``cables`` has no isolated roots (see
    :attr:`problem.equilibria.monodromy.StartSystem.degenerate`), in words."""
    robot = nondimensional(robot)  # the test's tolerance is in the oracle's unit of length
    if len(cables) == 2:
        first, second = robot.attachments[list(cables)]
        axis = second - first
        offset = robot.center_of_gravity - first
        if np.linalg.norm(np.cross(axis, offset)) < 1e-9 * max(1.0, float(np.linalg.norm(axis)) ** 2):
            return (f"the centre of gravity lies on the line through the attachments of cables "
                    f"{cables[0] + 1} and {cables[1] + 1}: the platform may turn about that line in "
                    "equilibrium, so no equilibrium is isolated")
    return "the Jacobian is singular at a generic root: the solutions form curves or surfaces, not points"


def _stored_columns(system: QuadraticSystem) -> np.ndarray:
    """The unknowns a start root is stored with: pose columns and the taut cables' tensions (the
    slack cables' tensions are 0), so a file does not depend on the robot's other cables."""
    return np.r_[0 : system.first_tension, system.tension_columns[system.taut_mask]]


def arrays_to_start(robot: Robot, cables: tuple[int, ...], arrays: dict[str, np.ndarray]) -> StartSystem:
    system = quadratic_system(robot, cables)
    stored = arrays["solutions"]
    solutions = np.zeros((len(stored), system.n_unknowns), dtype=complex)
    solutions[:, _stored_columns(system)] = stored
    parameters = np.zeros(system.n_cables, dtype=complex)
    parameters[list(cables)] = arrays["parameters"]
    return StartSystem(
        system,
        parameters,
        solutions,
        degenerate=bool(arrays["degenerate"]),
        verified_count=int(arrays["verified_count"]),
        trace=float(arrays["trace"]) if "trace" in arrays else float("nan"),
        escaping=tuple(int(j) for j in arrays.get("trace_escaping", ())),
        attempts=int(arrays["attempts"]) if "attempts" in arrays else 0,
    )


def start_arrays(start: StartSystem, expected: int | None) -> dict[str, np.ndarray]:
    """The arrays a start system is stored as (see :func:`_stored_columns`)."""
    system = start.system
    return {
        "parameters": start.parameters[list(system.cables)],
        # a coordinate that is 0 may come out subnormal (~1e-323), which compiled code flushes
        "solutions": np.where(np.abs(start.solutions) < 1e-300, 0.0, start.solutions)[:, _stored_columns(system)],
        "degenerate": np.array(start.degenerate),
        "verified_count": np.array(start.verified_count if expected is None else expected),
        "trace": np.array(start.trace),
        "trace_escaping": np.array(start.escaping, dtype=int),
        "attempts": np.array(start.attempts),
    }


@lru_cache(maxsize=1)
def _shipped() -> dict[str, dict[str, np.ndarray]]:
    """Every start system in the package data, by fingerprint."""
    found: dict[str, dict[str, np.ndarray]] = {}
    folder = resources.files(__package__).joinpath("data")
    for entry in folder.iterdir():
        if entry.name.endswith(".npz"):
            with entry.open("rb") as handle, np.load(handle) as data:
                for key in data.files:
                    fp, _, field = key.partition("/")
                    found.setdefault(fp, {})[field] = data[key]
    return found


def _cache_path(robot: Robot, cables: tuple[int, ...]) -> Path:
    return cache_dir() / f"{fingerprint(robot, cables)}.npz"


def read_cached(robot: Robot, cables: tuple[int, ...]) -> dict[str, np.ndarray] | None:
    """The cached arrays of a start system, or None when missing or failing their digest."""
    data = read_verified(_cache_path(robot, cables))
    if data is None:
        return None
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as stored:
            return dict(stored)
    except (OSError, ValueError):
        return None


def has_start_system(robot: Robot, cables: tuple[int, ...]) -> bool:
    """True when the start system is shipped or cached intact (so no monodromy run is needed)."""
    robot = nondimensional(robot)
    return fingerprint(robot, cables) in _shipped() or read_cached(robot, cables) is not None


def start_system(robot: Robot, cables: tuple[int, ...]) -> StartSystem:
    """The start system of ``robot`` with ``cables`` taut, in the oracle's unit of length
    (:mod:`problem.equilibria.units`: its system and parameters are those of
    ``nondimensional(robot)``): shipped, cached or computed now and cached."""
    return _start_system(nondimensional(robot), cables)


@lru_cache(maxsize=256)
def _start_system(robot: Robot, cables: tuple[int, ...]) -> StartSystem:
    """:func:`start_system` of a robot already in the oracle's unit (kept in memory per robot
    object, so a process reads and builds it once)."""
    fp = fingerprint(robot, cables)
    if fp in _shipped():
        return arrays_to_start(robot, cables, _shipped()[fp])
    arrays = read_cached(robot, cables)
    if arrays is None:
        # a robot file's first use waits for msolve's parametrisation only as long as a small subset takes
        arrays = write_cached(robot, cables, *compute_start_system(robot, cables, fill_timeout=USER_MSOLVE_TIMEOUT))
    return arrays_to_start(robot, cables, arrays)


def write_cached(robot: Robot, cables: tuple[int, ...], start: StartSystem,
                 expected: int | None) -> dict[str, np.ndarray]:
    """Cache the start system of a robot (in the oracle's unit of length) with its digest;
    returns the arrays written."""
    arrays = start_arrays(start, expected)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    write_verified(_cache_path(robot, cables), buffer.getvalue())
    return arrays


def forget_start_systems() -> None:
    """Forget the start systems this process keeps in memory: the next lookup reads the shipped
    data and the cache again (for a cache that changed underneath, e.g. in tests)."""
    _start_system.cache_clear()


def ensure_start_systems(robot: Robot, subsets: list[tuple[int, ...]], progress: bool = True) -> list[tuple[int, ...]]:
    """Compute and cache the start systems of ``subsets`` that are neither shipped nor cached,
    with a progress bar on stderr; returns the subsets it computed."""
    missing = [cables for cables in subsets if not has_start_system(robot, cables)]
    for cables in tqdm(missing, desc=f"start systems of {robot.name}", unit="subset", disable=not progress,
                       file=sys.stderr):
        start_system(robot, cables)
    return missing
