"""The compiled path tracker (problem.equilibria.compiled_tracker) against the numpy tracker it
replaces: the same paths to the same endpoints, on the paper robot's stored start roots (all
subsets, the paper case and seeded random cases) and on a spatial system; the paper's numbers
through the whole oracle; stop and the fallback without a C compiler."""

import dataclasses
import warnings

import numpy as np
import pytest

from problem import compiled, model
from problem.equilibria import all_equilibria, compiled_tracker, solve, tracker
from problem.equilibria.monodromy import dehomogenise, homogenise, seed_point
from problem.equilibria.polynomial import quadratic_system, unknowns_from_z, z_from_unknowns
from problem.equilibria.startdata import cable_subsets, start_system
from problem.poses import generate_poses
from tests.paper_reference import PAPER_LENGTHS

#: endpoints of the two trackers agree to this (relative); they differ by rounding only
SAME_END = 1e-8


def _assert_same_ends(system, starts, p0, p1, taut=None):
    """Both trackers follow every path to the same end (finite ends compared affinely), with
    the same number of accepted steps: the same algorithm, rounded differently."""
    ours = tracker.track(system, starts, p0, p1, taut=taut)
    reference = tracker.track(system, starts, p0, p1, taut=taut, compiled=False)
    assert np.array_equal(ours.success, reference.success)
    assert np.array_equal(ours.steps, reference.steps)
    assert np.allclose(ours.reached, reference.reached)
    finite = reference.success & (np.abs(reference.points[:, -1]) > 1e-3)
    assert np.array_equal(finite, ours.success & (np.abs(ours.points[:, -1]) > 1e-3))
    a, b = dehomogenise(ours.points[finite]), dehomogenise(reference.points[finite])
    gap = np.linalg.norm(a - b, axis=1) / np.maximum(1.0, np.linalg.norm(b, axis=1))
    assert np.max(gap, initial=0.0) < SAME_END
    return ours


@pytest.fixture(autouse=True)
def _compiled_tracker(paper):
    """These tests are about the compiled tracker: skip where there is no C compiler."""
    if compiled.find_compiler() is None:
        pytest.skip("no C compiler")


@pytest.mark.parametrize("case", ["paper", 0, 1, 2])
def test_every_subset_tracks_to_the_numpy_endpoints(paper, case):
    lengths = PAPER_LENGTHS if case == "paper" else generate_poses(paper, 3, seed=2026)[case].lengths
    for cables in cable_subsets(paper):
        start = start_system(paper, cables)
        if len(start.solutions):
            _assert_same_ends(start.system, homogenise(start.solutions), start.parameters, np.asarray(lengths) ** 2)


def test_one_batch_of_all_subsets_equals_the_numpy_batch(paper):
    starts = [start_system(paper, cables) for cables in cable_subsets(paper)]
    live = [s for s in starts if len(s.solutions)]
    p0 = np.concatenate([np.broadcast_to(s.parameters, (len(s.solutions), 4)) for s in live])
    taut = np.concatenate([np.broadcast_to(s.system.taut_mask, (len(s.solutions), 4)) for s in live])
    starts = np.concatenate([homogenise(s.solutions) for s in live])
    ends = _assert_same_ends(live[0].system, starts, p0, np.asarray(PAPER_LENGTHS) ** 2, taut)
    assert ends.success.all()


def test_spatial_system_tracks_to_the_numpy_endpoints(paper):
    bent = dataclasses.replace(paper, name="paper-bent", attachments=paper.attachments + np.array([0.0, 0.0, 0.05]))
    (case,) = generate_poses(bent, 1, seed=3)
    rng = np.random.default_rng(7)
    for cables in [(0, 1, 2, 3), (0, 1, 3)]:
        system = quadratic_system(bent, cables)
        assert system.spatial
        seeds = [seed_point(system, rng) for _ in range(3)]
        p0 = np.array([p for _, p in seeds])
        _assert_same_ends(system, homogenise(np.array([x for x, _ in seeds])), p0, case.lengths**2)


