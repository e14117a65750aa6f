"""The compiled Newton method against independent truth: the paper's exact equilibrium and the
generated equilibria of every bundled robot (problem.poses), bounds kept, bad input refused."""

import dataclasses
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from benchmarks.formats.casefile import read_cases
from benchmarks.suites.loading import suites_folder
from methods.core import newton_loop
from methods.core.base import MethodError
from methods.core.local import deterministic_start, random_starts
from methods.core.newton_loop import BRANCH_FACTOR, BRANCH_FLOOR
from methods.core.registry import make_method
from methods.newton import FORCE_ROUNDING, NewtonSolver, jacobian_function, point_function, qr_functions, step_function
from problem import compiled, model, scoring
from problem.compiled import CompilerWarning, Kernel, cache_dir
from problem.dk import DKProblem
from problem.errors import LengthsError
from problem.poses import generate_poses
from problem.robot import load_robot
from tests.paper_reference import EXACT_EQUILIBRIUM, PAPER_LENGTHS


def test_solves_the_paper_case_to_the_exact_equilibrium(paper, the_paper_case):
    solution = make_method("newton").solve(DKProblem(paper, PAPER_LENGTHS), seed=0)
    assert solution.converged and solution.in_bounds
    assert solution.delta < 1e-24
    assert scoring.position_error(solution.z, the_paper_case.truth) < 1e-8
    assert scoring.orientation_error(solution.z, the_paper_case.truth) < 1e-8
    assert scoring.tension_error(solution.z, the_paper_case.truth) < 1e-8
    np.testing.assert_allclose(solution.z, EXACT_EQUILIBRIUM, atol=5e-8)  # the notes print 7 digits
    # every kernel call is one residual and one Jacobian evaluation, recorded on the problem
    assert solution.nfev == solution.njev > solution.iterations > 0


@pytest.mark.parametrize("name", ["gantry3", "paper", "hall6"])
def test_finds_the_generated_equilibria_of_every_robot(name):
    robot = load_robot(name)
    method = make_method("newton", restarts=5)
    for case in generate_poses(robot, 6, seed=11):
        solution = method.solve(DKProblem(robot, case.lengths), seed=1)
        assert solution.converged and solution.in_bounds, (case.case_id, solution.message)
        assert scoring.position_error(solution.z, case.truth) < 1e-8, case.case_id
        assert scoring.orientation_error(solution.z, case.truth) < 1e-8, case.case_id
        assert scoring.tension_error(solution.z, case.truth) < 1e-6 * robot.tension_max, case.case_id


@pytest.mark.parametrize("name", ["irma4u", "irma4u-elastic"])
def test_a_start_at_the_truth_is_a_root_of_a_heavy_robot(name):
    """The eliminated tensions at the true pose are the true tensions to 1e-9 relative, so newton
    started there reports the root it is at: with two refinement sweeps the Tikhonov shift's bias
    (~1e-11 relative at these 13 kg poses) kept Delta near 1e-21, above ftol, and newton called
    exact roots failures."""
    robot = load_robot(name)
    solver = NewtonSolver(robot)
    for case in generate_poses(robot, 4, seed=2026):
        found = solver.solve(case.lengths, case.truth)
        assert found.root, (case.case_id, found.delta)
        np.testing.assert_allclose(found.z, case.truth, rtol=1e-9, atol=1e-9 * robot.tension_max)


def test_the_fast_path_gives_the_method_answer(paper):
    problem = DKProblem(paper, PAPER_LENGTHS)
    fast = NewtonSolver(paper).solve(PAPER_LENGTHS, deterministic_start(problem))
    checked = make_method("newton").solve(problem, seed=0)
    assert fast.root and fast.starts == 1
    np.testing.assert_array_equal(fast.z, checked.z)
    assert fast.delta == pytest.approx(model.deltas(paper, fast.z, PAPER_LENGTHS), abs=1e-28)


def test_projection_keeps_every_trial_pose_inside_the_bounds(any_robot):
    kernel = NewtonSolver(any_robot).kernel
    q, d, t, lengths = kernel.inputs
    lower, upper = any_robot.bounds.lower, any_robot.bounds.upper
    rng = np.random.default_rng(5)
    lengths[:] = model.inverse_kinematics(any_robot, (lower[:6] + upper[:6]) / 2)
    for _ in range(20):
        q[:] = rng.uniform(lower[:6], upper[:6])
        d[:] = rng.normal(scale=10.0, size=6)  # steps far beyond the box
        t[0] = 1.0
        kernel.call()
        z, _, _, admissible = kernel.outputs
        assert any_robot.bounds.contains(z), z
        assert admissible[0] in (0.0, 1.0)


