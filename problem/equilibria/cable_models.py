"""The oracle on elastic cables: a square polynomial system, and its start systems.

**Elastic cables** keep the equations polynomial. With the stretched length s_i = |L_i| and the
weight-scaled force phi_i = f_i / (m g) as unknowns beside the oracle's t_i = f_i / (s_i m g),
and the given (unstrained) length l_i held by an unknown lambda_i, the model's
l_i = s_i / (1 + f_i / EA_i) becomes a square system of quadratics (k_i = m g / EA_i):

    lambda_i - l_i = 0                    (the parameter row: l_i enters as -l_i h^2)
    |L_i|^2 - s_i^2 = 0
    phi_i - t_i s_i = 0
    s_i - lambda_i - k_i lambda_i phi_i = 0

with the orthonormality, force and moment rows of :mod:`problem.equilibria.polynomial` in t_i.
Its parameters are the lengths themselves, not their squares, so no sign of s_i or l_i doubles
the roots of a taut cable; a slack cable's parameter row becomes t_i = 0, its s_i = lambda_i =
+-|L_i| (two roots per slack cable, the same equilibrium). It is a
:class:`~problem.equilibria.polynomial.QuadraticSystem` (``elastic=True``) with the layout the
tracker, the trace test and msolve read, so the ideal machinery tracks and certifies it
unchanged.

**Start systems** are computed the way the oracle computes a new robot's: the ideal twin's start
system (:func:`problem.equilibria.startdata.start_system`: shipped, cached or computed) is the
elastic system's at k = 0 (there lambda = s = the given length, phi = t s); a deformation
(:func:`problem.equilibria.deformation.deform`) carries it along a complex path of k from 0 to
the robot's; monodromy loops (:mod:`problem.equilibria.monodromy`) find the roots that come in
from infinity as k leaves 0 (an elastic cable has more equilibria than an inextensible one: 332
against 156 for gantry3's three cables at EA = 2e5 N), until msolve's count is reached; the
trace test certifies the set. They are cached like a robot file's, under a fingerprint of the
geometry and of k.
"""

from __future__ import annotations

import hashlib
import io
import itertools
import sys
from dataclasses import replace
from functools import lru_cache

import numpy as np
from tqdm import tqdm

from .. import model
from ..cables import IDEAL
from ..cache import read_verified, write_verified
from ..robot import Bounds, Robot
from .deformation import deform
from .monodromy import StartSystem, _loop, certified, merge_roots
from .msolve import MsolveError, msolve_binary, root_count
from .polynomial import QuadraticSystem, _quad, check_supported, equilibrium_forms, is_spatial
from .startdata import MONODROMY_SEED, cable_subsets, cache_dir, ensure_start_systems, has_start_system, start_system
from .units import nondimensional

#: extra unknowns per elastic cable: lambda (the given length), s (stretched), phi (f / (m g))
ELASTIC_UNKNOWNS = 3
#: monodromy loops an elastic start system may take to reach msolve's count, and loops in a row
#: that find nothing new before it stops short of the count (the trace test then decides)
MAX_LOOPS = 120
STALL_LOOPS = 15
#: seconds msolve may take to count an elastic start system's roots
COUNT_TIMEOUT = 900.0
#: how far (relative to k) the complex control point of the deformation's path of k is drawn
RATIO_DETOUR = 0.5
#: bump when the stored elastic start systems change meaning
FORMAT = "elastic-v1"


def stretch_ratios(robot: Robot) -> np.ndarray:
    """k_i = m g / EA_i per cable: the strain f_i / EA_i of a cable is k_i phi_i."""
    return robot.weight / np.asarray(robot.cables.stiffness, dtype=float)


def ideal_twin(robot: Robot) -> Robot:
    """The robot with ideal cables to point anchors at its anchors (a pulley robot's points D)."""
    return replace(robot, name=f"{robot.name}-ideal", pulleys=None, cables=IDEAL)


