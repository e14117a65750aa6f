"""The oracle's moved start systems (problem.equilibria.solve.near_start), its fast tracker
settings and its cheaper per-case steps, against independent truth: msolve's root counts and real
roots, the polynomial system evaluated in numpy, the equilibria found from the stored start
systems with the tracker's default settings, and counts over all pairs."""

import dataclasses

import numpy as np
import pytest

from problem import model
from problem.equilibria import all_equilibria, compiled_tracker, solve, tracker
from problem.equilibria.msolve import msolve_binary, solve_with_msolve
from problem.equilibria.polynomial import quadratic_system, unknowns_from_z, z_from_unknowns
from problem.equilibria.startdata import MAX_SLACK, cable_subsets, start_system
from problem.equilibria.tracker import DEFAULT_SETTINGS
from problem.poses import generate_poses
from tests.paper_reference import PAPER_LENGTHS

#: a moved root satisfies the system to this, relative to its size (it was polished there)
ROOT_RESIDUAL = 1e-9
#: the same equilibrium from either start: z to this (relative to max(1, |z|))
SAME_Z = 1e-9


@pytest.fixture(scope="module")
def cases(paper) -> list[np.ndarray]:
    """The paper's case and seeded random ones, rounded to 4 decimals (msolve takes them exactly)."""
    return [np.asarray(PAPER_LENGTHS)] + [np.round(c.lengths, 4) for c in generate_poses(paper, 3, seed=2026)]


@pytest.fixture(scope="module")
def anchored(paper) -> dict[int, list[tuple]]:
    """Per anchor, the (stored, moved) start systems of every subset of the paper robot with up
    to 2 slack cables."""
    subsets = cable_subsets(paper, MAX_SLACK)
    return {anchor: [(start_system(paper, cables), solve.near_start(paper, cables, anchor)) for cables in subsets]
            for anchor in range(len(solve.anchor_positions(paper)))}


def test_moved_start_systems_hold_all_roots_at_their_parameters(anchored):
    """At every anchor every live subset is moved (none falls back), to complex parameters with
    its slack entries 0, and keeps msolve's count of distinct roots, each a root of the
    polynomial system there (evaluated in numpy, not by the compiled code that tracked them)."""
    for stored, moved in (pair for pairs in anchored.values() for pair in pairs):
        if stored.degenerate:
            # returned as it is: the same stored data (read from the same file, not recomputed)
            assert moved.degenerate and moved.verified_count == stored.verified_count
            assert np.array_equal(moved.parameters, stored.parameters) and len(moved.solutions) == 0
            continue
        taut = stored.system.taut_mask
        assert not np.allclose(moved.parameters, stored.parameters)
        assert np.all(moved.parameters[taut].imag > 0) and np.all(moved.parameters[~taut] == 0)
        assert len(moved.solutions) == stored.verified_count == len(stored.solutions)
        assert solve._count_duplicates(moved.solutions) == 0
        y = np.concatenate([moved.solutions, np.ones((len(moved.solutions), 1))], axis=1)
        values, _ = moved.system.evaluate(y, np.broadcast_to(moved.parameters, (len(y), 4)))
        size = np.maximum(1.0, np.linalg.norm(moved.solutions, axis=1))
        assert np.max(np.abs(values).max(axis=1) / size**2) < ROOT_RESIDUAL
        assert (moved.verified_count, moved.trace_passed) == (stored.verified_count, stored.trace_passed)


def test_paths_from_the_moved_starts_take_a_third_fewer_steps(paper, anchored, cases):
    """The point of moving: shorter paths from the case's nearest anchor (accepted steps counted,
    not timed), and no fewer than from another anchor on average."""
    lengths = cases[1]
    nearest = solve.nearest_anchor(paper, lengths)
    steps = {anchor: sum(int(tracked.ends.steps.sum())
                         for tracked in solve._track_all([moved for _, moved in pairs], lengths**2, None))
             for anchor, pairs in anchored.items()}
    stored = sum(int(tracked.ends.steps.sum())
                 for tracked in solve._track_all([stored for stored, _ in anchored[nearest]], lengths**2, None))
    assert steps[nearest] < 2 / 3 * stored
    assert steps[nearest] <= np.mean(list(steps.values()))