def test_starts_at_the_bounds_stay_inside_them(paper, the_paper_case):
    solver = NewtonSolver(paper)
    corners = np.array([paper.bounds.lower[:6], paper.bounds.upper[:6]])
    for start in corners:
        found = solver.descend(start, PAPER_LENGTHS)
        assert paper.bounds.contains(found.z)


def test_virtual_machine_fallback_matches_the_compiled_kernel(paper):
    compiled = NewtonSolver(paper).kernel
    virtual = Kernel(step_function(paper), compile=False)
    assert compiled.compiled and not virtual.compiled
    for kernel in (compiled, virtual):
        q, d, t, lengths = kernel.inputs
        q[:], d[:], t[0], lengths[:] = EXACT_EQUILIBRIUM[:6], 0.1, 0.5, PAPER_LENGTHS
        kernel.call()
    for a, b in zip(compiled.outputs, virtual.outputs, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14)


def test_without_a_compiler_it_warns_and_still_solves(paper, monkeypatch):
    monkeypatch.setattr("problem.compiled.find_compiler", lambda: None)
    with pytest.warns(CompilerWarning, match="virtual machine"):
        kernel = Kernel(step_function(paper))
    assert not kernel.compiled


def test_compiled_kernels_are_cached_by_source(tmp_path, monkeypatch):
    monkeypatch.setenv("CDPR_BENCH_CACHE", str(tmp_path))
    robot = load_robot("gantry3")
    Kernel(step_function(robot))
    libraries = sorted(cache_dir().glob("*.so"))
    assert len(libraries) == 1 and libraries[0].name.startswith("newton_step_gantry3-")
    stamp = libraries[0].stat().st_mtime_ns
    assert Kernel(step_function(robot)).compiled
    assert libraries[0].stat().st_mtime_ns == stamp  # loaded, not rebuilt


def test_bad_input_is_refused(paper):
    with pytest.raises(MethodError, match="iterations_per_start"):
        make_method("newton", iterations_per_start=0)
    with pytest.raises(MethodError, match="ftol"):
        make_method("newton", ftol="tiny")
    with pytest.raises(LengthsError):
        NewtonSolver(paper).solve(PAPER_LENGTHS[:3], np.zeros(6))
    with pytest.raises(LengthsError):
        DKProblem(paper, [2.0, 3.0, 50.0, 1.0])


# --- the one-call C solve (methods.core.newton_loop) against the Python loop around the same kernel ---


def _same_root(z, reference, robot):
    """The same root to 1e-12: pose (m, rad) to 1e-12, tensions to 1e-12 of the largest tension
    (eliminated from the pose, they carry its rounding times the wrench matrix's condition)."""
    np.testing.assert_allclose(z[..., :6], reference[..., :6], rtol=0, atol=1e-12)
    np.testing.assert_allclose(z[..., 6:], reference[..., 6:], rtol=0, atol=1e-12 * robot.tension_max)


def _compare(found, reference, robot):
    """The one-call answer agrees with the reference where it matters: a start that reaches a
    root in one reaches it in the other, and then the same root (:func:`_same_root`, same
    iterations); a descent that ends without a root ends without one in both, wherever it stops
    (its path is decided by rounding once the LU and QR solves differ in the last digits)."""
    assert (found.root, found.starts) == (reference.root, reference.starts)
    if reference.root:
        _same_root(found.z, reference.z, robot)
        assert found.iterations == reference.iterations
        assert found.delta <= found_ftol(robot) and reference.delta <= found_ftol(robot)


def found_ftol(robot) -> float:
    """The root test of a solver with the default ftol: 1e-24, or the rounding floor of the
    robot's forces where that is larger."""
    return max(1e-24, (FORCE_ROUNDING * robot.weight) ** 2)


def test_one_call_gives_the_reference_answers_on_the_standard_suite(paper):
    solver = NewtonSolver(paper)
    assert solver.loop is not None
    cases = read_cases(suites_folder() / "standard-v1.csv", paper)
    start = deterministic_start(DKProblem(paper, cases[0].lengths))
    roots = 0
    for case in cases:
        found = solver.solve(case.lengths, start)
        _compare(found, solver.solve_reference(case.lengths, start), paper)
        assert found.robust_steps >= 1  # the centre start's Jacobian is singular: QR, never LU
        roots += found.root
    assert len(cases) > roots > len(cases) // 2  # most cases are solved from the centre alone, not all


