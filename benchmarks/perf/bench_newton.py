"""newton's one-call C solve (methods.newton_loop): one solve (through the library's Python door
where Python.h is installed), a batch, a tracking step, the Python loop it replaced, the floor of
any ctypes call (an empty C function of cdpr_solve's signature), the same solves on the real
robots' cable models (swivel pulleys, elastic cables) side by side with their ideal twins, and
the side-by-side comparison with ``scipy.optimize.least_squares(method="lm")`` on compiled
residual and Jacobian kernels over the first standard suite, standard-v1.csv (the paper case and
100 random paper poses; figures.py prints the ratios)."""

from __future__ import annotations

import ctypes
import statistics
import time
import timeit
from typing import Callable

import numpy as np
import pytest
from scipy.optimize import least_squares

from benchmarks.formats.casefile import read_cases
from benchmarks.studies.ideal_cost import cable_model_name, ideal_twin
from benchmarks.suites.loading import suites_folder
from methods.core.local import deterministic_start
from methods.newton import NewtonSolver
from problem import model
from problem.compiled import compile_program, thread_kernel
from problem.dk import DKProblem
from problem.poses import generate_poses
from problem.robot import Robot, load_robot

#: rows of the batch benchmark (copies of the paper case)
BATCH_ROWS = 20_000
#: steps of the tracking benchmark: every cable paid out by TRACK_PAYOUT metres in TRACK_STEPS steps
TRACK_STEPS, TRACK_PAYOUT = 1_000, 0.05
#: timed repeats per case in the side-by-side comparison (median of each), and loops per repeat
SIDE_BY_SIDE_REPEATS, ONE_CALL_LOOPS = 5, 50
#: repeats of the CPU-time measurement of the batch and the tracked sequence, and loops per
#: repeat of the single solve's
CPU_REPEATS, CPU_LOOPS = 5, 20_000
#: the real robots whose cable models the side-by-side benchmark times, and seeded cases per robot
MODEL_ROBOTS, MODEL_CASES = ("irma4u", "irma4u-elastic", "grab3", "grab3-elastic"), 10
#: the start of each solve of those cases: the truth moved by 2 cm, 0.05 rad and no tension change
MODEL_START_OFFSET = np.array([0.02, -0.02, 0.02, 0.05, -0.05, 0.05])
#: the empty C function whose ctypes call is the floor of cdpr_solve's (same signature)
FLOOR_SOURCE = "int cdpr_floor(double *block) { (void)block; return 0; }"


def cpu_median(call: Callable[[], object]) -> float:
    """Median process CPU time of ``call()`` over CPU_REPEATS runs: what a long call costs one
    core, without the time slices a loaded machine gives to other processes (which the wall
    clock of a call lasting 0.1 s counts)."""
    times = []
    for _ in range(CPU_REPEATS):
        began = time.process_time()
        call()
        times.append(time.process_time() - began)
    return statistics.median(times)


@pytest.fixture(scope="module")
def solver(paper) -> NewtonSolver:
    return NewtonSolver(paper)


@pytest.fixture(scope="module")
def start(paper) -> np.ndarray:
    return deterministic_start(DKProblem(paper, np.full(paper.n_cables, 2.5)))


def test_one_call_solve(benchmark, solver, paper_problem, start):
    """One solve of the paper case from the deterministic start, one C call (NewtonSolver.solve);
    beside the wall-clock benchmark, its median CPU time per solve (CPU_LOOPS solves a repeat)."""
    found = solver.solve(paper_problem.lengths, start)
    assert found.root and solver.loop is not None
    cpu = cpu_median(lambda: [solver.solve(paper_problem.lengths, start) for _ in range(CPU_LOOPS)]) / CPU_LOOPS
    benchmark.extra_info.update(
        figure="newton-one-call", calls=found.calls, iterations=found.iterations, cpu_median=cpu,
        qr_steps=found.robust_steps,
    )
    benchmark(solver.solve, paper_problem.lengths, start)