def test_polish_equals_numpy_polish(paper):
    start = start_system(paper, (0, 1, 3))
    rng = np.random.default_rng(5)
    x = start.solutions + 1e-4 * (rng.normal(size=start.solutions.shape) + 1j * rng.normal(size=start.solutions.shape))
    ours = tracker.polish(start.system, x, start.parameters)
    reference = tracker.polish(start.system, x, start.parameters, compiled=False)
    assert np.max(np.abs(ours - reference)) < 1e-10
    assert np.max(np.abs(ours - start.solutions)) < 1e-9


def test_affine_evaluation_equals_the_polynomial_system(paper):
    system = quadratic_system(paper, (0, 2, 3))
    rng = np.random.default_rng(6)
    x = rng.normal(size=(5, system.n_unknowns)) + 1j * rng.normal(size=(5, system.n_unknowns))
    p = rng.normal(size=(5, 4)) + 1j * rng.normal(size=(5, 4))
    values, jacobians = tracker.affine_evaluate(system, x, p)
    reference_values, reference_jacobians = tracker.affine_evaluate(system, x, p, compiled=False)
    assert np.allclose(values, reference_values, atol=1e-12) and np.allclose(jacobians, reference_jacobians, atol=1e-12)


def test_paper_case_through_the_oracle_with_either_tracker(paper, monkeypatch):
    """140 finite roots, 12 real, 3 feasible, 1 in bounds (the paper's numbers) with the
    compiled tracker, and the same equilibria as with the numpy tracker."""
    found = all_equilibria(paper, PAPER_LENGTHS)
    taut = [s for s in found.solutions if all(s.taut)]
    assert (found.complex_count, found.real_count) == (140, 12)
    assert (sum(s.feasible for s in taut), sum(s.feasible and s.in_bounds for s in taut)) == (3, 1)
    monkeypatch.setattr(tracker, "load_tracker", lambda system: None)
    reference = all_equilibria(paper, PAPER_LENGTHS)
    assert [c.complex_count for c in found.certificates] == [c.complex_count for c in reference.certificates]
    assert len(found.solutions) == len(reference.solutions)
    for ours, theirs in zip(found.solutions, reference.solutions, strict=True):
        assert ours.taut == theirs.taut and ours.stability == theirs.stability
        assert np.allclose(ours.z, theirs.z, atol=1e-9)


def test_stop_leaves_the_remaining_paths_failed(paper):
    start = start_system(paper, (0, 1, 2, 3))
    calls = iter(range(10**6))
    ends = tracker.track(start.system, homogenise(start.solutions), start.parameters, np.asarray(PAPER_LENGTHS) ** 2,
                         stop=lambda: next(calls) >= 2)
    done = 2 * compiled_tracker.STOPPABLE_CHUNK
    assert ends.success[:done].all() and not ends.success[done:].any()
    assert np.all(ends.reached[done:] == 0.0) and np.allclose(np.linalg.norm(ends.points, axis=1), 1.0)


def test_without_a_compiler_it_warns_and_tracks_in_numpy(paper, monkeypatch):
    monkeypatch.setattr(compiled, "find_compiler", lambda: None)
    monkeypatch.setattr(compiled_tracker, "_libraries", {})
    start = start_system(paper, (0, 1, 3))
    args = (start.system, homogenise(start.solutions), start.parameters, np.asarray(PAPER_LENGTHS) ** 2)
    with pytest.warns(compiled.CompilerWarning, match="numpy"):
        ends = tracker.track(*args)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        reference = tracker.track(*args, compiled=False)
    assert np.array_equal(ends.points, reference.points)


def test_arrays_of_the_wrong_shape_are_refused_before_the_c_call(paper):
    start = start_system(paper, (0, 1, 2, 3))
    library = compiled_tracker.load_tracker(start.system)
    starts = homogenise(start.solutions[:3])
    count, width = starts.shape
    p, taut = np.broadcast_to(start.parameters, (count, 4)), np.ones((count, 4))
    x = starts[:, :-1]
    wider, more_cables = np.ones((count, width + 1), complex), np.ones((count, 5))
    calls = [
        lambda: library.track(wider, p, p, taut, tracker.TrackSettings(), None),
        lambda: library.track(starts, more_cables, p, taut, tracker.TrackSettings(), None),
        lambda: library.track(starts, p, p, taut[:-1], tracker.TrackSettings(), None),
        lambda: library.polish(wider[:, :-1], p, taut, 3),
        lambda: library.polish(x, p, more_cables, 3),
        lambda: library.evaluate(x, more_cables, taut),
        lambda: library.evaluate(x[:, :-1], p, taut),
        lambda: library.evaluate(x, p[:-1], taut),
    ]
    for call in calls:
        with pytest.raises(ValueError, match="compiled tracker"):
            call()