def test_the_singular_first_step_is_the_reference_step_bit_for_bit(paper):
    """From the centre start (an exactly singular Jacobian, where the step is decided by rounding)
    the C loop takes CasADi's QR step, not an LU one: one iteration lands on the reference's point."""
    solver = NewtonSolver(paper)
    for case in read_cases(suites_folder() / "standard-v1.csv", paper)[:10]:
        start = deterministic_start(DKProblem(paper, case.lengths))
        once = solver.descend(start, case.lengths, max_iterations=1)
        np.testing.assert_array_equal(once.z, solver.descend_reference(start, case.lengths, 1).z)
        assert once.robust_steps == 1


def test_the_split_qr_solve_is_casadis_solve_bit_for_bit(any_robot):
    """qr_functions (factors once, then any right-hand side) give exactly the step of step_function,
    at the centre of the box and at random poses: the same operations, evaluated one by one on
    CasADi's virtual machine (the compiled loop's bits are checked against the reference above)."""
    step, point, jacobian, factor, apply = (
        Kernel(function, compile=False)
        for function in (step_function(any_robot), point_function(any_robot), jacobian_function(any_robot),
                         *qr_functions(any_robot))
    )
    lower, upper = any_robot.bounds.lower[:6], any_robot.bounds.upper[:6]
    rng = np.random.default_rng(17)
    lengths = model.inverse_kinematics(any_robot, (lower + upper) / 2) + 0.05
    for pose in [(lower + upper) / 2, *rng.uniform(lower, upper, size=(30, 6))]:
        for kernel in (step, point):
            kernel.inputs[0][:], kernel.inputs[1][:], kernel.inputs[2][0], kernel.inputs[3][:] = pose, 0, 0, lengths
            kernel.call()
        jacobian.inputs[0][:] = point.outputs[3]
        jacobian.call()
        np.testing.assert_allclose(jacobian.outputs[0], model.jacobians(any_robot, point.outputs[3]).ravel("F"))
        factor.inputs[0][:] = jacobian.outputs[0]
        factor.call()
        apply.inputs[0][:], apply.inputs[1][:] = factor.outputs[0], -point.outputs[4]
        apply.call()
        np.testing.assert_array_equal(apply.outputs[0], step.outputs[2])


@pytest.mark.parametrize("name", ["gantry3", "hall6"])
def test_one_call_gives_the_reference_answers_with_restarts(name):
    robot = load_robot(name)
    solver = NewtonSolver(robot)
    cases = generate_poses(robot, 8, seed=21)
    rng = np.random.default_rng(4)
    problem = DKProblem(robot, cases[0].lengths)
    starts = np.vstack([deterministic_start(problem), random_starts(problem, rng, 4)])
    for case in cases:
        found = solver.solve(case.lengths, starts)
        _compare(found, solver.solve_reference(case.lengths, starts), robot)
        assert found.root and scoring.position_error(found.z, case.truth) < 1e-8
        for row, start in enumerate(starts[:2]):  # descend alone, capped, from each start
            capped = solver.descend(start, case.lengths, max_iterations=row + 2)
            _compare(capped, solver.descend_reference(start, case.lengths, row + 2), robot)


def test_solve_many_is_solve_on_every_row(any_robot):
    solver = NewtonSolver(any_robot)
    cases = generate_poses(any_robot, 6, seed=8)
    lengths = np.array([case.lengths for case in cases])
    rng = np.random.default_rng(2)
    problem = DKProblem(any_robot, lengths[0])
    shared = np.vstack([deterministic_start(problem), random_starts(problem, rng, 2)])
    own = rng.permutation(np.broadcast_to(shared, (len(lengths), *shared.shape)), axis=1)  # each row its own order
    for starts, per_row in ((shared, [shared] * len(lengths)), (own, own)):
        batch = solver.solve_many(lengths, starts)
        assert batch.z.shape == (len(lengths), any_robot.n_unknowns)
        for k, (row, row_starts) in enumerate(zip(lengths, per_row, strict=True)):
            single = solver.solve(row, row_starts)
            np.testing.assert_array_equal(batch.z[k], single.z)
            assert (batch.delta[k], batch.root[k], batch.calls[k]) == (single.delta, single.root, single.calls)
    z, delta, root, calls = solver.solve_many(lengths, shared[0])  # one pose for every row; unpacks as a tuple
    assert root.dtype == bool and calls.dtype == np.int64 and delta.shape == (len(lengths),)
    np.testing.assert_allclose(model.deltas(any_robot, z[root], lengths[root]), delta[root], rtol=1e-6, atol=1e-26)