def elastic_system(robot: Robot, cables: tuple[int, ...] | None = None,
                   ratios: np.ndarray | complex | None = None) -> QuadraticSystem:
    """The square quadratic system of ``robot``'s elastic cables to point anchors.

    Parameters
    ----------
    robot
        A robot with elastic cables and point anchors.
    cables
        The taut cables (0-based; default all); every subset shares the forms.
    ratios
        k_i = m g / EA_i per cable (default :func:`stretch_ratios`); 0 is the ideal cable, and
        complex values serve the deformation of a start system from the ideal one.

    Returns
    -------
    QuadraticSystem
        Unknowns (X, r1, r2, [r3], t, lambda, s, phi); its parameters are the given lengths.
    """
    check_supported(robot)
    n = robot.n_cables
    spatial = is_spatial(robot)
    first = 12 if spatial else 9
    m = first + (1 + ELASTIC_UNKNOWNS) * n
    eye = np.eye(m + 1)
    forms, _ = equilibrium_forms(robot, spatial, eye)
    k = np.broadcast_to(stretch_ratios(robot) if ratios is None else ratios, (n,))
    _, lam, s, phi = (eye[first + j * n:first + (j + 1) * n] for j in range(4))
    t, h = eye[first:first + n], eye[m]
    rows = 6 if spatial else 3
    squared = forms[rows:rows + n]
    forms[rows:rows + n] = [_quad(lam[i], h) for i in range(n)]
    forms += [squared[i] - _quad(s[i], s[i]) for i in range(n)]
    forms += [_quad(phi[i], h) - _quad(t[i], s[i]) for i in range(n)]
    forms += [_quad(s[i], h) - _quad(lam[i], h) - k[i] * _quad(lam[i], phi[i]) for i in range(n)]
    cables = tuple(range(n)) if cables is None else tuple(cables)
    return QuadraticSystem(np.array(forms, dtype=k.dtype), cables, n, spatial, elastic=True)


def point_anchor_model(robot: Robot) -> Robot:
    """The robot with its pulleys replaced by point anchors at their points D (its anchors) and
    inextensible cables: the model whose equilibria the oracle follows out to the pulleys and the
    cables' stretch (:mod:`problem.equilibria.pulleys`); a robot without pulleys itself.

    Elastic cables over pulleys start from inextensible ones, not from the elastic polynomial
    system: the pulleys leave the set uncertified anyway, and the ideal start systems are found in
    seconds where the elastic ones take minutes a subset; what is not followed are the elastic
    model's extra equilibria, whose forces are of the order of EA (docs/oracle.md)."""
    if robot.pulleys is None:
        return robot
    return replace(robot, name=f"{robot.name}-point-anchors", pulleys=None, cables=IDEAL)


@lru_cache(maxsize=64)
def weightless_model(robot: Robot) -> Robot:
    """A sagging robot's cables straight and inextensible (no weight, infinite stiffness: ideal
    cables to its anchors), with the box of straight cables' tensions (the H part of its box):
    the model whose equilibria the oracle follows out to the cables' weight
    (:mod:`problem.equilibria.sagging`). Cached per robot, so its start systems and compiled
    model are loaded once."""
    n = robot.n_cables
    bounds = Bounds(robot.bounds.lower[:6 + n], robot.bounds.upper[:6 + n])
    return replace(robot, name=f"{robot.name}-straight", cables=IDEAL, bounds=bounds)


def polynomial_model(robot: Robot) -> Robot:
    """The model the polynomial oracle solves for ``robot``: the robot itself (ideal or elastic
    cables to point anchors), its :func:`point_anchor_model` (pulleys) or its
    :func:`weightless_model` (sagging cables); the oracle follows the last two by continuation."""
    if robot.cables.sagging:
        return weightless_model(robot)
    return point_anchor_model(robot)


def has_oracle_start_system(robot: Robot, cables: tuple[int, ...]) -> bool:
    """Whether the start system of ``cables`` of the robot's polynomial model
    (:func:`polynomial_model`) is shipped or cached, so the oracle need not compute it."""
    robot = polynomial_model(robot)
    if robot.cables.elastic:
        return read_verified(_cache_file(nondimensional(robot), tuple(cables))) is not None
    return has_start_system(robot, cables)