def test_ctypes_floor(benchmark, solver):
    """An empty C function called like cdpr_solve (one pointer, argtypes set once): what any
    ctypes call costs, which the Python door of a single solve does without (solve_many and
    track pay it once per batch)."""
    library = compile_program("ctypes_floor", FLOOR_SOURCE, "no floor benchmark")
    if library is None:
        pytest.skip("no C compiler")
    entry = library.cdpr_floor
    entry.argtypes, entry.restype = [ctypes.c_void_p], ctypes.c_int
    address = ctypes.c_void_p(np.zeros(1).ctypes.data)
    cpu = cpu_median(lambda: [entry(address) for _ in range(CPU_LOOPS)]) / CPU_LOOPS
    benchmark.extra_info.update(figure="ctypes-floor", cpu_median=cpu)
    benchmark(entry, address)


def test_python_loop_solve(benchmark, solver, paper_problem, start):
    """The same solve by the Python loop around the step kernel (the reference and fallback)."""
    assert solver.solve_reference(paper_problem.lengths, start).root
    benchmark.extra_info.update(figure="newton-python-loop")
    benchmark(solver.solve_reference, paper_problem.lengths, start)


def test_batch(benchmark, solver, paper_problem, start):
    """solve_many over BATCH_ROWS copies of the paper case: one C call for the whole batch."""
    lengths = np.repeat(paper_problem.lengths[None], BATCH_ROWS, axis=0)
    assert solver.solve_many(lengths, start).root.all()
    cpu = cpu_median(lambda: solver.solve_many(lengths, start))
    benchmark.extra_info.update(figure="newton-batch", rows=BATCH_ROWS, cpu_median=cpu)
    benchmark(solver.solve_many, lengths, start)


def test_tracking(benchmark, solver, paper, paper_problem, the_paper_truth):
    """track over TRACK_STEPS steps, every cable paid out together (the platform lowered by a few
    cm), each step from the previous answer: one C call for the sequence."""
    sequence = paper_problem.lengths + np.linspace(0.0, TRACK_PAYOUT, TRACK_STEPS)[:, None]
    track = solver.track(sequence, the_paper_truth)
    assert track.root.all() and not track.left_branch.any()
    cpu = cpu_median(lambda: solver.track(sequence, the_paper_truth))
    calls = float(np.mean(track.calls))
    benchmark.extra_info.update(figure="newton-track", steps=TRACK_STEPS, calls=calls, cpu_median=cpu)
    benchmark(solver.track, sequence, the_paper_truth)


def _near_start(robot: Robot, truth: np.ndarray) -> np.ndarray:
    """The truth's pose moved by MODEL_START_OFFSET, its tensions kept, clipped into the bounds."""
    moved = truth + np.concatenate([MODEL_START_OFFSET, np.zeros(truth.size - 6)])
    return np.clip(moved, robot.bounds.lower, robot.bounds.upper)


def _solve_cpu(robot: Robot) -> tuple[float, int]:
    """Median CPU time of one one-call solve over MODEL_CASES seeded equilibria of ``robot``, each
    from its truth moved by MODEL_START_OFFSET (ONE_CALL_LOOPS solves a timing, the median of
    SIDE_BY_SIDE_REPEATS timings per case), and how many of the cases it solved. A start near the
    root, the same offset for every model, times the model's arithmetic rather than how far the
    deterministic start happens to be from a heavy robot's equilibrium."""
    solver, times, solved = NewtonSolver(robot), [], 0
    for case in generate_poses(robot, MODEL_CASES, seed=2026):
        start = _near_start(robot, case.truth)
        solved += bool(solver.solve(case.lengths, start).root)
        repeats = timeit.repeat(lambda c=case, s=start: solver.solve(c.lengths, s), number=ONE_CALL_LOOPS,
                                repeat=SIDE_BY_SIDE_REPEATS, timer=time.process_time)
        times.append(statistics.median(repeats) / ONE_CALL_LOOPS)
    return statistics.median(times), solved