def test_tracking_a_smooth_path_stays_on_its_branch(any_robot):
    """Every cable paid out by 5 mm in 20 steps from a generated equilibrium (the platform is
    lowered): every step is a root near the previous one, none is flagged, and the answers are
    the Python loop's."""
    solver = NewtonSolver(any_robot)
    case = generate_poses(any_robot, 1, seed=5)[0]
    path = case.lengths + np.linspace(0.0, 0.005, 20)[:, None]
    track = solver.track(path, case.truth)
    assert track.root.all() and not track.left_branch.any()
    np.testing.assert_allclose(track.z[0], case.truth, atol=1e-8)
    assert np.abs(np.diff(track.z[:, :6], axis=0)).max() < 0.05
    np.testing.assert_allclose(model.inverse_kinematics(any_robot, track.z[:, :6]), path, atol=1e-10)
    reference = solver._track_reference(path, case.truth[:6])
    _same_root(track.z, reference.z, any_robot)
    np.testing.assert_array_equal(track.left_branch, reference.left_branch)


def test_tracking_flags_steps_that_miss_the_first_order_prediction(paper):
    """Jumps between unrelated equilibria: the flag is the documented rule, recomputed here with
    numpy's solve of the analytic Jacobian at the previous answer, or a step without a root."""
    solver = NewtonSolver(paper)
    cases = generate_poses(paper, 8, seed=3)
    sequence = np.array([case.lengths for case in cases])
    track = solver.track(sequence, cases[0].truth)
    for k in range(1, len(cases)):
        previous = track.z[k - 1]
        change = np.concatenate([sequence[k] - sequence[k - 1], np.zeros(6)])
        predicted = np.linalg.solve(model.jacobians(paper, previous), change)[:6]
        miss = np.linalg.norm(track.z[k, :6] - previous[:6] - predicted)
        expected = not track.root[k] or miss > BRANCH_FACTOR * np.linalg.norm(predicted) + BRANCH_FLOOR
        assert track.left_branch[k] == expected, k
    assert track.left_branch.any() and not track.left_branch.all()
    np.testing.assert_array_equal(track.left_branch, solver._track_reference(sequence, cases[0].truth[:6]).left_branch)
    capped = NewtonSolver(paper, iterations_per_start=1).track(sequence[:3], cases[0].truth)
    assert capped.left_branch[1:].all() and not capped.root[1:].any()  # one iteration reaches no root


def test_without_a_compiler_the_python_loop_serves_every_door(paper, monkeypatch, the_paper_case):
    compiled_answer = NewtonSolver(paper).solve(PAPER_LENGTHS, the_paper_case.truth)
    monkeypatch.setattr("problem.compiled.find_compiler", lambda: None)
    monkeypatch.setattr("problem.compiled._per_thread", type("Fresh", (), {})())
    monkeypatch.setattr("methods.core.newton_loop._loops", {})
    with pytest.warns(CompilerWarning, match="keeps its Python loop"):
        solver = NewtonSolver(paper)
    assert solver.loop is None
    with pytest.warns(CompilerWarning, match="virtual machine"):
        found = solver.solve(PAPER_LENGTHS, the_paper_case.truth)
    assert found.root and not solver.kernel.compiled
    np.testing.assert_allclose(found.z, compiled_answer.z, atol=1e-9)
    batch = solver.solve_many(np.array([PAPER_LENGTHS, PAPER_LENGTHS]), the_paper_case.truth)
    assert batch.root.all()
    np.testing.assert_allclose(batch.z, [found.z, found.z], atol=1e-12)
    track = solver.track(np.array([PAPER_LENGTHS, PAPER_LENGTHS + 1e-4]), the_paper_case.truth)
    assert track.root.all() and not track.left_branch.any()