def test_the_trackers_c_file_is_compiled_and_its_bytes_are_in_the_cache_key(paper, tmp_path, monkeypatch):
    """Issue 25: the tracker's C lives in a .c file shipped as package data (no doubled braces of a
    format string), compiled after the system's #defines; a changed byte of it is another library."""
    system = start_system(paper, cable_subsets(paper)[-1]).system
    text = compiled_tracker.LOOP_FILE.read_text()
    assert "{{" not in text and "#define M " not in text
    source = compiled_tracker.program_source(system)
    assert source.endswith(text) and f"#define M {system.n_unknowns}\n" in source
    edited = tmp_path / "compiled_tracker.c"
    edited.write_text(text + "/* one more byte */\n")
    monkeypatch.setattr(compiled_tracker, "LOOP_FILE", edited)
    changed = compiled_tracker.program_source(system)
    assert compiled.library_path("x", changed) != compiled.library_path("x", source)


def test_the_form_tables_hold_every_entry_of_the_forms(any_robot):
    """The tables the C code evaluates the homotopy from rebuild each robot's quadratic forms
    exactly, entry for entry (zeros included): no entry is lost or moved."""
    system = quadratic_system(any_robot)
    tables = compiled_tracker.form_tables(system)
    rebuilt = np.zeros_like(system.forms)
    for e in range(len(system.forms)):
        for r in range(tables["FORM_ROWS"][e], tables["FORM_ROWS"][e + 1]):
            entries = slice(tables["ROW_ENTRIES"][r], tables["ROW_ENTRIES"][r + 1])
            rebuilt[e, tables["ROW_UNKNOWN"][r], tables["ENTRY_UNKNOWN"][entries]] = tables["ENTRY_VALUE"][entries]
    assert np.array_equal(rebuilt, system.forms)


def test_the_compiled_tracker_reads_its_settings_without_importing_the_tracker():
    """Issue 25: TrackSettings lives in track_types, which both trackers import: no import cycle."""
    import ast
    from pathlib import Path

    tree = ast.parse(Path(compiled_tracker.__file__).read_text())
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert "tracker" not in imported and "track_types" in imported
    assert tracker.TrackSettings is compiled_tracker.TrackSettings



def test_a_batch_of_real_roots_becomes_the_poses_of_its_rows(paper):
    """The oracle turns a subset's real roots into poses at once: z_from_unknowns on a batch
    round-trips to each root (the rotation through the Euler angles, the tensions) and keeps its
    position, and the slack-fit verdicts of a batch are each row's distance against its length."""
    lengths = np.asarray(PAPER_LENGTHS)
    found = all_equilibria(paper, lengths)
    system = quadratic_system(paper, (0, 1, 3))
    x = np.array([unknowns_from_z(system, paper, s.z, lengths) for s in found.solutions])
    x[:, np.asarray(system.tension_columns)[~system.taut_mask]] = 0.0  # cable 3 slack in this subset
    poses = z_from_unknowns(system, paper, x, lengths)
    assert poses.shape == (len(found.solutions), 10) and len(poses) > 1
    assert np.array_equal(poses[:, :3], [s.z[:3] for s in found.solutions])
    again = np.array([unknowns_from_z(system, paper, z, lengths) for z in poses])
    assert np.allclose(again, x, atol=1e-12)
    fits = solve._slack_cables_fit(paper, poses, lengths, system.cables)
    distance = np.array([model.inverse_kinematics(paper, z[:6])[2] for z in poses])
    assert fits.tolist() == (distance <= lengths[2] + solve.SLACK_TOLERANCE).tolist()
    assert solve._slack_cables_fit(paper, poses[0], lengths, system.cables) is bool(fits[0])