def missing_oracle_start_systems(robot: Robot) -> list[tuple[int, ...]]:
    """The cable subsets whose start systems (of the robot's :func:`polynomial_model`) are neither
    shipped nor cached: what the oracle would have to compute before it can answer."""
    return [cables for cables in cable_subsets(robot) if not has_oracle_start_system(robot, cables)]


def ensure_oracle_start_systems(robot: Robot, subsets: list[tuple[int, ...]],
                                progress: bool = True) -> list[tuple[int, ...]]:
    """:func:`problem.equilibria.startdata.ensure_start_systems` for the robot's polynomial model,
    elastic ones included; returns the subsets it computed."""
    robot = polynomial_model(robot)
    if not robot.cables.elastic:
        return ensure_start_systems(robot, subsets, progress)
    missing = [cables for cables in subsets if not has_oracle_start_system(robot, cables)]
    for cables in tqdm(missing, desc=f"elastic start systems of {robot.name}", unit="subset",
                       disable=not progress, file=sys.stderr):
        elastic_start_system(robot, cables)
    return missing


def oracle_start_system(robot: Robot, cables: tuple[int, ...]) -> StartSystem:
    """The start system the oracle tracks for ``cables`` of a robot in its unit of length: the
    ideal one (:func:`problem.equilibria.startdata.start_system`) or the elastic one."""
    if robot.cables.elastic:
        return elastic_start_system(robot, cables)
    return start_system(robot, cables)


def fingerprint(robot: Robot, cables: tuple[int, ...]) -> str:
    """A short hash of what an elastic start system depends on: the taut cables' geometry, the
    centre of gravity, the layout of the unknowns, every cable's k and the subset itself."""
    idx = list(cables)
    numbers = np.concatenate([robot.anchors.ravel(), robot.attachments[idx].ravel(), robot.center_of_gravity,
                              stretch_ratios(robot), [float(is_spatial(robot)), robot.n_cables], idx])
    digest = hashlib.sha256(FORMAT.encode() + np.round(numbers, 12).tobytes())
    return digest.hexdigest()[:20]


def _cache_file(robot: Robot, cables: tuple[int, ...]):
    return cache_dir() / f"elastic-{fingerprint(robot, cables)}.npz"


def _to_arrays(start: StartSystem) -> dict[str, np.ndarray]:
    return {"parameters": start.parameters, "solutions": start.solutions, "degenerate": np.array(start.degenerate),
            "verified_count": np.array(start.verified_count), "trace": np.array(start.trace),
            "trace_escaping": np.array(start.escaping, dtype=int)}


def _from_arrays(system: QuadraticSystem, arrays: dict[str, np.ndarray]) -> StartSystem:
    return StartSystem(system, arrays["parameters"], arrays["solutions"], degenerate=bool(arrays["degenerate"]),
                       verified_count=int(arrays["verified_count"]), trace=float(arrays["trace"]),
                       escaping=tuple(int(j) for j in arrays["trace_escaping"]))


def elastic_start_system(robot: Robot, cables: tuple[int, ...]) -> StartSystem:
    """The certified start system of ``cables`` of an elastic robot in the oracle's unit of
    length (see the module docstring): read from the cache, or computed now and cached."""
    return _elastic_start_system(nondimensional(robot), tuple(cables))


@lru_cache(maxsize=64)
def _elastic_start_system(robot: Robot, cables: tuple[int, ...]) -> StartSystem:
    system = elastic_system(robot, cables)
    path = _cache_file(robot, cables)
    data = read_verified(path)
    if data is not None:
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as stored:
                return _from_arrays(system, dict(stored))
        except (OSError, ValueError, KeyError):
            pass  # a damaged file is computed again
    start = compute_elastic_start_system(robot, cables)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **_to_arrays(start))
    write_verified(path, buffer.getvalue())
    return start