@pytest.mark.parametrize("robot_name", MODEL_ROBOTS)
def test_cable_model_beside_its_ideal_twin(benchmark, robot_name):
    """newton's one-call solve on a real robot's cable model (pulleys, elastic cables) and on its
    ideal twin (point anchors at the pulleys' points D, inextensible cables) in this one run: the
    median CPU time per solve of each over their own seeded equilibria, and their ratio (the
    issue's target: within 2x of the ideal-cable time)."""
    robot = load_robot(robot_name)
    twin = ideal_twin(robot)
    (model_time, model_solved), (twin_time, twin_solved) = _solve_cpu(robot), _solve_cpu(twin)
    benchmark.extra_info.update(
        figure="newton-cable-model", robot=robot_name, model=cable_model_name(robot), cases=MODEL_CASES,
        model_cpu=model_time, ideal_cpu=twin_time, ratio=model_time / twin_time,
        model_solved=model_solved, ideal_solved=twin_solved,
    )
    case = generate_poses(robot, 1, seed=2026)[0]
    start = _near_start(robot, case.truth)
    benchmark(NewtonSolver(robot).solve, case.lengths, start)


def _lm(robot: Robot):
    """``least_squares(method="lm")`` with its defaults, on the model's residual and analytic
    Jacobian compiled to C (problem.compiled kernels, one ctypes call each)."""
    cm = model.casadi_model(robot)
    residual = thread_kernel(("bench-residual", robot), lambda: cm.residual)
    jacobian = thread_kernel(("bench-jacobian", robot), lambda: cm.jacobian)
    shape = (robot.n_cables + 6, robot.n_unknowns)

    def fun(z, lengths):
        residual.inputs[0][:], residual.inputs[1][:] = z, lengths
        residual.call()
        return residual.outputs[0].copy()

    def jac(z, lengths):
        jacobian.inputs[0][:] = z
        jacobian.call()
        return jacobian.outputs[0].reshape(shape, order="F").copy()

    return lambda lengths, z0: least_squares(fun, z0, jac=jac, method="lm", args=(lengths,))


def _lm_floor(robot: Robot, lengths: np.ndarray, z0: np.ndarray) -> float:
    """Median CPU time of ``least_squares(method="lm")`` on the cheapest problem of the same size:
    the residual z - z*, its Jacobian the identity (numpy, no kernel), solved in one step. What lm
    costs whatever its residual, so no faster residual or Jacobian can take it below this."""
    target, identity = z0 + 0.5, np.eye(robot.n_unknowns)

    def solve() -> None:
        least_squares(lambda z: z - target, z0, jac=lambda z: identity, method="lm")

    return statistics.median(timeit.repeat(solve, number=1, repeat=20 * SIDE_BY_SIDE_REPEATS, timer=time.process_time))


def test_side_by_side_with_scipy_lm(benchmark, solver, paper, start):
    """Every case of the standard suite v1 from the deterministic start, solved by the one-call
    newton and by least_squares(method="lm") alternately in this one run: per case the median
    of SIDE_BY_SIDE_REPEATS timings of each, then the median over cases of both and of their ratio.
    Both are timed in process CPU time, so the slices other processes take on a loaded machine
    (which hit a 300 us lm solve far more often than a 7 us newton solve) count for neither."""
    cases = read_cases(suites_folder() / "standard-v1.csv", paper)
    lm = _lm(paper)
    rows = []
    for case in cases:
        newton_times, lm_times = [], []
        for _ in range(SIDE_BY_SIDE_REPEATS):
            one_call = timeit.timeit(
                lambda c=case: solver.solve(c.lengths, start), number=ONE_CALL_LOOPS, timer=time.process_time
            )
            newton_times.append(one_call / ONE_CALL_LOOPS)
            lm_times.append(timeit.timeit(lambda c=case: lm(c.lengths, start), number=1, timer=time.process_time))
        rows.append((statistics.median(newton_times), statistics.median(lm_times)))
    newton_medians, lm_medians = zip(*rows, strict=True)
    ratio = statistics.median(b / a for a, b in rows)
    benchmark.extra_info.update(
        figure="newton-vs-lm", cases=len(cases), newton_median=statistics.median(newton_medians),
        lm_median=statistics.median(lm_medians), ratio_median=ratio,
        lm_floor=_lm_floor(paper, cases[0].lengths, start),
    )
    lengths = np.array([case.lengths for case in cases])
    benchmark.pedantic(solver.solve_many, args=(lengths, start), rounds=20)  # the whole suite as one batch
