"""The DK problem object: evaluation counts and the errors on bad lengths."""

import numpy as np
import pytest

from problem import model
from problem.dk import DKProblem
from problem.errors import LengthsError
from tests.paper_reference import PAPER_LENGTHS


def test_counts_every_evaluation(paper, the_paper_case):
    problem = DKProblem(paper, PAPER_LENGTHS)
    z = the_paper_case.truth
    problem.residual(z)
    problem.jacobian(z)
    problem.batch_delta(np.tile(z, (7, 1)))
    problem.batch_residual(np.tile(z, (2, 1)))
    problem.batch_jacobian(np.tile(z, (3, 1)))
    counts = problem.counts
    assert (counts.residual_calls, counts.jacobian_calls, counts.batch_rows, counts.jacobian_rows) == (1, 1, 9, 3)
    assert problem.nfev == 1 + 9 and problem.njev == 1 + 3
    problem.record_external(nfev=5, njev=2)
    assert problem.nfev == 15 and problem.njev == 6
    problem.reset_counts()
    assert problem.nfev == 0 and problem.njev == 0


def test_problem_evaluations_equal_the_model(paper, the_paper_case):
    problem = DKProblem(paper, PAPER_LENGTHS)
    z = the_paper_case.truth + 0.01
    np.testing.assert_allclose(problem.residual(z), model.residuals(paper, z, PAPER_LENGTHS), atol=1e-13)
    np.testing.assert_allclose(problem.jacobian(z), model.jacobians(paper, z), atol=1e-13)
    batch = np.stack([z, z + 0.02])
    np.testing.assert_allclose(problem.batch_delta(batch), model.deltas(paper, batch, PAPER_LENGTHS), rtol=1e-12)


def test_batch_delta_maps_non_finite_to_inf(paper):
    problem = DKProblem(paper, PAPER_LENGTHS)
    population = np.full((2, 10), 1.0)
    population[1, 0] = np.nan
    deltas = problem.batch_delta(population)
    assert np.isfinite(deltas[0]) and deltas[1] == np.inf


@pytest.mark.parametrize(
    "lengths, message",
    [
        ([2.3523, np.nan, 2.9890, 1.6611], "l2 is nan"),
        ([2.3523, np.inf, 2.9890, 1.6611], "l2 is inf"),
        ([2.3523, -3.4806, 2.9890, 1.6611], "l2 = -3.4806 must be positive"),
        ([2.3523, 3.4806, 2.9890], "has 4 cables but 3 lengths"),
        ([2.3523, 3.4806, 2.9890, 1.6611, 1.0], "has 4 cables but 5 lengths"),
        ([2.3523, 3.4806, 2.9890, 9.0], "l4 = 9 m is unreachable"),
        ([0.5, 0.5, 2.9890, 1.6611], "l1 = 0.5 and l2 = 0.5 m are unreachable"),
        (["a", 1, 2, 3], "must be numbers"),
    ],
)
def test_bad_lengths_raise_a_named_error(paper, lengths, message):
    with pytest.raises(LengthsError, match=message):
        DKProblem(paper, lengths)
