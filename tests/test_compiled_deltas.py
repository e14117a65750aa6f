"""The compiled batched Delta (problem.model.compiled_deltas, used by DKProblem.batch_delta)
against the numpy equations, for every robot and population sizes around the chunk size."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from problem import model
from problem.compiled import CompilerWarning
from problem.dk import DKProblem


def _population(robot, count, seed):
    rng = np.random.default_rng(seed)
    return robot.bounds.lower + rng.random((count, robot.n_unknowns)) * robot.bounds.width


@pytest.mark.parametrize("count", [1, model.DELTA_CHUNK, model.DELTA_CHUNK + 1, 200])
def test_matches_the_numpy_equations(any_robot, count):
    population = _population(any_robot, count, seed=count)
    lengths = model.inverse_kinematics(any_robot, population[0, :6])
    expected = model.deltas(any_robot, population, lengths)
    np.testing.assert_allclose(model.compiled_deltas(any_robot, population, lengths), expected, rtol=1e-13)


def test_batch_delta_counts_rows_and_turns_non_finite_into_inf(paper, the_paper_case):
    problem = DKProblem(paper, the_paper_case.lengths)
    population = np.vstack([the_paper_case.truth, the_paper_case.truth])
    population[1, 0] = np.nan
    delta = problem.batch_delta(population)
    assert delta[0] < 1e-24 and delta[1] == np.inf
    assert problem.counts.batch_rows == 2 and problem.counts.nfev == 2


def test_without_a_compiler_it_is_the_numpy_path(paper, monkeypatch):
    monkeypatch.setattr("problem.compiled.find_compiler", lambda: None)
    monkeypatch.setattr("problem.compiled._per_thread", type("Fresh", (), {})())
    population = _population(paper, 5, seed=1)
    lengths = model.inverse_kinematics(paper, population[0, :6])
    with pytest.warns(CompilerWarning):
        values = model.compiled_deltas(paper, population, lengths)
    np.testing.assert_array_equal(values, model.deltas(paper, population, lengths))


def test_threads_do_not_share_kernel_buffers(paper):
    lengths = model.inverse_kinematics(paper, (paper.bounds.lower[:6] + paper.bounds.upper[:6]) / 2)
    populations = [_population(paper, 150, seed=s) for s in range(8)]
    expected = [model.deltas(paper, p, lengths) for p in populations]
    with ThreadPoolExecutor(max_workers=4) as pool:
        for _ in range(5):
            got = list(pool.map(lambda p: model.compiled_deltas(paper, p, lengths), populations))
            for g, e in zip(got, expected, strict=True):
                np.testing.assert_allclose(g, e, rtol=1e-13)
