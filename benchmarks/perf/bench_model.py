"""Cost of the equations themselves: one residual, one Jacobian, Delta of a GA population."""

from __future__ import annotations

import numpy as np
import pytest

from problem import model
from problem.poses import paper_case

POPULATION = 200


@pytest.fixture(scope="module")
def point(paper) -> np.ndarray:
    return paper_case(paper).truth


@pytest.mark.parametrize("backend", ["numpy", "casadi"])
def test_residual(benchmark, paper, paper_problem, point, backend):
    """r(z) at one point: problem.model's numpy code, or its compiled CasADi Function."""
    evaluate = model.residuals if backend == "numpy" else model.residual_at
    benchmark.extra_info.update(figure="residual", backend=backend)
    benchmark(evaluate, paper, point, paper_problem.lengths)


@pytest.mark.parametrize("backend", ["numpy", "casadi"])
def test_jacobian(benchmark, paper, point, backend):
    """dr/dz at one point, numpy or compiled CasADi."""
    evaluate = model.jacobians if backend == "numpy" else model.jacobian_at
    benchmark.extra_info.update(figure="jacobian", backend=backend)
    benchmark(evaluate, paper, point)


def test_batch_delta(benchmark, paper, paper_problem):
    """Delta of a population of 200 uniform in the bounds (one GA generation's evaluation)."""
    rng = np.random.default_rng(0)
    lower, width = paper.bounds.lower, paper.bounds.width
    population = lower + rng.random((POPULATION, paper.n_unknowns)) * width
    benchmark.extra_info.update(figure="batch-delta", population=POPULATION)
    benchmark(paper_problem.batch_delta, population)