def _at_zero_stretch(ideal: StartSystem, system: QuadraticSystem) -> StartSystem:
    """The ideal start roots as roots of the elastic system with k = 0, whose parameters are the
    square roots of the ideal ones: lambda = s = that root, phi = t s for a taut cable; a slack
    cable's s = lambda = +-|L| (both signs), its t = phi = 0."""
    n, first = system.n_cables, system.first_tension
    taut = system.taut_mask
    lengths = np.where(taut, np.sqrt(ideal.parameters.astype(complex)), 0.0)
    ideal_columns = np.r_[0:first, ideal.system.tension_columns]
    roots = []
    slack = np.flatnonzero(~taut)
    distances = np.sqrt(ideal.system.squared_distances(ideal.solutions.astype(complex)))
    for signs in itertools.product((1.0, -1.0), repeat=len(slack)):
        x = np.zeros((len(ideal.solutions), system.n_unknowns), dtype=complex)
        x[:, :first + n] = ideal.solutions[:, ideal_columns]
        stretched = np.where(taut, lengths, distances)
        stretched[:, slack] *= np.array(signs)
        x[:, first + n:first + 2 * n] = stretched
        x[:, first + 2 * n:first + 3 * n] = stretched
        x[:, first + 3 * n:] = x[:, first:first + n] * stretched
        roots.append(x)
    return StartSystem(system, lengths, np.concatenate(roots) if roots else np.zeros((0, system.n_unknowns)))


def compute_elastic_start_system(robot: Robot, cables: tuple[int, ...]) -> StartSystem:
    """The elastic start system of ``cables`` (robot in the oracle's unit of length), certified:
    the ideal twin's start system at k = 0, deformed to the robot's k, completed by monodromy up
    to msolve's root count (:func:`elastic_root_count`), then the trace test."""
    rng = np.random.default_rng(MONODROMY_SEED)
    ideal = start_system(ideal_twin(robot), cables)
    target = elastic_system(robot, cables)
    if ideal.degenerate:
        return StartSystem(target, ideal.parameters, np.zeros((0, target.n_unknowns), complex), degenerate=True)
    source = _at_zero_stretch(ideal, elastic_system(robot, cables, np.zeros(robot.n_cables)))
    k = stretch_ratios(robot)
    control = k / 2 + RATIO_DETOUR * k * (rng.normal(size=k.size) + 1j * rng.normal(size=k.size))

    def system_at(sigma: float) -> QuadraticSystem:
        return elastic_system(robot, cables, 2 * sigma * (1 - sigma) * control + sigma**2 * k)

    roots = deform(source, target, system_at).solutions
    expected = elastic_root_count(robot, cables, rng)
    roots = _monodromy(target, roots, source.parameters, rng, expected)
    start = StartSystem(target, source.parameters, roots, verified_count=-1 if expected is None else expected)
    return certified(start, rng)


def _monodromy(system: QuadraticSystem, roots: np.ndarray, p0: np.ndarray, rng: np.random.Generator,
               expected: int | None) -> np.ndarray:
    """``roots`` grown by monodromy loops (:func:`problem.equilibria.monodromy._loop`) until there
    are ``expected`` of them, MAX_LOOPS loops ran, or STALL_LOOPS in a row found nothing new."""
    stalled = 0
    for _ in range(MAX_LOOPS):
        if expected is not None and len(roots) >= expected or len(roots) == 0:
            break
        before = len(roots)
        roots = merge_roots(roots, _loop(system, roots, p0, rng))
        stalled = stalled + 1 if len(roots) == before else 0
        if stalled >= STALL_LOOPS:
            break
    return roots


def elastic_root_count(robot: Robot, cables: tuple[int, ...], rng: np.random.Generator) -> int | None:
    """msolve's number of complex roots of the elastic system of ``cables`` (prime field,
    :func:`problem.equilibria.msolve.root_count`) at the given lengths of a random pose (their
    square roots rounded to 3 decimals, so generic and exact), or None without msolve or when it
    fails or times out."""
    if msolve_binary() is None:
        return None
    low, high = robot.sampling_position_min, robot.sampling_position_max
    pose = np.concatenate([rng.uniform(low, high), rng.uniform(-0.3, 0.3, size=3)])
    roots = np.round(np.sqrt(model.inverse_kinematics(ideal_twin(robot), pose)), 3)
    try:
        return root_count(elastic_system(robot, cables), roots, timeout=COUNT_TIMEOUT)
    except MsolveError:
        return None
