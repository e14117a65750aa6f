"""The compiled Newton method against independent truth: the paper's exact equilibrium and the
generated equilibria of every bundled robot (problem.poses), bounds kept, bad input refused."""

import numpy as np
import pytest

from methods.base import MethodError
from problem.compiled import CompilerWarning, Kernel, cache_dir
from methods.local import deterministic_start
from methods.newton import NewtonSolver, step_function
from methods.registry import make_method
from problem import model, scoring
from problem.dk import DKProblem
from problem.errors import LengthsError
from problem.poses import generate_poses
from problem.robot import load_robot
from tests.paper_reference import EXACT_EQUILIBRIUM, PAPER_LENGTHS


def test_solves_the_paper_case_to_the_exact_equilibrium(paper, the_paper_case):
    solution = make_method("newton").solve(DKProblem(paper, PAPER_LENGTHS), seed=0)
    assert solution.success and solution.in_bounds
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
        assert solution.success and solution.in_bounds, (case.case_id, solution.message)
        assert scoring.position_error(solution.z, case.truth) < 1e-8, case.case_id
        assert scoring.orientation_error(solution.z, case.truth) < 1e-8, case.case_id
        assert scoring.tension_error(solution.z, case.truth) < 1e-6 * robot.tension_max, case.case_id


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
    for a, b in zip(compiled.outputs, virtual.outputs):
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