def test_start_tangents_are_the_solved_ones(anchored, cases):
    """The tangent basis of a moved start system gives each path the first tangent that the
    tracker would solve for (numpy tracker's own solve, not the basis), and with it the same
    accepted steps and endpoints."""
    moved = anchored[0][0][1]
    starts = solve.homogenise(moved.solutions)
    target = cases[1] ** 2
    basis = solve._start_tangents(moved)
    assert solve._start_tangents(moved) is basis  # once per start system
    y = tracker.normalised(starts)
    p0 = np.broadcast_to(moved.parameters, (len(y), 4))
    hom = tracker._ParameterHomotopy(moved.system, p0, np.broadcast_to(target, p0.shape),
                                     np.broadcast_to(moved.system.taut_mask, p0.shape))
    _, solved = hom.newton(np.arange(len(y)), y, np.zeros(len(y)), y.conj(), tangent=True)
    assert np.allclose(np.einsum("bun,bn->bu", basis, target - p0), solved, rtol=1e-10, atol=1e-10)
    plain = tracker.track(moved.system, starts, moved.parameters, target, solve.FAST)
    given = tracker.track(moved.system, starts, moved.parameters, target, solve.FAST, start_tangents=basis)
    assert np.array_equal(plain.steps, given.steps) and given.success.all()
    assert np.allclose(plain.points, given.points, atol=1e-9)


def _signature(found) -> list[tuple]:
    return [(c.cables, c.paths_tracked, c.paths_failed, c.paths_at_infinity, c.duplicate_endpoints, c.complex_count,
             c.real_count, c.failed_singular) for c in found.certificates]


def test_the_same_equilibria_as_from_the_stored_starts(paper, cases, monkeypatch):
    """Moved starts and fast settings give what the stored starts and the tracker's default
    settings give: the same certificates and the same equilibria (as sets: the paths may
    arrive in another order), with the same verdicts."""
    fast = [all_equilibria(paper, lengths) for lengths in cases]
    monkeypatch.setattr(solve, "near_start", lambda robot, cables, anchor: start_system(robot, cables))
    monkeypatch.setattr(solve, "FAST", DEFAULT_SETTINGS)
    for lengths, ours in zip(cases, fast, strict=True):
        reference = all_equilibria(paper, lengths)
        assert _signature(ours) == _signature(reference) and ours.complete == reference.complete
        assert len(ours.solutions) == len(reference.solutions) > 0
        for root in reference.solutions:
            gaps = [np.max(np.abs(s.z - root.z) / np.maximum(1.0, np.abs(root.z))) for s in ours.solutions]
            match = ours.solutions[int(np.argmin(gaps))]
            assert min(gaps) < SAME_Z
            assert (match.taut, match.feasible, match.in_bounds, match.stability) == (
                root.taut, root.feasible, root.in_bounds, root.stability)


@pytest.mark.skipif(msolve_binary() is None, reason="msolve not installed (see problem/equilibria/msolve.py)")
def test_a_slack_subset_has_msolves_real_roots(paper, cases):
    """With cables 3 and 4 slack (2 s of msolve), at a case whose cables 3 and 4 are 0.6 m longer
    (the platform then hangs from cables 1 and 2 in 4 ways): as many real roots as msolve finds,
    and as equilibria exactly those of msolve's real roots that are feasible (no negative
    tension, the slack cables no longer than their lengths), judged on msolve's roots themselves."""
    cables, lengths = (0, 1), cases[2] + np.array([0.0, 0.0, 0.6, 0.6])
    system = quadratic_system(paper, cables)
    exact = np.asarray(solve_with_msolve(system, lengths, timeout=300.0).real)
    found = all_equilibria(paper, lengths)
    (certificate,) = [c for c in found.certificates if c.cables == cables]
    assert certificate.real_count == len(exact) > 0
    poses = [z_from_unknowns(system, paper, x, lengths) for x in exact]
    feasible = [x for x, z in zip(exact, poses, strict=True) if _feasible(paper, z, lengths)]
    hanging = [s for s in found.solutions if s.taut == (True, True, False, False)]
    ours = [unknowns_from_z(system, paper, s.z, lengths) for s in hanging]
    assert len(ours) == len(feasible) == 4
    for x in ours:
        assert np.min(np.max(np.abs(np.asarray(feasible) - x), axis=1)) < 1e-8


def _feasible(robot, z: np.ndarray, lengths: np.ndarray) -> bool:
    """Cables 1 and 2 pull (tension >= 0) and cables 3 and 4 are no longer than their lengths."""
    distances = model.inverse_kinematics(robot, z[:6])
    return bool(np.all(z[6:8] >= -1e-9 * robot.weight) and np.all(distances[2:] <= lengths[2:] + 1e-9))