def test_bad_batches_are_refused(paper):
    solver = NewtonSolver(paper)
    with pytest.raises(LengthsError, match=r"\(N, 4\)"):
        solver.solve_many(PAPER_LENGTHS, np.zeros(6))
    with pytest.raises(LengthsError, match=r"\(T, 4\)"):
        solver.track(np.ones((3, 3)), np.zeros(6))
    with pytest.raises(ValueError, match="start must be a pose"):  # the C loop reads 6 entries
        solver.track(np.ones((3, 4)), np.zeros(5))
    with pytest.raises(ValueError, match="starts"):
        solver.solve_many(np.ones((3, 4)), np.zeros((2, 1, 6)))
    with pytest.raises(ValueError, match="no start"):
        solver.solve(PAPER_LENGTHS, np.zeros((0, 6)))


def test_threads_share_the_library_but_not_the_buffers(paper):
    """The C call releases the GIL and keeps its state on the stack: solvers in four threads at
    once give the answers of one thread alone."""
    cases = generate_poses(paper, 8, seed=13)
    lengths = np.array([case.lengths for case in cases])
    start = deterministic_start(DKProblem(paper, lengths[0]))
    expected = NewtonSolver(paper).solve_many(lengths, start)

    def work(_):
        solver = NewtonSolver(paper)
        singles = [solver.solve(row, start).z for row in lengths]
        return solver.solve_many(np.repeat(lengths, 50, axis=0), start).z[::50], np.array(singles)

    with ThreadPoolExecutor(max_workers=4) as pool:
        for batch, singles in pool.map(work, range(8)):
            np.testing.assert_array_equal(batch, expected.z)
            np.testing.assert_array_equal(singles, expected.z)



def _same_descent(found, other):
    """Every field of two Descents equal, bit for bit."""
    assert vars(found).keys() == vars(other).keys()
    assert all(np.array_equal(a, b) for a, b in zip(vars(found).values(), vars(other).values(), strict=True))


def test_the_python_door_gives_the_ctypes_answers_and_hands_other_inputs_on(paper):
    """Where Python.h is installed the library carries a builtin function that solves from the
    caller's float64 arrays in place: its Descents are the ctypes call's, field for field, and
    inputs it does not take (lists, strided or integer arrays) get the same answer through the
    Python path, and bad ones the same errors."""
    solver = NewtonSolver(paper)
    assert (solver._door is not None) == (compiled.python_flags() is not None)
    cases = read_cases(suites_folder() / "standard-v1.csv", paper)[:20]
    start = deterministic_start(DKProblem(paper, cases[0].lengths))
    rows = np.vstack([start, start + 0.1])
    for case in cases:
        for starts in (start, rows, np.hstack([rows, np.ones((2, paper.n_cables))])):
            found = solver.solve(case.lengths, starts)
            _same_descent(found, solver._one_call(case.lengths, starts, solver.iterations_per_start))
        _same_descent(solver.descend(start, case.lengths, 3), solver._one_call(case.lengths, start, 3))
    lengths = cases[0].lengths
    reference = solver.solve(lengths, rows)
    for other in ((list(lengths), rows), (np.repeat(lengths, 2)[::2], rows), (lengths, np.hstack([rows, rows])[:, :6])):
        _same_descent(solver.solve(*other), reference)
    rounded = np.round(start)
    _same_descent(solver.descend(rounded.astype(int), lengths), solver.descend(rounded, lengths))
    with pytest.raises(LengthsError):
        solver.solve(lengths[:3], start)
    with pytest.raises(ValueError, match="no start"):
        solver.solve(lengths, np.empty((0, 6)))


def test_without_python_h_the_ctypes_call_serves(paper, monkeypatch):
    start = deterministic_start(DKProblem(paper, np.asarray(PAPER_LENGTHS)))
    expected = NewtonSolver(paper).solve(PAPER_LENGTHS, start)
    monkeypatch.setattr(compiled, "python_flags", lambda: None)
    monkeypatch.setattr(newton_loop, "_loops", {})
    solver = NewtonSolver(paper)
    assert solver.loop is not None and solver._door is None
    _same_descent(solver.solve(PAPER_LENGTHS, start), expected)


def test_a_robot_named_with_non_ascii_letters_and_spaces_solves(paper):
    # C identifiers are ASCII and CasADi refuses consecutive underscores in a Function name
    robot = dataclasses.replace(paper, name="café  2")
    solution = make_method("newton").solve(DKProblem(robot, PAPER_LENGTHS), seed=0)
    assert solution.converged and solution.in_bounds
    np.testing.assert_allclose(solution.z, EXACT_EQUILIBRIUM, atol=5e-8)
    assert NewtonSolver(robot).loop is not None  # the compiled one-call loop, under that name
    assert compiled.c_name("newton_step", robot.name) == "newton_step_caf_2"