def test_refinement_takes_no_step_from_a_root_at_rounding(paper, monkeypatch):
    """A root already at its residual's rounding floor is returned as it is, without the
    Jacobian evaluation and solve of a step that could only move it by rounding."""
    found = all_equilibria(paper, PAPER_LENGTHS, slack=False)
    root = found.solutions[0]
    taut = np.ones(4, dtype=bool)
    assert np.max(np.abs(model.residual_at(paper, root.z, PAPER_LENGTHS))) < 1e-14
    calls = []
    monkeypatch.setattr(model, "jacobian_at", lambda *args: calls.append(args) or np.eye(10))
    z, residual = solve._refine(paper, root.z, PAPER_LENGTHS, taut)
    assert calls == [] and np.array_equal(z, root.z) and residual < 1e-14


def test_duplicate_count_against_all_pairs():
    """The sorted-projection count of coinciding endpoints equals the count over all pairs,
    with none, one and three coinciding pairs (the early return of no candidate pair included)."""
    rng = np.random.default_rng(3)
    points = rng.normal(size=(30, 13)) + 1j * rng.normal(size=(30, 13))
    for copies in (0, 1, 3):
        x = np.concatenate([points, points[:copies] + 1e-13])
        gaps = np.linalg.norm(x[:, None] - x[None], axis=2) < solve.SAME_ROOT * np.maximum(
            1.0, np.linalg.norm(x, axis=1))[:, None]
        assert solve._count_duplicates(x) == np.triu(gaps, 1).sum() == copies


def test_condition_numbers_of_real_roots_are_those_of_the_complex_jacobians(paper):
    """At real roots and lengths the real Jacobians' condition numbers are the complex ones'
    (numpy's evaluation of the polynomial system, not the compiled one)."""
    found = all_equilibria(paper, PAPER_LENGTHS, slack=False)
    system = quadratic_system(paper)
    x = np.array([unknowns_from_z(system, paper, s.z, PAPER_LENGTHS) for s in found.solutions])
    target = np.asarray(PAPER_LENGTHS) ** 2
    _, jacobians = system.evaluate(np.concatenate([x, np.ones((len(x), 1))], axis=1).astype(complex),
                                   np.broadcast_to(target, (len(x), 4)))
    expected = np.linalg.cond(jacobians[:, :, :-1])
    assert np.allclose(solve._conditions(system, x, target), expected, rtol=1e-6)
    assert np.allclose([s.condition for s in found.solutions], expected, rtol=1e-6)


def test_a_tracker_library_is_found_without_hashing_the_forms_again(paper, monkeypatch):
    """Every subset's system shares one forms array, hashed once; a new array is hashed anew."""
    system = start_system(paper, (0, 1, 2, 3)).system
    library = compiled_tracker.load_tracker(system)
    hashed = []
    monkeypatch.setattr(compiled_tracker, "system_digest", lambda s: hashed.append(s) or "digest")
    assert compiled_tracker.load_tracker(system.with_cables((0, 1))) is library and hashed == []
    monkeypatch.setitem(compiled_tracker._libraries, "digest", library)
    copy = dataclasses.replace(system, forms=system.forms.copy())
    assert compiled_tracker.load_tracker(copy) is library and len(hashed) == 1


def test_paths_that_fail_under_the_fast_settings_are_tracked_again_carefully(paper, monkeypatch):
    """With one iteration allowed under FAST every path fails, so every subset is tracked again
    with CAREFUL settings: the equilibria and certificates are those of a normal run."""
    reference = all_equilibria(paper, PAPER_LENGTHS)
    monkeypatch.setattr(solve, "FAST", dataclasses.replace(solve.FAST, max_iterations=1))
    calls = []

    def noted(system, starts, p0, p1, settings, **kwargs):
        ends = tracker.track(system, starts, p0, p1, settings, **kwargs)
        calls.append((settings, len(ends.success), int(ends.success.sum())))
        return ends

    monkeypatch.setattr(solve, "track", noted)
    again = all_equilibria(paper, PAPER_LENGTHS)
    assert calls[0] == (solve.FAST, 668, 0)  # one batch, every path failed
    assert [call[0] for call in calls[1:]] == [solve.CAREFUL] * 9  # each live subset again
    assert all(tracked == succeeded for _, tracked, succeeded in calls[1:])
    assert _signature(again) == _signature(reference) and again.complete
    assert len(again.solutions) == len(reference.solutions)
    for ours, theirs in zip(sorted(again.solutions, key=_key), sorted(reference.solutions, key=_key), strict=True):
        assert ours.taut == theirs.taut and np.allclose(ours.z, theirs.z, rtol=SAME_Z, atol=SAME_Z)


def _key(root) -> tuple:
    return (root.taut, *np.round(root.z[:3], 6))
